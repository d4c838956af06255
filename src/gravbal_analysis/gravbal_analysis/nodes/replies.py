"""Service replies filled from the analysis core's reports, by field name: one function for the
four services.

``fill(resp, report)`` sets every field of the reply type except ``success`` (the analyser's
``_answers`` wrapper sets it after the range check) from the report's attribute of the same
name, converted as the field's type needs: ``float64`` through ``float()`` (numpy scalars),
``bool`` through ``bool()``, arrays (``float64[]``, ``uint32[]``, ``bool[]``) from numpy arrays
through ``.tolist()`` and from lists, tuples and ``array('d')`` as they are; strings and string
arrays as they are, refused if they are not ``str``. The field list of each reply type is read
once (``plan``).

``check(reply_type, report_type)`` raises when the report type lacks a reply field: the node
checks the four pairs in ``REPORTS`` at start-up (``check_all``), so that a reply field added
to a .srv without the report attribute that carries it is an error there (and in the unit
tests), never a silently empty field.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from gravbal_msgs.srv import (DesignBalancer, EvaluatePosture, EvaluateWorkspace,
                              ProjectServiceLife)

from ..analysis.report import DesignReport, PostureReport, ServiceLifeReport, WorkspaceReport

__all__ = ['REPORTS', 'fill', 'plan', 'check', 'check_all']

#: service type -> the report type its reply is filled from
REPORTS = {EvaluatePosture: PostureReport, DesignBalancer: DesignReport,
           EvaluateWorkspace: WorkspaceReport, ProjectServiceLife: ServiceLifeReport}


def _array(value):
    return value.tolist() if type(value) is np.ndarray else value


def _text(value):
    if type(value) is str:
        return value
    raise TypeError(f'expected a string, got {type(value).__name__}')


def _texts(value):
    if all(type(x) is str for x in value):
        return value
    raise TypeError(f'expected strings, got {[type(x).__name__ for x in value]}')


_CONVERT = {'double': float, 'float': float, 'boolean': bool, 'string': _text,
            'sequence<string>': _texts, 'uint64': int, 'uint32': int}
_PLANS = {}


def plan(reply_type) -> tuple:
    """((field, converter), ...) of ``reply_type``'s fields except ``success``, in the type's
    order (built once per type)."""
    out = _PLANS.get(reply_type)
    if out is None:
        out = []
        for name, kind in reply_type.get_fields_and_field_types().items():
            if name == 'success':
                continue
            if kind.startswith('sequence<'):
                convert = _CONVERT.get(kind, _array)
            elif kind in _CONVERT:
                convert = _CONVERT[kind]
            else:
                raise TypeError(f'{reply_type.__name__}.{name}: no conversion for a {kind} '
                                'field (nodes/replies.py)')
            out.append((name, convert))
        out = _PLANS[reply_type] = tuple(out)
    return out


def fill(resp, report):
    """Set every field of ``resp`` but ``success`` from ``report``'s attribute of that name;
    returns ``resp``. TypeError naming the field when the report lacks it or holds a value of
    the wrong kind (Jazzy's message setters check types only with ROS_PYTHON_CHECK_FIELDS=1)."""
    name = None
    try:
        for name, convert in _PLANS.get(type(resp)) or plan(type(resp)):
            setattr(resp, name, convert(getattr(report, name)))
    except (AttributeError, TypeError, ValueError) as exc:
        raise TypeError(f'the {type(resp).__name__} field {name} from '
                        f'{type(report).__name__}: {exc}') from exc
    return resp


def check(reply_type, report_type):
    """TypeError naming the fields of ``reply_type`` (a Response class) that ``report_type`` (a
    dataclass) does not carry."""
    have = {f.name for f in dataclasses.fields(report_type)}
    missing = [name for name, _ in plan(reply_type) if name not in have]
    if missing:
        raise TypeError(f'{report_type.__name__} lacks the reply field'
                        f'{"s" if len(missing) > 1 else ""} {", ".join(missing)} of '
                        f'{reply_type.__module__.split(".")[0]}/{reply_type.__name__}: add '
                        'them to the report (analysis/report.py) and where it is built')


def check_all():
    """``check`` of every service's reply against its report (the analyser's start-up)."""
    for srv, report in REPORTS.items():
        check(srv.Response, report)

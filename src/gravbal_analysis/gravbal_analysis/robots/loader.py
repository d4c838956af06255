"""``load_robot``: the robot of a description name, file or URDF, behind the one interface.

A YAML description says what it describes (``kind:``; a serial arm in D-H form when absent); a
``.urdf`` file (or URDF text, as published on ``/robot_description``) is a serial arm from its
URDF (:mod:`models.urdf`). This is the one place that knows which robot class serves which kind
of description.
"""
from __future__ import annotations

from pathlib import Path

import yaml

from ..core.errors import RequestError, echo
from ..models.description import data_dir, load_description
from ..models.description_limits import check_document
from ..models.urdf import OPTIONS as URDF_OPTIONS, load_urdf
from .base import Robot
from .delta import DeltaRobot
from .parallel_drive import ParallelDriveRobot
from .serial import SerialRobot, UrdfRobot

__all__ = ['load_robot', 'robot_from_urdf', 'robot_name', 'ROBOT_KINDS', 'URDF_OPTIONS',
           'is_urdf']

#: description kind -> (robot class, the options it takes)
ROBOT_KINDS = {'serial': (SerialRobot, ('counterweight_distances',)),
               'delta': (DeltaRobot, ()),
               'parallel_drive': (ParallelDriveRobot, ()),
               'urdf': (UrdfRobot, ('counterweight_distances',))}


def is_urdf(name_or_path) -> bool:
    """A URDF file name or URDF text (rather than a YAML description name or path)."""
    return isinstance(name_or_path, str) and (name_or_path.endswith('.urdf')
                                              or name_or_path.lstrip().startswith('<'))


def _urdf_path(name: str) -> Path:
    p = Path(name)
    if p.is_file() or p.is_absolute():
        return p
    return data_dir() / p


def robot_name(entry: str) -> str:
    """The robot (service) name of a description name or file, without building its model
    (for the bring-up, which names topics after robots); the entry itself if it cannot be
    read."""
    try:
        if is_urdf(entry):
            return load_urdf(str(_urdf_path(entry))).name
        return load_description(entry).name
    except (OSError, ValueError):
        return entry


def robot_from_urdf(text, source: str = '/robot_description', **options) -> Robot:
    """The robot of URDF text or bytes (what robot_state_publisher publishes on
    /robot_description); ``options`` as for a URDF file (base_link, tip_link, end_point, ...;
    models.urdf). Whatever the document is, it is checked as a URDF
    (models.description_limits) and refused with a RequestError naming the limit or defect."""
    try:
        text = check_document(text, source)
    except ValueError as exc:
        raise RequestError(str(exc)) from exc
    if not text.lstrip().startswith('<'):
        raise RequestError(f'{source}: not a URDF (XML expected, the text begins with '
                           f'{echo(text[:40])})')
    return load_robot(text, _source=source, **options)


def load_robot(name_or_path, _source=None, **options) -> Robot:
    """The robot of a description (name under data/, a YAML or URDF path, URDF text, or an
    already loaded description or Robot). ``options`` a robot kind does not take
    (``counterweight_distances`` for the Delta, the URDF options for a YAML description) are
    ignored; an empty value means the description's. Bad names, files and options raise
    RequestError naming the problem."""
    if isinstance(name_or_path, Robot):
        return name_or_path
    urdf_opts = {k: options.pop(k) for k in list(options) if k in URDF_OPTIONS}
    try:
        if is_urdf(name_or_path):
            text = name_or_path if name_or_path.lstrip().startswith('<') else None
            source = _source or ('<urdf text>' if text else str(_urdf_path(name_or_path)))
            desc = load_urdf(source, text, options.pop('options_file', None), **urdf_opts)
        elif isinstance(name_or_path, str):
            desc = load_description(name_or_path)
        else:
            desc = name_or_path
    except FileNotFoundError as exc:
        raise RequestError(f'unknown robot {echo(name_or_path)}: {echo(str(exc), 300)}') from exc
    except ValueError as exc:
        raise RequestError(str(exc)) from exc
    except (OSError, yaml.YAMLError) as exc:   # a name too long for a path, a file that is no YAML
        raise RequestError(f'cannot read robot description {echo(name_or_path)}: '
                           f'{type(exc).__name__}: {echo(str(exc), 300)}') from exc
    kind = getattr(desc, 'kind', 'serial') or 'serial'
    if kind not in ROBOT_KINDS:
        raise RequestError(f'{desc.name}: unknown description kind {kind!r} (known: '
                           f'{", ".join(ROBOT_KINDS)})')
    cls, takes = ROBOT_KINDS[kind]
    try:
        robot = cls(desc, **{k: v for k, v in options.items() if k in takes})
    except RequestError:
        raise
    except ValueError as exc:
        raise RequestError(f'{desc.name}: {exc}') from exc
    robot.source = _source or (name_or_path if isinstance(name_or_path, str)
                               and not name_or_path.lstrip().startswith('<') else desc.name)
    return robot

"""Node parameters declared and validated in one place (the model: ros2_control's
generate_parameter_library).

Every parameter of a gravbal node is a :class:`Param`: name, type, default, description, unit,
range or choices, and whether it is read-only. :class:`Parameters` declares them all on a node
with a ParameterDescriptor each (so ``ros2 param describe`` shows type, description, range and
read-only), validates the start-up values (a bad value raises ValueError naming the parameter
and what is allowed: the node exits with code 2 and that message), and validates every
run-time change before rclpy accepts it: wrong type, out of range, not one of the choices, a
failed ``check``, or a change the node's ``prepare`` hook refuses is answered
``successful=False`` with the reason, and the node keeps its old values. Accepted changes are
applied after rclpy has stored them (``prepare`` returns the function that applies them).

Empty-list defaults are declared with their array type (an empty list alone would make rclpy
type them BYTE_ARRAY and refuse every real value).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable

from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                SetParametersResult)
from rclpy.exceptions import ParameterException
from rclpy.parameter import Parameter

from ..core.errors import echo
from .rclpy_compat import set_ignoring_read_only

__all__ = ['Param', 'Parameters', 'TYPES', 'markdown_rows', 'markdown_table']

#: type name -> (rclpy type, Python element type, is an array)
TYPES = {
    'bool': (Parameter.Type.BOOL, bool, False),
    'integer': (Parameter.Type.INTEGER, int, False),
    'double': (Parameter.Type.DOUBLE, float, False),
    'string': (Parameter.Type.STRING, str, False),
    'bool_array': (Parameter.Type.BOOL_ARRAY, bool, True),
    'integer_array': (Parameter.Type.INTEGER_ARRAY, int, True),
    'double_array': (Parameter.Type.DOUBLE_ARRAY, float, True),
    'string_array': (Parameter.Type.STRING_ARRAY, str, True),
}


def _type_of(default) -> str:
    if isinstance(default, bool):
        return 'bool'
    for name, t in (('integer', int), ('double', float), ('string', str)):
        if isinstance(default, t):
            return name
    if isinstance(default, (list, tuple)) and default:
        return _type_of(default[0]) + '_array'
    raise TypeError(f'cannot infer the type of {default!r}: give Param(type=...)')


@dataclass(frozen=True)
class Param:
    """One declared parameter. ``range`` (lo, hi) is inclusive and applies to every element of
    an array; ``choices`` lists the allowed strings; ``check(value)`` returns an error message
    (or None) for what a range cannot say."""

    name: str
    default: Any
    description: str
    type: str = ''
    unit: str = ''
    read_only: bool = False
    range: tuple | None = None
    choices: tuple = ()
    check: Callable[[Any], str | None] | None = None

    @property
    def kind(self) -> str:
        return self.type or _type_of(self.default)

    def constraints(self) -> str:
        parts = []
        if self.range is not None:
            parts.append(f'{self.range[0]:g} <= value <= {self.range[1]:g}'
                         + (' (each element)' if TYPES[self.kind][2] else ''))
        if self.choices:
            parts.append('one of: ' + ', '.join(self.choices))
        return '; '.join(parts)

    def descriptor(self) -> ParameterDescriptor:
        rtype = TYPES[self.kind][0]
        d = ParameterDescriptor(
            name=self.name, type=rtype.value, read_only=self.read_only,
            description=self.description + (f' [{self.unit}]' if self.unit else ''),
            additional_constraints=self.constraints())
        if self.range is not None and not TYPES[self.kind][2]:
            lo, hi = self.range
            if self.kind == 'integer':
                d.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=0)]
            elif self.kind == 'double':
                d.floating_point_range = [FloatingPointRange(from_value=float(lo),
                                                             to_value=float(hi), step=0.0)]
        return d

    def validate(self, value) -> str | None:
        """None if ``value`` is allowed, else the reason (names the parameter)."""
        rtype, elem, array = TYPES[self.kind]
        values = list(value) if array else [value]
        if array and not isinstance(value, (list, tuple)) and not hasattr(value, 'tolist'):
            return f'{self.name}: expected a list ({self.kind}), got {echo(value)}'
        for v in values:
            ok = isinstance(v, elem) and not (elem is int and isinstance(v, bool))
            if elem is float and isinstance(v, int) and not isinstance(v, bool):
                ok = True
            if not ok:
                return f'{self.name}: expected {self.kind}, got {echo(value)}'
            if elem is float and not math.isfinite(v):
                return f'{self.name}: must be finite, got {echo(value)}'
            if self.range is not None and not self.range[0] <= v <= self.range[1]:
                return f'{self.name}: {echo(v)} is outside {self.constraints()}'
            if self.choices and v not in self.choices:
                return f'{self.name}: {echo(v)} is not {self.constraints()}'
        if self.check is not None:
            why = self.check(value)
            if why:
                return f'{self.name}: {why}'
        return None


def _initialise(node, param, read_only: bool):
    """Give a typed, not-overridden parameter its default (declared by type only, because an
    empty-list default would be typed BYTE_ARRAY). The public setter refuses read-only
    parameters, so those take the setter rclpy's own declaration uses."""
    if read_only:   # rclpy's declaration path: the parameter's own descriptor, no read-only check
        result = set_ignoring_read_only(node, param)
        if not result.successful:
            raise ValueError(f'parameter {param.name}: {result.reason}')
    else:
        result = node.set_parameters([param])[0]
        if not result.successful:
            raise ValueError(f'parameter {param.name}: {result.reason}')


class Parameters:
    """The declared parameters of one node, their current values, and run-time validation.

    ``prepare(changes: dict, values: dict)`` (optional) is called with the validated changes and
    all the values they would give; it raises ValueError (the reason) to refuse them, or returns
    a callable that applies them once rclpy has stored them (or None when nothing needs doing).
    """

    def __init__(self, node, specs, prepare=None):
        self.node, self.specs, self.prepare = node, {}, prepare
        self.values = {}
        self.declare(specs)
        self._apply = None
        node.add_on_set_parameters_callback(self._on_set)
        node.add_post_set_parameters_callback(self._on_done)

    def declare(self, specs):
        """Declare more parameters (``specs``: Param s), validated as at start-up (ValueError
        with the reason): e.g. those only known once a parameter's modules are imported."""
        specs = list(specs)
        self.specs.update({s.name: s for s in specs})
        self._declaring = True          # their defaults are set below: not a run-time change
        try:
            self._declare(specs)
        finally:
            self._declaring = False

    def _declare(self, specs):
        for s in specs:
            rtype = TYPES[s.kind][0]
            try:
                p = self.node.declare_parameter(s.name, rtype, s.descriptor())
            except ParameterException as exc:
                hint = ''
                if s.kind == 'string':      # -p name:=off / :=1 / :=yes arrive typed as YAML
                    hint = (f'; a value the command line reads as YAML (off, on, yes, no, a '
                            f'number) needs quotes there: {s.name}:="\'VALUE\'"')
                elif s.kind in ('double', 'double_array'):   # YAML reads 0 and 1 as integers
                    v = str(exc).split("to '", 1)[-1].split("'", 1)[0]
                    v = v if v.lstrip('-').isdigit() else '0'
                    hint = f'; write a whole number with a decimal point ({v}.0, not {v})'
                raise ValueError(f'parameter {s.name}: {exc} ({s.kind}'
                                 + (f'; {s.constraints()}' if s.constraints() else '')
                                 + hint + ')') from exc
            value = s.default if p.type_ == Parameter.Type.NOT_SET else p.value
            value = list(value) if TYPES[s.kind][2] else value
            if TYPES[s.kind][1] is float:
                value = [float(v) for v in value] if TYPES[s.kind][2] else float(value)
            why = s.validate(value)
            if why:
                raise ValueError(f'parameter {why}')
            if p.type_ == Parameter.Type.NOT_SET:
                _initialise(self.node, Parameter(s.name, rtype, value), s.read_only)
            self.values[s.name] = value

    def __getitem__(self, name):
        return self.values[name]

    def _on_set(self, params) -> SetParametersResult:
        if self._declaring:
            return SetParametersResult(successful=True)
        changes = {}
        for p in params:
            s = self.specs.get(p.name)
            if s is None:        # not ours (e.g. use_sim_time, qos overrides): rclpy decides
                continue
            if s.read_only:
                return SetParametersResult(successful=False,
                                           reason=f'{s.name} is read-only (set it at start-up)')
            value = p.value
            if TYPES[s.kind][2] and value is not None:
                value = list(value)
            if p.type_ == Parameter.Type.NOT_SET:
                return SetParametersResult(successful=False, reason=f'{s.name} cannot be unset')
            why = s.validate(value)
            if why:
                return SetParametersResult(successful=False, reason=why)
            changes[s.name] = value
        if not changes:
            return SetParametersResult(successful=True)
        self._apply = None
        if self.prepare is not None:
            try:
                self._apply = self.prepare(changes, {**self.values, **changes})
            except (ValueError, TypeError, OSError) as exc:
                return SetParametersResult(successful=False, reason=str(exc))
        self._pending = changes
        return SetParametersResult(successful=True)

    def _on_done(self, params):
        if self._declaring:
            return
        pending, self._pending = getattr(self, '_pending', None), None
        if not pending:
            return
        self.values.update(pending)
        apply, self._apply = self._apply, None
        if apply is not None:
            apply()

    def markdown_rows(self):
        """(name, type, default, range/choices, run-time, description) of every parameter."""
        return markdown_rows(self.specs.values())


def markdown_rows(specs):
    """(name, type, default, range/choices, run-time, description) of each Param."""
    return [(s.name, s.kind, repr(s.default), s.constraints() or '-',
             'no' if s.read_only else 'yes',
             s.description + (f' [{s.unit}]' if s.unit else '')) for s in specs]


def markdown_table(specs) -> str:
    """The README table of a node's parameters (a test keeps the README equal to it)."""
    lines = ['| parameter | type | default | range / choices | run time | meaning |',
             '|---|---|---|---|---|---|']
    for name, kind, default, rng, runtime, text in markdown_rows(specs):
        lines.append(f'| `{name}` | {kind} | `{default}` | {rng} | {runtime} | {text} |')
    return '\n'.join(lines)

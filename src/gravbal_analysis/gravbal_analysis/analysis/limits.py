"""The documented ranges of the four services' numeric fields, and the checks that enforce them.

One place for every request limit and every reply range (the ``.srv`` comments in
``src/gravbal_msgs/srv`` state the same numbers; a test compares them):

* ``check_request(service, **values)`` refuses a request whose numeric field is not finite or
  outside its range (RequestError naming the field and the allowed range). The checks that
  depend on the robot (how many joints, which mechanisms, the region's axes) stay with the
  robot and the analyser, which call this first.
* ``check_reply(service, reply)`` is run on every reply before it is sent with success=true:
  it returns the first field that is not finite or outside its documented range (or None).
  The analyser node answers success=false with that message instead of sending it.

The limits, and why:

* ``MAX_YEARS`` = 100 years of service for every service (the ageing model tends to 10 times its
  final error; the wear model is linear in time and meaningless long before).
* ``MAX_RELATIVE_LENGTH_ERROR`` = 0.1: the kinematic error model (Cheng eqs. 33-49) perturbs
  the geometry; a wearing link that lost more than 10 % of its length is outside it, and the
  request is refused with the number of years this mechanism's wear ratios allow.
* ``MAX_JOINT_ANGLE`` = 1000 rad (positions and region bounds): beyond it an angle is not known
  to better than about 1e-13 rad and the posture it names is arbitrary.
* ``MAX_JOINT_SPEED`` = 1000 rad/s: far above any arm; the velocity terms then already exceed
  every actuator, and the radius is 0, long before this.
* ``MAX_PAYLOAD`` = 10000 kg at the end point: far above what any of these arms holds (the
  PUMA's capacity is tens of kg, the Delta's a few hundred); the torques then exceed every
  actuator and the radii and capacities are 0 long before this, while every number stays finite.
* ``NEAR_SINGULAR`` = 0.01: the deterioration rate DR = (r_i - r_e)/r_i (eq. 50) is a ratio of
  two radii that both vanish at a singular posture, where the kinematic errors move the
  singularity itself: at 1e-7 rad from the PUMA's elbow singularity, DR after 12 years is about
  -2e4. DR (and DR_w, eq. 51) is answered only where the Hadamard ratio of the as-built
  end-point Jacobian, |det J| / prod_i ||J e_i|| (0 at a singularity, 1 for orthogonal columns),
  is at least NEAR_SINGULAR (about 4 mrad from the PUMA's elbow singularity); closer postures
  with service_years > 0 are refused. As-built answers (service_years = 0) are not affected:
  MR (eq. 31) has a finite limit there, both radii vanish together.
* DR itself is reported in [-1, 1]: DR = 1 is r_e = 0; DR < -1 would mean the errors more than
  doubled the radius, which only happens where r_i is close to 0 (near a singular posture, or
  where the actuators can barely hold the arm) and is not a rate of deterioration.
"""
from __future__ import annotations

import array
import math
from dataclasses import dataclass

import numpy as np

from ..core.errors import RequestError, echo as shown
from ..core.vec3 import hadamard_ratio_3

__all__ = ['MAX_YEARS', 'MAX_RELATIVE_LENGTH_ERROR', 'MAX_JOINT_ANGLE', 'MAX_JOINT_SPEED',
           'MAX_PAYLOAD', 'MAX_POINTS', 'NEAR_SINGULAR', 'Range', 'REQUESTS', 'REPLIES',
           'WORKSPACE_MAPS', 'WORKSPACE_ELASTIC_MAPS', 'check_request',
           'check_reply', 'hadamard_ratio', 'shown']

MAX_YEARS = 100.0
MAX_RELATIVE_LENGTH_ERROR = 0.1
MAX_JOINT_ANGLE = 1000.0
MAX_JOINT_SPEED = 1000.0
MAX_PAYLOAD = 10000.0
#: largest number of postures one request may evaluate (grid points, times the error-sign
#: combinations when service_years > 0)
MAX_POINTS = 10 ** 6
NEAR_SINGULAR = 0.01


def _num(x: float) -> str:
    if math.isinf(x):
        return 'inf' if x > 0 else '-inf'
    return f'{x:g}'


_SCALARS = (float, int, np.float64)
_SEQUENCES = (list, tuple, array.array)


@dataclass(frozen=True)
class Range:
    """lo <= value <= hi (an open end when ``open_lo``/``open_hi``), finite, for a number or each
    element of an array. ``text`` is how the .srv comment states it."""

    lo: float = -math.inf
    hi: float = math.inf
    unit: str = ''
    open_lo: bool = False
    open_hi: bool = False

    @property
    def text(self) -> str:
        if self.lo == -math.inf and self.hi == math.inf:
            return 'finite'
        lo = '(' if self.open_lo or self.lo == -math.inf else '['
        hi = ')' if self.open_hi or self.hi == math.inf else ']'
        return f'range {lo}{_num(self.lo)}, {_num(self.hi)}{hi}'

    def allows(self, x: float) -> bool:
        """The same test as :meth:`why` for one Python float (no array built)."""
        return (math.isfinite(x)
                and (x > self.lo if self.open_lo else x >= self.lo)
                and (x < self.hi if self.open_hi else x <= self.hi))

    def why(self, name: str, value) -> str | None:
        """None when every element is allowed, else the reason naming ``name``."""
        # a number or a flat sequence of numbers (what a reply's fields hold) is checked in
        # Python floats; anything else, and every refusal's message, goes through numpy below
        if type(value) in _SCALARS:
            if self.allows(float(value)):
                return None
        elif type(value) in _SEQUENCES and all(type(x) in _SCALARS and self.allows(float(x))
                                                for x in value):
            return None
        elif (type(value) is np.ndarray and value.dtype.char == 'd'
              and all(map(self.allows, value.ravel().tolist()))):
            return None                         # a float64 array (a checked position)
        try:
            v = np.asarray(value, float).ravel()
        except (TypeError, ValueError):
            return f'{name}: expected numbers, got {shown(value)}'
        bad = ~np.isfinite(v)
        if self.lo > -math.inf:
            bad |= (v <= self.lo) if self.open_lo else (v < self.lo)
        if self.hi < math.inf:
            bad |= (v >= self.hi) if self.open_hi else (v > self.hi)
        if not bad.any():
            return None
        first = float(v[np.argmax(bad)])
        first = int(first) if first.is_integer() and abs(first) < 2 ** 53 else first
        unit = f' {self.unit}' if self.unit else ''
        allowed = (f'the allowed {self.text}{unit}' if self.text != 'finite'
                   else 'a finite number is required')
        if not math.isfinite(first):
            return f'{name}: {shown(first)} is not a finite number ({allowed})'
        return f'{name}: {shown(first)} is outside {allowed}'


_RADIUS = Range(0.0, unit='m/s^2')
_TORQUE = Range(unit='N*m')
_MR = Range(-1.0)
_DR = Range(-1.0, 1.0)
_YEARS = Range(0.0, MAX_YEARS, 'years')
_ANGLE_DEG = Range(0.0, 180.0, 'deg')
_LENGTH = Range(0.0, unit='m')
_PAYLOAD = Range(0.0, MAX_PAYLOAD, 'kg')
_FORCE = Range(0.0, unit='N')
_MASS = Range(0.0, unit='kg')
_WEIGHT = Range(unit='N')
_ELASTIC = Range(unit='m, rad')
_ELASTIC_MAX = Range(0.0, unit='m, rad')

#: request field -> Range (the numeric fields; strings are checked by the robot and analyser)
REQUESTS = {
    'EvaluatePosture': {
        'position': Range(-MAX_JOINT_ANGLE, MAX_JOINT_ANGLE, 'rad'),
        'velocity': Range(-MAX_JOINT_SPEED, MAX_JOINT_SPEED, 'rad/s'),
        'service_years': _YEARS,
        'payload': _PAYLOAD,
    },
    'EvaluateWorkspace': {
        'service_years': _YEARS,
        'lower': Range(-MAX_JOINT_ANGLE, MAX_JOINT_ANGLE, 'rad'),
        'upper': Range(-MAX_JOINT_ANGLE, MAX_JOINT_ANGLE, 'rad'),
        'samples': Range(1, MAX_POINTS),
        'payload': _PAYLOAD,
    },
    'ProjectServiceLife': {
        'years': Range(1.0, MAX_YEARS, 'years'),
    },
    'DesignBalancer': {},
}

#: reply field -> Range, checked on every success reply
REPLIES = {
    'EvaluatePosture': {
        'acceleration_radius': _RADIUS,
        'acceleration_radius_as_built': _RADIUS,
        'acceleration_radius_unbalanced': _RADIUS,
        'maneuverability_ratio': _MR,
        'deterioration_rate': _DR,
        'gravity_torque': _TORQUE,
        'residual_torque': _TORQUE,
        'compensation_torque': _TORQUE,
        'angular_error_deg': _ANGLE_DEG,
        'length_error': _LENGTH,
        'end_point_position': Range(unit='m'),
        'generalized_weight': _WEIGHT,
        'generalized_weight_residual': _WEIGHT,
        'force_radius': _FORCE,
        'force_radius_unbalanced': _FORCE,
        'payload_capacity': _MASS,
        'payload_capacity_unbalanced': _MASS,
        'elastic_displacement': _ELASTIC,
        'elastic_displacement_unbalanced': _ELASTIC,
    },
    'EvaluateWorkspace': {
        'maneuverability_ratio_mean': _MR,
        'deterioration_rate_mean': _DR,
        'acceleration_radius': _RADIUS,
        'acceleration_radius_unbalanced': _RADIUS,
        'shape': Range(1, MAX_POINTS),
        'force_radius_mean': _FORCE,
        'force_radius_unbalanced_mean': _FORCE,
        'payload_capacity_mean': _MASS,
        'payload_capacity_unbalanced_mean': _MASS,
        'force_radius': _FORCE,
        'force_radius_unbalanced': _FORCE,
        'payload_capacity': _MASS,
        'payload_capacity_unbalanced': _MASS,
        'elastic_displacement': _ELASTIC,
        'elastic_displacement_unbalanced': _ELASTIC,
        'elastic_displacement_max': _ELASTIC_MAX,
        'elastic_displacement_unbalanced_max': _ELASTIC_MAX,
    },
    'ProjectServiceLife': {
        'year': Range(1.0, MAX_YEARS, 'years'),
        'angular_error_deg': _ANGLE_DEG,
        'length_error': _LENGTH,
        'deterioration_rate_mean': _DR,
        'failure_year': Range(-1.0, MAX_YEARS, 'years'),
        'maintenance_interval_years': Range(0.0, unit='years', open_lo=True),
    },
    'DesignBalancer': {
        'parameter_values': Range(),
    },
}


#: the workspace reply's arrays with one value per grid point
WORKSPACE_MAPS = ('acceleration_radius', 'acceleration_radius_unbalanced', 'force_radius',
                  'force_radius_unbalanced', 'payload_capacity', 'payload_capacity_unbalanced',
                  'inside')
#: the workspace reply's arrays with six values per grid point, or none (no stiffness model)
WORKSPACE_ELASTIC_MAPS = ('elastic_displacement', 'elastic_displacement_unbalanced')


def check_request(service: str, **values):
    """RequestError naming the first numeric field of ``service`` outside its range; fields not
    given are not checked."""
    for name, value in values.items():
        why = REQUESTS[service][name].why(name, value)
        if why:
            raise RequestError(why)


def check_reply(service: str, reply) -> str | None:
    """The reason ``reply`` (any object with the reply's fields) may not be sent as a success,
    or None. Also checks that the workspace arrays have the shape's size."""
    for name, rng in REPLIES[service].items():
        value = getattr(reply, name)
        kind = type(value)
        # what a reply holds (Python floats, float64 arrays) passes here without ``why``'s
        # checks of element types; anything else, and every refusal, is ``why``'s
        if kind is float:
            if rng.allows(value):
                continue
        elif kind is array.array and value.typecode == 'd':
            if all(map(rng.allows, value)):
                continue
        why = rng.why(name, value)
        if why:
            return f'the reply is not meaningful: {why}'
    if service == 'EvaluateWorkspace':
        size = math.prod(int(s) for s in reply.shape)
        sizes = {name: (size,) for name in WORKSPACE_MAPS}
        sizes.update({name: (0, 6 * size) for name in WORKSPACE_ELASTIC_MAPS})
        sizes.update({f'{name}_max': (0, 6) for name in WORKSPACE_ELASTIC_MAPS})
    elif service == 'EvaluatePosture':
        sizes = {'generalized_weight': (3,), 'generalized_weight_residual': (3,),
                 'elastic_displacement': (0, 6), 'elastic_displacement_unbalanced': (0, 6)}
    else:
        sizes = {}
    for name, allowed in sizes.items():
        n = len(getattr(reply, name))
        if n not in allowed:
            grid = f' for a grid of {size}' if service == 'EvaluateWorkspace' else ''
            return (f'the reply is not meaningful: {name} has {n} values{grid} (expected '
                    f'{" or ".join(map(str, allowed))})')
    return None


def hadamard_ratio(J) -> np.ndarray:
    """|det J| / prod of the column norms of each (N, n, n) Jacobian: 0 at a singular posture, 1
    for orthogonal columns (the measure core.acceleration_radius flags singular below 1e-8)."""
    J = np.asarray(J, float)
    if J.shape == (1, 3, 3):                 # one request: the same ratio in Python floats
        h = hadamard_ratio_3(J[0].tolist())
        return np.array([h if math.isfinite(h) else 0.0])
    with np.errstate(divide='ignore', invalid='ignore', over='ignore'):
        h = np.abs(np.linalg.det(J)) / np.prod(np.linalg.norm(J, axis=1), axis=1)
    return np.where(np.isfinite(h), h, 0.0)

"""Posture analysis: acceleration radius with and without a balancer, maneuverability ratio.

``Analyzer`` holds one robot's model and its balancers; ``evaluate`` takes many postures at once
(arrays in, arrays out) and returns, per posture,

* r_o: acceleration radius of the unbalanced arm (Cheng eqs. 12-30),
* r_i: the same with the mechanism fitted, as built (eqs. 54, 57),
* MR_p = (r_i - r_o) / r_o (eq. 31),
* g(q), the residual and compensation torques (N m).

``evaluate_posture`` is the checked, single-posture entry point the ROS service wraps: every bad
input raises ``RequestError`` with a message naming the problem.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .acceleration_radius import BOUNDS
from .arm_model import ArmModel
from .balancer import (DESIGNS, MECHANISMS, BalancedArm, RadiusResult, balanced_radius,
                       design_balancer)
from .errors import RequestError
from .robot_description import load_description

__all__ = ['RequestError', 'RadiusResult', 'PostureReport', 'Analyzer', 'balanced_radius',
           'evaluate_posture',
           'design_parameters', 'check_request', 'make_analyzer', 'maneuverability_ratio']


@dataclass
class PostureReport:
    robot: str
    mechanism: str
    design: str
    bound: str
    acceleration_radius: float
    acceleration_radius_as_built: float
    acceleration_radius_unbalanced: float
    maneuverability_ratio: float
    deterioration_rate: float
    gravity_torque: list
    residual_torque: list
    compensation_torque: list
    singular: bool
    message: str


def maneuverability_ratio(r_balanced, r_unbalanced):
    """Eq. 31: (r_g - r_o) / r_o; 0 where r_o = 0 (singular posture)."""
    r_balanced = np.asarray(r_balanced, float)
    r_unbalanced = np.asarray(r_unbalanced, float)
    with np.errstate(divide='ignore', invalid='ignore'):
        mr = (r_balanced - r_unbalanced) / r_unbalanced
    return np.where(r_unbalanced > 0.0, mr, 0.0)


class Analyzer:
    """One robot and its balancers (sized once, on first use)."""

    def __init__(self, robot: str = 'puma560', design: str = 'physical', counterweight_distances=None):
        if design not in DESIGNS:
            raise RequestError(f'unknown design {design!r}: use one of {", ".join(DESIGNS)}')
        desc = load_description(robot)
        if counterweight_distances:
            d = [float(x) for x in counterweight_distances]
            n = len(desc.balancing['joints'])
            if len(d) != n or not all(math.isfinite(x) and x > 0 for x in d):
                raise RequestError(f'counterweight_distances needs {n} positive numbers, got {d}')
            desc.balancing['counterweight']['distance'] = d
        self.desc = desc
        self.design = design
        self.base = ArmModel(desc)
        self._balanced = {}

    @property
    def robot(self) -> str:
        return self.desc.name

    def balanced(self, mechanism: str, design: str | None = None) -> BalancedArm:
        key = (mechanism, design or self.design)
        if key not in self._balanced:
            try:
                self._balanced[key] = BalancedArm(self.base, design_balancer(self.base, *key))
            except ValueError as exc:
                raise RequestError(str(exc)) from exc
        return self._balanced[key]

    def radius(self, mechanism: str, Q, V=None, bound: str = 'ellipsoid',
               design: str | None = None) -> RadiusResult:
        """Acceleration radius of the arm with ``mechanism`` fitted, for every posture."""
        if bound not in BOUNDS:
            raise RequestError(f'unknown torque_bound {bound!r}: use one of {", ".join(BOUNDS)}')
        return balanced_radius(self.balanced(mechanism, design), Q, V, bound)

    def evaluate(self, mechanism: str, Q, V=None, bound: str = 'ellipsoid'):
        """(r_o, r_i, MR_p, balanced RadiusResult) for every posture."""
        ro = self.radius('none', Q, V, bound)
        ri = self.radius(mechanism, Q, V, bound) if mechanism != 'none' else ro
        return ro.radius, ri.radius, maneuverability_ratio(ri.radius, ro.radius), ri

    def design_parameters(self, mechanism: str) -> list:
        """(name, value, unit) of both designs of ``mechanism`` (physical first)."""
        if mechanism not in MECHANISMS:
            raise RequestError(f'unknown mechanism {mechanism!r} for {self.robot}: '
                               f'use one of {", ".join(MECHANISMS)}')
        return [p for d in DESIGNS for p in self.balanced(mechanism, d).design.parameters]

    def report(self, mechanism: str, position, velocity=(), service_years: float = 0.0,
               torque_bound: str = '') -> PostureReport:
        """One posture, checked: every bad input raises RequestError naming the problem."""
        bound = check_request(mechanism, MECHANISMS, service_years, torque_bound, self.robot)
        if service_years > 0:
            raise RequestError('service_years > 0 needs the error and wear model, which this '
                               'version does not have yet: use service_years = 0 (as built)')
        q = self.check_posture(position, 'position')
        v = self.check_posture(velocity, 'velocity', allow_empty=True)
        ro, ri, mr, res = self.evaluate(mechanism, q[None], None if v is None else v[None], bound)
        singular = bool(res.singular[0])
        msg = ('singular posture: the end point cannot accelerate in every direction, radii are 0'
               if singular else 'ok')
        if not singular and ri[0] == 0.0:
            msg = 'the actuators cannot hold the arm in this posture: acceleration radius 0'
        grav = res.gravity[0]
        return PostureReport(
            robot=self.robot, mechanism=mechanism, design=self.design, bound=bound,
            acceleration_radius=float(ri[0]), acceleration_radius_as_built=float(ri[0]),
            acceleration_radius_unbalanced=float(ro[0]), maneuverability_ratio=float(mr[0]),
            deterioration_rate=0.0, gravity_torque=grav.tolist(),
            residual_torque=res.residual[0].tolist(),
            compensation_torque=(grav - res.residual[0]).tolist(), singular=singular, message=msg)

    def check_posture(self, values, what: str, allow_empty: bool = False) -> np.ndarray:
        v = np.asarray(list(values), float)
        n = self.base.nq
        if allow_empty and v.size == 0:
            return None
        if v.shape != (n,):
            raise RequestError(f'{what}: {self.robot} needs {n} values '
                               f'({", ".join(self.desc.joint_names)}), got {v.size}')
        if not np.all(np.isfinite(v)):
            raise RequestError(f'{what} must be finite numbers, got {v.tolist()}')
        return v


def make_analyzer(robot: str, design: str = 'physical', counterweight_distances=None):
    """The analyser for a robot description (by name or path)."""
    return Analyzer(robot, design, counterweight_distances)


def evaluate_posture(analyzers: dict, robot: str, mechanism: str, position, velocity=(),
                     service_years: float = 0.0, torque_bound: str = '') -> PostureReport:
    """Checked single-posture evaluation (the /evaluate_posture service's core).

    ``analyzers`` maps robot names to analysers (``Analyzer`` for serial arms, or any object
    with the same ``report`` and ``design_parameters`` methods).
    """
    return _analyzer(analyzers, robot).report(mechanism, position, velocity, service_years,
                                              torque_bound)


def design_parameters(analyzers: dict, robot: str, mechanism: str) -> list:
    """(name, value, unit) of every design of ``mechanism`` (the /design_balancer core)."""
    return _analyzer(analyzers, robot).design_parameters(mechanism)


def _analyzer(analyzers, robot):
    if robot not in analyzers:
        raise RequestError(f'unknown robot {robot!r}: this analyser serves {", ".join(analyzers)}')
    return analyzers[robot]


def check_request(mechanism: str, mechanisms, service_years: float, torque_bound: str,
                  robot: str) -> str:
    """Common checks of a posture request; returns the torque bound to use."""
    if mechanism not in mechanisms:
        raise RequestError(f'unknown mechanism {mechanism!r} for {robot}: '
                           f'use one of {", ".join(mechanisms)}')
    bound = torque_bound or 'ellipsoid'
    if bound not in BOUNDS:
        raise RequestError(f'unknown torque_bound {torque_bound!r}: use one of {", ".join(BOUNDS)}')
    if not math.isfinite(service_years) or service_years < 0:
        raise RequestError(f'service_years must be a finite number >= 0, got {service_years}')
    return bound

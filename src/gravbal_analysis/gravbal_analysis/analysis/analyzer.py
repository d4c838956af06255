"""Posture analysis: acceleration radius with and without a balancer, maneuverability ratio.

``Analyzer`` holds one robot's model and its balancers; ``evaluate`` takes many postures at once
(arrays in, arrays out) and returns, per posture,

* r_o: acceleration radius of the unbalanced arm (Cheng eqs. 12-30),
* r_i: the same with the mechanism fitted, as built (eqs. 54, 57),
* MR_p = (r_i - r_o) / r_o (eq. 31),
* g(q), the residual and compensation torques (N m),

and, after t years of service, r_e and the deterioration rate (eq. 50, :mod:`deterioration`).
``workspace`` and ``service_life`` give the region means (eqs. 32, 51) and the service-life
projection (ch. IV). The checked entry points the ROS services wrap are in :mod:`.requests`.
"""
from __future__ import annotations

import math

import numpy as np

from ..core.acceleration_radius import BOUNDS
from ..core.errors import RequestError, check_mechanism, check_values
from ..mechanisms.balancer import (DESIGNS, MECHANISMS, BalancedArm, RadiusResult,
                                   balanced_radius, design_balancer)
from ..models.description import load_description
from ..models.serial_arm import ArmModel
from . import wear
from .deterioration import (METHODS, ageing_state, deterioration_rate, error_state,
                            sign_vectors)
from .error_model import perturbed_arm
from .report import PostureReport, check_request, maneuverability_ratio
from .service_life import project_service_life
from .workspace import default_region, evaluate_region, grid, make_region

__all__ = ['Analyzer']


class Analyzer:
    """One robot and its balancers (sized once, on first use)."""

    def __init__(self, robot: str = 'puma560', design: str = 'physical', counterweight_distances=None,
                 error_signs='positive', deterioration_method: str = 'exact',
                 wear_ratio_override=None):
        """``error_signs``/``deterioration_method``: see :mod:`deterioration`;
        ``wear_ratio_override``: {mechanism: [ratio per wearing link]} replacing the joint-force
        model's (or, for the thesis parallelograms, Table 1's) wear ratios."""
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
        self._wear_ratios = {}
        self.deterioration_method = deterioration_method
        if deterioration_method not in METHODS:
            raise RequestError(f'unknown deterioration_method {deterioration_method!r}: '
                               f'use one of {", ".join(METHODS)}')
        sign_vectors(desc, error_signs)           # checks the option
        self.error_signs = error_signs
        n_links = len(desc.error_model.get('wear', {}).get('links', []))
        self.wear_ratio_override = {}
        for mech, r in (wear_ratio_override or {}).items():
            r = [float(x) for x in r]
            if not r:
                continue
            if len(r) != n_links or not all(math.isfinite(x) and x > 0 for x in r):
                raise RequestError(f'{mech} wear ratio override needs {n_links} positive numbers, '
                                   f'got {r}')
            self.wear_ratio_override[mech] = r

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

    def wear_ratios(self, mechanism: str) -> list:
        """Joint-wear ratio of each wearing link against the unbalanced arm (Archard, eq. 58).

        Override if given; else the thesis parallelograms take Table 1's implied ratios (no
        joint-force model reproduces them), and everything else the joint-force model of
        :mod:`wear` averaged over the default analysis region.
        """
        if mechanism in self.wear_ratio_override:
            return list(self.wear_ratio_override[mechanism])
        wl = self.desc.error_model['wear']
        if mechanism == 'none':
            return [1.0] * len(wl['links'])
        if mechanism == 'parallelogram' and self.design == 'thesis':
            return [float(x) for x in wl['table1_parallelogram_ratio']]
        return self.model_wear_ratios(mechanism)

    def model_wear_ratios(self, mechanism: str, design: str | None = None) -> list:
        """The joint-force model's wear ratios (mean normal force over the default region)."""
        key = (mechanism, design or self.design)
        if key not in self._wear_ratios:
            Q = grid(self.desc, default_region(self.desc))
            links = self.desc.error_model['wear']['links']
            self._wear_ratios[key] = [
                wear.wear_ratio(self.balanced(mechanism, design), self.balanced('none'), Q,
                                lk['joint']) for lk in links]
        return list(self._wear_ratios[key])

    def design_parameters(self, mechanism: str) -> list:
        """(name, value, unit) of both designs of ``mechanism`` (physical first)."""
        check_mechanism(mechanism, MECHANISMS, self.robot)
        return [p for d in DESIGNS for p in self.balanced(mechanism, d).design.parameters]

    def report(self, mechanism: str, position, velocity=(), service_years: float = 0.0,
               torque_bound: str = '') -> PostureReport:
        """One posture, checked: every bad input raises RequestError naming the problem."""
        bound = check_request(mechanism, MECHANISMS, service_years, torque_bound, self.robot)
        q = self.check_posture(position, 'position')
        v = self.check_posture(velocity, 'velocity', allow_empty=True)
        ro, ri, mr, res = self.evaluate(mechanism, q[None], None if v is None else v[None], bound)
        singular = bool(res.singular[0])
        msg = ('singular posture: the end point cannot accelerate in every direction, radii are 0'
               if singular else 'ok')
        if not singular and ri[0] == 0.0:
            msg = 'the actuators cannot hold the arm in this posture: acceleration radius 0'
        grav = res.gravity[0]
        r_e, dr, residual = ri[0], 0.0, res.residual[0]
        state = ageing_state(self.desc, service_years, self.wear_ratios(mechanism))
        if service_years > 0:
            d, _, re_, used = deterioration_rate(
                self.balanced(mechanism), q[None], state, None if v is None else v[None], bound,
                self.error_signs, self.deterioration_method)
            r_e, dr = re_[0], d[0]
            E = error_state(self.desc, state, used[0])
            aged = BalancedArm(perturbed_arm(self.base, E), self.balanced(mechanism).design)
            residual = aged.residual_torque(q[None])[0]
        return PostureReport(
            robot=self.robot, mechanism=mechanism, design=self.design, bound=bound,
            acceleration_radius=float(r_e), acceleration_radius_as_built=float(ri[0]),
            acceleration_radius_unbalanced=float(ro[0]), maneuverability_ratio=float(mr[0]),
            deterioration_rate=float(dr), gravity_torque=grav.tolist(),
            residual_torque=residual.tolist(),
            compensation_torque=(grav - residual).tolist(), singular=singular, message=msg,
            angular_error_deg=state.angular_error_deg, length_error=list(state.length_error))

    def workspace(self, mechanism: str, service_years: float = 0.0, torque_bound: str = '',
                  lower=(), upper=(), samples=()) -> tuple:
        """Checked workspace evaluation (eqs. 32, 51): (Region, evaluate_region result)."""
        bound = check_request(mechanism, MECHANISMS, service_years, torque_bound, self.robot)
        region = make_region(self.desc, lower, upper, samples)
        return region, evaluate_region(self, mechanism, region, service_years, bound,
                                       self.error_signs, self.deterioration_method)

    def service_life(self, mechanism: str, years: float):
        """Checked service-life projection over the default region (ch. IV, sec. 5.4)."""
        check_request(mechanism, MECHANISMS, 0.0, '', self.robot)
        return project_service_life(self, mechanism, years, default_region(self.desc),
                                    'ellipsoid', self.error_signs, self.deterioration_method)

    def check_posture(self, values, what: str, allow_empty: bool = False) -> np.ndarray:
        return check_values(values, self.desc.joint_names, what, self.robot, allow_empty)

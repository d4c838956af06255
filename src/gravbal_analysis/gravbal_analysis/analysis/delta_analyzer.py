"""Posture analysis of the Delta with its pantograph (the Delta's counterpart of ``Analyzer``).

``DeltaAnalyzer`` has the interface of :class:`analysis.Analyzer` (``robot``, ``report``,
``design_parameters``), so /evaluate_posture and /design_balancer serve robot "delta" through the
same node code. Mechanisms: "none" and "pantograph" (a constant vertical force on the platform).
Designs: "physical", the force of eq. 12 over the data file's workspace with the modelled masses,
and "thesis", the paper's printed F = 931 N (sec. 3.1).

Acceleration radius of the platform (the Delta analogue of Cheng's eqs. 12-31, defined in
docs/delta.md): with the lumped-mass dynamics tau = M thdd + c + tau_st and Pdd = J thdd + Jd thd,
the torque that gives the platform an acceleration a is L^-1 tau = W a + h,
W = L^-1 M J^-1, h = L^-1 (c + tau_st - M J^-1 Jd thd), exactly as for the PUMA
(:func:`acceleration_radius.torque_map`). r_o uses the unbalanced holding torque tau_st; r_i the
residual tau_st - J^T (0, 0, F). The ideal pantograph adds no inertia, so M is the same in both
and MR = (r_i - r_o) / r_o measures what removing the weight gives back to the dynamics.
"""
from __future__ import annotations

import numpy as np

from ..core.acceleration_radius import acceleration_radius, torque_map
from ..core.errors import RequestError, check_mechanism, check_values
from ..mechanisms.balancer import DESIGNS
from ..mechanisms.pantograph import Workspace, static_study
from ..models.delta import DeltaModel
from ..models.description import load_description
from .report import PostureReport, check_request, maneuverability_ratio

__all__ = ['MECHANISMS', 'DeltaAnalyzer']

MECHANISMS = ('none', 'pantograph')


class DeltaAnalyzer:
    """One Delta robot and its pantograph force (sized once, at construction).

    ``robot``: a description name or path (``kind: delta``) or a loaded DeltaDescription.
    ``counterweight_distances`` is accepted for the node's uniform construction and ignored
    (the Delta has no counterweights).
    """

    def __init__(self, robot='delta', design: str = 'physical', counterweight_distances=None):
        if design not in DESIGNS:
            raise RequestError(f'unknown design {design!r}: use one of {", ".join(DESIGNS)}')
        desc = load_description(robot) if isinstance(robot, str) else robot
        if getattr(desc, 'kind', '') != 'delta':
            raise RequestError(f'{desc.name} is not a Delta description (kind: delta)')
        self.desc = desc
        self.design = design
        self.model = DeltaModel(desc)
        self.force_workspace = Workspace.from_dict(desc.workspace)
        self.study = static_study(self.model, self.force_workspace)
        self.thesis_force = float(desc.paper.get('platform_force', self.study.force))

    @property
    def robot(self) -> str:
        return self.desc.name

    def platform_force(self, mechanism: str = 'pantograph', design: str | None = None) -> float:
        """F (N) of the mechanism in the given design (0 for 'none')."""
        if mechanism == 'none':
            return 0.0
        return self.study.force if (design or self.design) == 'physical' else self.thesis_force

    def evaluate(self, mechanism: str, theta, thetad=None, bound: str = 'ellipsoid'):
        """Batched: (r_o, r_i, MR, tau_st, residual, P) for actuated angles theta (N, 3).

        Unreachable or singular postures raise (RequestError subclasses of delta.py)."""
        m = self.model
        theta = np.atleast_2d(np.asarray(theta, float))
        P = m.forward_kinematics(theta)
        J = m.jacobian(theta, P)
        M = m.mass_matrix(theta, P, J=J)
        tau = m.static_torque(theta, P)
        residual = tau - J[:, 2, :] * self.platform_force(mechanism)
        c = jdqd = None
        if thetad is not None:
            thetad = np.atleast_2d(np.asarray(thetad, float))
            jdqd = m.jdqd(theta, thetad, P, J)
            c = m.velocity_torque(theta, thetad, P, J, jdqd)
        radii = []
        for static in (tau, residual):
            W, h, _ = torque_map(M, J, static, velocity_terms=c, jdqd=jdqd, limits=m.limits)
            radii.append(acceleration_radius(W, h, bound))
        ro, ri = radii
        return ro, ri, maneuverability_ratio(ri, ro), tau, residual, P

    def report(self, mechanism: str, position, velocity=(), service_years: float = 0.0,
               torque_bound: str = '') -> PostureReport:
        """One posture (position = the three actuated angles, rad), checked: every bad input
        raises RequestError naming the problem."""
        bound = check_request(mechanism, MECHANISMS, service_years, torque_bound, self.robot)
        if service_years > 0:
            raise RequestError('service_years > 0: gravbal has no error and wear model for the '
                               'Delta; use service_years = 0 (as built)')
        names = self.desc.joint_names
        q = check_values(position, names, 'position', self.robot)
        v = check_values(velocity, names, 'velocity', self.robot, allow_empty=True)
        ro, ri, mr, tau, res, P = self.evaluate(mechanism, q[None],
                                                None if v is None else v[None], bound)
        F = self.platform_force(mechanism)
        msg = (f'ok: platform at ({P[0, 0]:.4f}, {P[0, 1]:.4f}, {P[0, 2]:.4f}) m, '
               f'vertical force {F:.1f} N')
        if ri[0] == 0.0:
            msg = 'the actuators cannot hold the robot in this posture: acceleration radius 0'
        return PostureReport(
            robot=self.robot, mechanism=mechanism, design=self.design, bound=bound,
            acceleration_radius=float(ri[0]), acceleration_radius_as_built=float(ri[0]),
            acceleration_radius_unbalanced=float(ro[0]), maneuverability_ratio=float(mr[0]),
            deterioration_rate=0.0, gravity_torque=tau[0].tolist(),
            residual_torque=res[0].tolist(), compensation_torque=(tau[0] - res[0]).tolist(),
            singular=False, message=msg)

    def design_parameters(self, mechanism: str) -> list:
        """(name, value, unit): the force of both designs and the workspace it was sized over."""
        check_mechanism(mechanism, MECHANISMS, self.robot)
        if mechanism == 'none':
            return []
        s, ws = self.study, self.force_workspace
        paper = self.desc.paper
        out = [('physical.platform_force', s.force, 'N'),
               ('physical.workspace_radius', ws.radius, 'm'),
               ('physical.workspace_z_min', ws.z_min, 'm'),
               ('physical.workspace_z_max', ws.z_max, 'm'),
               ('physical.workspace_spacing', ws.spacing, 'm'),
               ('physical.workspace_points', float(s.n_points), '1'),
               ('physical.rms_reduction', s.constant.rms, '1'),
               ('physical.sum_of_squares_reduction', s.constant.sum_of_squares, '1'),
               ('physical.max_torque_reduction', s.constant.max_all, '1'),
               ('thesis.platform_force', self.thesis_force, 'N')]
        for key in ('rms_reduction', 'max_torque_reduction'):
            if key in paper:
                out.append((f'thesis.{key}', float(paper[key]), '1'))
        return out

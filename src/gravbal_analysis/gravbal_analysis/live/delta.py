"""The Delta with its pantograph as a live robot (``live_robot.LiveRobot``) for the sim and balancer.

Over ``delta.DeltaModel`` (lumped-mass dynamics, eqs. 13-14 of Baradat et al. 2008) and
``analysis.delta_analyzer.DeltaAnalyzer`` (the pantograph's constant vertical force F, eq. 12 or the
paper's 931 N):

* gravity: the holding torque tau_st(theta) of the unbalanced robot (eq. 5);
* compensation: what the force does at the actuators, J^T (0, 0, F) (eq. 9), J the platform
  Jacobian;
* residual: tau_st - J^T (0, 0, F) standing; with theta dot and theta ddot known, the full
  inverse dynamics minus J^T (0, 0, F) (the ideal pantograph adds no inertia, as in the
  analyser's acceleration radius);
* force: (0, 0, F) in the base frame.
"""
from __future__ import annotations

import numpy as np

from ..analysis.delta_analyzer import MECHANISMS, DeltaAnalyzer
from ..core.errors import check_mechanism
from .interface import BalanceSample

__all__ = ['DeltaLiveRobot']


class DeltaLiveRobot:

    mechanisms = MECHANISMS

    def __init__(self, robot: str = 'delta', design: str = 'physical'):
        try:
            self.analyzer = DeltaAnalyzer(robot, design)
        except ValueError as exc:          # RequestError is a ValueError
            raise ValueError(str(exc)) from exc
        self.model = self.analyzer.model
        self.name = self.analyzer.robot
        self.design = design
        self.joint_names = list(self.analyzer.desc.joint_names)
        self.nq = 3

    def inverse_dynamics(self, q, qd, qdd) -> np.ndarray:
        return self.model.inverse_dynamics(np.atleast_2d(q), np.atleast_2d(qd),
                                           np.atleast_2d(qdd))[0]

    def forward_dynamics(self, q, qd, tau) -> np.ndarray:
        m = self.model
        q = np.atleast_2d(np.asarray(q, float))
        P = m.forward_kinematics(q)
        J = m.jacobian(q, P)
        M = m.mass_matrix(q, P, J=J)[0]
        rhs = (np.asarray(tau, float) - m.velocity_torque(q, np.atleast_2d(qd), P, J)[0]
               - m.static_torque(q, P)[0])
        return np.linalg.solve(M, rhs)

    def joint_motion(self, p, pd, pdd):
        th, thd, thdd = self.model.joint_motion(np.atleast_2d(p), np.atleast_2d(pd),
                                                np.atleast_2d(pdd))
        return th[0], thd[0], thdd[0]

    def balance(self, mechanism: str, q, qd=None, qdd=None) -> BalanceSample:
        check_mechanism(mechanism, self.mechanisms, self.name)
        m = self.model
        q2 = np.atleast_2d(np.asarray(q, float))
        P = m.forward_kinematics(q2)            # raises for an unassemblable posture
        J = m.jacobian(q2, P)[0]
        F = self.analyzer.platform_force(mechanism)
        gravity = m.static_torque(q2, P)[0]
        compensation = J[2, :] * F
        dynamic = qd is not None and qdd is not None
        total = self.inverse_dynamics(q, qd, qdd) if dynamic else gravity
        return BalanceSample(gravity, compensation, total - compensation, (0.0, 0.0, F), dynamic)

"""The serial arm (PUMA 560) as a live robot (``interface.LiveRobot``) over the analysis core's
model (``ArmModel``) and balancers (``BalancedArm``)."""
from __future__ import annotations

import numpy as np

from ..analysis.analyzer import Analyzer
from ..core.errors import check_mechanism
from ..mechanisms.balancer import DESIGNS, MECHANISMS
from .interface import BalanceSample

__all__ = ['SerialLiveRobot']


class SerialLiveRobot:
    """A serial arm (PUMA 560) over the analysis core's model and balancers."""

    mechanisms = MECHANISMS

    def __init__(self, robot: str = 'puma560', design: str = 'physical',
                 counterweight_distances=None):
        if design not in DESIGNS:
            raise ValueError(f'unknown design {design!r}: use one of {", ".join(DESIGNS)}')
        self.analyzer = Analyzer(robot, design, counterweight_distances)
        self.name = self.analyzer.robot
        self.design = design
        self.base = self.analyzer.base
        self.joint_names = list(self.analyzer.desc.joint_names)
        self.nq = self.base.nq

    def inverse_dynamics(self, q, qd, qdd) -> np.ndarray:
        return self.base.inverse_dynamics(q, qd, qdd)[0]

    def forward_dynamics(self, q, qd, tau) -> np.ndarray:
        return self.base.forward_dynamics(q, qd, tau)[0]

    def check_mechanism(self, mechanism: str) -> str:
        return check_mechanism(mechanism, self.mechanisms, self.name)

    def balance(self, mechanism: str, q, qd=None, qdd=None) -> BalanceSample:
        self.check_mechanism(mechanism)
        q = np.asarray(q, float)
        dynamic = qd is not None and qdd is not None
        gravity = self.base.gravity(q)[0]
        if mechanism == 'none':
            residual = self.base.inverse_dynamics(q, qd, qdd)[0] if dynamic else gravity.copy()
            return BalanceSample(gravity, np.zeros_like(gravity), residual, dynamic=dynamic)
        bal = self.analyzer.balanced(mechanism)
        spring = bal.spring_torque(q)[0]
        standing = bal.arm.gravity(q)[0] - spring
        residual = (bal.arm.inverse_dynamics(q, qd, qdd)[0] - spring) if dynamic else standing
        return BalanceSample(gravity, gravity - standing, residual, dynamic=dynamic)

"""The balancer node's core: one JointState's arrays in, (q, BalanceSample) out, for any robot
(:class:`robots.base.Robot`; see :mod:`.joint_state` for what a sample holds)."""
from __future__ import annotations

import numpy as np

from ..core.errors import RequestError
from .joint_state import MalformedState, balance, check_joint_state

__all__ = ['BalanceStream', 'ACCELERATION_SOURCES']

#: where the balancer takes qdd from: 'effort' (forward dynamics of the unbalanced robot from the
#: JointState's effort, which the simulator fills with its inverse-dynamics torque) or 'none'
#: (standing residual only)
ACCELERATION_SOURCES = ('effort', 'none')


class BalanceStream:
    """One robot and mechanism, evaluated state by state (the balancer node's core).

    With ``acceleration='effort'`` and a JointState carrying velocity and effort, qdd is the
    unbalanced robot's forward dynamics of the effort, and the residual is the balanced robot's
    full inverse dynamics for that motion; otherwise the standing residual.
    """

    def __init__(self, robot, mechanism: str, acceleration: str = 'effort',
                 design: str = 'physical'):
        if acceleration not in ACCELERATION_SOURCES:
            raise RequestError(f'unknown acceleration source {acceleration!r}: use one of '
                               f'{", ".join(ACCELERATION_SOURCES)}')
        robot.balanced(mechanism, design)        # checks both, sizes the mechanism now
        self.robot, self.mechanism, self.acceleration = robot, mechanism, acceleration
        self.design = design

    def evaluate(self, names, position, velocity=(), effort=()):
        """(q, BalanceSample) of one state; MalformedState if it cannot be evaluated."""
        q, qd, tau = check_joint_state(self.robot, names, position, velocity, effort)
        qdd = None
        try:
            if self.acceleration == 'effort' and qd is not None and tau is not None:
                qdd = self.robot.forward_dynamics(q[None], qd[None], tau[None])[0]
            s = balance(self.robot, self.mechanism, self.design, q,
                        qd if qdd is not None else None, qdd)
        except (ValueError, np.linalg.LinAlgError) as exc:   # unreachable, singular posture
            raise MalformedState(f'cannot evaluate position {q.tolist()}: {exc}') from exc
        if not np.isfinite(np.concatenate((s.gravity, s.compensation, s.residual,
                                           s.force))).all():
            raise MalformedState('the state gives non-finite torques')
        return q, s

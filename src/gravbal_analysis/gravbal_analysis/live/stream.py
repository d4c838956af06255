"""The balancer node's core: one JointState's arrays in, (q, BalanceSample) out.

``make_live_robot(name)`` returns the live robot of a description (serial arms:
``serial.SerialLiveRobot``, the Delta: ``delta.DeltaLiveRobot``); ``BalanceStream`` evaluates one
robot and mechanism state by state (see :mod:`.interface` for what a live robot computes).
"""
from __future__ import annotations

import numpy as np

from ..core.errors import check_mechanism
from .delta import DeltaLiveRobot
from .interface import MalformedState, check_joint_state
from .serial import SerialLiveRobot

__all__ = ['make_live_robot', 'BalanceStream', 'ACCELERATION_SOURCES']

#: where the balancer takes qdd from: 'effort' (forward dynamics of the unbalanced robot from the
#: JointState's effort, which the simulator fills with its inverse-dynamics torque) or 'none'
#: (standing residual only)
ACCELERATION_SOURCES = ('effort', 'none')


def make_live_robot(name: str, design: str = 'physical', counterweight_distances=None):
    """The live robot of a description name (or a serial arm's YAML path)."""
    if name == 'delta':
        return DeltaLiveRobot(design=design)
    try:
        return SerialLiveRobot(name, design, counterweight_distances)
    except FileNotFoundError as exc:
        raise ValueError(f'unknown robot {name!r}: {exc}') from exc


class BalanceStream:
    """One robot and mechanism, evaluated state by state (the balancer node's core).

    With ``acceleration='effort'`` and a JointState carrying velocity and effort, qdd is the
    unbalanced robot's forward dynamics of the effort, and the residual is the balanced robot's
    full inverse dynamics for that motion; otherwise the standing residual.
    """

    def __init__(self, robot, mechanism: str, acceleration: str = 'effort'):
        if acceleration not in ACCELERATION_SOURCES:
            raise ValueError(f'unknown acceleration source {acceleration!r}: use one of '
                             f'{", ".join(ACCELERATION_SOURCES)}')
        check_mechanism(mechanism, robot.mechanisms, robot.name)
        self.robot, self.mechanism, self.acceleration = robot, mechanism, acceleration

    def evaluate(self, names, position, velocity=(), effort=()):
        """(q, BalanceSample) of one state; MalformedState if it cannot be evaluated."""
        q, qd, tau = check_joint_state(self.robot, names, position, velocity, effort)
        qdd = None
        try:
            if self.acceleration == 'effort' and qd is not None and tau is not None:
                qdd = self.robot.forward_dynamics(q, qd, tau)
            s = self.robot.balance(self.mechanism, q, qd if qdd is not None else None, qdd)
        except (ValueError, np.linalg.LinAlgError) as exc:   # unreachable, singular posture
            raise MalformedState(f'cannot evaluate position {q.tolist()}: {exc}') from exc
        if not np.isfinite(np.concatenate((s.gravity, s.compensation, s.residual,
                                           s.force))).all():
            raise MalformedState('the state gives non-finite torques')
        return q, s

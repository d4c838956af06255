"""Robots as the live nodes see them: one small interface for the simulator and the balancer.

A live robot (``LiveRobot``) knows its actuated joint names and mechanisms and evaluates one
state at a time:

* ``inverse_dynamics(q, qd, qdd)``: actuator torque of the *unbalanced* robot (the simulator's
  JointState effort);
* ``forward_dynamics(q, qd, tau)``: the acceleration that torque gives the unbalanced robot (the
  balancer recovers qdd from a JointState's effort this way);
* ``balance(mechanism, q, qd=None, qdd=None)``: a ``BalanceSample`` with

  - ``gravity``: g(q) of the unbalanced robot (N m),
  - ``compensation``: the torque the mechanism supplies standing, g(q) - (g_b(q) - tau_spring(q)),
    with g_b the gravity of the balanced robot (counterweights included),
  - ``residual``: the actuator torque still needed with the mechanism fitted. Standing (qd, qdd
    unknown) this is g_b(q) - tau_spring(q), so gravity = compensation + residual. When qd and
    qdd are known it is the full inverse dynamics of the balanced robot,
    M_b(q) qdd + c_b(q, qd) + g_b(q) - tau_spring(q), which adds the balanced robot's inertial
    and velocity torques (with counterweights, their inertia: Cheng eqs. 52-54).
  - ``force``: a platform balancer's force on the moving platform (base frame, N); zeros for a
    serial arm.

``BalanceStream`` is the balancer node's core: one JointState's arrays in, (q, BalanceSample) out.
``make_live_robot(name)`` returns the live robot of a description (serial arms: ``SerialLiveRobot``
over ``ArmModel``/``BalancedArm``). ``check_joint_state`` turns a JointState's arrays into
(q, qd, tau) in the robot's joint order or raises ``MalformedState`` naming the problem.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from .analysis import Analyzer
from .balancer import DESIGNS, MECHANISMS
from .errors import check_mechanism

__all__ = ['BalanceSample', 'LiveRobot', 'SerialLiveRobot', 'MalformedState', 'make_live_robot',
           'check_joint_state', 'live_robot_names', 'BalanceStream', 'ACCELERATION_SOURCES']

#: where the balancer takes qdd from: 'effort' (forward dynamics of the unbalanced robot from the
#: JointState's effort, which the simulator fills with its inverse-dynamics torque) or 'none'
#: (standing residual only)
ACCELERATION_SOURCES = ('effort', 'none')


@dataclass
class BalanceSample:
    gravity: np.ndarray          # (n,) N m
    compensation: np.ndarray     # (n,) N m
    residual: np.ndarray         # (n,) N m
    force: tuple = (0.0, 0.0, 0.0)   # N, platform balancer force in the base frame
    dynamic: bool = False        # residual includes M_b qdd + c_b (qd and qdd were known)


class LiveRobot(Protocol):
    name: str
    joint_names: list
    mechanisms: tuple
    design: str

    def inverse_dynamics(self, q, qd, qdd) -> np.ndarray: ...

    def forward_dynamics(self, q, qd, tau) -> np.ndarray: ...

    def balance(self, mechanism: str, q, qd=None, qdd=None) -> BalanceSample: ...


class MalformedState(ValueError):
    """A JointState that cannot be evaluated; the message says why."""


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


def live_robot_names() -> list:
    """Robots ``make_live_robot`` can build here."""
    names = ['puma560']
    try:
        from . import delta_live  # noqa: F401  (the Delta, when its model is there)
        names.append('delta')
    except ImportError:
        pass
    return names


def make_live_robot(name: str, design: str = 'physical', counterweight_distances=None):
    """The live robot of a description name (or a serial arm's YAML path)."""
    if name == 'delta':
        try:
            from .delta_live import DeltaLiveRobot
        except ImportError as exc:
            raise ValueError('robot delta: the Delta model is not available in this version '
                             f'({exc})') from exc
        return DeltaLiveRobot(design=design)
    try:
        return SerialLiveRobot(name, design, counterweight_distances)
    except FileNotFoundError as exc:
        raise ValueError(f'unknown robot {name!r}: {exc}') from exc


def check_joint_state(robot, names, position, velocity=(), effort=()):
    """(q, qd or None, tau or None) in ``robot.joint_names`` order, or raise MalformedState.

    ``names`` must be the robot's joint names (any order); ``position`` has one value per name;
    ``velocity`` and ``effort`` are empty or have one value per name; every value is finite.
    """
    names = list(names)
    want = robot.joint_names
    if sorted(names) != sorted(want) or len(set(names)) != len(names):
        raise MalformedState(f'joint names {names} are not the joints of {robot.name} ({want})')
    n = len(names)
    arrays = []
    for what, values in (('position', position), ('velocity', velocity), ('effort', effort)):
        v = np.asarray(values, dtype=float)
        if v.ndim != 1 or (v.size != n and (what == 'position' or v.size != 0)):
            raise MalformedState(f'{what} has {v.size} values for {n} joint names')
        if not np.all(np.isfinite(v)):
            raise MalformedState(f'{what} has non-finite values: {v.tolist()}')
        arrays.append(v if v.size else None)
    if names != want:
        order = [names.index(j) for j in want]
        arrays = [None if a is None else a[order] for a in arrays]
    return tuple(arrays)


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

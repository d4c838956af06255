"""What a balancer computes for one joint state, and the checks a JointState must pass.

``balance(robot, mechanism, design, q, qd=None, qdd=None)`` gives a ``BalanceSample`` of any
robot (:class:`robots.base.Robot`) with

* ``gravity``: g(q) of the unbalanced robot (N m);
* ``compensation``: the torque the mechanism supplies standing, g(q) - residual_standing(q);
  for springs g(q) - (g_b(q) - tau_spring(q)), g_b the gravity of the balanced robot
  (counterweights included); for the pantograph J^T (0, 0, F);
* ``residual``: the actuator torque still needed with the mechanism fitted. Standing (qd, qdd
  unknown) this is the standing residual, so gravity = compensation + residual. When qd and qdd
  are known it is the full inverse dynamics of the balanced robot, e.g.
  M_b(q) qdd + c_b(q, qd) + g_b(q) - tau_spring(q), which adds the balanced robot's inertial
  and velocity torques (with counterweights, their inertia: Cheng eqs. 52-54);
* ``force``: a platform balancer's force on the moving platform (base frame, N); zeros for a
  serial arm.

``check_joint_state`` turns a JointState's arrays into (q, qd, tau) in the robot's joint order
or raises ``MalformedState`` naming the problem (echoing at most a few names and values).
``balance`` evaluates one state through the robot's per-state calls (forward dynamics, gravity,
residual, inverse dynamics); the balancer evaluates whole batches (``stream.BalanceStream``),
and the tests hold the two equal.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ['BalanceSample', 'MalformedState', 'balance', 'brief', 'check_joint_state',
           'name_order']


@dataclass
class BalanceSample:
    gravity: np.ndarray          # (n,) N m
    compensation: np.ndarray     # (n,) N m
    residual: np.ndarray         # (n,) N m
    force: tuple = (0.0, 0.0, 0.0)   # N, platform balancer force in the base frame
    dynamic: bool = False        # residual includes M_b qdd + c_b (qd and qdd were known)


class MalformedState(ValueError):
    """A JointState that cannot be evaluated; the message says why."""


def brief(values, limit: int = 6, width: int = 40) -> str:
    """A bounded rendering of a sequence for a message: at most ``limit`` items, each cut at
    ``width`` characters, and the count when there are more (a warning about a JointState with
    10^5 names must not be a megabyte long)."""
    values = list(values) if not isinstance(values, (list, tuple)) else values
    items = []
    for v in values[:limit]:
        r = repr(float(v)) if isinstance(v, (float, np.floating)) else repr(v)
        items.append(r if len(r) <= width else r[:width - 3] + '...')
    more = f', ... ({len(values)} in all)' if len(values) > limit else ''
    return '[' + ', '.join(items) + more + ']'


def check_joint_state(robot, names, position, velocity=(), effort=()):
    """(q, qd or None, tau or None) in ``robot.joint_names`` order, or raise MalformedState.

    ``names`` must include the robot's joint names (any order, others ignored), each once;
    ``position`` has one value per name;
    ``velocity`` and ``effort`` are empty or have one value per name; every value is finite.
    Messages echo at most a few names and values (``brief``).
    """
    names = list(names)
    want = list(robot.joint_names)
    order = name_order(robot, names)
    if isinstance(order, str):
        raise MalformedState(order)
    n = len(names)
    arrays = []
    for what, values in (('position', position), ('velocity', velocity), ('effort', effort)):
        v = np.asarray(values, dtype=float)
        if v.ndim != 1 or (v.size != n and (what == 'position' or v.size != 0)):
            raise MalformedState(f'{what} has {v.size} values for {n} joint names')
        if not np.all(np.isfinite(v)):
            raise MalformedState(f'{what} has non-finite values: {brief(v.tolist())}')
        arrays.append(v if v.size else None)
    if names != want:
        arrays = [None if a is None else a[order] for a in arrays]
    return tuple(arrays)


def name_order(robot, names):
    """Indices that pick the robot's joints, in its order, out of ``names`` (which may name more
    joints, as a joint_state_broadcaster's /joint_states does: the others are ignored), or the
    reason they cannot."""
    names = list(names)
    want = list(robot.joint_names)
    if names == want:
        return list(range(len(want)))
    if len(set(names)) != len(names) or not set(want) <= set(names):
        return (f'joint names {brief(names)} are not the joints of {robot.name} '
                f'({brief(want)})' + (' (a name repeats)' if len(set(names)) != len(names)
                                      else ''))
    index = {j: k for k, j in enumerate(names)}
    return [index[j] for j in want]


def balance(robot, mechanism: str, design: str, q, qd=None, qdd=None) -> BalanceSample:
    """The BalanceSample of one state (see the module doc); residual from the balanced robot's
    full inverse dynamics when qd and qdd are given."""
    bal = robot.balanced(mechanism, design)
    Q = np.asarray(q, float)[None]
    gravity = robot.gravity(Q)[0]
    standing = bal.residual_torque(Q)[0]
    dynamic = qd is not None and qdd is not None
    residual = bal.inverse_dynamics(Q, np.asarray(qd, float)[None],
                                    np.asarray(qdd, float)[None])[0] if dynamic else standing
    return BalanceSample(gravity, gravity - standing, residual, tuple(map(float, bal.force)),
                         dynamic)

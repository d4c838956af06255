"""A default trajectory for any arm: a smooth joint-space cycle inside its position limits.

For a robot with no trajectory in the data file (a URDF arm), ``joint_cycle(robot)`` builds
``<robot>_joint_cycle``: from the middle c of every joint's range (its position limits within
[-pi, pi] rad; [-pi, pi] for a continuous joint or a robot without limits) to
c + a s, to c - a s and back to c, as rest-to-rest quintic moves (``trajectory._move``), where
s alternates +1, -1, +1, ... along the chain and the amplitude a is 0.4 of each joint's half
range, at most 0.5 rad (0.1 m for a prismatic joint). Every move lasts at least
``MIN_MOVE`` s and long enough that no joint exceeds half its velocity limit (a quintic's peak
speed is 1.875 |dq| / T). The cycle ends where it starts, so a looping simulator never jumps.
"""
from __future__ import annotations

import math

import numpy as np

from .trajectory import Trajectory, _move

__all__ = ['joint_cycle', 'cycle_name', 'MIN_MOVE']

#: s, shortest move of the cycle
MIN_MOVE = 1.5
_QUINTIC_PEAK = 1.875


def cycle_name(robot_name: str) -> str:
    return f'{robot_name}_joint_cycle'


def joint_cycle(robot) -> Trajectory:
    """The cycle of ``robot`` (joint_names, and position_limits / velocity_limits when known)."""
    n = len(robot.joint_names)
    kinds = getattr(getattr(robot, 'model', None), 'joint_kinds', ('revolute',) * n)
    limits = getattr(robot, 'position_limits', None)
    lo, hi = (np.full(n, -math.pi), np.full(n, math.pi)) if limits is None else limits
    lo = np.clip(np.asarray(lo, float), -math.pi, math.pi)
    hi = np.clip(np.asarray(hi, float), -math.pi, math.pi)
    if not np.all(hi > lo):
        raise ValueError(f'{robot.name}: every joint needs a position range (lower < upper) for '
                         'a joint cycle')
    centre, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
    cap = np.array([0.1 if k == 'prismatic' else 0.5 for k in kinds])
    amp = np.minimum(0.4 * half, cap)
    sign = np.where(np.arange(n) % 2 == 0, 1.0, -1.0)
    waypoints = [centre, centre + amp * sign, centre - amp * sign, centre]
    vmax = getattr(robot, 'velocity_limits', None)
    vmax = np.full(n, math.inf) if vmax is None else np.asarray(vmax, float)
    segments = []
    for q0, q1 in zip(waypoints, waypoints[1:]):
        with np.errstate(divide='ignore', invalid='ignore'):
            need = np.where(np.isfinite(vmax), _QUINTIC_PEAK * np.abs(q1 - q0) / (0.5 * vmax),
                            0.0)
        segments.append(_move(q0, q1, max(MIN_MOVE, float(np.max(need)))))
    return Trajectory(cycle_name(robot.name), robot.name, 'joint', segments,
                      'joint-space cycle about the middle of the joint ranges')

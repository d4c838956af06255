"""The simulator's core (no rclpy): a robot following a named trajectory.

``JointStateSource(robot, trajectory, loop)`` gives, for a time t since the start, the joint
positions, velocities and accelerations and the effort = the unbalanced robot's inverse-dynamics
torque (``Robot.inverse_dynamics``). Cartesian trajectories (the Delta's platform) go through
the robot's ``joint_motion(p, pd, pdd)``.

``table(rate)`` samples a whole cycle at once, at t_j = j / rate, with one batched call of the
robot interface (the simulator publishes from it, nothing is computed per message). A looping
trajectory's cycle has ``ceil(duration * rate)`` samples, so that every cycle is sampled at the
same times: the last sample of a cycle is at most one sample period before the duration, and
the first of the next is the trajectory's start again (t % duration for a duration that is a
whole number of periods, as before). A one-shot trajectory has the samples with t_j <= duration.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .joint_cycle import cycle_name, joint_cycle
from .trajectory import Trajectory, load_trajectories

__all__ = ['JointStateSample', 'JointStateSource', 'SampleTable', 'make_source',
           'samples_per_cycle', 'default_trajectory', 'MAX_RATE', 'MAX_SAMPLES']

#: the simulator's highest publishing rate (Hz)
MAX_RATE = 1000.0
#: the most samples a table may hold (a cycle of 1000 s at 1 kHz)
MAX_SAMPLES = 1_000_000


@dataclass
class JointStateSample:
    t: float                 # s along the trajectory
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    effort: np.ndarray


@dataclass
class SampleTable:
    """A cycle of samples at t = j / rate, (K, n) arrays in the robot's joint order."""

    rate: float
    t: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    effort: np.ndarray
    loop: bool

    def __len__(self):
        return len(self.t)


def samples_per_cycle(duration: float, rate: float, loop: bool) -> int:
    """K of ``JointStateSource.table``: ceil(duration rate) for a loop (a duration within 1e-9
    of a whole number of periods counts as that number), floor(duration rate) + 1 one shot."""
    x = duration * rate
    whole = round(x)
    if abs(x - whole) <= 1e-9 * max(1.0, x):
        x = whole
    return max(1, math.ceil(x)) if loop else int(math.floor(x)) + 1


class JointStateSource:

    def __init__(self, robot, trajectory: Trajectory, loop: bool = True):
        if trajectory.robot != robot.name:
            raise ValueError(f'trajectory {trajectory.name} is for robot {trajectory.robot}, '
                             f'not {robot.name}')
        if trajectory.space == 'cartesian' and robot.joint_motion is None:
            raise ValueError(f'robot {robot.name} cannot follow a Cartesian trajectory')
        self.robot, self.trajectory, self.loop = robot, trajectory, bool(loop)

    @property
    def joint_names(self):
        return list(self.robot.joint_names)

    def finished(self, t: float) -> bool:
        return not self.loop and t > self.trajectory.duration

    def table(self, rate: float) -> SampleTable:
        """Every sample of a cycle at ``rate`` Hz (see the module doc), computed in one batch."""
        if not (math.isfinite(rate) and 0.0 < rate <= MAX_RATE):
            raise ValueError(f'rate must be in (0, {MAX_RATE:g}] Hz, got {rate}')
        K = samples_per_cycle(self.trajectory.duration, rate, self.loop)
        if K > MAX_SAMPLES:
            raise ValueError(f'{self.trajectory.name} at {rate:g} Hz needs {K} samples per '
                             f'cycle, more than {MAX_SAMPLES}')
        t = np.arange(K) / rate
        p, v, a = self.trajectory.sample_many(np.minimum(t, self.trajectory.duration))
        if self.trajectory.space == 'cartesian':
            p, v, a = self.robot.joint_motion(p, v, a)
        return SampleTable(rate, t, p, v, a, self.robot.inverse_dynamics(p, v, a), self.loop)

    def sample(self, t: float) -> JointStateSample:
        d = self.trajectory.duration
        tt = (t % d) if self.loop else min(max(t, 0.0), d)
        p, v, a = (np.atleast_2d(x) for x in self.trajectory.sample(tt))
        if self.trajectory.space == 'cartesian':
            p, v, a = self.robot.joint_motion(p, v, a)
        return JointStateSample(tt, p[0], v[0], a[0], self.robot.inverse_dynamics(p, v, a)[0])


def make_source(robot, name: str, speed_level: str = '', loop: bool = True,
                trajectories_file: str = '') -> JointStateSource:
    """The source for a robot and a trajectory name of the data file; ValueError if invalid."""
    specs = load_trajectories(trajectories_file or None)
    if name not in specs and name == cycle_name(robot.name):     # any arm: joint_cycle.py
        return JointStateSource(robot, joint_cycle(robot), loop)
    if name not in specs:
        mine = [n for n, s in specs.items() if s.robot == robot.name]
        raise ValueError(f'unknown trajectory {name[:100]!r}: {robot.name} has '
                         f'{", ".join(mine)}')
    if speed_level and not specs[name].levels and specs[name].space != 'cartesian':
        raise ValueError(f'trajectory {name} has no speed levels (got {speed_level[:100]!r}): '
                         "use speed_level ''")
    reg = robot.analysis_region
    region = (reg['lower'], reg['upper']) if reg else None
    return JointStateSource(robot, specs[name].build(speed_level, region), loop)


def default_trajectory(robot_name: str, trajectories_file: str = '') -> str:
    """The first trajectory of the data file for a robot; for a robot the file does not know
    (a URDF arm), its joint cycle (joint_cycle.py)."""
    for n, s in load_trajectories(trajectories_file or None).items():
        if s.robot == robot_name:
            return n
    return cycle_name(robot_name)

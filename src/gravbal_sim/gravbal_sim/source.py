"""The simulator's core (no rclpy): a robot following a named trajectory, one state per call.

``JointStateSource(robot, trajectory, loop)`` gives, for a time t since the start, the joint
positions, velocities and accelerations and the effort = the unbalanced robot's inverse-dynamics
torque (``LiveRobot.inverse_dynamics``). Cartesian trajectories (the Delta's platform) go through
the robot's ``joint_motion(p, pd, pdd)``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .joint_cycle import cycle_name, joint_cycle
from .trajectory import Trajectory, load_trajectories

__all__ = ['JointStateSample', 'JointStateSource', 'make_source', 'default_trajectory', 'MAX_RATE']

#: the simulator's highest publishing rate (Hz)
MAX_RATE = 1000.0


@dataclass
class JointStateSample:
    t: float                 # s along the trajectory
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    effort: np.ndarray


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
        raise ValueError(f'unknown trajectory {name!r}: {robot.name} has {", ".join(mine)}')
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

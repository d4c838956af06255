"""The default trajectory of an arm without one in the data file (a URDF arm): a joint-space
cycle inside the position limits, within half the velocity limits, closed, consistent by
finite differences; the simulator's source follows it with the robot's inverse dynamics."""
from importlib.metadata import distribution
from pathlib import Path

import numpy as np
import pytest

from gravbal_analysis.robots.loader import load_robot
from gravbal_sim.joint_cycle import cycle_name, joint_cycle
from gravbal_sim.source import default_trajectory, make_source

ROBOTS = Path(distribution('example-robot-data').locate_file(
    'cmeel.prefix/share/example-robot-data/robots'))
URDFS = [str(ROBOTS / 'ur_description/urdf/ur5_robot.urdf'),
         str(ROBOTS / 'panda_description/urdf/panda.urdf'), 'puma560.urdf']


@pytest.fixture(scope='module', params=URDFS, ids=['ur5', 'panda', 'puma560_urdf'])
def robot(request):
    return load_robot(request.param)


def test_the_cycle_stays_inside_the_limits_and_closes(robot):
    traj = joint_cycle(robot)
    assert traj.name == cycle_name(robot.name) and traj.robot == robot.name
    t = np.linspace(0.0, traj.duration, 3001)
    p, v, a = traj.sample_many(t)
    lo, hi = robot.position_limits
    assert np.all(p >= np.maximum(lo, -np.pi) - 1e-12) and np.all(p <= np.minimum(hi, np.pi)
                                                                  + 1e-12)
    assert np.all(np.ptp(p, axis=0) > 0.0)                        # every joint moves
    vmax = robot.velocity_limits
    assert np.all(np.abs(v) <= 0.5 * vmax + 1e-12)
    assert traj.sample(0.0)[0] == pytest.approx(traj.sample(traj.duration)[0], abs=1e-12)
    h = 1e-6
    pp, vp, _ = traj.sample_many(t[1:-1] + h)
    pm, vm, _ = traj.sample_many(t[1:-1] - h)
    assert (pp - pm) / (2 * h) == pytest.approx(v[1:-1], abs=1e-6)
    assert (vp - vm) / (2 * h) == pytest.approx(a[1:-1], abs=1e-5)


def test_the_source_follows_the_cycle_with_the_robots_inverse_dynamics(robot):
    name = default_trajectory(robot.name)
    if robot.name == 'puma560':               # the data file's trajectories come first
        assert name == 'puma560_pick_and_place'
        name = cycle_name(robot.name)
    else:
        assert name == cycle_name(robot.name)
    src = make_source(robot, name)
    s = src.sample(1.234)
    assert src.joint_names == list(robot.joint_names)
    assert s.effort == pytest.approx(robot.inverse_dynamics(s.position[None], s.velocity[None],
                                                            s.acceleration[None])[0], abs=1e-9)

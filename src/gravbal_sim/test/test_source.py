"""The simulator's core: every trajectory is followable by its robot, the joint motion it gives
is consistent by finite differences (also through the Delta's inverse kinematics), and the
effort is the unbalanced robot's inverse-dynamics torque."""
import numpy as np
import pytest

from gravbal_analysis.robots.loader import load_robot
from gravbal_sim.source import default_trajectory, make_source
from gravbal_sim.trajectory import load_trajectories

SPECS = load_trajectories()
ROBOTS = {}


def robot(name):
    if name not in ROBOTS:
        ROBOTS[name] = load_robot(name)
    return ROBOTS[name]


def cases():
    return [pytest.param(n, lv, id=f'{n}@{lv}' if lv else n)
            for n, s in SPECS.items() for lv in (s.levels or [''])]


@pytest.mark.parametrize('name, level', cases())
def test_joint_motion_is_consistent_and_effort_is_inverse_dynamics(name, level):
    r = robot(SPECS[name].robot)
    src = make_source(r, name, level)
    T = src.trajectory.duration
    h = 1e-6
    for t in np.linspace(h, T - h, 400):
        s, sp, sm = src.sample(t), src.sample(t + h), src.sample(t - h)
        assert (sp.position - sm.position) / (2 * h) == pytest.approx(s.velocity, abs=1e-6)
        assert (sp.velocity - sm.velocity) / (2 * h) == pytest.approx(s.acceleration, abs=2e-4)
        assert s.effort == pytest.approx(
            r.inverse_dynamics(s.position[None], s.velocity[None], s.acceleration[None])[0],
            abs=1e-12)
    assert list(src.joint_names) == list(r.joint_names)


def test_loop_and_one_shot():
    r = robot('puma560')
    loop = make_source(r, 'puma560_pick_and_place', loop=True)
    once = make_source(r, 'puma560_pick_and_place', loop=False)
    T = loop.trajectory.duration
    assert loop.sample(T + 0.25).position == pytest.approx(loop.sample(0.25).position)
    assert not loop.finished(10 * T)
    assert once.sample(T + 0.25).position == pytest.approx(once.sample(T).position)
    assert once.finished(T + 0.001) and not once.finished(T)


def test_bad_choices_are_rejected():
    with pytest.raises(ValueError, match='unknown trajectory'):
        make_source(robot('puma560'), 'nowhere')
    with pytest.raises(ValueError, match='is for robot delta'):
        make_source(robot('puma560'), 'delta_table8_line')
    with pytest.raises(ValueError, match='speed level'):
        make_source(robot('delta'), 'delta_table8_line', 'table2_warp')
    assert default_trajectory('puma560') == 'puma560_pick_and_place'
    assert default_trajectory('delta') == 'delta_fig14_line_circle'

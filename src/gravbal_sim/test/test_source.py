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


@pytest.mark.parametrize('name, level', [('puma560_pick_and_place', ''),
                                         ('delta_fig14_line_circle', 'table2_fast')])
@pytest.mark.parametrize('loop', [True, False])
def test_table_is_the_per_time_sample_of_every_row(name, level, loop):
    """The simulator publishes from the batched table: row j is sample(j / rate)."""
    from gravbal_sim.source import samples_per_cycle
    src = make_source(robot(SPECS[name].robot), name, level, loop=loop)
    rate = 1000.0
    tab = src.table(rate)
    d = src.trajectory.duration
    K = len(tab)
    assert K == samples_per_cycle(d, rate, loop)
    if loop:
        assert (K - 1) / rate < d <= K / rate + 1e-9      # one cycle, sampled at j / rate
    else:
        assert (K - 1) / rate <= d < K / rate             # every sample with t <= duration
    for j in list(range(0, K, max(1, K // 97))) + [K - 1]:
        s = src.sample(j / rate)
        assert tab.t[j] == j / rate
        for got, want in ((tab.position, s.position), (tab.velocity, s.velocity),
                          (tab.acceleration, s.acceleration), (tab.effort, s.effort)):
            assert got[j] == pytest.approx(want, abs=1e-9)


def test_samples_per_cycle_and_rate_checks():
    from gravbal_sim.source import samples_per_cycle
    assert samples_per_cycle(6.8, 1000.0, True) == 6800          # 6.8 s is 6800 periods
    assert samples_per_cycle(6.8, 1000.0, False) == 6801         # ... and its end point
    assert samples_per_cycle(8.7443, 1000.0, True) == 8745
    assert samples_per_cycle(0.0001, 1000.0, True) == 1
    src = make_source(robot('puma560'), 'puma560_pick_and_place')
    for bad in (0.0, -5.0, 1e9, float('nan')):
        with pytest.raises(ValueError, match='rate'):
            src.table(bad)

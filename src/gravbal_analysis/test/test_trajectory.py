"""The trajectory core (issue 24, analysis/trajectory.py) against independent derivations:

* torques at every point equal this test's Pinocchio RNEA: the base PUMA 560's model, and the
  mixed arm (shoulder counterweight, elbow spring) as mixed_reference.py builds it by hand,
  rnea minus its spring torques, to 1e-9; the standing torques equal computeGeneralizedGravity;
* the energy, RMS and peaks equal sums written out here (trapezoid rule, point by point);
* positions-only trajectories: a quadratic is differentiated exactly, a cubic on a non-uniform
  grid within the scheme's stated errors (the leading terms, exact for a cubic);
* bad input is refused with the reason.
"""
import math

import numpy as np
import pinocchio as pin
import pytest

from gravbal_analysis.analysis import trajectory as tr
from gravbal_analysis.analysis.engine import Engine
from gravbal_analysis.analysis.jobs import Jobs
from gravbal_analysis.core.errors import RequestError

from mixed_reference import CW_PG, mixed_model, spring_torque

JOINTS = ('joint_1', 'joint_2', 'joint_3')


def _smooth(n=157, seed=3):
    """A smooth motion on a non-uniform time grid with its exact derivatives."""
    rng = np.random.default_rng(seed)
    t = np.cumsum(rng.uniform(0.005, 0.02, n))
    t -= t[0]
    w = np.array([1.3, 2.1, 0.7])
    a = np.array([0.8, 0.5, 0.6])
    c = np.array([0.1, -0.6, 2.6])
    Q = c + a * np.sin(w * t[:, None])
    V = a * w * np.cos(w * t[:, None])
    A = -a * w * w * np.sin(w * t[:, None])
    return t, Q, V, A


@pytest.fixture(scope='module')
def evaluated(analyzer):
    """The smooth motion sent MoveIt-style (joints reversed, a gripper joint), evaluated in
    chunks of 7 points in process."""
    t, Q, V, A = _smooth()
    names = ['joint_3', 'gripper_finger', 'joint_1', 'joint_2']
    order = [2, None, 0, 1]

    def pts(X, extra):
        return [[x[k] if k is not None else extra for k in order] for x in X]
    mo = tr.motion(JOINTS, names, t, pts(Q, 0.04), pts(V, 0.0), pts(A, 0.0))
    jobs = Jobs(Engine('inprocess'), chunk_postures=7)
    res = tr.run(jobs, analyzer, mo, CW_PG)
    return mo, res, (t, Q, V, A)


def test_moveit_order_and_extra_joint(evaluated):
    mo, _, (t, Q, V, A) = evaluated
    assert mo.ignored == ('gripper_finger',) and mo.derived == ()
    assert 'gripper_finger' in mo.note()
    np.testing.assert_array_equal(mo.Q, Q)
    np.testing.assert_array_equal(mo.V, V)
    np.testing.assert_array_equal(mo.A, A)


def test_torques_equal_pinocchio_rnea_at_every_point(analyzer, evaluated):
    mo, res, (t, Q, V, A) = evaluated
    base = pin.Model(analyzer.robot.model.model)
    bdata = base.createData()
    mixed, springs = mixed_model(analyzer.robot, CW_PG)
    mdata = mixed.createData()
    assert len(res['tau']) == len(t) == 157
    for k in range(len(t)):
        tau_o = pin.rnea(base, bdata, Q[k], V[k], A[k])
        g_o = pin.computeGeneralizedGravity(base, bdata, Q[k])
        spring = spring_torque(mixed, springs, Q[k])
        tau = pin.rnea(mixed, mdata, Q[k], V[k], A[k]) - spring
        g = pin.computeGeneralizedGravity(mixed, mdata, Q[k]) - spring
        np.testing.assert_allclose(res['tau_o'][k], tau_o, rtol=0, atol=1e-9)
        np.testing.assert_allclose(res['tau'][k], tau, rtol=0, atol=1e-9)
        np.testing.assert_allclose(res['g_o'][k], g_o, rtol=0, atol=1e-9)
        np.testing.assert_allclose(res['g'][k], g, rtol=0, atol=1e-9)
    # the mechanism takes most of the shoulder's gravity load (a real difference, not a copy)
    assert np.max(np.abs(res['g'][:, 1])) < 0.2 * np.max(np.abs(res['g_o'][:, 1]))
    assert np.all(res['r_o'] > 0) and np.all(np.isfinite(res['r_i']))


def test_energy_rms_peaks_are_trapezoid_sums(analyzer, evaluated):
    mo, res, (t, Q, V, A) = evaluated
    rep = tr.summarise(mo, res, analyzer.robot.torque_limits)
    for j in range(3):
        e_o = e = s_o = s_g = 0.0
        for k in range(len(t) - 1):
            dt = t[k + 1] - t[k]
            e_o += 0.5 * dt * (abs(res['tau_o'][k, j] * V[k, j])
                               + abs(res['tau_o'][k + 1, j] * V[k + 1, j]))
            e += 0.5 * dt * (abs(res['tau'][k, j] * V[k, j])
                             + abs(res['tau'][k + 1, j] * V[k + 1, j]))
            s_o += 0.5 * dt * (res['tau_o'][k, j] ** 2 + res['tau_o'][k + 1, j] ** 2)
            s_g += 0.5 * dt * (res['g_o'][k, j] ** 2 + res['g_o'][k + 1, j] ** 2)
        T = t[-1] - t[0]
        assert rep.energy_unbalanced[j] == pytest.approx(e_o, rel=1e-12)
        assert rep.energy[j] == pytest.approx(e, rel=1e-12)
        assert rep.rms_torque_unbalanced[j] == pytest.approx(math.sqrt(s_o / T), rel=1e-12)
        assert rep.gravity_share_unbalanced[j] == pytest.approx(math.sqrt(s_g / s_o), rel=1e-12)
        assert rep.peak_torque[j] == max(abs(x) for x in res['tau'][:, j])
        lim = analyzer.robot.torque_limits[j]
        assert rep.torque_limit_usage_unbalanced[j] == pytest.approx(
            max(abs(x) for x in res['tau_o'][:, j]) / lim, rel=1e-14)
    k = min(range(len(t)), key=lambda i: res['r_i'][i])
    assert rep.acceleration_radius_min_index == k
    assert rep.acceleration_radius_min == res['r_i'][k]
    assert rep.acceleration_radius_min_time == t[k]
    # the mechanism saves shoulder energy on this motion
    assert rep.energy[1] < rep.energy_unbalanced[1]


def _grid(n=41, seed=5):
    rng = np.random.default_rng(seed)
    return np.concatenate([[0.0], np.cumsum(rng.uniform(0.01, 0.05, n - 1))])


def test_positions_only_quadratic_is_exact():
    t = _grid()
    c = np.array([[0.3, -1.2, 0.7], [0.5, 2.0, -0.4], [0.2, -0.1, 0.3]])   # q = c0 + c1 t + c2 t^2
    Q = c[0] + c[1] * t[:, None] + c[2] * t[:, None] ** 2
    mo = tr.motion(JOINTS, list(JOINTS), t, Q.tolist())
    assert mo.derived == ('velocities', 'accelerations')
    np.testing.assert_allclose(mo.V, c[1] + 2 * c[2] * t[:, None], rtol=0, atol=1e-9)
    np.testing.assert_allclose(mo.A, np.broadcast_to(2 * c[2], Q.shape), rtol=0, atol=1e-8)


def test_positions_only_cubic_within_the_stated_error():
    """q = t^3 (q''' = 6, q'''' = 0): the module doc's leading terms are the whole error."""
    t = _grid()
    Q = np.stack([t ** 3, 2 * t ** 3, -t ** 3], 1)
    mo = tr.motion(JOINTS, list(JOINTS), t, Q.tolist())
    d3 = np.array([6.0, 12.0, -6.0])
    h = np.diff(t)
    hm, hp = h[:-1], h[1:]
    ev = mo.V - 3 * t[:, None] ** 2 * np.array([1, 2, -1])
    ea = mo.A - 6 * t[:, None] * np.array([1, 2, -1])
    # interior: velocity h_- h_+ q'''/6, acceleration (h_+ - h_-) q'''/3
    np.testing.assert_allclose(ev[1:-1], (hm * hp)[:, None] * d3 / 6, rtol=1e-6, atol=1e-12)
    np.testing.assert_allclose(ea[1:-1], (hp - hm)[:, None] * d3 / 3, rtol=1e-6, atol=1e-10)
    # ends: velocity -h_1 (h_1 + h_2) q'''/6; acceleration within (h_1 + h_2) max|q'''|
    np.testing.assert_allclose(ev[0], -h[0] * (h[0] + h[1]) * d3 / 6, rtol=1e-6, atol=1e-12)
    np.testing.assert_allclose(ev[-1], -h[-1] * (h[-1] + h[-2]) * d3 / 6, rtol=1e-6,
                               atol=1e-12)
    assert np.all(np.abs(ea[0]) <= (h[0] + h[1]) * np.abs(d3) + 1e-12)
    assert np.all(np.abs(ea[-1]) <= (h[-1] + h[-2]) * np.abs(d3) + 1e-12)
    # and the scheme is not exact on a cubic (the check above can fail)
    assert np.max(np.abs(ea[1:-1])) > 1e-4


def test_velocities_given_accelerations_differentiated():
    t = _grid()
    Q = np.stack([t ** 3] * 3, 1)
    V = 3 * np.stack([t ** 2] * 3, 1)
    mo = tr.motion(JOINTS, list(JOINTS), t, Q.tolist(), V.tolist())
    assert mo.derived == ('accelerations',)
    # the velocity formula applied to v = 3 t^2 (a quadratic): exact
    np.testing.assert_allclose(mo.A, 6 * t[:, None] * np.ones(3), rtol=0, atol=1e-9)


@pytest.mark.parametrize('names, times, pos, vel, why', [
    (['joint_1', 'joint_2'], [0, 1], [[0, 0]] * 2, None, 'lacks the robot joint joint_3'),
    (['joint_1', 'joint_2', 'joint_3', 'joint_2'], [0, 1], [[0] * 4] * 2, None, 'twice'),
    (list(JOINTS), [0, 1, 1], [[0] * 3] * 3, None, 'increase strictly: point 2'),
    (list(JOINTS), [0, 2, 1], [[0] * 3] * 3, None, 'increase strictly: point 2'),
    (list(JOINTS), [0, 1, 2], [[0] * 3, [0, math.nan, 0], [0] * 3], None, 'point 1: positions'),
    (list(JOINTS), [0, 1, math.inf], [[0] * 3] * 3, None, 'not finite'),
    (list(JOINTS), [0, 1, 2], [[0] * 3, [0] * 2, [0] * 3], None, 'point 1: 2 positions'),
    (list(JOINTS), [0, 1, 2], [[0] * 3] * 3, [[0] * 3, [], [0] * 3], 'some points'),
    (list(JOINTS), [0, 1], [[0] * 3] * 2, None, 'at least 3'),
    (list(JOINTS), [0], [[0] * 3], None, 'at least 2'),
    (list(JOINTS), [0, 1, 2], [[0] * 3] * 2, None, '3 times for 2 points'),
])
def test_bad_trajectories_are_refused(names, times, pos, vel, why):
    with pytest.raises(RequestError, match=why.replace('(', r'\(')):
        tr.motion(JOINTS, names, times, pos, vel)


def test_too_many_points_refused(monkeypatch):
    monkeypatch.setattr(tr, 'MAX_POINTS', 10)
    with pytest.raises(RequestError, match='11 points: more than the limit of 10'):
        tr.motion(JOINTS, list(JOINTS), range(11), [[0] * 3] * 11)


def test_payload_out_of_range_refused(analyzer, evaluated):
    mo = evaluated[0]
    with pytest.raises(RequestError, match='payload'):
        tr.evaluate_motion(Jobs(Engine('inprocess')), analyzer, mo, 'none', payload=-1.0)


# ---- gravbal trajectory (cli/trajectory.py) ----------------------------------------------------

def _csv(path):
    rows = open(path).read().splitlines()
    head = rows[0].split(',')
    return head, np.array([[float(x) for x in r.split(',')] for r in rows[1:]])


def test_cli_reads_a_yaml_goal_and_prints_the_table(tmp_path, capsys, analyzer):
    import yaml
    from gravbal_analysis.cli.trajectory import main
    t, Q, V, A = _smooth(40)
    pts = [{'positions': [float(q[2]), float(q[0]), float(q[1]), 0.02],
            'time_from_start': {'sec': int(tk), 'nanosec': int(round((tk % 1) * 1e9))}}
           for q, tk in zip(Q, t)]
    f = tmp_path / 'goal.yaml'
    f.write_text(yaml.safe_dump({'robot': 'puma560', 'mechanism': 'none', 'trajectory': {
        'joint_names': ['joint_3', 'joint_1', 'joint_2', 'gripper'], 'points': pts}}))
    assert main([str(f), '--output-dir', str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert '40 points' in out and 'gripper' in out and 'joint_2' in out
    csv_path = out.split('csv: ')[1].split('\n')[0]
    head, data = _csv(csv_path)
    assert len(data) == 40
    tt = data[:, head.index('t')]
    # positions-only: torques are the RNEA at the differentiated motion
    model = pin.Model(analyzer.robot.model.model)
    d = model.createData()
    q = data[:, [head.index(f'q_{j}') for j in JOINTS]]
    qd = data[:, [head.index(f'qdot_{j}') for j in JOINTS]]
    qdd = data[:, [head.index(f'qddot_{j}') for j in JOINTS]]
    np.testing.assert_allclose(q, Q, rtol=0, atol=1e-15)
    np.testing.assert_allclose(tt, t, rtol=0, atol=1e-9)
    for k in range(40):
        np.testing.assert_allclose(data[k, [head.index(f'tau_unbalanced_{j}') for j in JOINTS]],
                                   pin.rnea(model, d, q[k], qd[k], qdd[k]), rtol=0, atol=1e-9)
    bad = tmp_path / 'bad.yaml'
    bad.write_text(yaml.safe_dump({'joint_names': ['joint_1'], 'points': pts[:3]}))
    assert main([str(bad), '--output-dir', str(tmp_path)]) == 1
    assert 'lacks the robot joints joint_2, joint_3' in capsys.readouterr().err


def test_cli_reads_the_joint_states_of_a_bag(tmp_path, capsys):
    from rosbags.typesys import Stores, get_typestore
    from gravbal_analysis.bag.writer import BagWriter
    from gravbal_analysis.cli.trajectory import main, read_bag_states
    store = get_typestore(Stores.ROS2_JAZZY)
    JSt, H = store.types['sensor_msgs/msg/JointState'], store.types['std_msgs/msg/Header']
    T = store.types['builtin_interfaces/msg/Time']
    t, Q, V, A = _smooth(30)
    w = BagWriter(tmp_path / 'bag')
    w.add_topic('/puma560/joint_states', 'sensor_msgs/msg/JointState')
    t0 = 1_800_000_000 * 10 ** 9
    for k in range(30):
        ns = t0 + int(round(t[k] * 1e9))
        msg = JSt(header=H(stamp=T(sec=ns // 10 ** 9, nanosec=ns % 10 ** 9), frame_id=''),
                  name=list(JOINTS), position=Q[k].copy(), velocity=V[k].copy(),
                  effort=np.zeros(3))
        w.write('/puma560/joint_states', store.serialize_cdr(msg, 'sensor_msgs/msg/JointState'),
                ns, ns, sequence=k + 1)
    w.close()
    topic, names, times, pos, vel = read_bag_states(tmp_path / 'bag')
    assert topic == '/puma560/joint_states' and names == list(JOINTS)
    np.testing.assert_allclose(times, t, rtol=0, atol=1e-9)     # integer ns subtracted
    np.testing.assert_array_equal(np.array(pos), Q)
    np.testing.assert_array_equal(np.array(vel), V)
    assert main([str(tmp_path / 'bag'), '--mechanism', 'parallelogram',
                 '--output-dir', str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert '30 JointState messages on /puma560/joint_states' in out
    assert 'accelerations differentiated from the velocities' in out


def test_payload_torques_equal_rnea_with_a_point_mass_at_the_end_point(analyzer):
    """2.5 kg held: this test's models (base and mixed arm) with a point mass at the end point
    (the arm's end frame: its parent joint and placement), RNEA at every point."""
    t, Q, V, A = _smooth(60)
    mo = tr.motion(JOINTS, list(JOINTS), t, Q.tolist(), V.tolist(), A.tolist())
    res = tr.run(Jobs(Engine('inprocess'), chunk_postures=25), analyzer, mo, CW_PG, payload=2.5)
    arm = analyzer.robot.model
    base = pin.Model(arm.model)
    mixed, springs = mixed_model(analyzer.robot, CW_PG)
    for m in (base, mixed):
        m.inertias[arm.end_parent] = m.inertias[arm.end_parent] + pin.Inertia(
            2.5, np.array(arm.end_placement.translation), np.zeros((3, 3)))
    bd, md = base.createData(), mixed.createData()
    for k in range(len(t)):
        np.testing.assert_allclose(res['tau_o'][k], pin.rnea(base, bd, Q[k], V[k], A[k]),
                                   rtol=0, atol=1e-9)
        np.testing.assert_allclose(
            res['tau'][k], pin.rnea(mixed, md, Q[k], V[k], A[k])
            - spring_torque(mixed, springs, Q[k]), rtol=0, atol=1e-9)
    # the payload is felt: 2.5 kg at ~0.43-0.86 m changes the shoulder torque by N m
    unloaded = tr.run(Jobs(Engine('inprocess')), analyzer, mo, CW_PG)
    assert np.min(np.abs(res['tau_o'][:, 1] - unloaded['tau_o'][:, 1])) > 1.0


def test_urdf_panda_moveit_group_with_its_finger_joint():
    """A URDF arm (the Panda, 7 joints; its finger joints off the chain) sent as MoveIt plans it:
    the arm joints reversed and a finger joint; the torques equal RNEA on the full URDF model
    (fingers at rest) at every point."""
    from gravbal_analysis.analysis.requests import make_analyzer
    from example_robots import urdf_path
    an = make_analyzer(urdf_path('panda'))
    joints = list(an.robot.joint_names)
    assert len(joints) == 7
    rng = np.random.default_rng(11)
    t = np.cumsum(rng.uniform(0.01, 0.03, 50))
    phase = rng.uniform(0, 3, 7)
    Q = 0.3 * np.sin(1.5 * t[:, None] + phase)
    V = 0.45 * np.cos(1.5 * t[:, None] + phase)
    A = -0.675 * np.sin(1.5 * t[:, None] + phase)
    names = joints[::-1] + ['panda_finger_joint1']

    def pts(X):
        return [list(x[::-1]) + [0.0] for x in X]
    mo = tr.motion(an.robot.joint_names, names, t, pts(Q), pts(V), pts(A))
    assert mo.ignored == ('panda_finger_joint1',)
    res = tr.run(Jobs(Engine('inprocess')), an, mo, 'none')
    full = pin.buildModelFromUrdf(urdf_path('panda'))
    d = full.createData()
    iq = [full.joints[full.getJointId(j)].idx_q for j in joints]
    iv = [full.joints[full.getJointId(j)].idx_v for j in joints]
    for k in range(len(t)):
        q, v, a = np.zeros(full.nq), np.zeros(full.nv), np.zeros(full.nv)
        q[iq], v[iv], a[iv] = Q[k], V[k], A[k]
        np.testing.assert_allclose(res['tau_o'][k], pin.rnea(full, d, q, v, a)[iv], rtol=0,
                                   atol=1e-9)

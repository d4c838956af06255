"""live.stream: the batched balancer core gives, for every state of a batch, what the per-state
path gives (live.joint_state.balance: ABA, RNEA and the mechanisms' own torques, one state at a
time), in order, whatever the batch holds; bad states in a batch are skipped with their reason
and the others still answered; states beyond the robot's physical limits are skipped; messages
stay short whatever the input."""
import struct

import numpy as np
import pytest

from gravbal_analysis.live import cdr
from gravbal_analysis.live.joint_state import MalformedState, balance
from gravbal_analysis.live.stream import BalanceStream, effort_order
from gravbal_analysis.robots.loader import load_robot

ROBOTS = {}


def robot(name):
    if name not in ROBOTS:
        ROBOTS[name] = load_robot(name)
    return ROBOTS[name]


def states(name, rng, n=40):
    """Random moving states inside the analysed region (PUMA) or around the Delta's home."""
    if name == 'puma560':
        Q = rng.uniform([-np.pi, -2.0, 0.5], [np.pi, 0.5, 3.5], (n, 3))
    else:
        Q = rng.uniform(0.3, 1.0, (n, 3))
    V, A = rng.uniform(-2, 2, (n, 3)), rng.uniform(-5, 5, (n, 3))
    return Q, V, A


def raw(names, Q, V, T, frame=''):
    rows = cdr.encode_joint_states(names, frame, Q, V, T)
    return [cdr.ENCAPSULATION + struct.pack('<iI', 100, k) + r for k, r in enumerate(rows)]


@pytest.mark.parametrize('name, mechanism', [('puma560', 'none'), ('puma560', 'counterweight'),
                                             ('puma560', 'parallelogram'), ('delta', 'none'),
                                             ('delta', 'pantograph')])
@pytest.mark.parametrize('design', ['physical', 'thesis'])
def test_batch_equals_the_per_state_path(rng, name, mechanism, design):
    r = robot(name)
    Q, V, A = states(name, rng)
    T = r.inverse_dynamics(Q, V, A)             # what the simulator puts in the effort
    s = BalanceStream(r, mechanism, design=design)
    moving = np.arange(len(Q)) % 3 != 0         # every third state standing
    b = s.evaluate_batch(Q, V, T, moving)
    assert b.ok.all(), b.reasons
    for k in range(len(Q)):
        ref = (balance(r, mechanism, design, Q[k], V[k], A[k]) if moving[k]
               else balance(r, mechanism, design, Q[k]))
        assert b.gravity[k] == pytest.approx(ref.gravity, abs=1e-9)
        assert b.compensation[k] == pytest.approx(ref.compensation, abs=1e-9)
        assert b.residual[k] == pytest.approx(ref.residual, abs=1e-9)
        assert b.standing[k] == pytest.approx(ref.gravity - ref.compensation, abs=1e-9)
    assert b.force == pytest.approx(balance(r, mechanism, design, Q[0]).force)


@pytest.mark.parametrize('name, mechanism', [('puma560', 'parallelogram'),
                                             ('delta', 'pantograph')])
def test_raw_batch_answers_every_state_in_order_with_its_header(rng, name, mechanism):
    r = robot(name)
    Q, V, A = states(name, rng, 25)
    T = r.inverse_dynamics(Q, V, A)
    s = BalanceStream(r, mechanism)
    names = list(r.joint_names)
    perm = [2, 0, 1]                             # the messages list the joints in another order
    datas = raw([names[i] for i in perm], Q[:, perm], V[:, perm], T[:, perm], frame='base')
    out = s.balance_raw(datas)
    assert out.skipped == [] and out.rows == list(range(25))
    from rclpy.serialization import deserialize_message
    from gravbal_msgs.msg import BalanceTorque
    for k, data in enumerate(out.messages):
        m = deserialize_message(data, BalanceTorque)
        assert (m.header.stamp.sec, m.header.stamp.nanosec, m.header.frame_id) == (100, k, 'base')
        assert list(m.joint_names) == names and list(m.position) == Q[k].tolist()
        ref = balance(r, mechanism, 'physical', Q[k], V[k], A[k])
        assert np.array(m.residual_torque) == pytest.approx(ref.residual, abs=1e-9)
        assert np.array(m.gravity_torque) == pytest.approx(ref.gravity, abs=1e-9)
        assert (m.compensation_force.x, m.compensation_force.y, m.compensation_force.z) == \
            pytest.approx(ref.force)
    assert out.stamps_ns == [100 * 10 ** 9 + k for k in range(25)]


def test_bad_states_in_a_batch_are_skipped_with_their_reason(rng):
    r = robot('puma560')
    s = BalanceStream(r, 'parallelogram')
    Q, V, A = states('puma560', rng, 6)
    T = r.inverse_dynamics(Q, V, A)
    J = list(r.joint_names)
    good = raw(J, Q, V, T)
    nan = raw(J, np.where(np.eye(6, 3, dtype=bool), np.nan, Q), V, T)
    fast = raw(J, Q, np.full((6, 3), 1e100), T)         # beyond any physical limit
    hard = raw(J, Q, V, np.full((6, 3), 1e7))            # an effort no actuator gives
    short = raw(J[:2], Q[:, :2], V[:, :2], T[:, :2])
    many = raw([f'j{i}' for i in range(100_000)], np.zeros((1, 100_000)), np.zeros((1, 0)),
               np.zeros((1, 0)))
    mixed = raw(J, Q[:1], np.zeros((1, 0)), np.zeros((1, 0)))     # standing: no velocity
    batch = [good[0], nan[1], fast[2], b'junk', hard[3], short[4], many[0], good[5], mixed[0]]
    out = s.balance_raw(batch)
    assert out.rows == [0, 7, 8]
    why = dict(out.skipped)
    assert sorted(why) == [1, 2, 3, 4, 5, 6]
    assert 'non-finite' in why[1] and 'position' in why[1]
    assert 'beyond the physical limits' in why[2] and 'c(q, qd)' in why[2]
    assert 'decode' in why[3]
    assert 'beyond the physical limits' in why[4] and 'effort' in why[4]
    assert 'not the joints of puma560' in why[5] and 'not the joints' in why[6]
    assert all(len(w) < 600 for w in why.values())         # 10^5 names are not echoed
    ref = [balance(r, 'parallelogram', 'physical', Q[k], V[k], A[k]) for k in (0, 5)]
    assert out.standing[0] == pytest.approx(ref[0].gravity - ref[0].compensation, abs=1e-9)
    assert out.standing[1] == pytest.approx(ref[1].gravity - ref[1].compensation, abs=1e-9)


def test_an_unreachable_delta_posture_is_skipped_and_the_batch_goes_on(rng):
    r = robot('delta')
    s = BalanceStream(r, 'pantograph')
    Q, V, A = states('delta', rng, 5)
    T = r.inverse_dynamics(Q, V, A)
    Q2, V2, T2 = Q.copy(), V.copy(), T.copy()
    Q2[2] = [3.14, 0.0, 0.0]                             # the parallelograms cannot close
    b = s.evaluate_batch(Q2, V2, T2)
    assert b.ok.tolist() == [True, True, False, True, True]
    assert 'cannot evaluate' in b.reasons[2]
    for k in (0, 1, 3, 4):
        assert b.residual[k] == pytest.approx(balance(r, 'pantograph', 'physical', Q[k], V[k],
                                                      A[k]).residual, abs=1e-9)
    with pytest.raises(MalformedState, match='cannot evaluate'):
        s.evaluate(r.joint_names, [3.14, 0.0, 0.0])


def test_limit_factor_bounds_what_is_physical():
    r = robot('puma560')
    q = np.array([[0.0, -0.5, 2.5]])
    g = r.gravity(q)[0]
    # holding still needs g(q): within 10 x the limits, beyond them when the limit is shrunk
    assert BalanceStream(r, 'none').evaluate_batch(q).ok[0]
    tight = BalanceStream(r, 'none', limit_factor=1.0)
    T = np.array([r.torque_limits * 1.01])
    b = tight.evaluate_batch(q, np.zeros((1, 3)), T, np.array([True]))
    assert not b.ok[0] and 'effort' in b.reasons[0]
    assert np.abs(g).max() < r.torque_limits.max()
    with pytest.raises(ValueError, match='limit_factor'):
        BalanceStream(r, 'none', limit_factor=0.5)


def test_effort_order():
    r = robot('puma560')
    assert effort_order(r, []) == [0, 1, 2]
    assert effort_order(r, ['joint_3', 'joint_1']) == [2, 0]
    for bad in (['joint_1', 'joint_1'], ['elbow'], ['x' * 10 ** 5]):
        with pytest.raises(ValueError, match='effort_command_joints') as e:
            effort_order(r, bad)
        assert len(str(e.value)) < 400


def test_a_joint_state_of_more_joints_gives_the_robots(rng):
    """/joint_states of a joint_state_broadcaster names every joint (a gripper too): the
    robot's joints are taken by name, the others ignored."""
    r = robot('puma560')
    Q, V, A = states('puma560', rng, 4)
    T = r.inverse_dynamics(Q, V, A)
    names = ['finger', 'joint_2', 'joint_3', 'joint_1']

    def X(a):                   # the message's columns: finger, joint_2, joint_3, joint_1
        return np.column_stack([np.full(len(a), 9.0), a[:, 1], a[:, 2], a[:, 0]])
    out = BalanceStream(r, 'parallelogram').balance_raw(raw(names, X(Q), X(V), X(T)))
    assert out.skipped == [] and len(out.messages) == 4
    for k in range(4):
        ref = balance(r, 'parallelogram', 'physical', Q[k], V[k], A[k])
        assert out.standing[k] == pytest.approx(ref.gravity - ref.compensation, abs=1e-9)

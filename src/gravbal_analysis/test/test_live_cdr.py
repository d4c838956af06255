"""live.cdr: the hand-written CDR of JointState, BalanceTorque and Float64MultiArray is byte for
byte what an independent serializer (rosbags' typestore) writes, and decodes what it writes, in
both byte orders; rclpy reads it back."""
import struct
from pathlib import Path

import numpy as np
import pytest
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from gravbal_analysis.live import cdr

MSG = Path(__file__).resolve().parents[2] / 'gravbal_msgs' / 'msg' / 'BalanceTorque.msg'
JS, BT, FA = ('sensor_msgs/msg/JointState', 'gravbal_msgs/msg/BalanceTorque',
              'std_msgs/msg/Float64MultiArray')


@pytest.fixture(scope='module')
def ts():
    store = get_typestore(Stores.ROS2_JAZZY)
    store.register(get_types_from_msg(MSG.read_text(), BT))
    return store


def joint_state(ts, sec, nsec, frame, names, p, v, e):
    T = ts.types
    stamp = T['builtin_interfaces/msg/Time'](sec=sec, nanosec=nsec)
    return T[JS](header=T['std_msgs/msg/Header'](stamp=stamp, frame_id=frame), name=list(names),
                 position=np.array(p, float), velocity=np.array(v, float),
                 effort=np.array(e, float))


CASES = [('', ['joint_1', 'joint_2', 'joint_3'], 3, 3, 3),
         ('x', ['a'], 1, 0, 1),
         ('base_link', ['theta_1', 'theta_2', 'theta_3'], 3, 0, 0),
         ('abc', ['j'] * 0, 0, 0, 0),
         ('abcdefg', ['j1', 'joint_two', 'j_3', 'joint_4', 'x5'], 5, 5, 0)]


@pytest.mark.parametrize('frame, names, n_p, n_v, n_e', CASES)
def test_joint_state_encode_and_decode_match_rosbags(ts, rng, frame, names, n_p, n_v, n_e):
    p, v, e = rng.normal(size=n_p), rng.normal(size=n_v), rng.normal(size=n_e)
    ref = bytes(ts.serialize_cdr(joint_state(ts, 12, 345, frame, names, p, v, e), JS))
    if n_p == n_v == n_e:     # the simulator's encoder writes rows of equal length
        (row,) = cdr.encode_joint_states(names, frame, p[None], v[None], e[None])
        assert cdr.ENCAPSULATION + struct.pack('<iI', 12, 345) + row == ref
    for data in (ref, bytes(ts.serialize_cdr(joint_state(ts, 12, 345, frame, names, p, v, e),
                                             JS, little_endian=False))):
        d = cdr.decode_joint_state(data)
        assert d.names == tuple(names) and d.stamp_ns == 12 * 10 ** 9 + 345
        assert d.header == cdr.header_bytes(12, 345, frame) == ref[4:4 + len(d.header)]
        for got, want in ((d.position, p), (d.velocity, v), (d.effort, e)):
            assert np.frombuffer(got, '<f8').tolist() == want.tolist()


def test_names_are_decoded_again_when_the_bytes_differ(ts):
    a = bytes(ts.serialize_cdr(joint_state(ts, 1, 2, '', ['j1', 'j2'], [1, 2], [], []), JS))
    b = bytes(ts.serialize_cdr(joint_state(ts, 1, 2, '', ['j1', 'jX'], [1, 2], [], []), JS))
    assert cdr.decode_joint_state(a).names == ('j1', 'j2')
    assert cdr.decode_joint_state(b).names == ('j1', 'jX')
    assert cdr.decode_joint_state(a).names == ('j1', 'j2')


@pytest.mark.parametrize('data', [b'', b'\x00\x01\x00\x00', b'\x07\x07\x00\x00' + bytes(40),
                                  b'\x00\x01\x00\x00' + bytes(8) + b'\xff\xff\xff\x7f'])
def test_garbage_is_a_cdr_error(data):
    with pytest.raises(cdr.CdrError):
        cdr.decode_joint_state(data)


def test_truncated_messages_are_cdr_errors(ts):
    ref = bytes(ts.serialize_cdr(joint_state(ts, 1, 2, 'f', ['a', 'b'], [1, 2], [3, 4], [5, 6]),
                                 JS))
    for n in range(16, len(ref) - 1):
        with pytest.raises(cdr.CdrError):
            cdr.decode_joint_state(ref[:n])


@pytest.mark.parametrize('frame', ['', 'x', 'ab', 'abc', 'base', 'base_link', 'world_frame'])
def test_balance_torque_matches_rosbags(ts, rng, frame):
    names = ['joint_1', 'joint_2', 'joint_3']
    header = cdr.header_bytes(7, 8, frame)
    Q, G, C, R = (rng.normal(size=(2, 3)) for _ in range(4))
    enc = cdr.BalanceTorqueEncoder('puma560', 'parallelogram', names)
    out = enc.encode([header, header], Q, G, C, R, (0.0, 0.0, 931.7))
    T = ts.types
    for k, data in enumerate(out):
        m = ts.deserialize_cdr(data, BT)
        assert (m.header.frame_id, m.header.stamp.sec, m.header.stamp.nanosec) == (frame, 7, 8)
        assert (m.robot, m.mechanism, list(m.joint_names)) == ('puma560', 'parallelogram', names)
        for f, a in (('position', Q), ('gravity_torque', G), ('compensation_torque', C),
                     ('residual_torque', R)):
            assert getattr(m, f).tolist() == a[k].tolist()
        assert (m.compensation_force.x, m.compensation_force.z) == (0.0, 931.7)
        assert bytes(ts.serialize_cdr(m, BT)) == data
        assert isinstance(m, T[BT])


def test_balance_torque_from_rclpy_reads_back():
    from rclpy.serialization import deserialize_message
    from gravbal_msgs.msg import BalanceTorque
    enc = cdr.BalanceTorqueEncoder('delta', 'pantograph', ['theta_1', 'theta_2', 'theta_3'])
    header = cdr.header_bytes(1, 2, 'base')
    one = np.array([[1.0, 2.0, 3.0]])
    (data,) = enc.encode([header], one, 2 * one, 3 * one, 4 * one, (0.0, 0.0, 5.0))
    m = deserialize_message(data, BalanceTorque)
    assert m.robot == 'delta' and list(m.residual_torque) == [4.0, 8.0, 12.0]
    assert m.header.frame_id == 'base' and m.compensation_force.z == 5.0


@pytest.mark.parametrize('m', [0, 1, 3, 7])
def test_float64_multi_array_matches_rosbags(ts, rng, m):
    X = rng.normal(size=(3, m))
    for row, data in zip(X, cdr.Float64ArrayEncoder(m).encode(X)):
        msg = ts.deserialize_cdr(data, FA)
        assert msg.data.tolist() == row.tolist() and msg.layout.dim == []
        assert bytes(ts.serialize_cdr(msg, FA)) == data


def test_batch_decoding_equals_one_by_one(ts, rng):
    """Messages of several layouts (names, lengths, frame ids, byte orders) mixed in a batch:
    the grouped decoder gives every message what decode_joint_state gives it."""
    datas = []
    for k in range(60):
        names, frame = [['a', 'b', 'c'], ['a', 'bb', 'c'], ['x']][k % 3], ['', 'f', 'ab'][k % 2]
        m = len(names)
        nv = [m, 0][k % 4 == 1]
        msg = joint_state(ts, k, 10 * k, frame, names, rng.normal(size=m), rng.normal(size=nv),
                          rng.normal(size=m))
        datas.append(bytes(ts.serialize_cdr(msg, JS, little_endian=k % 7 != 3)))
    datas.insert(5, b'garbage')
    groups, errors = cdr.decode_joint_states(datas)
    assert [i for i, _ in errors] == [5]
    seen = {}
    for g in groups:
        for j, i in enumerate(g.rows):
            seen[i] = (g.names, g.headers[j], g.stamps_ns[j], g.position[j].tolist(),
                       g.velocity[j].tolist(), g.effort[j].tolist())
    assert sorted(seen) == [i for i in range(len(datas)) if i != 5]
    for i, got in seen.items():
        d = cdr.decode_joint_state(datas[i])
        want = (d.names, d.header, d.stamp_ns) + tuple(
            np.frombuffer(b, '<f8').tolist() for b in (d.position, d.velocity, d.effort))
        assert got == want


@pytest.mark.parametrize('count', [1, 2, 17, 300])
def test_batch_stamps_are_the_headers(ts, rng, count):
    """The grouped decoder's stamps, one message or many of a layout, against the (sec,
    nanosec) the serializer wrote, sec * 10^9 + nanosec: negative seconds and nanoseconds at
    the top of uint32 included."""
    secs = rng.integers(-2 ** 31, 2 ** 31, count)
    nsecs = rng.integers(0, 2 ** 32, count)
    secs[0], nsecs[0] = -1, 2 ** 32 - 1
    datas = [bytes(ts.serialize_cdr(joint_state(ts, int(s), int(n), 'f', ['a', 'b'],
                                                [1.0, 2.0], [], []), JS))
             for s, n in zip(secs, nsecs)]
    cdr.decode_joint_states(datas[:1])           # the layout is learnt from the first
    groups, errors = cdr.decode_joint_states(datas)
    assert not errors and len(groups) == 1 and groups[0].rows == list(range(count))
    assert groups[0].stamps_ns == [int(s) * 10 ** 9 + int(n) for s, n in zip(secs, nsecs)]

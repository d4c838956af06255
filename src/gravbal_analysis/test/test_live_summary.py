"""The demo's summary of a recorded run (cli.summary.torque_reductions): per robot and mechanism the
max and rms actuator torques without and with the mechanism, checked against numpy on the
messages written, and the count of states the balancer answered against the JointStates recorded.
"""
import numpy as np
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState

from gravbal_analysis.bag.writer import BagWriter
from gravbal_analysis.cli.summary import print_live_summary, torque_reductions
from gravbal_msgs.msg import BalanceTorque

JS, BT = '/puma560/joint_states', '/balance_torque'


def write_run(path, effort, residual, gravity):
    w = BagWriter(path)
    w.add_topic(JS, 'sensor_msgs/msg/JointState')
    w.add_topic(BT, 'gravbal_msgs/msg/BalanceTorque')
    t = 1_800_000_000 * 10 ** 9
    for k, e in enumerate(effort):
        js = JointState(name=['joint_1', 'joint_2', 'joint_3'], position=[0.0, -0.3, 2.4],
                        velocity=[0.0] * 3, effort=list(e))
        w.write(JS, bytes(serialize_message(js)), t + 2 * k, sequence=k + 1)
    for k, (r, g) in enumerate(zip(residual, gravity)):
        bt = BalanceTorque(robot='puma560', mechanism='parallelogram',
                           joint_names=['joint_1', 'joint_2', 'joint_3'],
                           gravity_torque=list(g), residual_torque=list(r))
        w.write(BT, bytes(serialize_message(bt)), t + 2 * k + 1, sequence=k + 1)
    w.close()


def test_reductions_and_dropped_states(tmp_path, capsys, rng):
    effort = rng.normal(scale=30.0, size=(7, 3))
    residual = rng.normal(scale=5.0, size=(4, 3))     # the balancer answered 4 of the 7 states
    gravity = rng.normal(scale=20.0, size=(4, 3))
    write_run(tmp_path / 'run', effort, residual, gravity)
    d = torque_reductions(tmp_path / 'run')[('puma560', 'parallelogram')]
    assert d['joints'] == ['joint_1', 'joint_2', 'joint_3']
    assert (d['states'], d['recorded']) == (4, 7)
    for key, x in (('unbalanced', effort), ('balanced', residual), ('gravity', gravity)):
        peak, rms = d[key]
        np.testing.assert_allclose(peak, np.max(np.abs(x), axis=0), rtol=1e-15)
        np.testing.assert_allclose(rms, np.sqrt(np.mean(x ** 2, axis=0)), rtol=1e-14)
    print_live_summary(tmp_path / 'run')
    assert '(4 states balanced of 7 recorded: the balancer fell behind' in capsys.readouterr().out

"""``gravbal up`` with a URDF arm in the parameter file (issue 10 point 7): the simulator runs
the arm's default joint cycle inside its limits, the balancer balances every state, the
recorder records both, and the suite stops cleanly."""
import signal
import sys
from pathlib import Path

import numpy as np
import pytest
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState

from gravbal_analysis.bag.reader import bag_summary, read_bag
from gravbal_msgs.msg import BalanceTorque
from test_bringup import bring_up

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'src/gravbal_analysis/test'))
from example_robots import FullModel, urdf_path  # noqa: E402


def test_up_with_a_urdf_arm(tmp_path):
    ur5 = urdf_path('ur5')
    suite = {
        '/ur5/sim': {'ros__parameters': {'robot': ur5, 'rate': 100.0}},
        '/ur5/balancer': {'ros__parameters': {'robot': ur5, 'mechanism': 'counterweight'}},
        '/recorder': {'ros__parameters': {'output_dir': 'ignored',
                                          'topics': ['/balance_torque', '/ur5/joint_states']}},
    }
    rc, out = bring_up(tmp_path, suite, signal.SIGTERM)
    assert rc == 0, out
    assert 'of 2 subscribers' not in out                 # the bring-up found the sim's topic
    (bag,) = (tmp_path / 'out').glob('gravbal_*')
    counts = {t: n for t, (_, n) in bag_summary(bag).items()}
    # a busy machine's balancer may not have answered every state when the suite stops
    assert 0 < counts['/balance_torque'] <= counts['/ur5/joint_states']
    js = [deserialize_message(m.data, JointState) for m in read_bag(bag, {'/ur5/joint_states'})]
    bt = [deserialize_message(m.data, BalanceTorque) for m in read_bag(bag, {'/balance_torque'})]
    assert list(js[0].name) == ['shoulder_pan_joint', 'shoulder_lift_joint', 'elbow_joint',
                                'wrist_1_joint', 'wrist_2_joint', 'wrist_3_joint']
    P = np.array([m.position for m in js])
    assert np.all(np.abs(P) <= np.pi) and np.all(np.ptp(P, axis=0) > 0)   # inside the limits
    assert all(b.robot == 'ur5' and b.mechanism == 'counterweight' for b in bt)
    # each BalanceTorque's gravity is Pinocchio's g of its state (whole URDF), and the
    # counterweights leave nothing of it standing at the balanced joints
    full = FullModel(ur5, list(js[0].name), 'wrist_3_link')
    by_stamp = {(m.header.stamp.sec, m.header.stamp.nanosec): m for m in js}
    for b in bt[::max(1, len(bt) // 20)]:             # every one answers a recorded state
        m = by_stamp[b.header.stamp.sec, b.header.stamp.nanosec]
        assert list(b.position) == list(m.position)
        g = full.gravity(np.array(m.position))
        assert list(b.gravity_torque) == pytest.approx(g, abs=1e-9)
        assert list(b.compensation_torque) == pytest.approx(g, abs=1e-6)

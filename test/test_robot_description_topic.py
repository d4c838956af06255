"""A URDF published on /robot_description (std_msgs/String, reliable, transient local, as
robot_state_publisher does) before the nodes start: the analyser serves it, the balancer
balances its joint states, a republished URDF replaces the robot, and a bad one is refused
while the node keeps serving the others."""
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from gravbal_msgs.msg import BalanceTorque
from gravbal_msgs.srv import DesignBalancer, EvaluatePosture

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'src/gravbal_analysis/test'))
from example_robots import FullModel, urdf_path  # noqa: E402
from waiting import Stalled, spinner, wait_count, wait_for  # noqa: E402

NS = '/rd'
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
STATES = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
Q = [0.3, -1.1, 1.4, -0.6, 0.8, 0.2]


@pytest.fixture(scope='module')
def setup(processes, caller, ros_node):
    text = Path(urdf_path('ur5')).read_text()
    pubs = {t: ros_node.create_publisher(String, t, LATCHED)
            for t in ('/robot_description', '/broken_description')}
    pubs['/robot_description'].publish(String(data=text))
    pubs['/broken_description'].publish(String(data='<robot name="broken"><link name="a">'))
    analyser = processes('gravbal_analysis', 'analyser', ns=NS, params={
        'robots': ['puma560', '/robot_description', '/broken_description']})
    balancer = processes('gravbal_analysis', 'balancer', ns=NS, params={
        'robot': '/robot_description', 'mechanism': 'counterweight',
        'output_topic': f'{NS}/balance_torque'})
    assert caller.wait(EvaluatePosture, f'{NS}/evaluate_posture')
    yield analyser, balancer, pubs, text
    for p in pubs.values():
        ros_node.destroy_publisher(p)


def _served(caller, name, until=lambda r: r.success):
    """Call /evaluate_posture for robot ``name`` every 0.2 s until ``until(reply)`` (the analyser
    loads a published URDF as it comes: within the start-up allowance); returns the last reply."""
    last = {}

    def call():
        last['r'] = caller.call(EvaluatePosture, f'{NS}/evaluate_posture', robot=name,
                                mechanism='none', position=Q)
        if not until(last['r']):
            time.sleep(0.2)
    call()
    try:
        wait_for(lambda: until(last['r']), spin=call, what=f'{name} served')
    except Stalled:
        pass                          # the caller's assertion on the last reply says why
    return last['r']


def test_the_analyser_serves_the_published_urdf(setup, caller):
    r = _served(caller, 'ur5')
    assert r.success, r.message
    full = FullModel(urdf_path('ur5'), ['shoulder_pan_joint', 'shoulder_lift_joint',
                                        'elbow_joint', 'wrist_1_joint', 'wrist_2_joint',
                                        'wrist_3_joint'], 'wrist_3_link')
    assert list(r.gravity_torque) == pytest.approx(full.gravity(np.array(Q)), abs=1e-9)
    d = caller.call(DesignBalancer, f'{NS}/design_balancer', robot='ur5',
                    mechanism='parallelogram')
    assert d.success and 'elbow_joint' in d.balanced_joints
    bad = caller.call(EvaluatePosture, f'{NS}/evaluate_posture', robot='broken',
                      mechanism='none', position=[0.0])
    assert not bad.success
    assert 'not loaded: /broken_description: /broken_description: not a URDF' in bad.message
    puma = caller.call(EvaluatePosture, f'{NS}/evaluate_posture', robot='puma560',
                       mechanism='counterweight', position=[0.0, -0.5, 3.0])
    assert puma.success and all(p.poll() is None for p in setup[:2])


def test_the_balancer_balances_the_published_urdfs_states(setup, ros_node):
    got = []
    sub = ros_node.create_subscription(BalanceTorque, f'{NS}/balance_torque', got.append,
                                       STATES)
    pub = ros_node.create_publisher(JointState, '/ur5/joint_states', STATES)
    try:
        matched = lambda: (pub.get_subscription_count(), sub.get_publisher_count())  # noqa: E731
        wait_for(lambda: min(matched()) >= 1, matched, spin=spinner(ros_node, 0.1),
                 what='the balancer matched both ways')
        names = ['elbow_joint', 'shoulder_pan_joint', 'shoulder_lift_joint', 'wrist_1_joint',
                 'wrist_2_joint', 'wrist_3_joint']
        order = [1, 2, 0, 3, 4, 5]
        pos = [Q[order.index(k)] for k in range(6)]
        pub.publish(JointState(name=names, position=pos))
        wait_count(lambda: len(got), 1, spin=spinner(ros_node), what='the balance torque')
    finally:
        ros_node.destroy_subscription(sub)
        ros_node.destroy_publisher(pub)
    assert len(got) == 1
    m = got[0]
    assert m.robot == 'ur5' and m.mechanism == 'counterweight'
    assert list(m.position) == pytest.approx(Q)
    full = FullModel(urdf_path('ur5'), list(m.joint_names), 'wrist_3_link')
    assert list(m.gravity_torque) == pytest.approx(full.gravity(np.array(Q)), abs=1e-9)
    assert np.max(np.abs(m.residual_torque)) < 1e-6       # every UR5 joint: balanced or vertical


def test_a_republished_urdf_replaces_the_robot(setup, caller):
    _, _, pubs, text = setup
    heavier = text.replace('<mass value="0.1879"/>', '<mass value="1.1879"/>')
    assert heavier != text
    pubs['/robot_description'].publish(String(data=heavier))
    import pinocchio as pin
    old, new = (pin.buildModelFromXML(t) for t in (text, heavier))
    want = pin.computeGeneralizedGravity(new, new.createData(), np.array(Q))
    before = pin.computeGeneralizedGravity(old, old.createData(), np.array(Q))
    assert np.max(np.abs(want - before)) > 0.1        # a kilogram more on the wrist
    r = _served(caller, 'ur5', lambda r: r.success and np.allclose(r.gravity_torque, want,
                                                                   atol=1e-9))
    assert list(r.gravity_torque) == pytest.approx(want, abs=1e-9)

"""Hostile robot descriptions on the topics the analyser and a balancer read robots from
(issue 26, point 3): neither process dies, each description is refused with a message naming
the limit or the defect (models/description_limits.py), and the robots served before (the
PUMA 560 and the UR5 from /robot_description) answer with the values they gave before.

The analyser serves ``/robot_description`` (robots ['puma560', '/robot_description']); every
hostile description is published there in turn (latched, as robot_state_publisher does) and the
analyser's refusal is read where it reports it: the reason of the failed entry, which a request
for an unknown robot returns ("not loaded: /robot_description: ..."). The balancer was started
on ``/robot_description`` (the UR5) and reads a topic's URDF when its ``robot`` parameter names
it: each hostile description goes to a topic of its own and the balancer is asked to use it;
the SetParameters reply carries the refusal, and it keeps balancing the UR5 exactly as before.
"""
import struct
import sys
from pathlib import Path

import numpy as np
import pytest
import rclpy
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from gravbal_msgs.msg import BalanceTorque
from gravbal_msgs.srv import EvaluatePosture

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'src/gravbal_analysis/test'))
from example_robots import FullModel, urdf_path  # noqa: E402
from test_robot_description_topic import LATCHED, STATES  # noqa: E402  (the same QoS)
from waiting import STALL_S, wait_for  # noqa: E402

NS = '/hostile'
Q_UR5 = [0.3, -1.1, 1.4, -0.6, 0.8, 0.2]
Q_PUMA = [0.0, -0.5, 3.0]
UR5_JOINTS = ['shoulder_pan_joint', 'shoulder_lift_joint', 'elbow_joint', 'wrist_1_joint',
              'wrist_2_joint', 'wrist_3_joint']

LINK = ('<link name="{0}"><inertial><mass value="{1}"/><origin xyz="0 0 0.05"/><inertia '
        'ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>')
JOINT = ('<joint name="{0}" type="revolute"><parent link="{1}"/><child link="{2}"/><origin '
         'xyz="0 0 0.1"/><axis xyz="0 1 0"/><limit effort="10" lower="-3" upper="3" '
         'velocity="1"/></joint>')


def chain(n_links, name='chain', mass='1'):
    return (f'<robot name="{name}"><link name="l0"/>'
            + ''.join(LINK.format(f'l{i}', mass) + JOINT.format(f'j{i}', f'l{i-1}', f'l{i}')
                      for i in range(1, n_links)) + '</robot>')


def billion_laughs():
    ents = ''.join(f'<!ENTITY lol{i} "{("&lol" + str(i - 1) + ";") * 10}">' for i in range(1, 10))
    return ('<?xml version="1.0"?><!DOCTYPE lolz [<!ENTITY lol0 "lol">' + ents
            + ']><robot name="&lol9;"><link name="a"/></robot>')


def cdr_string(data: bytes) -> bytes:
    """std_msgs/String serialised (little-endian CDR) around any bytes, valid UTF-8 or not."""
    return b'\x00\x01\x00\x00' + struct.pack('<I', len(data) + 1) + data + b'\x00'


UR5 = Path(urdf_path('ur5')).read_text()
BIG = 50 * 2 ** 20
#: name -> (the document as published, what the refusal must say)
HOSTILE = {
    'chain5000': (chain(5000), '5,000 links > the limit of 1,000 (max_links)'),
    'deep_chain': (chain(600), '257 joints of chain depth (or more) > the limit of 256 '
                               '(max_chain_depth)'),
    'fifty_mb': (('<robot name="big"><!--' + 'x' * (BIG - 33) + '--></robot>'),
                 f'{BIG:,} bytes > the limit of 4,194,304 (max_bytes)'),
    'nested': ('<robot name="deep">' + '<a>' * 100_000 + '</a>' * 100_000 + '</robot>',
               '65 levels of XML nesting (or more) > the limit of 64 (max_depth)'),
    'billion_laughs': (billion_laughs(), 'a DTD (<!DOCTYPE ...>): DTDs and entity declarations'
                                         ' are refused'),
    'not_utf8': (UR5.encode().replace(b'name="ur5"', b'name="ur5\xff\xfe"', 1),
                 'not UTF-8: byte'),
    'nan_masses': (chain(4, name='nan_arm', mass='nan'),
                   'link l1: <mass value="nan">: expected 1 finite decimal number'),
    'joint_cycle': (chain(3, name='cyclic').replace(
        '</robot>', LINK.format('c', 1) + LINK.format('d', 1) + JOINT.format('jc', 'c', 'd')
        + JOINT.format('jd', 'd', 'c') + '</robot>'),
        'closed chain: links c, d form a loop (joint cycle)'),
    'duplicate_names': (UR5.replace('</robot>', '<link name="wrist_3_link"/></robot>'),
                        "duplicate link name 'wrist_3_link'"),
}


assert len(HOSTILE['fifty_mb'][0]) == BIG and b'\xff' in HOSTILE['not_utf8'][0]
assert "name='wrist_3_link'" not in UR5 and UR5.count('<link name="wrist_3_link"') == 1


def publish(pub, doc):
    pub.publish(cdr_string(doc) if isinstance(doc, bytes) else String(data=doc))


def ur5_state_msg():
    return JointState(name=UR5_JOINTS, position=Q_UR5)


@pytest.fixture(scope='module')
def setup(processes, caller, ros_node):
    pub = ros_node.create_publisher(String, '/robot_description', LATCHED)
    pub.publish(String(data=UR5))
    analyser = processes('gravbal_analysis', 'analyser', ns=NS, params={
        'robots': ['puma560', '/robot_description']})
    balancer = processes('gravbal_analysis', 'balancer', ns=NS, params={
        'robot': '/robot_description', 'mechanism': 'counterweight',
        'output_topic': f'{NS}/balance_torque'})
    got = []
    sub = ros_node.create_subscription(BalanceTorque, f'{NS}/balance_torque', got.append,
                                       STATES)
    states = ros_node.create_publisher(JointState, '/ur5/joint_states', STATES)
    spin = lambda: rclpy.spin_once(ros_node, timeout_sec=0.05)  # noqa: E731
    wait_for(lambda: caller.wait(EvaluatePosture, f'{NS}/evaluate_posture', 0.1)
             and _evaluate(caller, 'ur5').success, what='the analyser serving the UR5')
    wait_for(lambda: states.get_subscription_count() >= 1 and sub.get_publisher_count() >= 1,
             what='the balancer matched', spin=spin)
    yield {'analyser': analyser, 'balancer': balancer, 'pub': pub, 'got': got,
           'states': states, 'spin': spin}
    ros_node.destroy_subscription(sub)
    ros_node.destroy_publisher(states)
    ros_node.destroy_publisher(pub)


def _evaluate(caller, robot):
    q = Q_UR5 if robot == 'ur5' else Q_PUMA
    return caller.call(EvaluatePosture, f'{NS}/evaluate_posture', timeout=4 * STALL_S,
                       robot=robot,
                       mechanism='counterweight', position=q)


def _balanced(s):
    """One UR5 state through the balancer: its BalanceTorque."""
    n = len(s['got'])
    s['states'].publish(ur5_state_msg())
    wait_for(lambda: len(s['got']) > n, what='a BalanceTorque', spin=s['spin'])
    return s['got'][-1]


def _alive(s):
    return [s[k].poll() for k in ('analyser', 'balancer')] == [None, None]


def test_hostile_descriptions_are_refused_and_the_robots_served_stay(setup, caller, ros_node):
    s = setup
    full = FullModel(urdf_path('ur5'), UR5_JOINTS, 'wrist_3_link')
    ur5_gravity = full.gravity(np.array(Q_UR5))               # Pinocchio on the whole URDF
    before = {r: _evaluate(caller, r) for r in ('puma560', 'ur5')}
    assert all(b.success for b in before.values()), [b.message for b in before.values()]
    assert list(before['ur5'].gravity_torque) == pytest.approx(ur5_gravity, abs=1e-9)
    torque_before = _balanced(s)
    assert list(torque_before.gravity_torque) == pytest.approx(ur5_gravity, abs=1e-9)

    refusals = {}
    for case, (doc, want) in HOSTILE.items():
        # the analyser: the hostile description replaces the UR5's on /robot_description
        publish(s['pub'], doc)

        def reason():
            r = caller.call(EvaluatePosture, f'{NS}/evaluate_posture', timeout=4 * STALL_S,
                            robot='nobody', mechanism='none', position=[0.0])
            return r.message.partition('not loaded: /robot_description: ')[2]
        got = wait_for(lambda: want in reason(), reason, what=f'{case}: the analyser refusing')
        assert 'robot description refused' in got, got
        refusals[case] = got
        # the balancer: the same description on a topic of its own, named as its robot
        topic = f'/hostile_description/{case}'
        pub = ros_node.create_publisher(String, topic, LATCHED)
        try:
            publish(pub, doc)
            r = caller.call(SetParameters, f'{NS}/balancer/set_parameters',
                            timeout=10 * STALL_S,
                            parameters=[Parameter(name='robot', value=ParameterValue(
                                type=ParameterType.PARAMETER_STRING, string_value=topic))])
        finally:
            ros_node.destroy_publisher(pub)
        assert not r.results[0].successful
        assert want in r.results[0].reason, (case, r.results[0].reason)
        assert _alive(s), (case, s['analyser'].poll(), s['balancer'].poll())
        # the robots served before answer as before
        for robot, b in before.items():
            a = _evaluate(caller, robot)
            assert a.success, (case, a.message)
            assert list(a.gravity_torque) == list(b.gravity_torque)
            assert list(a.residual_torque) == list(b.residual_torque)
            assert (a.acceleration_radius_unbalanced, a.acceleration_radius) == (
                b.acceleration_radius_unbalanced, b.acceleration_radius)
        t = _balanced(s)
        assert (t.robot, list(t.joint_names)) == (torque_before.robot,
                                                  list(torque_before.joint_names))
        assert list(t.gravity_torque) == list(torque_before.gravity_torque)
        assert list(t.residual_torque) == list(torque_before.residual_torque)
    assert sorted(refusals) == sorted(HOSTILE)
    assert _alive(s)

"""The balancer node in its own process: malformed JointStates are skipped (nothing published,
the node keeps going), robot and mechanism change at run time through the parameter service,
and changes that do not validate are refused."""
import time

import numpy as np
import pytest
import rclpy
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters, SetParametersAtomically
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

from gravbal_msgs.msg import BalanceTorque
from waiting import PING, handshake, spinner, wait_count, wait_for

NODE = '/live_test/balancer'
QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)


@pytest.fixture(scope='module')
def link(processes, caller, ros_node):
    proc = processes('gravbal_analysis', 'balancer', ns='/live_test', params={
        'robot': 'puma560', 'mechanism': 'parallelogram', 'output_topic': '/live_test/out',
        'warn_period': 0.5})
    got, pings = [], []
    sub = ros_node.create_subscription(
        BalanceTorque, '/live_test/out',
        lambda m: (pings if m.header.frame_id == PING else got).append(m), QOS)
    pubs = {r: ros_node.create_publisher(JointState, f'/{r}/joint_states', QOS)
            for r in ('puma560', 'delta')}
    assert caller.wait(SetParameters, f'{NODE}/set_parameters')
    # the balancer takes our states and its outputs reach us (a ping answered: matched counts
    # on our side are not enough under load, and its first outputs would be lost)
    ping = JointState(name=J, position=[0.0, -0.5, 2.5])
    ping.header.frame_id = PING
    handshake(ros_node, pubs['puma560'], lambda: len(pings), ping)
    yield proc, got, pubs
    ros_node.destroy_subscription(sub)
    for p in pubs.values():
        ros_node.destroy_publisher(p)


def send(ros_node, got, pub, states, expect):
    """Publish JointStates, wait for ``expect`` more outputs, and a little longer for strays."""
    n0 = len(got)
    for names, pos, vel, eff in states:
        m = JointState(name=names, position=pos, velocity=vel, effort=eff)
        pub.publish(m)
    wait_count(lambda: len(got), n0 + expect, spin=spinner(ros_node),
               what=f'{expect} outputs')
    end = time.monotonic() + 1.0        # strays: a fixed window to see nothing more comes
    while time.monotonic() < end:
        rclpy.spin_once(ros_node, timeout_sec=0.05)
    return got[n0:]


def set_param(caller, name, value):
    v = ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=value)
    r = caller.call(SetParameters, f'{NODE}/set_parameters',
                    parameters=[Parameter(name=name, value=v)])
    return r.results[0]


J = ['joint_1', 'joint_2', 'joint_3']


def test_malformed_states_are_skipped_and_the_node_keeps_going(link, ros_node):
    proc, got, pubs = link
    good = (J, [0.0, -0.5, 2.5], [], [])
    nan = float('nan')
    bad = [(J, [0.0, -0.5], [], []),                         # arrays of different lengths
           (J, [0.0, -0.5, 2.5], [1.0], []),
           (['joint_1', 'joint_2', 'elbow'], [0.0, 0.0, 0.0], [], []),   # unknown joint name
           (J, [0.0, nan, 2.5], [], []),                     # NaN
           (J, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [float('inf'), 0.0, 0.0])]
    out = send(ros_node, got, pubs['puma560'], [good] + bad + [good], expect=2)
    assert len(out) == 2 and proc.poll() is None
    for m in out:
        assert list(m.position) == [0.0, -0.5, 2.5]
        assert all(np.isfinite(m.residual_torque)) and m.mechanism == 'parallelogram'


def test_names_in_another_order_are_reordered(link, ros_node):
    _, got, pubs = link
    (m,) = send(ros_node, got, pubs['puma560'], [(['joint_3', 'joint_1', 'joint_2'],
                                                  [2.5, 0.0, -0.5], [], [])], expect=1)
    assert list(m.joint_names) == J and list(m.position) == [0.0, -0.5, 2.5]


def test_mechanism_and_robot_change_at_run_time_with_validation(link, caller, ros_node):
    proc, got, pubs = link
    r = set_param(caller, 'mechanism', 'magnets')
    assert not r.successful and 'unknown mechanism' in r.reason
    r = set_param(caller, 'robot', 'kuka')
    assert not r.successful and 'unknown robot' in r.reason
    r = set_param(caller, 'design', 'ideal')
    assert not r.successful and 'design' in r.reason
    assert set_param(caller, 'mechanism', 'counterweight').successful
    (m,) = send(ros_node, got, pubs['puma560'], [(J, [0.0, -0.5, 2.5], [], [])], expect=1)
    assert m.mechanism == 'counterweight'
    assert np.abs(m.residual_torque).max() < 1e-9      # the physical counterweights balance
    # the Delta needs its own mechanism: switching the robot alone would not validate
    r = set_param(caller, 'robot', 'delta')
    assert not r.successful and 'mechanism' in r.reason
    v = ParameterValue(type=ParameterType.PARAMETER_STRING, string_value='delta')
    w = ParameterValue(type=ParameterType.PARAMETER_STRING, string_value='pantograph')
    res = caller.call(SetParametersAtomically, f'{NODE}/set_parameters_atomically', parameters=[
        Parameter(name='robot', value=v), Parameter(name='mechanism', value=w)]).result
    assert res.successful, res.reason
    wait_for(lambda: pubs['delta'].get_subscription_count() >= 1, spin=spinner(ros_node, 0.1),
             what='the balancer subscribed to /delta/joint_states')
    (m,) = send(ros_node, got, pubs['delta'], [(['theta_1', 'theta_2', 'theta_3'],
                                                [0.7, 0.7, 0.7], [], [])], expect=1)
    assert (m.robot, m.mechanism) == ('delta', 'pantograph')
    assert m.compensation_force.z > 0 and m.compensation_force.x == 0.0
    assert proc.poll() is None

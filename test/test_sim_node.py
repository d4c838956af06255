"""The simulator node: a one-shot trajectory ends by itself, start/stop by std_srvs/Trigger, the
published JointStates follow the trajectory data, and bad parameters are refused at start-up."""
import os
import re
import time

import pytest
import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from gravbal_analysis.nodes.client import executable
from waiting import STALL_S, Stalled, run, spinner, wait_count

TRAJ = """speed_levels: {}
trajectories:
  short_move:
    robot: puma560
    space: joint
    waypoints:
      - {q: [0.0, -0.3, 2.4]}
      - {q: [0.5, -0.3, 2.4], move: 0.5}
"""


def test_one_shot_trajectory_start_and_stop(processes, caller, ros_node, tmp_path):
    f = tmp_path / 'traj.yaml'
    f.write_text(TRAJ)
    processes('gravbal_sim', 'sim', ns='/oneshot', params={
        'robot': 'puma560', 'trajectory': 'short_move', 'trajectories_file': str(f),
        'loop': 'false', 'autostart': 'false', 'rate': 200.0, 'topic': '/oneshot/js',
        'wait_for_subscribers': 1})
    got = []
    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    sub = ros_node.create_subscription(JointState, '/oneshot/js', got.append, qos)
    try:
        assert caller.wait(Trigger, '/oneshot/sim/start')
        # the sim holds the start until our subscription is matched (wait_for_subscribers)
        assert caller.call(Trigger, '/oneshot/sim/start').success
        wait_count(lambda: len(got), 1, spin=spinner(ros_node), what='the first state')
        end = time.monotonic() + 3.0                    # six times the trajectory's 0.5 s
        while time.monotonic() < end:
            rclpy.spin_once(ros_node, timeout_sec=0.05)
        r = caller.call(Trigger, '/oneshot/sim/stop')
        assert r.message.startswith('not running')      # the one shot had ended by itself
        n = int(re.search(r'published (\d+)', r.message).group(1))
        try:                                            # the last ones may be in flight
            wait_count(lambda: len(got), n, spin=spinner(ros_node), startup_s=STALL_S,
                       what=f'{n} states')
        except Stalled:
            pass                                        # the assertion below says how many
    finally:
        ros_node.destroy_subscription(sub)
    assert len(got) == n > 0
    assert list(got[0].name) == ['joint_1', 'joint_2', 'joint_3']
    q1 = [m.position[0] for m in got]
    assert all(0.0 <= a <= b <= 0.5 for a, b in zip(q1, q1[1:]))    # the move, monotone
    assert all(m.position[1] == -0.3 and len(m.effort) == 3 for m in got)
    stamps = [m.header.stamp.sec * 10 ** 9 + m.header.stamp.nanosec for m in got]
    assert all(b > a for a, b in zip(stamps, stamps[1:]))


@pytest.mark.parametrize('params, match', [
    ({'rate': 5000.0}, 'parameter rate'),
    ({'rate': 0.0}, 'parameter rate'),
    ({'trajectory': 'nowhere'}, 'unknown trajectory'),
    ({'robot': 'puma560', 'trajectory': 'delta_table8_line'}, 'is for robot delta'),
    ({'robot': 'kuka'}, 'unknown robot'),
])
def test_bad_parameters_are_refused_at_start(params, match):
    cmd = executable('gravbal_sim', 'sim') + ['--ros-args'] + [
        a for k, v in params.items() for a in ('-p', f'{k}:={v}')]
    r = run(cmd, env=dict(os.environ))
    assert r.returncode == 2 and match in r.stderr, r.stderr

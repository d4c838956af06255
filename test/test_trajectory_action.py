"""/evaluate_trajectory on a real analyser process (issue 24), called with rclpy's ActionClient
as ros2-style client code calls an action.

* a MoveIt-style JointTrajectory (joints in another order than the robot's, a gripper joint the
  robot does not have, time_from_start as a Duration with nanoseconds, positions, velocities
  and accelerations in every point) of 500 points runs in 5 chunks on the analyser's embedded
  Dask cluster (inline_postures below the point count): the goal succeeds, its feedback grows
  to the total, the result's CSV holds every point (times and positions as sent, in the robot's
  joint order), the unbalanced torques in the CSV equal this test's Pinocchio RNEA at every
  point and the energies equal the CSV's trapezoid sums;
* a cancelled goal of 10^5 points ends CANCELED before its total;
* refused goals (an unknown joint instead of a robot joint, times going back, a NaN) end ABORTED
  with the reason, and the analyser keeps serving.
"""
import csv
import math

import numpy as np
import pinocchio as pin
import pytest
import rclpy
from rclpy.action import ActionClient

from action_msgs.msg import GoalStatus
from builtin_interfaces.msg import Duration
from gravbal_msgs.action import EvaluateTrajectory
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from gravbal_analysis.analysis.requests import make_analyzer
from waiting import STALL_S, wait_for

NS = '/trajtest'
N = 500
MOVEIT_ORDER = ['joint_3', 'joint_1', 'joint_2', 'gripper_finger_joint']   # robot: 1, 2, 3


def _motion(n=N):
    t = np.arange(n) * 0.006 + 0.002 * np.sin(np.arange(n))       # non-uniform, increasing
    w = np.array([1.1, 1.7, 2.3])
    Q = np.array([0.2, -0.6, 2.7]) + np.array([0.7, 0.4, 0.3]) * np.sin(w * t[:, None])
    V = np.array([0.7, 0.4, 0.3]) * w * np.cos(w * t[:, None])
    A = -np.array([0.7, 0.4, 0.3]) * w * w * np.sin(w * t[:, None])
    return t, Q, V, A


def _trajectory(t, Q, V, A, names=MOVEIT_ORDER):
    msg = JointTrajectory()
    msg.joint_names = list(names)
    cols = {'joint_1': 0, 'joint_2': 1, 'joint_3': 2}

    def row(x, k, extra):
        return [float(x[k, cols[j]]) if j in cols else extra for j in names]
    for k in range(len(t)):
        ns = int(round(t[k] * 1e9))
        msg.points.append(JointTrajectoryPoint(
            positions=row(Q, k, 0.035), velocities=row(V, k, 0.0),
            accelerations=row(A, k, 0.0),
            time_from_start=Duration(sec=ns // 10**9, nanosec=ns % 10**9)))
    return msg


@pytest.fixture(scope='module')
def analyser(processes, caller, tmp_path_factory):
    from gravbal_msgs.srv import EvaluatePosture
    out = tmp_path_factory.mktemp('traj_out')
    proc = processes('gravbal_analysis', 'analyser', ns=NS, params={
        'robots': "['puma560']", 'output_dir': str(out), 'inline_postures': 100,
        'chunk_postures': 100, 'dask_workers': 1})
    assert caller.wait(EvaluatePosture, f'{NS}/evaluate_posture')
    yield proc
    assert proc.poll() is None, 'the analyser died'


@pytest.fixture(scope='module')
def client(ros_node, analyser):
    c = ActionClient(ros_node, EvaluateTrajectory, f'{NS}/evaluate_trajectory')
    wait_for(c.server_is_ready, spin=lambda: rclpy.spin_once(ros_node, timeout_sec=0.05),
             what='the /evaluate_trajectory server')
    yield c
    c.destroy()


def _send(ros_node, client, goal):
    """(status, result, feedback list) of one goal, ActionClient as a ros2 client uses it."""
    def spin():
        rclpy.spin_once(ros_node, timeout_sec=0.05)
    feedback = []
    sent = client.send_goal_async(goal, feedback_callback=lambda m: feedback.append(m.feedback))
    wait_for(sent.done, spin=spin, what='the goal\'s acceptance')
    handle = sent.result()
    assert handle.accepted
    res = handle.get_result_async()
    wait_for(res.done, lambda: len(feedback), spin=spin, what='the goal\'s result')
    return res.result().status, res.result().result, feedback, spin


def test_moveit_trajectory_on_the_cluster(ros_node, client):
    t, Q, V, A = _motion()
    goal = EvaluateTrajectory.Goal(robot='puma560', mechanism='counterweight',
                                   trajectory=_trajectory(t, Q, V, A))
    status, r, feedback, spin = _send(ros_node, client, goal)
    assert status == GoalStatus.STATUS_SUCCEEDED, r.message
    assert r.success, r.message
    assert 'gripper_finger_joint' in r.message and r.points == N
    assert 'embedded Dask LocalCluster' in r.message          # the long-job engine ran it
    # feedback: the total, non-decreasing, up to the total (5 chunks of 100 points)
    wait_for(lambda: feedback and feedback[-1].done == N, lambda: len(feedback), spin=spin,
             startup_s=STALL_S, what='the final feedback')
    done = [f.done for f in feedback]
    assert all(f.total == N for f in feedback) and done == sorted(done) and done[-1] == N
    assert set(done) <= {0, 100, 200, 300, 400, 500}
    assert list(r.joint_names) == ['joint_1', 'joint_2', 'joint_3']
    # the CSV: every point, as sent, in the robot's joint order
    with open(r.result_path, newline='') as f:
        rows = list(csv.reader(f))
    head, data = rows[0], np.array(rows[1:], float)
    assert len(data) == N
    col = {h: i for i, h in enumerate(head)}
    np.testing.assert_array_equal(data[:, col['index']], np.arange(N))
    tsent = np.array([p.time_from_start.sec + p.time_from_start.nanosec * 1e-9
                      for p in goal.trajectory.points])
    np.testing.assert_array_equal(data[:, col['t']], tsent)
    for k, j in enumerate(('joint_1', 'joint_2', 'joint_3')):
        np.testing.assert_array_equal(data[:, col[f'q_{j}']], Q[:, k])
    # unbalanced torques: this test's RNEA on the base arm's Pinocchio model
    model = pin.Model(make_analyzer('puma560').robot.model.model)
    d = model.createData()
    tau = data[:, [col[f'tau_unbalanced_{j}'] for j in r.joint_names]]
    for k in range(N):
        np.testing.assert_allclose(tau[k], pin.rnea(model, d, Q[k], V[k], A[k]), rtol=0,
                                   atol=1e-9)
    # energy and peak from the CSV, summed here
    for k, j in enumerate(r.joint_names):
        p = np.abs(data[:, col[f'tau_{j}']] * V[:, k])
        e = sum(0.5 * (tsent[i + 1] - tsent[i]) * (p[i] + p[i + 1]) for i in range(N - 1))
        assert r.energy[k] == pytest.approx(e, rel=1e-9)
        assert r.peak_torque_unbalanced[k] == pytest.approx(np.max(np.abs(tau[:, k])), rel=1e-12)
    assert r.acceleration_radius_min > 0 and math.isfinite(r.acceleration_radius_min)
    assert r.plot_path.endswith('.png')
    with open(r.plot_path, 'rb') as f:
        assert f.read(8) == b'\x89PNG\r\n\x1a\n'


@pytest.mark.parametrize('change, why', [
    ('unknown', 'lacks the robot joint joint_2'),
    ('backwards', 'increase strictly'),
    ('nan', 'not finite'),
])
def test_bad_goals_are_refused_and_the_node_serves_on(ros_node, client, change, why):
    t, Q, V, A = _motion(10)
    names = list(MOVEIT_ORDER)
    if change == 'unknown':
        names[2] = 'joint_two'
    traj = _trajectory(t, Q, V, A, MOVEIT_ORDER)
    traj.joint_names = names
    if change == 'backwards':
        traj.points[5].time_from_start = Duration(sec=0, nanosec=1000)
    if change == 'nan':
        traj.points[3].positions[1] = math.nan
    status, r, _, _ = _send(ros_node, client, EvaluateTrajectory.Goal(
        robot='puma560', mechanism='parallelogram', trajectory=traj))
    assert status == GoalStatus.STATUS_ABORTED and not r.success
    assert why in r.message
    # the analyser still serves a good goal
    ok = _send(ros_node, client, EvaluateTrajectory.Goal(
        robot='puma560', mechanism='none', trajectory=_trajectory(*_motion(3))))
    assert ok[0] == GoalStatus.STATUS_SUCCEEDED and ok[1].points == 3


def test_cancelled_goal_ends_canceled(ros_node, client):
    """10^5 points (1,000 chunks on the one worker): cancelled after the first feedback that
    counts evaluated points, the goal ends CANCELED before the total."""
    def spin():
        rclpy.spin_once(ros_node, timeout_sec=0.05)
    goal = EvaluateTrajectory.Goal(robot='puma560', mechanism='counterweight',
                                   trajectory=_trajectory(*_motion(100_000)))
    feedback = []
    sent = client.send_goal_async(goal, feedback_callback=lambda m: feedback.append(m.feedback))
    wait_for(sent.done, spin=spin, what='the goal\'s acceptance')
    handle = sent.result()
    wait_for(lambda: feedback and feedback[-1].done > 0, lambda: len(feedback), spin=spin,
             what='the first chunks')
    cancel = handle.cancel_goal_async()
    wait_for(cancel.done, spin=spin, what='the cancel response')
    res = handle.get_result_async()
    wait_for(res.done, lambda: len(feedback), spin=spin, what='the cancelled goal\'s result')
    assert res.result().status == GoalStatus.STATUS_CANCELED
    r = res.result().result
    assert not r.success and 'cancelled' in r.message
    assert feedback[-1].total == 100_000 and feedback[-1].done < 100_000

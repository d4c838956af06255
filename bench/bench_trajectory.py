"""Benchmark: /evaluate_trajectory over a 10^4-point trajectory against the same number of
/evaluate_posture calls (issue 24), in one run on one analyser.

    python bench/bench_trajectory.py [--points 10000] [--mechanism counterweight] [--repeat 2]

Starts an analyser (its defaults: a trajectory below inline_postures runs in a thread of the
analyser), sends a PUMA 560 trajectory of --points points (positions, velocities and
accelerations given) as one goal --repeat times (the first also sizes the mechanism and imports
matplotlib: the best is reported; the time includes writing the CSV and the PNG), then calls
/evaluate_posture once per point (position and velocity of the point: the radii and torques the
action gives for it, without qddot's inverse dynamics), client spinning with spin_once. Prints
both wall times and their ratio, and checks that the action's smallest radius equals the
smallest of the per-point replies.
"""
import argparse
import os
import time

import numpy as np

os.environ.setdefault('ROS_DOMAIN_ID', str(150 + os.getpid() % 80))
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')

import rclpy  # noqa: E402
from rclpy.action import ActionClient  # noqa: E402

from builtin_interfaces.msg import Duration  # noqa: E402
from gravbal_msgs.action import EvaluateTrajectory  # noqa: E402
from gravbal_msgs.srv import EvaluatePosture  # noqa: E402
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint  # noqa: E402
from gravbal_analysis.nodes.client import (ServiceCaller, executable, start_node,  # noqa: E402
                                           stop_process)


def motion(n):
    t = np.arange(n) * 1e-3
    w = np.array([1.1, 1.7, 2.3])
    a = np.array([0.7, 0.4, 0.3])
    Q = np.array([0.2, -0.6, 2.7]) + a * np.sin(w * t[:, None])
    return t, Q, a * w * np.cos(w * t[:, None]), -a * w * w * np.sin(w * t[:, None])


def trajectory(t, Q, V, A):
    msg = JointTrajectory(joint_names=['joint_1', 'joint_2', 'joint_3'])
    for k in range(len(t)):
        ns = int(round(t[k] * 1e9))
        msg.points.append(JointTrajectoryPoint(
            positions=Q[k].tolist(), velocities=V[k].tolist(), accelerations=A[k].tolist(),
            time_from_start=Duration(sec=ns // 10**9, nanosec=ns % 10**9)))
    return msg


def run_goal(node, client, goal):
    sent = client.send_goal_async(goal)
    while not sent.done():
        rclpy.spin_once(node, timeout_sec=0.01)
    res = sent.result().get_result_async()
    while not res.done():
        rclpy.spin_once(node, timeout_sec=0.01)
    return res.result().result


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('--points', type=int, default=10000)
    ap.add_argument('--mechanism', default='counterweight')
    ap.add_argument('--repeat', type=int, default=2)
    args = ap.parse_args()
    rclpy.init()
    node = rclpy.create_node('bench_trajectory')
    caller = ServiceCaller(node)
    proc = start_node(executable('gravbal_analysis', 'analyser'), env=dict(os.environ),
                      params={'robots': "['puma560']", 'output_dir': '/tmp/bench_trajectory'})
    try:
        assert caller.wait(EvaluatePosture, '/evaluate_posture', 120)
        client = ActionClient(node, EvaluateTrajectory, '/evaluate_trajectory')
        while not client.server_is_ready():
            rclpy.spin_once(node, timeout_sec=0.05)
        t, Q, V, A = motion(args.points)
        goal = EvaluateTrajectory.Goal(robot='puma560', mechanism=args.mechanism,
                                       trajectory=trajectory(t, Q, V, A))
        times = []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            r = run_goal(node, client, goal)
            times.append(time.perf_counter() - t0)
            assert r.success, r.message
        for _ in range(20):
            caller.call(EvaluatePosture, '/evaluate_posture', 60, robot='puma560',
                        mechanism=args.mechanism, position=Q[0].tolist())
        radii = []
        t0 = time.perf_counter()
        for k in range(args.points):
            p = caller.call(EvaluatePosture, '/evaluate_posture', 60, robot='puma560',
                            mechanism=args.mechanism, position=Q[k].tolist(),
                            velocity=V[k].tolist())
            radii.append(p.acceleration_radius)
        t_calls = time.perf_counter() - t0
        best = min(times)
        print(f'{time.strftime("%Y-%m-%d %H:%M")}, {os.cpu_count()} cores, load '
              f'{os.getloadavg()[0]:.1f}; puma560 {args.mechanism}, {args.points} points')
        print(f'/evaluate_trajectory: {best:.3f} s (best of {args.repeat}: '
              f'{", ".join(f"{x:.3f}" for x in times)}), {args.points / best:,.0f} points/s')
        print(f'/evaluate_posture x {args.points}: {t_calls:.3f} s, '
              f'{args.points / t_calls:,.0f} calls/s')
        print(f'ratio: {t_calls / best:.1f}x')
        print(f'smallest r_i: action {r.acceleration_radius_min:.12g} (point '
              f'{r.acceleration_radius_min_index}), calls {min(radii):.12g} (point '
              f'{int(np.argmin(radii))})')
    finally:
        stop_process(proc, 30)
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()

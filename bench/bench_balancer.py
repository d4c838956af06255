"""Benchmark: the balancer node at 1 kHz for 60 s (issue 5).

Real processes, as in production: the PUMA simulator publishes /puma560/joint_states at 1 kHz
(pick-and-place, effort = inverse dynamics) into the balancer (parallelogram by default, the
costliest mechanism: residual from the full inverse dynamics of the balanced arm). Measured in the
same run, on the same stream:

* the balancer: messages dropped (simulator's published count - balancer's received count) and
  its per-message processing time p50/p99/max (callback entry to publish, from its stats);
* baseline 1, right after, an echo node on the same stream (in place of the balancer) that
  copies the header into an empty BalanceTorque and publishes it: rclpy's own cost of taking a
  JointState and publishing a BalanceTorque;
* baseline 2, the balancer's core (``BalanceStream.evaluate``) in this process on the same
  trajectory's states: the computation alone.

    source scripts/env.sh && python bench/bench_balancer.py [--seconds 60] [--echo-seconds 20]
        [--mechanism parallelogram]
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

for _v in ('OMP_NUM_THREADS', 'OPENBLAS_NUM_THREADS', 'MKL_NUM_THREADS'):
    os.environ.setdefault(_v, '1')
os.environ.setdefault('ROS_DOMAIN_ID', str(150 + os.getpid() % 50))
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'

import numpy as np  # noqa: E402


def echo_node(stats_path: str) -> int:
    """Baseline 1 (run as a subprocess): JointState in, header-only BalanceTorque out."""
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState

    from gravbal_analysis.nodes.runtime import run_node
    from gravbal_msgs.msg import BalanceTorque

    class Echo(Node):
        def __init__(self):
            super().__init__('echo')
            qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
            self.pub = self.create_publisher(BalanceTorque, '/bench/echo', qos)
            self.create_subscription(JointState, '/puma560/joint_states', self.cb, qos)
            self.times = []

        def cb(self, msg):
            t0 = time.perf_counter()
            out = BalanceTorque()
            out.header = msg.header
            self.pub.publish(out)
            self.times.append(time.perf_counter() - t0)

        def destroy_node(self):
            Path(stats_path).write_text(json.dumps({'received': len(self.times),
                                                    'times_ms': [t * 1e3 for t in self.times]}))
            return super().destroy_node()
    return run_node(Echo)


def pct(x, p):
    return float(np.percentile(x, p)) if len(x) else float('nan')


def core_times(mechanism, n):
    """Baseline 2: the balancer's core on n states of the same trajectory at 1 kHz."""
    from gravbal_analysis.live.stream import BalanceStream
    from gravbal_analysis.robots.loader import load_robot
    from gravbal_sim.source import make_source
    robot = load_robot('puma560')
    stream = BalanceStream(robot, mechanism)
    src = make_source(robot, 'puma560_pick_and_place')
    states = [src.sample(k * 1e-3) for k in range(n)]
    names = robot.joint_names
    times = []
    for s in states:
        p, v, e = s.position.tolist(), s.velocity.tolist(), s.effort.tolist()
        t0 = time.perf_counter()
        stream.evaluate(names, p, v, e)
        times.append(time.perf_counter() - t0)
    return np.array(times) * 1e3


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--seconds', type=float, default=60.0)
    ap.add_argument('--rate', type=float, default=1000.0)
    ap.add_argument('--mechanism', default='parallelogram')
    ap.add_argument('--echo-seconds', type=float, default=20.0)
    ap.add_argument('--echo-node', help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.echo_node:
        return echo_node(args.echo_node)

    import rclpy
    from std_srvs.srv import Trigger

    from gravbal_analysis.nodes.client import ServiceCaller, executable, start_node, stop_process
    tmp = Path(tempfile.mkdtemp(prefix='bench_balancer_'))
    env = dict(os.environ)
    sim = start_node(executable('gravbal_sim', 'sim'), env=env, ns='/puma560', params={
        'robot': 'puma560', 'rate': args.rate, 'autostart': 'false',
        'wait_for_subscribers': 1})
    rclpy.init()
    node = rclpy.create_node('bench_balancer')
    caller = ServiceCaller(node)

    def phase(proc, seconds):
        """Stream for ``seconds`` into one consumer process (the sim waits until it subscribed)."""
        n0 = int(caller.call(Trigger, '/puma560/sim/stop', timeout=60).message.split()[-2])
        caller.call(Trigger, '/puma560/sim/start', timeout=60)
        while node.count_subscribers('/puma560/joint_states') < 1:
            rclpy.spin_once(node, timeout_sec=0.05)
        t0 = time.monotonic()
        time.sleep(seconds)
        reply = caller.call(Trigger, '/puma560/sim/stop')
        wall = time.monotonic() - t0
        time.sleep(2.0)
        stop_process(proc)
        while node.count_subscribers('/puma560/joint_states') > 0:
            rclpy.spin_once(node, timeout_sec=0.05)
        return int(reply.message.split()[-2]) - n0, wall, reply.message

    try:
        bal = start_node(executable('gravbal_analysis', 'balancer'), env=env, params={
            'robot': 'puma560', 'mechanism': args.mechanism,
            'stats_path': str(tmp / 'bal.json')})
        sent, wall, msg = phase(bal, args.seconds)
        echo = subprocess.Popen([sys.executable, __file__, '--echo-node', str(tmp / 'echo.json')],
                                env=env)
        sent_echo, wall_echo, _ = phase(echo, args.echo_seconds)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        stop_process(sim)
    s_bal = json.loads((tmp / 'bal.json').read_text())
    s_echo = json.loads((tmp / 'echo.json').read_text())
    core = core_times(args.mechanism, min(sent, 20000))
    et = np.array(s_echo['times_ms'])
    res = {
        'rate_hz': args.rate, 'seconds': round(wall, 2), 'mechanism': args.mechanism,
        'published': sent, 'achieved_hz': round(sent / wall, 1), 'stop_reply': msg,
        'balancer': {'received': s_bal['received'], 'published': s_bal['published'],
                     'dropped': sent - s_bal['received'], **s_bal['processing_ms']},
        'echo_baseline': {'seconds': round(wall_echo, 2), 'published': sent_echo,
                          'received': s_echo['received'], 'dropped': sent_echo - s_echo['received'],
                          'p50': pct(et, 50), 'p99': pct(et, 99), 'max': pct(et, 100)},
        'core_in_process': {'p50': pct(core, 50), 'p99': pct(core, 99), 'max': pct(core, 100)},
        'loadavg': os.getloadavg(),
    }
    print(json.dumps(res, indent=2))
    b = res['balancer']
    print(f"\nbalancer {args.mechanism} at {args.rate:g} Hz for {wall:.0f} s: {sent} published, "
          f"{b['dropped']} dropped; per message p50 {b['p50']:.3f} ms, p99 {b['p99']:.3f} ms "
          f"(echo baseline p50 {res['echo_baseline']['p50']:.3f} / p99 "
          f"{res['echo_baseline']['p99']:.3f} ms; core alone p50 "
          f"{res['core_in_process']['p50']:.3f} / p99 {res['core_in_process']['p99']:.3f} ms)")
    return 0


if __name__ == '__main__':
    sys.exit(main())

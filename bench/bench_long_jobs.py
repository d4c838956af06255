"""Benchmark: /evaluate_posture latency while a long job runs on the analyser (issue 13), and
the analyser's memory for a large workspace map.

    python bench/bench_long_jobs.py [--samples 1000] [--calls 200] [--workers 1]

Starts an analyser (embedded LocalCluster of --workers processes), measures the round trip of
--calls /evaluate_posture calls idle (the baseline), then while a samples x samples
/evaluate_workspace request runs, and prints p50 / p99 / max of both, their ratio, the long
request's time and the analyser's peak RSS (VmHWM) against its RSS before.
"""
import argparse
import os
import time

import numpy as np

os.environ.setdefault('ROS_DOMAIN_ID', str(150 + os.getpid() % 80))
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')

import rclpy  # noqa: E402

from gravbal_msgs.srv import EvaluatePosture, EvaluateWorkspace  # noqa: E402
from gravbal_analysis.nodes.client import (ServiceCaller, executable, start_node,  # noqa: E402
                                           stop_process)

POSTURE = dict(robot='puma560', mechanism='counterweight', position=[0.0, -0.5, 3.0])


def rss(pid, key):
    with open(f'/proc/{pid}/status') as f:
        for line in f:
            if line.startswith(key):
                return int(line.split()[1]) / 1024.0
    return float('nan')


def pct(x):
    x = np.asarray(x) * 1e3
    return f'p50 {np.percentile(x, 50):7.2f} ms  p99 {np.percentile(x, 99):7.2f} ms  ' \
           f'max {x.max():7.2f} ms'


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('--samples', type=int, default=1000)
    ap.add_argument('--calls', type=int, default=200)
    ap.add_argument('--workers', type=int, default=1)
    args = ap.parse_args()
    rclpy.init()
    node = rclpy.create_node('bench_long_jobs')
    caller = ServiceCaller(node)
    proc = start_node(executable('gravbal_analysis', 'analyser'), env=dict(os.environ),
                      params={'robots': "['puma560']", 'dask_workers': args.workers,
                              'inline_postures': 0})
    try:
        assert caller.wait(EvaluatePosture, '/evaluate_posture', 60)
        for _ in range(20):
            caller.call(EvaluatePosture, '/evaluate_posture', 60, **POSTURE)
        idle = []
        for _ in range(args.calls):
            t = time.perf_counter()
            caller.call(EvaluatePosture, '/evaluate_posture', 60, **POSTURE)
            idle.append(time.perf_counter() - t)
        # warm the cluster with a small map
        caller.call(EvaluateWorkspace, '/evaluate_workspace', 300, robot='puma560',
                    mechanism='counterweight', samples=[60, 60], lower=[-0.8, 1.9],
                    upper=[0.2, 2.9])
        before = rss(proc.pid, 'VmRSS')
        cli = caller.client(EvaluateWorkspace, '/evaluate_workspace')
        t0 = time.perf_counter()
        fut = cli.call_async(EvaluateWorkspace.Request(
            robot='puma560', mechanism='counterweight', lower=[-0.8, 1.9], upper=[0.2, 2.9],
            samples=[args.samples, args.samples]))
        busy = []
        while not fut.done() and len(busy) < args.calls:
            t = time.perf_counter()
            caller.call(EvaluatePosture, '/evaluate_posture', 60, **POSTURE)
            busy.append(time.perf_counter() - t)
        while not fut.done():
            rclpy.spin_once(node, timeout_sec=0.05)
        t_long = time.perf_counter() - t0
        resp = fut.result()
        peak = rss(proc.pid, 'VmHWM')
        print(f'{time.strftime("%Y-%m-%d %H:%M")}, {os.cpu_count()} cores, load '
              f'{os.getloadavg()[0]:.1f}; analyser with {args.workers} local worker(s)')
        print(f'idle: {len(idle)} calls: {pct(idle)}')
        print(f'busy: {len(busy)} calls during the {args.samples} x {args.samples} map: '
              f'{pct(busy)}')
        print(f'p99 busy / idle: {np.percentile(busy, 99) / np.percentile(idle, 99):.2f}')
        print(f'the map: success {resp.success}, {t_long:.1f} s; analyser RSS {before:.0f} MB '
              f'before, peak {peak:.0f} MB: {(peak - before) * 2**20 / args.samples ** 2:.0f} '
              'bytes per posture')
    finally:
        stop_process(proc, 30)
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()

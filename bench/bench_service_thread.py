"""Benchmark: an empty service answered by an rclpy executor against one answered by
``nodes.service_thread.ServiceThread`` (the analyser's cheap requests), in the same run.

Two server processes, each an empty std_srvs/Trigger service run by ``runtime.run_node``: one
registered with the node as usual (a SingleThreadedExecutor answers it), one served by a
ServiceThread (the executor spins the node but never takes that service). One client in this
process calls them in turn, the order alternating every round, and times each round trip
(``ServiceCaller``). Median and p99 of each, and the ratio thread / executor.

    source scripts/env.sh && python bench/bench_service_thread.py [--rounds 2000]
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

os.environ.setdefault('ROS_DOMAIN_ID', str(50 + os.getpid() % 50))
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'

import numpy as np  # noqa: E402

MODES = ('executor', 'thread')


def server(mode: str) -> int:
    """The empty service of ``mode`` (run as a subprocess)."""
    from rclpy.node import Node
    from std_srvs.srv import Trigger

    from gravbal_analysis.nodes.runtime import run_node
    from gravbal_analysis.nodes.service_thread import ServiceThread

    def answer(req, resp):
        resp.success = True
        return resp

    class Empty(Node):
        def __init__(self):
            super().__init__(f'empty_{mode}')
            self.cheap = None
            if mode == 'executor':
                self.create_service(Trigger, f'bench_{mode}', answer)
            else:
                self.cheap = ServiceThread(self, [(Trigger, f'bench_{mode}', answer)]).start()

        def destroy_node(self):
            if self.cheap is not None:
                self.cheap.stop()
            return super().destroy_node()
    return run_node(Empty)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--rounds', type=int, default=2000)
    ap.add_argument('--server', choices=MODES, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.server:
        return server(args.server)

    import rclpy
    from std_srvs.srv import Trigger

    from gravbal_analysis.nodes.client import ServiceCaller, stop_process
    procs = [subprocess.Popen([sys.executable, __file__, '--server', m]) for m in MODES]
    rclpy.init()
    node = rclpy.create_node('bench_service_thread')
    caller = ServiceCaller(node)
    times = {m: [] for m in MODES}
    load0 = os.getloadavg()
    try:
        for m in MODES:
            assert caller.wait(Trigger, f'/bench_{m}', 120), m
            for _ in range(50):                                  # warm up
                assert caller.call(Trigger, f'/bench_{m}').success
        for k in range(args.rounds):
            for m in (MODES if k % 2 else MODES[::-1]):
                t0 = time.perf_counter()
                caller.call(Trigger, f'/bench_{m}')
                times[m].append(time.perf_counter() - t0)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        for p in procs:
            stop_process(p)
    res = {'rounds': args.rounds, 'load_before': load0, 'load_after': os.getloadavg()}
    for m, t in times.items():
        t = np.array(t) * 1e3
        res[m] = {'median_ms': float(np.median(t)), 'p99_ms': float(np.percentile(t, 99))}
    res['ratio_median_thread_to_executor'] = (res['thread']['median_ms']
                                              / res['executor']['median_ms'])
    print(json.dumps(res, indent=2))
    print(f"\nexecutor: median {res['executor']['median_ms']:.3f} ms, p99 "
          f"{res['executor']['p99_ms']:.3f} ms; thread: median {res['thread']['median_ms']:.3f}"
          f" ms, p99 {res['thread']['p99_ms']:.3f} ms; thread / executor "
          f"x{res['ratio_median_thread_to_executor']:.2f}")
    return 0


if __name__ == '__main__':
    sys.exit(main())

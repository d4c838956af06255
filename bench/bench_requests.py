"""Benchmark: single requests, /evaluate_posture (PUMA 560 and Delta) against an empty service.

Real processes, in the same run: the analyser (robots puma560 and delta, its default service
introspection) and an empty std_srvs/Trigger service (a node whose callback only answers, run
by the same runtime). One client in this process calls them in turn, round after round, with
``ServiceCaller`` (spin_once until the reply: PLATFORM.md), and times each round trip. Cases:

* ``empty``: the Trigger service (baseline);
* ``puma_ellipsoid``: PUMA 560, counterweight, ellipsoid bound, standing posture;
* ``puma_box``: PUMA 560, parallelogram, box bound;
* ``puma_years``: PUMA 560, counterweight, service_years 5 (ageing and wear);
* ``delta``: the Delta with its pantograph.

Consecutive calls of a case never ask for the same posture: round k shifts each joint of the
case's position by ``STEP * ((k * (i + 1)) % VARIANTS - 3)`` (i: the joint's index), so no cache
of the last posture answers a call (the Delta model keeps its last posture's terms and
forward kinematics, as a live stream repeats them; a user's requests rarely do).

Median and p99 per case, and the median's ratio to the empty service's (goal <= 2).
``--baseline-tree DIR`` also starts DIR's analyser (another built tree, in its own environment,
namespace /baseline) and calls it in the same rounds (the order of the two analysers
alternating every round): each case's median is then also given as a ratio to that tree's.
``--profile N`` also profiles N evaluations of each case (``--profile-cases``: all) in this
process through the analyser node's own callback (no transport), sorted by internal time, after
timing them without the profiler (best of 5 runs of N/5).

    source scripts/env.sh && python bench/bench_requests.py [--rounds 300] [--profile 300]
        [--profile-cases delta puma_years] [--baseline-tree ../base22]
"""
from __future__ import annotations

import argparse
import cProfile
import io
import json
import os
import pstats
import subprocess
import sys
import time

for _v in ('OMP_NUM_THREADS', 'OPENBLAS_NUM_THREADS', 'MKL_NUM_THREADS'):
    os.environ.setdefault(_v, '1')
os.environ.setdefault('ROS_DOMAIN_ID', str(50 + os.getpid() % 50))
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'

import numpy as np  # noqa: E402

CASES = {
    'puma_ellipsoid': dict(robot='puma560', mechanism='counterweight', position=[0.0, -0.5, 3.0]),
    'puma_box': dict(robot='puma560', mechanism='parallelogram', position=[0.3, -0.6, 2.6],
                     torque_bound='box'),
    'puma_years': dict(robot='puma560', mechanism='counterweight', position=[0.0, -0.5, 3.0],
                       service_years=5.0),
    'delta': dict(robot='delta', mechanism='pantograph', position=[0.7, 0.7, 0.7]),
}

VARIANTS = 7          # distinct postures per case, cycled
STEP = 0.01           # rad between them, per joint


def varied(fields: dict, k: int) -> dict:
    """The case's request fields for round k: its position shifted (module docstring)."""
    pos = [x + STEP * ((k * (i + 1)) % VARIANTS - 3) for i, x in enumerate(fields['position'])]
    return dict(fields, position=pos)


def empty_node() -> int:
    """The baseline service (run as a subprocess)."""
    from rclpy.node import Node
    from std_srvs.srv import Trigger

    from gravbal_analysis.nodes.runtime import run_node

    class Empty(Node):
        def __init__(self):
            super().__init__('empty')
            self.create_service(Trigger, 'bench_empty', self.cb)

        def cb(self, req, resp):
            resp.success = True
            return resp
    return run_node(Empty)


#: the request path's callees that other parts of the issue-22 work own (the radius kernels, the
#: force capability, the Delta's and the serial arms' models, the mechanisms): their time is
#: reported apart from the request path's own (checks, wrapping, reply filling)
OWNERS = {'core/acceleration_radius.py': 'radius', 'analysis/radius.py': 'radius',
          'analysis/force_capability.py': 'force capability', 'analysis/elastic.py': 'Delta',
          'models/delta': 'Delta', 'models/': 'robot models', 'robots/': 'robot models',
          'mechanisms/': 'mechanisms', 'analysis/wear.py': 'mechanisms'}


def _owner(path: str):
    if 'gravbal_analysis/' not in path:
        return None
    rel = path.rsplit('gravbal_analysis/', 1)[1]
    return next((o for prefix, o in OWNERS.items() if rel.startswith(prefix)), None)


def by_owner(stats, n: int) -> str:
    """The profiled time per callback, split into the time of the ``OWNERS`` files called from
    the rest of the request path (the cumulative time of each call from a file not in OWNERS
    into one in OWNERS: exact, with no double count) and the rest."""
    total = max(ct for (_, _, tt, ct, _) in stats.stats.values())   # the callback's
    shares = {}
    for func, (_, _, _, _, callers) in stats.stats.items():
        owner = _owner(func[0])
        if owner is None:
            continue
        for caller, edge in callers.items():
            if _owner(caller[0]) is None:
                shares[owner] = shares.get(owner, 0.0) + edge[3]
    theirs = sum(shares.values())
    ranked = sorted(shares.items(), key=lambda x: -x[1])
    parts = ', '.join(f'{o} {t / n * 1e6:.0f} us' for o, t in ranked)
    return (f'  profiled {total / n * 1e3:.3f} ms per callback: '
            f'{100 * theirs / total:.0f} % in the OWNERS files ({parts}), '
            f'{100 * (1 - theirs / total):.0f} % in the request path\'s own\n')


def profile(n: int, cases=tuple(CASES)) -> str:
    """cProfile of n evaluations of each case through the analyser node's callback, in
    process."""
    import rclpy

    from gravbal_analysis.nodes.analyser_node import AnalyserNode
    from gravbal_msgs.srv import EvaluatePosture
    rclpy.init()
    node = AnalyserNode()
    out = io.StringIO()
    try:
        for name in cases:
            reqs = [EvaluatePosture.Request(**varied(CASES[name], j)) for j in range(VARIANTS)]
            for req in reqs:
                node.on_evaluate_posture(req, EvaluatePosture.Response())  # warm up
            pr = cProfile.Profile()
            t0 = time.perf_counter()
            pr.enable()
            for j in range(n):
                resp = node.on_evaluate_posture(reqs[j % VARIANTS], EvaluatePosture.Response())
            pr.disable()
            assert resp.success, resp.message
            runs = []
            for _ in range(5):                   # best of 5: the machine is shared
                plain = time.perf_counter()
                for j in range(max(1, n // 5)):
                    node.on_evaluate_posture(reqs[j % VARIANTS], EvaluatePosture.Response())
                runs.append((time.perf_counter() - plain) / max(1, n // 5))
            plain = min(runs)
            out.write(f'\n== {name}: {plain * 1e3:.3f} ms per callback without the profiler '
                      f'({(time.perf_counter() - t0):.1f} s)\n')
            st = pstats.Stats(pr, stream=out)
            out.write(by_owner(st, n))
            st.sort_stats('tottime').print_stats(14)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return out.getvalue()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--rounds', type=int, default=300)
    ap.add_argument('--introspection', default='contents', help='analyser service_introspection')
    ap.add_argument('--profile', type=int, default=0, help='also profile N callbacks in process')
    ap.add_argument('--profile-cases', nargs='+', choices=list(CASES), default=list(CASES),
                    help='the cases --profile profiles (default: all)')
    ap.add_argument('--baseline-tree', default='', help='also serve the requests from this '
                    "tree's analyser (built; e.g. the tree before a change), in the same run")
    ap.add_argument('--empty-node', action='store_true', help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.empty_node:
        return empty_node()
    if args.profile:
        print(profile(args.profile, args.profile_cases))
    if args.rounds <= 0:
        return 0

    import rclpy
    from std_srvs.srv import Trigger

    from gravbal_analysis.nodes.client import ServiceCaller, executable, start_node, stop_process
    from gravbal_msgs.srv import EvaluatePosture
    env = dict(os.environ)
    load0 = os.getloadavg()
    params = {'robots': "['puma560', 'delta']",
              'service_introspection': f"'{args.introspection}'"}
    analysers = {'': start_node(executable('gravbal_analysis', 'analyser'), env=env,
                                params=params)}
    if args.baseline_tree:
        analysers['/baseline'] = start_node(baseline_analyser(args.baseline_tree), env=dict(
            {k: v for k, v in env.items() if k in KEPT}, PATH='/usr/bin:/bin'), params=params,
            ns='/baseline')
    empty = subprocess.Popen([sys.executable, __file__, '--empty-node'], env=env)
    rclpy.init()
    node = rclpy.create_node('bench_requests')
    caller = ServiceCaller(node)
    names = [f'{tree}{k}' for tree in analysers for k in CASES]
    times = {k: [] for k in ['empty', *names]}
    try:
        assert caller.wait(Trigger, '/bench_empty', 120)
        for tree in analysers:
            assert caller.wait(EvaluatePosture, f'{tree}/evaluate_posture', 120), tree
            for k, fields in CASES.items():                # warm up, every posture answers
                for j in range(VARIANTS):
                    r = caller.call(EvaluatePosture, f'{tree}/evaluate_posture',
                                    **varied(fields, j))
                    assert r.success, (tree, k, j, r.message)
        for _ in range(20):
            caller.call(Trigger, '/bench_empty')
        for j in range(args.rounds):
            t0 = time.perf_counter()
            caller.call(Trigger, '/bench_empty')
            times['empty'].append(time.perf_counter() - t0)
            for tree in (analysers if j % 2 else list(analysers)[::-1]):
                for k, fields in CASES.items():
                    req = varied(fields, j)
                    t0 = time.perf_counter()
                    caller.call(EvaluatePosture, f'{tree}/evaluate_posture', **req)
                    times[f'{tree}{k}'].append(time.perf_counter() - t0)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        for proc in analysers.values():
            stop_process(proc)
        stop_process(empty)
    res = {'rounds': args.rounds, 'introspection': args.introspection, 'load_before': load0,
           'load_after': os.getloadavg(), 'baseline_tree': args.baseline_tree}
    base = float(np.median(times['empty']))
    for k, t in times.items():
        t = np.array(t) * 1e3
        res[k] = {'median_ms': float(np.median(t)), 'p99_ms': float(np.percentile(t, 99)),
                  'ratio_median_to_empty': float(np.median(t)) / (base * 1e3)}
        if k.startswith('/baseline'):
            res[k[len('/baseline'):]]['ratio_median_to_baseline_tree'] = (
                res[k[len('/baseline'):]]['median_ms'] / res[k]['median_ms'])
    print(json.dumps(res, indent=2))
    print('\n' + ', '.join(f"{k}: median {v['median_ms']:.3f} ms "
                           f"(x{v['ratio_median_to_empty']:.2f}), p99 {v['p99_ms']:.3f} ms"
                           for k, v in res.items() if isinstance(v, dict)))
    return 0


#: the environment variables a baseline tree's analyser keeps (the rest comes from its own
#: scripts/env.sh)
KEPT = ('ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE', 'HOME', 'OMP_NUM_THREADS',
        'OPENBLAS_NUM_THREADS', 'MKL_NUM_THREADS', 'RMW_IMPLEMENTATION', 'LANG')


def baseline_analyser(tree: str) -> list:
    """The command line of another tree's analyser, run in that tree's environment."""
    tree = os.path.abspath(tree)
    return ['bash', '-c', f'source {tree}/scripts/env.sh && exec "$0" "$@"',
            f'{tree}/install/gravbal_analysis/lib/gravbal_analysis/analyser']


if __name__ == '__main__':
    sys.exit(main())

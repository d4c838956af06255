"""Benchmark: the exact acceleration radius of 10^4 PUMA 560 postures on one thread against the
bare Pinocchio calls it needs, and one request's radius path against another tree's, same run.

Throughput (postures/s, best of --repeat, 10^4 random postures, standing):

- loop (the baseline): ``crba``, ``computeGeneralizedGravity`` and ``computeFrameJacobian``
  per posture in a plain Python loop, results discarded;
- terms: ``ArmModel.terms`` alone (M, c + g, g, J, Jd qd of every posture);
- ellipsoid: the exact ellipsoid-bound radius (Cheng eqs. 26-30): terms, ``image_map``,
  ``image_radius``;
- balanced: the same through ``analysis.radius.balanced_radius`` of the unbalanced robot;
- box: terms, ``image_map``, the box-bound radius (eq. 23).

Latency (microseconds, median of --single calls at random postures): ``Analyzer.evaluate`` of
the PUMA 560 with a counterweight at one posture (its r_o and r_i: what ``/evaluate_posture``
asks of the radius path), ``Analyzer.capabilities`` of that posture (generalized weight, force
radius, payload capacity, with and without the mechanism), and ``Analyzer.report`` (the whole
reply, both bounds alternating).

Each measurement runs in a worker process that imports the gravbal of one tree (``--tree``);
with ``--baseline-tree`` (e.g. the tree before issue 22) the workers of the two trees
alternate, ``--rounds`` times, and the best of each is kept. The script checks that the two
trees' radii agree to 1e-9 relative and exits non-zero otherwise. Run:

    source scripts/env.sh && python bench/bench_radius.py --baseline-tree ../base22

One thread: OMP/OPENBLAS/MKL_NUM_THREADS=1 (set below before numpy loads).
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time

for _v in ('OMP_NUM_THREADS', 'OPENBLAS_NUM_THREADS', 'MKL_NUM_THREADS'):
    os.environ.setdefault(_v, '1')

HERE = os.path.dirname(os.path.abspath(__file__))


def worker(a):
    sys.path.insert(0, os.path.join(os.path.abspath(a.tree), 'src', 'gravbal_analysis'))
    import numpy as np
    import pinocchio as pin

    from gravbal_analysis.analysis.radius import balanced_radius
    from gravbal_analysis.analysis.requests import make_analyzer
    from gravbal_analysis.core.acceleration_radius import image_map, image_radius

    an = make_analyzer('puma560')
    arm = an.robot.model
    bal = an.balanced('none')
    rng = np.random.default_rng(1)
    Q = rng.uniform([-np.pi, -2.6, -0.8], [np.pi, 0.6, 3.9], (a.n, 3))
    m, d, fid = arm.model, arm.data, arm.end_frame
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    crba, grav, jac = pin.crba, pin.computeGeneralizedGravity, pin.computeFrameJacobian

    def loop():
        for q in Q:
            crba(m, d, q)
            grav(m, d, q)
            jac(m, d, q, fid, lwa)

    def radius(bound):
        t = arm.terms(Q)
        A, a0, _ = image_map(t.M, t.J, t.g, t.nle - t.g, t.jdqd, arm.limits)
        return image_radius(A, a0, bound)

    runs = {'loop': loop, 'terms': lambda: arm.terms(Q),
            'ellipsoid': lambda: radius('ellipsoid'),
            'balanced': lambda: balanced_radius(bal, Q).radius,
            'box': lambda: radius('box')}
    for f in runs.values():                     # warm up (numba's cache, Pinocchio's data)
        f()
    best = {k: float('inf') for k in runs}
    for _ in range(a.repeat):
        for k, f in runs.items():
            t0 = time.perf_counter()
            f()
            best[k] = min(best[k], time.perf_counter() - t0)
    out = {'rate': {k: a.n / v for k, v in best.items()},
           'radii': {b: radius(b)[:2000].tolist() for b in ('ellipsoid', 'box')}}
    # one request's radius path
    Q1 = Q[:a.single]
    an.evaluate('counterweight', Q1[:1])
    lat = {'evaluate': [], 'capabilities': [], 'report': []}
    for k, q in enumerate(Q1):
        t0 = time.perf_counter()
        ro, ri, mr, res, unbal = an.evaluate('counterweight', q[None])
        t1 = time.perf_counter()
        an.capabilities([res, unbal], 'ellipsoid', q[None])
        t2 = time.perf_counter()
        an.report('counterweight', q.tolist(), (), 0.0, ('ellipsoid', 'box')[k % 2])
        t3 = time.perf_counter()
        lat['evaluate'].append(t1 - t0)
        lat['capabilities'].append(t2 - t1)
        lat['report'].append(t3 - t2)
    out['latency_us'] = {k: 1e6 * statistics.median(v) for k, v in lat.items()}
    print(json.dumps(out))


def run_worker(tree, a):
    cmd = [sys.executable, os.path.abspath(__file__), '--worker', '--tree', tree,
           '--n', str(a.n), '--repeat', str(a.repeat), '--single', str(a.single)]
    return json.loads(subprocess.run(cmd, check=True, capture_output=True,
                                     text=True).stdout.strip().splitlines()[-1])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('--n', type=int, default=10000)
    ap.add_argument('--repeat', type=int, default=5)
    ap.add_argument('--single', type=int, default=300, help='postures for the latencies')
    ap.add_argument('--rounds', type=int, default=2, help='worker runs per tree, alternating')
    ap.add_argument('--tree', default=os.path.join(HERE, '..'))
    ap.add_argument('--baseline-tree', help='a tree to compare (e.g. before issue 22)')
    ap.add_argument('--worker', action='store_true', help=argparse.SUPPRESS)
    ap.add_argument('--json', help='write the results here')
    a = ap.parse_args()
    if a.worker:
        return worker(a)
    trees = {'this': a.tree} | ({'baseline': a.baseline_tree} if a.baseline_tree else {})
    results = {k: [] for k in trees}
    for _ in range(a.rounds):
        for k, tree in trees.items():
            results[k].append(run_worker(tree, a))
    res = {}
    for k, runs in results.items():
        rate = {x: max(r['rate'][x] for r in runs) for x in runs[0]['rate']}
        lat = {x: min(r['latency_us'][x] for r in runs) for x in runs[0]['latency_us']}
        res[k] = dict(tree=os.path.abspath(trees[k]), postures=a.n, rate=rate,
                      vs_loop={x: rate[x] / rate['loop'] for x in rate if x != 'loop'},
                      latency_us=lat)
    err = 0.0
    if 'baseline' in res:
        import numpy as np
        for b in ('ellipsoid', 'box'):
            x = np.array(results['this'][0]['radii'][b])
            y = np.array(results['baseline'][0]['radii'][b])
            err = max(err, float(np.max(np.abs(x - y) / np.maximum(np.abs(y), 1e-300))))
        res['latency_vs_baseline'] = {x: res['this']['latency_us'][x]
                                      / res['baseline']['latency_us'][x]
                                      for x in res['this']['latency_us']}
        res['max_rel_diff_vs_baseline'] = err
    print(json.dumps(res, indent=2))
    if a.json:
        with open(a.json, 'w') as f:
            json.dump(res, f, indent=2)
    if err > 1e-9:
        print(f'radii differ from the baseline tree by {err:.3e} > 1e-9', file=sys.stderr)
        return 1
    return 0


if __name__ == '__main__':
    sys.exit(main())

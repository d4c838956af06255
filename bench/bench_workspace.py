"""Benchmark: a 100 x 100 PUMA 560 map with MR and exact DR for 12 yearly error states and the
three designs (none, counterweight, parallelogram), through the batched core.

Baseline, measured in the same run: the same quantities posture by posture (one posture per
core call, the way a naive service loop would do it) on a 10 x 10 sub-grid, scaled to 10^4
postures. Run:

    source scripts/env.sh && python bench/bench_workspace.py [--n 100]
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time

for _v in ('OMP_NUM_THREADS', 'OPENBLAS_NUM_THREADS', 'MKL_NUM_THREADS'):
    os.environ.setdefault(_v, '1')

import numpy as np  # noqa: E402

sys.path.insert(0, os.path.join(os.path.dirname(__file__), '..', 'src', 'gravbal_analysis'))

from gravbal_analysis.analysis import deterioration as de  # noqa: E402
from gravbal_analysis.analysis.requests import make_analyzer  # noqa: E402
from gravbal_analysis.analysis.workspace import grid, make_region  # noqa: E402

MECHANISMS = ('none', 'counterweight', 'parallelogram')


def maps(an, Q):
    """MR_p and DR_p for 12 yearly states and three designs; returns the DR_w array."""
    out = []
    for mech in MECHANISMS:
        _, r_i, _, _ = an.evaluate(mech, Q)
        ratios = an.wear_ratios(mech)
        for year in range(1, 13):
            st = de.ageing_state(an.desc, float(year), ratios)
            out.append(de.deterioration_rate(an.balanced(mech), Q, st, r_i=r_i)[0].mean())
    return np.array(out)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('--n', type=int, default=100, help='grid points per axis')
    ap.add_argument('--json')
    a = ap.parse_args()
    an = make_analyzer('puma560', 'physical')
    an.wear_ratios('counterweight'), an.wear_ratios('parallelogram')   # size once, not timed
    Q = grid(an.desc, make_region(an.desc, samples=[a.n, a.n]))
    t0 = time.perf_counter()
    dr_batched = maps(an, Q)
    t_batched = time.perf_counter() - t0

    sub = grid(an.desc, make_region(an.desc, samples=[10, 10]))
    t0 = time.perf_counter()
    per_posture = np.array([maps(an, q[None]) for q in sub])
    t_loop = (time.perf_counter() - t0) * len(Q) / len(sub)
    check = maps(an, sub)
    err = float(np.max(np.abs(per_posture.mean(axis=0) - check)))
    res = dict(postures=len(Q), yearly_states=12, designs=len(MECHANISMS),
               batched_s=t_batched, per_posture_loop_s_extrapolated=t_loop,
               ratio=t_loop / t_batched, batched_vs_loop_max_abs_dr_w_diff=err,
               dr_w_percent=(100 * dr_batched).round(4).tolist())
    print(json.dumps(res, indent=2))
    if a.json:
        with open(a.json, 'w') as f:
            json.dump(res, f, indent=2)
    return 0 if err < 1e-12 else 1


if __name__ == '__main__':
    sys.exit(main())

"""Benchmark: the Delta's elastic-error maps (Baradat et al. 2008, sec. 5, eqs. 22-23, Fig. 11)
over the z = -1 m plane of the workspace (disk r <= 0.7 m) on a 0.01 m grid, 15,373 platform
positions, unbalanced and balanced (F_bal = 931 N), two ways in the same run:

* gravbal: ``elastic.elastic_map``, batched: inverse kinematics, the legs' stiffness blocks, the
  condensation to K (eq. 22), the self-weight loads and one solve for both load cases, for all
  positions at once;
* per-point loop (baseline): the same functions called one position at a time
  (``DeltaStiffness.posture`` and ``elastic.elastic_parts`` on a 1-row array per position).

Exits non-zero if the two differ by more than 1e-12 of the largest value. Run:

    source scripts/env.sh && python bench/bench_elastic.py [--repeat 5] [--loop-points N]

Single core: OMP / OPENBLAS_NUM_THREADS=1 (set below before numpy loads).
"""
from __future__ import annotations

import argparse
import json
import os
import sys

for _v in ('OMP_NUM_THREADS', 'OPENBLAS_NUM_THREADS', 'MKL_NUM_THREADS'):
    os.environ.setdefault(_v, '1')

import numpy as np  # noqa: E402

sys.path.insert(0, os.path.join(os.path.dirname(__file__), '..', 'src', 'gravbal_analysis'))

from gravbal_analysis.analysis import elastic as el  # noqa: E402
from gravbal_analysis.models.delta import DeltaModel  # noqa: E402
from gravbal_analysis.models.delta_stiffness import DeltaStiffness  # noqa: E402
from gravbal_analysis.models.description import load_description  # noqa: E402
from timing import best  # noqa: E402

FORCE = 931.0      # N, Table 5


def per_point(stiffness, P):
    unb, bal = np.empty((len(P), 6)), np.empty((len(P), 6))
    for k, p in enumerate(P):
        theta, pp = stiffness.posture(p[None])
        dg, d1 = el.elastic_parts(stiffness, theta, pp)
        unb[k], bal[k] = dg[0], dg[0] + FORCE * d1[0]
    return unb, bal


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--repeat', type=int, default=5)
    ap.add_argument('--spacing', type=float, default=0.01, help='grid step, m')
    ap.add_argument('--loop-points', type=int, default=0,
                    help='positions for the per-point loop (0 = all); its time is scaled to all')
    args = ap.parse_args(argv)
    desc = load_description(os.path.join(os.path.dirname(__file__), '..', 'src',
                                         'gravbal_analysis', 'data', 'delta.yaml'))
    s = DeltaStiffness(DeltaModel(desc))
    t_batch, emap = best(lambda: el.elastic_map(s, -1.0, force=FORCE, spacing=args.spacing),
                         args.repeat)
    n = emap.n_points
    X, Y = np.meshgrid(emap.x, emap.y, indexing='ij')
    P = np.stack([X[emap.inside], Y[emap.inside], np.full(n, -1.0)], axis=1)
    m = args.loop_points or n
    pick = np.linspace(0, n - 1, m).astype(int) if m < n else np.arange(n)
    t_loop, (unb, bal) = best(lambda: per_point(s, P[pick]), 1)
    t_loop_all = t_loop * n / len(pick)
    ref_u, ref_b = emap.unbalanced[emap.inside][pick], emap.balanced[emap.inside][pick]
    scale = np.abs(ref_u).max(axis=0)
    diff = float(max(np.abs((unb - ref_u) / scale).max(), np.abs((bal - ref_b) / scale).max()))
    mx = emap.maxima()
    out = {
        'positions': n, 'spacing_m': args.spacing, 'force_N': FORCE,
        'batched_s': t_batch, 'per_point_loop_s': t_loop_all,
        'per_point_loop_measured_positions': int(len(pick)),
        'loop_over_batched': t_loop_all / t_batch,
        'batched_positions_per_s': n / t_batch,
        'max_relative_difference': diff,
        'gains_percent': [round(100 * g, 2) for g in mx.gain],
        'load_avg': os.getloadavg(),
    }
    print(json.dumps(out, indent=2))
    if not diff < 1e-12:
        print('MAPS DIFFER', file=sys.stderr)
        return 1
    return 0


if __name__ == '__main__':
    sys.exit(main())

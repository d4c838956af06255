"""Benchmark: the Delta's constant pantograph force (Baradat et al. 2008, eqs. 10-12) over the
data file's workspace grid (61,325 platform positions), three ways, in the same run:

* gravbal: the batched pipeline of ``pantograph.static_study``'s force: closed-form inverse
  kinematics, J, static torques (eqs. 5-8) for all positions at once, then eq. 12;
* per-point loop (baseline): the same model called one position at a time, accumulating
  eq. 12's two sums;
* scipy (baseline for the optimisation step alone, when scipy is installed: it is not in the
  project's venv): ``minimize_scalar`` on eq. 10's RMS, given the batched torques, against
  eq. 12's closed form on the same arrays.

Exits non-zero if the forces differ by more than 1e-4 N (scipy's bounded Brent stops about
2e-6 N from the closed form). Run:

    source scripts/env.sh && python bench/bench_pantograph.py [--repeat 5] [--loop-points N]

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

from gravbal_analysis.mechanisms import pantograph as pg  # noqa: E402
from gravbal_analysis.models.delta import DeltaModel  # noqa: E402
from gravbal_analysis.models.description import load_description  # noqa: E402
from timing import best  # noqa: E402


def batched(model, P):
    theta = model.inverse_kinematics(P)
    J3 = model.jacobian(theta, P)[:, 2, :]
    tau = model.static_torque(theta, P)
    return pg.constant_force(J3, tau), J3, tau


def per_point(model, P):
    num = den = 0.0
    for p in P:
        theta = model.inverse_kinematics(p[None])
        j3 = model.jacobian(theta, p[None])[0, 2]
        tau = model.static_torque(theta, p[None])[0]
        num += float(j3 @ tau)
        den += float(j3 @ j3)
    return num / den


def main(argv=None) -> int:
    try:
        from scipy.optimize import minimize_scalar
    except ImportError:              # not in the project's venv: that baseline is left out
        minimize_scalar = None

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--repeat', type=int, default=5)
    ap.add_argument('--loop-points', type=int, default=0,
                    help='positions for the per-point loop (0 = all); its time is scaled to all')
    args = ap.parse_args(argv)
    desc = load_description(os.path.join(os.path.dirname(__file__), '..', 'src',
                                         'gravbal_analysis', 'data', 'delta.yaml'))
    model = DeltaModel(desc)
    P = pg.Workspace.from_dict(desc.workspace).points()
    n = len(P)
    t_batch, (F, J3, tau) = best(lambda: batched(model, P), args.repeat)
    t_eq12, F12 = best(lambda: pg.constant_force(J3, tau), args.repeat)

    def rms(f):
        return np.sqrt(np.sum((tau - J3 * f) ** 2) / n)

    t_scipy = res = None
    if minimize_scalar is not None:
        t_scipy, res = best(lambda: minimize_scalar(rms, bounds=(0.0, 2000.0), method='bounded',
                                                    options={'xatol': 1e-9}), args.repeat)
    m = args.loop_points or n
    sub = P[np.linspace(0, n - 1, m).astype(int)] if m < n else P
    t_loop, F_loop = best(lambda: per_point(model, sub), 1)
    F_loop_ref = batched(model, sub)[0]
    t_loop_all = t_loop * n / len(sub)
    out = {
        'positions': n, 'force_N': F,
        'batched_s': t_batch, 'per_point_loop_s': t_loop_all,
        'per_point_loop_measured_positions': len(sub),
        'loop_over_batched': t_loop_all / t_batch,
        'eq12_closed_form_s': t_eq12, 'scipy_minimize_scalar_s': t_scipy,
        'scipy_evaluations': None if res is None else int(res.nfev),
        'scipy_over_eq12': None if res is None else t_scipy / t_eq12,
        'force_differences_N': {'scipy': None if res is None else abs(res.x - F12),
                                'loop': abs(F_loop - F_loop_ref)},
        'load_avg': os.getloadavg(),
    }
    print(json.dumps(out, indent=2))
    ok = (res is None or out['force_differences_N']['scipy'] < 1e-4) \
        and out['force_differences_N']['loop'] < 1e-4
    if not ok:
        print('FORCES DIFFER', file=sys.stderr)
    return 0 if ok else 1


if __name__ == '__main__':
    sys.exit(main())

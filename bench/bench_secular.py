"""Benchmark: the ellipsoid radius's secular equation, safeguarded Newton (gravbal since issue
10; a numba kernel since issue 22) against the fixed 56-step bisection it replaced (numpy,
copied below as the baseline), same run.

On PUMA 560 postures, from the same W and h (eq. 28, W = L^-1 M J^-1, h = L^-1 (c + g - M J^-1
Jd qd); computed once, not timed), through ``radius_ellipsoid_set`` (the SVD of W and the
secular equation): one posture per call, as a single /evaluate_posture request does, and 10^4
postures batched. Checks that the two agree to 1e-12 relative. Run:

    source scripts/env.sh && python bench/bench_secular.py [--n 10000] [--single 2000]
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

from gravbal_analysis.core.acceleration_radius import radius_ellipsoid_set  # noqa: E402
from gravbal_analysis.models.description import load_description  # noqa: E402
from gravbal_analysis.models.serial_arm import ArmModel  # noqa: E402
from timing import best  # noqa: E402


def bisection_radius(W, h, iterations: int = 56):
    """gravbal's radius_ellipsoid before issue 10 (56 bisection steps), the baseline."""
    U, s, _ = np.linalg.svd(W)
    p = np.einsum('kji,kj->ki', U, h)
    inside = np.einsum('ki,ki->k', p, p) < 1.0
    ok = inside & (s[:, 0] > 0.0) & (s[:, -1] > 0.0)
    s_safe = np.where(ok[:, None], s, 1.0)
    rho = (s_safe / s_safe[:, :1]) ** 2
    lo, hi = np.zeros(len(W)), np.ones(len(W))

    def nearest(u):
        den = 1.0 - u[:, None] * rho
        return np.divide(p, den, out=np.zeros_like(p), where=(p != 0.0) & (den > 0.0))

    for _ in range(iterations):
        u = 0.5 * (lo + hi)
        z = nearest(u)
        neg = np.einsum('ki,ki->k', z, z) - 1.0 < 0.0
        lo, hi = np.where(neg, u, lo), np.where(neg, hi, u)
    z = nearest(lo)
    rest = np.einsum('ki,ki->k', z[:, 1:], z[:, 1:])
    z[:, 0] = np.where(p[:, 0] < 0.0, -1.0, 1.0) * np.sqrt(np.clip(1.0 - rest, 0.0, None))
    return np.where(ok, np.linalg.norm((z - p) / s_safe, axis=1), 0.0)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('--n', type=int, default=10000)
    ap.add_argument('--single', type=int, default=2000)
    ap.add_argument('--repeat', type=int, default=3)
    ap.add_argument('--json')
    a = ap.parse_args()
    arm = ArmModel(load_description('puma560'))
    rng = np.random.default_rng(1)
    Q = rng.uniform([-np.pi, -2.6, -0.8], [np.pi, 0.6, 3.9], (a.n, 3))
    V = rng.uniform(-1.0, 1.0, Q.shape)
    t = arm.terms(Q, V)
    MJinv = t.M @ np.linalg.inv(t.J)
    W = MJinv / arm.limits[None, :, None]
    h = (t.nle - np.einsum('kij,kj->ki', MJinv, t.jdqd)) / arm.limits
    k = a.single
    t_nb, r_n = best(lambda: radius_ellipsoid_set(W, h), a.repeat)
    t_bb, r_b = best(lambda: bisection_radius(W, h), a.repeat)
    t_n1, _ = best(lambda: [radius_ellipsoid_set(W[i:i + 1], h[i:i + 1]) for i in range(k)],
                   a.repeat)
    t_b1, _ = best(lambda: [bisection_radius(W[i:i + 1], h[i:i + 1]) for i in range(k)],
                   a.repeat)
    err = float(np.max(np.abs(r_n - r_b) / np.maximum(r_b, 1e-300)))
    res = dict(postures=a.n, single_postures=k,
               newton_single_us=1e6 * t_n1 / k, bisection_single_us=1e6 * t_b1 / k,
               single_ratio=t_b1 / t_n1,
               newton_batched_per_s=a.n / t_nb, bisection_batched_per_s=a.n / t_bb,
               batched_ratio=t_bb / t_nb, max_rel_diff=err)
    print(json.dumps(res, indent=2))
    if a.json:
        with open(a.json, 'w') as f:
            json.dump(res, f, indent=2)
    return 1 if err > 1e-12 else 0


if __name__ == '__main__':
    sys.exit(main())

"""Benchmark: acceleration radius of URDF arms with 6 and 7 joints (UR5, Panda from
example-robot-data), gravbal's core vs. pycapacity 2.1.9 on the same postures, same run.

For every posture both get the same M, J and gravity torque (gravbal's Pinocchio terms, computed
once beforehand and not timed) and the same torque limits:

- gravbal ellipsoid: ``image_map`` + ``radius_ellipsoid_image``, the exact radius of the
  gravity-shifted ellipsoid (batched over all postures, and one posture per call: the same
  numba kernels either way);
- gravbal box: ``image_map`` + ``radius_box_image`` (zonotope facets from pairs of generators),
  batched and one posture per call;
- pycapacity ellipsoid: ``acceleration_ellipsoid(J, M, t_max)`` per posture, which gives the
  ellipsoid's axes without the gravity shift (no radius);
- pycapacity polytope: ``acceleration_polytope(J, M, t_max, t_min, t_bias=g)`` per posture
  (hyperplane shifting, H-representation and vertices), then min d_i / ||H_i||.

The benchmark checks that the box radii agree with pycapacity's polytope to 1e-6 relative and
that gravbal's unshifted ellipsoid radius is pycapacity's smallest semi-axis, and exits non-zero
otherwise. Run:

    source scripts/env.sh && python bench/bench_urdf_radius.py [--n 2000] [--repeat 3]

Single core: OMP/OPENBLAS_NUM_THREADS=1 (set below before numpy loads).
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from importlib.metadata import distribution

for _v in ('OMP_NUM_THREADS', 'OPENBLAS_NUM_THREADS', 'MKL_NUM_THREADS'):
    os.environ.setdefault(_v, '1')

import numpy as np  # noqa: E402

sys.path.insert(0, os.path.join(os.path.dirname(__file__), '..', 'src', 'gravbal_analysis'))

from gravbal_analysis.core.acceleration_radius import (image_map, radius_box_image,  # noqa: E402
                                                       radius_ellipsoid_image)
from gravbal_analysis.robots.loader import load_robot  # noqa: E402
from timing import best  # noqa: E402

URDFS = {'ur5': 'ur_description/urdf/ur5_robot.urdf', 'panda': 'panda_description/urdf/panda.urdf'}


def run(name, n, repeat, n_single):
    import pycapacity.robot as pyc
    root = distribution('example-robot-data').locate_file(
        'cmeel.prefix/share/example-robot-data/robots')
    robot = load_robot(str(root / URDFS[name]))
    rng = np.random.default_rng(7)
    lo, hi = (np.clip(x, -np.pi, np.pi) for x in robot.position_limits)
    Q = rng.uniform(lo, hi, (n, robot.nq))
    t0 = time.perf_counter()
    t = robot.terms(Q)
    t_terms = time.perf_counter() - t0
    L = np.asarray(robot.torque_limits)

    def g_ell():
        A, a0, _ = image_map(t.M, t.J, t.g, limits=L)
        return radius_ellipsoid_image(A, a0)

    def g_box():
        A, a0, _ = image_map(t.M, t.J, t.g, limits=L)
        return radius_box_image(A, a0)

    def g_ell_single():
        return [radius_ellipsoid_image(*image_map(t.M[k:k + 1], t.J[k:k + 1], t.g[k:k + 1],
                                                  limits=L)[:2])[0] for k in range(n_single)]

    def g_box_single():
        return [radius_box_image(*image_map(t.M[k:k + 1], t.J[k:k + 1], t.g[k:k + 1],
                                            limits=L)[:2])[0] for k in range(n_single)]

    def p_ell():
        return [pyc.acceleration_ellipsoid(t.J[k], t.M[k], L) for k in range(n_single)]

    def p_poly():
        out = []
        for k in range(n_single):
            P = pyc.acceleration_polytope(t.J[k], t.M[k], L, -L, t_bias=t.g[k])
            H, d = np.asarray(P.H), np.asarray(P.d).ravel()
            out.append(max(0.0, float(np.min(d / np.linalg.norm(H, axis=1)))))
        return np.array(out)

    t_ge, r_e = best(g_ell, repeat)
    t_gb, r_b = best(g_box, repeat)
    t_g1, _ = best(g_ell_single, repeat)
    t_gb1, _ = best(g_box_single, repeat)
    t_pe, ells = best(p_ell, repeat)
    t_pp, r_p = best(p_poly, repeat)
    box_err = float(np.max(np.abs(r_b[:n_single] - r_p) / np.maximum(r_p, 1e-300)))
    A0, a00, _ = image_map(t.M[:n_single], t.J[:n_single], 0 * t.g[:n_single], limits=L)
    r0 = radius_ellipsoid_image(A0, a00)
    ell_err = float(np.max(np.abs(r0 - [min(e.radii) for e in ells]) / r0))
    rate = lambda k, s: k / s  # noqa: E731
    return dict(robot=name, joints=robot.nq, postures=n, pycapacity_postures=n_single,
                terms_postures_per_s=rate(n, t_terms),
                gravbal_ellipsoid_batched_per_s=rate(n, t_ge),
                gravbal_box_batched_per_s=rate(n, t_gb),
                gravbal_ellipsoid_single_per_s=rate(n_single, t_g1),
                gravbal_box_single_per_s=rate(n_single, t_gb1),
                pycapacity_ellipsoid_per_s=rate(n_single, t_pe),
                pycapacity_polytope_per_s=rate(n_single, t_pp),
                box_vs_polytope_max_rel_diff=box_err, ellipsoid_axes_max_rel_diff=ell_err)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('--n', type=int, default=2000, help='postures for gravbal (batched)')
    ap.add_argument('--n-single', type=int, default=300,
                    help='postures for the one-at-a-time paths (pycapacity, gravbal single)')
    ap.add_argument('--repeat', type=int, default=3)
    ap.add_argument('--json', help='write the results here')
    a = ap.parse_args()
    res = [run(name, a.n, a.repeat, min(a.n_single, a.n)) for name in URDFS]
    print(json.dumps(res, indent=2))
    if a.json:
        with open(a.json, 'w') as f:
            json.dump(res, f, indent=2)
    bad = [r['robot'] for r in res
           if r['box_vs_polytope_max_rel_diff'] > 1e-6 or r['ellipsoid_axes_max_rel_diff'] > 1e-9]
    if bad:
        print(f'radii disagree with pycapacity for {bad}', file=sys.stderr)
        return 1
    return 0


if __name__ == '__main__':
    sys.exit(main())

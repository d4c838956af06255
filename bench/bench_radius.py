"""Benchmark: acceleration radius of 10^4 PUMA 560 postures, gravbal's batched core vs. a
roboticstoolbox-python DHRobot built from the same data (inertia / gravload / jacob0 per posture).

Both paths feed the same exact radius formulas; the benchmark checks that the radii agree to
1e-9 and reports postures per second of each and their ratio. Run:

    source scripts/env.sh && python bench/bench_radius.py [--n 10000]

Single core: set OMP_NUM_THREADS / OPENBLAS_NUM_THREADS=1 (done below before numpy loads).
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

from gravbal_analysis.core.acceleration_radius import acceleration_radius, torque_map  # noqa: E402
from gravbal_analysis.models.serial_arm import ArmModel  # noqa: E402
from gravbal_analysis.models.description import load_description  # noqa: E402


def rtb_robot(desc):
    """DHRobot (modified D-H) with the data file's parameters; the wrist point mass is merged
    into link 3 (combined centre and parallel-axis inertia), the wrist centre is the tool."""
    import roboticstoolbox as rtb
    from spatialmath import SE3

    links = []
    for j in desc.joints:
        com = np.array(j.r) - [0.0, 0.0, j.d]
        links.append(dict(a=j.a_prev, alpha=j.alpha_prev, d=j.d, m=j.mass, r=com,
                          I=np.diag(j.inertia)))
    e = desc.end_point
    c, s = np.cos(e.alpha_prev), np.sin(e.alpha_prev)
    Rx = np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    tool_p = np.array([e.a_prev, 0.0, 0.0]) + Rx @ [0.0, 0.0, e.d]
    last = links[-1]
    for pm in desc.point_masses:
        p = tool_p + Rx @ (np.array(pm.r) - [0.0, 0.0, e.d])
        m0, c0, I0 = last['m'], last['r'], last['I']
        m = m0 + pm.mass
        cc = (m0 * c0 + pm.mass * p) / m
        shift = lambda mm, d: mm * (np.dot(d, d) * np.eye(3) - np.outer(d, d))  # noqa: E731
        last.update(m=m, r=cc, I=I0 + shift(m0, c0 - cc) + shift(pm.mass, p - cc))
    robot = rtb.DHRobot([rtb.RevoluteMDH(**L) for L in links], name=desc.name,
                        gravity=[0.0, 0.0, -9.81])
    T = np.eye(4)
    T[:3, :3] = Rx
    T[:3, 3] = tool_p
    robot.tool = SE3(T)
    return robot


def gravbal_radii(arm, Q):
    t = arm.terms(Q)
    W, h, _ = torque_map(t.M, t.J, t.g, limits=arm.limits)
    return acceleration_radius(W, h, 'ellipsoid')


def rtb_radii(robot, limits, Q):
    N = len(Q)
    M = np.empty((N, 3, 3))
    g = np.empty((N, 3))
    J = np.empty((N, 3, 3))
    for k, q in enumerate(Q):
        M[k] = robot.inertia(q)
        g[k] = robot.gravload(q)
        J[k] = robot.jacob0(q)[:3]
    W, h, _ = torque_map(M, J, g, limits=limits)
    return acceleration_radius(W, h, 'ellipsoid')


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('--n', type=int, default=10000)
    ap.add_argument('--repeat', type=int, default=3)
    ap.add_argument('--json', help='write the results here')
    a = ap.parse_args()
    desc = load_description('puma560')
    arm = ArmModel(desc)
    robot = rtb_robot(desc)
    rng = np.random.default_rng(1)
    Q = rng.uniform([-np.pi, -2.6, -0.8], [np.pi, 0.6, 3.9], (a.n, 3))

    def best(f):
        ts = []
        for _ in range(a.repeat):
            t0 = time.perf_counter()
            out = f()
            ts.append(time.perf_counter() - t0)
        return min(ts), out

    t_g, r_g = best(lambda: gravbal_radii(arm, Q))
    t_r, r_r = best(lambda: rtb_radii(robot, arm.limits, Q))
    err = float(np.max(np.abs(r_g - r_r) / np.maximum(r_r, 1e-300)))
    res = dict(postures=a.n, gravbal_postures_per_s=a.n / t_g, rtb_postures_per_s=a.n / t_r,
               ratio=t_r / t_g, max_rel_diff=err, gravbal_s=t_g, rtb_s=t_r)
    print(json.dumps(res, indent=2))
    if a.json:
        with open(a.json, 'w') as f:
            json.dump(res, f, indent=2)
    if err > 1e-9:
        print(f'radii differ by {err:.3e} > 1e-9', file=sys.stderr)
        return 1
    return 0


if __name__ == '__main__':
    sys.exit(main())

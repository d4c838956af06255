"""Maps and numbers of docs/mahjoub.md: Mahjoub 1990 Fig. 3.4's arm over its work volume.

    source scripts/env.sh && python docs/mahjoub_maps.py [--out docs/mahjoub_fig3_4_maps.png]

Writes the PNG (force radius without and with full balance, payload capacity, magnitude index,
with the equipotential lines of Fig. 3.5 and the generalized weight arrows of Fig. 3.7) and
prints the tables of the doc: field indices, values at a few postures, map extremes.

The maps are computed by the services' path: the ``Analyzer`` that /evaluate_posture and
/evaluate_workspace run (``Analyzer.radius`` and ``Analyzer.capability``), over the postures of
a Cartesian grid (inverse kinematics); "fully balanced" is the arm with its physical
counterweights (A1 = A2 = 0). The script checks them against the phase-1 functions called
directly (bare static torque g(q), and zero).
"""
import argparse
from pathlib import Path

import numpy as np

from gravbal_analysis.models.field_index import field_indices, normalized_coefficients
from gravbal_analysis.analysis.force_capability import force_radius, payload_capacity
from gravbal_analysis.analysis.generalized_weight import generalized_weight
from gravbal_analysis.models.description import load_description
from gravbal_analysis.models.parallel_drive import ParallelDriveModel
from gravbal_analysis.models.serial_arm import ArmModel
from gravbal_analysis.analysis.requests import make_analyzer

ROWS = (0, 2)
NAMES = ['mahjoub_fig3_4', 'mahjoub_fig6_1', 'mahjoub_fig6_8', 'mahjoub_fig6_15',
         'mahjoub_fig6_22']


def evaluate(m, J, g, rows):
    W, singular = generalized_weight(J, g, rows=rows)
    z = np.zeros_like(g)
    return {
        'W': W, 'singular': singular,
        'r_e': force_radius(J, g, m.limits, 'ellipsoid', rows=rows),
        'r_e0': force_radius(J, z, m.limits, 'ellipsoid', rows=rows),
        'r_b': force_radius(J, g, m.limits, 'box', rows=rows),
        'r_b0': force_radius(J, z, m.limits, 'box', rows=rows),
        'p_e': payload_capacity(J, g, m.limits, m.desc.gravity, 'ellipsoid'),
        'p_e0': payload_capacity(J, z, m.limits, m.desc.gravity, 'ellipsoid'),
        'p_b': payload_capacity(J, g, m.limits, m.desc.gravity, 'box'),
        'eta_m': np.linalg.norm(g / m.limits, axis=1),          # eq. 4.19-4.20
    }


def tables():
    print('arm              A1 (kg m)  A2 (kg m)   phi_l      phi_g   printed phi_g')
    for n in NAMES:
        m = ParallelDriveModel(load_description(n))
        f = field_indices(m)
        print(f"{n:16s} {m.A1:9.3f} {m.A2:9.3f} {f['local_field_index']:8.4f} "
              f"{f['global_field_index']:9.5f}  {m.desc.thesis['global_field_index']}")
    print()
    deg = np.radians
    postures = np.array([[90, 0], [45, -45], [0, -90], [60, 0], [135, 45], [30, -120],
                         [-30, -100]], float)
    print('arm              th1  th2   x      z     |  Wx      Wz    |  r_e    r_e0   r_b    '
          'r_b0  | p_e    p_e0   p_b  | eta_m')
    for n in ('mahjoub_fig3_4', 'mahjoub_fig6_1'):
        m = ParallelDriveModel(load_description(n))
        Q = deg(postures)
        t = m.terms(Q)
        e = evaluate(m, t.J, t.g, ROWS)
        P = m.end_position(Q)
        for k, q in enumerate(postures):
            print(f"{n:16s} {q[0]:4.0f} {q[1]:4.0f} {P[k, 0]:6.3f} {P[k, 2]:6.3f} | "
                  f"{e['W'][k, 0]:7.2f} {e['W'][k, 2]:7.2f} | {e['r_e'][k]:6.2f} "
                  f"{e['r_e0'][k]:6.2f} {e['r_b'][k]:6.2f} {e['r_b0'][k]:6.2f} | "
                  f"{e['p_e'][k]:5.2f} {e['p_e0'][k]:6.2f} {e['p_b'][k]:5.2f} | "
                  f"{e['eta_m'][k]:.3f}")
    print()
    puma = ArmModel(load_description('puma560'))
    Q = np.array([(0.0, -0.5, 3.0), (0.0, -1.0, 2.5), (0.0, -1.4, 2.0), (0.0, 0.0, 0.0)])
    t = puma.terms(Q)
    e = evaluate(puma, t.J, t.g, (0, 1, 2))
    print('puma560 q              W (N)                    r_e    r_e0   r_b    r_b0  | p_e   '
          'p_e0   p_b')
    for k, q in enumerate(Q):
        W = e['W'][k]
        qs = str(tuple(float(v) for v in q))
        print(f"{qs:20s} ({W[0]:7.2f} {W[1]:7.2f} {W[2]:7.2f})  {e['r_e'][k]:6.2f} "
              f"{e['r_e0'][k]:6.2f} {e['r_b'][k]:6.2f} {e['r_b0'][k]:6.2f} | "
              f"{e['p_e'][k]:5.2f} {e['p_e0'][k]:6.2f} {e['p_b'][k]:5.2f}")


def maps(out: Path):
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    m = ParallelDriveModel(load_description('mahjoub_fig3_4'))
    n = 481
    x = np.linspace(-1.2, 1.2, n)
    X, Z = np.meshgrid(x, x)
    P = np.stack([X.ravel(), Z.ravel()], 1)
    Q = m.inverse_kinematics(P)
    inside = np.all(np.isfinite(Q), axis=1)
    sin12 = np.abs(np.sin(Q[:, 0] - Q[:, 1]))
    inside &= np.where(inside, sin12 > 1e-6, False)
    t = m.terms(Q[inside])
    e = evaluate(m, t.J, t.g, ROWS)
    # the services' path: the analyser of /evaluate_posture and /evaluate_workspace
    an = make_analyzer('mahjoub_fig3_4')
    for mech, radius, payload in (('none', 'r_e', 'p_e'), ('counterweight', 'r_e0', 'p_e0')):
        cap = an.capability(an.radius(mech, Q[inside]), 'ellipsoid', Q[inside])
        assert np.allclose(cap.force_radius, e[radius], rtol=1e-12, atol=1e-9), mech
        assert np.allclose(cap.payload_capacity, e[payload], rtol=1e-12, atol=1e-9), mech
        e[radius], e[payload] = cap.force_radius, cap.payload_capacity

    def grid(v):
        out = np.full(n * n, np.nan)
        out[inside] = v
        return out.reshape(n, n)

    a1, a2 = normalized_coefficients(m.A1, m.A2)
    u = grid(a1 * np.sin(Q[inside, 0]) + a2 * np.sin(Q[inside, 1]))
    print(f"map: {inside.sum()} points; force radius (ellipsoid) unbalanced "
          f"{np.nanmin(e['r_e']):.2f}..{np.nanmax(e['r_e']):.2f} N mean {e['r_e'].mean():.2f}; "
          f"balanced {e['r_e0'].min():.2f}..{e['r_e0'].max():.2f} mean {e['r_e0'].mean():.2f}; "
          f"payload {e['p_e'].min():.2f}..{np.percentile(e['p_e'], 99):.2f} (99th pct) "
          f"median {np.median(e['p_e']):.2f} kg, balanced median {np.median(e['p_e0']):.2f} kg; "
          f"eta_m max {e['eta_m'].max():.3f}; r_e0 >= r_e everywhere: "
          f"{bool(np.all(e['r_e0'] >= e['r_e']))}; the services' Analyzer = the phase-1 "
          "functions to 1e-12")
    fig, axs = plt.subplots(2, 2, figsize=(12, 11))
    panels = [(grid(e['r_e']), 'force radius, unbalanced (N, ellipsoid bound)', 'viridis'),
              (grid(e['r_e0']), 'force radius, fully balanced (N): the minor semi-axis',
               'viridis'),
              (grid(np.minimum(e['p_e'], 40.0)), 'payload capacity, unbalanced (kg, '
               'capped at 40)', 'magma'),
              (grid(e['eta_m']), 'magnitude index eta_m = ||L^-1 g|| (eq. 4.20)', 'cividis')]
    th = np.linspace(0, 2 * np.pi, 400)
    for ax, (v, title, cmap) in zip(axs.ravel(), panels):
        im = ax.pcolormesh(X, Z, v, shading='auto', cmap=cmap)
        fig.colorbar(im, ax=ax, shrink=0.85)
        for r in (m.L2 - m.L1, m.L1 + m.L2):
            ax.plot(r * np.cos(th), r * np.sin(th), 'w-', lw=1)
        cs = ax.contour(X, Z, u, levels=np.round(np.arange(-0.8, 0.81, 0.2), 1), colors='w',
                        linewidths=0.6)
        ax.clabel(cs, fontsize=7, fmt='%.1f')
        ax.set_title(title, fontsize=10)
        ax.set_aspect('equal')
        ax.set_xlabel('x (m)')
        ax.set_ylabel('z (m)')
    # generalized weight arrows (Fig. 3.7) on a coarse grid, panel (a)
    xs = np.linspace(-1.1, 1.1, 15)
    XA, ZA = np.meshgrid(xs, xs)
    PA = np.stack([XA.ravel(), ZA.ravel()], 1)
    QA = m.inverse_kinematics(PA)
    okA = np.all(np.isfinite(QA), axis=1)
    okA[okA] &= np.abs(np.sin(QA[okA, 0] - QA[okA, 1])) > 0.2
    tA = m.terms(QA[okA])
    WA, _ = generalized_weight(tA.J, tA.g, rows=ROWS)
    axs[0, 0].quiver(PA[okA, 0], PA[okA, 1], WA[:, 0], WA[:, 2], color='r', scale=2500,
                     width=0.003)
    fig.suptitle("Mahjoub 1990 Fig. 3.4's arm (branch theta_2 < theta_1), limits 120 N m each; "
                 "white: equipotential lines u (Fig. 3.5), red: generalized weight W (Fig. 3.7)",
                 fontsize=10)
    fig.tight_layout()
    fig.savefig(out, dpi=90)
    print(f'wrote {out}')


if __name__ == '__main__':
    ap = argparse.ArgumentParser()
    ap.add_argument('--out', default=str(Path(__file__).with_name('mahjoub_fig3_4_maps.png')))
    args = ap.parse_args()
    tables()
    maps(Path(args.out))

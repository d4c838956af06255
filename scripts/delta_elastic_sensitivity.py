"""Sensitivity of the Delta's elastic errors (Baradat et al. 2008, sec. 5, Table 5) to the
reading of the load and to the stiffness model's reconstructed choices.

Varies one thing at a time from data/delta.yaml and prints a Markdown table of the maxima of
|dX| over the z = -1 m plane (unbalanced, eq. 22), the gains with F_bal (eq. 23) and the largest
distance from Table 5's gains. docs/delta.md shows its output. Run:

    source scripts/env.sh && python scripts/delta_elastic_sensitivity.py [--spacing 0.01]
"""
from __future__ import annotations

import argparse
import dataclasses
import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), '..', 'src', 'gravbal_analysis'))

from gravbal_analysis.analysis import elastic as el  # noqa: E402
from gravbal_analysis.mechanisms import pantograph as pg  # noqa: E402
from gravbal_analysis.models.delta import DeltaModel  # noqa: E402
from gravbal_analysis.models.delta_stiffness import DeltaStiffness  # noqa: E402
from gravbal_analysis.models.description import load_description  # noqa: E402


def _stiff(desc, **changes):
    return dataclasses.replace(desc, stiffness=dataclasses.replace(desc.stiffness, **changes))


def _arm(desc, **changes):
    return _stiff(desc, arm=dataclasses.replace(desc.stiffness.arm, **changes))


def _geometry(desc, **changes):
    return dataclasses.replace(desc, geometry=dataclasses.replace(desc.geometry, **changes))


def variants(desc, F_own):
    """(name, description, elastic_map keyword arguments)."""
    s = desc.stiffness
    R_r = desc.geometry.base_radius - desc.geometry.platform_radius
    out = [('as documented (79 kg at P with the links; F = 931 N)', desc, {}),
           (f'F = {F_own:.1f} N (gravbal eq. 12)', desc, dict(force=F_own)),
           ('load: 70 kg at P in all, with the links', desc,
            dict(payload=s.payload - (desc.masses.platform - s.payload))),
           ('load: 70 kg payload on the 79 kg platform, with the links', desc,
            dict(payload=desc.masses.platform + s.payload - (desc.masses.platform - s.payload))),
           ('load: 70 kg at P alone (no self-weight)', desc, dict(self_weight=False))]
    for d in (0.05, 0.10, 0.25):
        out.append((f'rod spacing d = {d} m', _stiff(desc, rod_spacing=d), {}))
    J = s.arm.torsion_constant
    out.append(('arm torsion J = 0.75 (I_y + I_z) (square tube)',
                _arm(desc, torsion_constant=0.75 * J), {}))
    out.append(('arm Euler-Bernoulli (no shear)', _arm(desc, shear_coefficient=0.0), {}))
    for r in (0.05, 0.15):
        out.append((f'platform radius r = {r} m (R - r kept)',
                    _geometry(desc, platform_radius=r, base_radius=r + R_r), {}))
    out.append(('actuator 1 on +y (legs turned 90 deg)',
                _geometry(desc, actuator_angles_deg=tuple(a + 90.0 for a in
                                                          desc.geometry.actuator_angles_deg)),
                {}))
    for rad in (0.4, 0.5, 0.6):
        out.append((f'plane radius {rad} m', desc, dict(radius=rad)))
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--spacing', type=float, default=0.01, help='grid step, m')
    args = ap.parse_args(argv)
    desc = load_description(os.path.join(os.path.dirname(__file__), '..', 'src',
                                         'gravbal_analysis', 'data', 'delta.yaml'))
    F_own = pg.static_study(DeltaModel(desc), pg.Workspace.from_dict(desc.workspace)).force
    paper = el.paper_table5(desc)
    print(f'z = {desc.stiffness.plane_z} m, grid {args.spacing} m; maxima of |dX| unbalanced '
          f'(mm, mrad) / gains (%); last column: largest |gain - Table 5| (points)\n')
    print('| variant | dx | dy | dz | dphi_x | dphi_y | dphi_z | gains dx, dy, dz, dphi_x, '
          'dphi_y, dphi_z | off by |')
    print('|---|---|---|---|---|---|---|---|---|')
    print('| paper, Table 5 | ' + ' | '.join(f'{1e3 * v:.3g}' for v in paper.unbalanced)
          + ' | ' + ', '.join(f'{100 * g:.1f}' for g in paper.gain) + ' | |')
    for name, d, kw in variants(desc, F_own):
        kw = dict(dict(force=931.0), **kw)
        mx = el.elastic_map(DeltaStiffness(DeltaModel(d)), desc.stiffness.plane_z,
                            spacing=args.spacing, **kw).maxima()
        off = 100 * np.abs(mx.gain - paper.gain).max()
        print(f'| {name} | ' + ' | '.join(f'{1e3 * v:.3g}' for v in mx.unbalanced) + ' | '
              + ', '.join(f'{100 * g:.1f}' for g in mx.gain) + f' | {off:.1f} |')


if __name__ == '__main__':
    main()

"""Sensitivity of the Delta's pantograph results to the reconstructed, unpublished data.

Varies one reconstruction choice of data/delta.yaml at a time (R - r, the workspace cylinder,
its grid step, the trajectory's circle) and prints Markdown tables of the constant force F
(eq. 12), its torque reductions, and the dynamic cases of Tables 2-3. docs/delta.md shows its
output. Run:

    source scripts/env.sh && python scripts/delta_sensitivity.py
"""
from __future__ import annotations

import dataclasses
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(__file__), '..', 'src', 'gravbal_analysis'))

from gravbal_analysis.mechanisms import pantograph as pg  # noqa: E402
from gravbal_analysis.models.delta import DeltaModel  # noqa: E402
from gravbal_analysis.models.description import load_description  # noqa: E402


def _with_offset(desc, offset):
    g = dataclasses.replace(desc.geometry, base_radius=desc.geometry.platform_radius + offset)
    return dataclasses.replace(desc, geometry=g)


def static_rows(desc):
    base = dict(desc.workspace)
    R_r = desc.geometry.base_radius - desc.geometry.platform_radius
    variants = [('as documented', desc, base)]
    for off in (0.05, 0.10, 0.20, 0.25):
        variants.append((f'R - r = {off:.2f} m', _with_offset(desc, off), base))
    for key, values in (('radius', (0.5, 0.6, 0.8)), ('z_min', (-1.2, -1.4)),
                        ('z_max', (-0.6, -0.8)), ('spacing', (0.05, 0.0125))):
        for v in values:
            variants.append((f'workspace {key} = {v} m', desc, dict(base, **{key: v})))
    print(f'Documented: R - r = {R_r:.2f} m, workspace {base}\n')
    print('| variant | F (N) | F vs 931 N | max reduction | sum-of-squares reduction '
          '| RMS reduction | max unbalanced torque (N m) |')
    print('|---|---|---|---|---|---|---|')
    for name, d, ws in variants:
        try:
            s = pg.static_study(DeltaModel(d), pg.Workspace.from_dict(ws))
        except ValueError as exc:
            where = str(exc).split(' m is')[0].replace('platform position ', '')
            print(f'| {name} | - | - | - | - | - | out of reach at {where} m |')
            continue
        c = s.constant
        print(f'| {name} | {s.force:.1f} | {100 * (s.force / 931 - 1):+.2f} % | '
              f'{100 * c.max_all:.1f} % | {100 * c.sum_of_squares:.2f} % | {100 * c.rms:.1f} % | '
              f'{max(c.max_1_unbalanced, 0):.0f} |')


def dynamic_rows(desc):
    spec = dict(desc.trajectory)
    variants = [('as documented', desc, spec)]
    for off in (0.05, 0.25):
        variants.append((f'R - r = {off:.2f} m', _with_offset(desc, off), spec))
    for rho in (0.2, 0.4):
        variants.append((f'circle radius {rho} m', desc,
                         dict(spec, line_top=[rho, 0.0, spec['line_top'][2]],
                              line_bottom=[rho, 0.0, spec['line_bottom'][2]])))
    variants.append(('line and circle 0.1 m higher', desc,
                     dict(spec, **{k: [spec[k][0], spec[k][1], spec[k][2] + 0.1]
                                   for k in ('line_top', 'line_bottom', 'circle_centre')})))
    print('\n| variant | F (N), rows 1-3 | constant-force gain | variable-force gain '
          '| max torque 1 unbalanced (N m) |')
    print('|---|---|---|---|---|')
    print('| paper, Tables 2-3 | 956, 897, 779 | 91, 83, 49 % | 94, 85, 60 % | 645, 652, 677 |')
    for name, d, sp in variants:
        cases = pg.dynamic_study(DeltaModel(d), sp)
        print(f'| {name} | ' + ', '.join(f'{c.force:.0f}' for c in cases) + ' | '
              + ', '.join(f'{100 * c.gain_constant:.0f}' for c in cases) + ' % | '
              + ', '.join(f'{100 * c.gain_variable:.0f}' for c in cases) + ' % | '
              + ', '.join(f'{c.max_1_unbalanced:.0f}' for c in cases) + ' |')


def main():
    desc = load_description(os.path.join(os.path.dirname(__file__), '..', 'src',
                                         'gravbal_analysis', 'data', 'delta.yaml'))
    static_rows(desc)
    dynamic_rows(desc)


if __name__ == '__main__':
    main()

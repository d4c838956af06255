"""The tables of docs/mahjoub.md ("The PUMA 560's force capability") and docs/delta.md (Table 5)
through the real analyser: two analyser processes (physical and thesis designs) are started,
called over /evaluate_workspace as a user would, and stopped.

    source scripts/env.sh && python docs/capability_tables.py

Prints, for the PUMA 560's default region (q2 x q3, 41 x 41) and both torque bounds, the mean
force radius and payload capacity without and with counterweights and parallelograms, the
relative gains of the means, the means of the pointwise gains (F_i - F_o) / F_o and
(P_i - P_o) / P_o (the static counterparts of MR_w, eq. 32), MR_w beside them, and the Delta's
Table 5 maxima.
"""
import os
import sys

import numpy as np

os.environ.setdefault('ROS_DOMAIN_ID', str(150 + os.getpid() % 50))
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')

import rclpy  # noqa: E402

from gravbal_msgs.srv import EvaluateWorkspace  # noqa: E402
from gravbal_analysis.analysis.elastic import COMPONENTS, paper_table5  # noqa: E402
from gravbal_analysis.models.description import load_description  # noqa: E402
from gravbal_analysis.nodes.client import (ServiceCaller, executable, start_node,  # noqa: E402
                                           stop_process)


def pct(x) -> str:
    return f'{round(100 * x, 1) + 0.0:+.1f} %'


def pointwise(with_mechanism, without) -> float:
    """Mean over the region of (with - without) / without (0 where without is 0)."""
    a, b = np.asarray(with_mechanism), np.asarray(without)
    return round(float(np.mean(np.where(b > 0, a / np.where(b > 0, b, 1.0) - 1.0, 0.0))), 6) + 0.0


def main() -> int:
    cmd = executable('gravbal_analysis', 'analyser')
    procs = {ns: start_node(cmd, env=dict(os.environ), params={'design': design}, ns=ns)
             for ns, design in (('/tables', 'physical'), ('/tables_thesis', 'thesis'))}
    rclpy.init()
    node = rclpy.create_node('capability_tables')
    caller = ServiceCaller(node)
    try:
        for ns in procs:
            if not caller.wait(EvaluateWorkspace, f'{ns}/evaluate_workspace', 90.0):
                print(f'{ns}: no analyser', file=sys.stderr)
                return 1
        print('| design | bound | mechanism | mean F_r, none (N) | mean F_r, with (N) | gain | '
              'FR_w | mean payload, none (kg) | mean payload, with (kg) | gain | PR_w | MR_w |')
        print('|---|---|---|---|---|---|---|---|---|---|---|---|')
        for ns, design in (('/tables', 'physical'), ('/tables_thesis', 'thesis')):
            for bound in ('ellipsoid', 'box'):
                for mech in ('counterweight', 'parallelogram'):
                    r = caller.call(EvaluateWorkspace, f'{ns}/evaluate_workspace',
                                    robot='puma560', mechanism=mech, torque_bound=bound)
                    if not r.success:
                        print(f'| {design} | {bound} | {mech} | FAILED: {r.message} |')
                        continue
                    fo, fi = r.force_radius_unbalanced_mean, r.force_radius_mean
                    po, pi = r.payload_capacity_unbalanced_mean, r.payload_capacity_mean
                    fr_w = pointwise(r.force_radius, r.force_radius_unbalanced)
                    pr_w = pointwise(r.payload_capacity, r.payload_capacity_unbalanced)
                    print(f'| {design} | {bound} | {mech} | {fo:.2f} | {fi:.2f} | '
                          f'{pct(fi / fo - 1)} | {fr_w:+.4f} | {po:.2f} | {pi:.2f} | '
                          f'{pct(pi / po - 1)} | {pr_w:+.4f} | '
                          f'{r.maneuverability_ratio_mean:+.4f} |')
        paper = paper_table5(load_description('delta'))
        print('\n| component | design (F) | gravbal unbalanced | gravbal balanced | gain | '
              'paper unbalanced | paper balanced | paper gain |')
        print('|---|---|---|---|---|---|---|---|')
        for ns, what in (('/tables_thesis', 'thesis (931 N)'), ('/tables', 'physical (931.7 N)')):
            r = caller.call(EvaluateWorkspace, f'{ns}/evaluate_workspace', robot='delta',
                            mechanism='pantograph')
            if not r.success:
                print(f'| {what}: FAILED: {r.message} |')
                continue
            for k, c in enumerate(COMPONENTS):
                unit = 'mm' if k < 3 else 'mrad'
                u, b = r.elastic_displacement_unbalanced_max[k], r.elastic_displacement_max[k]
                print(f'| {c} | {what} | {1e3 * u:.3f} {unit} | {1e3 * b:.3f} {unit} | '
                      f'{100 * (1 - b / u):.1f} % | {1e3 * paper.unbalanced[k]:.3f} {unit} | '
                      f'{1e3 * paper.balanced[k]:.3f} {unit} | {100 * paper.gain[k]:.1f} % |')
            print(f'(over {sum(r.inside)} platform positions)')
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        for p in procs.values():
            stop_process(p)
    return 0


if __name__ == '__main__':
    sys.exit(main())

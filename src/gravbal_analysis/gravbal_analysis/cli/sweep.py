"""``gravbal sweep``: a design sweep from the command line, with a progress bar (docs/sweep.md).

    gravbal sweep ROBOT MECHANISM [--param NAME=LOWER:UPPER:STEPS ...] [--years N]
                  [--scheduler ADDRESS | --workers N | --inprocess] [--output-dir DIR]
                  [--name NAME] [--torque-bound ellipsoid|box] [--chunk N] [--quiet]

Without ``--param`` the mechanism's default grid (at least 1,000 designs). The work runs on an
embedded Dask LocalCluster of ``--workers`` processes (default: one per core), on an existing
cluster (``--scheduler tcp://host:8786``: start ``dask scheduler`` on one machine and
``dask worker tcp://host:8786`` on each of the others), or in this process (``--inprocess``).
It prints the parameters and their defaults, the reference designs (unbalanced, the physical
full balance, Cheng's printed thesis design where the robot has it), the Pareto set, the best
design and where the CSV and the PNG are. ``--node`` sends the goal to a running analyser's
/sweep_designs action instead (the analyser's cluster does the work).
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

from ..mechanisms import registry

__all__ = ['main', 'parse_param']


def parse_param(text: str) -> tuple:
    """NAME=LOWER:UPPER:STEPS (or NAME=VALUE) -> (name, lower, upper, steps)."""
    try:
        name, rng = text.split('=', 1)
        parts = rng.split(':')
        if len(parts) == 1:
            return name.strip(), float(parts[0]), float(parts[0]), 1
        lo, hi, k = parts
        return name.strip(), float(lo), float(hi), int(k)
    except ValueError:
        raise argparse.ArgumentTypeError(f'{text!r}: use NAME=LOWER:UPPER:STEPS or NAME=VALUE')


def _row(names, values, width=11) -> str:
    return ' '.join(f'{v:>{width}.5g}' if isinstance(v, float) else f'{v:>{width}}'
                    for v in values)


def _table(cols, X, F, rows, out):
    from ..analysis.sweep import OBJECTIVES
    heads = [*cols, *OBJECTIVES]
    out.write('  index ' + ' '.join(f'{h[:11]:>11}' for h in heads) + '\n')
    for i in rows:
        out.write(f'{i:>7} ' + _row(heads, [float(v) for v in (*X[i], *F[i])]) + '\n')


def _references(an, mechanism, years, bound, out):
    """The unbalanced arm, the physical full balance and the thesis design, as the sweep sees
    them (the same objectives)."""
    from ..analysis.sweep import OBJECTIVES, _Context, evaluate_balanced
    from ..core.errors import RequestError
    ctx = _Context(an)
    out.write(f'reference designs over {ctx.what}:\n')
    out.write(f'  {"design":<22}' + ' '.join(f'{h[:11]:>11}' for h in OBJECTIVES) + '\n')
    robot = an.robot
    for label, design, mech in (('unbalanced', 'physical', 'none'),
                                ('physical (full)', 'physical', mechanism),
                                ('thesis (Cheng)', 'thesis', mechanism)):
        if design not in robot.designs:
            continue
        try:
            bal = robot.balanced(mech, design)
            obj, note = evaluate_balanced(an, mechanism, bal, years, bound, ctx, design)
        except RequestError as exc:
            out.write(f'  {label:<22} {exc}\n')
            continue
        suffix = f'  ({note})' if note else ''
        out.write(f'  {label:<22}' + _row(OBJECTIVES, list(obj)) + suffix + '\n')


def run_local(args, out=sys.stdout) -> int:
    from ..analysis import sweep as sw
    from ..analysis.engine import INPROCESS, Engine
    from ..analysis.jobs import Jobs, progress_printer
    from ..analysis.requests import Analyzers, make_analyzer
    from ..core.errors import RequestError
    analyzers = Analyzers()
    err = analyzers.load(args.robot, lambda e: make_analyzer(e))
    if err:
        print(f'gravbal sweep: {err}', file=sys.stderr)
        return 2
    an = next(iter(analyzers.values()))
    scheduler = INPROCESS if args.inprocess else (args.scheduler or '')
    engine = Engine(scheduler, args.workers or None)
    jobs = Jobs(engine)
    names = [p[0] for p in args.param]
    try:
        spec, cols, designs = jobs.sweep_plan(
            analyzers, an.name, args.mechanism, names, [p[1] for p in args.param],
            [p[2] for p in args.param], [p[3] for p in args.param], args.years,
            args.torque_bound)
        params = an.robot.sweep_parameters(args.mechanism)
        out.write(f'{an.name} {args.mechanism}: {len(designs)} designs on {engine.describe()}'
                  + (f', N = {spec.years:g} years' if spec.years else '') + '\n')
        for k, p in enumerate(params):
            vals = np.unique(designs[:, k])
            rng = (f'{vals[0]:.5g} .. {vals[-1]:.5g} ({len(vals)} values)' if len(vals) > 1
                   else 'fixed')
            out.write(f'  {p.name:<22} default {p.default:<10.5g} {p.unit:<3} {rng}: '
                      f'{p.meaning}\n')
        if not args.quiet:
            _references(an, args.mechanism, spec.years, spec.bound, out)
        t0 = time.perf_counter()
        job = jobs.sweep_job(spec, designs, args.chunk)
        watch = None if args.quiet else progress_printer(out, 'sweep')
        F, notes = sw.collect(jobs.wait(job, watch), len(designs))
        elapsed = time.perf_counter() - t0
    except RequestError as exc:
        print(f'\ngravbal sweep: {exc}', file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print('\ngravbal sweep: interrupted; the cluster\'s tasks are cancelled', file=sys.stderr)
        return 130
    finally:
        engine.close()
    out.write(f'\n{len(designs)} designs in {elapsed:.1f} s\n')
    stem = args.name or f'{an.name}_{args.mechanism}_{time.strftime("%Y%m%d-%H%M%S")}'
    path = sw.write_csv(Path(args.output_dir) / 'sweeps' / f'{stem}.csv', cols, designs, F, notes)
    front = sw.pareto_set(F, spec.years)
    plot = sw.plot_front(path.with_suffix('.png'), F, front, spec.years,
                         f'{an.name} {args.mechanism}: {len(designs)} designs')
    refused = [i for i, n in enumerate(notes) if n]
    if refused:
        out.write(f'{len(refused)} designs refused (note column), e.g. #{refused[0]}: '
                  f'{notes[refused[0]]}\n')
    order = sorted(front, key=lambda i: (F[i, 0], -F[i, 2]))
    out.write(f'Pareto set ({len(front)} designs: RMS holding torque vs MR_w vs service life), '
              'by RMS torque:\n')
    _table(cols, designs, F, order[:args.show] if args.show else order, out)
    if args.show and len(order) > args.show:
        out.write(f'  ... {len(order) - args.show} more in the CSV\n')
    best = sw.best_design(F, spec.years)
    if best is not None:
        out.write('compromise (the Pareto design closest to the ideal point, docs/sweep.md):\n')
        _table(cols, designs, F, [best], out)
    out.write(f'CSV: {path.resolve()}\nPNG: {plot.resolve()}\n')
    return 0


def run_node(args, out=sys.stdout) -> int:
    """Send the sweep to a running analyser's /sweep_designs (its cluster does the work)."""
    import rclpy
    from gravbal_msgs.action import SweepDesigns
    from action_msgs.msg import GoalStatus
    from ..nodes.client import ActionCaller
    rclpy.init()
    node = rclpy.create_node('gravbal_sweep')
    try:
        fields = dict(robot=args.robot, mechanism=args.mechanism,
                      parameter_names=[p[0] for p in args.param],
                      lower=[p[1] for p in args.param], upper=[p[2] for p in args.param],
                      steps=[p[3] for p in args.param], service_years=float(args.years),
                      torque_bound=args.torque_bound, output_name=args.name or '')
        goal = ActionCaller(node, SweepDesigns, args.node, fields, timeout=30.0)
        t0 = time.monotonic()
        try:
            while not goal.done():
                goal.spin(0.1)
                if goal.feedback and not args.quiet:
                    f = goal.feedback[-1]
                    frac = f.done / f.total if f.total else 1.0
                    out.write(f'\rsweep [{"#" * int(40 * frac):<40}] {f.done}/{f.total} '
                              f'{time.monotonic() - t0:6.1f} s; Pareto set {f.pareto_size}')
                    out.flush()
        except KeyboardInterrupt:
            goal.cancel()
        status, result = goal.result()
        out.write('\n' + result.message + '\n')
        if status != GoalStatus.STATUS_SUCCEEDED:
            return 1
        from ..analysis.sweep import read_csv
        cols, X, F, _ = read_csv(result.result_path)
        order = sorted(result.pareto_indices, key=lambda i: (F[i, 0], -F[i, 2]))
        _table(cols, X, F, order[:args.show] if args.show else order, out)
        out.write(f'CSV: {result.result_path}\nPNG: {result.plot_path}\n')
        return 0
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog='gravbal sweep', description=__doc__.splitlines()[0])
    ap.add_argument('robot', help='description name or file (puma560, delta, a URDF)')
    names = dict.fromkeys(registry.sized() + sum(registry.kinds().values(), ()))
    ap.add_argument('mechanism', help=' | '.join(names) + ' | joint:mechanism pairs '
                    '(joint_2:counterweight,joint_3:parallelogram)')
    ap.add_argument('--param', action='append', default=[], type=parse_param,
                    metavar='NAME=LO:HI:STEPS', help='sweep this parameter (repeatable); the '
                    'others keep their physical values; none: the default grid')
    ap.add_argument('--years', type=float, default=0.0, help='N: DR_w after N years and the '
                    'service-life horizon (0: the error model\'s, 12 for the PUMA 560)')
    ap.add_argument('--torque-bound', default='', help='ellipsoid (default) or box')
    ap.add_argument('--scheduler', default='', help='address of a Dask scheduler '
                    '(tcp://host:8786); default: an embedded LocalCluster')
    ap.add_argument('--workers', type=int, default=0, help='worker processes of the embedded '
                    'LocalCluster (default: one per core)')
    ap.add_argument('--inprocess', action='store_true', help='no Dask: run in this process')
    ap.add_argument('--chunk', type=int, default=4, help='designs per task (default 4)')
    ap.add_argument('--output-dir', default='output', help='CSV and PNG go to DIR/sweeps/')
    ap.add_argument('--name', default='', help='file name stem (default: robot, mechanism, '
                    'time)')
    ap.add_argument('--show', type=int, default=25, help='Pareto designs to print (0: all)')
    ap.add_argument('--quiet', action='store_true', help='no progress bar, no references')
    ap.add_argument('--node', nargs='?', const='/sweep_designs', default=None,
                    help='send the goal to a running analyser\'s action (default '
                    '/sweep_designs) instead of running here')
    args = ap.parse_args(argv)
    if args.chunk < 1 or args.workers < 0 or not math.isfinite(args.years):
        ap.error('--chunk >= 1, --workers >= 0, --years finite')
    if args.node:
        return run_node(args)
    return run_local(args)


if __name__ == '__main__':
    np.seterr(all='ignore')
    sys.exit(main())

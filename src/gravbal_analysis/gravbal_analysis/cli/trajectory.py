"""``gravbal trajectory``: the /evaluate_trajectory evaluation from the command line (issue 24).

    gravbal trajectory FILE [--robot puma560] [--mechanism counterweight] [--payload KG]
                       [--torque-bound ellipsoid|box] [--topic TOPIC] [--output-dir DIR]
                       [--scheduler ADDRESS | --workers N | --inprocess]

FILE is a YAML JointTrajectory (``joint_names`` and ``points``, each with ``positions``,
optionally ``velocities``/``accelerations``, and ``time_from_start`` as ``{sec, nanosec}`` or
seconds; the whole may sit under a ``trajectory:`` key, as in an EvaluateTrajectory goal, whose
``robot``, ``mechanism``, ``payload`` and ``torque_bound`` are then the defaults), or a recorded
bag (a directory with metadata.yaml, or a .mcap file): the sensor_msgs/JointState messages of
``--topic`` (default: the first JointState topic), timed by their header stamps (the log time
where a stamp is zero), velocities used when every message has them. The same core as the
action (analysis/trajectory.py) evaluates it, in process by default (``--workers N``: an
embedded Dask LocalCluster; ``--scheduler``: a running cluster); it prints the summary table and
writes the CSV and the PNG under ``--output-dir``/trajectories. Exit code 1 on a refusal.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

__all__ = ['main', 'read_yaml', 'read_bag_states']


def _seconds(value) -> float:
    if isinstance(value, dict):
        return float(value.get('sec', 0)) + float(value.get('nanosec', 0)) * 1e-9
    return float(value)


def read_yaml(path) -> tuple:
    """(goal defaults, names, times, positions, velocities, accelerations) of a YAML file."""
    import yaml
    from ..core.errors import RequestError
    with open(path, encoding='utf-8') as f:
        doc = yaml.safe_load(f)
    if not isinstance(doc, dict):
        raise RequestError(f'{path}: not a JointTrajectory (a YAML map)')
    goal = {}
    if 'trajectory' in doc:
        goal = {k: doc[k] for k in ('robot', 'mechanism', 'payload', 'torque_bound') if k in doc}
        doc = doc['trajectory']
    pts = doc.get('points') or []
    try:
        return (goal, list(doc.get('joint_names') or []),
                [_seconds(p.get('time_from_start', 0)) for p in pts],
                [p.get('positions') or [] for p in pts],
                [p.get('velocities') or [] for p in pts],
                [p.get('accelerations') or [] for p in pts])
    except (AttributeError, TypeError, ValueError) as exc:
        raise RequestError(f'{path}: not a JointTrajectory: {exc}') from exc


def read_bag_states(path, topic: str = '') -> tuple:
    """(topic, names, times, positions, velocities) of a bag's JointState messages; the names
    of the first message (the others must name the same joints in the same order)."""
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState
    from ..bag.reader import read_bag
    from ..core.errors import RequestError
    names, times, pos, vel = None, [], [], []
    for m in read_bag(path):
        if m.type != 'sensor_msgs/msg/JointState' or (topic and m.topic != topic):
            continue
        topic = m.topic
        js = deserialize_message(bytes(m.data), JointState)
        if names is None:
            names = list(js.name)
        elif list(js.name) != names:
            continue                       # another group's message on the same topic
        stamp = js.header.stamp.sec * 10 ** 9 + js.header.stamp.nanosec      # ns, exact
        times.append(stamp if stamp > 0 else m.log_time)
        pos.append(list(js.position))
        vel.append(list(js.velocity))
    if names is None:
        raise RequestError(f'{path}: no sensor_msgs/JointState messages'
                           + (f' on {topic}' if topic else ''))
    if any(len(v) == 0 for v in vel):
        vel = [[] for _ in vel]
    t0 = times[0]
    return topic, names, [(t - t0) * 1e-9 for t in times], pos, vel


def _table(rep, out):
    heads = ('joint', 'peak unbal', 'peak bal', 'rms unbal', 'rms bal', 'g share', 'E unbal',
             'E bal', 'use unbal', 'use bal')
    out.write(f'{heads[0]:<12}' + ''.join(f'{h:>11}' for h in heads[1:]) + '\n')
    for k, j in enumerate(rep.joint_names):
        vals = (rep.peak_torque_unbalanced[k], rep.peak_torque[k], rep.rms_torque_unbalanced[k],
                rep.rms_torque[k], rep.gravity_share_unbalanced[k], rep.energy_unbalanced[k],
                rep.energy[k], rep.torque_limit_usage_unbalanced[k], rep.torque_limit_usage[k])
        out.write(f'{j:<12}' + ''.join(f'{v:>11.4g}' for v in vals) + '\n')
    out.write('(N m; g share: RMS gravity / RMS total, unbalanced; E: J; use: peak / limit)\n')
    out.write(f'smallest acceleration radius: {rep.acceleration_radius_min_unbalanced:.4g} m/s^2 '
              f'unbalanced (point {rep.acceleration_radius_min_unbalanced_index}, '
              f't = {rep.acceleration_radius_min_unbalanced_time:.4g} s), '
              f'{rep.acceleration_radius_min:.4g} m/s^2 balanced (point '
              f'{rep.acceleration_radius_min_index}, t = {rep.acceleration_radius_min_time:.4g} s)'
              '\n')


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog='gravbal trajectory', description=__doc__.splitlines()[0])
    ap.add_argument('file', help='YAML JointTrajectory, or a bag (directory or .mcap)')
    ap.add_argument('--robot', help='robot (default: the YAML goal\'s, else puma560)')
    ap.add_argument('--mechanism', help='mechanism spec (default: the goal\'s, else '
                    'counterweight), e.g. joint_2:counterweight,joint_3:parallelogram')
    ap.add_argument('--payload', type=float, help='kg at the end point (default 0)')
    ap.add_argument('--torque-bound', choices=('ellipsoid', 'box'))
    ap.add_argument('--topic', default='', help='the bag\'s JointState topic')
    ap.add_argument('--output-dir', default='output')
    where = ap.add_mutually_exclusive_group()
    where.add_argument('--scheduler', help='a Dask scheduler address')
    where.add_argument('--workers', type=int, help='an embedded LocalCluster of N workers')
    where.add_argument('--inprocess', action='store_true', help='in this process (default)')
    args = ap.parse_args(argv)

    from ..analysis import trajectory as tr
    from ..analysis.engine import INPROCESS, Engine
    from ..analysis.jobs import Jobs
    from ..analysis.report import check_request
    from ..analysis.requests import make_analyzer
    from ..core.errors import RequestError
    path = Path(args.file)
    engine = Engine(args.scheduler or ('' if args.workers else INPROCESS), args.workers)
    try:
        if path.is_dir() or path.suffix == '.mcap':
            topic, names, times, pos, vel = read_bag_states(path, args.topic)
            goal, acc = {}, [[] for _ in pos]
            print(f'{path}: {len(pos)} JointState messages on {topic}')
        else:
            goal, names, times, pos, vel, acc = read_yaml(path)
        robot = args.robot or goal.get('robot') or 'puma560'
        mechanism = args.mechanism or goal.get('mechanism') or 'counterweight'
        payload = args.payload if args.payload is not None else float(goal.get('payload', 0.0))
        an = make_analyzer(robot)
        bound = check_request(mechanism, an.robot.mechanisms, 0.0,
                              args.torque_bound or goal.get('torque_bound', ''), an.name)
        mo = tr.motion(an.robot.joint_names, names, times, pos, vel, acc)
        jobs = Jobs(engine, inline_postures=0 if args.workers or args.scheduler else 50_000)
        stem = Path(args.output_dir) / 'trajectories' / tr.output_stem(robot, mechanism)
        rep, _ = tr.evaluate_motion(jobs, an, mo, mechanism, bound, payload,
                                    stem.with_suffix('.csv'), stem.with_suffix('.png'),
                                    f'{robot} {mechanism}')
    except (RequestError, OSError) as exc:
        print(f'gravbal trajectory: {exc}', file=sys.stderr)
        return 1
    finally:
        engine.close()
    print(rep.message)
    _table(rep, sys.stdout)
    print(f'csv: {rep.result_path}\nplot: {rep.plot_path}')
    return 0


if __name__ == '__main__':
    sys.exit(main())

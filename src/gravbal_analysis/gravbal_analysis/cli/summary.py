"""What a run recorded: messages per topic, and the actuator torques along the simulated motions
without and with the mechanism (``gravbal up``, ``gravbal bag info`` and the demo print them)."""
from __future__ import annotations

__all__ = ['print_recorded', 'torque_reductions', 'print_live_summary']


def print_recorded(bag_path, report=None, verify: bool = False):
    """Messages per topic that the bag's files hold, and, when the bag was not closed or is
    damaged, what is wrong, what the files hold and how to finish it. A closed file is read
    from its summary; ``verify`` checks its chunks' CRCs too (time grows with the file's size).
    Returns the ``bag.reader.BagReport`` (BagError if the bag cannot be read at all)."""
    from ..bag.reader import inspect_bag
    report = report or inspect_bag(bag_path, verify)
    meta = report.metadata or {}
    print(f'bag: {bag_path}')
    for topic, (typ, n) in sorted(report.topics.items()):
        m = meta.get(topic, (typ, n))[1]
        note = '' if report.metadata is None or m == n else f'  (metadata.yaml: {m})'
        print(f'  {topic:<40s} {n:8d}  {typ}{note}')
    if report.closed:
        return report
    print('  NOT CLOSED or damaged: the recorder did not finish this bag (it was killed, or '
          'its disk\n  filled up), or bytes of it are damaged. What the files hold:')
    for line in report.problems():
        print(f'    {line}')
    print(f'  The counts above are the messages of the intact chunks. `gravbal bag reindex '
          f'{bag_path}`\n  finalises it (index, footer, metadata.yaml; a damaged original is '
          'kept beside it);\n  that is needed before opening it in Foxglove, whose reader '
          'needs the index.')
    return report


def torque_reductions(bag_path) -> dict:
    """Actuator torques along the recorded motions, without and with the mechanism.

    {(robot, mechanism): dict(joints, unbalanced, balanced, gravity, states, recorded)} with,
    per joint, (max |tau|, rms tau) of: the unbalanced robot (the JointState effort, its inverse
    dynamics), the balanced robot (BalanceTorque residual, same motion), and g(q); ``states`` is
    the number of BalanceTorques, ``recorded`` that of the robot's JointStates in the bag (fewer
    states than recorded: the balancer fell behind the stream).
    """
    import numpy as np
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState

    from gravbal_msgs.msg import BalanceTorque

    from ..bag.reader import read_bag
    effort, bal, recorded = {}, {}, {}
    for m in read_bag(bag_path):
        if m.topic == '/balance_torque':
            b = deserialize_message(m.data, BalanceTorque)
            names, g, r = bal.setdefault((b.robot, b.mechanism), (list(b.joint_names), [], []))
            g.append(list(b.gravity_torque))
            r.append(list(b.residual_torque))
        elif m.topic.endswith('/joint_states'):
            robot = m.topic.strip('/').split('/')[0]
            recorded[robot] = recorded.get(robot, 0) + 1
            js = deserialize_message(m.data, JointState)
            if len(js.effort) == len(js.name):
                effort.setdefault(robot, []).append(list(js.effort))

    def stats(x):
        x = np.array(x)
        return np.abs(x).max(0), np.sqrt((x ** 2).mean(0))
    out = {}
    for (robot, mech), (names, g, r) in bal.items():
        out[(robot, mech)] = dict(joints=names, balanced=stats(r), gravity=stats(g),
                                  unbalanced=stats(effort[robot]) if robot in effort else None,
                                  states=len(r), recorded=recorded.get(robot, 0))
    return out


def print_live_summary(bag_path, plots_dir=None):
    """Messages recorded per topic, torque reductions along the simulated motions, and where
    the bag and the plots are."""
    print('\n== recorded ==')
    print_recorded(bag_path)
    print('\n== actuator torques along the simulated trajectories (N m) ==')
    print('unbalanced: the robot without the mechanism (the JointState effort, inverse dynamics);'
          '\nbalanced: with it (BalanceTorque residual: the balanced robot\'s inverse dynamics of '
          'the same motion); g: gravity alone')
    print(f'{"robot":<8s} {"mechanism":<14s} {"joint":<8s} {"max unbal":>9s} {"max bal":>8s} '
          f'{"red.":>6s}  {"rms unbal":>9s} {"rms bal":>8s} {"red.":>6s}  {"max |g|":>8s}')

    def red(a, b):
        return f'{100 * (1 - b / a):5.1f}%' if a > 1e-9 else '     -'
    for (robot, mech), d in sorted(torque_reductions(bag_path).items()):
        (bm, br), (gm, _) = d['balanced'], d['gravity']
        um, ur = d['unbalanced'] if d['unbalanced'] is not None else (gm * float('nan'),) * 2
        for k, name in enumerate(d['joints']):
            print(f'{robot:<8s} {mech:<14s} {name:<8s} {um[k]:9.2f} {bm[k]:8.2f} '
                  f'{red(um[k], bm[k])}  {ur[k]:9.2f} {br[k]:8.2f} {red(ur[k], br[k])}  '
                  f'{gm[k]:8.2f}')
        if d['states'] >= d['recorded']:      # also: no JointStates recorded
            print(f'{"":<23s} ({d["states"]} states)')
        else:
            print(f'{"":<23s} ({d["states"]} states balanced of {d["recorded"]} recorded: the '
                  'balancer fell behind the stream and dropped the rest)')
    print(f'\nbag: {bag_path}\n  (gravbal bag info {bag_path}; on a full ROS 2 install: '
          f'ros2 bag play {bag_path};\n  Foxglove: open its .mcap file with the layout '
          'foxglove/gravbal_layout.json)')
    if plots_dir:
        print(f'plots and node logs: {plots_dir}')

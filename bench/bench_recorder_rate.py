"""Benchmark: the recorder at the suite's load, a baseline recorder and this tree's in one run.

A publisher process offers what ``gravbal up`` gives the recorder with both simulators at
``--rate`` (1 kHz): two JointState topics at ``rate`` and /balance_torque at twice that
(reliable, keep-last 10000, as the simulators and balancers publish), on the clock's schedule
(t0 + k / rate, catching up when late), pre-serialised so that the publisher costs little. For
each recorder in turn (the baseline's, from ``git archive <--baseline>`` of this repository,
then this tree's installed one; both with qos_depth 10000) it runs ``--seconds``, waits for
every message to be acknowledged (at most 60 s), stops the recorder with SIGTERM and reads the
bag. Measured per recorder:

* kept / published per topic (goal 1.0);
* the recorder's CPU time (utime + stime from /proc, from the first published message to the
  publisher's end) per published message, and per second of the window.

``--burners N`` runs N busy processes beside it (one per core: the live-load test's machine),
stopped by PID at the end. Alternates the recorders ``--repeat`` times.

    source scripts/env.sh && python bench/bench_recorder_rate.py [--seconds 20] [--rate 1000]
        [--burners 0] [--baseline main] [--repeat 1]
"""
from __future__ import annotations

import argparse
import json
import os
import signal
import struct
import subprocess
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault('ROS_DOMAIN_ID', str(150 + os.getpid() % 40))
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'

ROOT = Path(__file__).resolve().parents[1]
CLK = os.sysconf('SC_CLK_TCK')
NS = '/bench_rate'
JS = {'puma560': f'{NS}/puma560/joint_states', 'delta': f'{NS}/delta/joint_states'}
BT = f'{NS}/balance_torque'


def cpu_seconds(pid: int) -> float:
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return sum(int(x) for x in fields[11:13]) / CLK


def _messages():
    """One cycle of pre-serialised JointStates per robot (stamps patched per message) and a
    BalanceTorque of the robot's size."""
    import numpy as np
    from rclpy.serialization import serialize_message

    from gravbal_analysis.live import cdr
    from gravbal_msgs.msg import BalanceTorque
    out = {}
    for robot, n in (('puma560', 6), ('delta', 3)):
        k = np.arange(1000)[:, None] * 1e-3
        q = np.sin(k + np.arange(n))
        rows = cdr.encode_joint_states([f'joint_{j + 1}' for j in range(n)], '', q, q, q)
        b = BalanceTorque(robot=robot, mechanism='parallelogram', position=[0.1] * n,
                          gravity_torque=[1.0] * n, compensation_torque=[0.5] * n,
                          residual_torque=[0.5] * n)
        out[robot] = (rows, bytes(serialize_message(b)))
    return out


def publisher(seconds: float, rate: float, out: str) -> int:
    import rclpy
    from rclpy.duration import Duration
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState

    from gravbal_analysis.live import cdr
    from gravbal_msgs.msg import BalanceTorque
    rclpy.init()
    node = rclpy.create_node('bench_rate_pub')
    qos = QoSProfile(depth=10000, reliability=ReliabilityPolicy.RELIABLE)
    js = {r: node.create_publisher(JointState, t, qos) for r, t in JS.items()}
    bt = node.create_publisher(BalanceTorque, BT, qos)
    msgs = _messages()
    pubs = list(js.values()) + [bt]
    deadline = time.monotonic() + 120
    while any(p.get_subscription_count() < 1 for p in pubs) and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(1.0)
    n = int(seconds * rate)
    counts = {t: 0 for t in list(JS.values()) + [BT]}
    t0 = time.monotonic()
    Path(out + '.started').write_text(str(time.time()))
    for k in range(n):
        due = t0 + k / rate
        wait = due - time.monotonic()
        if wait > 0:
            time.sleep(wait)
        stamp = struct.pack('<iI', 1000 + k // 1000, k % 1000 * 10 ** 6)
        for robot, p in js.items():
            rows, torque = msgs[robot]
            p.publish(cdr.ENCAPSULATION + stamp + rows[k % len(rows)])
            bt.publish(torque)
            counts[p.topic_name] += 1
            counts[BT] += 1
    wall = time.monotonic() - t0
    acked = all(p.wait_for_all_acked(Duration(seconds=60)) for p in pubs)
    Path(out).write_text(json.dumps({'published': counts, 'seconds': wall, 'acked': acked}))
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


def baseline_tree(ref: str, tmp: Path) -> Path:
    """The gravbal_analysis package of ``ref`` (git archive), for its recorder."""
    dest = tmp / f'baseline_{ref.replace("/", "_")}'
    dest.mkdir()
    archive = subprocess.run(['git', '-C', str(ROOT), 'archive', ref, 'src/gravbal_analysis'],
                             check=True, capture_output=True).stdout
    subprocess.run(['tar', '-x', '-C', str(dest)], input=archive, check=True)
    return dest / 'src' / 'gravbal_analysis'


def recorder_command(tree: Path | None) -> list:
    from gravbal_analysis.nodes.client import executable
    if tree is None:
        return executable('gravbal_analysis', 'recorder')
    code = (f'import sys; sys.path.insert(0, {str(tree)!r}); '
            'from gravbal_analysis.nodes.recorder_node import main; sys.exit(main())')
    return [sys.executable, '-c', code]


def run_one(label: str, tree, seconds: float, rate: float, tmp: Path, k: int) -> dict:
    from gravbal_analysis.bag.reader import bag_summary
    from gravbal_analysis.nodes.client import start_node, stop_process
    name = f'{label}_{k}'
    topics = list(JS.values()) + [BT]
    rec = start_node(recorder_command(tree), env=dict(os.environ), params={
        'output_dir': str(tmp), 'bag_name': name, 'topics': str(topics), 'services': '[]',
        'discover_gravbal': 'false', 'qos_depth': 10000},
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    out = tmp / f'pub_{name}.json'
    pub = subprocess.Popen([sys.executable, __file__, '--publisher', str(seconds), str(rate),
                            str(out)], env=dict(os.environ))
    started = Path(str(out) + '.started')
    while not started.exists() and pub.poll() is None:
        time.sleep(0.01)
    cpu0, t0 = cpu_seconds(rec.pid), time.monotonic()
    pub.wait(seconds + 300)
    cpu1, t1 = cpu_seconds(rec.pid), time.monotonic()
    rec.send_signal(signal.SIGTERM)
    try:
        rc = rec.wait(120)
    except subprocess.TimeoutExpired:
        rc = stop_process(rec)
    sent = json.loads(out.read_text())
    kept = {t: n for t, (_, n) in bag_summary(tmp / name).items()}
    total = sum(sent['published'].values())
    return {'recorder': label, 'exit_code': rc, 'acked': sent['acked'],
            'published': sent['published'], 'publish_s': sent['seconds'], 'kept': kept,
            'kept_ratio': {t: kept.get(t, 0) / n for t, n in sent['published'].items()},
            'kept_ratio_all': sum(kept.values()) / total,
            'cpu_s_per_s': (cpu1 - cpu0) / (t1 - t0),
            'cpu_us_per_message': (cpu1 - cpu0) / total * 1e6, 'window_s': t1 - t0}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--seconds', type=float, default=20.0)
    ap.add_argument('--rate', type=float, default=1000.0)
    ap.add_argument('--burners', type=int, default=0)
    ap.add_argument('--baseline', default='main', help='git ref of the baseline recorder')
    ap.add_argument('--repeat', type=int, default=1)
    ap.add_argument('--publisher', nargs=3, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.publisher:
        seconds, rate, out = args.publisher
        return publisher(float(seconds), float(rate), out)
    tmp = Path(tempfile.mkdtemp(prefix='bench_recorder_rate_'))
    base = baseline_tree(args.baseline, tmp)
    load0 = os.getloadavg()
    burners = [subprocess.Popen([sys.executable, '-c', 'while True: pass'])
               for _ in range(args.burners)]
    rows = []
    try:
        for k in range(args.repeat):
            for label, tree in ((args.baseline, base), ('this tree', None)):
                rows.append(run_one(label.replace(' ', '_'), tree, args.seconds, args.rate,
                                    tmp, k))
                print(json.dumps(rows[-1]), flush=True)
    finally:
        for b in burners:
            os.kill(b.pid, signal.SIGKILL)
            b.wait()
    load1 = os.getloadavg()
    print(f'\n{args.rate:g} Hz per robot (4 x rate messages/s), {args.seconds:g} s, '
          f'{args.burners} burners; load average {load0[0]:.2f} -> {load1[0]:.2f}')
    print(f'{"recorder":>12s} | {"kept PUMA":>9s} {"kept Delta":>10s} {"kept BT":>8s} | '
          f'{"CPU us/msg":>10s} {"CPU s/s":>8s} | rc')
    for r in rows:
        kr = r['kept_ratio']
        print(f'{r["recorder"]:>12s} | {kr[JS["puma560"]]:9.3f} {kr[JS["delta"]]:10.3f} '
              f'{kr[BT]:8.3f} | {r["cpu_us_per_message"]:10.1f} {r["cpu_s_per_s"]:8.3f} | '
              f'{r["exit_code"]}')
    return 0


if __name__ == '__main__':
    sys.exit(main())

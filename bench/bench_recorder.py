"""Benchmark: recorder throughput against raw message size (issue 5).

For each size, a publisher process sends std_msgs/UInt8MultiArray messages of that many data
bytes as fast as it can for a few seconds (reliable, keep-last 1000), and in the same run:

* baseline, a raw subscriber process that only counts what arrives (no writing): what rclpy can
  take off the wire at that size;
* the recorder node (raw subscription, zstd chunks, the bag closed on SIGTERM): messages and MB
  per second of what it recorded (first to last log time), and how many it missed;
* the bag writer alone in this process (``BagWriter.write`` of the same bytes, no ROS): the
  ceiling of the writing itself.

Throughput is what the receiver got per second; the publisher's rate is shown for reference.

    source scripts/env.sh
    python bench/bench_recorder.py [--seconds 5] [--sizes 64 1024 16384 262144]
"""
from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault('ROS_DOMAIN_ID', str(200 + os.getpid() % 30))
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'

TOPIC = '/bench/blob'
TYPE = 'std_msgs/msg/UInt8MultiArray'


def _qos():
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    return QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)


def publisher(size: int, seconds: float, out: str) -> int:
    import rclpy
    from std_msgs.msg import UInt8MultiArray
    rclpy.init()
    node = rclpy.create_node('bench_pub')
    pub = node.create_publisher(UInt8MultiArray, TOPIC, _qos())
    msg = UInt8MultiArray()
    msg.data = bytes(size)
    deadline = time.monotonic() + 60
    while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(0.5)
    n, t0 = 0, time.monotonic()
    while time.monotonic() - t0 < seconds:
        pub.publish(msg)
        n += 1
    wall = time.monotonic() - t0
    from rclpy.duration import Duration
    pub.wait_for_all_acked(Duration(seconds=5))
    Path(out).write_text(json.dumps({'published': n, 'seconds': wall}))
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


def counter(out: str) -> int:
    from rclpy.node import Node
    from std_msgs.msg import UInt8MultiArray

    from gravbal_analysis.nodes.runtime import run_node

    class Counter(Node):
        def __init__(self):
            super().__init__('bench_count')
            self.n, self.bytes, self.first, self.last = 0, 0, None, None
            self.create_subscription(UInt8MultiArray, TOPIC, self.cb, _qos(), raw=True)

        def cb(self, data):
            now = time.monotonic()
            self.first = self.first or now
            self.last = now
            self.n += 1
            self.bytes += len(data)

        def destroy_node(self):
            Path(out).write_text(json.dumps({'received': self.n, 'bytes': self.bytes,
                                             'seconds': (self.last or 0) - (self.first or 0)}))
            return super().destroy_node()
    return run_node(Counter)


def writer_alone(size: int, n: int, tmp: Path):
    from gravbal_analysis.bag.writer import BagWriter
    from rclpy.serialization import serialize_message
    from std_msgs.msg import UInt8MultiArray
    m = UInt8MultiArray()
    m.data = bytes(size)
    data = bytes(serialize_message(m))
    w = BagWriter(tmp / f'alone_{size}')
    w.add_topic(TOPIC, TYPE, [])
    t0 = time.perf_counter()
    for k in range(n):
        w.write(TOPIC, data, 1_800_000_000_000_000_000 + k * 1000)
    w.close()
    dt = time.perf_counter() - t0
    return {'messages_per_s': n / dt, 'MB_per_s': n * len(data) / dt / 1e6, 'cdr_bytes': len(data)}


def run_phase(kind, size, seconds, tmp, env):
    from gravbal_analysis.bag.reader import bag_summary, read_bag
    from gravbal_analysis.nodes.client import executable, start_node, stop_process
    here = [sys.executable, __file__]
    if kind == 'count':
        sub = subprocess.Popen(here + ['--counter', str(tmp / f'count_{size}.json')], env=env)
    else:
        sub = start_node(executable('gravbal_analysis', 'recorder'), env=env, params={
            'output_dir': str(tmp), 'bag_name': f'rec_{size}', 'topics': f"['{TOPIC}']",
            'services': '[]', 'discover_gravbal': 'false'})
    pub_out = tmp / f'pub_{kind}_{size}.json'
    pub = subprocess.Popen(here + ['--publisher', str(size), str(seconds), str(pub_out)], env=env)
    pub.wait(seconds + 120)
    time.sleep(1.0)
    sub.send_signal(signal.SIGTERM)
    sub.wait(60)
    sent = json.loads(pub_out.read_text())
    if kind == 'count':
        got = json.loads((tmp / f'count_{size}.json').read_text())
        n, nbytes, dt = got['received'], got['bytes'], got['seconds']
    else:
        bag = tmp / f'rec_{size}'
        times, nbytes = [], 0
        for m in read_bag(bag):
            times.append(m.log_time)
            nbytes += len(m.data)
        n = bag_summary(bag)[TOPIC][1]
        dt = (max(times) - min(times)) * 1e-9 if times else 0.0
        stop_process(sub)
    return {'published': sent['published'], 'publish_per_s': sent['published'] / sent['seconds'],
            'received': n, 'missed': sent['published'] - n,
            'messages_per_s': n / dt if dt > 0 else float('nan'),
            'MB_per_s': nbytes / dt / 1e6 if dt > 0 else float('nan')}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--seconds', type=float, default=5.0)
    ap.add_argument('--sizes', type=int, nargs='+', default=[64, 1024, 16384, 262144])
    ap.add_argument('--publisher', nargs=3, help=argparse.SUPPRESS)
    ap.add_argument('--counter', help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.publisher:
        size, seconds, out = args.publisher
        return publisher(int(size), float(seconds), out)
    if args.counter:
        return counter(args.counter)
    tmp = Path(tempfile.mkdtemp(prefix='bench_recorder_'))
    env = dict(os.environ)
    rows = []
    for size in args.sizes:
        base = run_phase('count', size, args.seconds, tmp, env)
        rec = run_phase('record', size, args.seconds, tmp, env)
        alone = writer_alone(size, max(200, min(20000, int(2e8 // max(size, 1)))), tmp)
        rows.append({'size': size, 'cdr_bytes': alone['cdr_bytes'], 'baseline_counter': base,
                     'recorder': rec, 'writer_alone': alone})
    print(json.dumps({'rows': rows, 'loadavg': os.getloadavg()}, indent=2))
    print(f'\n{"data B":>8s} {"CDR B":>8s} | {"pub msg/s":>9s} | {"count msg/s":>11s} '
          f'{"MB/s":>7s} | {"rec msg/s":>9s} {"MB/s":>7s} {"missed":>7s} | '
          f'{"writer msg/s":>12s} {"MB/s":>7s}')
    for r in rows:
        b, c, w = r['baseline_counter'], r['recorder'], r['writer_alone']
        print(f'{r["size"]:8d} {r["cdr_bytes"]:8d} | {c["publish_per_s"]:9.0f} | '
              f'{b["messages_per_s"]:11.0f} {b["MB_per_s"]:7.1f} | {c["messages_per_s"]:9.0f} '
              f'{c["MB_per_s"]:7.1f} {c["missed"]:7d} | {w["messages_per_s"]:12.0f} '
              f'{w["MB_per_s"]:7.1f}')
    return 0


if __name__ == '__main__':
    sys.exit(main())

"""Benchmark: reading a 10^6-message bag, gravbal's readers against mcap's and rosbags' (issue 26).

Makes a bag with the recorder's own writer (``bag.BagWriter``, the recorder's defaults: zstd,
1 MiB chunks, a chunk completed every second) holding what ``gravbal up`` records with both
simulators at 1 kHz: /puma560/joint_states and /delta/joint_states at 1 kHz each and
/balance_torque at 2 kHz (4,000 messages/s; JointState CDR of 6 and 3 joints, BalanceTorque
CDR of the robot's size), written in the recorder's takes (every 5 ms, each take sorted by
reception time). Then a killed copy: the file cut in the middle of a chunk half-way through,
no summary, metadata.yaml removed (as after a SIGKILL before the first flush wrote it).

Timed in one run, each the best of ``--repeat``:

* baselines: ``mcap``'s raw iteration of the closed file (``make_reader(...).iter_messages(
  log_time_order=False)``, indexed, and ``NonSeekingReader(..., validate_crcs=True)
  .iter_messages(log_time_order=False)``, the data section with every chunk CRC; file order:
  mcap's fastest) and of the killed file (NonSeekingReader until the cut), and rosbags'
  ``AnyReader.messages()`` of the closed bag (rosbags cannot open the killed one);
* ``gravbal bag info`` of the closed and the killed bag, as a command (a new process: imports
  included) and in this process (``inspect_bag`` + the printed summary);
* the player's read path (``nodes.player_node.load_messages``: what the player does before it
  publishes: inspect, read, order by log time, schedule at rate 0) of the closed and the killed
  bag; DDS publication of 10^6 messages into a subscriber is not included (rclpy's per-message
  cost, not the bag's);
* ``reindex`` of the killed copy (scan, write in log-time order, read back and compare).

Wall and CPU time (this process's and its children's: the machine is shared, CPU time is the
steadier of the two). Ratios: mcap's raw iteration time of the same file / the walk's time
(>= 0.5: at most twice as slow as mcap), in wall and in CPU time; the walk over the closed file
is compared with the faster of mcap's two iterations of it.

    source scripts/env.sh && python bench/bench_bag_read.py [--messages 1000000] [--repeat 2]
"""
from __future__ import annotations

import argparse
import contextlib
import datetime as dt
import io
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

RATE = 1000.0
JS = {'puma560': ('/puma560/joint_states', 6), 'delta': ('/delta/joint_states', 3)}
BT = '/balance_torque'
T0 = 1_800_000_000 * 10 ** 9


def _payloads():
    """A cycle of 1000 JointState CDRs per robot and one BalanceTorque CDR per robot
    (bench_recorder_rate's messages: the suite's load), and the recorder's QoS."""
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    from gravbal_analysis.bag.schema import qos_dict
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from bench_recorder_rate import _messages
    qos = [qos_dict(QoSProfile(depth=10000, reliability=ReliabilityPolicy.RELIABLE))]
    return _messages(), qos


def make_bag(path: Path, messages: int) -> None:
    """The recorder's writer, its takes and flushes (module doc)."""
    import struct

    from gravbal_analysis.bag.writer import BagWriter
    from gravbal_analysis.live import cdr
    payloads, qos = _payloads()
    w = BagWriter(path, custom_data={'recorded_by': 'bench_bag_read'})
    for robot, (topic, _) in JS.items():
        w.add_topic(topic, 'sensor_msgs/msg/JointState', qos)
    w.add_topic(BT, 'gravbal_msgs/msg/BalanceTorque', qos)
    steps = messages // 4
    take, batch = 5, []                 # a take every 5 ms, a flush every 1 s
    seq = {t: 0 for t in [t for t, _ in JS.values()] + [BT]}
    for k in range(steps):
        t = T0 + k * 1_000_000
        stamp = struct.pack('<iI', 1000 + k // 1000, k % 1000 * 10 ** 6)
        for i, (robot, (topic, _)) in enumerate(JS.items()):
            rows, torque = payloads[robot]
            seq[topic] += 1
            seq[BT] += 1
            batch.append((topic, cdr.ENCAPSULATION + stamp + rows[k % len(rows)],
                          t + 20_000 + i * 1000, t, seq[topic]))
            batch.append((BT, torque, t + 300_000 + i * 1000, t + 250_000, seq[BT]))
        if (k + 1) % take == 0 or k == steps - 1:
            batch.sort(key=lambda m: m[2])
            w.write_batch(batch)
            batch = []
        if (k + 1) % 1000 == 0:
            w.flush()
    w.close()


def kill_copy(src: Path, dst: Path) -> int:
    """A copy cut in the middle of the chunk at half of the file (no summary); returns the
    number of messages of the intact chunks before the cut (from mcap's chunk index)."""
    from mcap.reader import make_reader
    shutil.copytree(src, dst)
    (fp,) = dst.glob('*.mcap')
    with open(fp, 'rb') as f:
        summary = make_reader(f).get_summary()
    chunks = summary.chunk_indexes
    ci = chunks[len(chunks) // 2]
    with open(fp, 'r+b') as f:
        f.truncate(ci.chunk_start_offset + ci.chunk_length // 2)
    (dst / 'metadata.yaml').unlink()
    with open(src / fp.name.replace(dst.name, src.name), 'rb') as f:
        reader = make_reader(f)
        return sum(1 for _, _, m in reader.iter_messages()
                   if any(c.message_start_time <= m.log_time <= c.message_end_time
                          for c in chunks[:len(chunks) // 2]))


def _cpu() -> float:
    """CPU seconds of this process and of its waited-for children."""
    me, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(
        resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


def best(fn, repeat: int):
    """((best wall time, best CPU time), result) over repeat calls."""
    walls, cpus, out = [], [], None
    for _ in range(repeat):
        c0, t0 = _cpu(), time.perf_counter()
        out = fn()
        walls.append(time.perf_counter() - t0)
        cpus.append(_cpu() - c0)
    return (min(walls), min(cpus)), out


def mcap_indexed(fp: Path) -> int:
    from mcap.reader import make_reader
    with open(fp, 'rb') as f:
        return sum(1 for _ in make_reader(f).iter_messages(log_time_order=False))


def mcap_stream(fp: Path) -> int:
    from mcap.exceptions import McapError
    from mcap.reader import NonSeekingReader
    n = 0
    with open(fp, 'rb') as f:
        try:
            for _ in NonSeekingReader(f, validate_crcs=True).iter_messages(
                    log_time_order=False):
                n += 1
        except (McapError, EOFError, ValueError, AssertionError):
            pass                      # the cut: what came before it is counted
    return n


def rosbags_read(bag: Path) -> int:
    from rosbags.highlevel import AnyReader
    with AnyReader([bag]) as r:
        return sum(1 for _ in r.messages())


def info_inproc(bag: Path, verify: bool = False) -> int:
    from gravbal_analysis.cli.summary import print_recorded
    with contextlib.redirect_stdout(io.StringIO()):
        return print_recorded(bag, verify=verify).messages


def info_command(bag: Path) -> str:
    from gravbal_analysis.nodes.client import executable
    res = subprocess.run(executable('gravbal_analysis', 'gravbal') + ['bag', 'info', str(bag)],
                         capture_output=True, text=True, env=dict(os.environ), check=True)
    return res.stdout


def player_read(bag: Path) -> int:
    from gravbal_analysis.nodes.player_node import load_messages
    _, messages, schedule = load_messages(str(bag), [], 0.0)
    assert len(schedule) == len(messages)
    return len(messages)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--messages', type=int, default=1_000_000)
    ap.add_argument('--repeat', type=int, default=2)
    ap.add_argument('--keep', action='store_true', help='keep the bags (their path is printed)')
    args = ap.parse_args(argv)
    tmp = Path(tempfile.mkdtemp(prefix='bench_bag_read_'))
    try:
        closed, killed = tmp / 'closed', tmp / 'killed'
        t0 = time.perf_counter()
        make_bag(closed, args.messages)
        t_make = time.perf_counter() - t0
        (fc,) = closed.glob('*.mcap')
        intact = kill_copy(closed, killed)
        (fk,) = killed.glob('*.mcap')
        print(f'bag: {args.messages} messages, {fc.stat().st_size / 1e6:.1f} MB, written in '
              f'{t_make:.1f} s; killed copy {fk.stat().st_size / 1e6:.1f} MB, {intact} messages '
              f'in its intact chunks', flush=True)
        rows = {}

        def run(name, fn, n_expected, base=None):
            t, n = best(fn, args.repeat)
            assert n == n_expected, (name, n, n_expected)
            rows[name] = (t, n, base)
            print(f'{name:<44s} {t[0]:8.3f} s wall {t[1]:8.3f} s CPU  {n:8d} messages',
                  flush=True)

        n = args.messages
        run('mcap make_reader.iter_messages (closed)', lambda: mcap_indexed(fc), n)
        run('mcap NonSeekingReader, CRCs (closed)', lambda: mcap_stream(fc), n)
        run('mcap NonSeekingReader, CRCs (killed)', lambda: mcap_stream(fk), intact)
        run('rosbags AnyReader.messages (closed)', lambda: rosbags_read(closed), n)
        base_closed = min(rows['mcap make_reader.iter_messages (closed)'][0],
                          rows['mcap NonSeekingReader, CRCs (closed)'][0])    # (wall, CPU)
        base_killed = rows['mcap NonSeekingReader, CRCs (killed)'][0]
        run('gravbal bag info, closed (in process)', lambda: info_inproc(closed), n)
        run('gravbal bag info --verify, closed (in proc.)', lambda: info_inproc(closed, True), n,
            base_closed)
        run('gravbal bag info, killed (in process)', lambda: info_inproc(killed), intact,
            base_killed)
        t, out = best(lambda: info_command(closed), args.repeat)
        assert 'NOT CLOSED' not in out and str(n // 2) in out, out
        rows['gravbal bag info, closed (command)'] = (t, n, None)
        print(f'{"gravbal bag info, closed (command)":<44s} {t[0]:8.3f} s wall {t[1]:8.3f} s '
              'CPU', flush=True)
        t, out = best(lambda: info_command(killed), args.repeat)
        assert 'NOT CLOSED' in out, out
        rows['gravbal bag info, killed (command)'] = (t, intact, None)
        print(f'{"gravbal bag info, killed (command)":<44s} {t[0]:8.3f} s wall {t[1]:8.3f} s '
              'CPU', flush=True)
        run('player read path, closed (rate 0)', lambda: player_read(closed), n, base_closed)
        run('player read path, killed (rate 0)', lambda: player_read(killed), intact,
            base_killed)

        def reindex_copy():
            from gravbal_analysis.bag.reindex import reindex
            work = tmp / 'reindexed'
            if work.exists():
                shutil.rmtree(work)
            shutil.copytree(killed, work)
            c0, t0 = _cpu(), time.perf_counter()
            (r,) = reindex(work).values()
            t = (time.perf_counter() - t0, _cpu() - c0)
            assert r.state == 'repaired', r.line()
            return t, r.after
        ts = [reindex_copy() for _ in range(args.repeat)]
        t = (min(x[0] for x, _ in ts), min(x[1] for x, _ in ts))
        assert ts[0][1] == intact
        rows['reindex, killed'] = (t, intact, base_killed)
        print(f'{"reindex, killed":<44s} {t[0]:8.3f} s wall {t[1]:8.3f} s CPU  {intact:8d} '
              'messages', flush=True)
        cpu = next((ln.split(':', 1)[1].strip() for ln in
                    Path('/proc/cpuinfo').read_text().splitlines()
                    if ln.startswith('model name')), '?')
        print(f'\n{dt.datetime.now(dt.timezone.utc):%Y-%m-%d %H:%M} UTC, nproc {os.cpu_count()}, '
              f'{cpu}, load average {os.getloadavg()[0]:.2f}; best of {args.repeat}')
        print('| what | messages | wall (s) | CPU (s) | messages per CPU s | mcap raw iteration '
              '/ this, wall | same, CPU |')
        print('|---|---:|---:|---:|---:|---:|---:|')
        for name, ((wall, cpu), n_, base) in rows.items():
            rw = f'{base[0] / wall:.2f}' if base else ''
            rc = f'{base[1] / cpu:.2f}' if base else ''
            print(f'| {name} | {n_:,} | {wall:.3f} | {cpu:.3f} | {n_ / cpu:,.0f} | {rw} | '
                  f'{rc} |')
        if args.keep:
            print(f'bags kept in {tmp}')
    finally:
        if not args.keep:
            shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())

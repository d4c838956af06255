"""A recorder SIGKILLed at 1 kHz: its bag is finalised by ``gravbal bag reindex`` (issue 26).

``gravbal up`` runs the whole suite (both simulators at 1 kHz, both balancers, the analyser,
the recorder) beside one CPU-burning process per core (test_live_load's ``burners``). Once the
recorder's metadata.yaml (rewritten at every completed chunk) lists a few seconds of messages,
the recorder gets SIGKILL; ``gravbal up`` notices and stops the rest. The recorder takes one
subscription after the other, so its takes overlap in reception time: before issue 26 its file
stepped back in log time inside chunks (the file reindex refused). Its writer now orders each
chunk by log time, so the killed file can step back only from one chunk to the next (the test
prints how often it did); reindex of a file that steps back inside and between chunks, with
ties, is test_bag.py's ``test_killed_file_whose_log_times_step_back_...``.

What must survive is every message of every intact chunk: the salvage scan of the killed file,
taken before reindex, as a multiset of (topic, log time, CRC-32 of the data); the number of
intact chunks is checked against a walk of the file's chunk records done here (their CRCs with
zlib, independent of the salvage reader). After ``gravbal bag reindex`` the same multiset is
read back by three readers that need the index: ``mcap``'s indexed reader (summary and chunk
CRCs validated), rosbags' AnyReader, and Foxglove's parsers (foxglove/decode_bag.mjs --keys:
@mcap/core's McapIndexedReader; every message decoded). The repaired file is in log-time order
and metadata.yaml lists the counts per topic.
"""
import collections
import json
import os
import re
import signal
import struct
import subprocess
import threading
import zlib

import yaml
import zstandard
from mcap.reader import NonSeekingReader, make_reader
from rosbags.highlevel import AnyReader

from gravbal_analysis.bag.reader import bag_summary
from gravbal_analysis.bag.salvage import scan_file
from gravbal_analysis.nodes.client import executable, reaped
from test_bag_faults import children
from test_bag_readers import DECODE, ROOT
from test_live_load import MECHANISM, TRAJECTORY, burners  # noqa: F401 - the fixture
from waiting import wait_for, wait_process

RATE = 1000.0
RECORD = 4 * 1000 * 3        # messages listed in metadata.yaml before the SIGKILL (~3 s)


def start_gravbal_up(args):
    """``gravbal up ARGS`` with its output collected by a thread: (process, lines)."""
    proc = subprocess.Popen(executable('gravbal_analysis', 'gravbal') + ['up'] + list(args),
                            env=dict(os.environ), stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    lines = []

    def read():
        for line in proc.stdout:
            lines.append(line)
    threading.Thread(target=read, daemon=True).start()
    return proc, lines


def listed(bag):
    """Messages metadata.yaml lists (0 before it exists or while it is being replaced)."""
    try:
        return sum(n for _, n in bag_summary(bag).values())
    except Exception:  # noqa: BLE001 - not written yet
        return 0


def intact_chunks(fp):
    """Chunk records of the file whose CRC holds, walked here from the front with zlib and
    zstandard (the recorder's chunks are zstd): (count, messages in them by their records)."""
    data = fp.read_bytes()
    pos, chunks, messages = 8, 0, 0
    while pos + 9 <= len(data):
        op, length = struct.unpack_from('<BQ', data, pos)
        end = pos + 9 + length
        if end > len(data):
            break                                   # the cut
        if op == 0x06:
            body = data[pos + 9:end]
            _, _, usize, crc, clen = struct.unpack_from('<QQQII', body, 0)
            comp = body[32:32 + clen].decode()
            (rlen,) = struct.unpack_from('<Q', body, 32 + clen)
            raw = body[40 + clen:40 + clen + rlen]
            records = raw if comp == '' else zstandard.ZstdDecompressor().decompress(
                raw, max_output_size=usize)
            assert zlib.crc32(records) == crc
            chunks += 1
            p = 0
            while p < len(records):
                rop, rlen = struct.unpack_from('<BQ', records, p)
                messages += rop == 0x05
                p += 9 + rlen
        pos = end
    return chunks, messages


def keys_of(triples):
    return collections.Counter(triples)


def test_reindex_finalises_the_bag_of_a_recorder_killed_at_1khz(tmp_path, burners):  # noqa: F811
    suite = {'/analyser': {'ros__parameters': {'robots': ['puma560', 'delta']}},
             '/recorder': {'ros__parameters': {'flush_interval': 0.5}}}
    for r, mech in MECHANISM.items():
        traj, level = TRAJECTORY[r]
        suite[f'/{r}/sim'] = {'ros__parameters': {
            'robot': r, 'trajectory': traj, 'speed_level': level, 'rate': RATE}}
        suite[f'/{r}/balancer'] = {'ros__parameters': {'robot': r, 'mechanism': mech}}
    params = tmp_path / 'suite.yaml'
    params.write_text(yaml.safe_dump(suite))
    out_dir = tmp_path / 'out'
    proc, lines = start_gravbal_up(['--params', str(params), '--output-dir', str(out_dir)])
    with reaped(proc):
        wait_for(lambda: any(x.startswith('running:') for x in lines) or proc.poll() is not None,
                 lambda: len(lines), what='gravbal up: running:')
        assert proc.poll() is None, ''.join(lines)
        (bag,) = out_dir.glob('gravbal_*')
        wait_for(lambda: listed(bag) >= RECORD, lambda: listed(bag),
                 what=f'the recorder: {RECORD} messages in completed chunks')
        (rec,) = [p for p, c in children(proc.pid).items() if '__node:=recorder' in c]
        os.kill(rec, signal.SIGKILL)
        rc = wait_process(proc, lambda: len(lines), what='gravbal up after the SIGKILL')
    out = ''.join(lines)
    assert rc == 1 and 'nodes exited early' in out, out
    assert 'NOT CLOSED' in out, out
    (fp,) = bag.glob('*.mcap')

    # before: every message of every intact chunk, as the salvage reader finds them
    scan = scan_file(fp)
    assert not scan.footer_ok and not scan.damaged          # killed: cut off, nothing damaged
    chunks, in_chunks = intact_chunks(fp)
    assert scan.chunks == chunks >= 3 and len(scan.messages) == in_chunks
    topic = {c: ch.topic for c, ch in scan.channels.items()}
    before = keys_of((topic[m.channel_id], m.log_time, zlib.crc32(m.data))
                     for m in scan.messages)
    per_topic = collections.Counter(t for t, _, _ in before.elements())
    assert set(per_topic) >= {'/puma560/joint_states', '/delta/joint_states',
                              '/balance_torque'}, per_topic
    times = [m.log_time for m in scan.messages]
    back_steps = sum(1 for a, b in zip(times, times[1:]) if b < a)
    print(f'killed file: {len(times)} messages in {chunks} intact chunks, log time steps back '
          f'{back_steps} times; per topic {dict(per_topic)}')

    res = subprocess.run(executable('gravbal_analysis', 'gravbal') + ['bag', 'reindex', str(bag)],
                         env=dict(os.environ), capture_output=True, text=True)
    assert res.returncode == 0, res.stdout + res.stderr
    n = len(times)
    assert f'repaired: {n} messages recovered ({n} readable before)' in res.stdout, res.stdout
    assert 'NOT CLOSED' not in res.stdout
    for t, k in per_topic.items():
        assert re.search(rf'{re.escape(t)}\s+{k}\s', res.stdout), res.stdout
    assert not list(bag.glob('*.tmp')) and not list(bag.glob('*.damaged'))

    # mcap: the indexed reader (summary, chunk indexes, CRCs) and the file in log-time order
    with open(fp, 'rb') as f:
        reader = make_reader(f, validate_crcs=True)
        summary = reader.get_summary()
        assert summary.statistics.message_count == n
        got = keys_of((ch.topic, m.log_time, zlib.crc32(m.data))
                      for _, ch, m in reader.iter_messages())
    assert got == before
    with open(fp, 'rb') as f:
        order = [m.log_time for _, _, m in NonSeekingReader(f, validate_crcs=True)
                 .iter_messages(log_time_order=False)]
    assert order == sorted(times)
    # rosbags
    with AnyReader([bag]) as r:
        got = keys_of((c.topic, t, zlib.crc32(raw)) for c, t, raw in r.messages())
    assert got == before
    # Foxglove's indexed reader and parsers: every message decoded
    fox = subprocess.run(['node', str(DECODE), '--keys', '--every', '100000', str(fp)],
                         cwd=ROOT, capture_output=True, text=True)
    assert fox.returncode == 0, fox.stderr
    (f0,) = json.loads(fox.stdout)['files']
    assert f0['indexed'], f0['indexed_error']
    for t, v in f0['topics'].items():
        assert v['error'] is None and v['decoded'] == v['messages'], (t, v['error'])
    got = keys_of((t, int(lt), crc) for t, v in f0['topics'].items() for lt, crc in v['keys'])
    assert got == before
    # metadata.yaml says what the file holds
    assert {t: k for t, (_, k) in bag_summary(bag).items() if k} == dict(per_topic)

"""Damaged, cut, unclosed and unreadable bags through the real commands (issue 9's bag faults).

A real bag is recorded by the recorder node from the PUMA simulator (small chunks, so it has
many). Copies of it get one byte damaged in the header, in a chunk and in the summary, or are
cut short. How many messages must survive is derived from the undamaged file with the mcap
library's own index (which chunk holds which messages). For each copy: ``gravbal bag info``
says it is not closed and what it holds, the player plays every surviving message into a
subscriber of this process, and ``gravbal bag reindex`` repairs it to a closed file with the
same messages, saying what it recovered. Then: files the player refuses with a reason, a
bag_name that would leave output_dir, and a full disk (a small tmpfs; skipped with the reason
when it cannot be mounted).
"""
import os
import re
import select
import shutil
import signal
import struct
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from gravbal_analysis.bag.reader import bag_summary, read_bag
from gravbal_analysis.nodes.client import executable, reaped, start_node, start_up
from test_bag_readers import foxglove_decode
from waiting import (STALL_S, STARTUP_S, Stalled, communicate, cpu_ticks, run, spinner, stop,
                     stop_all, wait_count, wait_for, wait_process)
from waiting import wait_subscribers as _wait_subscribers

JS = '/puma560/joint_states'
QUEUE = 20000


def gravbal(*args):
    return run(executable('gravbal_analysis', 'gravbal') + list(args), env=dict(os.environ))


def wait_subscribers(node, topic, n):
    _wait_subscribers(node, {topic: n})


@pytest.fixture(scope='module')
def procs():
    """Node processes of this module, all stopped at its end (the session's ``processes``
    would leave the simulator running into the next modules)."""
    started = []

    def start(package, name, params=None, ns=None):
        proc = start_node(executable(package, name), env=dict(os.environ), params=params,
                          ns=ns)
        started.append(proc)
        return proc
    yield start
    stop_all(started)


def record(procs, out, name, **params):
    """A recorder of the PUMA stream."""
    rec = procs('gravbal_analysis', 'recorder', params={
        'output_dir': str(out), 'bag_name': name, 'topics': f"['{JS}']", 'services': '[]',
        'discover_gravbal': 'false', 'qos_depth': QUEUE, **params})
    return rec


@pytest.fixture(scope='module')
def sim(procs, caller):
    proc = procs('gravbal_sim', 'sim', ns='/puma560', params={
        'robot': 'puma560', 'rate': 500.0, 'autostart': 'false', 'qos_depth': QUEUE})
    assert caller.wait(Trigger, '/puma560/sim/start')
    return proc


def run_stream(caller, seconds):
    assert caller.call(Trigger, '/puma560/sim/start').success
    time.sleep(seconds)
    caller.call(Trigger, '/puma560/sim/stop')


@pytest.fixture(scope='module')
def real_bag(procs, caller, ros_node, sim, tmp_path_factory):
    out = tmp_path_factory.mktemp('real')
    rec = record(procs, out, 'real', chunk_size=8000)
    wait_subscribers(ros_node, JS, 1)
    run_stream(caller, 3.0)
    time.sleep(1.0)
    assert stop(rec) == 0
    (fp,) = (out / 'real').glob('*.mcap')
    with open(fp, 'rb') as f:
        reader = make_reader(f, validate_crcs=True)
        summary = reader.get_summary()
        seqs = [(m.log_time, m.sequence) for _, _, m in reader.iter_messages()]
    chunks = [(ci.chunk_start_offset, ci.chunk_length,
               [s for t, s in seqs if ci.message_start_time <= t <= ci.message_end_time])
              for ci in summary.chunk_indexes]
    assert len(chunks) >= 6 and sum(len(c[2]) for c in chunks) == len(seqs) > 500
    return out / 'real', chunks, [s for _, s in seqs]


def damage(bag, chunks, kind):
    """Damage one copy of the bag; returns the sequence numbers that must survive."""
    (fp,) = bag.glob('*.mcap')
    data = bytearray(fp.read_bytes())
    every = [s for c in chunks for s in c[2]]
    if kind == 'header':
        data[12] ^= 0xFF                      # a byte of the Header record's length
        want = every
    elif kind == 'chunk':
        start, length, lost = chunks[len(chunks) // 2]
        data[start + length // 2] ^= 0xFF
        want = [s for s in every if s not in set(lost)]
    elif kind == 'summary':
        footer = len(data) - 8 - 29
        summary_start = struct.unpack_from('<Q', data, footer + 9)[0]
        data[(summary_start + footer) // 2] ^= 0xFF
        want = every
    else:                                     # cut in the middle of the fourth chunk
        start, length, _ = chunks[3]
        data = data[:start + length // 2]
        want = [s for c in chunks[:3] for s in c[2]]
    fp.write_bytes(bytes(data))
    return want


def play(ros_node, bag, expect=None):
    """Play a bag at rate 0 into this process; returns (exit code, sequence of stamps).

    Waits for the player's exit while its output or what this process received moves, then
    for ``expect`` messages (the last ones may still be in flight) while their count moves."""
    got = []
    qos = QoSProfile(depth=QUEUE, reliability=ReliabilityPolicy.RELIABLE)
    sub = ros_node.create_subscription(JointState, JS, got.append, qos)
    try:
        player = start_node(executable('gravbal_analysis', 'player'), env=dict(os.environ),
                            params={'bag': str(bag), 'rate': 0.0, 'wait_for_subscribers': 1,
                                    'qos_depth': QUEUE},
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        lines = []
        spin = spinner(ros_node)

        def step():
            spin()
            if select.select([player.stdout], [], [], 0)[0]:
                line = player.stdout.readline()
                if line:
                    lines.append(line)
        wait_for(lambda: player.poll() is not None,
                 lambda: (len(got), len(lines), cpu_ticks(player.pid)), spin=step,
                 what=f'the player of {bag}')
        if expect is not None:
            try:
                wait_count(lambda: len(got), expect, spin=spin, startup_s=STALL_S,
                           what='the played messages')
            except Stalled:
                pass                     # fewer arrived: the caller's count assertion says so
        rc = stop(player)
        out = ''.join(lines) + player.stdout.read()
    finally:
        ros_node.destroy_subscription(sub)
    return rc, got, out


def children(pid):
    """Processes whose parent is pid (from /proc), with their command lines."""
    out = {}
    for d in Path('/proc').iterdir():
        if d.name.isdigit():
            try:
                ppid = int((d / 'stat').read_text().rsplit(')', 1)[1].split()[1])
                if ppid == pid:
                    out[int(d.name)] = (d / 'cmdline').read_bytes().replace(b'\0', b' ').decode()
            except (OSError, ValueError, IndexError):
                pass
    return out


def recorded(out) -> int:
    """States in the completed chunks of the bag being recorded under ``out``, as its
    metadata.yaml lists them at the last flush (0 before the first; cheap, unlike reading the
    growing file at every poll)."""
    try:
        return sum(bag_summary(bag).get(JS, ('', 0))[1] for bag in out.glob('gravbal_*'))
    except Exception:  # noqa: BLE001 - not written yet (or being rewritten)
        return 0


def test_up_summary_after_the_recorder_was_killed(tmp_path):
    """gravbal up notices the recorder's death, stops, and its summary says the bag was not
    closed, what the files hold and that reindex finishes it. (First in the module: it brings
    up a PUMA simulator of its own, before the module's.)"""
    params = tmp_path / 'suite.yaml'
    params.write_text(yaml.safe_dump({
        '/puma560/sim': {'ros__parameters': {'robot': 'puma560', 'rate': 200.0}},
        '/puma560/balancer': {'ros__parameters': {'robot': 'puma560'}},
        '/recorder': {'ros__parameters': {'flush_interval': 0.3}}}))
    proc, lines = start_up(['--params', str(params),
                            '--output-dir', str(tmp_path / 'out')],
                           timeout=STARTUP_S)
    with reaped(proc):
        time.sleep(2.0)
        # and until the recorder has completed a chunk (late under load)
        wait_for(lambda: recorded(tmp_path / 'out') > 0, lambda: recorded(tmp_path / 'out'),
                 poll_s=0.3, what='the first completed chunk')
        (rec,) = [p for p, c in children(proc.pid).items() if '__node:=recorder' in c]
        os.kill(rec, signal.SIGKILL)
        rest, _ = communicate(proc)
    out = ''.join(lines) + rest
    assert proc.returncode == 1, out                     # a node died: not a clean run
    assert 'nodes exited early' in out
    (bag,) = (tmp_path / 'out').glob('gravbal_*')
    readable = sum(1 for m in read_bag(bag) if m.topic == JS)
    assert readable > 0
    assert 'NOT CLOSED' in out and f'gravbal bag reindex {bag}' in out, out
    assert re.search(rf'{JS}\s+{readable}\s', out), out


@pytest.mark.parametrize('kind', ['header', 'chunk', 'summary', 'cut'])
def test_damaged_bag_plays_and_reindexes_without_losing_a_message(
        kind, real_bag, tmp_path, ros_node):
    src, chunks, _ = real_bag
    bag = tmp_path / 'bag'
    shutil.copytree(src, bag)
    want = damage(bag, chunks, kind)
    assert [m.sequence for m in read_bag(bag)] == want         # readable before
    # a closed file's info reads its summary and record layout, nothing decompressed: it sees
    # every damage but a byte inside a chunk's compressed records, which --verify's chunk CRCs
    # find (the player and reindex check every CRC)
    info = gravbal('bag', 'info', str(bag))
    assert info.returncode == 0, info.stderr
    assert ('NOT CLOSED' in info.stdout) == (kind != 'chunk'), info.stdout
    info = gravbal('bag', 'info', '--verify', str(bag))
    assert info.returncode == 0, info.stderr
    assert 'NOT CLOSED' in info.stdout and 'gravbal bag reindex' in info.stdout
    assert re.search(rf'{JS}\s+{len(want)}\s', info.stdout), info.stdout
    rc, got, out = play(ros_node, bag, expect=len(want))
    assert rc == 0, out
    assert len(got) == len(want), out
    assert 'not closed or is damaged' in out
    res = gravbal('bag', 'reindex', str(bag))
    assert res.returncode == 0, res.stdout + res.stderr
    assert f'repaired: {len(want)} messages recovered ({len(want)} readable before)' in \
        res.stdout, res.stdout
    (fp,) = bag.glob('*.mcap')
    with open(fp, 'rb') as f:
        reader = make_reader(f, validate_crcs=True)
        assert [m.sequence for _, _, m in reader.iter_messages()] == want
    assert bag_summary(bag)[JS][1] == len(want)
    assert not list(bag.glob('*.tmp'))
    assert (bag / (fp.name + '.damaged')).exists() == (kind in ('header', 'chunk'))
    info = gravbal('bag', 'info', str(bag))
    assert info.returncode == 0 and 'NOT CLOSED' not in info.stdout


def test_player_plays_an_mcap_file_and_refuses_what_it_cannot_read(real_bag, tmp_path,
                                                                   ros_node):
    src, _, every = real_bag
    (fp,) = src.glob('*.mcap')
    rc, got, out = play(ros_node, fp, expect=len(every))     # a .mcap file path
    assert rc == 0 and len(got) == len(every), out
    rng = np.random.default_rng(9)
    (tmp_path / 'empty.mcap').write_bytes(b'')
    (tmp_path / 'random.mcap').write_bytes(rng.bytes(10000))
    os.mkfifo(tmp_path / 'fifo.mcap')
    (tmp_path / 'dir.mcap').mkdir()
    (tmp_path / 'bad').mkdir()
    (tmp_path / 'bad' / 'metadata.yaml').write_text('rosbag2_bagfile_information: [')
    cases = {'empty.mcap': 'not an MCAP file', 'random.mcap': 'not an MCAP file',
             'fifo.mcap': 'not a regular file', 'dir.mcap': 'no .mcap files',
             'bad': 'no .mcap files', 'missing': 'no such bag'}
    for name, reason in cases.items():
        player = start_node(executable('gravbal_analysis', 'player'), env=dict(os.environ),
                            params={'bag': str(tmp_path / name)}, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
        out, _ = communicate(player)          # returns: nothing blocks on the FIFO
        assert player.returncode == 2, (name, out)
        assert reason in out, (name, out)
        assert 'Traceback' not in out, out
        info = gravbal('bag', 'info', str(tmp_path / name))
        assert info.returncode == 1 and reason in info.stderr, (name, info.stderr)
        assert 'Traceback' not in info.stderr


def test_bag_name_cannot_leave_output_dir(tmp_path):
    out = tmp_path / 'a' / 'b'
    out.mkdir(parents=True)
    for name in ('../../x', '/tmp/x', '..', 'sub/x'):
        rec = start_node(executable('gravbal_analysis', 'recorder'), env=dict(os.environ),
                         params={'output_dir': str(out), 'bag_name': name},
                         stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        text, _ = communicate(rec)
        assert rec.returncode == 2 and 'bag_name must be a directory name' in text, text
    assert sorted(p.name for p in tmp_path.rglob('*')) == ['a', 'b']


def test_full_disk_keeps_metadata_honest_and_reindex_never_loses(
        tmp_path, caller, ros_node, sim):
    disk = tmp_path / 'disk'
    disk.mkdir()
    mounted = subprocess.run(['mount', '-t', 'tmpfs', '-o', 'size=1m', 'tmpfs', str(disk)],
                             capture_output=True, text=True)
    if mounted.returncode != 0:
        reason = f'cannot mount a tmpfs: {mounted.stderr.strip() or mounted.returncode}'
        print(reason)
        pytest.skip(reason)
    try:
        rec = start_node(executable('gravbal_analysis', 'recorder'), env=dict(os.environ),
                         params={'output_dir': str(disk), 'bag_name': 'full',
                                 'topics': f"['{JS}']", 'services': '[]',
                                 'discover_gravbal': 'false', 'qos_depth': QUEUE,
                                 'compression': 'none', 'chunk_size': 20000,
                                 'flush_interval': 0.2},
                         stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        wait_subscribers(ros_node, JS, 1)
        assert caller.call(Trigger, '/puma560/sim/start').success
        try:
            out, _ = communicate(rec, disk)    # the disk fills up: the recorder ends
        finally:
            caller.call(Trigger, '/puma560/sim/stop')
        assert rec.returncode == 1, out
        assert 'No space left' in out and 'gravbal bag reindex' in out, out
        bag = disk / 'full'
        listed = bag_summary(bag)[JS][1]
        readable = sum(1 for _ in read_bag(bag))
        print(f'full disk: metadata.yaml lists {listed}, the files hold {readable}')
        assert 0 < listed <= readable               # honest: what the completed chunks held
        assert not list(bag.glob('*.tmp'))
        (fp,) = bag.glob('*.mcap')
        before = fp.read_bytes()
        res = gravbal('bag', 'reindex', str(bag))    # still full: refused, nothing changed
        assert res.returncode == 1, res.stdout + res.stderr
        assert 'No space left' in res.stdout + res.stderr
        assert fp.read_bytes() == before and not list(bag.glob('*.tmp'))
        subprocess.run(['mount', '-o', 'remount,size=8m', str(disk)], check=True)
        res = gravbal('bag', 'reindex', str(bag))
        assert res.returncode == 0, res.stdout + res.stderr
        assert f'repaired: {readable} messages recovered ({readable} readable before)' in \
            res.stdout, res.stdout
        assert bag_summary(bag)[JS][1] == readable
        with open(fp, 'rb') as f:
            assert make_reader(f, validate_crcs=True).get_summary(
            ).statistics.message_count == readable
    finally:
        subprocess.run(['umount', '-l', str(disk)], capture_output=True)


def test_killed_recorder_bag_info_says_so(procs, caller, ros_node, sim, tmp_path):
    rec = record(procs, tmp_path, 'killed', flush_interval=0.3)
    wait_subscribers(ros_node, JS, 1)
    run_stream(caller, 2.0)
    rec.send_signal(signal.SIGKILL)
    wait_process(rec)
    bag = tmp_path / 'killed'
    readable = sum(1 for _ in read_bag(bag))
    listed = bag_summary(bag)[JS][1]
    assert 0 < listed <= readable                  # metadata.yaml at the last flush
    info = gravbal('bag', 'info', str(bag))
    assert info.returncode == 0, info.stderr
    assert 'NOT CLOSED' in info.stdout and 'Foxglove' in info.stdout, info.stdout
    assert re.search(rf'{JS}\s+{readable}\s', info.stdout), info.stdout
    if listed != readable:
        assert f'(metadata.yaml: {listed})' in info.stdout, info.stdout
    # Foxglove's indexed reader cannot open it (no footer); after reindex it can, and decodes all
    (fp,) = bag.glob('*.mcap')
    fox = foxglove_decode(bag)['files'][0]
    assert not fox['indexed'] and 'File is not indexed' not in fox['indexed_error']
    print(f'Foxglove on the unclosed bag: {fox["indexed_error"]}')
    res = gravbal('bag', 'reindex', str(bag))
    assert res.returncode == 0 and 'repaired' in res.stdout, res.stdout + res.stderr
    fox = foxglove_decode(bag)['files'][0]
    assert fox['indexed'], fox['indexed_error']
    assert fox['topics'][JS]['decoded'] == readable

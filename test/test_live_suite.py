"""The live suite with real processes (issue 5's acceptance).

1. The PUMA simulator at 1 kHz for 5 s (about 5,000 states on each of two topics, in five or
   more chunks: the recorder completes one every flush_interval, 1 s) into the balancer and
   the recorder, with the analyser answering a few calls: the bag holds every published
   message (counts equal the publishers' own counts, publisher sequence numbers without gaps),
   reads back with the mcap reader (chunk CRCs validated) and with rosbags (every message,
   service events included, deserializes).
2. The bag played back into a fresh balancer reproduces the recorded /balance_torque messages
   to 1e-12.
3. SIGKILL of a recorder mid-run leaves a bag that reads back up to its last completed chunk and
   that ``gravbal bag reindex`` turns into a complete one.

Nothing here depends on the machine keeping up with 1 kHz (that is the benchmark's question,
bench/bench_balancer.py). Every node of the stream is reliable with a keep-last depth of QUEUE,
more than the run's messages, so a node that falls behind builds a backlog instead of losing
messages; after the sim stops, the fixture waits until the backlog has reached the bag.
"""
import json
import os
import re
import signal
import time

import numpy as np
import pytest
import rclpy
from mcap.reader import NonSeekingReader, make_reader
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from rosbags.highlevel import AnyReader
from std_srvs.srv import Trigger

from gravbal_analysis.bag.reader import bag_summary, read_bag
from gravbal_analysis.nodes.client import executable
from gravbal_msgs.msg import BalanceTorque
from gravbal_msgs.srv import EvaluatePosture
from waiting import run as run_command
from waiting import stop, wait_count, wait_for, wait_process, wait_subscribers

JS, BT = '/puma560/joint_states', '/balance_torque'
EVENTS = '/evaluate_posture/_service_event'
RUN_S = 5.0            # several chunks and flushes; the property holds per message, not per second
CALLS = 5
WARM = -1.0            # position[0] of the warm-up calls (the timed calls use 0.1 k >= 0)
QUEUE = 30000          # keep-last depth of every end of the stream: > 1 kHz x RUN_S x 2 topics


def published(reply):
    assert reply.success, reply.message
    return int(re.search(r'published (\d+) messages', reply.message).group(1))


def bag_count(path):
    """Messages in the recorder's completed chunks as its metadata.yaml lists them (rewritten
    at every flush, each flush_interval: at most what the chunks hold). Cheap, unlike reading
    the growing bag at every poll."""
    try:
        return sum(n for _, n in bag_summary(path).values())
    except Exception:  # noqa: BLE001 - not written yet (or being rewritten)
        return 0


def wait_for_bag(path, count):
    """Wait until the bag's completed chunks hold ``count`` messages; fails when the count
    stalls short of it (test/waiting.py). Returns the count reached."""
    return wait_count(lambda: bag_count(path), count, poll_s=1.0, what=f'{path}: {count}')


def warm_up_events(caller, path, every_s=3.0):
    """Call /evaluate_posture (position[0] = WARM) every ``every_s`` s until one of its events
    is in the bag (within the start-up allowance).

    The graph lists the recorder's event subscription before the analyser's event publisher
    has matched it, so the first calls' events can be missed (a start-up race of the test, not
    of the stream: the bag's events are then a suffix of those published). Returns (calls made,
    events the bag's completed chunks held then)."""
    state = {'calls': 0, 'last': -every_s}

    def call():
        if time.monotonic() - state['last'] >= every_s:
            r = caller.call(EvaluatePosture, '/evaluate_posture', robot='puma560',
                            mechanism='parallelogram', position=[WARM, -0.3, 2.4])
            assert r.success, r.message
            state['calls'] += 1
            state['last'] = time.monotonic()
        time.sleep(0.5)

    seen = wait_for(lambda: bag_count(path) > 0, lambda: bag_count(path), spin=call,
                    what='the first service event in the bag')
    return state['calls'], seen


def rosbags_read_all(path):
    """Every message of the bag deserialized by rosbags by the type name in metadata.yaml (the
    types come from the bag's schemas, checked against their RIHS01 hashes), per topic."""
    out = {}
    with AnyReader([path]) as r:
        for conn, _, raw in r.messages():
            out.setdefault(conn.topic, []).append(r.deserialize(raw, conn.msgtype))
    return out


@pytest.fixture(scope='module')
def run(processes, caller, ros_node, tmp_path_factory):
    """Record RUN_S of the 1 kHz PUMA stream, its balance torques and some analyser calls."""
    out = tmp_path_factory.mktemp('bags')
    stats = {k: out / f'{k}.json' for k in ('sim', 'balancer')}
    analyser = processes('gravbal_analysis', 'analyser', params={'robots': "['puma560']"})
    recorder = processes('gravbal_analysis', 'recorder', params={
        'output_dir': str(out), 'bag_name': 'run', 'topics': f"['{JS}', '{BT}']",
        'services': "['/evaluate_posture']", 'discover_gravbal': 'false', 'qos_depth': QUEUE})
    balancer = processes('gravbal_analysis', 'balancer', params={
        'robot': 'puma560', 'mechanism': 'parallelogram', 'stats_path': str(stats['balancer']),
        'qos_depth': QUEUE, 'wait_for_subscribers': 1})    # the recorder matched, as gravbal up
    sim = processes('gravbal_sim', 'sim', ns='/puma560', params={
        'robot': 'puma560', 'rate': 1000.0, 'autostart': 'false', 'wait_for_subscribers': 2,
        'stats_path': str(stats['sim']), 'qos_depth': QUEUE})
    assert caller.wait(Trigger, '/puma560/sim/start')
    assert caller.wait(EvaluatePosture, '/evaluate_posture')
    wait_subscribers(ros_node, {JS: 2, BT: 1, EVENTS: 1})
    warm, seen = warm_up_events(caller, out / 'run')
    assert published(caller.call(Trigger, '/puma560/sim/start')) == 0
    t0 = time.monotonic()
    for k in range(CALLS):
        r = caller.call(EvaluatePosture, '/evaluate_posture', robot='puma560',
                        mechanism='parallelogram', position=[0.1 * k, -0.3, 2.4])
        assert r.success
        time.sleep(RUN_S / CALLS - 0.05)
    while time.monotonic() - t0 < RUN_S:
        time.sleep(0.05)
    n = published(caller.call(Trigger, '/puma560/sim/stop'))
    # the backlog drains: every state balanced, and both streams and the calls in the bag
    t_stop = time.monotonic()
    held = wait_for_bag(out / 'run', 2 * n + 2 * CALLS + seen)
    print(f'{n} states in {RUN_S:g} s; the bag held {held} of {2 * n + 2 * CALLS + seen} '
          f'messages {time.monotonic() - t_stop:.1f} s after the stop ({warm} warm-up calls)')
    assert stop(balancer) == 0
    time.sleep(1.0)
    assert stop(recorder) == 0
    assert stop(analyser) == 0
    events = {t: c for t, (_, c) in bag_summary(out / 'run').items()}.get(EVENTS, 0)
    return dict(path=out / 'run', published=n, sim=sim, stats=stats, out=out, warm=warm,
                events=events)


def test_bag_holds_every_message_without_gaps(run):
    n = run['published']
    assert n > 1000                       # the stream really ran (about 5,000 at 1 kHz for 5 s)
    bal = json.loads(run['stats']['balancer'].read_text())
    assert bal == {**bal, 'received': n, 'published': n, 'skipped': 0}
    counts = {t: c for t, (_, c) in bag_summary(run['path']).items()}
    assert counts == {JS: n, BT: n, EVENTS: run['events']}
    # the timed calls' events and a suffix of the warm-up calls' (at least one of them)
    assert 2 * CALLS < run['events'] <= 2 * (CALLS + run['warm'])
    seq = {}
    for m in read_bag(run['path']):
        seq.setdefault(m.topic, []).append(m.sequence)
    assert seq[JS] == list(range(1, n + 1))       # the publishers' own sequence numbers
    assert seq[BT] == list(range(1, n + 1))


def test_bag_reads_back_with_mcap_crc_validation(run):
    (fp,) = sorted(run['path'].glob('*.mcap'))
    with open(fp, 'rb') as f:
        reader = make_reader(f, validate_crcs=True)
        summary = reader.get_summary()
        assert reader.get_header().profile == 'ros2'
        topics = {c.id: c.topic for c in summary.channels.values()}
        per_topic = {}
        for _, ch, _ in reader.iter_messages():
            per_topic[ch.topic] = per_topic.get(ch.topic, 0) + 1
        assert {s.name: s.encoding for s in summary.schemas.values()} == {
            'sensor_msgs/msg/JointState': 'ros2msg', 'gravbal_msgs/msg/BalanceTorque': 'ros2msg',
            'gravbal_msgs/srv/EvaluatePosture_Event': 'ros2idl'}
        assert all(c.message_encoding == 'cdr' and 'offered_qos_profiles' in c.metadata
                   and c.metadata['topic_type_hash'].startswith('RIHS01_')
                   for c in summary.channels.values())
        assert {c.compression for c in summary.chunk_indexes} == {'zstd'}
    with open(fp, 'rb') as f:
        n = sum(1 for _ in NonSeekingReader(f, validate_crcs=True).iter_messages())
    assert n == sum(per_topic.values()) == 2 * run['published'] + run['events']
    assert set(topics.values()) == {JS, BT, EVENTS}


def test_every_message_deserializes_with_rosbags(run):
    msgs = rosbags_read_all(run['path'])
    n = run['published']
    js, bt, ev = msgs[JS], msgs[BT], msgs[EVENTS]
    assert len(js) == len(bt) == n
    stamps = [m.header.stamp.sec * 10 ** 9 + m.header.stamp.nanosec for m in js]
    assert all(b > a for a, b in zip(stamps, stamps[1:]))
    for j, b in zip(js[::997], bt[::997]):       # the balancer answers each state in order
        assert (b.header.stamp.sec, b.header.stamp.nanosec) == (j.header.stamp.sec,
                                                                j.header.stamp.nanosec)
        assert list(b.position) == list(j.position)
        assert (b.robot, b.mechanism) == ('puma560', 'parallelogram')
        # the physical parallelogram design supplies all of g(q) (docs/puma560.md)
        assert np.abs(np.subtract(b.gravity_torque, b.compensation_torque)).max() < 1e-9
    assert list(js[0].name) == ['joint_1', 'joint_2', 'joint_3']
    # service introspection: a request and a reply event per call, with their contents
    assert len(ev) == run['events']
    requests = [e for e in ev if e.info.event_type == 1]      # REQUEST_RECEIVED
    replies = [e for e in ev if e.info.event_type == 2]       # RESPONSE_SENT
    timed = [e for e in requests if e.request[0].position[0] != WARM]
    assert [e.request[0].position[0] for e in timed] == pytest.approx(
        [0.1 * k for k in range(CALLS)])
    answered = {e.info.sequence_number for e in replies}
    assert {e.info.sequence_number for e in timed} <= answered
    assert all(e.response[0].success for e in replies)
    # a suffix of the calls: after the first recorded request every request has its reply
    first = min(e.info.sequence_number for e in requests)
    assert {e.info.sequence_number for e in requests} == set(range(first, first + len(requests)))
    assert answered >= {e.info.sequence_number for e in requests}


def test_playback_into_a_fresh_balancer_reproduces_balance_torque(run, processes, ros_node):
    recorded = {(m.header.stamp.sec, m.header.stamp.nanosec): m for m in (
        deserialize_message(x.data, BalanceTorque) for x in read_bag(run['path'], {BT}))}
    got = []
    qos = QoSProfile(depth=QUEUE, reliability=ReliabilityPolicy.RELIABLE)
    sub = ros_node.create_subscription(BalanceTorque, BT, got.append, qos)
    try:
        balancer = processes('gravbal_analysis', 'balancer', params={   # holds until ours match
            'robot': 'puma560', 'mechanism': 'parallelogram', 'qos_depth': QUEUE,
            'wait_for_subscribers': 1})
        wait_subscribers(ros_node, {JS: 1})
        player = processes('gravbal_analysis', 'player', params={
            'bag': str(run['path']), 'topics': f"['{JS}']", 'rate': 1.0,
            'wait_for_subscribers': 1, 'qos_depth': QUEUE})
        # the player reads the bag before it plays (minutes under load: the start-up
        # allowance), then every state's balance torque arrives or the count stalls short
        wait_count(lambda: len(got), len(recorded), spin=lambda: rclpy.spin_once(
            ros_node, timeout_sec=0.1), what='the played states\' balance torques')
        assert wait_process(player) == 0      # played everything and exited by itself
        stop(balancer)
    finally:
        ros_node.destroy_subscription(sub)
    assert len(got) == len(recorded) == run['published']
    worst = 0.0
    for m in got:
        r = recorded[(m.header.stamp.sec, m.header.stamp.nanosec)]
        assert (m.robot, m.mechanism, list(m.joint_names)) == (r.robot, r.mechanism,
                                                               list(r.joint_names))
        for f in ('position', 'gravity_torque', 'compensation_torque', 'residual_torque'):
            worst = max(worst, float(np.max(np.abs(np.subtract(getattr(m, f), getattr(r, f))))))
    print(f'playback: {len(got)} messages, max |difference| {worst:.3g}')
    assert worst <= 1e-12


def test_sigkill_leaves_a_readable_bag_that_reindex_completes(run, processes, caller, ros_node):
    out = run['out']
    recorder = processes('gravbal_analysis', 'recorder', params={
        'output_dir': str(out), 'bag_name': 'killed', 'topics': f"['{JS}']",
        'services': '[]', 'discover_gravbal': 'false', 'flush_interval': 0.5,
        'qos_depth': QUEUE})
    # the sim holds its start for two subscribers (wait_for_subscribers): a balancer again
    balancer = processes('gravbal_analysis', 'balancer', params={'robot': 'puma560'})
    wait_subscribers(ros_node, {JS: 2})
    caller.call(Trigger, '/puma560/sim/start')
    # killed mid-stream, once its completed chunks hold 1,000 states (3 s or so on a quiet
    # machine: several flushes of 0.5 s)
    wait_for_bag(out / 'killed', 1000)
    recorder.send_signal(signal.SIGKILL)
    wait_process(recorder)
    caller.call(Trigger, '/puma560/sim/stop')
    stop(balancer)
    bag = out / 'killed'
    assert (bag / 'metadata.yaml').is_file()
    # as it is: every message of the completed chunks reads back (chunk CRCs checked)
    seq = [m.sequence for m in read_bag(bag)]
    assert len(seq) > 0
    assert seq == list(range(seq[0], seq[0] + len(seq)))
    # bag info says it was not closed, what the files hold and how to finish it
    cmd = executable('gravbal_analysis', 'gravbal') + ['bag', 'info', str(bag)]
    res = run_command(cmd, env=dict(os.environ))
    assert res.returncode == 0, res.stderr
    assert 'NOT CLOSED' in res.stdout and 'gravbal bag reindex' in res.stdout
    assert re.search(rf'{JS}\s+{len(seq)}\s', res.stdout), res.stdout
    # the re-index command makes it a complete, indexed bag with the same messages
    cmd = executable('gravbal_analysis', 'gravbal') + ['bag', 'reindex', str(bag)]
    res = run_command(cmd, env=dict(os.environ))
    assert res.returncode == 0, res.stderr
    assert 'repaired' in res.stdout
    (fp,) = sorted(bag.glob('*.mcap'))
    with open(fp, 'rb') as f:
        reader = make_reader(f, validate_crcs=True)
        assert reader.get_summary().statistics.message_count == len(seq)
        assert [m.sequence for _, _, m in reader.iter_messages()] == seq
    assert len(rosbags_read_all(bag)[JS]) == len(seq)
    assert bag_summary(bag)[JS][1] == len(seq)

"""The live suite keeps every state on a loaded machine (issue 8's acceptance).

Two CPU-burning processes (one per core) run beside every test of this module, and are stopped
by their PIDs at its end.

1. ``gravbal up`` with the whole suite (both simulators at 1 kHz, both balancers, the analyser, the
   recorder) runs for RUN_S = 5 s (about 5,000 states per robot, in five or more of the recorder's
   chunks, one per 1 s flush) and gets SIGINT mid-stream: in the bag every JointState of both
   robots has exactly one BalanceTorque with its stamp, in order, the first state included; the
   publishers' sequence numbers have no gap; the counts equal the nodes' own; the stamps are 1 ms
   apart (the simulator's clock-driven schedule); sampled BalanceTorques equal the per-state
   computation.
2. SIGTERM to both balancers while their queues hold a backlog (a burst of states, every one
   acknowledged by the balancer's subscription before the signal): nothing is lost, every state
   of the burst has its BalanceTorque in the bag, in order. The balancers wait for the
   recorder's acknowledgements before they exit; under the burners that can take long, so
   their stop_timeout is set long here.

Nothing here asserts that the machine keeps up: every queue is deeper than the run.
"""
import json
import os
import signal
import struct
import subprocess
import sys
import time

import numpy as np
import pytest
import yaml
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.duration import Duration
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState

from gravbal_analysis.bag.reader import read_bag
from gravbal_analysis.live import cdr
from gravbal_analysis.live.joint_state import balance
from gravbal_analysis.nodes.client import reaped, start_up
from gravbal_analysis.robots.loader import load_robot
from gravbal_msgs.msg import BalanceTorque
from gravbal_sim.source import make_source
from waiting import STARTUP_S, activity, communicate, cpu_ticks, spinner, stop, wait_for
from waiting import wait_process

RUN_S = 5.0             # every state is kept or not per message: a few chunks prove it
DEPTH = 60000           # keep-last depth of every end: more than the run's messages
MECHANISM = {'puma560': 'parallelogram', 'delta': 'pantograph'}
TRAJECTORY = {'puma560': ('puma560_pick_and_place', ''),
              'delta': ('delta_fig14_line_circle', 'table2_medium')}


@pytest.fixture(scope='module')
def burners():
    """One busy process per core, stopped by PID."""
    procs = [subprocess.Popen([sys.executable, '-c', 'while True: pass'])
             for _ in range(os.cpu_count() or 2)]
    yield [p.pid for p in procs]
    for p in procs:
        os.kill(p.pid, signal.SIGKILL)
        p.wait()


def stamp_ns(m):
    return m.header.stamp.sec * 10 ** 9 + m.header.stamp.nanosec


def read_stream(bag, js_topics, bt_topic):
    """{robot: (JointStates, their sequences)}, {robot: (BalanceTorques, their sequences)}."""
    js, bt = {}, {}
    for m in read_bag(bag, set(js_topics) | {bt_topic}):
        if m.topic == bt_topic:
            b = deserialize_message(m.data, BalanceTorque)
            bt.setdefault(b.robot, ([], []))
            bt[b.robot][0].append(b)
            bt[b.robot][1].append(m.sequence)
        else:
            robot = js_topics[m.topic]
            js.setdefault(robot, ([], []))
            js[robot][0].append(deserialize_message(m.data, JointState))
            js[robot][1].append(m.sequence)
    return js, bt


def test_whole_suite_at_1khz_under_load_sigint_keeps_every_state(tmp_path, burners):
    stats = {f'{kind}_{r}': tmp_path / f'{kind}_{r}.json' for kind in ('sim', 'balancer')
             for r in MECHANISM}
    suite = {'/analyser': {'ros__parameters': {'robots': ['puma560', 'delta']}},
             '/recorder': {'ros__parameters': {'qos_depth': DEPTH}}}
    for r, mech in MECHANISM.items():
        traj, level = TRAJECTORY[r]
        suite[f'/{r}/sim'] = {'ros__parameters': {
            'robot': r, 'trajectory': traj, 'speed_level': level, 'rate': 1000.0,
            'qos_depth': DEPTH, 'stats_path': str(stats[f'sim_{r}'])}}
        suite[f'/{r}/balancer'] = {'ros__parameters': {
            'robot': r, 'mechanism': mech, 'qos_depth': DEPTH,
            'stats_path': str(stats[f'balancer_{r}'])}}
    params = tmp_path / 'suite.yaml'
    params.write_text(yaml.safe_dump(suite))
    proc, lines = start_up(['--params', str(params),
                            '--output-dir', str(tmp_path / 'out'),
                            '--log-dir', str(tmp_path / 'logs')],
                           timeout=STARTUP_S)
    with reaped(proc):
        time.sleep(RUN_S)
        proc.send_signal(signal.SIGINT)
        rest, _ = communicate(proc, tmp_path / 'out', tmp_path / 'logs')
    out = ''.join(lines) + rest
    assert proc.returncode == 0, out
    stopped = next(ln for ln in out.splitlines() if ln.startswith('stopped: '))
    assert stopped.count('(0)') == len(suite), stopped
    for log in (tmp_path / 'logs').glob('*.log'):      # every node logged to the end
        assert 'publisher\'s context is invalid' not in log.read_text(), log
    (bag,) = (tmp_path / 'out').glob('gravbal_*')
    js, bt = read_stream(bag, {f'/{r}/joint_states': r for r in MECHANISM}, '/balance_torque')
    for r, mech in MECHANISM.items():
        states, seq = js[r]
        torques, bseq = bt[r]
        n = len(states)
        sim = json.loads(stats[f'sim_{r}'].read_text())
        bal = json.loads(stats[f'balancer_{r}'].read_text())
        print(f'{r}: {n} states in the bag; sim {sim}; balancer {bal}')
        assert n > 1000                                   # the stream ran
        assert sim['published'] == n
        assert (bal['received'], bal['published'], bal['skipped'], bal['dropped']) == (n, n, 0, 0)
        assert seq == list(range(1, n + 1)) and bseq == list(range(1, n + 1))   # no gaps
        stamps = [stamp_ns(m) for m in states]
        assert [stamp_ns(b) for b in torques] == stamps   # one each, in order, the first too
        assert set(np.diff(stamps)) == {1_000_000}        # 1 kHz from the clock, no drift
        robot = load_robot(r)
        for m, b in list(zip(states, torques))[::499]:
            q, v, e = (np.array(x)[None] for x in (m.position, m.velocity, m.effort))
            ref = balance(robot, mech, 'physical', q[0], v[0],
                          robot.forward_dynamics(q, v, e)[0])
            assert list(b.position) == list(m.position)
            assert np.array(b.residual_torque) == pytest.approx(ref.residual, abs=1e-9)
            assert np.array(b.gravity_torque) == pytest.approx(ref.gravity, abs=1e-9)


def test_sigterm_with_a_backlog_loses_nothing(tmp_path, burners, processes, ros_node):
    n = 10000
    qos = QoSProfile(depth=n + 1000, reliability=ReliabilityPolicy.RELIABLE)
    out_topic = '/backlog/balance_torque'
    recorder = processes('gravbal_analysis', 'recorder', params={
        'output_dir': str(tmp_path), 'bag_name': 'backlog', 'topics': f"['{out_topic}']",
        'services': '[]', 'discover_gravbal': 'false', 'qos_depth': 2 * n + 1000})
    balancers, pubs, msgs = {}, {}, {}
    for r, mech in MECHANISM.items():
        topic = f'/backlog/{r}/joint_states'
        balancers[r] = processes('gravbal_analysis', 'balancer', ns=f'/backlog_{r}', params={
            'robot': r, 'mechanism': mech, 'topic': topic, 'output_topic': out_topic,
            # held until 2 subscribers match (only the recorder ever does): every state is
            # still queued at the SIGTERM however fast the machine (a fast one kept up, 0 left)
            'qos_depth': n + 1000, 'wait_for_subscribers': 2, 'stop_timeout': 600.0,
            'stats_path': str(tmp_path / f'{r}.json')})
        pubs[r] = ros_node.create_publisher(JointState, topic, qos)
        robot = load_robot(r)
        traj, level = TRAJECTORY[r]
        tab = make_source(robot, traj, level).table(1000.0)
        k = np.arange(n) % len(tab)
        rows = cdr.encode_joint_states(robot.joint_names, '', tab.position[k],
                                       tab.velocity[k], tab.effort[k])
        msgs[r] = [cdr.ENCAPSULATION + struct.pack('<iI', 1000 + j // 1000, j % 1000 * 10 ** 6)
                   + row for j, row in enumerate(rows)]
    matched, said = {}, {}      # balancer -> subscribers matched to its output, its status

    def diagnostics(msg):
        for st in msg.status:
            for r in MECHANISM:
                if st.name.startswith(f'/backlog_{r}/balancer'):
                    matched[r] = int({kv.key: kv.value for kv in st.values}['subscribers'])
                    said[r] = st.message
    diag = ros_node.create_subscription(DiagnosticArray, '/diagnostics', diagnostics, 100)
    try:
        # the burst goes out only once the recorder is matched to both balancers' outputs: a
        # balancer that stops before discovery matched it publishes its backlog to nobody
        def graph():
            return (tuple(p.get_subscription_count() for p in pubs.values()),
                    tuple(matched.get(r, 0) for r in MECHANISM))
        wait_for(lambda: min(graph()[0]) >= 1 and min(graph()[1]) >= 1, graph,
                 spin=spinner(ros_node, 0.1), what='the balancers matched both ways')
        assert matched == {r: 1 for r in MECHANISM}, matched
        assert said == {r: 'waiting for subscribers (1 of 2 matched)' for r in MECHANISM}
        for r in MECHANISM:                    # a burst, far faster than a balancer takes it
            for m in msgs[r]:
                pubs[r].publish(m)
            wait_for(lambda: pubs[r].wait_for_all_acked(Duration(seconds=0.5)),
                     lambda: cpu_ticks(balancers[r].pid), what=f'{r}: the burst acknowledged')
            balancers[r].send_signal(signal.SIGTERM)     # every state is in its queue now
        codes = {r: wait_process(proc, activity(proc)) for r, proc in balancers.items()}
    finally:
        ros_node.destroy_subscription(diag)
        for p in pubs.values():
            ros_node.destroy_publisher(p)
    assert codes == {r: 0 for r in MECHANISM}
    assert stop(recorder) == 0
    _, bt = read_stream(tmp_path / 'backlog', {}, out_topic)
    for r in MECHANISM:
        st = json.loads((tmp_path / f'{r}.json').read_text())
        print(f'{r}: {st}')
        assert st['after_stop'] > 0, 'no backlog at the signal: the test proved nothing'
        assert (st['received'], st['published'], st['skipped']) == (n, n, 0)
        torques, bseq = bt[r]
        assert bseq == list(range(1, n + 1))
        assert [stamp_ns(b) for b in torques] == [
            (1000 + j // 1000) * 10 ** 9 + j % 1000 * 10 ** 6 for j in range(n)]

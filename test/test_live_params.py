"""Balancer and simulator in their own processes: hostile parameters and states get a clear
answer and the nodes keep running (issue 9), the gravity feed-forward for ros2_control equals
the standing residual in the requested joint order (issue 10, point 6), /diagnostics reports the
counts (issue 8), and the simulator's rate comes from its clock.

References are independent of the node: Pinocchio's computeGeneralizedGravity on the robot's
model, and the per-state path live.joint_state.balance.
"""
import subprocess
import time

import numpy as np
import pinocchio as pin
import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import DescribeParameters, ListParameters, SetParameters
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger

from gravbal_analysis.live.joint_state import balance
from gravbal_analysis.nodes.client import executable, start_node, stop_process
from gravbal_analysis.robots.loader import load_robot
from gravbal_msgs.msg import BalanceTorque
from waiting import STALL_S, spinner, wait_count, wait_for

NODE = '/lp/balancer'
QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
J = ['joint_1', 'joint_2', 'joint_3']
ORDER = ['joint_3', 'joint_1', 'joint_2']


def value(v):
    if isinstance(v, bool):
        return ParameterValue(type=ParameterType.PARAMETER_BOOL, bool_value=v)
    if isinstance(v, int):
        return ParameterValue(type=ParameterType.PARAMETER_INTEGER, integer_value=v)
    if isinstance(v, float):
        return ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=v)
    return ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=v)


def set_param(caller, node, name, v):
    r = caller.call(SetParameters, f'{node}/set_parameters',
                    parameters=[Parameter(name=name, value=value(v))])
    return r.results[0]


@pytest.fixture(scope='module')
def link(caller, ros_node, tmp_path_factory):
    log = tmp_path_factory.mktemp('lp') / 'balancer.log'
    out = open(log, 'w')
    proc = start_node(executable('gravbal_analysis', 'balancer'), params={
        'robot': 'puma560', 'mechanism': 'none', 'topic': '/lp/js', 'output_topic': '/lp/out',
        'effort_command_topic': '/lp/effort', 'effort_command_joints': str(ORDER),
        'warn_period': 0.2, 'diagnostics_period': 0.5,
        'wait_for_subscribers': 1}, ns='/lp', stdout=out,    # our subscribers matched first
        stderr=subprocess.STDOUT)
    got = {'bt': [], 'eff': [], 'diag': []}
    subs = [ros_node.create_subscription(BalanceTorque, '/lp/out', got['bt'].append, QOS),
            ros_node.create_subscription(Float64MultiArray, '/lp/effort', got['eff'].append, QOS),
            ros_node.create_subscription(DiagnosticArray, '/diagnostics', got['diag'].append, 50)]
    pub = ros_node.create_publisher(JointState, '/lp/js', QOS)
    try:
        assert caller.wait(SetParameters, f'{NODE}/set_parameters')
        wait_for(lambda: pub.get_subscription_count() >= 1, spin=spinner(ros_node, 0.1),
                 what='the balancer subscribed to /lp/js')
        yield dict(proc=proc, got=got, pub=pub, log=log)
    finally:
        for s in subs:
            ros_node.destroy_subscription(s)
        ros_node.destroy_publisher(pub)
        stop_process(proc, timeout=STALL_S)
        out.close()


def send(ros_node, link, states, expect):
    """Publish JointStates; wait for ``expect`` more BalanceTorques and effort commands."""
    bt, eff = link['got']['bt'], link['got']['eff']
    n0, e0 = len(bt), len(eff)
    for names, pos, vel, effort in states:
        link['pub'].publish(JointState(name=names, position=pos, velocity=vel, effort=effort))
    wait_for(lambda: len(bt) >= n0 + expect and len(eff) >= e0 + expect,
             lambda: (len(bt), len(eff)), spin=spinner(ros_node),
             what=f'{expect} balance torques and effort commands')
    end = time.monotonic() + 0.5        # strays: a fixed window to see nothing more comes
    while time.monotonic() < end:
        rclpy.spin_once(ros_node, timeout_sec=0.05)
    return bt[n0:], eff[e0:]


def test_effort_command_is_the_standing_residual_in_the_requested_order(link, caller, ros_node):
    rng = np.random.default_rng(8)
    robot = load_robot('puma560')
    model, data = robot.model.model, robot.model.data
    Q = rng.uniform([-np.pi, -2.0, 0.5], [np.pi, 0.5, 3.5], (6, 3))
    V = rng.uniform(-1, 1, (6, 3))
    T = robot.inverse_dynamics(Q, V, rng.uniform(-3, 3, (6, 3)))
    idx = [J.index(j) for j in ORDER]
    # mechanism none: the standing residual is gravity, g(q) from Pinocchio directly
    states = [(J, Q[k].tolist(), [], []) if k % 2 else (J, Q[k].tolist(), V[k].tolist(),
                                                        T[k].tolist()) for k in range(6)]
    bt, eff = send(ros_node, link, states, 6)
    assert len(bt) == len(eff) == 6
    for k, (b, e) in enumerate(zip(bt, eff)):
        g = pin.computeGeneralizedGravity(model, data, Q[k])
        assert np.array(e.data) == pytest.approx(g[idx], abs=1e-9)
        if k % 2:          # standing: the BalanceTorque's residual is that too
            assert np.array(b.residual_torque)[idx] == pytest.approx(np.array(e.data), abs=1e-12)
        else:              # moving: the BalanceTorque carries the motion's torque, not g(q)
            assert np.abs(np.array(b.residual_torque) - g).max() > 1e-6
    # a mechanism that leaves a residual: the thesis counterweights
    assert set_param(caller, NODE, 'mechanism', 'counterweight').successful
    assert set_param(caller, NODE, 'design', 'thesis').successful
    bt, eff = send(ros_node, link, [(J, Q[k].tolist(), V[k].tolist(), T[k].tolist())
                                    for k in range(6)], 6)
    for k, e in enumerate(eff):
        ref = balance(robot, 'counterweight', 'thesis', Q[k])
        assert np.abs(ref.residual).max() > 0.1          # not a trivial zero
        assert np.array(e.data) == pytest.approx(ref.residual[idx], abs=1e-9)
    assert set_param(caller, NODE, 'mechanism', 'none').successful
    assert set_param(caller, NODE, 'design', 'physical').successful


def test_hostile_parameters_are_refused_and_the_node_keeps_going(link, caller, ros_node,
                                                                 tmp_path):
    broken = tmp_path / 'broken.yaml'
    broken.write_text('joints: [a, b\n  - : :\n')
    refused = [('robot', str(broken), ''), ('robot', 'x' * 300, ''), ('robot', '', 'robot'),
               ('robot', str(tmp_path / 'missing.yaml'), ''), ('robot', 'kuka', 'unknown robot'),
               ('robot', str(tmp_path), ''), ('mechanism', 'magnets', 'unknown mechanism'),
               ('design', 'ideal', 'design'), ('acceleration', 'bogus', 'acceleration'),
               ('torque_limit_factor', 0.5, 'torque_limit_factor'),
               ('torque_limit_factor', 'big', 'type'),
               ('qos_depth', 5, 'read-only'), ('effort_command_topic', '/x', 'read-only'),
               ('warn_period', -1.0, 'warn_period')]
    for name, v, why in refused:
        r = set_param(caller, NODE, name, v)
        assert not r.successful and r.reason and why in r.reason, (name, v, r.reason)
        assert len(r.reason) < 1000
    assert link['proc'].poll() is None
    (b,), _ = send(ros_node, link, [(J, [0.0, -0.5, 2.5], [], [])], 1)
    assert (b.robot, b.mechanism) == ('puma560', 'none')
    # every parameter is declared with a description
    names = caller.call(ListParameters, f'{NODE}/list_parameters').result.names
    d = caller.call(DescribeParameters, f'{NODE}/describe_parameters', names=list(names))
    own = {p.name: p for p in d.descriptors if p.name != 'use_sim_time'}
    assert {'robot', 'mechanism', 'effort_command_joints', 'batch_period'} <= set(own)
    assert all(p.description for p in own.values())
    assert own['qos_depth'].read_only and not own['mechanism'].read_only
    assert own['torque_limit_factor'].floating_point_range[0].from_value == 1.0


def test_absurd_and_huge_states_are_skipped_with_short_warnings(link, ros_node):
    nan = float('nan')
    bad = [(J, [0.0, -0.5, 2.5], [1e100, 0.0, 0.0], [0.0, 0.0, 0.0]),     # beyond the limits
           (J, [0.0, -0.5, 2.5], [0.0] * 3, [1e9, 0.0, 0.0]),
           ([f'elbow_{k}' for k in range(100_000)], [0.0] * 100_000, [], []),
           (J, [nan, 0.0, 0.0], [], [])]
    good = (J, [0.1, -0.5, 2.5], [], [])
    bt, _ = send(ros_node, link, bad + [good], 1)
    assert len(bt) == 1 and list(bt[0].position) == good[1]
    wait_for(lambda: 'beyond the physical limits' in link['log'].read_text(),
             lambda: link['log'].stat().st_size, startup_s=STALL_S, poll_s=0.1,
             what='the warning in the log')
    lines = link['log'].read_text().splitlines()
    assert any('skipping' in line and 'beyond the physical limits' in line for line in lines)
    assert max(len(line) for line in lines) < 2000        # a 10^5-name state is not echoed


def test_diagnostics_report_the_counts(link, ros_node):
    diag = link['got']['diag']
    n0 = len(diag)
    wait_count(lambda: len(diag), n0 + 2, spin=spinner(ros_node, 0.1),
               what='two diagnostics reports')
    mine = [s for d in diag[n0:] for s in d.status if s.name.startswith(NODE)]
    assert mine
    v = {kv.key: kv.value for kv in mine[-1].values}
    assert {'received', 'published', 'skipped', 'dropped', 'queued', 'subscribers',
            'latency_ms_p50', 'latency_ms_p99'} <= set(v)
    assert int(v['received']) == int(v['published']) + int(v['skipped'])
    assert int(v['subscribers']) == 1                     # this test's node, on /lp/out
    assert int(v['skipped']) >= 4 and mine[-1].hardware_id == 'puma560'


# -- the simulator -------------------------------------------------------------------------------
def test_simulator_refuses_bad_parameters_and_keeps_its_clock(processes, caller, ros_node):
    node = '/sp/sim'
    processes('gravbal_sim', 'sim', ns='/sp', params={
        'robot': 'puma560', 'rate': 200.0, 'autostart': 'false', 'topic': '/sp/js',
        'wait_for_subscribers': 1})
    got = []
    sub = ros_node.create_subscription(JointState, '/sp/js', got.append, QOS)
    try:
        assert caller.wait(SetParameters, f'{node}/set_parameters')
        for name, v, why in [('rate', 0.0, 'rate'), ('rate', -5.0, 'rate'), ('rate', 1e9, 'rate'),
                             ('rate', 'fast', 'type'), ('robot', 'bogus', 'read-only'),
                             ('trajectory', 'bogus', 'unknown trajectory'),
                             ('trajectory', 'delta_table8_line', 'is for robot delta'),
                             ('speed_level', 'warp', 'speed level'), ('loop', 3, 'type'),
                             ('qos_depth', 1, 'read-only')]:
            r = set_param(caller, node, name, v)
            assert not r.successful and why in r.reason, (name, v, r.reason)
        assert set_param(caller, node, 'rate', 100.0).successful
        assert caller.call(Trigger, f'{node}/start').success
        wait_count(lambda: len(got), 50, spin=spinner(ros_node), what='50 states')
        caller.call(Trigger, f'{node}/stop')
    finally:
        ros_node.destroy_subscription(sub)
    stamps = [m.header.stamp.sec * 10 ** 9 + m.header.stamp.nanosec for m in got]
    assert len(stamps) >= 50
    assert set(np.diff(stamps)) == {10_000_000}         # 100 Hz: t0 + k / rate, no drift


def test_readme_lists_every_balancer_simulator_player_and_recorder_parameter():
    from pathlib import Path

    from gravbal_analysis.nodes.balancer_node import PARAMETERS as BALANCER
    from gravbal_analysis.nodes.parameters import markdown_table
    from gravbal_analysis.nodes.player_node import PARAMETERS as PLAYER
    from gravbal_analysis.nodes.recorder_node import PARAMETERS as RECORDER
    from gravbal_sim.sim_node import PARAMETERS as SIM
    text = (Path(__file__).resolve().parents[1] / 'README.md').read_text()
    for title, specs in (('### Balancer parameters', BALANCER), ('### Simulator parameters', SIM),
                         ('### Player parameters', PLAYER), ('### Recorder parameters', RECORDER)):
        table = text.split(title, 1)[1].split('\n###', 1)[0]
        rows = {line.split('|')[1].strip().strip('`'): line for line in table.splitlines()
                if line.startswith('| `')}
        assert set(rows) == {p.name for p in specs}, title
        for p in specs:
            assert ('| no |' in rows[p.name]) == p.read_only, p.name
    # the recorder's table is the generated one, row for row
    section = text.split('### Recorder parameters', 1)[1].split('\n###', 1)[0]
    table = markdown_table(RECORDER)
    assert table in section, f'update README.md, "Recorder parameters", to:\n{table}'

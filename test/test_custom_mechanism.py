"""A mechanism that exists only in the tests, through real nodes (issue 22 point 1).

The torsion spring of src/gravbal_analysis/test/torsion_mechanism.py (tau_j = -k (q_j - q0) at
the PUMA's elbow, k = -dg_j/dq_j at q_j = q0) is given to an analyser and a balancer as a plugin
(``mechanism_modules: [torsion_plugin]``, its directory on PYTHONPATH); no file of the package
knows it. Through /design_balancer, /evaluate_posture, /project_service_life, /sweep_designs (on
the analyser's embedded Dask cluster: its worker process imports the plugin too) and the
balancer's /balance_torque its residual equals g(q) + k (q_j - q0) = g(q) - tau(q) to 1e-9
of g, with g(q) from this test's own Pinocchio computeGeneralizedGravity calls.
"""
import os
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from rcl_interfaces.srv import GetParameters, SetParameters
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

from action_msgs.msg import GoalStatus
from gravbal_msgs.action import SweepDesigns
from gravbal_msgs.msg import BalanceTorque
from gravbal_msgs.srv import DesignBalancer, EvaluatePosture, ProjectServiceLife

from gravbal_analysis.analysis import sweep as sw
from gravbal_analysis.mechanisms import registry
from gravbal_analysis.nodes.client import ActionCaller, executable
from gravbal_analysis.robots.loader import load_robot

from waiting import exchange, run

PLUGIN_DIR = Path(__file__).resolve().parents[1] / 'src' / 'gravbal_analysis' / 'test'
NS = '/custom_mech'
NAME = 'torsion_spring'
Q0, J = 2.4, 2                      # the plugin's rest angle; joint_3
QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)


@pytest.fixture(scope='module')
def nodes(processes, caller, tmp_path_factory):
    old = os.environ.get('PYTHONPATH')
    os.environ['PYTHONPATH'] = os.pathsep.join(p for p in (str(PLUGIN_DIR), old) if p)
    try:
        analyser = processes('gravbal_analysis', 'analyser', ns=NS, params={
            'robots': ['puma560'], 'mechanism_modules': ['torsion_plugin'],
            'dask_workers': 1,            # the sweep runs on an embedded cluster's worker
            'output_dir': str(tmp_path_factory.mktemp('custom_mech'))})
        balancer = processes('gravbal_analysis', 'balancer', ns=NS, params={
            'robot': 'puma560', 'mechanism': NAME, 'mechanism_modules': ['torsion_plugin'],
            'topic': f'{NS}/joint_states', 'output_topic': f'{NS}/balance_torque'})
    finally:
        if old is None:
            os.environ.pop('PYTHONPATH')
        else:
            os.environ['PYTHONPATH'] = old
    assert caller.wait(EvaluatePosture, f'{NS}/evaluate_posture', 60.0), 'no analyser'
    return analyser, balancer


def model():
    return load_robot('puma560').model.model       # the arm's Pinocchio model


def gravity(Q):
    m = model()
    d = m.createData()
    return np.array([pin.computeGeneralizedGravity(m, d, np.asarray(q, float))
                     for q in np.atleast_2d(Q)])


def stiffness(h=1e-5):
    q = np.zeros((2, 3))
    q[:, J] = Q0 + h, Q0 - h
    g = gravity(q)[:, J]
    return -(g[0] - g[1]) / (2 * h)


def expected(Q, k, fraction=1.0):
    out = gravity(Q)
    out[:, J] += fraction * k * (np.atleast_2d(Q)[:, J] - Q0)
    return out


POSTURES = np.array([[0.0, -0.5, 2.5], [0.3, -0.2, 1.9], [-1.0, 0.1, 2.9], [0.5, -0.8, 2.2]])
SCALE = 60.0      # N m, about the PUMA's largest holding torque


def test_design_and_posture_through_the_analyser(nodes, caller):
    r = caller.call(DesignBalancer, f'{NS}/design_balancer', robot='puma560', mechanism=NAME)
    assert r.success, r.message
    params = dict(zip(r.parameter_names, r.parameter_values))
    assert params['physical.torsion_stiffness_1'] == pytest.approx(stiffness(), rel=1e-6)
    assert params['physical.torsion_rest_angle_1'] == Q0
    k = params['physical.torsion_stiffness_1']
    for q in POSTURES:
        p = caller.call(EvaluatePosture, f'{NS}/evaluate_posture', robot='puma560',
                        mechanism=NAME, position=q.tolist())
        assert p.success, p.message
        assert np.max(np.abs(np.array(p.residual_torque) - expected(q, k)[0])) <= 1e-9 * SCALE
        assert np.max(np.abs(np.array(p.gravity_torque) - gravity(q)[0])) <= 1e-9 * SCALE
    bad = caller.call(EvaluatePosture, f'{NS}/evaluate_posture', robot='puma560',
                      mechanism='spiral_spring', position=[0.0, 0.0, 0.0])
    assert not bad.success
    assert f'use one of {", ".join(registry.names() + (NAME,))}' in bad.message


def test_service_life_and_sweep_through_the_analyser(nodes, caller, ros_node):
    life = caller.call(ProjectServiceLife, f'{NS}/project_service_life', 120.0,
                       robot='puma560', mechanism=NAME, years=2.0)
    assert life.success, life.message
    assert list(life.year) == [1.0, 2.0]
    # no mass added, no pin loaded: each wearing joint carries the unbalanced weight
    ratios = life.message.split('wear ratios ')[1].split(';')[0].strip('[] ').split(',')
    assert [float(x) for x in ratios] == [1.0, 1.0], life.message
    r = caller.call(DesignBalancer, f'{NS}/design_balancer', robot='puma560', mechanism=NAME)
    k = dict(zip(r.parameter_names, r.parameter_values))['physical.torsion_stiffness_1']
    goal = ActionCaller(ros_node, SweepDesigns, f'{NS}/sweep_designs', dict(
        robot='puma560', mechanism=NAME, parameter_names=['stiffness_fraction_1'],
        lower=[0.0], upper=[1.0], steps=[3], service_years=0.0, output_name='torsion'))
    status, result = goal.result()
    goal.destroy()
    assert status == GoalStatus.STATUS_SUCCEEDED and result.success, result.message
    names, X, F, notes = sw.read_csv(result.result_path)
    assert names[0] == 'stiffness_fraction_1' and list(X[:, 0]) == [0.0, 0.5, 1.0]
    Q, _, _ = sw.sweep_postures(load_robot('puma560'))
    for x, f in zip(X[:, 0], F):
        res = expected(Q, k, x)
        assert f[0] == pytest.approx(np.sqrt(np.sum(res ** 2) / len(res)), rel=1e-9)
        assert f[1] == pytest.approx(np.max(np.abs(res)), rel=1e-9)


def test_the_plugin_gets_its_wear_ratio_parameter(nodes, caller):
    """mechanism_modules' mechanisms get a <mechanism>_wear_ratio parameter like the built-in
    ones: given, it replaces the joint-force model's ratios (here 1, 1) in the service life, and
    the maintenance interval is the horizon over the largest (12 / 3 = 4 years)."""
    name = f'{NS}/analyser'
    got = caller.call(GetParameters, f'{name}/get_parameters', names=[f'{NAME}_wear_ratio'])
    assert list(got.values[0].double_array_value) == []
    msg = Parameter(f'{NAME}_wear_ratio', value=[2.0, 3.0]).to_parameter_msg()
    (res,) = caller.call(SetParameters, f'{name}/set_parameters', parameters=[msg]).results
    assert res.successful, res.reason
    try:
        life = caller.call(ProjectServiceLife, f'{NS}/project_service_life', 120.0,
                           robot='puma560', mechanism=NAME, years=2.0)
        assert life.success, life.message
        assert life.maintenance_interval_years == pytest.approx(4.0, rel=1e-12)
        assert list(life.length_error) == pytest.approx(
            [r * 1e-3 * L * y / 12.0 for y in (1, 2) for r, L in zip((2.0, 3.0),
                                                                     (0.4318, 0.4331))],
            rel=1e-12)
        bad = Parameter(f'{NAME}_wear_ratio', value=[2.0]).to_parameter_msg()
        (res,) = caller.call(SetParameters, f'{name}/set_parameters', parameters=[bad]).results
        assert not res.successful and 'wear ratio override needs 2' in res.reason, res.reason
    finally:
        msg = Parameter(f'{NAME}_wear_ratio', Parameter.Type.DOUBLE_ARRAY,
                        []).to_parameter_msg()
        (res,) = caller.call(SetParameters, f'{name}/set_parameters', parameters=[msg]).results
        assert res.successful, res.reason


def test_balance_torque_of_the_balancer(nodes, caller, ros_node):
    r = caller.call(DesignBalancer, f'{NS}/design_balancer', robot='puma560', mechanism=NAME)
    k = dict(zip(r.parameter_names, r.parameter_values))['physical.torsion_stiffness_1']
    got = []
    sub = ros_node.create_subscription(BalanceTorque, f'{NS}/balance_torque', got.append, QOS)
    pub = ros_node.create_publisher(JointState, f'{NS}/joint_states', QOS)
    exchange(ros_node, pub, sub, [JointState(name=['joint_1', 'joint_2', 'joint_3'],
                                             position=q.tolist()) for q in POSTURES], got)
    ros_node.destroy_subscription(sub)
    ros_node.destroy_publisher(pub)
    assert all(m.mechanism == NAME for m in got)
    for m, q in zip(got, POSTURES):
        assert np.max(np.abs(np.array(m.residual_torque) - expected(q, k)[0])) <= 1e-9 * SCALE
        assert np.max(np.abs(np.array(m.gravity_torque) - gravity(q)[0])) <= 1e-9 * SCALE


@pytest.mark.parametrize('node', ['analyser', 'balancer'])
def test_a_module_that_does_not_import_stops_the_node_with_the_reason(node):
    cmd = executable('gravbal_analysis', node) + [
        '--ros-args', '-p', 'mechanism_modules:=[no_such_mechanism_module]']
    p = run(cmd, env=dict(os.environ), what=f'{node} with a module that does not import')
    assert p.returncode == 2, p.stderr
    assert "cannot import 'no_such_mechanism_module': ModuleNotFoundError" in p.stderr, p.stderr
    assert 'Traceback' not in p.stderr

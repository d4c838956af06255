"""Mechanisms mixed per joint through real nodes (issue 22 point 2): a counterweight on the
PUMA 560's shoulder and a spring on an auxiliary parallelogram at its elbow (and the reverse),
and a mixed UR5 from its URDF, through /design_balancer, /evaluate_posture,
/evaluate_workspace, /project_service_life, /sweep_designs and a balancer node's
/balance_torque, with the mechanism spelled "joint_2:counterweight,joint_3:parallelogram".

Every number is checked against src/gravbal_analysis/test/mixed_reference.py: the sizing from
Cheng's eqs. 3 and 9-11 by hand, and this test's own Pinocchio model of the mixed arm (the
unbalanced model plus that counterweight) with its own spring torques.
"""
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

from action_msgs.msg import GoalStatus
from gravbal_msgs.action import SweepDesigns
from gravbal_msgs.msg import BalanceTorque
from gravbal_msgs.srv import (DesignBalancer, EvaluatePosture, EvaluateWorkspace,
                              ProjectServiceLife)

from gravbal_analysis.analysis import sweep as sw
from gravbal_analysis.mechanisms import registry
from gravbal_analysis.nodes.client import ActionCaller
from gravbal_analysis.robots.loader import load_robot

from waiting import exchange

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'src/gravbal_analysis/test'))
from example_robots import urdf_path  # noqa: E402
from mixed_reference import (CW_PG, LC, LP, PG_CW, WC, by_hand,  # noqa: E402
                             mixed_model, spec_map, spring_torque, wear_ratios_by_hand)

NS = '/mixed_mech'
QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
UR5 = ('shoulder_lift_joint:counterweight,elbow_joint:parallelogram,'
       'wrist_1_joint:counterweight')
POSTURES = np.array([[0.0, -0.5, 2.5], [0.3, -0.2, 1.9], [-1.0, 0.1, 2.9], [0.5, -0.8, 2.2]])


@pytest.fixture(scope='module')
def nodes(processes, caller, tmp_path_factory):
    analyser = processes('gravbal_analysis', 'analyser', ns=NS, params={
        'robots': ['puma560', urdf_path('ur5')], 'dask_workers': 1,
        'output_dir': str(tmp_path_factory.mktemp('mixed_mech'))})
    balancer = processes('gravbal_analysis', 'balancer', ns=NS, params={
        'robot': 'puma560', 'mechanism': CW_PG,
        'topic': f'{NS}/joint_states', 'output_topic': f'{NS}/balance_torque'})
    assert caller.wait(EvaluatePosture, f'{NS}/evaluate_posture', 60.0), 'no analyser'
    return analyser, balancer


@pytest.fixture(scope='module')
def puma():
    return load_robot('puma560')


def gravity(model, Q):
    d = model.createData()
    return np.array([pin.computeGeneralizedGravity(model, d, np.asarray(q, float))
                     for q in np.atleast_2d(Q)])


def r_i(puma, spec, q):
    """Standing and fully balanced: sigma_min(J M_b^-1 L), M_b of this test's mixed model."""
    model, _ = mixed_model(puma, spec)
    M = pin.crba(model, model.createData(), np.asarray(q, float))
    M = np.triu(M) + np.triu(M, 1).T
    J = puma.terms(np.atleast_2d(q)).J[0]
    return np.linalg.svd(J @ np.linalg.solve(M, np.diag(puma.torque_limits)),
                         compute_uv=False)[-1]


@pytest.mark.parametrize('spec', [CW_PG, PG_CW])
def test_design_balancer_sizes_the_mixed_puma_by_eqs_3_and_9_to_11(nodes, caller, spec):
    r = caller.call(DesignBalancer, f'{NS}/design_balancer', robot='puma560', mechanism=spec)
    assert r.success, r.message
    assert list(r.balanced_joints) == ['joint_2', 'joint_3']
    p = dict(zip(r.parameter_names, r.parameter_values))
    for i, joint in enumerate(('joint_2', 'joint_3'), 1):
        kind, size, u = by_hand(spec_map(spec))[joint]
        if kind == 'counterweight':
            assert p[f'physical.counterweight_mass_{i}'] == pytest.approx(size, rel=1e-12)
            assert p[f'physical.counterweight_distance_{i}'] == pytest.approx(WC[i - 1])
        else:
            assert p[f'physical.spring_stiffness_{i}'] == pytest.approx(size, rel=1e-12)
            assert p[f'physical.spring_lp_{i}'] == LP[i - 1]
            assert p[f'physical.spring_lc_{i}'] == LC[i - 1]
    assert not any(n.startswith('thesis.') for n in p)


def test_evaluate_posture_of_the_mixed_puma_and_ur5(nodes, caller, puma):
    base = puma.model.model
    for q in POSTURES:
        r = caller.call(EvaluatePosture, f'{NS}/evaluate_posture', robot='puma560',
                        mechanism=CW_PG, position=q.tolist())
        assert r.success, r.message
        g = gravity(base, q)[0]
        scale = np.max(np.abs(g))
        assert np.max(np.abs(np.array(r.gravity_torque) - g)) <= 1e-9 * scale
        assert np.max(np.abs(np.array(r.residual_torque))) <= 1e-9 * scale
        assert np.max(np.abs(np.array(r.compensation_torque) - g)) <= 1e-9 * scale
        ri = r_i(puma, CW_PG, q)
        assert r.acceleration_radius_as_built == pytest.approx(ri, rel=1e-9)
        ro = r.acceleration_radius_unbalanced
        assert r.maneuverability_ratio == pytest.approx((ri - ro) / ro, rel=1e-9)
        for pure in ('counterweight', 'parallelogram'):     # neither pure design's
            p = caller.call(EvaluatePosture, f'{NS}/evaluate_posture', robot='puma560',
                            mechanism=pure, position=q.tolist())
            assert abs(p.acceleration_radius_as_built - ri) > 1e-3 * ri, pure
    # the UR5 from its URDF: its own Pinocchio gravity, held by the mixed design
    ur5 = pin.buildModelFromUrdf(urdf_path('ur5'))
    rng = np.random.default_rng(7)
    for q in rng.uniform(-2.5, 2.5, (3, 6)):
        r = caller.call(EvaluatePosture, f'{NS}/evaluate_posture', robot='ur5', mechanism=UR5,
                        position=q.tolist())
        assert r.success, r.message
        g = gravity(ur5, q)[0]
        scale = np.max(np.abs(g))
        assert np.max(np.abs(np.array(r.gravity_torque) - g)) <= 1e-9 * scale
        assert np.max(np.abs(np.array(r.residual_torque))) <= 1e-9 * scale
    d = caller.call(DesignBalancer, f'{NS}/design_balancer', robot='ur5', mechanism=UR5)
    assert d.success, d.message
    assert list(d.balanced_joints) == ['shoulder_lift_joint', 'elbow_joint', 'wrist_1_joint']


def test_evaluate_workspace_of_the_mixed_puma(nodes, caller, puma):
    lower, upper = [-0.5, 2.0], [0.0, 2.5]
    w = caller.call(EvaluateWorkspace, f'{NS}/evaluate_workspace', 120.0, robot='puma560',
                    mechanism=CW_PG, lower=lower, upper=upper, samples=[2, 2])
    assert w.success, w.message
    grid = [(a, b) for a in (lower[0], upper[0])       # row-major, the last axis fastest
            for b in (lower[1], upper[1])]
    want = [r_i(puma, CW_PG, [0.0, a, b]) for a, b in grid]
    assert list(w.acceleration_radius) == pytest.approx(want, rel=1e-9)
    ro = np.array(w.acceleration_radius_unbalanced)
    assert w.maneuverability_ratio_mean == pytest.approx(np.mean((np.array(want) - ro) / ro),
                                                         rel=1e-9)


def test_project_service_life_of_the_mixed_puma(nodes, caller, puma):
    """Pin 2 (a2) carries (23.45 + cm_1) g, no spring; pin 3 (d4) |W_3 + F_s| + |F_s| with the
    elbow spring's force, averaged over the 41 x 41 default region; 1/1000 of a link's length
    is worn in 12 / ratio years."""
    a2, d4 = wear_ratios_by_hand(puma, CW_PG)
    life = caller.call(ProjectServiceLife, f'{NS}/project_service_life', 300.0,
                       robot='puma560', mechanism=CW_PG, years=12.0)
    assert life.success, life.message
    ratios = life.message.split('wear ratios ')[1].split(';')[0].strip('[] ').split(',')
    assert [float(x) for x in ratios] == pytest.approx([a2, d4], rel=1e-3), life.message
    assert life.maintenance_interval_years == pytest.approx(12.0 / max(a2, d4), rel=1e-9)
    assert list(life.year) == [float(y) for y in range(1, 13)]
    want = [r * 1e-3 * L * y / 12.0 for y in range(1, 13) for r, L in
            zip((a2, d4), (0.4318, 0.4331))]
    assert list(life.length_error) == pytest.approx(want, rel=1e-9)
    first = int(np.ceil(12.0 / max(a2, d4)))          # the worn link passes 1/1000: year 7
    assert 0 < life.failure_year <= first and not life.acceptable[first - 1]


def test_sweep_of_the_mixed_puma(nodes, caller, ros_node, puma):
    """Half the shoulder counterweight leaves g of the arm with cm_1 / 2 minus g of the arm
    with cm_1 (the elbow spring still holds the forearm): its RMS and largest torque."""
    goal = ActionCaller(ros_node, SweepDesigns, f'{NS}/sweep_designs', dict(
        robot='puma560', mechanism=CW_PG, parameter_names=['mass_fraction_1'],
        lower=[0.5], upper=[1.0], steps=[2], service_years=0.0, output_name='mixed'))
    status, result = goal.result()
    goal.destroy()
    assert status == GoalStatus.STATUS_SUCCEEDED and result.success, result.message
    names, X, F, notes = sw.read_csv(result.result_path)
    assert names == ('mass_fraction_1', 'stiffness_fraction_2', 'distance_1', 'lp_2', 'lc_2')
    assert list(X[:, 0]) == [0.5, 1.0]
    Q, _, _ = sw.sweep_postures(puma)
    model, _ = mixed_model(puma, CW_PG)
    _, cm1, u = by_hand(spec_map(CW_PG))['joint_2']
    half = pin.Model(model)
    jid = model.getJointId('joint_2')
    half.inertias[jid] = half.inertias[jid] + pin.Inertia(-0.5 * cm1, WC[0] * u,
                                                          np.zeros((3, 3)))
    res = gravity(half, Q) - gravity(model, Q)
    assert F[0, 0] == pytest.approx(np.sqrt(np.sum(res ** 2) / len(res)), rel=1e-9)
    assert F[0, 1] == pytest.approx(np.max(np.abs(res)), rel=1e-9)
    assert F[1, 0] <= 1e-9 and F[1, 1] <= 1e-9                        # the full design
    assert F[0, 6] == pytest.approx(0.5 * cm1, rel=1e-12)              # added mass
    assert F[1, 6] == pytest.approx(cm1, rel=1e-12)


def test_balance_torque_of_a_mixed_balancer(nodes, caller, ros_node, puma):
    """Standing: residual 0, compensation g. Moving (velocity and effort): the balanced arm's
    inverse dynamics of the unbalanced arm's forward dynamics of the effort, M_b qdd + c_b
    (its standing residual is 0), with this test's mixed model."""
    base = puma.model.model
    model, springs = mixed_model(puma, CW_PG)
    rng = np.random.default_rng(11)
    states = [(q, None, None) for q in POSTURES]
    for q in POSTURES:
        v = rng.normal(size=3)
        tau = pin.rnea(base, base.createData(), q, v, rng.normal(size=3))
        states.append((q, v, tau))
    msgs = []
    for q, v, tau in states:
        msg = JointState(name=['joint_1', 'joint_2', 'joint_3'], position=q.tolist())
        if v is not None:
            msg.velocity, msg.effort = v.tolist(), tau.tolist()
        msgs.append(msg)
    got = []
    sub = ros_node.create_subscription(BalanceTorque, f'{NS}/balance_torque', got.append, QOS)
    pub = ros_node.create_publisher(JointState, f'{NS}/joint_states', QOS)
    exchange(ros_node, pub, sub, msgs, got)
    ros_node.destroy_subscription(sub)
    ros_node.destroy_publisher(pub)
    assert all(m.mechanism == CW_PG for m in got)
    for m, (q, v, tau) in zip(got, states):
        g = gravity(base, q)[0]
        scale = 60.0                          # N m, about the PUMA's largest holding torque
        assert np.max(np.abs(np.array(m.gravity_torque) - g)) <= 1e-9 * scale
        assert np.max(np.abs(np.array(m.compensation_torque) - g)) <= 1e-9 * scale
        if v is None:
            assert np.max(np.abs(np.array(m.residual_torque))) <= 1e-9 * scale
            continue
        qdd = pin.aba(base, base.createData(), q, v, tau)
        want = pin.rnea(model, model.createData(), q, v, qdd) - spring_torque(model, springs, q)
        assert np.max(np.abs(np.array(m.residual_torque) - want)) <= 1e-9 * scale


def test_bad_specs_are_refused_with_the_known_names(nodes, caller):
    cases = {'joint_9:counterweight': 'its joints are joint_1, joint_2, joint_3',
             'joint_2:spiral,joint_3:parallelogram':
                 f"unknown mechanism 'spiral' at 'joint_2' for puma560: use one of "
                 f'{", ".join(registry.sized())}',
             'spiral': f'use one of {", ".join(registry.names())}',
             'joint_2:counterweight': 'moves with joint_3, not balanced'}
    for spec, words in cases.items():
        for srv, fields in ((EvaluatePosture, dict(position=[0.0, 0.0, 0.0])),
                            (DesignBalancer, {}), (ProjectServiceLife, dict(years=2.0))):
            name = {EvaluatePosture: 'evaluate_posture', DesignBalancer: 'design_balancer',
                    ProjectServiceLife: 'project_service_life'}[srv]
            r = caller.call(srv, f'{NS}/{name}', robot='puma560', mechanism=spec, **fields)
            assert not r.success and words in r.message, (spec, name, r.message)
    r = caller.call(EvaluatePosture, f'{NS}/evaluate_posture', robot='puma560',
                    mechanism=CW_PG, position=[0.0, -0.5, 2.5])
    assert r.success, 'the analyser serves on after the refusals'

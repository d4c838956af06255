"""A mechanism that exists only in this test gets through the core (issue 22 point 1).

The mechanism: a torsion spring at one joint j, generalised force tau_j = -k (q_j - q0) (energy
k/2 (q_j - q0)^2), sized by a simple rule: k = -dg_j/dq_j at the reference posture (q_j = q0,
the other joints at 0), g(q) the gravity torque (the holding torque, Pinocchio's
computeGeneralizedGravity), so that the residual g(q) - tau = g(q) + k (q_j - q0) has zero
slope in q_j there. It is registered here, only here, and goes through design_parameters,
evaluate_posture (Analyzer.report), the live stream (live/stream.py), a sweep and the
service-life projection with no other file changed; in each its residual equals
g(q) + k (q_j - q0) = g(q) - tau(q) to 1e-9, g from this test's own Pinocchio calls on a fresh
Data of the arm's model (and, for the URDF arm, on a model built from the URDF file here).

Also: every list of mechanism names follows the registry, and a name that is not registered
is refused with the list of known ones.
"""
from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from example_robots import FullModel, urdf_path

from gravbal_analysis.analysis import requests, sweep
from gravbal_analysis.core.errors import RequestError
from gravbal_analysis.live.stream import BalanceStream
from gravbal_analysis.mechanisms import registry
from gravbal_analysis.mechanisms.element import Mechanism

from torsion_mechanism import NAME, TorsionMechanism


@pytest.fixture
def torsion():
    registry.register(TorsionMechanism)
    try:
        yield TorsionMechanism
    finally:
        registry.unregister(NAME)
    assert NAME not in registry.names()


def pin_gravity(model, Q):
    """g(q) of every posture from Pinocchio itself, on a Data of its own."""
    data = model.createData()
    return np.array([pin.computeGeneralizedGravity(model, data, np.asarray(q, float))
                     for q in np.atleast_2d(Q)])


def expected(model, Q, joint_index, k, q0, fraction=1.0):
    """g(q) - tau(q) = g(q) + k (q_j - q0)."""
    Q = np.atleast_2d(np.asarray(Q, float))
    out = pin_gravity(model, Q)
    out[:, joint_index] += fraction * k * (Q[:, joint_index] - q0)
    return out


def _stiffness(model, j, q0, h=1e-5):
    """The sizing rule from Pinocchio directly: k = -dg_j/dq_j at q_j = q0, others 0."""
    q = np.zeros((2, model.nq))
    q[:, j] = q0 + h, q0 - h
    g = pin_gravity(model, q)[:, j]
    return -(g[0] - g[1]) / (2 * h)


def _close(a, b, scale):
    a, b = np.asarray(a, float), np.asarray(b, float)
    assert a.shape == b.shape
    assert np.max(np.abs(a - b)) <= 1e-9 * scale, np.max(np.abs(a - b))


def test_a_registered_mechanism_gets_through_the_core(torsion, rng=np.random.default_rng(7)):
    ans = requests.Analyzers()
    assert ans.load('puma560', requests.make_analyzer) is None
    an = ans['puma560']
    robot = an.robot
    model = robot.model.model                   # the arm's Pinocchio model, a Data of our own
    assert NAME in robot.mechanisms
    j, q0 = 2, TorsionMechanism.Q0              # joint_3
    k = _stiffness(model, j, q0)
    assert k != 0.0
    Q = rng.uniform([-1.0, -0.8, 1.9], [1.0, 0.2, 2.9], (20, 3))
    scale = float(np.max(np.abs(pin_gravity(model, Q))))

    # design_parameters (/design_balancer's core)
    params = {n: (v, u) for n, v, u in requests.design_parameters(ans, 'puma560', NAME)}
    assert params['physical.torsion_stiffness_1'][0] == pytest.approx(k, rel=1e-6)
    assert params['physical.torsion_rest_angle_1'] == (q0, 'rad')
    assert requests.balanced_joints(ans, 'puma560', NAME) == (['joint_3'], [])   # (joints, notes)
    k_used = params['physical.torsion_stiffness_1'][0]

    # evaluate_posture (the Analyzer), standing and moving
    for i, q in enumerate(Q):
        r = requests.evaluate_posture(ans, 'puma560', NAME, q.tolist(),
                                      [0.3, -0.2, 0.1] if i % 2 else [])
        _close(r.residual_torque, expected(model, q, j, k_used, q0)[0], scale)
        _close(r.gravity_torque, pin_gravity(model, q)[0], scale)
        assert r.mechanism == NAME and np.isfinite(r.acceleration_radius)
    # the balanced robot's energy: gravity plus k/2 (q_j - q0)^2, its force -dV/dq
    bal = robot.balanced(NAME)
    h = 1e-6
    E = np.eye(3) * h
    for q in Q[:3]:
        fd = [(bal.potential_energy(q + e)[0] - bal.potential_energy(q - e)[0]) / (2 * h)
              for e in E]
        _close(fd, expected(model, q, j, k_used, q0)[0], 1e-6 / 1e-9 * scale)   # FD error

    # the live stream: standing residuals, and moving ones against Pinocchio's RNEA - tau
    st = BalanceStream(robot, NAME)
    b = st.evaluate_batch(Q)
    assert b.ok.all()
    _close(b.standing, expected(model, Q, j, k_used, q0), scale)
    _close(b.compensation, pin_gravity(model, Q) - expected(model, Q, j, k_used, q0), scale)
    V = rng.normal(0.0, 0.5, Q.shape)
    A = rng.normal(0.0, 1.0, Q.shape)
    data = model.createData()
    T = np.array([pin.rnea(model, data, q, v, a) for q, v, a in zip(Q, V, A)])
    b = st.evaluate_batch(Q, V, T)
    assert b.ok.all() and b.moving.all()
    _close(b.residual, T - pin_gravity(model, Q) + expected(model, Q, j, k_used, q0), scale)

    # a sweep: the design grid of its parameters and the designs' residual objectives
    names, designs = sweep.design_grid(robot.sweep_parameters(NAME))
    assert list(names) == ['stiffness_fraction_1', 'rest_angle_1'] and len(designs) == 3
    Qs, _, _ = sweep.sweep_postures(robot)
    for f in (1.0, 0.5, 0.0):
        obj, note = sweep.evaluate_design(an, NAME, {'stiffness_fraction_1': f}, 0.0)
        res = expected(model, Qs, j, k_used, q0, f)
        assert obj[0] == pytest.approx(np.sqrt(np.sum(res ** 2) / len(res)), rel=1e-9)
        assert obj[1] == pytest.approx(np.max(np.abs(res)), rel=1e-9)
        assert obj[6] == 0.0                       # no mass added

    # the service-life projection: the torsion spring adds no mass and loads no pin, so each
    # wearing joint carries the unbalanced arm's weight (wear ratio 1); the arm it ages is the
    # balanced robot above
    life = requests.project_life(ans, 'puma560', NAME, 2.0)
    assert life.mechanism == NAME and life.years == [1.0, 2.0]
    assert life.wear_ratios == pytest.approx([1.0, 1.0], rel=1e-12)
    assert np.isfinite(life.mr_w) and all(np.isfinite(life.deterioration_rate_mean))
    _close(an.balanced(NAME).residual_torque(Qs), expected(model, Qs, j, k_used, q0), scale)
    none = requests.project_life(ans, 'puma560', 'none', 2.0)
    assert life.mr_w != none.mr_w                  # the spring changes the arm's radii


def test_a_registered_mechanism_on_a_urdf_arm(torsion, rng=np.random.default_rng(8)):
    """The same on the UR5 from its URDF, g from a Pinocchio model built here from the file."""
    an = requests.make_analyzer(urdf_path('ur5'))
    robot = an.robot
    full = FullModel(urdf_path('ur5'), robot.joint_names, robot.model.model.frames[
        robot.model.end_frame].name)
    joint = TorsionMechanism._joint(robot.model)
    j = robot.joint_names.index(joint)
    q0 = TorsionMechanism.Q0
    (_, k, _), (_, q0_used, _) = robot.design_parameters(NAME)
    assert q0_used == q0
    lo, hi = np.clip(robot.position_limits[0], -3, 3), np.clip(robot.position_limits[1], -3, 3)
    Q = rng.uniform(lo, hi, (15, robot.nq))
    g = np.array([full.gravity(q) for q in Q])
    want = g.copy()
    want[:, j] += k * (Q[:, j] - q0)
    scale = float(np.max(np.abs(g)))
    # the sizing rule from the file's own model
    h = 1e-5
    qa, qb = np.zeros(robot.nq), np.zeros(robot.nq)
    qa[j], qb[j] = q0 + h, q0 - h
    assert k == pytest.approx(-(full.gravity(qa)[j] - full.gravity(qb)[j]) / (2 * h),
                              rel=1e-5, abs=1e-9 * scale)
    for q, w in zip(Q[:5], want):
        _close(an.report(NAME, q.tolist()).residual_torque, w, scale)
    b = BalanceStream(robot, NAME).evaluate_batch(Q)
    assert b.ok.all()
    _close(b.standing, want, scale)


def test_the_lists_of_names_follow_the_registry(torsion):
    from gravbal_analysis.robots.loader import load_robot
    robot = load_robot('puma560')
    assert robot.mechanisms == ('none',) + registry.BUILTIN + (NAME,)
    assert registry.sized() == registry.BUILTIN + (NAME,)
    with pytest.raises(RequestError, match=f'use one of {", ".join(registry.names())}$'):
        robot.balanced('spiral_spring')
    # a mechanism that sizes its own joints is not mixed per joint with others
    with pytest.raises(RequestError, match=f'the {NAME} cannot be fitted per joint'):
        robot.balanced(f'joint_2:counterweight,joint_3:{NAME}')
    with pytest.raises(RequestError, match=f"unknown mechanism 'spiral' at 'joint_3' for "
                       f'puma560: use one of {", ".join(registry.sized())}$'):
        robot.balanced('joint_2:counterweight,joint_3:spiral')


def test_an_unknown_name_is_refused_with_the_known_ones():
    from gravbal_analysis.robots.loader import load_robot
    assert NAME not in registry.names()
    robot = load_robot('puma560')
    for call in (lambda: robot.balanced(NAME), lambda: robot.sweep_parameters(NAME),
                 lambda: robot.design_parameters(NAME)):
        with pytest.raises(RequestError, match='unknown mechanism .*use one of '
                           f'{", ".join(registry.names())}$'):
            call()
    # a description's balancing section of a mechanism nobody registered is refused at load
    from gravbal_analysis.models.urdf import load_urdf
    desc = load_urdf(urdf_path('puma560'))
    desc.balancing['spiral_spring'] = {'k': 1.0}
    from gravbal_analysis.robots.serial import UrdfRobot
    with pytest.raises(RequestError, match="unknown mechanism 'spiral_spring'.*use one of "
                       f'{", ".join(registry.sized())}$'):
        UrdfRobot(desc)


def test_register_refuses_a_taken_or_reserved_name():
    class Other(Mechanism):
        name = 'counterweight'
    with pytest.raises(ValueError, match='already registered'):
        registry.register(Other)
    Other.name = 'none'
    with pytest.raises(ValueError, match='a name other than'):
        registry.register(Other)
    assert registry.names() == ('none',) + registry.BUILTIN

"""The Delta's batched terms (models.delta: one pass, in Python floats up to ROWS_MAX postures,
numpy beyond) and the live stream built on them give, on trajectory and random workspace states
at every batch size, what the model's public methods give one posture at a time (forward
kinematics, jacobian, mass_matrix, static_torque, jdqd, velocity_torque: the composition the
terms were first written as) to 1e-12 relative; the holding torque also matches central
differences of the potential energy."""
import struct

import numpy as np
import pytest

from gravbal_analysis.live import cdr
from gravbal_analysis.live.stream import BalanceStream
from gravbal_analysis.mechanisms.pantograph import line_circle_trajectory
from gravbal_analysis.models.delta import ROWS_MAX, SingularPostureError, UnreachableError
from gravbal_analysis.robots.loader import load_robot

REL = 1e-12
FIELDS = ('M', 'nle', 'g', 'J', 'jdqd')


@pytest.fixture(scope='module')
def robot():
    return load_robot('delta')


@pytest.fixture(scope='module')
def motion(robot):
    """(theta, thd, thdd) of 150 samples of the fastest Table 2 trajectory and 150 random
    workspace states (random velocities and accelerations), shuffled together."""
    rng = np.random.default_rng(20260218)
    tr = line_circle_trajectory(robot.desc.trajectory, 4.13, 1.57)
    th, thd, thdd = robot.joint_motion(tr.P, tr.Pd, tr.Pdd)
    k = np.linspace(0, len(th) - 1, 150).astype(int)
    n = 150
    r = 0.7 * np.sqrt(rng.uniform(0, 1, n))
    a = rng.uniform(-np.pi, np.pi, n)
    P = np.stack([r * np.cos(a), r * np.sin(a), rng.uniform(-1.3, -0.7, n)], axis=1)
    Q = np.concatenate((th[k], robot.model.inverse_kinematics(P)))
    V = np.concatenate((thd[k], rng.uniform(-3, 3, (n, 3))))
    A = np.concatenate((thdd[k], rng.uniform(-20, 20, (n, 3))))
    idx = rng.permutation(len(Q))
    return Q[idx], V[idx], A[idx]


def reference_terms(model, q, v):
    """One posture through the public methods (N = 1 each)."""
    q = q[None]
    P = model.forward_kinematics(q)
    J = model.jacobian(q, P)
    g = model.static_torque(q, P)
    if v is None:
        return dict(M=model.mass_matrix(q, P, J=J)[0], g=g[0], nle=g[0], J=J[0],
                    jdqd=np.zeros(3))
    jd = model.jdqd(q, v[None], P, J)
    return dict(M=model.mass_matrix(q, P, J=J)[0], g=g[0], J=J[0], jdqd=jd[0],
                nle=(g + model.velocity_torque(q, v[None], P, J, jd))[0])


def close(a, b, rel=REL):
    """|a - b| <= rel max |b| (the row's scale; exact when b is 0)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    return np.max(np.abs(a - b)) <= rel * np.max(np.abs(b))


@pytest.mark.parametrize('moving', [True, False])
def test_terms_match_the_public_methods_at_every_batch_size(robot, motion, moving):
    model = robot.model
    Q, V, _ = motion
    V = V if moving else None
    ref = [reference_terms(model, Q[k], None if V is None else V[k]) for k in range(len(Q))]
    for size in sorted({1, 2, 3, ROWS_MAX, ROWS_MAX + 1, 100}):
        for j in range(0, len(Q), size):
            t = model.terms(Q[j:j + size], None if V is None else V[j:j + size])
            for i in range(len(t.g)):
                for f in FIELDS:
                    assert close(getattr(t, f)[i], ref[j + i][f]), (size, j + i, f)
    # the two implementations agree with each other on the whole set too
    a, b = model._terms_rows(Q, V), model._terms_batch(Q, V)
    for f in FIELDS:
        assert all(close(x, y) for x, y in zip(getattr(a, f), getattr(b, f))), f


def test_holding_torque_is_the_gradient_of_the_potential_energy(robot, motion):
    model = robot.model
    Q = motion[0][:40]
    h = 1e-6
    for size in (1, 2, 3, 40):
        g = np.concatenate([model.terms(Q[j:j + size]).g for j in range(0, len(Q), size)])
        fd = np.stack([(model.potential_energy(Q + h * e) - model.potential_energy(Q - h * e))
                       / (2 * h) for e in np.eye(3)], axis=1)
        assert np.allclose(g, fd, rtol=1e-6, atol=1e-6 * np.abs(g).max())


def expected(robot, mechanism, q, v, tau, moving):
    """The stream's torques of one state from the reference terms: qdd = M^-1 (tau - c - g),
    residual = M qdd + c + g - J^T (0, 0, F) (live.stream's module doc)."""
    F = robot.balanced(mechanism).F
    t = reference_terms(robot.model, q, v if moving else None)
    standing = t['g'] - t['J'][2] * F
    residual = standing
    if moving:
        qdd = np.linalg.solve(t['M'], tau - t['nle'])
        residual = t['M'] @ qdd + t['nle'] - t['J'][2] * F
    return t['g'], t['g'] - standing, residual, standing


@pytest.mark.parametrize('mechanism', ['pantograph', 'none'])
@pytest.mark.parametrize('acceleration', ['effort', 'none'])
def test_stream_matches_the_reference_at_every_batch_size(robot, motion, mechanism,
                                                          acceleration):
    Q, V, A = motion
    T = robot.inverse_dynamics(Q, V, A)
    moving = np.arange(len(Q)) % 5 != 0                        # every fifth state standing
    want = [expected(robot, mechanism, Q[k], V[k], T[k], moving[k] and acceleration == 'effort')
            for k in range(len(Q))]
    stream = BalanceStream(robot, mechanism, acceleration=acceleration)
    rows = cdr.encode_joint_states(robot.joint_names, '', Q, V, T)
    datas = [cdr.ENCAPSULATION + struct.pack('<iI', 1, k) + r for k, r in enumerate(rows)]
    for size in (1, 2, 3, 100):
        for j in range(0, len(Q), size):
            b = stream.evaluate_batch(Q[j:j + size], V[j:j + size], T[j:j + size],
                                      moving[j:j + size])
            assert b.ok.all(), b.reasons
            out = stream.balance_raw(datas[j:j + size])
            assert out.rows == list(range(len(b.ok))) and not out.skipped
            for i in range(len(b.ok)):
                g, comp, res, standing = want[j + i]
                assert close(b.gravity[i], g) and close(b.compensation[i], comp)
                assert close(b.residual[i], res) and close(b.standing[i], standing)
                assert close(out.standing[i], standing)
                if mechanism == 'none':
                    assert np.all(b.compensation[i] == 0.0)


def test_bad_postures_raise_the_same_errors_in_small_and_large_batches(robot, motion):
    model = robot.model
    Q = motion[0][:120].copy()
    Q[1] = [np.pi, 0.0, 0.0]                                   # cannot be assembled
    for size in (2, 3, 120):
        with pytest.raises(UnreachableError, match='cannot be assembled'):
            model.terms(Q[:size])
    th = np.arccos(-0.15 / 0.75)                                # every S_i on the base axis
    Q[1] = [th, th, th]
    for size in (2, 120):
        with pytest.raises(SingularPostureError, match='parallel singularity'):
            model.terms(Q[:size])
    z = -np.sqrt((0.75 + 0.95) ** 2 - 0.15 ** 2)                # every leg stretched
    Q[1] = np.arctan2(-z, -0.15)
    for size in (2, 120):
        with pytest.raises(SingularPostureError, match='serial singularity'):
            model.terms(Q[:size])

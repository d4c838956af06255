"""The live stream on the Delta's terms (models.delta): on trajectory and random workspace
states, at every batch size, the stream's gravity, compensation, residual and standing torques
are the composition of the model's terms for one state (qdd = M^-1 (tau - c - g), residual =
M qdd + c + g - J^T (0, 0, F), live.stream's module doc) to 1e-12 relative. The terms
themselves are checked against finite differences in test_delta_kernels."""
import struct

import numpy as np
import pytest

from gravbal_analysis.live import cdr
from gravbal_analysis.live.stream import BalanceStream
from gravbal_analysis.mechanisms.pantograph import line_circle_trajectory
from gravbal_analysis.robots.loader import load_robot

REL = 1e-12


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
    """The model's terms of one posture, as a dict of rows."""
    t = model.terms(q[None], None if v is None else v[None])
    return {f: getattr(t, f)[0] for f in ('M', 'nle', 'g', 'J', 'jdqd')}


def close(a, b, rel=REL):
    """|a - b| <= rel max |b| (the row's scale; exact when b is 0)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    return np.max(np.abs(a - b)) <= rel * np.max(np.abs(b))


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

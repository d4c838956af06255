"""Generalized weight (Mahjoub 1990 ch. 3) and generalized gravitational acceleration (ch. 5),
against closed forms written out here, line integrals of the field, and the acceleration radius's
shift for the parallel-drive arm and the PUMA 560."""
import numpy as np
import pytest

from gravbal_analysis.analysis.generalized_weight import (
    generalized_gravitational_acceleration, generalized_inertia_tensor, generalized_weight)
from gravbal_analysis.models.description import load_description
from gravbal_analysis.models.parallel_drive import ParallelDriveModel

from conftest import random_postures

G0 = 9.81
L1, L2 = 0.50, 0.70
ROWS = (0, 2)
#: (A1, A2) in kg m from the issue's closed form A1 = m1 h1 + (m2 + mp) L1, A2 = m2 h2 + mp L2
#: with the printed masses (mp = 0)
CLOSED = {'mahjoub_fig3_4': (20.0 * 0.15 + 15.0 * L1, 15.0 * 0.30),
          'mahjoub_fig6_1': (20.0 * -0.20 + 8.0 * L1, 8.0 * 0.30)}


def model(name, payload=None):
    return ParallelDriveModel(load_description(name), payload)


def branch_postures(rng, n, margin=0.15):
    th1 = rng.uniform(-np.pi, np.pi, n)
    return np.stack([th1, th1 - rng.uniform(margin, np.pi - margin, n)], axis=1)


def closed_form_weight(Q, A1, A2):
    """W = -J^-T dU/dq with U = g0 (A1 s1 + A2 s2) and J of eq. 4.12, (N, 2) as (x, z)."""
    s, c = np.sin(Q), np.cos(Q)
    out = []
    for (s1, s2), (c1, c2) in zip(s, c):
        J = np.array([[-L1 * s1, -L2 * s2], [L1 * c1, L2 * c2]])
        out.append(-np.linalg.solve(J.T, G0 * np.array([A1 * c1, A2 * c2])))
    return np.array(out)


@pytest.fixture
def rng():
    return np.random.default_rng(3_1990)


def test_generalized_weight_equals_the_closed_form(rng):
    """fig3_4 and fig6_1: W = -J^-T dU/dq from the closed-form U, to 1e-9 relative, and
    Mahjoub's eq. 3.8 (printed form, x1 = x, x2 = z); 0 out of the plane."""
    for name, (A1, A2) in CLOSED.items():
        m = model(name)
        Q = branch_postures(rng, 200)
        t = m.terms(Q)
        W, singular = generalized_weight(t.J, t.g, rows=ROWS)
        assert not singular.any()
        ref = closed_form_weight(Q, A1, A2)
        assert np.all(W[:, 1] == 0.0)
        scale = np.linalg.norm(ref, axis=1)
        assert np.max(np.linalg.norm(W[:, ROWS] - ref, axis=1) / scale) < 1e-9
        t1, t2 = np.tan(Q[:, 0]), np.tan(Q[:, 1])
        ok = (np.abs(np.cos(Q)) > 0.05).all(axis=1)      # eq. 3.8 is written with tangents
        W1 = G0 * (A1 / L1 - A2 / L2) / (t1 - t2)
        W2 = -G0 * (A2 / L2 * t1 - A1 / L1 * t2) / (t1 - t2)
        assert np.allclose(np.stack([W1, W2], 1)[ok], W[ok][:, ROWS], rtol=1e-9,
                           atol=1e-9 * scale[ok, None])


def test_generalized_weight_with_a_mechanism_is_the_residual_field(rng):
    """A mechanism enters as a different static torque: a counterweight that makes link 1's
    first moment zero leaves the field of a lighter arm (A1 -> 0), and full balance W = 0."""
    m = model('mahjoub_fig3_4')
    Q = branch_postures(rng, 50)
    t = m.terms(Q)
    tau_cw = G0 * m.A1 * np.stack([np.cos(Q[:, 0]), np.zeros(len(Q))], 1)
    W, _ = generalized_weight(t.J, t.g - tau_cw, rows=ROWS)
    assert np.allclose(W[:, ROWS], closed_form_weight(Q, 0.0, m.A2), rtol=1e-9, atol=1e-9)
    W0, _ = generalized_weight(t.J, np.zeros_like(t.g), rows=ROWS)
    assert np.all(W0 == 0.0)


def _weight_at(m, P):
    """W at Cartesian points P (N, 2) = (x, z), through the inverse kinematics."""
    Q = m.inverse_kinematics(P)
    t = m.terms(Q)
    W, singular = generalized_weight(t.J, t.g, rows=ROWS)
    assert not singular.any()
    return W[:, ROWS], Q


def test_the_field_is_conservative():
    """Sec. 3.4: the line integral of W along closed loops in the work volume vanishes, and
    along open paths it is minus the potential difference (W = -grad U)."""
    for name, (A1, A2) in CLOSED.items():
        m = model(name)
        # closed loops: circles inside the annulus 0.2 < |p| < 1.2 (trapezoid rule, periodic)
        for centre, radius in (((0.6, 0.3), 0.25), ((-0.3, -0.5), 0.3), ((0.0, 0.75), 0.2)):
            s = np.linspace(0.0, 2 * np.pi, 2000, endpoint=False)
            P = np.array(centre) + radius * np.stack([np.cos(s), np.sin(s)], 1)
            dP = radius * np.stack([-np.sin(s), np.cos(s)], 1)
            W, _ = _weight_at(m, P)
            work = np.sum(np.einsum('ki,ki->k', W, dP)) * (2 * np.pi / len(s))
            scale = np.sum(np.linalg.norm(W, axis=1) * radius) * (2 * np.pi / len(s))
            assert abs(work) < 1e-10 * scale
        # open path: a curve from a to b (Gauss-Legendre), against U from the closed form
        x, wts = np.polynomial.legendre.leggauss(200)
        s = 0.5 * (x + 1.0)
        P = np.stack([0.9 - 1.4 * s, 0.2 - 0.6 * s + 0.7 * np.sin(np.pi * s)], 1)   # in 0.2..1.2
        dP = np.stack([-1.4 + 0 * s, -0.6 + 0.7 * np.pi * np.cos(np.pi * s)], 1)
        W, _ = _weight_at(m, P)
        work = 0.5 * np.sum(wts * np.einsum('ki,ki->k', W, dP))
        Qab = m.inverse_kinematics(np.array([[0.9, 0.2], [-0.5, -0.4]]))
        U = G0 * (A1 * np.sin(Qab[:, 0]) + A2 * np.sin(Qab[:, 1]))
        assert work == pytest.approx(-(U[1] - U[0]), rel=1e-9)


def test_redundant_arm_gets_the_minimum_norm_least_squares_weight(rng):
    """n > m: no exact end-point equivalent; W solves the normal equations J (J^T W + g) = 0,
    and with J = [J_sq, 0-column] the square arm's W."""
    J = rng.normal(size=(20, 3, 5))
    g = rng.normal(size=(20, 5))
    W, singular = generalized_weight(J, g)
    assert not singular.any()
    assert np.allclose(np.einsum('kij,kj->ki', J, np.einsum('kji,kj->ki', J, W) + g), 0.0,
                       atol=1e-12)
    Jsq = J[:, :, :3]
    Wsq, _ = generalized_weight(np.concatenate([Jsq, np.zeros((20, 3, 1))], axis=2),
                                np.concatenate([g[:, :3], np.zeros((20, 1))], axis=1))
    ref = -np.linalg.solve(np.swapaxes(Jsq, 1, 2), g[:, :3, None])[..., 0]
    assert np.allclose(Wsq, ref, rtol=1e-10)
    with pytest.raises(ValueError, match='rows'):
        generalized_weight(J[:, :, :2], g[:, :2])


def test_singular_postures_are_flagged():
    m = model('mahjoub_fig3_4')
    Q = np.array([[0.7, 0.7], [0.7, 0.7 - np.pi], [0.7, 0.2]])
    t = m.terms(Q)
    _, singular = generalized_weight(t.J, t.g, rows=ROWS)
    assert singular.tolist() == [True, True, False]


def test_generalized_gravitational_acceleration_is_the_acceleration_radius_shift(rng, puma):
    """G = -J M^-1 g (eq. 5.15) is the centre -W_a^-1 h of the acceleration set that
    of eq. 28's form (Cheng's shift, W_a = L^-1 M J^-1, h = L^-1 g), the end point's acceleration of
    the arm released at rest (forward dynamics with tau = 0: Pinocchio's ABA for the PUMA),
    and W = Lambda G with Lambda = J^-T M J^-1 (eqs. 5.7, 5.14)."""
    cases = [(model('mahjoub_fig3_4'), branch_postures(rng, 40), ROWS),
             (model('mahjoub_fig6_1', payload=3.0), branch_postures(rng, 40), ROWS),
             (puma, random_postures(rng, 40), (0, 1, 2))]
    for arm, Q, rows in cases:
        t = arm.terms(Q)
        G = generalized_gravitational_acceleration(t.J, t.M, t.g)
        Wa = t.M @ np.linalg.inv(t.J[:, rows, :]) / arm.limits[None, :, None]
        h = t.g / arm.limits
        centre = -np.linalg.solve(Wa, h[..., None])[..., 0]
        assert np.allclose(G[:, rows], centre, rtol=1e-9, atol=1e-9)
        qdd = arm.forward_dynamics(Q, np.zeros_like(Q), np.zeros_like(Q))
        assert np.allclose(G, np.einsum('kij,kj->ki', t.J, qdd), rtol=1e-9, atol=1e-9)
        W, _ = generalized_weight(t.J, t.g, rows=rows)
        Lam = generalized_inertia_tensor(t.J, t.M, rows=rows)
        assert np.allclose(np.einsum('kij,kj->ki', Lam, G[:, rows]), W[:, rows], rtol=1e-8,
                           atol=1e-8 * np.abs(W).max())
        JMJ = t.J[:, rows, :] @ np.linalg.solve(t.M, np.swapaxes(t.J[:, rows, :], 1, 2))
        assert np.allclose(G[:, rows], np.einsum('kij,kj->ki', JMJ, W[:, rows]), rtol=1e-9,
                           atol=1e-9)                           # eq. 5.15 as printed


def test_generalized_inertia_tensor_eigenvalues_eq_5_11_corrected(rng):
    """Eq. 5.9-5.10 hold as printed; eq. 5.11's eigenvalues hold with -2 q12 C12 (the printed
    +2 q12 C12 is a typo: the trace of eq. 5.9 is q11 + q22 - 2 q12 cos(theta_1 - theta_2))."""
    m = model('mahjoub_fig3_4')
    Q = branch_postures(rng, 30)
    t = m.terms(Q)
    Lam = generalized_inertia_tensor(t.J, t.M, rows=ROWS)
    S12, C12 = np.sin(Q[:, 0] - Q[:, 1]), np.cos(Q[:, 0] - Q[:, 1])
    S1, C1, S2, C2 = np.sin(Q[:, 0]), np.cos(Q[:, 0]), np.sin(Q[:, 1]), np.cos(Q[:, 1])
    I11, I12, I22 = t.M[:, 0, 0], t.M[:, 0, 1], t.M[:, 1, 1]
    q11, q12, q22 = (I11 / (L1 ** 2 * S12 ** 2), I12 / (L1 * L2 * S12 ** 2),
                     I22 / (L2 ** 2 * S12 ** 2))
    assert np.allclose(Lam[:, 0, 0], q11 * C2 ** 2 - 2 * q12 * C1 * C2 + q22 * C1 ** 2)
    assert np.allclose(Lam[:, 0, 1], q11 * S2 * C2 - q12 * np.sin(Q.sum(1)) + q22 * S1 * C1)
    assert np.allclose(Lam[:, 1, 1], q11 * S2 ** 2 - 2 * q12 * S1 * S2 + q22 * S1 ** 2)
    ev = np.linalg.eigvalsh(Lam)

    def eq_5_11(sign):
        tr = q11 + q22 + sign * 2 * q12 * C12
        root = np.sqrt(tr ** 2 - 4 * (q11 * q22 - q12 ** 2) * S12 ** 2)
        return np.stack([(tr - root) / 2, (tr + root) / 2], 1)

    assert np.allclose(eq_5_11(-1), ev, rtol=1e-10)
    assert not np.allclose(eq_5_11(+1), ev, rtol=1e-3)            # as printed


def test_acceleration_ellipsoid_eqs_5_19_to_5_21_corrected(rng):
    """D = J^-T I K I J^-1 (eq. 5.17, K = diag(1 / limit^2)): eqs. 5.19-5.20 hold as printed,
    eq. 5.21 with -2 r12 C12 (the same sign typo as eq. 5.11). D is the acceleration set's
    ellipsoid matrix of the acceleration radius: D = W_a^T W_a (eq. 28: W_a = L^-1 M J^-1)."""
    m = model('mahjoub_fig3_4')
    Q = branch_postures(rng, 30)
    t = m.terms(Q)
    Wa = t.M @ np.linalg.inv(t.J[:, ROWS, :]) / m.limits[None, :, None]
    D = np.swapaxes(Wa, 1, 2) @ Wa
    S12, C12 = np.sin(Q[:, 0] - Q[:, 1]), np.cos(Q[:, 0] - Q[:, 1])
    S1, C1, S2, C2 = np.sin(Q[:, 0]), np.cos(Q[:, 0]), np.sin(Q[:, 1]), np.cos(Q[:, 1])
    I11, I12, I22 = t.M[:, 0, 0], t.M[:, 0, 1], t.M[:, 1, 1]
    k1, k2 = m.limits
    r11 = (I11 ** 2 / k1 ** 2 + I12 ** 2 / k2 ** 2) / (L1 ** 2 * S12 ** 2)
    r12 = (I11 * I12 / k1 ** 2 + I12 * I22 / k2 ** 2) / (L1 * L2 * S12 ** 2)
    r22 = (I12 ** 2 / k1 ** 2 + I22 ** 2 / k2 ** 2) / (L2 ** 2 * S12 ** 2)
    assert np.allclose(D[:, 0, 0], r11 * C2 ** 2 - 2 * r12 * C1 * C2 + r22 * C1 ** 2)
    assert np.allclose(D[:, 0, 1], r11 * S2 * C2 - r12 * np.sin(Q.sum(1)) + r22 * S1 * C1)
    assert np.allclose(D[:, 1, 1], r11 * S2 ** 2 - 2 * r12 * S1 * S2 + r22 * S1 ** 2)
    ev = np.linalg.eigvalsh(D)
    for sign, agrees in ((-1, True), (+1, False)):
        tr = r11 + r22 + sign * 2 * r12 * C12
        root = np.sqrt(tr ** 2 - 4 * (r11 * r22 - r12 ** 2) * S12 ** 2)
        assert np.allclose(np.stack([(tr - root) / 2, (tr + root) / 2], 1), ev,
                           rtol=1e-3 if not agrees else 1e-10) == agrees


@pytest.mark.parametrize('shape', [(1, 3, 3), (200, 3, 3), (50, 2, 3), (50, 3, 7), (50, 2, 2)])
def test_weight_is_the_pseudo_inverse_solution_one_posture_and_many(rng, shape):
    """W = -(J^T)^+ g with numpy's pseudo-inverse (LAPACK's SVD, another algorithm than the
    Jacobi rotations), one posture or a batch, rank-deficient and zero Jacobians included
    (their pseudo-inverse over the non-singular directions, flagged)."""
    from gravbal_analysis.analysis.generalized_weight import SINGULAR_TOL
    J = rng.normal(size=shape) * 10.0 ** rng.uniform(-2, 2, (shape[0], 1, 1))
    g = rng.normal(size=(shape[0], shape[2]))
    if shape[0] > 2:
        J[0] = 0.0
        J[1, -1] = 2.0 * J[1, 0]                 # rank m - 1
    W, singular = generalized_weight(J, g)
    for k in range(shape[0]):
        s = np.linalg.svd(J[k], compute_uv=False)
        assert singular[k] == (not s[0] > 0 or s[-1] <= SINGULAR_TOL * s[0])
        ref = -np.linalg.pinv(J[k].T, rcond=SINGULAR_TOL) @ g[k]
        # the size of the solution, ||g|| / the smallest singular value kept; cond(J) of
        # these random Jacobians stays below ~1e4, so both agree to 1e-16 * 1e4 * that size
        kept = s[s > SINGULAR_TOL * s[0]] if s[0] > 0 else np.ones(1)
        scale = np.linalg.norm(g[k]) / kept[-1]
        np.testing.assert_allclose(W[k, :shape[1]], ref, rtol=0, atol=1e-11 * scale)

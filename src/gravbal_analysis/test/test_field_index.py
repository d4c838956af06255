"""Field indices (Mahjoub 1990 ch. 6) and the generalized gravitational field (ch. 3) of the
thesis's arms: the printed indices, the balanced joints, the flat field, and the thesis's own
equations checked against each other and against the model."""
import math

import numpy as np
import pytest

from gravbal_analysis.models.field_index import (
    equipotential_slope, field_indices, flat_field_mass_ratio, global_field_index,
    global_from_local, local_field_index, local_field_index_from_masses, normalized_coefficients,
    normalized_potential, normalized_potential_xz, potential_coefficients)
from gravbal_analysis.analysis.generalized_weight import generalized_weight

from conftest import PLANAR_ROWS as ROWS, branch_postures, mahjoub_model as model

NAMES = ['mahjoub_fig3_4', 'mahjoub_fig6_1', 'mahjoub_fig6_8', 'mahjoub_fig6_15',
         'mahjoub_fig6_22']


@pytest.fixture
def rng():
    return np.random.default_rng(6_1990)


def test_global_indices_are_the_printed_ones():
    """Fig. 3.4: 0.4 (sec. 6.2); Fig. 6.1: -1; Fig. 6.8: -1/6; Fig. 6.15: 0; Fig. 6.22: 1."""
    got = {n: field_indices(model(n)) for n in NAMES}
    assert got['mahjoub_fig3_4']['global_field_index'] == 0.4
    assert got['mahjoub_fig6_1']['global_field_index'] == -1.0
    assert got['mahjoub_fig6_1']['local_field_index'] == 0.0
    assert got['mahjoub_fig6_8']['global_field_index'] == pytest.approx(-1 / 6, rel=1e-15)
    assert got['mahjoub_fig6_8']['local_field_index'] == pytest.approx(1.0, rel=1e-15)
    assert got['mahjoub_fig6_15']['global_field_index'] == 0.0
    assert got['mahjoub_fig6_22']['global_field_index'] == 1.0
    assert got['mahjoub_fig6_22']['local_field_index'] == math.inf
    for n in NAMES:                                     # and the data files' printed values
        printed = model(n).desc.thesis['global_field_index']
        assert got[n]['global_field_index'] == pytest.approx(printed, rel=1e-15, abs=1e-15)


def test_balanced_joints_min_and_max_index(rng):
    """Fig. 6.1 (phi_g = -1): tau_1 = 0 in every posture (sec. 6.3). Fig. 6.22 (phi_g = 1):
    tau_2 = 0 in every posture (sec. 6.6). The flat-field arm (Fig. 6.8) has neither."""
    Q = rng.uniform(-np.pi, np.pi, (500, 2))
    assert np.all(model('mahjoub_fig6_1').gravity(Q)[:, 0] == 0.0)
    assert np.all(model('mahjoub_fig6_22').gravity(Q)[:, 1] == 0.0)
    g_flat = model('mahjoub_fig6_8').gravity(Q)
    assert np.all(np.abs(g_flat).max(axis=0) > 10.0)


def test_flat_field_has_a_constant_generalized_weight(rng):
    """Fig. 6.8 (phi_l = 1): W = (0, 0, -g0 A2/L2) = -(m2 h2/L2 + m_p) g0 everywhere, for any
    payload (eqs. 6.7-6.9). The printed eq. 6.10, -(L2/L1 m2 + m_p) g, gives 11.2 kg instead
    of 4 kg: a typo for h2/L2."""
    for mp in (0.0, 3.0):
        m = model('mahjoub_fig6_8', payload=mp)
        assert local_field_index(m.A1, m.A2, m.L1, m.L2) == pytest.approx(1.0, rel=1e-15)
        Q = branch_postures(rng, 300)
        t = m.terms(Q)
        W, _ = generalized_weight(t.J, t.g, rows=ROWS)
        ref = -(8.0 * 0.35 / 0.70 + mp) * 9.81
        assert np.allclose(W[:, 0], 0.0, atol=1e-12) and np.allclose(W[:, 2], ref, rtol=1e-12)
        assert not np.isclose(ref, -(0.70 / 0.50 * 8.0 + mp) * 9.81)     # eq. 6.10 as printed
    assert flat_field_mass_ratio(-0.10, 0.35, 0.50, 0.70) == pytest.approx(8.0 / 20.0)


def test_index_formulas_agree_with_each_other(rng):
    """Eq. 6.2 equals eq. 6.1, eq. 6.5 equals eq. 6.4, for random arms with payloads."""
    for _ in range(200):
        m1, m2 = rng.uniform(1, 30, 2)
        h1, h2 = rng.uniform(-0.3, 0.4, 2)
        L1, L2 = rng.uniform(0.2, 1.0, 2)
        mp = rng.uniform(0, 10)
        A1, A2 = potential_coefficients(m1, m2, h1, h2, L1, L2, mp)
        phi_l = local_field_index(A1, A2, L1, L2)
        assert local_field_index_from_masses(m1, m2, h1, h2, L1, L2, mp) == pytest.approx(
            phi_l, rel=1e-12)
        assert global_from_local(phi_l, L1, L2) == pytest.approx(global_field_index(A1, A2),
                                                                 rel=1e-12, abs=1e-12)
    assert global_from_local(math.inf, 0.5, 0.7) == 1.0


def test_u_dis_is_the_global_index():
    """Sec. 6.2: the first equipotential line to touch the inner singularity circle has level
    u_dis = a1 - a2 = phi_g, at the circle's lowest point (theta_1 = pi/2, theta_2 = -pi/2);
    on the inner circle u runs over [-phi_g, phi_g]."""
    for n in NAMES:
        m = model(n)
        a1, a2 = normalized_coefficients(m.A1, m.A2)
        phi_g = field_indices(m)['global_field_index']
        th = np.linspace(-np.pi, np.pi, 3601)
        u = normalized_potential(np.stack([th, th - np.pi], 1), a1, a2)
        assert u.max() == pytest.approx(abs(phi_g), abs=1e-12)
        assert u.min() == pytest.approx(-abs(phi_g), abs=1e-12)
        low = m.end_position([[np.pi / 2, -np.pi / 2]])[0]
        assert low == pytest.approx([0.0, 0.0, -(m.L2 - m.L1)], abs=1e-15)
        assert normalized_potential([[np.pi / 2, -np.pi / 2]], a1, a2)[0] == pytest.approx(
            phi_g, abs=1e-15)


def test_cartesian_potential_eq_3_6(rng):
    """Eq. 3.6 (branch theta_2 < theta_1) equals eq. 3.3 at the same end point, and U / U_max."""
    for n in ('mahjoub_fig3_4', 'mahjoub_fig6_15'):
        m = model(n)
        a1, a2 = normalized_coefficients(m.A1, m.A2)
        Q = branch_postures(rng, 200, margin=0.05)
        P = m.end_position(Q)[:, ROWS]
        u = normalized_potential(Q, a1, a2)
        assert np.allclose(normalized_potential_xz(P, a1, a2, m.L1, m.L2), u, atol=1e-12)
        assert np.allclose(m.potential_energy(Q) / (m.g0 * (m.A1 + m.A2)), u, atol=1e-12)


def test_equipotential_slope_eq_6_3_is_normal_to_the_generalized_weight(rng):
    """Eq. 6.3's slope of the equipotential line is -W_x / W_z (W normal to the line)."""
    for n in ('mahjoub_fig3_4', 'mahjoub_fig6_1', 'mahjoub_fig6_15'):
        m = model(n)
        Q = branch_postures(rng, 200)
        t = m.terms(Q)
        W, _ = generalized_weight(t.J, t.g, rows=ROWS)
        ok = np.abs(W[:, 2]) > 1e-3 * np.linalg.norm(W, axis=1)
        slope = equipotential_slope(Q, local_field_index(m.A1, m.A2, m.L1, m.L2))
        assert np.allclose(slope[ok], -W[ok, 0] / W[ok, 2], rtol=1e-9, atol=1e-9)


def test_divergence_eq_3_11_and_the_solenoidal_flat_field(rng):
    """div w = (L2/L1)^2 (a1 - L1/L2 a2) x1 / (x1^2 + x2^2 - r^2)^(3/2) (eq. 3.11) for the
    normalised field w = W / (g0 (A1 + A2)), by central differences in x-z; 0 for the flat
    field (sec. 6.4)."""
    for n in ('mahjoub_fig3_4', 'mahjoub_fig6_8'):
        m = model(n)
        a1, a2 = normalized_coefficients(m.A1, m.A2)

        def w(P):
            t = m.terms(m.inverse_kinematics(P))
            return generalized_weight(t.J, t.g, rows=ROWS)[0][:, ROWS] / (m.g0 * (m.A1 + m.A2))

        P = m.end_position(branch_postures(rng, 50, margin=0.3))[:, ROWS]
        e = 1e-5
        div = ((w(P + [e, 0])[:, 0] - w(P - [e, 0])[:, 0]
                + w(P + [0, e])[:, 1] - w(P - [0, e])[:, 1]) / (2 * e))
        x1, x2 = P[:, 0], P[:, 1]
        r = (x1 ** 2 + x2 ** 2 + m.L1 ** 2 - m.L2 ** 2) / (2 * m.L1)
        ref = ((m.L2 / m.L1) ** 2 * (a1 - m.L1 / m.L2 * a2) * x1
               / (x1 ** 2 + x2 ** 2 - r ** 2) ** 1.5)
        assert np.allclose(div, ref, rtol=1e-5, atol=1e-6)
    assert np.allclose(ref, 0.0, atol=1e-12)          # the last arm is the flat one


def test_weakest_points_of_the_field_satisfy_eq_3_15():
    """Along an equipotential line the smallest |W| (found by minimising over the line) lies on
    the locus of eq. 3.15, in the upper right quadrant (sec. 3.6, Fig. 3.10)."""
    from scipy.optimize import minimize_scalar
    m = model('mahjoub_fig3_4')
    a1, a2 = normalized_coefficients(m.A1, m.A2)
    L1, L2 = m.L1, m.L2

    def posture(t1, u0):                 # theta_2 on the line u = u0, branch theta_2 < theta_1
        t2 = np.arcsin((u0 - a1 * np.sin(t1)) / a2)
        return np.array([[t1, t1 - np.angle(np.exp(1j * (t1 - t2)))]])

    def size(t1, u0):
        t = m.terms(posture(t1, u0))
        return np.linalg.norm(generalized_weight(t.J, t.g, rows=ROWS)[0])

    for u0, guess in ((0.8, 1.41), (0.6, 1.69), (0.5, 1.74)):
        res = minimize_scalar(size, args=(u0,), bracket=(guess - 0.05, guess, guess + 0.05),
                              tol=1e-12)
        t1, t2 = posture(res.x, u0)[0]
        c12 = np.cos(t1 - t2)
        lhs = ((a2 / L2 * np.cos(t2) - a1 / L1 * np.cos(t1) * c12)
               / (a1 / L1 * np.cos(t1) - a2 / L2 * np.cos(t2) * c12))
        assert lhs == pytest.approx(a2 * np.cos(t2) ** 2 / (a1 * np.cos(t1) ** 2), rel=1e-5)
        p = m.end_position([[t1, t2]])[0]
        assert p[0] > 0 and p[2] > 0


def test_generalized_weight_is_normal_to_the_singularity_circles():
    """Eq. 3.9: on theta_1 - theta_2 = 0 and pi the slope of W is tan(theta_1), W is radial
    (so the equipotential lines meet the circles tangentially, sec. 3.3)."""
    m = model('mahjoub_fig3_4')
    th = np.linspace(-3.0, 3.0, 25)
    for d in (1e-5, np.pi - 1e-5):
        Q = np.stack([th, th - d], 1)
        t = m.terms(Q)
        W, _ = generalized_weight(t.J, t.g, rows=ROWS)
        P = m.end_position(Q)
        cos = np.abs(np.einsum('ki,ki->k', W, P)) / np.linalg.norm(W, axis=1) / np.linalg.norm(
            P, axis=1)
        assert np.all(cos > 1 - 1e-8)

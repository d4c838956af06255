"""True force capability (Mahjoub 1990 ch. 4): force radius and payload capacity against brute
force over the force set's boundary (Mahjoub's shifted ellipsoid, eqs. 4.7-4.9 and sec. 4.4,
and the box's faces) and against bisection on the payload mass of the models themselves."""
import numpy as np
import pytest
from scipy.optimize import lsq_linear, minimize, minimize_scalar

from gravbal_analysis.analysis.force_capability import (force_radius, payload_capacity,
                                                        payload_interval)
from gravbal_analysis.models.serial_arm import ExtraMass

from conftest import PLANAR_ROWS as ROWS, branch_postures, mahjoub_model as model
from conftest import random_postures

GRAVITY = np.array([0.0, 0.0, -9.81])


@pytest.fixture
def rng():
    return np.random.default_rng(4_1990)


# -- brute force --------------------------------------------------------------------------------
def brute_ellipse(Jt, s, limits, n_grid=20000):
    """min |F| over the boundary (F - W)^T B (F - W) = 1 of Mahjoub's shifted force ellipse:
    B = J K J^T, K = diag(1 / limit^2) (eqs. 4.6-4.9 with P = 1), W = -J^-T s; 0 if the origin
    is outside. Jt (2, 2)."""
    W = -np.linalg.solve(Jt.T, s)
    B = Jt @ np.diag(1.0 / np.asarray(limits) ** 2) @ Jt.T
    if W @ B @ W >= 1.0:
        return 0.0
    lam, C = np.linalg.eigh(B)

    def dist(phi):
        return np.linalg.norm(W + C @ (np.array([np.cos(phi), np.sin(phi)]) / np.sqrt(lam)))

    phis = np.linspace(0.0, 2 * np.pi, n_grid, endpoint=False)
    d = np.linalg.norm(W + (np.stack([np.cos(phis), np.sin(phis)], 1) / np.sqrt(lam)) @ C.T,
                       axis=1)
    k = int(np.argmin(d))
    step = 2 * np.pi / n_grid
    res = minimize_scalar(dist, bounds=(phis[k] - 2 * step, phis[k] + 2 * step),
                          method='bounded', options={'xatol': 1e-13})
    return min(res.fun, d[k])


def brute_box(Jt, s, limits):
    """Distance from 0 to the faces of the parallelotope F = W + J^-T (L v), v in [-1, 1]^m:
    each face is a bounded least-squares problem; 0 if the origin is outside."""
    m = Jt.shape[0]
    W = -np.linalg.solve(Jt.T, s)
    E = np.linalg.solve(Jt.T, np.diag(limits))         # columns: J^-T L e_i
    if np.max(np.abs(np.linalg.solve(E, -W))) >= 1.0:
        return 0.0
    best = np.inf
    for i in range(m):
        others = [j for j in range(m) if j != i]
        for sign in (-1.0, 1.0):
            c = W + sign * E[:, i]
            if not others:
                best = min(best, np.linalg.norm(c))
                continue
            r = lsq_linear(E[:, others], -c, bounds=(-1.0, 1.0), tol=1e-14, lsmr_tol='auto')
            best = min(best, np.linalg.norm(c + E[:, others] @ r.x))
    return best


def brute_sphere(J, s, limits):
    """PUMA: min |F| over F = W + J^-T L u, |u| = 1 (grid on the sphere, then Nelder-Mead)."""
    W = -np.linalg.solve(J.T, s)
    E = np.linalg.solve(J.T, np.diag(limits))
    if np.linalg.norm(np.linalg.solve(E, -W)) >= 1.0:
        return 0.0

    def dist(x):
        th, ph = x
        u = np.array([np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)])
        return np.linalg.norm(W + E @ u)

    th, ph = np.meshgrid(np.linspace(0, np.pi, 181), np.linspace(0, 2 * np.pi, 360))
    U = np.stack([np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)], -1)
    d = np.linalg.norm(W + U @ E.T, axis=-1)
    k = np.unravel_index(np.argmin(d), d.shape)
    res = minimize(dist, [th[k], ph[k]], method='Nelder-Mead',
                   options={'xatol': 1e-12, 'fatol': 1e-13, 'maxiter': 20000})
    return min(res.fun, d[k])


def brute_directions(A, h, n_grid=20000):
    """Any A (n, 2): min over directions u of the largest t with ||A t u + h|| <= 1 (the
    positive root of a quadratic), refined around the best grid direction."""
    def extent(phi):
        b = A @ np.array([np.cos(phi), np.sin(phi)])
        bb, hb, hh = b @ b, h @ b, h @ h
        if bb == 0.0:
            return np.inf
        return (-hb + np.sqrt(hb ** 2 - bb * (hh - 1.0))) / bb

    if h @ h >= 1.0:
        return 0.0
    phis = np.linspace(0.0, 2 * np.pi, n_grid, endpoint=False)
    b = np.stack([np.cos(phis), np.sin(phis)], 1) @ A.T
    bb, hb, hh = np.einsum('ki,ki->k', b, b), b @ h, h @ h
    with np.errstate(divide='ignore', invalid='ignore'):
        t = np.where(bb > 0, (-hb + np.sqrt(hb ** 2 - bb * (hh - 1.0))) / bb, np.inf)
    k = int(np.argmin(t))
    step = 2 * np.pi / n_grid
    res = minimize_scalar(extent, bounds=(phis[k] - 2 * step, phis[k] + 2 * step),
                          method='bounded', options={'xatol': 1e-13})
    return min(res.fun, t[k])


def bisect_payload(holds, hi=1.0):
    """Largest m >= 0 with holds(m), for a feasible interval containing 0."""
    assert holds(0.0)
    while holds(hi):
        hi *= 2.0
        assert hi < 1e6
    lo = 0.0
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if holds(mid) else (lo, mid)
    return lo


def feasible(tau, limits, bound):
    x = np.asarray(tau) / limits
    return (np.linalg.norm(x) <= 1.0) if bound == 'ellipsoid' else (np.max(np.abs(x)) <= 1.0)


# -- tests --------------------------------------------------------------------------------------
@pytest.mark.parametrize('name', ['mahjoub_fig3_4', 'mahjoub_fig6_1', 'mahjoub_fig6_22'])
def test_force_radius_equals_brute_force_planar(name, rng):
    m = model(name)
    Q = branch_postures(rng, 12)
    t = m.terms(Q)
    for static in (t.g, 0.3 * t.g, -0.5 * t.g):          # unbalanced, partly balanced, over
        r_e = force_radius(t.J, static, m.limits, 'ellipsoid', rows=ROWS)
        r_b = force_radius(t.J, static, m.limits, 'box', rows=ROWS)
        for k in range(len(Q)):
            Jt = t.J[k][ROWS, :]
            assert r_e[k] == pytest.approx(brute_ellipse(Jt, static[k], m.limits), rel=1e-6)
            assert r_b[k] == pytest.approx(brute_box(Jt, static[k], m.limits), rel=1e-6)
        assert np.all(r_e > 0) and np.all(r_b >= r_e)        # the box holds the ellipsoid


def test_force_radius_equals_brute_force_puma(puma, rng):
    Q = random_postures(rng, 8)
    t = puma.terms(Q)
    r_e = force_radius(t.J, t.g, puma.limits, 'ellipsoid')
    r_b = force_radius(t.J, t.g, puma.limits, 'box')
    for k in range(len(Q)):
        assert r_e[k] == pytest.approx(brute_sphere(t.J[k], t.g[k], puma.limits), rel=1e-6)
        assert r_b[k] == pytest.approx(brute_box(t.J[k], t.g[k], puma.limits), rel=1e-6)


def test_balanced_force_radius_is_the_force_ellipse_minor_axis_eq_4_15(rng):
    """Without gravity (a fully balancing mechanism: static = 0) the radius is the minor
    semi-axis 1/sqrt(lambda_2) of the force ellipse, lambda_2 of eq. 4.15 with q_i = L_i/K_mi,
    K_mi = limit_i; the unbalanced radius is never larger (the shifted ellipse)."""
    m = model('mahjoub_fig3_4')
    Q = branch_postures(rng, 400, margin=0.02)
    t = m.terms(Q)
    q1, q2 = m.L1 / m.limits[0], m.L2 / m.limits[1]
    lam2 = 0.5 * (q1 ** 2 + q2 ** 2 + np.sqrt(q1 ** 4 + q2 ** 4 + 2 * q1 ** 2 * q2 ** 2
                                              * np.cos(2 * (Q[:, 0] - Q[:, 1]))))
    r0 = force_radius(t.J, np.zeros_like(t.g), m.limits, rows=ROWS)
    assert np.allclose(r0, 1.0 / np.sqrt(lam2), rtol=1e-9)
    for bound in ('ellipsoid', 'box'):
        r_bal = force_radius(t.J, np.zeros_like(t.g), m.limits, bound, rows=ROWS)
        r_unb = force_radius(t.J, t.g, m.limits, bound, rows=ROWS)
        assert np.all(r_bal >= r_unb) and np.all(r_unb > 0)


def test_balanced_radius_never_below_unbalanced_puma(puma, rng):
    Q = random_postures(rng, 300)
    t = puma.terms(Q)
    for bound in ('ellipsoid', 'box'):
        r_bal = force_radius(t.J, np.zeros_like(t.g), puma.limits, bound)
        r_unb = force_radius(t.J, t.g, puma.limits, bound)
        assert np.all(r_bal >= r_unb - 1e-9 * r_bal)


def test_motors_that_cannot_hold_the_arm_give_zero():
    """Lower arm (nearly) horizontal: tau_1 = g0 A1 cos(theta_1) >= 103 N m > the 60 N m limit."""
    m = model('mahjoub_fig3_4')
    Q = np.array([[0.0, -1.0], [0.05, -0.05]])
    t = m.terms(Q)
    weak = np.array([60.0, 60.0])
    assert np.all(force_radius(t.J, t.g, weak, 'ellipsoid', rows=ROWS) == 0.0)
    assert np.all(force_radius(t.J, t.g, weak, 'box', rows=ROWS) == 0.0)
    assert np.all(payload_capacity(t.J, t.g, weak, GRAVITY) == 0.0)
    for bound in ('ellipsoid', 'box'):      # they could hold it only if pulled up (m < 0)
        lo, hi = payload_interval(t.J, t.g, weak, GRAVITY, bound)
        assert np.all(lo <= hi) and np.all(hi < 0)
    assert np.all(np.isnan(payload_interval(t.J, t.g, [30.0, 30.0], GRAVITY)[1]))


def test_singular_and_redundant_force_sets_against_directions(rng):
    """On the singularity circles the force set is a strip (the structure carries the forces
    along the arm); for a redundant arm (3 joints, 2 task coordinates) A = L^-1 J^T is tall.
    Both go through the SVD reduction; brute force over directions agrees."""
    m = model('mahjoub_fig3_4')
    Q = np.array([[0.4, 0.4], [1.2, 1.2], [-0.3, -0.3 - np.pi], [2.0, 2.0 - np.pi]])
    t = m.terms(Q)
    r = force_radius(t.J, t.g, m.limits, rows=ROWS)
    rb = force_radius(t.J, t.g, m.limits, 'box', rows=ROWS)
    for k in range(len(Q)):
        A = t.J[k][ROWS, :].T / m.limits[:, None]
        h = t.g[k] / m.limits
        assert r[k] == pytest.approx(brute_directions(A, h), rel=1e-6)
        assert rb[k] > 0 and np.isfinite(rb[k])
    # near the singularity the radius tends to the strip's
    near = np.array([[0.4 + 1e-6, 0.4], [1.2 + 1e-6, 1.2]])
    tn = m.terms(near)
    assert force_radius(tn.J, tn.g, m.limits, rows=ROWS) == pytest.approx(r[:2], rel=1e-4)
    # a planar 3-joint arm: random J (2 x 3) and holding torque
    for _ in range(10):
        J = np.zeros((1, 3, 3))
        J[0, ROWS, :] = rng.normal(size=(2, 3))
        s = rng.normal(size=(1, 3)) * 10
        limits = np.array([40.0, 30.0, 20.0])
        A = J[0][ROWS, :].T / limits[:, None]
        if np.linalg.norm(s[0] / limits) >= 1.0:
            continue
        got = force_radius(J, s, limits, rows=ROWS)[0]
        assert got == pytest.approx(brute_directions(A, s[0] / limits), rel=1e-6)


@pytest.mark.parametrize('bound', ['ellipsoid', 'box'])
def test_payload_capacity_equals_bisection_on_the_model(bound, rng):
    """The largest end-point mass: bisection on the payload m_p of the model itself (eq. 3.2
    with m_p), against the capacity computed from (J, g) of the bare arm."""
    for name in ('mahjoub_fig3_4', 'mahjoub_fig6_1'):
        m = model(name)
        Q = branch_postures(rng, 8)
        t = m.terms(Q)
        cap = payload_capacity(t.J, t.g, m.limits, m.gravity_vector, bound)
        for k, q in enumerate(Q):
            ref = bisect_payload(lambda mp: feasible(m.with_payload(mp).gravity(q)[0],
                                                     m.limits, bound))
            assert cap[k] == pytest.approx(ref, rel=1e-6)


@pytest.mark.parametrize('bound', ['ellipsoid', 'box'])
def test_payload_capacity_puma(bound, puma, rng):
    """PUMA 560: a point mass at the wrist centre (Pinocchio model with the extra mass)."""
    end = tuple(puma.end_placement.translation)
    Q = random_postures(rng, 5)
    t = puma.terms(Q)
    cap = payload_capacity(t.J, t.g, puma.limits, puma.desc.gravity, bound)
    for k, q in enumerate(Q):
        def holds(mass):
            arm = puma.with_masses([ExtraMass('joint_3', mass, end)])
            return feasible(arm.gravity(q)[0], puma.limits, bound)
        assert cap[k] == pytest.approx(bisect_payload(holds), rel=1e-6)
    # with the arm fully balanced the capacity is never smaller
    cap0 = payload_capacity(t.J, np.zeros_like(t.g), puma.limits, puma.desc.gravity, bound)
    assert np.all(cap0 >= cap)


def test_payload_on_the_stretched_vertical_arm_loads_no_motor():
    """Both links vertical: the structure carries the load (cos(pi/2) = 6e-17 in floating
    point, so b is tiny, not 0); with b exactly 0 the capacity is inf."""
    m = model('mahjoub_fig3_4')
    t = m.terms([[np.pi / 2, np.pi / 2]])
    J0 = np.zeros((1, 3, 2))
    J0[0, 0] = [-m.L1, -m.L2]
    for bound in ('ellipsoid', 'box'):
        assert payload_capacity(t.J, t.g, m.limits, m.gravity_vector, bound)[0] > 1e15
        assert payload_capacity(J0, t.g, m.limits, m.gravity_vector, bound)[0] == np.inf


def test_bad_bound_and_shapes():
    m = model('mahjoub_fig3_4')
    t = m.terms([[1.0, 0.0]])
    with pytest.raises(ValueError, match='torque_bound'):
        force_radius(t.J, t.g, m.limits, 'sphere', rows=ROWS)
    with pytest.raises(ValueError, match='rows'):
        force_radius(t.J, t.g, m.limits)                 # 3 task rows for 2 joints
    with pytest.raises(ValueError):
        force_radius(t.J, t.g[:, :1], m.limits, rows=ROWS)
    with pytest.raises(ValueError):
        payload_capacity(t.J, t.g, [1.0], m.gravity_vector)

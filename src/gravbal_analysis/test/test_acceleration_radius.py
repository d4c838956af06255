"""Acceleration radius (Cheng eqs. 12-30) against brute-force sampling of the torque set."""
import numpy as np
import pytest
from scipy.optimize import minimize

from gravbal_analysis.core.acceleration_radius import (acceleration_radius, radius_box,
                                                  radius_ellipsoid, torque_map)

from conftest import random_postures


def _sphere(theta, phi):
    return np.stack([np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)], -1)


def brute_ellipsoid(A, b):
    """min ||A u + b|| over the unit sphere ||u|| = 1 (the boundary of the normalised torque set
    mapped to accelerations, eq. 27): dense grid, then a local polish from the best sample."""
    th, ph = np.meshgrid(np.linspace(0, np.pi, 300), np.linspace(0, 2 * np.pi, 600))
    U = _sphere(th, ph).reshape(-1, 3)
    k = np.argmin(np.linalg.norm(U @ A.T + b, axis=1))
    f = lambda x: np.linalg.norm(A @ _sphere(x[0], x[1]) + b)  # noqa: E731
    x0 = [np.arccos(np.clip(U[k, 2], -1, 1)), np.arctan2(U[k, 1], U[k, 0])]
    res = minimize(f, x0, method='Nelder-Mead',
                   options=dict(xatol=1e-13, fatol=1e-15, maxiter=20000))
    return res.fun


def brute_box(A, b):
    """min ||A u + b|| over the faces of the cube |u_i| <= 1 (eq. 23), each face by a grid and a
    bounded polish."""
    best = np.inf
    g = np.linspace(-1, 1, 81)
    G1, G2 = np.meshgrid(g, g)
    for i in range(3):
        free = [j for j in range(3) if j != i]
        for sgn in (-1.0, 1.0):
            def pts(x1, x2):
                u = np.empty(np.broadcast(x1, x2).shape + (3,))
                u[..., i] = sgn
                u[..., free[0]] = x1
                u[..., free[1]] = x2
                return u
            vals = np.linalg.norm(pts(G1, G2) @ A.T + b, axis=-1)
            k = np.unravel_index(np.argmin(vals), vals.shape)
            res = minimize(lambda x: np.linalg.norm(A @ pts(x[0], x[1]) + b),
                           [G1[k], G2[k]], method='L-BFGS-B', bounds=[(-1, 1), (-1, 1)],
                           options=dict(ftol=1e-15, gtol=1e-13, maxiter=2000))
            best = min(best, res.fun, vals[k])
    return best


def _ellipsoid_sets(puma, Q, V=None):
    t = puma.terms(Q, V)
    W, h, sing = torque_map(t.M, t.J, t.g, t.nle - t.g, t.jdqd, puma.limits)
    assert not sing.any()
    # the torque-set image: a = J M^-1 (L u - c - g) + Jd qd = A u + b
    A = np.linalg.inv(W)
    b = -np.einsum('kij,kj->ki', A, h)
    return W, h, A, b


@pytest.mark.parametrize('with_velocity', [False, True])
@pytest.mark.parametrize('radius, brute', [(radius_ellipsoid, brute_ellipsoid),
                                           (radius_box, brute_box)], ids=['ellipsoid', 'box'])
def test_radius_matches_brute_force(puma, rng, with_velocity, radius, brute):
    Q = random_postures(rng, 6)
    V = rng.uniform(-1.5, 1.5, Q.shape) if with_velocity else None
    W, h, A, b = _ellipsoid_sets(puma, Q, V)
    r = radius(W, h)
    for k in range(len(Q)):
        assert np.linalg.norm(h[k]) < 1.0          # the arm can hold itself: origin inside
        assert r[k] == pytest.approx(brute(A[k], b[k]), rel=1e-6)


def test_box_radius_is_at_least_the_ellipsoid_radius(puma, rng):
    """The unit ball of normalised torques lies inside the unit cube."""
    W, h, _, _ = _ellipsoid_sets(puma, random_postures(rng, 200))
    assert np.all(radius_box(W, h) >= radius_ellipsoid(W, h) - 1e-12)


def test_without_gravity_the_thesis_shortcut_holds(puma, rng):
    """h = 0: r = 1 / sqrt(lambda_max(Q)), Q = J^-T M^T L^-T L^-1 M J^-1 (sec. 2.2, last line)."""
    t = puma.terms(random_postures(rng, 50))
    W, h, _ = torque_map(t.M, t.J, np.zeros_like(t.g), limits=puma.limits)
    Qm = np.transpose(W, (0, 2, 1)) @ W
    expected = 1.0 / np.sqrt(np.linalg.eigvalsh(Qm)[:, -1])
    assert np.allclose(radius_ellipsoid(W, h), expected, rtol=1e-12)


def test_gravity_shrinks_the_radius(puma, rng):
    """A shifted ellipsoid contains a smaller origin-centred ball than the centred one."""
    t = puma.terms(random_postures(rng, 100))
    W, h, _ = torque_map(t.M, t.J, t.g, limits=puma.limits)
    W0, h0, _ = torque_map(t.M, t.J, np.zeros_like(t.g), limits=puma.limits)
    assert np.all(radius_ellipsoid(W, h) < radius_ellipsoid(W0, h0))


def test_cannot_hold_gives_zero():
    W = np.eye(3)[None] * 0.1
    for h in ([1.0, 0.0, 0.0], [0.8, 0.7, 0.0], [0.0, 0.0, -3.0]):
        assert radius_ellipsoid(W, np.array([h]))[0] == 0.0
    assert radius_box(W, np.array([[1.2, 0.0, 0.0]]))[0] == 0.0
    # inside the cube but outside the ball: box still has a radius, the ellipsoid none
    assert radius_box(W, np.array([[0.8, 0.7, 0.0]]))[0] == pytest.approx(0.2 / 0.1)


def test_centred_sphere_closed_form():
    """||W a + h|| <= 1 with W = I/s is a ball of radius s centred at -s h: r = s (1 - ||h||)."""
    s = 4.0
    h = np.array([[0.3, -0.2, 0.1]])
    assert radius_ellipsoid(np.eye(3)[None] / s, h)[0] == pytest.approx(s * (1 - np.linalg.norm(h)),
                                                                        rel=1e-12)


def test_elbow_singularity_is_flagged_not_nan(puma):
    """Forearm (elbow to wrist centre, (-0.0203, -0.4331) in frame 3) parallel to the upper arm:
    -0.0203 sin q3 - 0.4331 cos q3 = 0."""
    q3 = np.arctan2(-0.4331, 0.0203)
    t = puma.terms([[0.2, -0.4, q3]])
    W, h, sing = torque_map(t.M, t.J, t.g, limits=puma.limits)
    assert sing[0]
    for bound in ('ellipsoid', 'box'):
        r = acceleration_radius(W, h, bound)
        assert r[0] == 0.0 and np.isfinite(r).all()


def test_unknown_bound():
    with pytest.raises(ValueError, match='torque_bound'):
        acceleration_radius(np.eye(3)[None], np.zeros((1, 3)), 'sphere')


@pytest.mark.parametrize('p0', [0.0, 1e-17, -8.3e-17, 1e-16, -1e-15, 1e-14, 1e-13, 3e-13,
                                1e-12, 1e-10, 1e-6])
def test_near_the_hard_case_the_radius_is_brute_forces(p0):
    """The secular equation's hard case (Moré and Sorensen 1983): the set's centre has (almost)
    no part along the ellipsoid's longest axis. A symmetric posture gives such a part from
    rounding alone (the Delta's y = 0 plane: 1e-16), where Newton's start 1 - |p_0| rounded to
    the pole and the radius came out 2.4 times too large. Every p_0 down to 0 must give the
    brute-force distance, for one posture and in a batch."""
    s = np.array([1.0 / 0.00095119, 1.0 / 0.00072444, 1.0 / 0.00055236])   # descending
    p = np.array([p0, 0.602345418, 0.246579922])
    Q, _ = np.linalg.qr(np.random.default_rng(7).normal(size=(3, 3)))
    # the set ||W a + h|| <= 1 whose SVD frame (W = U diag(1/s) V^T) gives U^T h = p
    W = Q @ np.diag(1.0 / s)
    h = Q @ p
    A, b = np.linalg.inv(W), -np.linalg.solve(W, h)
    ref = brute_ellipsoid(A, b)
    one = radius_ellipsoid(W[None], h[None])[0]
    batch = radius_ellipsoid(np.stack([W, W, np.eye(3)]), np.stack([h, -h, np.zeros(3)]))
    assert one == pytest.approx(ref, rel=1e-7)
    assert batch[:2] == pytest.approx([ref, ref], rel=1e-7)

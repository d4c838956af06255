"""Acceleration radius (Cheng eqs. 12-30) against brute-force sampling of the torque set, the
thesis's closed form without gravity, and eq. 28's box formula; the sets of eq. 28's form
{x : ||W x + h|| <= 1} (the force sets) against closed forms and brute force."""
import numpy as np
import pytest
from scipy.optimize import minimize

from gravbal_analysis.core.acceleration_radius import (image_map, image_radius, radius_box_set,
                                                       radius_ellipsoid_set)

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


def _eq28(puma, t, static=None):
    """Eq. 28's W = L^-1 M J^-1 and h = L^-1 (c + static - M J^-1 Jd qd), in numpy."""
    static = t.g if static is None else static
    MJinv = t.M @ np.linalg.inv(t.J)
    W = MJinv / puma.limits[None, :, None]
    h = (static + (t.nle - t.g) - np.einsum('kij,kj->ki', MJinv, t.jdqd)) / puma.limits
    return W, h


def _sets(puma, Q, V=None):
    """(A, b, radii of image_map's set for both bounds): the torque-set image a = A u + b,
    A = J M^-1 L, b = Jd qd - J M^-1 (c + g), written out here."""
    t = puma.terms(Q, V)
    A = t.J @ np.linalg.solve(t.M, np.diag(puma.limits)[None])
    b = t.jdqd - np.einsum('kij,kj->ki', t.J, np.linalg.solve(t.M, t.nle[..., None])[..., 0])
    Ag, bg, sing = image_map(t.M, t.J, t.g, t.nle - t.g, t.jdqd, puma.limits)
    assert not sing.any()
    np.testing.assert_allclose(Ag, A, rtol=1e-12, atol=1e-12 * np.abs(A).max())
    np.testing.assert_allclose(bg, b, rtol=1e-12, atol=1e-12 * np.abs(b).max())
    return t, A, b, {bound: image_radius(Ag, bg, bound) for bound in ('ellipsoid', 'box')}


@pytest.mark.parametrize('with_velocity', [False, True])
@pytest.mark.parametrize('bound, brute', [('ellipsoid', brute_ellipsoid), ('box', brute_box)])
def test_radius_matches_brute_force(puma, rng, with_velocity, bound, brute):
    Q = random_postures(rng, 6)
    V = rng.uniform(-1.5, 1.5, Q.shape) if with_velocity else None
    t, A, b, r = _sets(puma, Q, V)
    _, h = _eq28(puma, t)
    for k in range(len(Q)):
        assert np.linalg.norm(h[k]) < 1.0          # the arm can hold itself: origin inside
        assert r[bound][k] == pytest.approx(brute(A[k], b[k]), rel=1e-6)


def test_box_radius_is_at_least_the_ellipsoid_radius(puma, rng):
    """The unit ball of normalised torques lies inside the unit cube."""
    _, _, _, r = _sets(puma, random_postures(rng, 200))
    assert np.all(r['box'] >= r['ellipsoid'] - 1e-12)


def test_box_radius_is_eq28s_closed_form(puma, rng):
    """n = 3: the parallelepiped's facets are the planes |w_i . a + h_i| = 1, so the box
    radius is min_i (1 - |h_i|) / ||w_i|| (w_i the rows of eq. 28's W)."""
    Q = random_postures(rng, 300)
    t, _, _, r = _sets(puma, Q, rng.uniform(-1.5, 1.5, Q.shape))
    W, h = _eq28(puma, t)
    ref = np.min((1.0 - np.abs(h)) / np.linalg.norm(W, axis=2), axis=1)
    assert np.allclose(r['box'], np.where(ref > 0, ref, 0.0), rtol=1e-12, atol=0.0)


def test_without_gravity_the_thesis_shortcut_holds(puma, rng):
    """h = 0: r = 1 / sqrt(lambda_max(Q)), Q = J^-T M^T L^-T L^-1 M J^-1 (sec. 2.2, last line)."""
    t = puma.terms(random_postures(rng, 50))
    W, _ = _eq28(puma, t, np.zeros_like(t.g))
    Qm = np.transpose(W, (0, 2, 1)) @ W
    expected = 1.0 / np.sqrt(np.linalg.eigvalsh(Qm)[:, -1])
    A, a0, _ = image_map(t.M, t.J, np.zeros_like(t.g), limits=puma.limits)
    assert np.allclose(image_radius(A, a0), expected, rtol=1e-12)
    assert np.allclose(radius_ellipsoid_set(W, np.zeros((50, 3))), expected, rtol=1e-12)


def test_gravity_shrinks_the_radius(puma, rng):
    """A shifted ellipsoid contains a smaller origin-centred ball than the centred one."""
    t = puma.terms(random_postures(rng, 100))
    A, a0, _ = image_map(t.M, t.J, t.g, limits=puma.limits)
    A0, a00, _ = image_map(t.M, t.J, np.zeros_like(t.g), limits=puma.limits)
    assert np.all(image_radius(A, a0) < image_radius(A0, a00))


def test_cannot_hold_gives_zero():
    W = np.eye(3)[None] * 0.1
    for h in ([1.0, 0.0, 0.0], [0.8, 0.7, 0.0], [0.0, 0.0, -3.0]):
        assert radius_ellipsoid_set(W, np.array([h]))[0] == 0.0
    assert radius_box_set(W, np.array([[1.2, 0.0, 0.0]]))[0] == 0.0
    # inside the cube but outside the ball: box still has a radius, the ellipsoid none
    r = radius_box_set(W, np.array([[0.8, 0.7, 0.0]]))[0]
    assert r == pytest.approx(0.2 / 0.1, rel=1e-12)


def test_centred_sphere_closed_form():
    """||W a + h|| <= 1 with W = I/s is a ball of radius s centred at -s h: r = s (1 - ||h||)."""
    s = 4.0
    h = np.array([[0.3, -0.2, 0.1]])
    assert radius_ellipsoid_set(np.eye(3)[None] / s, h)[0] == pytest.approx(
        s * (1 - np.linalg.norm(h)), rel=1e-12)


def test_elbow_singularity_is_flagged_not_nan(puma):
    """Forearm (elbow to wrist centre, (-0.0203, -0.4331) in frame 3) parallel to the upper arm:
    -0.0203 sin q3 - 0.4331 cos q3 = 0."""
    q3 = np.arctan2(-0.4331, 0.0203)
    t = puma.terms([[0.2, -0.4, q3]])
    A, a0, sing = image_map(t.M, t.J, t.g, limits=puma.limits)
    assert sing[0]
    for bound in ('ellipsoid', 'box'):
        r = image_radius(A, a0, bound)
        assert r[0] == 0.0 and np.isfinite(r).all()


def test_unknown_bound():
    with pytest.raises(ValueError, match='torque_bound'):
        image_radius(np.eye(3)[None], np.zeros((1, 3)), 'sphere')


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
    one = radius_ellipsoid_set(W[None], h[None])[0]
    batch = radius_ellipsoid_set(np.stack([W, W, np.eye(3)]), np.stack([h, -h, np.zeros(3)]))
    assert one == pytest.approx(ref, rel=1e-7)
    assert batch[:2] == pytest.approx([ref, ref], rel=1e-7)
    # the image form of the same set: {A u + b : ||u|| <= 1}
    from gravbal_analysis.core.acceleration_radius import radius_ellipsoid_image
    assert radius_ellipsoid_image(A[None], b[None])[0] == pytest.approx(ref, rel=1e-7)


def test_secular_equation_against_brute_force_on_the_sphere(rng):
    """The nearest point of the sphere ||z|| = 1 to p in the metric diag(1/s) (the secular
    equation, ``_nearest_boundary``) through the set ||diag(s) x + p|| <= 1 whose distance it
    is: against the minimum over 200,000 random points of the sphere (an upper bound within
    2 % here), and never above it."""
    n = 7
    s = np.sort(rng.uniform(0.2, 3.0, (n, 3)), axis=1)[:, ::-1]
    p = rng.normal(size=(n, 3))
    p *= (rng.uniform(0.1, 0.95, n) / np.linalg.norm(p, axis=1))[:, None]
    Qr, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    W = np.einsum('ij,kj->kij', Qr, s)                  # Qr diag(s_k): U = Qr, V = I
    r = radius_ellipsoid_set(W, p @ Qr.T)
    u = rng.normal(size=(200000, 3))
    z = u / np.linalg.norm(u, axis=1, keepdims=True)
    for k in range(n):
        brute = np.min(np.linalg.norm((z - p[k]) / s[k], axis=1))
        assert r[k] <= brute + 1e-12 and brute - r[k] < 2e-2 * brute


def test_a_rectangular_or_rank_deficient_set_is_the_cylinder_s(rng):
    """{x : ||W x + h|| <= 1} for W (5, 3) of rank 3 and of rank 2 (a cylinder along W's null
    space): the distance by minimising |x| over the boundary with scipy from many starts."""
    for rank in (3, 2):
        W = rng.normal(size=(5, 3))
        if rank == 2:
            W[:, 2] = W[:, 0] - 0.5 * W[:, 1]
        h = rng.normal(size=5)
        h *= 0.4 / np.linalg.norm(h)
        r = radius_ellipsoid_set(W[None], h[None])[0]
        cons = {'type': 'eq', 'fun': lambda x: np.sum((W @ x + h) ** 2) - 1.0}
        best = min(minimize(lambda x: x @ x, x0, constraints=[cons], method='SLSQP',
                            options=dict(ftol=1e-15, maxiter=500)).fun
                   for x0 in rng.normal(size=(40, 3)))
        assert r == pytest.approx(np.sqrt(best), rel=1e-6)

"""Acceleration radius for any number of joints (issue 10 point 3): the image of the torque set
{A u + a0} against brute force (the support function over all directions; the convex hull of
the zonotope's 2^n vertices) and against pycapacity's acceleration ellipsoid and polytope, on
the UR5 (6 joints), the xArm7 and the Panda (7), with and without gravity and velocity terms."""
import numpy as np
import pycapacity.robot as pyc
import pytest

from gravbal_analysis.core.acceleration_radius import (image_map, image_radius, radius_box_image,
                                                       radius_ellipsoid_image,
                                                       radius_ellipsoid_set)
from gravbal_analysis.robots.loader import load_robot

from example_robots import FullModel, brute_box, brute_ellipsoid, image, random_postures, urdf_path

ROBOTS = ('ur5', 'xarm7', 'panda')


@pytest.fixture(scope='module', params=ROBOTS)
def arm(request):
    robot = load_robot(urdf_path(request.param))
    full = FullModel(urdf_path(request.param), robot.joint_names, robot.desc.end_point)
    return robot, full


def _cases(arm, rng, n, velocity):
    """(A, a0, M, J, nle, jdqd) from Pinocchio on the whole URDF, at postures the actuators can
    hold (the origin inside the ellipsoid)."""
    robot, full = arm
    out = []
    while len(out) < n:
        q = random_postures(robot, rng, 1)[0]
        v = rng.uniform(-1.0, 1.0, robot.nq) if velocity else None
        M, nle, g, J, jdqd = full.terms(q, v)
        A, a0 = image(M, J, nle, jdqd, robot.torque_limits)
        if np.linalg.norm(np.linalg.solve(A @ A.T, a0) @ a0) < 0.9:
            out.append((A, a0, M, J, nle, jdqd))
    return out


def _gravbal(case, limits, static=None):
    A, a0, M, J, nle, jdqd = case
    return image_map(M[None], J[None], nle[None] if static is None else static[None],
                     jdqd=jdqd[None], limits=limits)


@pytest.mark.parametrize('velocity', [False, True], ids=['standing', 'moving'])
def test_radii_equal_brute_force(arm, rng, velocity):
    robot, _ = arm
    for case in _cases(arm, rng, 4, velocity):
        A, a0, _, _, _, _ = case
        Ag, a0g, singular = _gravbal(case, robot.torque_limits)
        assert not singular[0]
        assert Ag[0] == pytest.approx(A, rel=1e-9, abs=1e-9)
        r_e = radius_ellipsoid_image(Ag, a0g)[0]
        r_b = radius_box_image(Ag, a0g)[0]
        assert r_e == pytest.approx(brute_ellipsoid(A, a0), rel=1e-6)
        assert r_b == pytest.approx(brute_box(A, a0), rel=1e-6)
        assert r_b >= r_e > 0.0


def test_radii_without_gravity_are_the_smallest_semi_axis(arm, rng):
    """a0 = 0: the ellipsoid's radius is its smallest semi-axis sigma_min(A)."""
    robot, _ = arm
    for A, _, M, J, nle, jdqd in _cases(arm, rng, 3, False):
        Ag, a0g, _ = image_map(M[None], J[None], np.zeros((1, robot.nq)),
                               limits=robot.torque_limits)
        assert not np.any(a0g)
        assert radius_ellipsoid_image(Ag, a0g)[0] == pytest.approx(
            np.linalg.svd(A, compute_uv=False)[-1], rel=1e-12)
        assert radius_box_image(Ag, a0g)[0] == pytest.approx(brute_box(A, 0 * A[:, 0]),
                                                             rel=1e-9)


@pytest.mark.parametrize('velocity', [False, True], ids=['standing', 'moving'])
def test_radii_equal_pycapacity(arm, rng, velocity):
    """pycapacity's polytope {J M^-1 (tau - bias)}, shifted by Jd qd, in H-representation;
    its ellipsoid's semi-axes and axes (no bias), shifted by the same centre."""
    robot, _ = arm
    L = np.asarray(robot.torque_limits)
    for A, a0, M, J, nle, jdqd in _cases(arm, rng, 3, velocity):
        Ag, a0g, _ = image_map(M[None], J[None], nle[None], jdqd=jdqd[None], limits=L)
        poly = pyc.acceleration_polytope(J, M, L, -L, t_bias=nle)
        H, d = np.asarray(poly.H), np.asarray(poly.d).ravel()
        d = d + H @ jdqd                       # pycapacity's set has no Jd qd term
        r_poly = np.min(d / np.linalg.norm(H, axis=1))
        assert radius_box_image(Ag, a0g)[0] == pytest.approx(r_poly, rel=1e-6)
        ell = pyc.acceleration_ellipsoid(J, M, L)
        shape = np.asarray(ell.rotation) @ np.diag(ell.radii)
        assert radius_ellipsoid_image(Ag, a0g)[0] == pytest.approx(
            brute_ellipsoid(shape, a0), rel=1e-6)
        assert radius_ellipsoid_image(Ag, 0 * a0g)[0] == pytest.approx(min(ell.radii),
                                                                       rel=1e-9)


def test_three_joints_give_eq28s_radii(puma, rng):
    """n = 3: the image {A u + a0} is eq. 28's set {a : ||W a + h|| <= 1}, W = L^-1 M J^-1 and
    h = L^-1 (c + g - M J^-1 Jd qd) written out here: the same ellipsoid radius through W's SVD
    instead of A's, and the box radius min_i (1 - |h_i|) / ||w_i|| of its slabs."""
    from conftest import random_postures as puma_postures
    Q = puma_postures(rng, 200)
    V = rng.uniform(-1.5, 1.5, Q.shape)
    t = puma.terms(Q, V)
    A, a0, singular = image_map(t.M, t.J, t.g, t.nle - t.g, t.jdqd, puma.limits)
    assert not singular.any()
    MJinv = t.M @ np.linalg.inv(t.J)
    W = MJinv / puma.limits[None, :, None]
    h = (t.nle - np.einsum('kij,kj->ki', MJinv, t.jdqd)) / puma.limits
    assert radius_ellipsoid_image(A, a0) == pytest.approx(radius_ellipsoid_set(W, h), rel=1e-12)
    box = np.min((1.0 - np.abs(h)) / np.linalg.norm(W, axis=2), axis=1)
    assert radius_box_image(A, a0) == pytest.approx(np.where(box > 0, box, 0.0), rel=1e-12)


def test_random_image_sets_against_brute_force(rng):
    """Random M, J, limits and bias for n = 3 ... 7, including a joint that does not move the
    end point (a zero generator) and two parallel ones."""
    for n in range(3, 8):
        for case in range(3):
            B = rng.normal(size=(n, n))
            M = B @ B.T + n * np.eye(n)
            J = rng.normal(size=(3, n))
            if case == 1 and n > 3:
                J[:, -1] = 0.0                      # the last joint turns about the end point
            if case == 2 and n > 3:
                J[:, 1] = 2.0 * J[:, 0]             # parallel generators
            L = rng.uniform(5.0, 50.0, n)
            A, _ = image(M, J, np.zeros(n), np.zeros(3), L)
            a0 = 0.3 * np.linalg.svd(A, compute_uv=False)[-1] * rng.normal(size=3)
            assert radius_ellipsoid_image(A[None], a0[None])[0] == pytest.approx(
                brute_ellipsoid(A, a0), rel=1e-6)
            assert radius_box_image(A[None], a0[None])[0] == pytest.approx(
                brute_box(A, a0), rel=1e-6)


def test_outside_the_set_and_singular_give_zero(rng):
    n = 6
    A = rng.normal(size=(3, n))
    far = 10.0 * np.linalg.norm(A, 2) * np.array([1.0, 0.0, 0.0]) * n
    for r in (radius_ellipsoid_image(A[None], far[None]), radius_box_image(A[None], far[None])):
        assert r[0] == 0.0
    M = np.eye(n)[None]
    J = np.zeros((1, 3, n))
    J[0, :2] = rng.normal(size=(2, n))                 # rank 2: the end point cannot move in z
    A, a0, singular = image_map(M, J, np.zeros((1, n)), limits=np.ones(n))
    assert singular[0]
    for bound in ('ellipsoid', 'box'):
        assert image_radius(A, a0, bound)[0] == 0.0


def test_batched_and_single_posture_radii_agree(arm, rng):
    """The vectorised secular solver and the one-posture path give the same radii."""
    robot, _ = arm
    Q = random_postures(robot, rng, 40)
    V = rng.uniform(-1, 1, Q.shape)
    t = robot.terms(Q, V)
    A, a0, _ = image_map(t.M, t.J, t.g, t.nle - t.g, t.jdqd, robot.torque_limits)
    batch = radius_ellipsoid_image(A, a0)
    single = [radius_ellipsoid_image(A[k:k + 1], a0[k:k + 1])[0] for k in range(len(Q))]
    assert batch == pytest.approx(single, rel=1e-12, abs=1e-300)


def test_planar_task_coordinates(rng):
    """Two task coordinates (a planar arm's x, z): the same radii from the image in the plane,
    against the support function over all directions of the plane and the 2-D convex hull."""
    import itertools

    from scipy.optimize import minimize_scalar
    from scipy.spatial import ConvexHull
    ran = 0
    for n in (2, 3, 5):
        B = rng.normal(size=(n, n))
        M = B @ B.T + n * np.eye(n)
        J = rng.normal(size=(2, n))
        L = rng.uniform(5.0, 50.0, n)
        A, _ = image(M, J, np.zeros(n), np.zeros(2), L)
        bias = rng.normal(size=n)
        Ag, a0g, singular = image_map(M[None], J[None], bias[None], limits=L)
        a0 = -J @ np.linalg.solve(M, bias)
        if np.linalg.norm(np.linalg.solve(A @ A.T, a0) @ a0) >= 0.9:
            continue
        assert not singular[0] and a0g[0] == pytest.approx(a0)
        ran += 1

        def h(t, p):
            d = np.array([np.cos(t), np.sin(t)])
            return d @ a0 + np.linalg.norm(A.T @ d, ord=p)
        ts = np.linspace(0, 2 * np.pi, 20001)
        for p, radius in ((2, radius_ellipsoid_image), (1, radius_box_image)):
            k = int(np.argmin([h(t, p) for t in ts]))
            best = minimize_scalar(h, bounds=(ts[max(k - 1, 0)], ts[min(k + 1, len(ts) - 1)]),
                                   args=(p,), method='bounded',
                                   options=dict(xatol=1e-13)).fun
            assert radius(Ag, a0g)[0] == pytest.approx(best, rel=1e-6)
        S = np.array(list(itertools.product((-1.0, 1.0), repeat=n)))
        hull = ConvexHull(S @ A.T + a0)
        dist = -hull.equations[:, 2] / np.linalg.norm(hull.equations[:, :2], axis=1)
        assert radius_box_image(Ag, a0g)[0] == pytest.approx(dist.min(), rel=1e-9)
    assert ran == 3

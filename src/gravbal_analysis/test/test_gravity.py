"""g(q) of the unbalanced PUMA against a closed form derived by hand (the shape of Hou 1980,
lines 180-194: T1 = 0, T2 = (m3 l2 + m2 c2) g cos(q2) + ..., T3 = m3 c3 g sin(q2 + q3))."""
import numpy as np
import pytest

from conftest import random_postures

G = 9.81
M2, X2, Y2 = 17.4, 0.068, 0.006                     # upper arm: mass, in-plane centre (frame 2)
M3, X3, Y3 = 4.8, 0.0, -0.070                       # forearm, frame 3
MW, XW, YW = 1.25, -0.0203, -0.4141                 # wrist point, frame 3 (data file reading)
A2 = 0.4318


def closed_form(q):
    """Height of a point (x, y) of frame 2 is -x sin q2 - y cos q2; frame 3's origin is at height
    -a2 sin q2 and its in-plane axes are turned by q2 + q3. V = g * sum m h, g_i = dV/dq_i."""
    _, q2, q3 = q
    s2, c2, s23, c23 = np.sin(q2), np.cos(q2), np.sin(q2 + q3), np.cos(q2 + q3)
    mx3 = M3 * X3 + MW * XW
    my3 = M3 * Y3 + MW * YW
    t3 = G * (-mx3 * c23 + my3 * s23)
    t2 = G * M2 * (-X2 * c2 + Y2 * s2) - G * (M3 + MW) * A2 * c2 + t3
    return np.array([0.0, t2, t3])


def test_gravity_matches_hand_closed_form(puma, rng):
    Q = random_postures(rng, 200)
    g = puma.gravity(Q)
    for q, gq in zip(Q, g):
        assert np.allclose(gq, closed_form(q), atol=1e-10)


def test_gravity_is_the_gradient_of_potential_energy(puma, rng):
    Q = random_postures(rng, 20)
    h = 1e-6
    for q in Q:
        fd = [(puma.potential_energy(q + h * e)[0] - puma.potential_energy(q - h * e)[0]) / (2 * h)
              for e in np.eye(3)]
        assert np.allclose(puma.gravity(q)[0], fd, atol=1e-6)


def test_joint_1_carries_no_gravity_and_q1_does_not_matter(puma, rng):
    Q = random_postures(rng, 30)
    g = puma.gravity(Q)
    assert np.max(np.abs(g[:, 0])) < 1e-12
    Q2 = Q.copy()
    Q2[:, 0] += 1.234
    assert np.allclose(puma.gravity(Q2), g, atol=1e-12)


def test_value_at_the_readme_posture(puma):
    # q = (0, -0.5, 3.0): by hand, g2 = -38.3786 N m, g3 = -5.2111 N m
    assert puma.gravity([0.0, -0.5, 3.0])[0] == pytest.approx([0.0, -38.37864, -5.21107], abs=1e-4)

"""The Delta's closed-form model (Baradat et al. 2008, eqs. 5-8, 13-14) against independent
derivations: finite differences of the forward kinematics and of the potential energy, the
leg-length constraints themselves, and the energy balance of a motion."""
import math

import numpy as np
import pytest

from gravbal_analysis.core.errors import RequestError
from gravbal_analysis.models.delta import SingularPostureError, UnreachableError
from gravbal_analysis.mechanisms.pantograph import line_circle_trajectory
from gravbal_analysis.models.description import DeltaDescription, load_description

from delta_reference import centre_jacobians, constraint_matrices, static_torque_terms


def workspace_points(rng, n):
    """Random platform positions inside the data file's workspace cylinder."""
    r = 0.7 * np.sqrt(rng.uniform(0, 1, n))
    a = rng.uniform(-np.pi, np.pi, n)
    return np.stack([r * np.cos(a), r * np.sin(a), rng.uniform(-1.3, -0.7, n)], axis=1)


def test_description_is_the_papers_numerical_example(delta_desc):
    assert isinstance(delta_desc, DeltaDescription) and delta_desc.kind == 'delta'
    g, m = delta_desc.geometry, delta_desc.masses
    assert (g.arm_length, g.forearm_length) == (0.75, 0.95)
    assert (m.arm, m.forearm, m.elbow, m.platform) == (2.3, 5.2, 3.1, 79.0)
    assert m.arm_centre * g.arm_length == pytest.approx(0.375)       # l_AiP1i
    assert m.forearm_centre * g.forearm_length == pytest.approx(0.475)   # l_BiP2i
    assert np.allclose(np.diff(g.actuator_angles_deg), 120.0)


def test_malformed_delta_description(tmp_path):
    bad = tmp_path / 'bad.yaml'
    bad.write_text('kind: delta\nname: x\ngravity: [0, 0, -9.81]\n')
    with pytest.raises(ValueError, match='malformed Delta'):
        load_description(str(bad))


def test_round_trip_forward_of_inverse(delta, rng):
    P = workspace_points(rng, 2000)
    theta = delta.inverse_kinematics(P)
    assert np.max(np.abs(delta.forward_kinematics(theta) - P)) < 1e-9
    # and inverse of forward: the elbows-out branch is the one forward kinematics assembles
    assert np.max(np.abs(delta.inverse_kinematics(delta.forward_kinematics(theta)) - theta)) < 1e-9


def test_legs_have_their_lengths(delta, rng):
    """The solution satisfies the closure |C_i - B_i| = l_B, written out here by hand."""
    P = workspace_points(rng, 200)
    theta = delta.inverse_kinematics(P)
    R, r, la, lb = 0.25, 0.10, 0.75, 0.95
    for p, th in zip(P, theta):
        for i, phi in enumerate(np.radians([0.0, 120.0, 240.0])):
            u = np.array([math.cos(phi), math.sin(phi), 0.0])
            B = R * u + la * (math.cos(th[i]) * u - math.sin(th[i]) * np.array([0, 0, 1.0]))
            assert np.linalg.norm(p + r * u - B) == pytest.approx(lb, abs=1e-12)
            # elbows out: the arm is above the line from A_i to C_i in the leg's plane
            AC = p + r * u - R * u
            assert th[i] < math.atan2(-AC[2], AC @ u)


def test_jacobian_against_finite_differences_of_forward_kinematics(delta, rng):
    theta = delta.inverse_kinematics(workspace_points(rng, 100))
    J = delta.jacobian(theta)
    h = 1e-6
    fk = delta.forward_kinematics
    fd = np.stack([(fk(theta + h * e) - fk(theta - h * e))
                   / (2 * h) for e in np.eye(3)], axis=2)
    assert np.max(np.abs(J - fd)) < 1e-7


def test_centre_jacobians_against_finite_differences(delta, rng):
    """Eq. 8: the Jacobians of P_1i (mid-arm), P_2i (mid-parallelogram), B_i and P."""
    theta = delta.inverse_kinematics(workspace_points(rng, 30))
    jac = centre_jacobians(delta, theta)
    R, r, la = 0.25, 0.10, 0.75
    u = np.stack([np.cos(np.radians([0, 120, 240])), np.sin(np.radians([0, 120, 240])),
                  np.zeros(3)], axis=1)

    def points(th):
        P = delta.forward_kinematics(th)
        B = R * u + la * (np.cos(th)[..., None] * u - np.sin(th)[..., None] * [0, 0, 1.0])
        C = P[:, None] + r * u
        return {'J1': (R * u + B) / 2, 'J2': (B + C) / 2, 'J3': B}

    h = 1e-6
    for key in ('J1', 'J2', 'J3'):
        fd = np.stack([(points(theta + h * e)[key] - points(theta - h * e)[key]) / (2 * h)
                       for e in np.eye(3)], axis=3)
        assert np.max(np.abs(jac[key] - fd)) < 1e-7, key


def test_static_torques_are_the_gradient_of_the_potential_energy(delta, rng):
    """Eqs. 5-7 against dV/dtheta by finite differences, V written out here by hand."""
    theta = delta.inverse_kinematics(workspace_points(rng, 100))
    g, la = 9.81, 0.75
    m1, m2, m3, m = 2.3, 5.2, 3.1, 79.0

    def V(th):
        zP = delta.forward_kinematics(th)[:, 2]
        zB = -la * np.sin(th)                        # A_i at z = 0
        return g * (m1 * (zB / 2).sum(1) + m2 * ((zB + zP[:, None]) / 2).sum(1)
                    + m3 * zB.sum(1) + m * zP)

    h = 1e-6
    fd = np.stack([(V(theta + h * e) - V(theta - h * e)) / (2 * h) for e in np.eye(3)], axis=1)
    tau = delta.static_torque(theta)
    assert np.max(np.abs(tau - fd)) < 1e-5
    assert np.max(np.abs(delta.potential_energy(theta) - V(theta))) < 1e-9
    # eq. 5's four terms add up, and the platform's (eq. 7) is J^T of its weight
    terms = static_torque_terms(delta, theta)
    J = delta.jacobian(theta)
    assert np.allclose(terms[:, 3], m * g * J[:, 2, :], atol=1e-10)


def test_constraint_matrices_give_the_jacobian(delta, rng):
    """Eq. 14's B_3i A_{i,i+3} is -J_3i: J = -B diag(A_{i,i+3})."""
    theta = delta.inverse_kinematics(workspace_points(rng, 50))
    A, B = constraint_matrices(delta, theta)
    diag = A[:, np.arange(3), np.arange(3) + 3]
    assert np.allclose(-B * diag[:, None, :], delta.jacobian(theta), atol=1e-12)


def _kinetic_energy(delta, theta, thd, lumping, n_rod=401):
    """Kinetic energy summed point by point: arms (uniform rods about the axis), elbow joint
    masses, platform, and the parallelograms either lumped at their ends or as uniform rods
    (numerical quadrature of the rod's points)."""
    P = delta.forward_kinematics(theta)
    J = delta.jacobian(theta, P)
    vP = np.einsum('nij,nj->ni', J, thd)
    la = 0.75
    _, dB, _ = delta.elbows(theta)
    vB = dB * thd[..., None]
    T = 0.5 * (2.3 * la ** 2 / 3) * (thd ** 2).sum(1) + 0.5 * 3.1 * (vB ** 2).sum((1, 2))
    T = T + 0.5 * 79.0 * (vP ** 2).sum(1)
    if lumping == 'half':
        T = T + 0.5 * 2.6 * ((vB ** 2).sum((1, 2)) + 3 * (vP ** 2).sum(1))
    else:
        s = np.linspace(0, 1, n_rod)
        w = np.full(n_rod, 1.0 / (n_rod - 1))
        w[[0, -1]] /= 2                               # trapezoidal rule
        s4 = s[None, None, :, None]
        v = (1 - s4) * vB[:, :, None] + s4 * vP[:, None, None]
        T = T + 0.5 * 5.2 * np.einsum('s,nksj,nksj->n', w, v, v)
    return T


@pytest.mark.parametrize('lumping', ['half', 'rod'])
def test_mass_matrix_is_the_kinetic_energy(delta, rng, lumping):
    theta = delta.inverse_kinematics(workspace_points(rng, 20))
    thd = rng.normal(size=theta.shape)
    M = delta.mass_matrix(theta, lumping=lumping)
    T = 0.5 * np.einsum('ni,nij,nj->n', thd, M, thd)
    assert np.allclose(T, _kinetic_energy(delta, theta, thd, lumping), rtol=1e-5)


@pytest.mark.parametrize('lumping', ['half', 'rod'])
def test_inverse_dynamics_balances_the_energy(delta, delta_desc, lumping):
    """Along the fastest Table 2 motion, the actuators' power tau . thd equals d(T + V)/dt
    (central differences in time of the energies computed point by point)."""
    spec = dict(delta_desc.trajectory, time_step=1e-4)
    tr = line_circle_trajectory(spec, 4.13, 1.57)
    k = np.arange(50, len(tr.t) - 50, 97)                 # samples away from the ends
    th, thd, thdd = delta.joint_motion(tr.P, tr.Pd, tr.Pdd)
    tau = delta.inverse_dynamics(th[k], thd[k], thdd[k], lumping=lumping)
    power = np.einsum('ni,ni->n', tau, thd[k])

    def energy(idx):
        return (_kinetic_energy(delta, th[idx], thd[idx], lumping, 201)
                + delta.potential_energy(th[idx]))

    dE = (energy(k + 1) - energy(k - 1)) / (2 * 1e-4)
    # the trapezoid's acceleration jumps: drop samples whose stencil straddles a jump
    smooth = np.linalg.norm(tr.Pdd[k + 1] - tr.Pdd[k - 1], axis=1) < 0.01
    assert smooth.sum() > 100
    assert np.max(np.abs(power - dE)[smooth]) < 1e-3 * np.max(np.abs(power))


def test_rod_lumping_removes_a_third_rod_inertia(delta, rng):
    """The lumped pair gives the parallelogram m l^2/4 of rotary inertia, the rod m l^2/12:
    the difference of the mass matrices is m_2/6 sum D_i^T D_i, positive semidefinite."""
    theta = delta.inverse_kinematics(workspace_points(rng, 20))
    dM = delta.mass_matrix(theta) - delta.mass_matrix(theta, lumping='rod')
    assert np.all(np.linalg.eigvalsh(dM) > -1e-12)
    assert np.all(np.linalg.eigvalsh(delta.mass_matrix(theta, lumping='rod')) > 0)


@pytest.mark.parametrize('P, match', [
    ([[0.0, 0.0, -1.9]], 'outside'),
    ([[2.0, 0.0, -0.5]], 'outside'),
    ([[0.0, math.nan, -1.0]], 'finite'),
    ([[0.0, 0.0]], 'rows of 3'),
])
def test_unreachable_and_bad_positions(delta, P, match):
    with pytest.raises(RequestError, match=match):
        delta.inverse_kinematics(P)


def test_unassemblable_angles(delta):
    """Arm 1 pointing inwards, arms 2-3 outwards: the spheres of radius l_B about the S_i have
    nearly collinear centres and no common point."""
    with pytest.raises(UnreachableError, match='cannot be assembled'):
        delta.forward_kinematics([[math.pi, 0.0, 0.0]])
    with pytest.raises(RequestError, match='finite'):
        delta.forward_kinematics([[0.1, math.inf, 0.1]])


def test_serial_singularity(delta):
    """Every leg stretched (arm and parallelogram aligned) towards the platform straight below
    at z = -sqrt((l_A + l_B)^2 - (R - r)^2): the arm points along (-(R - r) u_i, z),
    theta_i = atan2(-z, -(R - r))."""
    z = -math.sqrt((0.75 + 0.95) ** 2 - 0.15 ** 2)
    th = math.atan2(-z, -0.15)
    with pytest.raises(SingularPostureError, match='serial singularity'):
        delta.forward_kinematics([[th, th, th]])
    assert delta.forward_kinematics([[th, th, th]], check=False)[0] == pytest.approx(
        [0.0, 0.0, z], abs=1e-9)


def test_parallel_singularity(delta):
    """Where the two assemblies of the platform merge (the edge of the assemblable angles), the
    platform lies in the plane of the spheres' centres, so the parallelograms are coplanar.
    Bisect theta_1 between an assembled and an unassembled posture to reach that edge."""
    lo, hi = 0.0, math.pi                           # (lo, 0, 0) assembles, (pi, 0, 0) does not
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        ok = np.isfinite(delta.forward_kinematics([[mid, 0.0, 0.0]], check=False)[0, 0])
        lo, hi = (mid, hi) if ok else (lo, mid)
    with pytest.raises(SingularPostureError, match='parallel singularity'):
        delta.forward_kinematics([[lo, 0.0, 0.0]])
    # the same family just before the edge is regular
    delta.forward_kinematics([[lo - 0.2, 0.0, 0.0]])


def test_degenerate_assembly_is_singular(delta):
    """cos theta = -(R - r)/l_A puts every S_i on the base axis: the platform could slide on a
    sphere, which is reported as a parallel singularity, not as unreachable."""
    th = math.acos(-0.15 / 0.75)
    with pytest.raises(SingularPostureError, match='parallel singularity'):
        delta.forward_kinematics([[th, th, th]])

"""The Delta's one implementation (``models.delta._kinematics``, ``models.delta_stiffness.
_stiffness``), at one posture and in batches, against derivations written out here:

* forward kinematics: the closure |C_i - B_i| = l_B of every leg (hand-written B_i, C_i) and the
  working assembly (the platform below the elbows);
* J: central differences of the forward kinematics; Jd thd: second differences along
  theta(t) = theta + t thd; tau_st: central differences of the potential energy V (written out
  here); M: the lumped kinetic energy 1/2 I_leg |thd|^2 + 1/2 m_P |J thd|^2 with the differenced
  J; nle = tau_st + m_P J^T Jd thd (Lagrange's equations of that energy);
* the singularity measures: the determinants of the constraint Jacobians of
  Gamma_i(P, theta) = |P + r u_i - B_i(theta)|^2 - l_B^2, by central differences;
* the elastic errors of a reply: the flexibility method of test_delta_elastic, and the reply's
  refusal at the constraint singularity from the hand-written unit normals.

Tolerances state the differences' truncation and rounding: h = 1e-6 rad central differences
are good to ~1e-8 relative, second differences (h = 1e-4) to ~1e-6."""
import numpy as np
import pytest

from gravbal_analysis.analysis.requests import make_analyzer
from gravbal_analysis.models.delta import SINGULAR_TOL, SingularPostureError, UnreachableError
from gravbal_analysis.robots.loader import load_robot

from delta_reference import static_torque_terms
from test_delta_elastic import (G_ACC, LA, LB, R_BASE, R_PLAT, flexibility_solution,
                                workspace_points)

M_ARM, M_FORE, M_ELBOW, M_PLAT = 2.3, 5.2, 3.1, 79.0          # data/delta.yaml (sec. 3.1)
PHI = np.radians([0.0, 120.0, 240.0])
U = np.stack([np.cos(PHI), np.sin(PHI), np.zeros(3)], axis=1)
EZ = np.array([0.0, 0.0, 1.0])


@pytest.fixture(scope='module')
def robot():
    return load_robot('delta')


@pytest.fixture(scope='module')
def points():
    """300 random platform positions in the workspace cylinder."""
    return workspace_points(np.random.default_rng(20261222), 300)


@pytest.fixture(scope='module')
def postures(robot, points):
    """Their actuated angles (closed-form inverse kinematics)."""
    return robot.model.inverse_kinematics(points)


def elbows(th):
    """B_i (N, 3, 3), written out: A_i + l_A (cos theta_i u_i - sin theta_i e_z)."""
    c, s = np.cos(th)[..., None], np.sin(th)[..., None]
    return R_BASE * U + LA * (c * U - s * EZ)


def potential(th, P):
    """V = g (sum m_1 z_mid-arm + m_2 z_mid-parallelogram + m_3 z_B + m z_P)."""
    B = elbows(th)
    zA = np.zeros(3)
    z1 = 0.5 * (zA + B[..., 2])
    z2 = 0.5 * (B[..., 2] + P[:, None, 2])
    return G_ACC * (M_ARM * z1.sum(1) + M_FORE * z2.sum(1) + M_ELBOW * B[..., 2].sum(1)
                    + M_PLAT * P[:, 2])


def one_and_batch(f, Q):
    """f at every posture alone and at all of them in one call (one implementation serves
    both: each is checked against the derivation)."""
    return [np.concatenate([f(Q[k:k + 1]) for k in range(len(Q))]), f(Q)]


def test_forward_kinematics_closes_every_leg(robot, points, postures):
    """Every leg closes; of the two assemblies (P and its mirror image across the plane of the
    spheres' centres S_i = B_i - r u_i) P is the lower one, the point the angles came from."""
    m = robot.model
    B = elbows(postures)
    S = B - R_PLAT * U
    n = np.cross(S[:, 1] - S[:, 0], S[:, 2] - S[:, 0])
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    for P in one_and_batch(m.forward_kinematics, postures):
        legs = np.linalg.norm(P[:, None, :] + R_PLAT * U - B, axis=-1)
        assert np.abs(legs - LB).max() < 1e-12 * LB
        mirror = P - 2 * np.einsum('ni,ni->n', P - S[:, 0], n)[:, None] * n
        assert (P[:, 2] < mirror[:, 2]).all()
        assert np.abs(P - points).max() < 1e-12


def fd_jacobian(m, Q, h=1e-6):
    return np.stack([(m.forward_kinematics(Q + h * e) - m.forward_kinematics(Q - h * e))
                     / (2 * h) for e in np.eye(3)], axis=2)


def test_terms_against_finite_differences(robot, postures):
    m = robot.model
    Q = postures[:60]
    rng = np.random.default_rng(7)
    V = rng.uniform(-3, 3, Q.shape)
    P = m.forward_kinematics(Q)
    J = fd_jacobian(m, Q)
    h = 1e-6
    g = np.stack([(potential(Q + h * e, m.forward_kinematics(Q + h * e))
                   - potential(Q - h * e, m.forward_kinematics(Q - h * e))) / (2 * h)
                  for e in np.eye(3)], axis=1)
    m_P = M_PLAT + 1.5 * M_FORE                  # the platform and half of each parallelogram
    I_leg = robot.model.desc.masses.arm_inertia + (M_ELBOW + 0.5 * M_FORE) * LA ** 2
    M = I_leg * np.eye(3) + m_P * np.einsum('nji,njk->nik', J, J)
    k = 1e-4
    jdqd = (m.forward_kinematics(Q + k * V) - 2 * P + m.forward_kinematics(Q - k * V)) / k ** 2
    nle = g + m_P * np.einsum('nji,nj->ni', J, jdqd)
    for size in (1, 60):
        parts = [m.terms(Q[j:j + size], V[j:j + size]) for j in range(0, len(Q), size)]
        t = {f: np.concatenate([getattr(p, f) for p in parts])
             for f in ('J', 'g', 'M', 'jdqd', 'nle')}
        assert np.allclose(t['J'], J, rtol=0, atol=1e-8 * np.abs(J).max())
        assert np.allclose(t['g'], g, rtol=0, atol=1e-8 * np.abs(g).max())
        assert np.allclose(t['M'], M, rtol=0, atol=1e-8 * np.abs(M).max())
        assert np.allclose(t['jdqd'], jdqd, rtol=0, atol=1e-5 * np.abs(jdqd).max())
        assert np.allclose(t['nle'], nle, rtol=0, atol=1e-6 * np.abs(nle).max())
        still = m.terms(Q[:size])
        assert np.array_equal(still.nle, still.g) and not still.jdqd.any()
    # the public pieces are the same terms
    assert np.allclose(m.static_torque(Q, P), g, rtol=0, atol=1e-8 * np.abs(g).max())
    assert np.allclose(m.mass_matrix(Q, P), M, rtol=0, atol=1e-8 * np.abs(M).max())
    assert np.allclose(m.jdqd(Q, V, P), jdqd, rtol=0, atol=1e-5 * np.abs(jdqd).max())
    # eq. 5's four terms, from the per-body Jacobians of eq. 8, sum to the lumped tau_st
    assert np.allclose(static_torque_terms(m, Q, P).sum(axis=1), g, rtol=0,
                       atol=1e-8 * np.abs(g).max())


def constraint(P, th):
    """Gamma_i = |P + r u_i - B_i(theta)|^2 - l_B^2, (N, 3)."""
    return (np.square(P[:, None, :] + R_PLAT * U - elbows(th)).sum(-1)) - LB ** 2


def test_singularity_measures_are_the_constraint_jacobians(robot, postures):
    """serial_i = |dGamma_i/dtheta_i| / (2 l_A l_B), parallel = |det dGamma/dP| / (8 l_B^3)."""
    m = robot.model
    Q = postures[:80]
    P = m.forward_kinematics(Q)
    h = 1e-6
    dth = np.stack([(constraint(P, Q + h * e) - constraint(P, Q - h * e)) / (2 * h)
                    for e in np.eye(3)], axis=2)
    dP = np.stack([(constraint(P + h * e, Q) - constraint(P - h * e, Q)) / (2 * h)
                   for e in np.eye(3)], axis=2)
    assert np.abs(dth - np.einsum('nii->ni', dth)[..., None] * np.eye(3)).max() < 1e-6
    serial = np.abs(np.einsum('nii->ni', dth)) / (2 * LA * LB)
    parallel = np.abs(np.linalg.det(dP)) / (8 * LB ** 3)
    for k in (0, 1):
        got = one_and_batch(lambda q: m.singularity_measures(q, m.forward_kinematics(q))[k], Q)
        want = (serial, parallel)[k]
        for x in got:
            assert np.allclose(x, want, rtol=1e-7, atol=0)


def test_bad_postures_raise_in_one_and_in_many(robot, postures):
    model = robot.model
    Q = postures[:120].copy()
    Q[1] = [np.pi, 0.0, 0.0]                                   # cannot be assembled
    for rows, k in ((Q[1:2], 0), (Q[:3], 1), (Q, 1)):
        with pytest.raises(UnreachableError, match='cannot be assembled'):
            model.terms(rows)
        P = model.forward_kinematics(rows, check=False)       # unchecked: NaN where unassembled
        assert np.isnan(P[k]).all() and np.isfinite(np.delete(P, k, axis=0)).all()
    th = np.arccos(-0.15 / 0.75)                                # every S_i on the base axis
    Q[1] = [th, th, th]
    for rows in (Q[1:2], Q):
        with pytest.raises(SingularPostureError, match='parallel singularity'):
            model.terms(rows)
    z = -np.sqrt((0.75 + 0.95) ** 2 - 0.15 ** 2)                # every leg stretched
    Q[1] = np.arctan2(-z, -0.15)
    for rows in (Q[1:2], Q):
        with pytest.raises(SingularPostureError, match='serial singularity'):
            model.forward_kinematics(rows)


def unit_normal_det(th, P):
    """|det(n_1, n_2, n_3)|, n_i = v_i x e_i / |.|, written out."""
    v = np.cross(EZ, U)
    e = P[None, :] + R_PLAT * U - elbows(th[None])[0]
    n = np.cross(v, e)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    return abs(np.linalg.det(n))


@pytest.mark.parametrize('mechanism', ['pantograph', 'none'])
def test_reply_elastic_fields_are_the_flexibility_method(mechanism):
    """/evaluate_posture's elastic errors at one posture, with 12.5 kg more at the platform:
    the flexibility method (eq. 22-23, own weight, 70 kg device and the payload, F_bal)."""
    an = make_analyzer('delta')
    rng = np.random.default_rng(31)
    Ps = workspace_points(rng, 6)
    th = an.robot.model.inverse_kinematics(Ps)
    F = an.balanced(mechanism).F
    g = np.array([0.0, 0.0, -G_ACC])
    d = an.robot.stiffness.data.rod_spacing
    for q, P in zip(th, Ps):
        rep = an.report(mechanism, q.tolist(), (), 0.0, '', 12.5)
        W = np.concatenate([(M_PLAT + 12.5) * g, np.zeros(3)])
        ref = flexibility_solution(q, P, W, d, 0.534, 1.5826e-6, arm_load=M_ARM * g / LA,
                                   tip_loads=M_ELBOW * g, rod_weight=M_FORE / 2 * g)
        bal = flexibility_solution(q, P, W + F * np.eye(6)[2], d, 0.534, 1.5826e-6,
                                   arm_load=M_ARM * g / LA, tip_loads=M_ELBOW * g,
                                   rod_weight=M_FORE / 2 * g)
        scale = np.abs(ref).max()
        assert np.allclose(rep.elastic_displacement_unbalanced, ref, rtol=0, atol=1e-9 * scale)
        assert np.allclose(rep.elastic_displacement, bal, rtol=0, atol=1e-9 * scale)


def test_reply_at_the_constraint_singularity_has_no_elastic_errors():
    """On the upper rim y = 0, z = -0.7 m the parallelograms' normals become coplanar (found
    here by bisection on the hand-written determinant): the reply says so and has no elastic
    fields; a little farther in it has them."""
    an = make_analyzer('delta')
    m = an.robot.model

    def signed(x):
        P = np.array([x, 0.0, -0.7])
        th = m.inverse_kinematics(P[None])[0]
        v = np.cross(EZ, U)
        e = P + R_PLAT * U - elbows(th[None])[0]
        n = np.cross(v, e)
        return np.linalg.det(n / np.linalg.norm(n, axis=1, keepdims=True))

    lo, hi = 0.6, 0.7
    assert signed(lo) * signed(hi) < 0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if signed(lo) * signed(mid) <= 0 else (mid, hi)
    for x, singular in ((lo, True), (lo - 0.02, False)):
        P = np.array([x, 0.0, -0.7])
        q = m.inverse_kinematics(P[None])[0]
        assert (unit_normal_det(q, P) < SINGULAR_TOL) == singular
        rep = an.report('pantograph', q.tolist())
        if singular:
            assert rep.elastic_displacement == [] == rep.elastic_displacement_unbalanced
            assert rep.message.endswith('constraint singularity (the three parallelograms\' '
                                        'normals are coplanar, the platform can turn)')
        else:
            assert len(rep.elastic_displacement) == 6
            assert 'no elastic displacement' not in rep.message


def test_a_singular_stiffness_system_raises(robot, postures):
    """Rods that carry nothing (the kernel's rod stiffness E A / l_B set to 0): K = 0 and its
    solve refuses (LinAlgError), one posture and many alike, instead of returning numbers."""
    from gravbal_analysis.models.delta_stiffness import DeltaStiffness
    s = DeltaStiffness(robot.model)
    s._c = s._c.copy()
    s._c[39] = 0.0                                   # k_rod in the kernel's constants
    Q = postures[:5]
    P = robot.model.forward_kinematics(Q)
    for rows in (slice(0, 1), slice(0, 5)):
        with pytest.raises(np.linalg.LinAlgError):
            s.displacements(Q[rows], P[rows])
    assert np.isfinite(DeltaStiffness(robot.model).displacements(Q, P)[0]).all()

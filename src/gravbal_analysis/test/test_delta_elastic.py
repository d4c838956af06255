"""The Delta's stiffness and elastic errors (Baradat et al. 2008, sec. 5, eqs. 22-23, Tables 4-5)
against independent derivations: closed-form cantilever deflections (Timoshenko beam), the
flexibility method of the statically determinate structure (rod forces from the platform's
equilibrium, arm deflections from the cantilever formulas, the platform from the rods'
compatibility), the robot's symmetry, and Table 5."""
import dataclasses
import math

import numpy as np
import pytest

from gravbal_analysis.analysis import elastic as el
from gravbal_analysis.core.errors import RequestError
from gravbal_analysis.mechanisms import pantograph as pg
from gravbal_analysis.models.delta import DeltaModel, SingularPostureError, UnreachableError
from gravbal_analysis.models.delta_stiffness import DeltaStiffness, beam_element_stiffness
from gravbal_analysis.models.description import load_description

G_ACC = 9.81
E, NU = 70e9, 0.346                     # Table 4
G_SHEAR = E / (2 * (1 + NU))
ARM = dict(A=1.124e-3, I=7.913e-7)      # Table 4, links A_iB_i
ROD_A = 1.773e-4                        # Table 4, parallelogram links
LA, LB, R_BASE, R_PLAT = 0.75, 0.95, 0.25, 0.10


@pytest.fixture(scope='module')
def stiffness(delta):
    return DeltaStiffness(delta)


@pytest.fixture(scope='module')
def plane_map(stiffness):
    """Fig. 11 / Table 5: the z = -1 m plane of the workspace (r <= 0.7 m), 0.01 m grid."""
    return el.elastic_map(stiffness, -1.0, force=931.0, spacing=0.01)


def workspace_points(rng, n, radius=0.7):
    r = radius * np.sqrt(rng.uniform(0, 1, n))
    a = rng.uniform(-np.pi, np.pi, n)
    return np.stack([r * np.cos(a), r * np.sin(a), rng.uniform(-1.3, -0.7, n)], axis=1)


# -- closed forms written out here, independent of the module ---------------------------------

def cantilever_compliance(w, L, A, I, J, kappa):  # noqa: E741 (I: the area moment)
    """Tip (u, theta) per tip (force, moment) of a clamped round-section beam along w:
    u = L/EA f_ax + (L^3/3EI + L/kGA) f_tr + L^2/2EI m x w,
    theta = L^2/2EI w x f + L/EI m_tr + L/GJ m_ax."""
    P = np.outer(w, w)
    Q = np.eye(3) - P
    W = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
    shear = L / (kappa * G_SHEAR * A) if kappa > 0 else 0.0
    C = np.zeros((6, 6))
    C[:3, :3] = L / (E * A) * P + (L ** 3 / (3 * E * I) + shear) * Q
    C[:3, 3:] = -L ** 2 / (2 * E * I) * W          # m x w = -[w]x m
    C[3:, :3] = L ** 2 / (2 * E * I) * W           # w x f
    C[3:, 3:] = L / (E * I) * Q + L / (G_SHEAR * J) * P
    return C


def leg_points(th, P, d):
    """Hand-written geometry of the three legs: A, B, the rod tops T and bottoms L (+/-)."""
    legs = []
    for i, phi in enumerate(np.radians([0.0, 120.0, 240.0])):
        u = np.array([math.cos(phi), math.sin(phi), 0.0])
        v = np.array([-math.sin(phi), math.cos(phi), 0.0])
        A = R_BASE * u
        B = A + LA * (math.cos(th[i]) * u - math.sin(th[i]) * np.array([0, 0, 1.0]))
        C = P + R_PLAT * u
        e = (C - B) / LB
        for s in (1, -1):
            legs.append(dict(leg=i, A=A, B=B, w=(B - A) / LA, e=e,
                             T=B + s * d / 2 * v, L=C + s * d / 2 * v))
    return legs


def flexibility_solution(th, P, wrench, d, kappa, J, arm_load=None, tip_loads=None,
                         rod_weight=(0.0, 0.0, 0.0)):
    """dX of the platform by the flexibility method (statically determinate structure).

    wrench: external (F, M) at P. arm_load: uniform line load vector on every arm (N/m).
    tip_loads: a force at every B (the elbows). rod_weight: each rod's weight vector is split
    half to each end.
    """
    rods = leg_points(th, P, d)
    rod_weight = np.asarray(rod_weight, float)
    # platform equilibrium: sum_j -t_j (e_j, (L_j - P) x e_j) + W + bottom halves = 0
    G = np.array([np.concatenate([r['e'], np.cross(r['L'] - P, r['e'])]) for r in rods]).T
    W = np.array(wrench, float).copy()
    for r in rods:
        f = 0.5 * rod_weight
        W += np.concatenate([f, np.cross(r['L'] - P, f)])
    t = np.linalg.solve(G, W)
    k = E * ROD_A / LB
    elong = t / k
    rhs = np.zeros(6)
    for i in range(3):
        mine = [j for j, r in enumerate(rods) if r['leg'] == i]
        B, w = rods[mine[0]]['B'], rods[mine[0]]['w']
        f, m = np.zeros(3), np.zeros(3)
        for j in mine:
            fj = t[j] * rods[j]['e'] + 0.5 * rod_weight
            f += fj
            m += np.cross(rods[j]['T'] - B, fj)
        if tip_loads is not None:
            f += tip_loads
        q = cantilever_compliance(w, LA, ARM['A'], ARM['I'], J, kappa) @ np.concatenate([f, m])
        if arm_load is not None:          # uniform load: qL^4/8EI + qL^2/2kGA, qL^3/6EI
            qa = arm_load
            qt = qa - w * (w @ qa)
            shear = LA ** 2 / (2 * kappa * G_SHEAR * ARM['A']) if kappa > 0 else 0.0
            q[:3] += (LA ** 4 / (8 * E * ARM['I']) + shear) * qt + LA ** 2 / (2 * E * ARM['A']) \
                * w * (w @ qa)
            q[3:] += LA ** 3 / (6 * E * ARM['I']) * np.cross(w, qa)
        for j in mine:
            uT = q[:3] + np.cross(q[3:], rods[j]['T'] - B)
            rhs[j] = elong[j] + rods[j]['e'] @ uT
    return np.linalg.solve(G.T, rhs)


# -- the arm: one leg's beam against the cantilever formulas ----------------------------------

@pytest.mark.parametrize('kappa', [0.534, 0.0])
def test_arm_tip_stiffness_is_the_cantilever_closed_form(delta, kappa, rng):
    """The arm's tip block of the 12x12 Timoshenko element, rotated to the base frame, inverts to
    the closed-form cantilever compliance (axial, bending + shear, torsion)."""
    data = dataclasses.replace(delta.desc.stiffness, arm=dataclasses.replace(
        delta.desc.stiffness.arm, shear_coefficient=kappa))
    s = DeltaStiffness(delta, data)
    th = delta.inverse_kinematics(workspace_points(rng, 5))
    B, _, _ = delta.elbows(th)
    P = delta.forward_kinematics(th)
    K = s.arm_stiffness(th, P)
    J = data.arm.torsion_constant
    for n in range(5):
        for i in range(3):
            w = (B[n, i] - delta.A[i]) / LA
            C = cantilever_compliance(w, LA, ARM['A'], ARM['I'], J, kappa)
            assert np.allclose(np.linalg.inv(K[n, i]), C, rtol=1e-9, atol=1e-16)


def test_beam_element_rigid_body_modes_and_symmetry():
    """The 12x12 element is symmetric, stores no energy in the six rigid motions (translations,
    and rotations theta about node 1: node 2 moves by theta x L e_x) and has rank 6."""
    sec = load_description('delta').stiffness.arm
    K = beam_element_stiffness(LA, E, G_SHEAR, sec)
    assert np.allclose(K, K.T, rtol=0, atol=0)
    modes = []
    for k in range(3):
        t = np.zeros(12)
        t[[k, 6 + k]] = 1.0
        modes.append(t)
        th = np.eye(3)[k]
        r = np.zeros(12)
        r[3:6] = r[9:12] = th
        r[6:9] = np.cross(th, [LA, 0.0, 0.0])
        modes.append(r)
    assert np.abs(K @ np.array(modes).T).max() < 1e-9 * np.abs(K).max()
    assert np.linalg.matrix_rank(K) == 6


def test_cantilever_numbers():
    """The arm's tip deflection under 100 N across it: F L^3/3EI = 0.2539 mm, + shear
    F L / (kappa G A) = 0.0048 mm with kappa = 0.534 (Cowper's thin tube)."""
    sec = load_description('delta').stiffness.arm
    C = np.linalg.inv(beam_element_stiffness(LA, E, G_SHEAR, sec)[6:, 6:])
    assert C[1, 1] * 100 == pytest.approx(100 * LA ** 3 / (3 * E * 7.913e-7)
                                          + 100 * LA / (0.534 * G_SHEAR * 1.124e-3), rel=1e-12)
    assert C[1, 1] * 100 == pytest.approx(0.2587e-3, abs=1e-7)
    assert C[3, 3] == pytest.approx(LA / (G_SHEAR * 1.5826e-6), rel=1e-12)   # torsion


def test_arm_self_weight_is_the_uniform_load_cantilever(stiffness, delta, rng):
    """The consistent load of the arm's weight deflects the tip as a uniformly loaded
    Timoshenko cantilever: w_t = q L^4 / 8EI + q L^2 / 2 kappa G A, theta = q L^3 / 6EI."""
    th = delta.inverse_kinematics(workspace_points(rng, 4))
    P = delta.forward_kinematics(th)
    f_B, _ = stiffness.self_weight_loads(th, P, arms=True, rods=False, elbows=False)
    K = stiffness.arm_stiffness(th, P)
    q = np.linalg.solve(K, f_B[..., None])[..., 0]
    B, _, _ = delta.elbows(th)
    line = np.array([0.0, 0.0, -2.3 * G_ACC / LA])
    for n in range(4):
        for i in range(3):
            w = (B[n, i] - delta.A[i]) / LA
            qt = line - w * (w @ line)
            u = (LA ** 4 / (8 * E * ARM['I']) + LA ** 2 / (2 * 0.534 * G_SHEAR * ARM['A'])) * qt \
                + LA ** 2 / (2 * E * ARM['A']) * w * (w @ line)
            assert np.allclose(q[n, i, :3], u, rtol=1e-9, atol=1e-15)
            assert np.allclose(q[n, i, 3:], LA ** 3 / (6 * E * ARM['I']) * np.cross(w, line),
                               rtol=1e-9, atol=1e-15)


def test_one_leg_at_the_centre_closed_form(stiffness, delta):
    """At P = (0, 0, z) a load W hangs on six equal rod tensions t = W / (6 |e_z|); each arm
    carries 2 t e at its tip, so the platform drops by dz = t (1/k + 2 e^T C_uu e) / |e_z|."""
    W = 1000.0
    for z in (-0.8, -1.0, -1.2):
        P = np.array([[0.0, 0.0, z]])
        th = delta.inverse_kinematics(P)
        dX = np.linalg.solve(stiffness.matrix(P)[0], [0, 0, -W, 0, 0, 0])
        B, _, _ = delta.elbows(th)
        C = np.array([R_PLAT, 0.0, z])
        e = (C - B[0, 0]) / LB
        w = (B[0, 0] - delta.A[0]) / LA
        t = W / (6 * abs(e[2]))
        Cuu = cantilever_compliance(w, LA, ARM['A'], ARM['I'], 1.5826e-6, 0.534)[:3, :3]
        dz = t * (LB / (E * ROD_A) + 2 * e @ Cuu @ e) / abs(e[2])
        assert dX[2] == pytest.approx(-dz, rel=1e-9)
        assert np.allclose(dX[[0, 1, 3, 4, 5]], 0.0, atol=1e-12 * dz)


# -- the whole structure ----------------------------------------------------------------------

def test_compliance_is_the_flexibility_method(stiffness, delta, rng):
    """K^-1 column by column against the flexibility method (statically determinate: six rod
    forces from the platform's equilibrium, cantilever arms, rod compatibility)."""
    d = stiffness.data.rod_spacing
    P = workspace_points(rng, 6)
    th = delta.inverse_kinematics(P)
    C = np.linalg.inv(stiffness.matrix(P))
    for n in range(6):
        ref = np.stack([flexibility_solution(th[n], P[n], e, d, 0.534, 1.5826e-6)
                        for e in np.eye(6)], axis=1)
        assert np.allclose(C[n], ref, rtol=1e-8, atol=1e-12 * np.abs(ref).max())


def test_self_weight_by_the_flexibility_method(stiffness, delta, rng):
    """The links' weights (uniform arms, elbows at B, rods split to their ends) and the platform:
    the condensed equivalent wrench gives the flexibility method's displacement."""
    d = stiffness.data.rod_spacing
    g = np.array([0, 0, -G_ACC])
    P = workspace_points(rng, 5)
    th = delta.inverse_kinematics(P)
    got = el.elastic_displacement(stiffness, P, payload=70.0, force=0.0)
    for n in range(5):
        W = np.concatenate([79.0 * g, np.zeros(3)])
        ref = flexibility_solution(th[n], P[n], W, d, 0.534, 1.5826e-6,
                                   arm_load=2.3 * g / LA, tip_loads=3.1 * g,
                                   rod_weight=5.2 / 2 * g)
        assert np.allclose(got[n], ref, rtol=1e-8, atol=1e-10 * np.abs(ref).max())


def test_K_symmetric_positive_definite_over_the_workspace(stiffness, delta_desc):
    """Eq. 22's K at every point of the workspace grid (0.05 m): symmetric, positive definite."""
    ws = pg.Workspace.from_dict(dict(delta_desc.workspace, spacing=0.05))
    K = stiffness.matrix(ws.points())
    assert len(K) > 5000
    asym = np.abs(K - np.swapaxes(K, 1, 2)).max(axis=(1, 2)) / np.abs(K).max(axis=(1, 2))
    assert asym.max() < 1e-10
    assert np.linalg.eigvalsh(K).min() > 0


def test_angles_and_positions_give_the_same_displacement(stiffness, delta, rng):
    P = workspace_points(rng, 20)
    th = delta.inverse_kinematics(P)
    a = el.elastic_displacement(stiffness, P, force=931.0)
    b = el.elastic_displacement(stiffness, theta=th, force=931.0)
    assert np.allclose(a, b, rtol=1e-9, atol=1e-15)


def test_centre_symmetry(stiffness):
    """At the workspace centre the structure and its load are symmetric (three mirror planes):
    dx = dy = 0 and no rotation; only dz."""
    P = np.array([[0.0, 0.0, z] for z in (-0.7, -1.0, -1.3)])
    for F in (0.0, 931.0):
        dX = el.elastic_displacement(stiffness, P, force=F)
        assert np.all(np.abs(dX[:, 2]) > 1e-5)
        assert np.abs(dX[:, [0, 1, 3, 4, 5]]).max() < 1e-12


def test_three_fold_symmetry(stiffness, rng):
    """Turning the posture by 120 deg about z turns dX with it (both its halves are vectors)."""
    P = workspace_points(rng, 30, radius=0.6)
    c, s = math.cos(2 * math.pi / 3), math.sin(2 * math.pi / 3)
    Rz = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    a = el.elastic_displacement(stiffness, P, force=0.0)
    b = el.elastic_displacement(stiffness, P @ Rz.T, force=0.0)
    assert np.allclose(b[:, :3], a[:, :3] @ Rz.T, atol=1e-12)
    assert np.allclose(b[:, 3:], a[:, 3:] @ Rz.T, atol=1e-12)


# -- Table 5 and Fig. 11 ----------------------------------------------------------------------

def test_balanced_smaller_than_unbalanced_everywhere(plane_map):
    """Eq. 23 against eq. 22 at every point of the z = -1 m plane: both the translation and
    the rotation are smaller with the pantograph's 931 N."""
    u, b = plane_map.unbalanced[plane_map.inside], plane_map.balanced[plane_map.inside]
    assert len(u) == plane_map.n_points > 15000
    assert np.all(np.linalg.norm(b[:, :3], axis=1) < np.linalg.norm(u[:, :3], axis=1))
    assert np.all(np.linalg.norm(b[:, 3:], axis=1) < np.linalg.norm(u[:, 3:], axis=1))


def test_table5_gains_within_five_points(plane_map, stiffness, delta_desc):
    """Table 5's gains (dx 88.2 %, dy 88.4 %, dz 97.5 %, dphi 90.6, 90.8, 86.8 %) within 5 points,
    with the printed F_bal = 931 N and with gravbal's own eq. 12 force."""
    paper = el.paper_table5(delta_desc)
    mx = plane_map.maxima()
    assert np.all(np.abs(mx.gain - paper.gain) < 0.05), mx.gain
    study = pg.static_study(DeltaModel(delta_desc), pg.Workspace.from_dict(delta_desc.workspace))
    assert study.force == pytest.approx(931.65, abs=0.01)
    own = el.elastic_map(stiffness, -1.0, force=study.force, spacing=0.02).maxima()
    assert np.all(np.abs(own.gain - paper.gain) < 0.05), own.gain


def test_rotation_gains_are_the_platform_load_residual(plane_map):
    """Vertical loads on the legs turn the elbow bars only about the actuator axes v_i, which the
    parallelograms do not pass on: the platform turns only under the load at P, 79 kg + the
    rods' lower halves 3 x 2.6 kg = 851.5 N. All three rotation gains are therefore
    1 - (931 - 851.5) / 851.5 = 90.66 % (the paper: 90.6 %, 90.8 %, 86.8 %)."""
    W = (79.0 + 3 * 2.6) * G_ACC
    assert np.allclose(plane_map.maxima().gain[3:], 1 - (931.0 - W) / W, atol=1e-9)


def test_magnitudes_at_the_paper_plane(plane_map):
    """The maxima over r <= 0.7 m are 2-3.5 times Table 5's (docs/delta.md: the paper's plotted
    region is not given, and the maxima sit at the rim); their order and units are the paper's."""
    mx = plane_map.maxima()
    paper = np.array([0.92e-3, 0.923e-3, 2.636e-3, 4.35e-3, 3.37e-3, 0.13e-3])
    ratio = mx.unbalanced / paper
    assert np.all((ratio > 1.5) & (ratio < 4.0)), ratio
    assert np.argmax(mx.unbalanced[:3]) == 2 and np.argmin(mx.unbalanced[3:]) == 2


def test_map_leaves_out_unreachable_points(stiffness):
    """A rectangle reaching past the workspace: unreachable points are NaN, the rest evaluated."""
    x = np.linspace(-1.5, 1.5, 31)
    em = el.elastic_map(stiffness, -1.0, force=931.0, x=x, y=x, radius=np.inf)
    assert 0 < em.n_points < x.size ** 2
    assert np.all(np.isnan(em.unbalanced[~em.inside]))
    assert np.all(np.isfinite(em.balanced[em.inside]))
    with pytest.raises(UnreachableError):
        el.elastic_displacement(stiffness, [[1.5, 1.5, -1.0]])


@pytest.mark.parametrize('kwargs, match', [
    (dict(P=[[0, 0, -1.0]], payload=-1.0), 'payload'),
    (dict(P=[[0, 0, float('nan')]]), 'finite'),
    (dict(P=[[0, 0, -1.0]], force=float('inf')), 'force'),
    (dict(P=[[0, 0]]), 'rows of 3'),
])
def test_bad_requests(stiffness, kwargs, match):
    with pytest.raises(RequestError, match=match):
        el.elastic_displacement(stiffness, **kwargs)


def test_both_or_neither_posture(stiffness):
    with pytest.raises(ValueError, match='either'):
        el.elastic_displacement(stiffness, [[0, 0, -1.0]], theta=[[0.7, 0.7, 0.7]])
    with pytest.raises(ValueError, match='either'):
        el.elastic_displacement(stiffness)


def test_description_without_stiffness(delta_desc):
    bare = dataclasses.replace(delta_desc, stiffness=None)
    with pytest.raises(ValueError, match='no stiffness section'):
        DeltaStiffness(DeltaModel(bare))


def test_malformed_stiffness_section(tmp_path, delta_desc):
    text = open(delta_desc.path, encoding='utf-8').read()
    bad = tmp_path / 'bad.yaml'
    for old, new, match in (('poisson_ratio: 0.346', 'poisson_ratio: 0.6', 'poisson_ratio'),
                            ('rod_joints: spherical', 'rod_joints: universal', 'rod_joints'),
                            ('payload: 70.0', 'payload: 80.0', 'cannot exceed'),
                            ('rod_spacing: 0.15', 'rod_spacing: -0.15', 'rod_spacing')):
        bad.write_text(text.replace(old, new))
        with pytest.raises(ValueError, match=match):
            load_description(str(bad))


def test_plot_writes_a_png(stiffness, tmp_path):
    em = el.elastic_map(stiffness, -1.0, force=931.0, spacing=0.1)
    p = el.plot_elastic_maps(tmp_path / 'fig11.png', em)
    assert p.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'


def test_constraint_singularity(stiffness, delta):
    """Where the three parallelograms' normals n_i = v_i x e_i become coplanar (found here by
    bisection on the workspace's upper rim, z = -0.7 m, y = 0), K loses rank. Its null vector is
    a rigid motion of the platform that stretches no rod with the arms at rest: the rotation
    about the normal a of the n_i's plane (it leaves each rod pair's difference unchanged) with
    the translation t that keeps each pair's mean length, e_i.t + a.(r u_i x e_i) = 0. The
    posture is refused as singular."""
    def legs(x):
        P = np.array([x, 0.0, -0.7])
        th = delta.inverse_kinematics(P[None])[0]
        out = []
        for i in range(3):
            r = leg_points(th, P, 0.0)[2 * i]
            phi = math.radians(120.0 * i)
            u = np.array([math.cos(phi), math.sin(phi), 0.0])
            v = np.array([-math.sin(phi), math.cos(phi), 0.0])
            out.append((np.cross(v, r['e']), r['e'], u))
        return out

    def det(x):
        return np.linalg.det(np.array([n for n, _, _ in legs(x)]))

    lo, hi = 0.6, 0.7
    assert det(lo) * det(hi) < 0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if det(lo) * det(mid) <= 0 else (mid, hi)
    P = np.array([[lo, 0.0, -0.7]])
    lg = legs(lo)
    n = np.array([x[0] for x in lg])
    a = np.cross(n[0], n[1])
    a /= np.linalg.norm(a)
    assert np.abs(n @ a).max() < 1e-9                  # coplanar normals
    Emat = np.array([e for _, e, _ in lg])
    t = np.linalg.solve(Emat, [-a @ np.cross(R_PLAT * u, e) for _, e, u in lg])
    null = np.concatenate([t, a])
    th = delta.inverse_kinematics(P)
    K = stiffness.condensed(th, P)[0]
    assert np.linalg.norm(K @ null) < 1e-8 * np.linalg.norm(K, 2) * np.linalg.norm(null)
    with pytest.raises(SingularPostureError, match='constraint singularity'):
        el.elastic_displacement(stiffness, P)
    assert 0.6 < stiffness.constraint_measure(*stiffness.posture(P=[[0.0, 0.0, -1.0]]))[0]

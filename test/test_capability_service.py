"""Mahjoub's generalized weight, force radius and payload capacity (issue 11) and the Delta's
elastic errors (issue 12) through the real analyser node, against references outside the code:
closed forms typed from the papers, Jacobians by finite differences of the replies' own end
points, brute force over the force set's boundary, and phase 1's elastic core."""
import math
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy.optimize import minimize, minimize_scalar

from gravbal_msgs.srv import DesignBalancer, EvaluatePosture, EvaluateWorkspace

from gravbal_analysis.mechanisms import registry
from gravbal_analysis.mechanisms.pantograph import MECHANISMS as DELTA_MECHANISMS

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'src/gravbal_analysis/test'))
from example_robots import urdf_path  # noqa: E402

NS, THESIS = '/capability', '/capability_thesis'
DATA = Path(__file__).resolve().parents[1] / 'src/gravbal_analysis/data'
MAHJOUB = ('mahjoub_fig3_4', 'mahjoub_fig6_1', 'mahjoub_fig6_22')
G0 = 9.81
#: Mahjoub's arms as the thesis prints them (Figs. 3.4, 6.1, 6.22): m1, m2, h1, h2, L1, L2
ARMS = {'mahjoub_fig3_4': (20.0, 15.0, 0.15, 0.30, 0.5, 0.7),
        'mahjoub_fig6_1': (20.0, 8.0, -0.20, 0.30, 0.5, 0.7),
        'mahjoub_fig6_22': (20.0, 15.0, 0.15, 0.00, 0.5, 0.7)}
DELTA_POSTURES = [(0.6, 0.7, 0.8), (0.7, 0.7, 0.7), (0.2, 0.9, 0.4), (0.5, 0.8, 0.6)]
#: platform positions on the Delta's mirror plane y = 0 (to rounding, as the map's grid has
#: them), where the radius's secular equation is at its hard case
MIRROR = [(0.46, 1.1e-16, -1.0), (0.48, 1.1e-16, -1.0), (0.61, 0.0, -1.0)]


def data(name):
    return yaml.safe_load((DATA / f'{name}.yaml').read_text())


def limits_of(name):
    d = data(name)
    if 'joints' in d:
        return np.array([j['torque_limit'] for j in d['joints']], float)
    return np.array(d['actuators']['torque_limit'], float)


@pytest.fixture(scope='module')
def analyser(processes, caller, tmp_path_factory):
    out = tmp_path_factory.mktemp('capability')
    robots = ['puma560', 'delta', *MAHJOUB, urdf_path('ur5')]
    processes('gravbal_analysis', 'analyser', params={'robots': robots, 'output_dir': str(out)},
              ns=NS)
    processes('gravbal_analysis', 'analyser', params={'design': 'thesis', 'output_dir': str(out)},
              ns=THESIS)
    assert caller.wait(EvaluatePosture, f'{NS}/evaluate_posture'), 'no analyser'
    assert caller.wait(EvaluateWorkspace, f'{THESIS}/evaluate_workspace')
    return out


def posture(caller, robot, mechanism, q, ns=NS, **kw):
    r = caller.call(EvaluatePosture, f'{ns}/evaluate_posture', robot=robot, mechanism=mechanism,
                    position=[float(x) for x in q], **kw)
    assert r.success, (robot, mechanism, q, r.message)
    return r


def fd_jacobian(caller, robot, q, h=1e-5, ns=NS):
    """dP/dq (3, n) by central differences of the replies' end_point_position."""
    q = np.asarray(q, float)
    cols = []
    for i in range(len(q)):
        dq = np.zeros(len(q))
        dq[i] = h
        p = [np.array(posture(caller, robot, 'none', q + s * dq, ns=ns).end_point_position)
             for s in (1, -1)]
        cols.append((p[0] - p[1]) / (2 * h))
    return np.stack(cols, axis=1)


# -- brute force over the force set's boundary ------------------------------------------------
def ray_exit(a, B, U, bound):
    """For each direction u (rows of U): the largest t with the motor torque L^-1 (s + J^T t u)
    = a + t B u inside the torque bound (a = L^-1 s, B = L^-1 J_t^T)."""
    b = U @ B.T
    if bound == 'ellipsoid':
        bb, ab, aa = np.einsum('ki,ki->k', b, b), b @ a, a @ a
        with np.errstate(divide='ignore', invalid='ignore'):
            return np.where(bb > 0, (-ab + np.sqrt(ab ** 2 - bb * (aa - 1.0))) / bb, np.inf)
    with np.errstate(divide='ignore', invalid='ignore'):
        t = np.where(b > 0, (1.0 - a) / b, np.where(b < 0, (-1.0 - a) / b, np.inf))
    return t.min(axis=1)


def feasible(x, bound):
    return (x @ x <= 1.0) if bound == 'ellipsoid' else bool(np.max(np.abs(x)) <= 1.0)


def brute_force_radius(J_t, s, limits, bound):
    """min over directions of the ray's exit from the force set: a direction grid (20,000 in a
    plane, 181 x 360 on the sphere), then a local refinement."""
    a, B = s / limits, J_t.T / limits[:, None]
    if not feasible(a, bound):
        return 0.0
    m = B.shape[1]
    if m == 2:
        phi = np.linspace(0, 2 * np.pi, 20000, endpoint=False)
        t = ray_exit(a, B, np.stack([np.cos(phi), np.sin(phi)], 1), bound)
        k = int(np.argmin(t))
        f = lambda p: ray_exit(a, B, np.array([[np.cos(p), np.sin(p)]]), bound)[0]  # noqa
        step = phi[1] - phi[0]
        res = minimize_scalar(f, bounds=(phi[k] - 2 * step, phi[k] + 2 * step),
                              method='bounded', options={'xatol': 1e-13})
        return min(res.fun, t[k])
    th, ph = np.meshgrid(np.linspace(0, np.pi, 181), np.linspace(0, 2 * np.pi, 360))
    sph = lambda th, ph: np.stack([np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph),  # noqa
                                   np.cos(th)], -1)
    t = ray_exit(a, B, sph(th, ph).reshape(-1, 3), bound)
    k = int(np.argmin(t))
    x0 = [th.ravel()[k], ph.ravel()[k]]
    # fatol relative to the radius: an absolute 1e-14 is below the spacing of doubles above
    # 64 N, so 16 of the module's 112 refinements never met it and ran to maxiter (80,000
    # evaluations). Relative, the module's 148 brute-force radii are the same to the last bit,
    # in 7 CPU s instead of 60
    res = minimize(lambda x: ray_exit(a, B, sph(*x)[None], bound)[0], x0, method='Nelder-Mead',
                   options={'xatol': 1e-12, 'fatol': 1e-14 * max(1.0, t[k]), 'maxiter': 20000})
    return min(res.fun, t[k])


def bisect_payload(J_t, up, s, limits, bound):
    """Largest mass m >= 0 whose weight the end point holds: bisection along the force set's
    boundary in the upward direction (the end point pushes up with m g0)."""
    a, b = s / limits, (J_t.T @ up) * G0 / limits
    if not feasible(a, bound):
        return 0.0
    lo, hi = 0.0, 1.0
    while feasible(a + hi * b, bound):
        lo, hi = hi, 2 * hi
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if feasible(a + mid * b, bound) else (lo, mid)
    return lo


def check_capability(caller, robot, mechanism, q, rows, limits, ns=NS):
    """Both bounds: the reply's force radius and payload capacity, with and without the
    mechanism, against brute force from its own residual and gravity torques."""
    J = fd_jacobian(caller, robot, q, ns=ns)[list(rows)]
    up = np.array([0.0, 0.0, 1.0])[list(rows)]
    for bound in ('ellipsoid', 'box'):
        r = posture(caller, robot, mechanism, q, ns=ns, torque_bound=bound)
        for static, radius, payload in (
                (np.array(r.residual_torque), r.force_radius, r.payload_capacity),
                (np.array(r.gravity_torque), r.force_radius_unbalanced,
                 r.payload_capacity_unbalanced)):
            ref = brute_force_radius(J, static, limits, bound)
            assert radius == pytest.approx(ref, rel=1e-6, abs=1e-9), (robot, q, bound)
            ref_p = bisect_payload(J, up, static, limits, bound)
            assert payload == pytest.approx(ref_p, rel=1e-6, abs=1e-9), (robot, q, bound)


# -- tests ----------------------------------------------------------------------------------
@pytest.mark.parametrize('name', ['mahjoub_fig3_4', 'mahjoub_fig6_1'])
@pytest.mark.parametrize('mp', [0.0, 2.5])
def test_generalized_weight_is_the_closed_form_gradient(analyser, caller, name, mp):
    """W = -grad_x U, U = g0 (A1 sin th1 + A2 sin th2), A1 = m1 h1 + (m2 + mp) L1,
    A2 = m2 h2 + mp L2 (Mahjoub eqs. 3.1-3.2, 3.7): J^T W = -dU/dq solved by Cramer's rule with
    the arm's closed-form Jacobian, at random postures of the branch th2 < th1 < th2 + pi."""
    m1, m2, h1, h2, L1, L2 = ARMS[name]
    A1, A2 = m1 * h1 + (m2 + mp) * L1, m2 * h2 + mp * L2
    rng = np.random.default_rng(311)
    for _ in range(12):
        th1 = rng.uniform(-np.pi, np.pi)
        th2 = th1 - rng.uniform(0.1, np.pi - 0.1)
        r = posture(caller, name, 'none', [th1, th2], payload=mp)
        c1, s1, c2, s2 = np.cos(th1), np.sin(th1), np.cos(th2), np.sin(th2)
        grad = G0 * np.array([A1 * c1, A2 * c2])               # dU/dq, the holding torque
        JT = np.array([[-L1 * s1, L1 * c1], [-L2 * s2, L2 * c2]])   # rows: joints; cols x, z
        det = JT[0, 0] * JT[1, 1] - JT[0, 1] * JT[1, 0]
        b = -grad
        Wx = (b[0] * JT[1, 1] - JT[0, 1] * b[1]) / det
        Wz = (JT[0, 0] * b[1] - b[0] * JT[1, 0]) / det
        W = np.array(r.generalized_weight)
        assert W[1] == 0.0
        assert np.linalg.norm(W - [Wx, 0.0, Wz]) <= 1e-9 * np.hypot(Wx, Wz)
        assert list(r.gravity_torque) == pytest.approx(list(grad), rel=1e-12, abs=1e-12)


def test_field_indices_through_design_balancer(analyser, caller):
    """Fig. 3.4: phi_g = 0.4 (sec. 6.2); Fig. 6.1: -1 (sec. 6.3), tau_1 = 0 everywhere;
    Fig. 6.22: tau_2 = 0 everywhere (sec. 6.6)."""
    got = {}
    for name in MAHJOUB:
        r = caller.call(DesignBalancer, f'{NS}/design_balancer', robot=name, mechanism='none')
        assert r.success, r.message
        got[name] = dict(zip(r.parameter_names, r.parameter_values))
    assert got['mahjoub_fig3_4']['field.global_field_index'] == 0.4
    assert got['mahjoub_fig6_1']['field.global_field_index'] == -1.0
    rng = np.random.default_rng(61)
    for q in rng.uniform(-np.pi, np.pi, (10, 2)):
        assert posture(caller, 'mahjoub_fig6_1', 'none', q).gravity_torque[0] == 0.0
        assert posture(caller, 'mahjoub_fig6_22', 'none', q).gravity_torque[1] == 0.0


def test_force_radius_and_payload_puma_brute_force(analyser, caller):
    rng = np.random.default_rng(560)
    lim = limits_of('puma560')
    for _ in range(4):
        q = [rng.uniform(-np.pi, np.pi), rng.uniform(-1.4, 0.3), rng.uniform(1.9, 3.4)]
        for mech in registry.names() + ('joint_2:counterweight,joint_3:parallelogram',):
            check_capability(caller, 'puma560', mech, q, (0, 1, 2), lim)
    # the thesis designs leave a residual (their printed masses and springs, Tables 5-6): the
    # static measures take it as it is (Cheng's idealisation is the acceleration radius's)
    for mech in ('counterweight', 'parallelogram'):
        assert max(map(abs, posture(caller, 'puma560', mech, q, ns=THESIS).residual_torque)) > 0.1
        check_capability(caller, 'puma560', mech, q, (0, 1, 2), lim, ns=THESIS)


def test_force_radius_and_payload_delta_brute_force(analyser, caller):
    lim = limits_of('delta')
    model = delta_core().model
    for q in DELTA_POSTURES + [tuple(x) for x in model.inverse_kinematics(MIRROR)]:
        for mech in DELTA_MECHANISMS:
            check_capability(caller, 'delta', mech, q, (0, 1, 2), lim)


@pytest.mark.parametrize('name', ['mahjoub_fig3_4', 'mahjoub_fig6_1'])
def test_force_radius_and_payload_mahjoub_brute_force(analyser, caller, name):
    rng = np.random.default_rng(34)
    lim = limits_of(name)
    for _ in range(4):
        th1 = rng.uniform(-np.pi, np.pi)
        q = [th1, th1 - rng.uniform(0.2, np.pi - 0.2)]
        check_capability(caller, name, 'none', q, (0, 2), lim)
    if name == 'mahjoub_fig3_4':                 # Fig. 6.1 has A1 = 0: no counterweight needed
        check_capability(caller, name, 'counterweight', q, (0, 2), lim)


def test_full_balance_never_lowers_the_force_radius(analyser, caller):
    """Counterweights and springs that balance the PUMA and Mahjoub's arm completely (residual
    0): the force set is centred, and its radius is at least the shifted one's. On Mahjoub's
    home circle (th1 - th2 = 90 deg) the centred radius is limit / L2 = 120 / 0.7 N."""
    rng = np.random.default_rng(90)
    for _ in range(6):
        q = [rng.uniform(-np.pi, np.pi), rng.uniform(-1.5, 0.5), rng.uniform(1.5, 3.5)]
        for mech in ('counterweight', 'parallelogram'):
            for bound in ('ellipsoid', 'box'):
                r = posture(caller, 'puma560', mech, q, torque_bound=bound)
                assert max(map(abs, r.residual_torque)) < 1e-9
                assert r.force_radius >= r.force_radius_unbalanced * (1 - 1e-12)
                assert r.payload_capacity >= r.payload_capacity_unbalanced * (1 - 1e-12)
        th1 = rng.uniform(-np.pi, np.pi)
        for bound in ('ellipsoid', 'box'):
            r = posture(caller, 'mahjoub_fig3_4', 'counterweight', [th1, th1 - 0.5 * np.pi],
                        torque_bound=bound)
            assert r.force_radius == pytest.approx(120.0 / 0.7, rel=1e-12)
            assert r.force_radius >= r.force_radius_unbalanced
    w = caller.call(EvaluateWorkspace, f'{NS}/evaluate_workspace', robot='puma560',
                    mechanism='counterweight')
    assert w.success, w.message
    assert np.all(np.array(w.force_radius) >= np.array(w.force_radius_unbalanced) * (1 - 1e-12))
    assert w.force_radius_mean == pytest.approx(np.mean(w.force_radius), rel=1e-12)
    assert w.payload_capacity_unbalanced_mean == pytest.approx(
        np.mean(w.payload_capacity_unbalanced), rel=1e-12)


@pytest.mark.parametrize('robot, mechanism, q', [
    ('puma560', 'counterweight', [0.3, -0.5, 3.0]),
    ('puma560', 'parallelogram', [0.0, -1.0, 2.5]),
    ('delta', 'pantograph', [0.6, 0.7, 0.8]),
    ('mahjoub_fig3_4', 'counterweight', [1.0, -0.5]),
    ('ur5', 'counterweight', [0.3, -1.0, 1.2, -0.7, 0.4, 0.2]),
])
def test_payload_adds_its_weight_through_the_jacobian(analyser, caller, robot, mechanism, q):
    """An independent relation: holding m kg at the end point adds -J^T (m g_vec) = m g0 J_z^T
    to the gravity torque (J by finite differences of the end point), the mechanism's
    compensation stays, the generalized weight grows by the payload's weight, and the payload
    capacity falls by m."""
    m = 3.7
    r0 = posture(caller, robot, mechanism, q)
    r1 = posture(caller, robot, mechanism, q, payload=m)
    J = fd_jacobian(caller, robot, q)
    expected = np.array(r0.gravity_torque) + m * G0 * J[2]
    assert np.allclose(r1.gravity_torque, expected, rtol=1e-8, atol=1e-7 * np.abs(expected).max())
    assert np.allclose(r1.compensation_torque, r0.compensation_torque, rtol=1e-9, atol=1e-9)
    assert np.allclose(np.array(r1.residual_torque) - r0.residual_torque, m * G0 * J[2],
                       rtol=1e-8, atol=1e-7 * np.abs(expected).max())
    assert list(r1.end_point_position) == list(r0.end_point_position)
    if J.shape[1] <= 3:                                    # W is exact for square task J
        assert np.allclose(np.array(r1.generalized_weight) - r0.generalized_weight,
                           [0.0, 0.0, -m * G0], atol=1e-8)
    for a, b in ((r1.payload_capacity, r0.payload_capacity),
                 (r1.payload_capacity_unbalanced, r0.payload_capacity_unbalanced)):
        assert a == pytest.approx(max(b - m, 0.0), rel=1e-9, abs=1e-9)
    assert 'holding 3.7 kg' in r1.message


def delta_core():
    from gravbal_analysis.models.delta import DeltaModel
    from gravbal_analysis.models.delta_stiffness import DeltaStiffness
    from gravbal_analysis.models.description import load_description
    return DeltaStiffness(DeltaModel(load_description('delta')))


def test_delta_elastic_displacement_is_phase_one_core(analyser, caller):
    """At the same posture and load (the robot's own weight with the 70 kg device, plus the
    request's payload on top) the service's dX equals analysis.elastic's, unbalanced (eq. 22) and
    with the pantograph's force (eq. 23); the balanced one is the smaller."""
    from gravbal_analysis.analysis.elastic import elastic_displacement
    s = delta_core()
    d = caller.call(DesignBalancer, f'{NS}/design_balancer', robot='delta',
                    mechanism='pantograph')
    F = dict(zip(d.parameter_names, d.parameter_values))['physical.platform_force']
    for q in DELTA_POSTURES:
        for extra in (0.0, 12.5):
            r = posture(caller, 'delta', 'pantograph', q, payload=extra)
            for got, force in ((r.elastic_displacement_unbalanced, 0.0),
                               (r.elastic_displacement, F)):
                ref = elastic_displacement(s, theta=[q], payload=70.0 + extra, force=force)[0]
                assert np.allclose(got, ref, rtol=1e-12, atol=1e-15)
            u, b = np.array(r.elastic_displacement_unbalanced), np.array(r.elastic_displacement)
            assert np.linalg.norm(b[:3]) < np.linalg.norm(u[:3])
            assert np.linalg.norm(b[3:]) < np.linalg.norm(u[3:])
        n = posture(caller, 'delta', 'none', q)
        assert list(n.elastic_displacement) == list(n.elastic_displacement_unbalanced)
    for robot, q in (('puma560', [0.0, -0.5, 3.0]), ('mahjoub_fig3_4', [1.0, -0.5])):
        r = posture(caller, robot, 'none', q)
        assert not list(r.elastic_displacement) and not list(r.elastic_displacement_unbalanced)


def test_delta_table5_through_the_service(analyser, caller):
    """The thesis analyser (F = 931 N, the paper's) over the Delta's default region, Fig. 11's
    z = -1 m plane cut to the r <= 0.7 m cylinder: the maxima equal phase 1's elastic_map to
    1e-12, the gains are within 5 points of Table 5, and Fig. 11's PNG is written."""
    from gravbal_analysis.analysis.elastic import elastic_map
    w = caller.call(EvaluateWorkspace, f'{THESIS}/evaluate_workspace', robot='delta',
                    mechanism='pantograph', plot_path='delta/fig11.png')
    assert w.success, w.message
    assert list(w.shape) == [141, 141, 1] and sum(w.inside) == 15373
    ref = elastic_map(delta_core(), -1.0, force=931.0).maxima()
    assert np.allclose(w.elastic_displacement_unbalanced_max, ref.unbalanced, rtol=1e-12)
    assert np.allclose(w.elastic_displacement_max, ref.balanced, rtol=1e-12)
    paper = data('delta')['paper']['table5']
    gain = 1 - np.array(w.elastic_displacement_max) / w.elastic_displacement_unbalanced_max
    assert np.all(np.abs(gain - paper['gain']) < 0.05), gain
    e = np.array(w.elastic_displacement).reshape(-1, 6)
    inside = np.array(w.inside)
    assert np.all(e[~inside] == 0.0) and len(e) == 141 * 141
    assert np.abs(e[inside]).max(axis=0) == pytest.approx(list(w.elastic_displacement_max))
    for f in ('fig11.png', 'fig11_maps.png'):
        assert (analyser / 'delta' / f).read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    # one grid point against /evaluate_posture: x = -0.3, y = 0.2 (indices 40, 90)
    k = 40 * 141 + 90
    assert inside[k]
    ik = delta_core().model.inverse_kinematics([[-0.3, 0.2, -1.0]])[0]
    p = posture(caller, 'delta', 'pantograph', ik, ns=THESIS)
    assert np.allclose(p.elastic_displacement, e[k], rtol=1e-9, atol=1e-15)
    assert p.force_radius == pytest.approx(w.force_radius[k], rel=1e-9)
    assert p.acceleration_radius == pytest.approx(w.acceleration_radius[k], rel=1e-9)


def test_workspace_maps_of_a_mahjoub_arm_and_the_puma(analyser, caller):
    """The joint-space maps: force radius and payload beside the radii, a grid point equal to
    /evaluate_posture at its posture, and the PNG."""
    w = caller.call(EvaluateWorkspace, f'{NS}/evaluate_workspace', robot='mahjoub_fig3_4',
                    mechanism='counterweight', lower=[0.2, -1.4], upper=[1.4, -0.2],
                    samples=[7, 5], plot_path='mahjoub/fig3_4.png', payload=1.5)
    assert w.success, w.message
    assert all(w.inside) and len(w.force_radius) == 35 and not list(w.elastic_displacement)
    p = posture(caller, 'mahjoub_fig3_4', 'counterweight', [0.2 + 0.2 * 3, -1.4 + 0.3 * 2],
                payload=1.5)
    k = 3 * 5 + 2
    for a, b in ((w.force_radius[k], p.force_radius),
                 (w.force_radius_unbalanced[k], p.force_radius_unbalanced),
                 (w.payload_capacity[k], p.payload_capacity),
                 (w.payload_capacity_unbalanced[k], p.payload_capacity_unbalanced)):
        assert a == pytest.approx(b, rel=1e-12)
    assert (analyser / 'mahjoub' / 'fig3_4.png').read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    q = caller.call(EvaluateWorkspace, f'{NS}/evaluate_workspace', robot='puma560',
                    mechanism='parallelogram', samples=[5, 4], plot_path='puma/pg.png')
    assert q.success and all(q.inside) and len(q.payload_capacity) == 20


@pytest.mark.parametrize('srv, fields, match', [
    (EvaluatePosture, dict(payload=-1.0), 'payload: -1 is outside the allowed range [0, 10000]'),
    (EvaluatePosture, dict(payload=math.nan), 'payload'),
    (EvaluatePosture, dict(payload=math.inf), 'payload'),
    (EvaluatePosture, dict(payload=1e5), 'payload'),
    (EvaluateWorkspace, dict(payload=-0.5), 'payload'),
    (EvaluateWorkspace, dict(robot='delta', mechanism='pantograph', lower=[-0.1, -0.1, -1.0],
                             upper=[0.1, 0.1, -1.0], samples=[3, 3, 3]), 'inverted'),
    (EvaluateWorkspace, dict(robot='delta', mechanism='pantograph', lower=[-0.1, -0.1, -1.1],
                             upper=[0.1, 0.1, -0.9], samples=[3, 3, 3],
                             plot_path='bad.png'), 'a map shows two axes'),
    (EvaluateWorkspace, dict(robot='delta', mechanism='none', lower=[2.0, 2.0, -1.0],
                             upper=[3.0, 3.0, -1.0], samples=[3, 3, 1]), 'none of the 9'),
    (EvaluateWorkspace, dict(robot='delta', mechanism='none', lower=[0.0, 0.0],
                             upper=[0.1, 0.1], samples=[2, 2]), 'lower needs 3 values'),
])
def test_bad_payloads_and_regions(analyser, caller, srv, fields, match):
    if srv is EvaluatePosture:
        req = dict(robot='puma560', mechanism='counterweight', position=[0.0, -0.5, 3.0])
    else:
        req = dict(robot='puma560', mechanism='counterweight', samples=[3, 3])
    req.update(fields)
    name = 'evaluate_posture' if srv is EvaluatePosture else 'evaluate_workspace'
    r = caller.call(srv, f'{NS}/{name}', **req)
    assert not r.success and match in r.message, r.message
    ok = posture(caller, 'delta', 'none', DELTA_POSTURES[0])
    assert ok.success

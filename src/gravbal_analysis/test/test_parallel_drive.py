"""Mahjoub 1990's parallel-drive arms: the data files and the closed-form model, against an
independent derivation (link centres written out here, finite differences of the energies and
the kinematics, energy conservation of a free motion)."""
import numpy as np
import pytest

from gravbal_analysis.models.description import ParallelDriveDescription, load_description
from gravbal_analysis.models.parallel_drive import ParallelDriveModel

G0 = 9.81
L1, L2 = 0.50, 0.70
#: (m1, m2, h1, h2) as printed in the thesis's figures
ARMS = {'mahjoub_fig3_4': (20.0, 15.0, 0.15, 0.30), 'mahjoub_fig6_1': (20.0, 8.0, -0.20, 0.30),
        'mahjoub_fig6_8': (20.0, 8.0, -0.10, 0.35), 'mahjoub_fig6_15': (20.0, 15.0, -0.15, 0.30),
        'mahjoub_fig6_22': (20.0, 15.0, 0.15, 0.00)}


def branch_postures(rng, n, margin=0.15):
    """Postures of the branch theta_2 < theta_1 < theta_2 + pi (sec. 3.2), off singularities."""
    th1 = rng.uniform(-np.pi, np.pi, n)
    return np.stack([th1, th1 - rng.uniform(margin, np.pi - margin, n)], axis=1)


class Independent:
    """The arm of Fig. 3.4 written out from its links: centres, energies (no model code)."""

    def __init__(self, m1, m2, h1, h2, mp=0.0, I1=None, I2=None):
        self.m1, self.m2, self.h1, self.h2, self.mp = m1, m2, h1, h2, mp
        self.I1 = m1 * L1 ** 2 / 12 if I1 is None else I1
        self.I2 = m2 * L2 ** 2 / 12 if I2 is None else I2

    @staticmethod
    def e(th):
        return np.array([np.cos(th), 0.0, np.sin(th)])

    def points(self, q):
        """Centre of link 1, centre of link 2, end point (x, y, z)."""
        e1, e2 = self.e(q[0]), self.e(q[1])
        return self.h1 * e1, L1 * e1 + self.h2 * e2, L1 * e1 + L2 * e2

    def U(self, q):
        c1, c2, p = self.points(q)
        return G0 * (self.m1 * c1[2] + self.m2 * c2[2] + self.mp * p[2])

    def T(self, q, v):
        """Kinetic energy from the centres' velocities and the links' rotation rates."""
        n1, n2 = self.e(q[0] + np.pi / 2) * v[0], self.e(q[1] + np.pi / 2) * v[1]  # de_i/dt
        vel = (self.h1 * n1, L1 * n1 + self.h2 * n2, L1 * n1 + L2 * n2)
        return 0.5 * (self.m1 * vel[0] @ vel[0] + self.m2 * vel[1] @ vel[1]
                      + self.mp * vel[2] @ vel[2] + self.I1 * v[0] ** 2 + self.I2 * v[1] ** 2)


@pytest.fixture(scope='module')
def models():
    return {name: ParallelDriveModel(load_description(name)) for name in ARMS}


@pytest.fixture
def rng():
    return np.random.default_rng(1990)


def test_data_files_hold_the_printed_parameters(models):
    for name, (m1, m2, h1, h2) in ARMS.items():
        d = models[name].desc
        assert isinstance(d, ParallelDriveDescription) and d.kind == 'parallel_drive'
        assert [(k.length, k.mass, k.com) for k in d.links] == [(L1, m1, h1), (L2, m2, h2)]
        assert d.payload == 0.0 and d.gravity == (0.0, 0.0, -G0)
        assert d.torque_limits == (120.0, 120.0)
        rods = [m1 * L1 ** 2 / 12, m2 * L2 ** 2 / 12]
        assert [k.inertia for k in d.links] == pytest.approx(rods, rel=1e-15)


def test_malformed_parallel_drive_files_are_refused(tmp_path):
    good = load_description('mahjoub_fig3_4')
    text = open(good.path, encoding='utf-8').read()
    cases = {
        'tilted gravity': text.replace('gravity: [0.0, 0.0, -9.81]', 'gravity: [1.0, 0.0, -9.81]'),
        'negative payload': text.replace('payload: 0.0 ', 'payload: -1.0 '),
        'zero length': text.replace('length: 0.50', 'length: 0.0'),
        'one limit': text.replace('torque_limit: [120.0, 120.0]', 'torque_limit: [120.0]'),
        'no links': text.replace('links:', 'linkz:'),
    }
    for what, bad in cases.items():
        assert bad != text, what
        p = tmp_path / 'bad.yaml'
        p.write_text(bad, encoding='utf-8')
        with pytest.raises(ValueError):
            load_description(str(p))


def test_potential_and_gravity_against_the_link_centres(models, rng):
    """U from the centres' heights; U = g0 (A1 s1 + A2 s2) (the issue's closed form, eq. 3.1);
    g = dU/dq by central differences of the independent U; payload included."""
    for name, par in ARMS.items():
        for mp in (0.0, 2.5):
            model = models[name].with_payload(mp)
            ind = Independent(*par, mp=mp)
            m1, m2, h1, h2 = par
            A1, A2 = m1 * h1 + (m2 + mp) * L1, m2 * h2 + mp * L2
            Q = branch_postures(rng, 40)
            U = model.potential_energy(Q)
            assert U == pytest.approx([ind.U(q) for q in Q], rel=1e-12, abs=1e-12)
            assert U == pytest.approx(G0 * (A1 * np.sin(Q[:, 0]) + A2 * np.sin(Q[:, 1])),
                                      rel=1e-12, abs=1e-12)
            eps = 1e-6
            fd = np.array([[(ind.U(q + eps * e) - ind.U(q - eps * e)) / (2 * eps)
                            for e in np.eye(2)] for q in Q])
            assert np.allclose(model.gravity(Q), fd, rtol=1e-8, atol=1e-7)


def test_end_point_jacobian_and_jdqd_against_finite_differences(models, rng):
    model = models['mahjoub_fig3_4']
    ind = Independent(*ARMS['mahjoub_fig3_4'])
    Q = branch_postures(rng, 30)
    V = rng.uniform(-2, 2, Q.shape)
    P = model.end_position(Q)
    assert np.allclose(P, [ind.points(q)[2] for q in Q], atol=1e-15)
    eps = 1e-6
    J = model.jacobian(Q)
    for k in range(2):
        d = np.zeros(2)
        d[k] = eps
        fd = (model.end_position(Q + d) - model.end_position(Q - d)) / (2 * eps)
        assert np.allclose(J[:, :, k], fd, atol=1e-9)
    assert np.all(J[:, 1, :] == 0.0)               # the out-of-plane row
    # Jd qd = d/dt (J(q(t)) qd) along q(t) = q + t qd
    fd = np.einsum('kij,kj->ki',
                   (model.jacobian(Q + eps * V) - model.jacobian(Q - eps * V)) / (2 * eps), V)
    assert np.allclose(model.jdqd(Q, V), fd, atol=1e-8)
    t = model.terms(Q, V)
    assert np.allclose(t.jdqd, fd, atol=1e-8) and np.array_equal(t.J, J)
    assert t.M.shape == (30, 2, 2) and t.nle.shape == (30, 2) and t.J.shape == (30, 3, 2)


def test_mass_matrix_against_the_kinetic_energy(models, rng):
    """1/2 v^T M v equals T from the centres' velocities and the links' rotation, with and
    without a payload; polarisation gives every entry of M."""
    for name in ('mahjoub_fig3_4', 'mahjoub_fig6_1'):
        for mp in (0.0, 4.0):
            model = models[name].with_payload(mp)
            ind = Independent(*ARMS[name], mp=mp)
            Q = branch_postures(rng, 20)
            M = model.mass_matrix(Q)
            for q, Mk in zip(Q, M):
                E = np.eye(2)
                T = np.array([[ind.T(q, E[i] + E[j]) - ind.T(q, E[i]) - ind.T(q, E[j])
                               for j in range(2)] for i in range(2)])
                T[np.diag_indices(2)] = [2 * ind.T(q, E[i]) for i in range(2)]
                assert np.allclose(Mk, T, rtol=1e-8, atol=1e-9)


def test_inverse_dynamics_is_lagrange_by_finite_differences(models, rng):
    """tau = d/dt dT/dqd - dT/dq + dU/dq, every derivative a finite difference of the
    independent T and U."""
    model = models['mahjoub_fig3_4'].with_payload(1.5)
    ind = Independent(*ARMS['mahjoub_fig3_4'], mp=1.5)
    h = 1e-3
    for q, v, a in zip(branch_postures(rng, 10), rng.uniform(-3, 3, (10, 2)),
                       rng.uniform(-5, 5, (10, 2))):
        def dT_dv(qq, vv):
            return np.array([(ind.T(qq, vv + h * e) - ind.T(qq, vv - h * e)) / (2 * h)
                             for e in np.eye(2)])
        # along q(t) = q + v t + a t^2 / 2, v(t) = v + a t
        ddt = (dT_dv(q + v * h + a * h * h / 2, v + a * h)
               - dT_dv(q - v * h + a * h * h / 2, v - a * h)) / (2 * h)
        dT_dq = np.array([(ind.T(q + h * e, v) - ind.T(q - h * e, v)) / (2 * h)
                          for e in np.eye(2)])
        dU_dq = np.array([(ind.U(q + h * e) - ind.U(q - h * e)) / (2 * h) for e in np.eye(2)])
        tau = model.inverse_dynamics(q, v, a)[0]
        assert np.allclose(tau, ddt - dT_dq + dU_dq, rtol=1e-5, atol=1e-5)
        assert np.allclose(model.forward_dynamics(q, v, tau)[0], a, rtol=1e-10, atol=1e-10)


def test_free_motion_conserves_energy(models):
    """With tau = 0 the arm swings freely: T + U stays constant (RK4, 2 s), which checks the
    velocity terms c(q, qd) against M and g."""
    model = models['mahjoub_fig3_4'].with_payload(2.0)
    y = np.array([1.0, -0.3, 0.5, -1.0])

    def f(y):
        q, v = y[:2], y[2:]
        return np.concatenate([v, model.forward_dynamics(q, v, np.zeros(2))[0]])

    def energy(y):
        q, v = y[:2], y[2:]
        return 0.5 * v @ model.mass_matrix(q)[0] @ v + model.potential_energy(q)[0]

    E0, dt = energy(y), 1e-3
    for _ in range(2000):
        k1 = f(y)
        k2 = f(y + dt / 2 * k1)
        k3 = f(y + dt / 2 * k2)
        k4 = f(y + dt * k3)
        y = y + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    assert abs(energy(y) - E0) < 1e-8 * (abs(E0) + 100.0)
    assert np.ptp(y[:2]) > 0.1                       # it did move


def test_inverse_kinematics_branch_and_work_volume(models, rng):
    model = models['mahjoub_fig3_4']
    Q = branch_postures(rng, 50, margin=0.01)
    back = model.inverse_kinematics(model.end_position(Q))
    wrap = np.angle(np.exp(1j * (back - Q)))
    assert np.allclose(wrap, 0.0, atol=1e-7)
    outside = np.array([[1.3, 0.0, 0.0], [0.1, 0.0, 0.05], [0.0, 0.0, 1.25]])
    assert np.all(np.isnan(model.inverse_kinematics(outside)))
    with pytest.raises(ValueError):
        model.inverse_kinematics(np.zeros((2, 4)))
    with pytest.raises(ValueError):
        model.gravity(np.zeros((2, 3)))
    with pytest.raises(ValueError):
        model.with_payload(-1.0)


# -- counterweights (mechanisms/parallel_drive.py) behind the robot interface ----------------------
@pytest.mark.parametrize('name', ['mahjoub_fig3_4', 'mahjoub_fig6_1', 'mahjoub_fig6_8'])
def test_counterweights_leave_no_gravity_and_add_their_inertia(name, rng):
    from gravbal_analysis.robots.loader import load_robot
    robot = load_robot(name)
    bal = robot.balanced('counterweight')
    p = {k.split('.', 1)[1]: v for k, v, _ in bal.design.parameters}
    m1, m2, d1, d2 = (p['counterweight_mass_1'], p['counterweight_mass_2'],
                      p['counterweight_distance_1'], p['counterweight_distance_2'])
    Q = rng.uniform(-np.pi, np.pi, (50, 2))
    assert np.max(np.abs(bal.residual_torque(Q))) < 1e-12
    assert bal.compensation_torque(Q) == pytest.approx(robot.gravity(Q), abs=1e-12)
    # kinetic energy: the bare arm's plus the two point masses' (mc_1 at -d1 on link 1, mc_2 at
    # -d2 on link 2 behind the elbow), from their velocities in closed form
    L1 = robot.desc.links[0].length
    V = rng.uniform(-2, 2, (50, 2))
    T = 0.5 * np.einsum('ni,nij,nj->n', V, bal.terms(Q).M, V)
    T0 = 0.5 * np.einsum('ni,nij,nj->n', V, robot.terms(Q).M, V)
    u1 = np.stack([-np.sin(Q[:, 0]), np.cos(Q[:, 0])], 1)      # d(cos, sin)/dtheta
    u2 = np.stack([-np.sin(Q[:, 1]), np.cos(Q[:, 1])], 1)
    v1 = -d1 * u1 * V[:, :1]
    v2 = L1 * u1 * V[:, :1] - d2 * u2 * V[:, 1:]
    assert T == pytest.approx(T0 + 0.5 * m1 * (v1 ** 2).sum(1) + 0.5 * m2 * (v2 ** 2).sum(1),
                              rel=1e-12)


def test_field_indices_are_the_none_mechanism_parameters():
    from gravbal_analysis.robots.loader import load_robot
    p = {n: v for n, v, _ in load_robot('mahjoub_fig3_4').design_parameters('none')}
    assert p['field.global_field_index'] == 0.4 and p['field.A1'] == 20 * 0.15 + 15 * 0.5
    p = {n: v for n, v, _ in load_robot('mahjoub_fig6_1').design_parameters('none')}
    assert p['field.global_field_index'] == -1.0 and p['field.local_field_index'] == 0.0

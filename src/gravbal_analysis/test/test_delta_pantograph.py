"""The pantograph force (Baradat et al. 2008, eqs. 10-21, Tables 2-3) with the documented
reconstruction of data/delta.yaml."""
import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from gravbal_analysis.mechanisms import pantograph as pg


@pytest.fixture(scope='module')
def study(delta, delta_desc):
    return pg.static_study(delta, pg.Workspace.from_dict(delta_desc.workspace))


@pytest.fixture(scope='module')
def cases(delta, delta_desc):
    return pg.dynamic_study(delta, delta_desc.trajectory)


def test_force_reproduces_the_paper_within_one_percent(study):
    """Sec. 3.1: F = 931 N."""
    assert study.force == pytest.approx(931.0, rel=0.01)


def test_max_torque_reduction_at_least_92_percent(study):
    """Sec. 3.1: "the reduction of the maximum value of the torque is 92 %"."""
    assert study.constant.max_all >= 0.92
    assert study.constant.max_1 >= 0.92


def test_rms_reduction_readings(study):
    """Sec. 3.1 prints 99.5 %. The reduction of eq. 11's sum of squares is the reading that
    comes close (99.86 %); the reduction of the RMS value itself is 96.3 %."""
    c = study.constant
    assert c.sum_of_squares == pytest.approx(1 - (1 - c.rms) ** 2, abs=1e-12)
    assert abs(c.sum_of_squares - 0.995) < 0.005 < abs(c.rms - 0.995)


def test_eq12_is_the_minimum_of_eq10(delta, delta_desc):
    """The closed form against a numerical minimisation of the RMS (eq. 10) itself."""
    ws = pg.Workspace.from_dict(dict(delta_desc.workspace, spacing=0.1))
    P = ws.points()
    theta = delta.inverse_kinematics(P)
    J3 = delta.jacobian(theta, P)[:, 2, :]
    tau = delta.static_torque(theta, P)

    def rms(F):
        return np.sqrt(np.sum((tau - J3 * F) ** 2) / len(P))

    res = minimize_scalar(rms, bounds=(0.0, 2000.0), method='bounded',
                          options={'xatol': 1e-8})
    assert pg.constant_force(J3, tau) == pytest.approx(res.x, abs=1e-4)


def test_force_lies_between_platform_weight_and_total_weight(study):
    """The force carries the platform and half of each parallelogram exactly (86.8 kg) and part of
    the arms and elbows, never more than the whole robot (110.8 kg)."""
    g = 9.81
    assert (79.0 + 3 * 2.6) * g < study.force < (79.0 + 3 * (2.3 + 5.2 + 3.1)) * g


def test_variable_force_eq18_gives_back_the_torques(delta, rng):
    """Eq. 18: J^T F^res = tau; with F^res_z applied only J^T (F_x, F_y, 0) is left."""
    P = np.stack([rng.uniform(-0.4, 0.4, 50), rng.uniform(-0.4, 0.4, 50),
                  rng.uniform(-1.3, -0.7, 50)], axis=1)
    theta = delta.inverse_kinematics(P)
    J = delta.jacobian(theta, P)
    tau = delta.static_torque(theta, P)
    f = pg.resultant_force(J, tau)
    assert np.allclose(np.einsum('nji,nj->ni', J, f), tau, atol=1e-9)
    left = tau - J[:, 2, :] * f[:, 2:3]
    assert np.allclose(left, np.einsum('nji,nj->ni', J[:, :2, :], f[:, :2]), atol=1e-9)


def test_variable_static_force_differs_little_from_constant(study):
    """Sec. 4.1: the minimised torques with constant and variable force differ by about 1 %."""
    assert abs(study.variable_eq18.max_1 - study.constant.max_1) < 0.02
    assert abs(study.variable_eq18.rms - study.constant.rms) < 0.02
    assert study.variable_lsq.sum_of_squares >= study.constant.sum_of_squares   # per-point optimum


def test_reductions_both_readings():
    r = pg.reductions(np.array([[3.0, 4.0, 0.0]]), np.array([[0.3, 0.4, 0.0]]))
    assert r.rms == pytest.approx(0.9) and r.sum_of_squares == pytest.approx(0.99)
    assert r.max_1 == pytest.approx(0.9) and r.rms_unbalanced == pytest.approx(5.0)


def test_trajectory_is_timed_to_table2(cases, delta_desc):
    """The sampled motion's largest speed and acceleration are Table 2's row."""
    for c, (a, v) in zip(cases, delta_desc.trajectory['cases']):
        assert c.v_reached == pytest.approx(v, rel=1e-9)
        assert c.a_reached == pytest.approx(a, rel=1e-9)


def test_trajectory_path(delta_desc):
    tr = pg.line_circle_trajectory(delta_desc.trajectory, 1.05, 0.79)
    line = tr.P[:, 2] > -1.35 + 1e-12
    assert np.allclose(tr.P[line, :2], [0.3, 0.0])                     # vertical line
    circ = ~line
    assert np.allclose(np.hypot(tr.P[circ, 0], tr.P[circ, 1]), 0.3)   # horizontal circle
    assert np.allclose(tr.P[circ, 2], -1.35)
    assert np.allclose(tr.P[-1], [0.3, 0.0, -1.35]) and np.allclose(tr.Pd[[0, -1]], 0.0, atol=1e-3)
    # velocity is the time derivative of position
    dP = np.gradient(tr.P, tr.t, axis=0)
    assert np.max(np.abs(dP - tr.Pd)[2:-2]) < 0.01


def test_dynamic_cases_follow_table2_and_table3_trends(cases):
    """Tables 2-3: the faster the motion, the smaller the optimal constant force and the smaller
    the gains of both the constant and the variable force."""
    F = [c.force for c in cases]
    gc = [c.gain_constant for c in cases]
    gv = [c.gain_variable for c in cases]
    assert F[0] > F[1] > F[2]
    assert gc[0] > gc[1] > gc[2] and gv[0] > gv[1] > gv[2]
    assert cases[0].max_1_unbalanced < cases[2].max_1_unbalanced
    assert gv[2] > gc[2]                 # the variable force helps most in the fastest case


def test_slow_case_is_quasi_static(cases, study):
    """At a = 0.1 m/s^2 the optimal force is close to the static one (Table 2: 956 vs 931 N)."""
    assert cases[0].force == pytest.approx(study.force, rel=0.02)


def test_rod_inertia_changes_the_dynamic_force_little(cases):
    """The cost of lumping the parallelograms at their ends, along Table 2's motions."""
    for c in cases:
        assert abs(c.force_rod - c.force) < 0.01 * c.force

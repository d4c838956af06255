"""Counterweights (Cheng eqs. 1-3, 52-53, Table 5) and auxiliary parallelograms (eqs. 9-11,
Table 6): the thesis's printed sizing and the physical designs' balance."""
import numpy as np
import pytest

from gravbal_analysis.mechanisms import parallelogram as pg
from gravbal_analysis.mechanisms.balancer import thesis_sizing

from conftest import random_postures


def test_eq3_and_eq9_10_with_the_thesis_reading_reproduce_the_printed_numbers(puma):
    """By hand: eq. 3 with c_2 = 0.0794, the wrist at d_4 = 0.4331 and wc_2 = 0.05 gives
    (4.8 * 0.0794 + 1.25 * 0.4331) / 0.05 = 18.45 kg; eq. 10 with the wrist at 0.4141 gives
    (4.8 * 0.0794 + 1.25 * 0.4141) * 9.81 / (0.2 * 0.2) = 220.42 N/m; eq. 9 gives
    (17.4 * 0.2275 + 6.05 * 0.4318) * 9.81 / (0.3 * 0.2) = 1074.34 N/m."""
    s = thesis_sizing(puma)
    assert s['eq3'][1] == pytest.approx(18.45, abs=0.01)
    assert s['eq9_10'] == pytest.approx([1074.34, 220.42], abs=0.01)
    # the printed upper-arm counterweight (70.62 kg) is NOT what eq. 3 gives:
    # (17.4 * 0.2275 + 0.4318 * (18.45 + 6.05)) / 0.2 = 72.69 kg
    assert s['eq3'][0] == pytest.approx(72.69, abs=0.01)


def test_physical_counterweights_cancel_gravity_everywhere(analyzer, rng):
    bal = analyzer.balanced('counterweight')
    Q = random_postures(rng, 500)
    assert np.max(np.abs(bal.residual_torque(Q))) < 1e-10
    assert np.max(np.abs(bal.compensation_torque(Q) - analyzer.robot.model.gravity(Q))) < 1e-10
    # the centre of mass of the whole arm sits on the shoulder axis: potential energy constant
    assert np.ptp(bal.potential_energy(Q)) < 1e-10


def test_physical_counterweight_masses_by_hand(analyzer):
    """Forearm: |S| = |4.8 (0, -0.070) + 1.25 (-0.0203, -0.4141)| = 0.85398 kg m at wc = 0.05 m.
    Upper arm: |17.4 (0.068, 0.006) + (6.05 + cm_2) (0.4318, 0)| at wc = 0.2 m."""
    p = dict((n, v) for n, v, _ in analyzer.balanced('counterweight').design.parameters)
    s2 = np.hypot(1.25 * -0.0203, 4.8 * -0.070 + 1.25 * -0.4141)
    cm2 = s2 / 0.05
    cm1 = np.hypot(17.4 * 0.068 + (6.05 + cm2) * 0.4318, 17.4 * 0.006) / 0.2
    assert p['physical.counterweight_mass_2'] == pytest.approx(cm2, rel=1e-12)
    assert p['physical.counterweight_mass_1'] == pytest.approx(cm1, rel=1e-12)
    assert p['physical.counterweight_distance_1'] == pytest.approx(0.2)


def test_counterweight_inertia_follows_eq52(analyzer):
    """The elbow's inertia M_33 does not depend on q; the forearm counterweight adds
    cm wc^2 = (m c)^2 / cm, which is eq. 52's (1 + m/cm) m c^2 - m c^2 with m c = |S|."""
    bal = analyzer.balanced('counterweight')
    q = np.array([[0.1, -0.7, 1.9]])
    m33_cw = bal.arm.terms(q).M[0, 2, 2]
    m33 = analyzer.robot.model.terms(q).M[0, 2, 2]
    mc = np.hypot(1.25 * -0.0203, 4.8 * -0.070 + 1.25 * -0.4141)
    cm = mc / 0.05
    assert m33_cw - m33 == pytest.approx(mc ** 2 / cm, rel=1e-12)


def test_thesis_counterweights_are_the_printed_ones(thesis_analyzer):
    p = dict((n, v) for n, v, _ in thesis_analyzer.balanced('counterweight').design.parameters)
    assert p['thesis.counterweight_mass_1'] == 70.62
    assert p['thesis.counterweight_mass_2'] == pytest.approx(18.45, abs=0.01)
    assert p['thesis.eq3_counterweight_mass_2'] == pytest.approx(18.45, abs=0.01)


def test_physical_parallelogram_keeps_total_energy_constant(analyzer, rng):
    bal = analyzer.balanced('parallelogram')
    Q = random_postures(rng, 500)
    e = bal.potential_energy(Q)
    assert np.ptp(e) < 1e-9 * np.max(np.abs(e))
    assert np.max(np.abs(bal.residual_torque(Q))) < 1e-10
    # massless auxiliary links: the inertia is the unbalanced arm's (eq. 56 with m_p = m_h = 0)
    assert np.allclose(bal.arm.terms(Q[:5]).M, analyzer.robot.model.terms(Q[:5]).M, atol=1e-14)


def test_spring_torque_is_minus_the_gradient_of_spring_energy(thesis_analyzer, rng):
    bal = thesis_analyzer.balanced('parallelogram')
    arm, springs = bal.arm, bal.design.springs
    h = 1e-6
    for q in random_postures(rng, 10):
        fd = [-(pg.spring_energy(arm, springs, q + h * e)[0]
                - pg.spring_energy(arm, springs, q - h * e)[0]) / (2 * h) for e in np.eye(3)]
        assert np.allclose(pg.spring_torque(arm, springs, q)[0], fd, atol=1e-6)


def test_spring_energy_by_hand(thesis_analyzer):
    """At q = 0 the upper arm is horizontal (the spring spans sqrt(lc^2 + lp^2)) and the forearm
    points up, its attachment direction (-0.0203, -0.4331)/|.| of frame 3 tilted from vertical."""
    bal = thesis_analyzer.balanced('parallelogram')
    e = pg.spring_energy(bal.arm, bal.design.springs, [0.0, 0.0, 0.0])[0]
    e1 = 0.5 * 1074.34 * (0.3 ** 2 + 0.2 ** 2)
    cos_up = 0.4331 / np.hypot(0.0203, 0.4331)
    e2 = 0.5 * 220.42 * (0.2 ** 2 + 0.2 ** 2 - 2 * 0.2 * 0.2 * cos_up)
    assert e == pytest.approx(e1 + e2, rel=1e-12)


def test_thesis_springs_overbalance_the_physical_arm(thesis_analyzer, rng):
    """The printed k_1 was sized with c_1 = 0.2275 m instead of the upper arm's 0.068 m: fitted
    to the arm as modelled, it leaves a large residual torque at the shoulder."""
    bal = thesis_analyzer.balanced('parallelogram')
    Q = random_postures(rng, 200)
    assert np.max(np.abs(bal.residual_torque(Q)[:, 1])) > 20.0

"""Modified D-H error model (Cheng eqs. 33-49) and the deterioration rate (eq. 50)."""
import numpy as np
import pytest

from gravbal_analysis.analysis import deterioration as de
from gravbal_analysis.analysis import error_model as em
from gravbal_analysis.mechanisms import registry

from conftest import random_postures, MIXED


def test_generators_are_the_derivatives_of_eq33():
    x0 = np.array([0.3, 0.2, 0.4, 0.7, 0.1])
    A = em.dh_transform(*x0)
    D = em.generators(*x0)
    h = 1e-6
    for i, p in enumerate(em.PARAMETERS):
        xp, xm = x0.copy(), x0.copy()
        xp[i] += h
        xm[i] -= h
        fd = (em.dh_transform(*xp) - em.dh_transform(*xm)) / (2 * h)
        assert np.allclose(D[p] @ A, fd, atol=1e-9), p


def test_thesis_printed_generators_have_D_a_and_D_alpha_swapped():
    """Eq. 36 as printed: 'D_a' = [[0,0,St,-d St],[0,0,-Ct,d Ct],[-St,Ct,0,0]] is the rotation
    about x_i (our D_alpha); 'D_alpha' = translation (Ct, St, 0) is our D_a."""
    t, d, a, al = 0.3, 0.2, 0.4, 0.7
    D = em.generators(t, d, a, al)
    st, ct = np.sin(t), np.cos(t)
    printed_Da = np.array([[0, 0, st, -d * st], [0, 0, -ct, d * ct], [-st, ct, 0, 0], [0, 0, 0, 0]])
    printed_Dalpha = np.array([[0, 0, 0, ct], [0, 0, 0, st], [0, 0, 0, 0], [0, 0, 0, 0]])
    assert np.allclose(D['alpha'], printed_Da) and np.allclose(D['a'], printed_Dalpha)
    # D_beta (1, 4): the derivative gives +a St Sa - d Ct Ca (eq. 37's expansion), not -a St Sa ...
    sa, ca = np.sin(al), np.cos(al)
    assert D['beta'][0, 3] == pytest.approx(a * st * sa - d * ct * ca)


def test_table2_chain_jacobian_equals_pinocchio(puma, rng):
    """Eqs. 15-17 on the printed Table 2 chain vs Pinocchio on the Craig-frame model."""
    Q = random_postures(rng, 30)
    assert np.allclose(em.dh_jacobian(puma.desc, Q), puma.terms(Q).J, atol=1e-14)


def test_zero_errors_rebuild_the_nominal_model(puma, rng):
    Q = random_postures(rng, 10)
    p = em.perturbed_arm(puma, np.zeros((4, 5)))
    a, b = puma.terms(Q), p.terms(Q)
    for x, y in ((a.M, b.M), (a.g, b.g), (a.J, b.J)):
        assert np.allclose(x, y, atol=1e-13)


def test_length_error_moves_the_wrist_by_hand(puma):
    """+1 mm on a_2 (row 2) moves the wrist 1 mm along the upper arm, (cos q2, 0, -sin q2) at
    q1 = 0; +1 mm on d_4 (row 4) moves it 1 mm along the forearm (elbow to wrist direction
    (-0.0203, -0.4331)/|.| turned by q2 + q3; at q1 = 0 the forearm axis is (sin(q2+q3), 0,
    cos(q2+q3)))."""
    q = np.array([0.0, -0.6, 2.4])
    E = np.zeros((4, 5))
    E[1, 2] = 1e-3
    dp = em.perturbed_arm(puma, E).end_position(q)[0] - puma.end_position(q)[0]
    assert np.allclose(dp, 1e-3 * np.array([np.cos(q[1]), 0.0, -np.sin(q[1])]), atol=1e-15)
    E = np.zeros((4, 5))
    E[3, 1] = 1e-3
    dp = em.perturbed_arm(puma, E).end_position(q)[0] - puma.end_position(q)[0]
    s = q[1] + q[2]
    assert np.allclose(dp, 1e-3 * np.array([np.sin(s), 0.0, np.cos(s)]), atol=1e-15)


def test_angle_error_is_a_joint_offset(puma, rng):
    q = random_postures(rng, 5)
    E = np.zeros((4, 5))
    E[:3, 0] = [0.01, -0.02, 0.03]
    p = em.perturbed_arm(puma, E)
    assert np.allclose(p.end_position(q), puma.end_position(q + [0.01, -0.02, 0.03]), atol=1e-14)
    assert np.allclose(p.gravity(q), puma.gravity(q + [0.01, -0.02, 0.03]), atol=1e-12)


def test_first_order_jacobian_error_shrinks_quadratically(puma, rng):
    Q = random_postures(rng, 20)
    E = rng.normal(size=(4, 5)) * 1e-3
    errs = []
    for s in (1.0, 0.1):
        exact = em.perturbed_arm(puma, s * E).terms(Q).J
        errs.append(np.abs(exact - em.first_order_jacobian(puma.desc, Q, s * E)).max())
    assert errs[1] < 0.02 * errs[0]          # quadratic: 1/100 for 1/10 of the errors


@pytest.mark.parametrize('mechanism', registry.names() + MIXED)
def test_exact_and_first_order_dr_agree_to_first_order(analyzer, rng, mechanism):
    bal = analyzer.balanced(mechanism)
    Q = random_postures(rng, 20)
    state = de.AgeingState(12.0, 0.1, ('a2', 'd4'), (4e-3, 4e-3))   # large, to see the curvature
    diffs = []
    for s in (1.0, 0.1):
        st = de.AgeingState(12.0, 0.1 * s, ('a2', 'd4'), tuple(s * x for x in state.length_error))
        exact = de.deterioration_rate(bal, Q, st, method='exact')[0]
        first = de.deterioration_rate(bal, Q, st, method='first_order')[0]
        diffs.append(np.abs(exact - first).max())
    assert diffs[1] < 0.02 * diffs[0]


def test_dr_is_zero_as_built(analyzer, rng):
    Q = random_postures(rng, 20)
    st = de.ageing_state(analyzer.desc, 0.0, [1.0, 1.0])
    assert st.angular_error_deg == 0.0 and st.length_error == (0.0, 0.0)
    for mech in registry.names() + MIXED:
        dr, r_i, r_e, _ = de.deterioration_rate(analyzer.balanced(mech), Q, st)
        assert np.array_equal(r_i, r_e) and np.all(dr == 0.0)


def test_worst_signs_bound_every_fixed_combination(analyzer, rng):
    bal = analyzer.balanced('none')
    Q = random_postures(rng, 15)
    st = de.ageing_state(analyzer.desc, 12.0, [1.0, 1.0])
    worst = de.deterioration_rate(bal, Q, st, signs='worst')[0]
    for signs in ('positive', 'negative', [1, -1, 1, -1, 1]):
        assert np.all(worst >= de.deterioration_rate(bal, Q, st, signs=signs)[0] - 1e-15)


def test_bad_signs(analyzer):
    with pytest.raises(ValueError, match='signs'):
        de.sign_vectors(analyzer.desc, 'random')
    with pytest.raises(ValueError, match='5 values'):
        de.sign_vectors(analyzer.desc, [1, 1])

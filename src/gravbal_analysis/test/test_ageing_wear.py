"""Controller ageing and Archard wear against Cheng 2011 Table 1."""
import numpy as np
import pytest

from gravbal_analysis.analysis import deterioration as de
from gravbal_analysis.analysis import wear
from gravbal_analysis.analysis.ageing import angular_error_deg

YEARS = np.arange(1, 13)
# Table 1 as printed
ANGLE = [1.00e-12, 1.00e-6, 1.00e-4, 1.00e-3, 3.98e-3, 1.00e-2, 1.93e-2, 3.16e-2, 4.64e-2,
         6.31e-2, 8.11e-2, 0.10]
UNBALANCED = [3.58e-5, 7.17e-5, 1.08e-4, 1.43e-4, 1.79e-4, 2.15e-4, 2.51e-4,
              2.87e-4,   # printed 2.81e-4: a misprint, the column is 3.58e-5 * t (8 * 3.583e-5)
              3.23e-4, 3.58e-4, 3.94e-4, 0.00043]
CW_LINK1 = [1.72e-4, 3.44e-4, 5.15e-4, 6.87e-4, 8.59e-4, 1.03e-3, 1.20e-3, 1.38e-3, 1.55e-3,
            1.72e-3, 1.89e-3, 0.00206]
CW_LINK2 = [1.45e-4, 2.90e-4, 4.35e-4, 5.80e-4, 7.26e-4, 8.71e-4, 1.02e-3, 1.16e-3, 1.31e-3,
            1.45e-3, 1.60e-3, 0.00174]


def test_angular_error_column_exactly():
    e = angular_error_deg(YEARS)
    assert np.allclose(e, 10.0 ** (-12.0 / YEARS), rtol=1e-14, atol=0)
    assert np.allclose(e, ANGLE, rtol=5e-3, atol=0)    # the table's three printed digits
    assert angular_error_deg(0.0) == 0.0
    assert angular_error_deg(24.0, 0.2, 24.0) == pytest.approx(0.2)


def test_table1_unbalanced_columns(puma_desc):
    for t, expected in zip(YEARS, UNBALANCED):
        st = de.ageing_state(puma_desc, float(t), [1.0, 1.0])
        assert st.length_error == pytest.approx((expected, expected), rel=0.01)


def test_table1_counterweight_columns_from_the_weight_ratio(thesis_analyzer):
    """The thesis counterweights' joints carry (23.45 + 70.62 + 18.45) / 23.45 = 4.80 and
    (6.05 + 18.45) / 6.05 = 4.05 times the unbalanced arm's weight."""
    an = thesis_analyzer
    q = np.zeros((1, 3))
    ratios = [wear.wear_ratio(an.balanced('counterweight'), an.balanced('none'), q, j)
              for j in ('joint_2', 'joint_3')]
    assert ratios == pytest.approx([(23.45 + 70.62 + 18.45) / 23.45, (6.05 + 18.45) / 6.05])
    for t, e1, e2 in zip(YEARS, CW_LINK1, CW_LINK2):
        st = de.ageing_state(an.desc, float(t), ratios)
        assert st.length_error == pytest.approx((e1, e2), rel=0.01)


def test_spring_joint_force_by_hand(thesis_analyzer):
    """q = 0, thesis springs: the upper arm is horizontal, the spring pulls with
    F = k1 (lp z - lc x) = 1074.34 (-0.3, 0, 0.2) N; W = -23.45 * 9.81 z."""
    bal = thesis_analyzer.balanced('parallelogram')
    F = 1074.34 * np.array([-0.3, 0.0, 0.2])
    W = np.array([0.0, 0.0, -23.45 * 9.81])
    expected = np.linalg.norm(W + F) + np.linalg.norm(F)
    assert wear.joint_normal_force(bal, [[0.0, 0.0, 0.0]], 'joint_2')[0] == pytest.approx(expected)
    unbalanced = thesis_analyzer.balanced('none')
    assert wear.joint_normal_force(unbalanced, [[0.0, 0.0, 0.0]], 'joint_2')[0] == pytest.approx(
        23.45 * 9.81)

"""core.vec3.cross against numpy's np.cross: the same products, bit for bit, broadcast alike."""
import numpy as np
import pytest

from gravbal_analysis.core.vec3 import cross


@pytest.mark.parametrize('sa, sb', [((3,), (3,)), ((5, 3), (3,)), ((1, 3), (4, 3)),
                                    ((2, 3, 2, 3), (2, 3, 2, 3)), ((7, 1, 3), (1, 6, 3))])
def test_cross_equals_numpy(sa, sb):
    rng = np.random.default_rng(3)
    a, b = rng.normal(size=sa), rng.normal(size=sb)
    assert np.array_equal(cross(a, b), np.cross(a, b))
    e = np.eye(3)                                   # the right-handed basis: x cross y = z
    assert np.array_equal(cross(e[0], e[1]), e[2]) and np.array_equal(cross(e[1], e[0]), -e[2])


def test_cross_of_lists_and_integers():
    assert np.array_equal(cross([0, 0, 1], [1.0, 2.0, 3.0]), np.cross([0, 0, 1], [1.0, 2.0, 3.0]))


def test_hadamard_ratio_3_is_det_over_column_norms():
    """Against numpy's determinant and norms (LAPACK), on random, orthogonal, singular and
    zero-column matrices."""
    from gravbal_analysis.core.vec3 import hadamard_ratio_3
    rng = np.random.default_rng(3)
    for m in rng.normal(size=(200, 3, 3)):
        want = abs(np.linalg.det(m)) / np.prod(np.linalg.norm(m, axis=0))
        assert hadamard_ratio_3(m.tolist()) == pytest.approx(want, rel=1e-12)
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    assert hadamard_ratio_3(q.tolist()) == pytest.approx(1.0, rel=1e-12)
    assert hadamard_ratio_3([[1.0, 2.0, 3.0], [2.0, 4.0, 6.0], [0.5, 1.0, 1.5]]) == 0.0
    assert np.isnan(hadamard_ratio_3([[0.0, 1.0, 2.0], [0.0, 3.0, 4.0], [0.0, 5.0, 7.0]]))


def test_cross3_and_det3_are_numpys():
    from gravbal_analysis.core.vec3 import cross3, det3
    rng = np.random.default_rng(5)
    for a, b, c in rng.normal(size=(200, 3, 3)):
        np.testing.assert_allclose(cross3(a.tolist(), b.tolist()), np.cross(a, b),
                                   rtol=1e-13, atol=1e-15)
        m = np.array([a, b, c])
        assert det3(m.tolist()) == pytest.approx(np.linalg.det(m), rel=1e-10, abs=1e-14)

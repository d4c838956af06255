"""core.vec3.cross against numpy's np.cross: the same products (to rounding), broadcast alike."""
import numpy as np
import pytest

from gravbal_analysis.core.vec3 import cross


@pytest.mark.parametrize('sa, sb', [((3,), (3,)), ((5, 3), (3,)), ((1, 3), (4, 3)),
                                    ((2, 3, 2, 3), (2, 3, 2, 3)), ((7, 1, 3), (1, 6, 3))])
def test_cross_equals_numpy(sa, sb):
    rng = np.random.default_rng(3)
    a, b = rng.normal(size=sa), rng.normal(size=sb)
    np.testing.assert_allclose(cross(a, b), np.cross(a, b), rtol=1e-14, atol=1e-15)
    e = np.eye(3)                                   # the right-handed basis: x cross y = z
    assert np.array_equal(cross(e[0], e[1]), e[2]) and np.array_equal(cross(e[1], e[0]), -e[2])


def test_cross_of_lists_and_integers():
    assert np.array_equal(cross([0, 0, 1], [1.0, 2.0, 3.0]), [-2.0, 1.0, 0.0])

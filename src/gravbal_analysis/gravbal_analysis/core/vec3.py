"""Small-array vector algebra of 3-vectors for the per-request paths.

``np.cross`` moves axes and normalises them on every call (about 20 us here for a handful of
vectors, measured with timeit); the same products written out cost under half of that and give
bit-identical results (the same operations in the same order).
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ['cross', 'cross3', 'det3', 'hadamard_ratio_3']


def cross(a, b) -> np.ndarray:
    """a x b over the last axis (length 3), broadcast like ``np.cross(a, b)``."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    np.subtract(a1 * b2, a2 * b1, out=out[..., 0])
    np.subtract(a2 * b0, a0 * b2, out=out[..., 1])
    np.subtract(a0 * b1, a1 * b0, out=out[..., 2])
    return out


def cross3(a, b) -> list:
    """a x b of two 3-sequences of floats, as a list (``cross``'s operations, in Python floats)."""
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def det3(m) -> float:
    """det m of one 3 x 3 matrix (nested sequences of floats), by the first row's cofactors."""
    (a, b, c), (d, e, f), (g, k, i) = m
    return a * (e * i - f * k) - b * (d * i - f * g) + c * (d * k - e * g)


def hadamard_ratio_3(m) -> float:
    """|det m| / the product of m's column norms for one 3 x 3 matrix (nested lists of floats):
    0 at a singular matrix, 1 for orthogonal columns, NaN when a column is zero. In Python
    floats, for the single-request paths (the acceleration radius's singular flag,
    ``analysis.limits.hadamard_ratio``)."""
    (a, b, c), (d, e, f), (g, k, i) = m
    cols = (math.sqrt(a * a + d * d + g * g) * math.sqrt(b * b + e * e + k * k)
            * math.sqrt(c * c + f * f + i * i))
    return abs(det3(m)) / cols if cols > 0.0 else math.nan

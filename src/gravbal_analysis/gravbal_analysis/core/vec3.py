"""The cross product of 3-vectors for the per-request paths.

``np.cross`` moves axes and normalises them on every call (about 20 us here for a handful of
vectors, measured with timeit); the same products written out cost under half of that.
"""
from __future__ import annotations

import numpy as np

__all__ = ['cross']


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

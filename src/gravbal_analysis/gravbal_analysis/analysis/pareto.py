"""The Pareto set of a design sweep: the designs no other design beats on every objective.

Design i dominates design j when it is at least as good on every objective and strictly better on
one. ``pareto_front`` sorts the designs by their first objective and sweeps them once, keeping a
design when none kept before dominates it (sorting lexicographically makes every dominator come
first), which is O(N F k) for F front members instead of the O(N^2 k) pairwise check.
"""
from __future__ import annotations

import numpy as np

__all__ = ['pareto_front', 'dominates']


def _oriented(objectives, maximise) -> np.ndarray:
    """Objectives as (N, k) costs to minimise (maximised ones negated); NaN counts as worst."""
    F = np.array(objectives, dtype=float, copy=True, ndmin=2)
    if F.ndim != 2:
        raise ValueError(f'objectives must be (N, k), got shape {F.shape}')
    sign = np.where(np.asarray(maximise, bool), -1.0, 1.0)
    if sign.shape not in ((), (F.shape[1],)):
        raise ValueError(f'maximise needs {F.shape[1]} flags, got {sign.shape}')
    F = F * sign
    return np.where(np.isnan(F), np.inf, F)


def dominates(a, b) -> bool:
    """Cost vector a dominates b (all <=, one <)."""
    return bool(np.all(a <= b) and np.any(a < b))


def pareto_front(objectives, maximise=False) -> np.ndarray:
    """Indices (ascending) of the non-dominated rows of ``objectives`` (N, k).

    ``maximise``: one flag per objective (or one for all), True where larger is better. Rows
    that are equal on every objective are all kept (none dominates the other)."""
    F = _oriented(objectives, maximise)
    order = np.lexsort(F.T[::-1])           # by the first objective, ties by the next ones
    front = []
    kept = np.empty((0, F.shape[1]))
    for i in order:
        f = F[i]
        if len(kept) and np.any(np.all(kept <= f, axis=1) & np.any(kept < f, axis=1)):
            continue
        front.append(i)
        kept = np.vstack([kept, f])
    return np.sort(np.array(front, dtype=int))

"""One posture against independent derivations, and as a row of a batch.

* the force capability of a few rows (``force_radius``, ``payload_capacity``,
  ``generalized_weight``) against their defining equations (J^T W = -static, the force radius
  by brute force over the force set's boundary, the payload on the torque bound's boundary);
* a request's answer (``Analyzer.evaluate`` and ``capabilities`` at one posture) as a row of a
  batch of postures: each equation has one implementation, so a row gets its numbers alone;
* ``ObjectCache`` by identity: an unhashable owner, values gone with their owner.
"""
import gc

import numpy as np
import pytest

from gravbal_analysis.analysis.force_capability import force_radius, payload_capacity
from gravbal_analysis.analysis.generalized_weight import generalized_weight
from gravbal_analysis.analysis.requests import make_analyzer
from gravbal_analysis.core.memo import ObjectCache

from conftest import random_postures

N_BATCH = 12                    # postures in the batches a single posture is a row of


def _close(a, b, rtol=1e-12):
    a, b = np.asarray(a, float), np.asarray(b, float)
    scale = max(np.abs(b).max(), 1e-300)
    assert np.allclose(a, b, rtol=rtol, atol=rtol * scale), (a, b)


def _force_radius_brute(J, static, limits):
    """min over the unit sphere of u of |F| with ||L^-1 (static + J^T F)|| = 1 along u: the
    boundary distance of the force set in direction u, F = t u, t the positive root."""
    Linv = 1.0 / np.asarray(limits)
    A, h = Linv[:, None] * J.T, Linv * static

    def dist(u):
        a = A @ u
        aa, ah, hh = a @ a, a @ h, h @ h
        return (-ah + np.sqrt(ah * ah - aa * (hh - 1.0))) / aa
    from scipy.optimize import minimize
    th, ph = np.meshgrid(np.linspace(0, np.pi, 200), np.linspace(0, 2 * np.pi, 400))
    U = np.stack([np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)], -1)
    d = np.array([dist(u) for u in U.reshape(-1, 3)])
    k = np.argmin(d)
    u0 = U.reshape(-1, 3)[k]
    f = lambda x: dist(np.array([np.sin(x[0]) * np.cos(x[1]), np.sin(x[0]) * np.sin(x[1]),  # noqa
                                 np.cos(x[0])]))
    res = minimize(f, [np.arccos(np.clip(u0[2], -1, 1)), np.arctan2(u0[1], u0[0])],
                   method='Nelder-Mead', options=dict(xatol=1e-12, fatol=1e-14, maxiter=20000))
    return min(res.fun, d[k])


def test_capability_of_a_few_rows_against_its_definitions(puma, rng):
    Q = random_postures(rng, 3)
    t = puma.terms(Q)
    g = np.asarray(puma.desc.gravity, float)
    W, _ = generalized_weight(t.J, t.g)
    fr = force_radius(t.J, t.g, puma.limits)
    pc = payload_capacity(t.J, t.g, puma.limits, g)
    Linv = 1.0 / puma.limits
    for k in range(3):
        # the generalized weight: J^T W = -g(q) (Mahjoub sec. 3.3)
        _close(t.J[k].T @ W[k], -t.g[k], rtol=1e-10)
        # the force radius: the force set's boundary distance, by brute force
        if fr[k] > 0:
            assert fr[k] == pytest.approx(_force_radius_brute(t.J[k], t.g[k], puma.limits),
                                          rel=1e-6)
        # the payload capacity: the torque of the arm holding it is on the bound's boundary
        tau = t.g[k] + pc[k] * (-t.J[k].T @ g)
        assert np.linalg.norm(Linv * tau) == pytest.approx(1.0, rel=1e-12)


# -- a request's answer: the kernels change nothing ----------------------------------------------

@pytest.mark.parametrize('robot, mechanism, position', [
    ('puma560', 'counterweight', [0.0, -0.5, 3.0]), ('puma560', 'parallelogram', [0.3, -0.6, 2.6]),
    ('delta', 'pantograph', [0.7, 0.7, 0.7])])
@pytest.mark.parametrize('bound', ['ellipsoid', 'box'])
def test_a_request_is_its_row_of_a_batch(robot, mechanism, position, bound):
    """Analyzer.evaluate and capabilities at one posture (the kernels) against the same posture
    as a row of a batch (the numpy paths)."""
    an = make_analyzer(robot)
    q = np.array([position])
    Q = np.vstack([q] + [q + 0.05 * k for k in range(1, N_BATCH)])
    one = an.evaluate(mechanism, q, bound=bound)
    many = an.evaluate(mechanism, Q, bound=bound)
    for a, b in zip(one[:3], many[:3]):
        _close(a, b[:1])
    cap_one = an.capabilities([one[3], one[4]], bound, q)
    cap_many = an.capabilities([many[3], many[4]], bound, Q)
    for c1, cm in zip(cap_one, cap_many):
        _close(c1.generalized_weight, cm.generalized_weight[:1])
        _close(c1.force_radius, cm.force_radius[:1])
        _close(c1.payload_capacity, cm.payload_capacity[:1])


# -- the caches ---------------------------------------------------------------------------------

class _Unhashable:
    __hash__ = None


def test_object_cache_takes_unhashable_owners_and_drops_them():
    cache = ObjectCache(2)
    a, b = _Unhashable(), _Unhashable()
    made = []
    assert cache.get(a, 'k', lambda: made.append('a') or 1) == 1
    assert cache.get(a, 'k', lambda: made.append('a2') or 2) == 1      # kept
    assert cache.get(b, 'k', lambda: made.append('b') or 3) == 3       # per owner
    assert made == ['a', 'b']
    for key in ('x', 'y'):                                             # at most 2 per owner
        cache.get(a, key, lambda: 0)
    assert cache.get(a, 'k', lambda: 4) == 4
    del a
    gc.collect()
    assert len(cache._data) == 1                                       # a's values went


def test_hadamard_ratio_is_its_closed_form(puma, rng):
    """|det J| / the product of J's column norms, written out per posture (cofactor expansion
    of the 3 x 3 determinant), for one Jacobian and a batch alike; 0 for a zero Jacobian."""
    from gravbal_analysis.analysis.limits import hadamard_ratio
    J = puma.terms(random_postures(rng, 6)).J
    J[5] = 0.0
    for k in range(6):
        (a, b, c), (d, e, f), (g, h, i) = J[k].tolist()
        det = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)
        norms = np.prod([np.sqrt(sum(J[k][r, j] ** 2 for r in range(3))) for j in range(3)])
        want = abs(det) / norms if norms > 0 else 0.0
        assert hadamard_ratio(J[k:k + 1])[0] == pytest.approx(want, rel=1e-12, abs=1e-15)
        assert hadamard_ratio(J)[k] == pytest.approx(want, rel=1e-12, abs=1e-15)
    assert hadamard_ratio(J[5:]).tolist() == [0.0]

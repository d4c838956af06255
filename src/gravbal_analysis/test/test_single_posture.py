"""The single-request kernels (issue 8: a few rows in Python floats around one LAPACK call)
against the batched numpy path they stand in for, and against independent derivations.

* ``image_radius_rows``: against ``image_map`` + ``image_radius`` on a batch large enough for
  the vectorised secular solver (another implementation of the same iteration), and against
  brute-force sampling of the torque set's image (test_acceleration_radius's ``brute_*``);
* ``capability_small``: against ``generalized_weight``, ``force_radius``, ``payload_capacity``
  on a large batch, and against their defining equations (J^T W = -static, the force radius by
  brute force over the force set's boundary, the payload on the torque bound's boundary);
* ``_nearest_boundary_3``: the generic one-row loop's floats exactly, and the vectorised
  solver's to rounding;
* the Delta's one-posture geometry, loads and elastic errors: against the batched rows and the
  flexibility method (test_delta_elastic);
* ``ObjectCache`` by identity: an unhashable owner, values gone with their owner.
"""
import gc
import inspect

import numpy as np
import pytest

from gravbal_analysis.analysis import elastic as el
from gravbal_analysis.analysis.force_capability import (capability_small, force_radius,
                                                        payload_capacity)
from gravbal_analysis.analysis.generalized_weight import generalized_weight
from gravbal_analysis.analysis.requests import make_analyzer
from gravbal_analysis.core import acceleration_radius as ar
from gravbal_analysis.core.memo import ObjectCache
from gravbal_analysis.models.delta_stiffness import DeltaStiffness

from conftest import random_postures
from test_acceleration_radius import brute_box, brute_ellipsoid
from test_delta_elastic import G_ACC, flexibility_solution, workspace_points

N_BATCH = 3 * ar.SCALAR_ROWS          # a batch the numpy paths take


def _close(a, b, rtol=1e-12):
    a, b = np.asarray(a, float), np.asarray(b, float)
    scale = max(np.abs(b).max(), 1e-300)
    assert np.allclose(a, b, rtol=rtol, atol=rtol * scale), (a, b)


def _radius_rows(M, J, static, velocity_terms, jdqd, limits, bound):
    """``ar.image_radius_rows`` of arrays: (radius (K,), singular (K,) bool)."""
    r, singular, _ = ar.image_radius_rows(
        np.asarray(M, float).tolist(), np.asarray(J, float).tolist(),
        (np.asarray(static, float) + velocity_terms).tolist(), np.asarray(jdqd, float).tolist(),
        [float(x) for x in limits], bound)
    return np.array(r, float), np.array(singular, bool)


def _terms(puma, rng, n, with_velocity):
    Q = random_postures(rng, n)
    V = rng.uniform(-2, 2, (n, 3)) if with_velocity else None
    return puma.terms(Q, V)


@pytest.mark.parametrize('bound', ['ellipsoid', 'box'])
@pytest.mark.parametrize('with_velocity', [False, True])
def test_image_radius_rows_is_the_batched_radius(puma, rng, bound, with_velocity):
    t = _terms(puma, rng, N_BATCH, with_velocity)
    static = t.g * rng.uniform(0.0, 8.0, (N_BATCH, 1))     # some rows the arm cannot hold
    A, a0, sing = ar.image_map(t.M, t.J, static, t.nle - t.g, t.jdqd, puma.limits)
    ref = ar.image_radius(A, a0, bound)
    assert (ref > 0).any() and (ref == 0).any()
    for k in range(0, N_BATCH, 2):                       # two rows at a time, as a request
        sl = slice(k, k + 2)
        r, s = _radius_rows(t.M[sl], t.J[sl], static[sl], (t.nle - t.g)[sl],
                         t.jdqd[sl], puma.limits, bound)
        _close(r, ref[sl])
        assert np.array_equal(s, sing[sl])


@pytest.mark.parametrize('bound, brute', [('ellipsoid', brute_ellipsoid), ('box', brute_box)])
def test_image_radius_rows_matches_brute_force(puma, rng, bound, brute):
    t = _terms(puma, rng, 3, True)
    r, _ = _radius_rows(t.M, t.J, t.g, t.nle - t.g, t.jdqd, puma.limits, bound)
    A, a0, _ = ar.image_map(t.M, t.J, t.g, t.nle - t.g, t.jdqd, puma.limits)
    for k in range(3):
        if r[k] > 0:
            assert r[k] == pytest.approx(brute(A[k], a0[k]), rel=1e-6)


def test_image_radius_rows_singular_row_is_flagged(puma):
    q3 = np.arctan2(-0.4331, 0.0203)            # test_acceleration_radius: the elbow singularity
    t = puma.terms([[0.2, -0.4, q3], [0.0, -0.5, 3.0]])
    for bound in ('ellipsoid', 'box'):
        r, s = _radius_rows(t.M, t.J, t.g, t.nle - t.g, t.jdqd, puma.limits, bound)
        assert s.tolist() == [True, False]
        assert r[0] == 0.0 and r[1] > 0.0


def test_nearest_boundary_3_is_the_generic_loop_exactly(rng):
    src = inspect.getsource(ar._nearest_boundary_one).replace(
        'def _nearest_boundary_one', 'def generic').replace(
        '    if len(s) == 3:\n        return _nearest_boundary_3(s, p)\n', '')
    assert 'def generic' in src and '_nearest_boundary_3' not in src
    ns = dict(vars(ar))
    exec(src, ns)                                         # the generic loop, for 3 coordinates
    S, P = [], []
    for k in range(3000):
        s = np.sort(rng.uniform(0.01, 10, 3))[::-1]
        if k % 5 == 0:
            s[1] = s[0]                                   # a repeated largest s
        p = rng.normal(size=3)
        p /= np.linalg.norm(p) * rng.uniform(1.0, 3.0)
        if k % 7 == 0:
            p[0] = 0.0                                    # the hard case
        if k % 11 == 0:
            p[rng.integers(3)] = 0.0
        if k % 13 == 0:
            p[0] = 1e-14                                  # near it
        S.append(s)
        P.append(p)
        assert ar._nearest_boundary_3(s.tolist(), p.tolist()) == ns['generic'](s.tolist(),
                                                                            p.tolist())
    vec = ar._nearest_boundary(np.array(S), np.array(P))  # the vectorised solver
    one = [ar._nearest_boundary_3(s.tolist(), p.tolist()) for s, p in zip(S, P)]
    _close(one, vec, rtol=1e-13)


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


@pytest.mark.parametrize('bound', ['ellipsoid', 'box'])
def test_capability_small_is_the_batched_capability(puma, rng, bound):
    Q = random_postures(rng, N_BATCH)
    t = puma.terms(Q)
    static = t.g * rng.uniform(-0.2, 1.2, (N_BATCH, 1))
    g = puma.desc.gravity
    W_ref, _ = generalized_weight(t.J, static)
    fr_ref = force_radius(t.J, static, puma.limits, bound)
    pc_ref = payload_capacity(t.J, static, puma.limits, g, bound)
    for k in range(0, N_BATCH, 2):
        sl = slice(k, k + 2)
        J = np.concatenate([t.J[k:k + 1]] * 2)            # a request: the same J, two torques
        for rows in ([k, k + 1], [k, k]):
            W, fr, pc = capability_small(t.J[rows], static[rows], puma.limits, g, bound)
            _close(W, W_ref[rows])
            _close(fr, fr_ref[rows])
            _close(pc, pc_ref[rows])
        W, fr, pc = capability_small(J, static[sl], puma.limits, g, bound)   # SVDs shared
        W1, _ = generalized_weight(J, static[sl])
        _close(W, W1)
        _close(fr, force_radius(J, static[sl], puma.limits, bound))


def test_capability_small_against_its_definitions(puma, rng):
    Q = random_postures(rng, 3)
    t = puma.terms(Q)
    g = np.asarray(puma.desc.gravity, float)
    W, fr, pc = capability_small(t.J, t.g, puma.limits, g)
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


def test_capability_small_declines_what_it_does_not_cover(puma):
    J = np.zeros((1, 3, 3))                               # rank 0: the batched branch
    assert capability_small(J, np.zeros((1, 3)), puma.limits, puma.desc.gravity) is None
    J = np.zeros((ar.SCALAR_ROWS + 1, 3, 3))              # a batch
    assert capability_small(J, np.zeros((len(J), 3)), puma.limits, puma.desc.gravity) is None


# -- the Delta's elastic errors at one posture --------------------------------------------------

@pytest.fixture(scope='module')
def stiffness(delta):
    return DeltaStiffness(delta)


def test_delta_one_posture_geometry_and_loads_are_the_batched_rows(stiffness, delta, rng):
    P = workspace_points(rng, 6)
    th = delta.inverse_kinematics(P)
    batch = stiffness.geometry(th, P)
    f_B, f_P = stiffness.self_weight_loads(th, P)
    cm = stiffness.constraint_measure(th, P)
    for n in range(6):
        one = stiffness.geometry(th[n:n + 1], P[n:n + 1])
        assert one.keys() == batch.keys()
        for key in batch:
            _close(one[key][0], batch[key][n], rtol=1e-15)
        b, p = stiffness.self_weight_loads(th[n:n + 1], P[n:n + 1])
        _close(b[0], f_B[n], rtol=1e-15)
        _close(p[0], f_P[n], rtol=1e-15)
        _close(stiffness.constraint_measure(th[n:n + 1], P[n:n + 1]), cm[n:n + 1], rtol=1e-13)
    b1, _ = stiffness.self_weight_loads(th[:1], P[:1])
    b1[...] = 0.0                                       # the kept constants are not shared
    _close(stiffness.self_weight_loads(th[:1], P[:1])[0][0], f_B[0], rtol=1e-15)


def test_delta_one_posture_elastic_is_the_batch_and_the_flexibility_method(stiffness, delta,
                                                                          rng):
    d = stiffness.data.rod_spacing
    g = np.array([0, 0, -G_ACC])
    P = workspace_points(rng, 5)
    th = delta.inverse_kinematics(P)
    dg, d1 = el.elastic_parts(stiffness, th, P, payload=70.0)
    for n in range(5):
        og, o1 = el.elastic_parts(stiffness, th[n:n + 1], P[n:n + 1], payload=70.0)
        _close(og[0], dg[n])
        _close(o1[0], d1[n])
        W = np.concatenate([79.0 * g, np.zeros(3)])
        ref = flexibility_solution(th[n], P[n], W, d, 0.534, 1.5826e-6, arm_load=2.3 * g / LA,
                                   tip_loads=3.1 * g, rod_weight=5.2 / 2 * g)
        assert np.allclose(og[0], ref, rtol=1e-8, atol=1e-10 * np.abs(ref).max())
        unit = flexibility_solution(th[n], P[n], np.eye(6)[2], d, 0.534, 1.5826e-6)
        assert np.allclose(o1[0], unit, rtol=1e-8, atol=1e-10 * np.abs(unit).max())


LA = 0.75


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

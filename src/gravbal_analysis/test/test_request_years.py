"""A single /evaluate_posture request with service_years (Cheng 2011 ch. IV, eq. 50) evaluates the
perturbed model's r_e in the request's own ``balanced_radii`` batch (``Analyzer._evaluate``),
with the ageing state and error states kept per request scalars (``deterioration.ageing_state``,
``deterioration.request_errors``). Every field of the report must be the one the separate
evaluation gives: ``evaluate``, then ``deterioration_rate`` (its own batch for r_e) and the
perturbed model's ``residual_torque`` (the path ``report`` takes when the stacked batch does
not apply, used here as the reference), over random PUMA postures, service years, velocities,
payloads, both torque bounds, the three mechanisms, both designs, signs 'positive' and 'worst'
and both methods; refused requests (too many years, near-singular postures) raise the same
RequestError messages.
"""
import dataclasses

import numpy as np
import pytest

from gravbal_analysis.analysis import deterioration as de
from gravbal_analysis.analysis.limits import NEAR_SINGULAR, hadamard_ratio
from gravbal_analysis.analysis.requests import make_analyzer
from gravbal_analysis.core.errors import RequestError
from gravbal_analysis.mechanisms import registry

from conftest import random_postures

OPTIONS = [('physical', 'positive', 'exact'), ('thesis', 'positive', 'exact'),
           ('physical', 'worst', 'exact'), ('physical', 'positive', 'first_order'),
           ('physical', 'worst', 'first_order')]
MECHANISMS = registry.sized() + ('none',)
RTOL = 1e-12


@pytest.fixture(scope='module')
def analyzers():
    return {o: make_analyzer('puma560', o[0], error_signs=o[1], deterioration_method=o[2])
            for o in OPTIONS}


def reference(an, *args):
    """``an.report(*args)`` the separate way: r_e from ``deterioration_rate``'s own batch."""
    stacked = an._stacked_error_model
    an._stacked_error_model = lambda *a: None
    try:
        return an.report(*args)
    finally:
        an._stacked_error_model = stacked


def outcome(f, *args):
    try:
        return f(*args)
    except RequestError as exc:
        return exc


def assert_same_report(new, old, what):
    if isinstance(old, RequestError):
        assert isinstance(new, RequestError) and str(new) == str(old), what
        return
    assert not isinstance(new, RequestError), (what, new)
    a, b = dataclasses.asdict(new), dataclasses.asdict(old)
    assert a.keys() == b.keys()
    for k, x in b.items():
        y = a[k]
        if isinstance(x, (str, bool)) or x is None:
            assert y == x, (what, k)
            continue
        x, y = np.asarray(x, float), np.asarray(y, float)
        assert x.shape == y.shape, (what, k)
        scale = max(float(np.abs(x).max(initial=0.0)), 1e-300)
        assert np.all(np.abs(y - x) <= RTOL * scale), (what, k, y, x)


def near_singular_postures(an, n):
    """Postures whose Jacobian's Hadamard ratio is below NEAR_SINGULAR (refused with years)."""
    q3 = np.linspace(-np.pi, np.pi, 4001)
    Q = np.column_stack([np.zeros_like(q3), np.full_like(q3, -0.5), q3])
    h = hadamard_ratio(an.robot.model.terms(Q).J)
    Q = Q[h < NEAR_SINGULAR]
    assert len(Q) >= n
    return Q[np.linspace(0, len(Q) - 1, n).astype(int)]


def requests(an, rng, n):
    """(mechanism, position, velocity, years, bound, payload) of n random requests per
    mechanism, and refused ones: near-singular postures, too many years."""
    out = []
    for mech in MECHANISMS:
        Q = random_postures(rng, n)
        for k, q in enumerate(Q):
            v = rng.uniform(-2.0, 2.0, 3).tolist() if k % 3 == 1 else []
            years = float(rng.uniform(0.05, 12.0)) if k % 5 else float(rng.integers(1, 13))
            bound = 'box' if k % 4 == 3 else ''
            payload = 1.5 if k % 7 == 2 else 0.0
            out.append((mech, q.tolist(), v, years, bound, payload))
        for q in near_singular_postures(an, 3):
            out.append((mech, q.tolist(), [], 6.0, '', 0.0))
        out.append((mech, Q[0].tolist(), [], 1e6, '', 0.0))       # wears beyond the model
    return out


@pytest.mark.parametrize('option', OPTIONS)
def test_years_report_equals_separate_evaluation(analyzers, option, rng):
    an = analyzers[option]
    n = 24 if option == OPTIONS[0] else 6
    refused = 0
    for req in requests(an, rng, n):
        old = outcome(reference, an, *req)
        new = outcome(an.report, *req)
        refused += isinstance(old, RequestError)
        assert_same_report(new, old, (option, req))
        assert_same_report(outcome(an.report, *req), old, (option, req, 'again'))  # kept values
    assert refused >= 4 * len(MECHANISMS)


def test_years_report_takes_the_stacked_batch(analyzers):
    """The default options take the stacked batch (the path under test above), the others the
    separate evaluation; the stacked r_e and residual are the perturbed model's own."""
    for (design, signs, method), an in analyzers.items():
        for mech in MECHANISMS:
            got = an._stacked_error_model(mech, 5.0, 0.0)
            assert (got is not None) == (signs == 'positive' and method == 'exact'), mech
    an = analyzers[OPTIONS[0]]
    q = np.array([[0.3, -0.7, 2.1]])
    for mech in MECHANISMS:
        rep = an.report(mech, q[0].tolist(), [], 4.0, '', 0.0)
        bal = an.balanced(mech)
        st = de.ageing_state(an.desc, 4.0, an.wear_ratios(mech))
        dr, r_i, r_e, used = de.deterioration_rate(bal, q, st)
        E = de.error_state(an.desc, st, used[0])
        res = de.perturbed_balanced(bal, E).residual_torque(q)[0]
        # the same equations on the same rows, in another batch: equal to rounding (DR, a
        # ratio of a difference of radii, to RTOL absolute)
        assert rep.acceleration_radius == pytest.approx(r_e[0], rel=RTOL)
        assert rep.deterioration_rate == pytest.approx(dr[0], rel=RTOL, abs=RTOL)
        assert rep.acceleration_radius_as_built == pytest.approx(r_i[0], rel=RTOL)
        np.testing.assert_allclose(rep.residual_torque, res, rtol=0,
                                   atol=RTOL * np.abs(res).max())
        assert rep.angular_error_deg == st.angular_error_deg
        assert rep.length_error == list(st.length_error)


def test_ageing_state_kept_per_request_scalars(analyzers):
    """The kept ageing state is the one computed afresh, and an int year is not a float's."""
    desc = analyzers[OPTIONS[0]].desc
    for years, ratios in ((5.0, [1.0, 1.0]), (5, [1.0, 1.0]), (7.25, [4.8, 4.05]),
                          (np.float64(3.0), [2.0, 1.5])):
        a = de.ageing_state(desc, years, ratios)
        b = de._ageing_state(desc, years, tuple(ratios))
        assert a == b and de.ageing_state(desc, years, ratios) == b


def test_one_posture_paths_are_the_batch_rows(analyzers, rng):
    """A posture alone gets the floats of its row in a batch (terms, joint_rotations,
    end_position, the kept SpringTorque of a BalancedArm): one row pass serves both."""
    Q = random_postures(rng, 7)
    for an in (analyzers[OPTIONS[0]], analyzers[OPTIONS[1]]):
        for mech in MECHANISMS:
            bal = an.balanced(mech)
            arm = bal.arm
            t, R, P, S = (bal.terms(Q), arm.joint_rotations(Q), arm.end_position(Q),
                          bal.element_torque(Q))
            for k in range(len(Q)):
                q = Q[k:k + 1]
                t1 = bal.terms(q)
                for f in ('M', 'nle', 'g', 'J', 'jdqd'):
                    assert np.array_equal(getattr(t1, f), getattr(t, f)[k:k + 1]), (mech, f)
                    assert getattr(t1, f).flags.c_contiguous, (mech, f)
                assert np.array_equal(arm.joint_rotations(q), R[k:k + 1])
                assert np.array_equal(arm.end_position(q), P[k:k + 1])
                assert np.array_equal(bal.element_torque(q), S[k:k + 1])
            if bal.design.springs:
                from gravbal_analysis.mechanisms.parallelogram import spring_torque
                assert np.array_equal(S, spring_torque(arm, bal.design.springs, Q))
            e = arm.end_position(Q[:1])
            arm.end_position(Q[1:2])
            assert np.array_equal(e, P[:1])          # a copy, not the model data's own


def test_deterioration_rate_against_fresh_models(analyzers, rng):
    """deterioration_rate with its kept perturbed models (``request_errors``) against eq. 50
    evaluated from scratch: every sign combination's perturbed arm rebuilt
    (error_model.perturbed_arm), its radius alone, the largest DR per posture."""
    from gravbal_analysis.analysis import error_model as em
    from gravbal_analysis.analysis.radius import balanced_radius
    from gravbal_analysis.mechanisms.balancer import BalancedArm
    Q = random_postures(rng, 5)
    an = analyzers[OPTIONS[0]]
    for mech in MECHANISMS:
        bal = an.balanced(mech)
        for years in (3.0, 9.5):
            st = de.ageing_state(an.desc, years, an.wear_ratios(mech))
            for signs, method in (('positive', 'exact'), ('worst', 'exact'),
                                  ('worst', 'first_order')):
                dr, r_i, r_e, used = de.deterioration_rate(bal, Q, st, signs=signs,
                                                           method=method)
                ri = balanced_radius(bal, Q).radius
                best = np.full(len(Q), -np.inf)
                best_re = np.zeros(len(Q))
                for s in de.sign_vectors(an.desc, signs):
                    E = de.error_state(an.desc, st, s)
                    p = BalancedArm(em.perturbed_arm(bal.base, E), bal.design)
                    J = em.first_order_jacobian(an.desc, Q, E) if method == 'first_order' else None
                    re = balanced_radius(p, Q, J=J).radius
                    d = (ri - re) / ri
                    worse = d > best
                    best, best_re = np.where(worse, d, best), np.where(worse, re, best_re)
                assert np.array_equal(r_i, ri) and np.array_equal(r_e, best_re), (mech, signs)
                assert np.array_equal(dr, best), (mech, years, signs, method)

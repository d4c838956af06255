"""A single request's kernels (``balanced_radii``'s one-posture path: ``image_radius_rows``;
``Analyzer.capabilities``'s: ``capability_small``) against the batched general functions they
stand in for, which are the independent reference here: ``image_map`` + ``image_radius``
(Cheng 2011 eqs. 23, 26-30), ``generalized_weight`` (Mahjoub sec. 3.3), ``force_radius`` and
``payload_capacity`` (Mahjoub ch. 4), evaluated on the same dynamic terms.

Many random PUMA 560 and Delta postures, with both designs (the thesis designs' idealised
standing torque), both torque bounds, with and without velocity, with payloads up to where the
actuators cannot hold the robot (radius 0), and near the PUMA's elbow singularity. Every
number must agree to 1e-12 relative, or to 1e-12 of the quantity's typical value over the
postures (values near 0); the generalized weight to 1e-12 of its norm.
"""
import numpy as np
import pytest

from gravbal_analysis.analysis.force_capability import force_radius, payload_capacity
from gravbal_analysis.analysis.generalized_weight import generalized_weight
from gravbal_analysis.analysis.radius import idealised_static
from gravbal_analysis.analysis.requests import make_analyzer
from gravbal_analysis.core.acceleration_radius import image_map, image_radius
from gravbal_analysis.core.errors import RequestError

from conftest import random_postures
from test_delta_elastic import workspace_points

RTOL = 1e-12
ELBOW = float(np.arctan2(-0.4331, 0.0203))     # the PUMA's elbow singularity (q3)


@pytest.fixture(scope='module')
def analyzers():
    return {(robot, design): make_analyzer(robot, design) for robot in ('puma560', 'delta')
            for design in ('physical', 'thesis')}


def _reference_radius(bal, q, V, bound):
    t = bal.terms(q, V)
    static = idealised_static(bal, t) if bal.design.idealised else t.g
    A, a0, singular = image_map(t.M, t.J, static, t.nle - t.g, t.jdqd, bal.limits)
    return image_radius(A, a0, bound)[0], bool(singular[0])


def _postures(robot, rng, n):
    """(q (1, 3), V (1, 3) or None, payload kg) cases."""
    if robot == 'puma560':
        Q = random_postures(rng, n)
        Q[: n // 4, 2] = ELBOW + rng.choice([-1, 1], n // 4) * 10.0 ** rng.uniform(-9, -2, n // 4)
    else:
        an = make_analyzer('delta')
        Q = an.robot.model.inverse_kinematics(workspace_points(rng, n))
    out = []
    for k, q in enumerate(Q):
        V = None if k % 3 == 0 else rng.uniform(-1, 1, (1, 3)) * 10.0 ** rng.uniform(-1, 1.3)
        payload = 0.0 if k % 2 else float(rng.choice([0.5, 5.0, 50.0, 500.0]))
        out.append((q[None], V, payload))
    return out


def _assert_close(pairs, what):
    """Each value to RTOL relative, or to RTOL of the quantity's typical (median nonzero)
    magnitude over the postures: a value near 0 is a difference of numbers of that size."""
    got = np.array([a for a, _ in pairs], float)
    ref = np.array([b for _, b in pairs], float)
    scale = np.median(np.abs(ref[ref != 0.0])) if np.any(ref != 0.0) else 1.0
    bad = ~np.isclose(got, ref, rtol=RTOL, atol=RTOL * scale)
    assert not bad.any(), (what, got[bad], ref[bad])


def _assert_close_rows(pairs, what):
    """Vectors to RTOL of their norm."""
    for a, b in pairs:
        assert np.allclose(a, b, rtol=0.0, atol=RTOL * np.linalg.norm(b)), (what, a, b)


@pytest.mark.parametrize('robot, design', [('puma560', 'physical'), ('puma560', 'thesis'),
                                           ('delta', 'physical')])     # the Delta: one design
@pytest.mark.parametrize('bound', ['ellipsoid', 'box'])
def test_request_kernels_are_the_batched_functions(analyzers, rng, robot, design, bound):
    an = analyzers[(robot, design)]
    mechanisms = [m for m in an.robot.mechanisms if m != 'none']
    radii, flags, W, fr, pc = ([] for _ in range(5))
    n_zero = n_singular = 0
    for k, (q, V, payload) in enumerate(_postures(robot, rng, 150)):
        mech = mechanisms[k % len(mechanisms)]
        ro, ri, _, res, unbal = an.evaluate(mech, q, V, bound, payload)
        for r, bal in ((ro, an.balanced('none', payload=payload)),
                       (ri, an.balanced(mech, payload=payload))):
            ref, singular = _reference_radius(bal, q, V, bound)
            radii.append((r[0], ref))
            n_zero += ref == 0.0
        flags.append((bool(res.singular[0]), singular))
        # the ellipsoid's force sets were decomposed with the radii (capability_rows's svd)
        assert (res.force_svd is not None) == (bound == 'ellipsoid')
        n_singular += singular
        J, limits, g = res.terms.J, an.robot.torque_limits, an.robot.gravity_vector
        ref = [(generalized_weight(J, x.residual)[0][0], force_radius(J, x.residual, limits,
                                                                      bound)[0],
                payload_capacity(J, x.residual, limits, g, bound)[0]) for x in (res, unbal)]
        if not all(np.isfinite(x[1]) and np.isfinite(x[2]) for x in ref):
            with pytest.raises(RequestError):
                an.capabilities([res, unbal], bound, q)
            continue
        for cap, (w, f, p) in zip(an.capabilities([res, unbal], bound, q), ref):
            W.append((cap.generalized_weight[0], w))
            fr.append((cap.force_radius[0], f))
            pc.append((cap.payload_capacity[0], p))
    assert all(a == b for a, b in flags)
    assert n_zero > 0                      # some postures the actuators cannot hold
    assert robot != 'puma560' or n_singular > 0
    _assert_close(radii, 'acceleration radius')
    _assert_close_rows(W, 'generalized weight')
    _assert_close(fr, 'force radius')
    _assert_close(pc, 'payload capacity')

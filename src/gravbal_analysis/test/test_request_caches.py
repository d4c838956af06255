"""The single-request path's caches and shortcuts (issue 8) are never stale and change nothing.

What they keep depends only on the robot or the design; every test below changes one input the
cached value depends on (posture, velocity, payload, years, design, error state) and checks that
the answer changes with it, and that asking again for an earlier input gives that input's own
answer, the one a freshly built robot gives. The numbers themselves are held to the papers and
closed forms by the other tests (test_analysis, test_delta*, test_ageing_wear, ...).
"""
import math

import numpy as np
import pytest

from gravbal_analysis.analysis import error_model
from gravbal_analysis.analysis.deterioration import perturbed_balanced
from gravbal_analysis.analysis.radius import balanced_radius
from gravbal_analysis.analysis.requests import evaluate_posture, make_analyzer
from gravbal_analysis.models.delta import DeltaModel
from gravbal_analysis.models.description import load_description

FIELDS = ('acceleration_radius', 'acceleration_radius_unbalanced', 'deterioration_rate',
          'gravity_torque', 'residual_torque', 'force_radius', 'payload_capacity',
          'generalized_weight', 'end_point_position', 'elastic_displacement')


def _answer(analyzers, *args, **kw):
    r = evaluate_posture(analyzers, *args, **kw)
    return {k: np.asarray(getattr(r, k), float) for k in FIELDS}


def _same(a, b):
    return all(np.array_equal(a[k], b[k]) for k in FIELDS)


@pytest.fixture(scope='module')
def served():
    return {'puma560': make_analyzer('puma560'), 'delta': make_analyzer('delta')}


def _fresh(robot, design='physical'):
    return {robot: make_analyzer(robot, design)}


@pytest.mark.parametrize('robot, mechanism, q1, q2', [
    ('delta', 'pantograph', [0.7, 0.7, 0.7], [0.5, 0.9, 0.6]),
    ('puma560', 'counterweight', [0.0, -0.5, 3.0], [0.3, -0.6, 2.6]),
])
def test_posture_velocity_and_payload_change_the_answer(served, robot, mechanism, q1, q2):
    first = _answer(served, robot, mechanism, q1)
    other = _answer(served, robot, mechanism, q2)
    moving = _answer(served, robot, mechanism, q1, [0.4, -0.3, 0.2])
    loaded = _answer(served, robot, mechanism, q1, payload=5.0)
    again = _answer(served, robot, mechanism, q1)
    for changed in (other, moving, loaded):
        assert not np.allclose(changed['acceleration_radius'], first['acceleration_radius'],
                               rtol=1e-6)
    assert not np.allclose(other['gravity_torque'], first['gravity_torque'])
    assert not np.allclose(loaded['gravity_torque'], first['gravity_torque'])
    assert _same(again, first)
    # each answer is the one a robot that has seen nothing before gives
    assert _same(other, _answer(_fresh(robot), robot, mechanism, q2))
    assert _same(moving, _answer(_fresh(robot), robot, mechanism, q1, [0.4, -0.3, 0.2]))
    assert _same(loaded, _answer(_fresh(robot), robot, mechanism, q1, payload=5.0))


def test_delta_terms_memo_returns_fresh_arrays():
    """The Delta model remembers its last posture's terms: callers get copies they may change,
    and another posture or velocity gets its own terms."""
    desc = load_description('delta')
    m, fresh = DeltaModel(desc), DeltaModel(desc)
    a, b = np.array([[0.7, 0.7, 0.7]]), np.array([[0.5, 0.9, 0.6]])
    t = m.terms(a)
    t.M[:] = 0.0
    t.g[:] = 0.0
    t2 = m.terms(a)
    assert np.array_equal(t2.M, fresh.terms(a).M) and np.array_equal(t2.g, fresh.terms(a).g)
    assert not np.allclose(m.terms(b).M, t2.M)
    assert np.array_equal(m.terms(b).M, fresh.terms(b).M)
    v = np.array([[0.5, -0.2, 0.1]])
    assert not np.allclose(m.terms(b, v).nle, m.terms(b).nle)
    assert np.array_equal(m.terms(b, v).jdqd, fresh.terms(b, v).jdqd)
    P = m.forward_kinematics(a)
    P[:] = 0.0
    assert np.array_equal(m.forward_kinematics(a), fresh.forward_kinematics(a))
    assert np.array_equal(m.end_position(b), fresh.end_position(b))
    # a batch holding the remembered posture is evaluated, not taken from the memo
    both = m.terms(np.vstack([a, b]))
    assert np.array_equal(both.M[0], fresh.terms(a).M[0])


def test_service_years_and_design_change_the_answer(served):
    q = [0.0, -0.5, 3.0]
    y3 = _answer(served, 'puma560', 'counterweight', q, service_years=3.0)
    y5 = _answer(served, 'puma560', 'counterweight', q, service_years=5.0)
    par = _answer(served, 'puma560', 'parallelogram', q, service_years=5.0)
    thesis = _answer(_fresh('puma560', 'thesis'), 'puma560', 'counterweight', q,
                     service_years=5.0)
    assert y3['deterioration_rate'] != y5['deterioration_rate']
    assert not np.allclose(y3['residual_torque'], y5['residual_torque'], rtol=0, atol=1e-12)
    assert par['deterioration_rate'] != y5['deterioration_rate']
    assert thesis['deterioration_rate'] != y5['deterioration_rate']
    assert _same(_answer(served, 'puma560', 'counterweight', q, service_years=3.0), y3)
    assert _same(y5, _answer(_fresh('puma560'), 'puma560', 'counterweight', q,
                             service_years=5.0))


def test_perturbed_models_follow_the_error_state(analyzer, puma):
    """perturbed_balanced and the Craig offsets are per (robot, error state): another state is
    another model, and the model of a state is the one error_model builds from scratch."""
    bal = analyzer.balanced('counterweight')
    E1 = np.zeros_like(error_model.nominal_rows(puma.desc))
    E2 = E1.copy()
    E1[1, 2], E2[1, 2] = 1e-3, 2e-3           # the a2 row's length error
    q = np.array([[0.2, -0.4, 2.5]])
    p1, p2 = perturbed_balanced(bal, E1), perturbed_balanced(bal, E2)
    assert perturbed_balanced(bal, E1.copy()) is p1
    assert p1 is not p2
    r1, r2 = (balanced_radius(p, q).radius[0] for p in (p1, p2))
    assert r1 != r2
    scratch = error_model.perturbed_arm(bal.base, E2).with_masses(bal.design.counterweights)
    assert np.array_equal(p2.arm.gravity(q), scratch.gravity(q))
    assert np.array_equal(p2.arm.end_position(q), scratch.end_position(q))
    # the error state moves the end point by the a2 error along the forearm's direction
    d = p2.arm.end_position(q)[0] - p1.arm.end_position(q)[0]
    assert math.isclose(np.linalg.norm(d), 1e-3, rel_tol=1e-9)

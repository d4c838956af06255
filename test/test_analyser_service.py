"""The analyser in its own process, called through /evaluate_posture and /design_balancer."""
import math

import pytest

from gravbal_msgs.srv import DesignBalancer, EvaluatePosture

#: the elbow singularity: forearm (-0.0203, -0.4331 in frame 3) in line with the upper arm
ELBOW = math.atan2(-0.4331, 0.0203)


@pytest.fixture(scope='module')
def analyser(processes, caller):
    physical = processes('gravbal_analysis', 'analyser')
    thesis = processes('gravbal_analysis', 'analyser', params={'design': 'thesis'}, ns='/thesis')
    assert caller.wait(EvaluatePosture, '/evaluate_posture'), 'analyser did not come up'
    assert caller.wait(DesignBalancer, '/thesis/design_balancer')
    return physical, thesis


def _params(reply):
    assert reply.success, reply.message
    return dict(zip(reply.parameter_names, reply.parameter_values))


def test_design_balancer_thesis_numbers(analyser, caller):
    cw = _params(caller.call(DesignBalancer, '/design_balancer', robot='puma560',
                             mechanism='counterweight'))
    assert cw['thesis.counterweight_mass_2'] == pytest.approx(18.45, abs=0.01)
    assert cw['thesis.eq3_counterweight_mass_2'] == pytest.approx(18.45, abs=0.01)
    assert cw['thesis.counterweight_mass_1'] == pytest.approx(70.62, abs=1e-9)
    pg = _params(caller.call(DesignBalancer, '/design_balancer', robot='puma560',
                             mechanism='parallelogram'))
    assert pg['thesis.spring_stiffness_1'] == pytest.approx(1074.34, abs=0.01)
    assert pg['thesis.spring_stiffness_2'] == pytest.approx(220.42, abs=0.01)
    assert pg['thesis.eq9_10_spring_stiffness_1'] == pytest.approx(1074.34, abs=0.01)
    assert pg['thesis.eq9_10_spring_stiffness_2'] == pytest.approx(220.42, abs=0.01)
    # physical forearm counterweight by hand: |4.8 (0, -0.070) + 1.25 (-0.0203, -0.4141)| / 0.05
    assert cw['physical.counterweight_mass_2'] == pytest.approx(
        math.hypot(1.25 * 0.0203, 4.8 * 0.070 + 1.25 * 0.4141) / 0.05, rel=1e-9)


def test_evaluate_posture_readme_example(analyser, caller):
    replies = {m: caller.call(EvaluatePosture, '/evaluate_posture', robot='puma560', mechanism=m,
                              position=[0.0, -0.5, 3.0])
               for m in ('none', 'counterweight', 'parallelogram')}
    for m, r in replies.items():
        assert r.success, r.message
        assert r.design == 'physical'
        # g(q) by hand (closed form, see src/gravbal_analysis/test/test_gravity.py)
        assert list(r.gravity_torque) == pytest.approx([0.0, -38.37864, -5.21107], abs=1e-4)
        assert r.acceleration_radius_unbalanced == replies['none'].acceleration_radius
        assert r.maneuverability_ratio == pytest.approx(
            (r.acceleration_radius - r.acceleration_radius_unbalanced)
            / r.acceleration_radius_unbalanced, rel=1e-12)
    for m in ('counterweight', 'parallelogram'):
        assert max(abs(x) for x in replies[m].residual_torque) < 1e-9   # physical design balances
        assert list(replies[m].compensation_torque) == pytest.approx(
            list(replies[m].gravity_torque))
    mr = {m: replies[m].maneuverability_ratio for m in ('counterweight', 'parallelogram')}
    assert mr['counterweight'] < 0 < mr['parallelogram']


def test_thesis_design_is_selected_by_parameter(analyser, caller):
    r = caller.call(EvaluatePosture, '/thesis/evaluate_posture', robot='puma560',
                    mechanism='parallelogram', position=[0.0, -0.5, 3.0])
    assert r.success and r.design == 'thesis'
    # the printed springs were sized with c_1 = 0.2275 m: on the modelled arm they over-balance
    assert abs(r.residual_torque[1]) > 1.0


@pytest.mark.parametrize('fields, match', [
    (dict(robot='kuka'), 'unknown robot'),
    (dict(mechanism='magnets'), 'unknown mechanism'),
    (dict(position=[0.0, 1.0]), 'needs 3 values'),
    (dict(position=[0.0, math.nan, 1.0]), 'finite'),
    (dict(position=[0.0, math.inf, 1.0]), 'finite'),
    (dict(velocity=[0.1, 0.2]), 'velocity'),
    (dict(torque_bound='sphere'), 'torque_bound'),
    (dict(service_years=-3.0), 'service_years'),
    (dict(service_years=1e300), 'service_years: 1e+300 is outside the allowed range [0, 100]'),
    (dict(service_years=1e4), '[0, 100]'),
    (dict(position=[0.0, -0.4, ELBOW], service_years=12.0), 'a singular posture'),
    (dict(position=[0.0, -0.4, ELBOW + 1e-7], service_years=12.0), 'near a singular posture'),
    # answered by the core with DR = -4.1; the node's reply check refuses it
    (dict(mechanism='none', position=[0.0, -0.4, ELBOW + 0.005], service_years=50.0),
     'deterioration_rate'),
])
def test_bad_requests_fail_cleanly_and_the_node_keeps_serving(analyser, caller, fields, match):
    req = dict(robot='puma560', mechanism='counterweight', position=[0.0, -0.5, 3.0])
    req.update(fields)
    r = caller.call(EvaluatePosture, '/evaluate_posture', **req)
    assert not r.success and match in r.message, r.message
    assert r.acceleration_radius == 0.0 and not list(r.residual_torque)   # nothing refused sent
    ok = caller.call(EvaluatePosture, '/evaluate_posture', robot='puma560', mechanism='none',
                     position=[0.0, -0.5, 3.0])
    assert ok.success
    assert all(p.poll() is None for p in analyser)


def test_design_balancer_bad_request(analyser, caller):
    r = caller.call(DesignBalancer, '/design_balancer', robot='puma560', mechanism='magnets')
    assert not r.success and 'unknown mechanism' in r.message


def test_velocity_and_box_bound(analyser, caller):
    still = caller.call(EvaluatePosture, '/evaluate_posture', robot='puma560', mechanism='none',
                        position=[0.0, -0.5, 3.0], torque_bound='box')
    moving = caller.call(EvaluatePosture, '/evaluate_posture', robot='puma560', mechanism='none',
                         position=[0.0, -0.5, 3.0], velocity=[1.0, 1.0, 1.0], torque_bound='box')
    ell = caller.call(EvaluatePosture, '/evaluate_posture', robot='puma560', mechanism='none',
                      position=[0.0, -0.5, 3.0])
    assert still.success and moving.success
    assert still.acceleration_radius > ell.acceleration_radius    # the cube holds the ball
    assert moving.acceleration_radius != still.acceleration_radius


def test_sigterm_stops_the_analyser(analyser):
    from waiting import stop
    # last test of the module: stop both and check they exit cleanly
    for p in analyser:
        assert stop(p) == 0

"""The Delta through the one analyser and robot interface (report, design_parameters)."""
import math

import numpy as np
import pytest

from gravbal_analysis.analysis.requests import design_parameters, evaluate_posture, make_analyzer
from gravbal_analysis.core.errors import RequestError
from gravbal_analysis.robots.delta import DeltaRobot
from gravbal_analysis.robots.serial import SerialRobot

POSTURE = [0.6, 0.7, 0.8]


@pytest.fixture(scope='module')
def analyzers():
    return {'delta': make_analyzer('delta'), 'puma560': make_analyzer('puma560')}


@pytest.fixture(scope='module')
def an(analyzers):
    return analyzers['delta']


def test_the_loader_picks_the_robot_of_the_description_kind(analyzers):
    assert isinstance(analyzers['delta'].robot, DeltaRobot)
    assert isinstance(analyzers['puma560'].robot, SerialRobot)
    assert analyzers['delta'].name == 'delta'


def test_design_parameters(analyzers):
    p = {n: (v, u) for n, v, u in design_parameters(analyzers, 'delta', 'pantograph')}
    assert p['physical.platform_force'][0] == pytest.approx(931.0, rel=0.01)
    assert p['physical.platform_force'][1] == 'N'
    assert p['thesis.platform_force'] == (931.0, 'N')
    assert p['physical.workspace_radius'] == (0.7, 'm')
    assert (p['physical.workspace_z_min'][0], p['physical.workspace_z_max'][0]) == (-1.3, -0.7)
    assert p['physical.max_torque_reduction'][0] >= 0.92
    assert design_parameters(analyzers, 'delta', 'none') == []
    with pytest.raises(RequestError, match='unknown mechanism'):
        design_parameters(analyzers, 'delta', 'counterweight')


def test_report_torques(an, analyzers):
    r = evaluate_posture(analyzers, 'delta', 'pantograph', POSTURE)
    theta = np.array([POSTURE])
    model = an.robot.model
    J = model.jacobian(theta)
    F = an.robot.study.force
    assert r.gravity_torque == pytest.approx(model.static_torque(theta)[0].tolist())
    assert r.compensation_torque == pytest.approx((J[0, 2] * F).tolist())
    assert np.allclose(np.add(r.residual_torque, r.compensation_torque), r.gravity_torque)
    assert max(map(abs, r.residual_torque)) < 0.2 * max(map(abs, r.gravity_torque))
    ro = r.acceleration_radius_unbalanced
    assert r.maneuverability_ratio == pytest.approx((r.acceleration_radius - ro) / ro)
    assert r.acceleration_radius > r.acceleration_radius_unbalanced > 0
    assert not r.singular and r.message.startswith('ok: end point at')
    assert r.end_point_position == pytest.approx(model.forward_kinematics(theta)[0].tolist())
    assert r.force == [0.0, 0.0, F] and f'platform force {F:.1f} N' in r.message
    none = evaluate_posture(analyzers, 'delta', 'none', POSTURE)
    assert none.residual_torque == none.gravity_torque and none.maneuverability_ratio == 0.0


def _brute_force_radius(M, J, tau_static, limits, n=20000):
    """Smallest, over many directions d, of the largest alpha with ||L^-1 (M J^-1 alpha d +
    tau_static)|| <= 1 (a quadratic in alpha per direction): the ball the ellipsoid holds."""
    k = np.arange(n) + 0.5
    phi = np.arccos(1 - 2 * k / n)
    th = np.pi * (1 + 5 ** 0.5) * k
    d = np.stack([np.cos(th) * np.sin(phi), np.sin(th) * np.sin(phi), np.cos(phi)], axis=1)
    w = (M @ np.linalg.solve(J, d.T)).T / limits          # per-unit-alpha normalised torque
    h = tau_static / limits
    a, b, c = np.sum(w * w, 1), 2 * w @ h, h @ h - 1
    return np.min((-b + np.sqrt(b * b - 4 * a * c)) / (2 * a))


@pytest.mark.parametrize('mechanism', ['none', 'pantograph'])
def test_radius_against_brute_force(an, mechanism):
    for q in ([0.6, 0.7, 0.8], [0.2, 0.9, 0.4], [1.0, 0.3, 0.5]):
        r = an.report(mechanism, q)
        theta = np.array([q])
        J = an.robot.model.jacobian(theta)[0]
        M = an.robot.model.mass_matrix(theta)[0]
        ref = _brute_force_radius(M, J, np.array(r.residual_torque), an.robot.model.limits)
        assert r.acceleration_radius == pytest.approx(ref, rel=2e-3)
        assert r.acceleration_radius <= ref * (1 + 1e-9)


def test_velocity_and_box_bound(an):
    still = an.report('pantograph', POSTURE)
    moving = an.report('pantograph', POSTURE, velocity=[0.5, -0.5, 0.2])
    box = an.report('pantograph', POSTURE, torque_bound='box')
    assert moving.acceleration_radius != still.acceleration_radius
    assert box.acceleration_radius > still.acceleration_radius     # the cube holds the ball


def test_thesis_design_uses_the_printed_force():
    th = make_analyzer('delta', 'thesis')
    r = th.report('pantograph', POSTURE)
    J = th.robot.model.jacobian(np.array([POSTURE]))[0]
    assert r.design == 'thesis'
    assert r.compensation_torque == pytest.approx((J[2] * 931.0).tolist())


@pytest.mark.parametrize('kwargs, match', [
    (dict(mechanism='counterweight'), 'unknown mechanism'),
    (dict(position=[0.1, 0.2]), 'needs 3 values'),
    (dict(position=[0.1, math.nan, 0.2]), 'finite'),
    (dict(position=[math.pi, 0.0, 0.0]), 'cannot be assembled'),
    (dict(position=[math.acos(-0.2)] * 3), 'parallel singularity'),
    (dict(position=[math.atan2(math.sqrt(1.7 ** 2 - 0.15 ** 2), -0.15)] * 3), 'serial singularity'),
    (dict(velocity=[1.0]), 'velocity'),
    (dict(velocity=[1.0, math.inf, 0.0]), 'finite'),
    (dict(torque_bound='sphere'), 'torque_bound'),
    (dict(service_years=-1.0), 'service_years'),
    (dict(service_years=2.0), 'service_years > 0'),
])
def test_bad_requests(analyzers, kwargs, match):
    args = dict(robot='delta', mechanism='pantograph', position=POSTURE)
    args.update(kwargs)
    with pytest.raises(RequestError, match=match):
        evaluate_posture(analyzers, **args)


def test_unknown_design():
    with pytest.raises(RequestError, match='unknown design'):
        make_analyzer('delta', 'magic')

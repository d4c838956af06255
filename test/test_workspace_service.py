"""/evaluate_workspace and /project_service_life from another process."""
import math

import pytest

from gravbal_msgs.srv import EvaluatePosture, EvaluateWorkspace, ProjectServiceLife


@pytest.fixture(scope='module')
def analysers(processes, caller, tmp_path_factory):
    out = tmp_path_factory.mktemp('analyser_output')
    processes('gravbal_analysis', 'analyser', params={'output_dir': str(out)}, ns='/ws')
    processes('gravbal_analysis', 'analyser', params={'design': 'thesis', 'output_dir': str(out)},
              ns='/ws_thesis')
    assert caller.wait(EvaluateWorkspace, '/ws/evaluate_workspace')
    assert caller.wait(ProjectServiceLife, '/ws_thesis/project_service_life')
    return out


def test_workspace_map_and_means(analysers, caller):
    r = caller.call(EvaluateWorkspace, '/ws/evaluate_workspace', robot='puma560',
                    mechanism='counterweight', service_years=6.0, lower=[-0.8, 1.9],
                    upper=[0.2, 2.9], samples=[11, 9], plot_path='maps/cw.png')
    assert r.success, r.message
    assert list(r.shape) == [11, 9] and len(r.acceleration_radius) == 99
    assert -0.81 < r.maneuverability_ratio_mean < -0.56
    png = analysers / 'maps' / 'cw.png'
    assert png.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    # one grid point against /evaluate_posture at the same posture (row-major: q2 first)
    p = caller.call(EvaluatePosture, '/ws/evaluate_posture', robot='puma560',
                    mechanism='counterweight', position=[0.0, -0.8 + 0.1 * 3, 1.9 + 0.125 * 5],
                    service_years=6.0)
    assert r.acceleration_radius[3 * 9 + 5] == pytest.approx(p.acceleration_radius, rel=1e-12)
    assert r.acceleration_radius_unbalanced[3 * 9 + 5] == pytest.approx(
        p.acceleration_radius_unbalanced, rel=1e-12)


@pytest.mark.parametrize('fields, match', [
    (dict(service_years=-1.0), 'service_years'),
    (dict(lower=[0.2, 1.9], upper=[-0.8, 2.9]), 'inverted'),
    (dict(samples=[0, 4]), 'samples'),
    (dict(samples=[1001, 1000]), 'limit'),
    (dict(plot_path='../../escape.png'), 'escapes'),
    (dict(plot_path='/tmp/abs.png'), 'relative'),
    (dict(mechanism='magnets'), 'unknown mechanism'),
    (dict(lower=[-1e308, -1e308], upper=[1e308, 1e308]), 'lower: -1e+308 is outside'),
    (dict(samples=[4294967295, 4294967295]), 'samples: 4294967295 is outside'),
    (dict(service_years=1e300), '[0, 100]'),
])
def test_bad_workspace_requests(analysers, caller, fields, match):
    req = dict(robot='puma560', mechanism='parallelogram', samples=[3, 3])
    req.update(fields)
    r = caller.call(EvaluateWorkspace, '/ws/evaluate_workspace', **req)
    assert not r.success and match in r.message
    assert not (analysers.parent / 'escape.png').exists()


def test_thesis_service_life(analysers, caller):
    cw = caller.call(ProjectServiceLife, '/ws_thesis/project_service_life', robot='puma560',
                     mechanism='counterweight', years=12.0)
    pg = caller.call(ProjectServiceLife, '/ws_thesis/project_service_life', robot='puma560',
                     mechanism='parallelogram', years=12.0)
    assert cw.success and pg.success, (cw.message, pg.message)
    assert cw.failure_year == 3.0 and pg.failure_year == 1.0
    assert list(cw.year) == [float(y) for y in range(1, 13)]
    assert list(cw.wearing_links) == ['a2', 'd4'] and len(cw.length_error) == 24
    # Table 1, counterweights, year 12: 0.00206 and 0.00174 m (1 %)
    assert cw.length_error[22:] == pytest.approx([0.00206, 0.00174], rel=0.01)
    assert pg.maintenance_interval_years == pytest.approx(12 / 18.13)
    assert 'rejected at delivery' in cw.message and 'accepted at delivery' in pg.message


@pytest.mark.parametrize('years', [-2.0, 0.0, math.inf, 1e300, 100.5])
def test_bad_service_life_requests(analysers, caller, years):
    r = caller.call(ProjectServiceLife, '/ws_thesis/project_service_life', robot='puma560',
                    mechanism='none', years=years)
    assert not r.success and 'years' in r.message

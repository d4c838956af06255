"""Workspace means (Cheng eqs. 32, 51) and the service-life projection (ch. IV, sec. 5.4)."""
import math

import numpy as np
import pytest

from gravbal_analysis.core.errors import RequestError
from gravbal_analysis.analysis.workspace import (MAX_POINTS, default_region, grid, make_region,
                                                 resolve_plot_path)


def test_default_region_is_away_from_singularities(puma_desc, puma):
    Q = grid(puma_desc, default_region(puma_desc))
    J = puma.terms(Q).J
    hadamard = np.abs(np.linalg.det(J)) / np.prod(np.linalg.norm(J, axis=1), axis=1)
    assert hadamard.min() > 0.1


def test_grid_mean_approximates_the_region_integral(analyzer, rng):
    """Eq. 32 is an integral over the region: the grid mean and a Monte Carlo estimate agree."""
    region, res = analyzer.workspace('parallelogram')
    lo, hi = np.array(region.lower), np.array(region.upper)
    Q = np.zeros((4000, 3))
    Q[:, 1:] = rng.uniform(lo, hi, (4000, 2))
    mc = analyzer.evaluate('parallelogram', Q)[2]
    assert res['mr_w'] == pytest.approx(mc.mean(), abs=4 * mc.std() / math.sqrt(len(mc)))


@pytest.mark.parametrize('design_fixture', ['analyzer', 'thesis_analyzer'])
def test_mr_w_sign_and_size(request, design_fixture):
    """Thesis sec. 5.4: counterweights 62.885 % worse (region-dependent: expect -0.56..-0.81),
    parallelograms slightly better."""
    an = request.getfixturevalue(design_fixture)
    assert -0.81 < an.workspace('counterweight')[1]['mr_w'] < -0.56
    assert 0.0 < an.workspace('parallelogram')[1]['mr_w'] < 0.3


@pytest.mark.parametrize('kwargs, match', [
    (dict(lower=[0.2, 1.9], upper=[-0.8, 2.9]), 'inverted'),
    (dict(samples=[0, 10]), 'samples'),
    (dict(samples=[2000, 1000]), 'larger than the limit'),
    (dict(lower=[0.0]), 'lower needs 2'),
    (dict(lower=[math.nan, 1.9]), 'finite'),
])
def test_bad_regions(puma_desc, kwargs, match):
    with pytest.raises(RequestError, match=match):
        make_region(puma_desc, **kwargs)
    assert 2000 * 1000 > MAX_POINTS


@pytest.mark.parametrize('path, ok', [('maps/a.png', True), ('../a.png', False),
                                      ('/tmp/a.png', False), ('a/../../b.png', False),
                                      ('a.txt', False)])
def test_plot_path_stays_in_the_output_directory(tmp_path, path, ok):
    if ok:
        assert tmp_path.resolve() in resolve_plot_path(str(tmp_path), path).parents
    else:
        with pytest.raises(RequestError):
            resolve_plot_path(str(tmp_path), path)


def test_thesis_failure_years_and_maintenance(thesis_analyzer):
    """Sec. 5.4: counterweights fail positioning in year 3, parallelograms in year 1; the
    unbalanced arm lasts its 12 years; maintenance every 12 / 18.13 years (about 8 months)."""
    an = thesis_analyzer
    none = an.service_life('none', 12)
    assert none.failure_year == -1.0 and all(none.acceptable)
    assert none.maintenance_interval_years == pytest.approx(12.0)
    cw = an.service_life('counterweight', 12)
    assert cw.failure_year == 3.0 and cw.failure_reason.startswith('positioning')
    assert cw.acceptable[:2] == [True, True]
    assert cw.maintenance_interval_years == pytest.approx(12 * 23.45 / (23.45 + 70.62 + 18.45))
    pg = an.service_life('parallelogram', 12)
    assert pg.failure_year == 1.0 and 'positioning' in pg.failure_reason
    assert pg.maintenance_interval_years * 12 == pytest.approx(12 * 12 / 18.13)   # 7.9 months
    assert 'rejected at delivery' in cw.delivery_verdict
    assert 'accepted at delivery' in pg.delivery_verdict
    # Table 1's angular column in the projection
    assert pg.angular_error_deg[-1] == pytest.approx(0.1)


@pytest.mark.parametrize('years', [-1.0, 0.0, math.nan, 1000.0, 0.5])
def test_bad_service_life_years(analyzer, years):
    with pytest.raises(RequestError, match='years'):
        analyzer.service_life('none', years)


def test_wear_ratio_override_moves_the_failure_year():
    """Table 1's parallelogram ratios (18.13, 9.30) given to the physical design fail it in
    year 1 (18.13 * 0.4318 mm / 12 = 0.65 mm > 0.43 mm)."""
    from gravbal_analysis.analysis.requests import make_analyzer
    an = make_analyzer('puma560', 'physical', wear_ratio_override={'parallelogram': [18.13, 9.30]})
    assert an.wear_ratios('parallelogram') == [18.13, 9.30]
    assert an.service_life('parallelogram', 3).failure_year == 1.0
    with pytest.raises(RequestError, match='wear ratio'):
        make_analyzer('puma560', wear_ratio_override={'parallelogram': [1.0]})


def test_first_order_option_is_close_to_exact():
    from gravbal_analysis.analysis.requests import make_analyzer
    q = [0.0, -0.4, 2.3]
    exact = make_analyzer('puma560').report('none', q, service_years=12.0)
    first = make_analyzer('puma560', deterioration_method='first_order').report('none', q,
                                                                                service_years=12.0)
    assert first.deterioration_rate == pytest.approx(exact.deterioration_rate, abs=1e-5)
    assert first.deterioration_rate != exact.deterioration_rate

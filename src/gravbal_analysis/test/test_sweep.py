"""Design sweeps and the long jobs on the engine (issue 13), in process and on an embedded Dask
LocalCluster: independent derivations of the partial designs, the chunked jobs equal the
whole-grid evaluation, the sweep equals the design-by-design evaluation, the Pareto set equals a
brute-force dominance check, and the refusals."""
import itertools
import math
import time

import numpy as np
import pytest

from gravbal_analysis.analysis import sweep as sw
from gravbal_analysis.analysis.engine import Engine, JobCancelled
from gravbal_analysis.analysis.jobs import AnalyzerSpec, Jobs
from gravbal_analysis.analysis.pareto import dominates
from gravbal_analysis.analysis.requests import (Analyzers, evaluate_workspace, make_analyzer,
                                                project_life)
from gravbal_analysis.analysis.workspace import (default_region, grid, make_region,
                                                 region_postures)
from gravbal_analysis.core.errors import RequestError
from gravbal_analysis.mechanisms import registry

from conftest import MIXED


@pytest.fixture(scope='module')
def puma():
    return make_analyzer('puma560')


@pytest.fixture(scope='module')
def analyzers():
    a = Analyzers()
    a.load('puma560', lambda e: make_analyzer(e, error_signs='worst'))
    a.load('delta', make_analyzer)
    return a


# -- the partial designs, against closed forms ---------------------------------------------------
@pytest.mark.parametrize('mechanism', registry.sized() + MIXED)
def test_full_fractions_are_the_physical_design(puma, mechanism):
    var = puma.robot.design_variant(mechanism, {})
    phys = puma.robot.balanced(mechanism).design
    assert [v for _, v, _ in var.design.parameters] == [v for _, v, _ in phys.parameters]
    assert [n.split('.')[1] for n, _, _ in var.design.parameters] == [
        n.split('.')[1] for n, _, _ in phys.parameters]


@pytest.mark.parametrize('f', [0.0, 0.3, 0.75, 1.0])
def test_partial_springs_leave_one_minus_f_of_gravity(puma, f):
    """Zero-free-length springs are linear in k: with every stiffness fraction f the residual is
    (1 - f) g(q) at every joint (Pinocchio's generalised gravity), whatever lp and lc."""
    Q = grid(puma.desc, default_region(puma.desc))[::37]
    bal = puma.robot.design_variant('parallelogram', {'stiffness_fraction_1': f,
                                                      'stiffness_fraction_2': f,
                                                      'lp_1': 0.13, 'lc_2': 0.41})
    np.testing.assert_allclose(bal.residual_torque(Q), (1 - f) * puma.robot.gravity(Q),
                               atol=1e-9)


def test_partial_counterweight_leaves_one_minus_f_at_the_tip_joint(puma):
    """The tip joint's counterweight cancels f of its subtree's first moment: its residual is
    (1 - f3) times the unbalanced arm's gravity torque there, whatever the joint before does;
    the masses are f |S| / wc (at f = 1: the full design's)."""
    Q = grid(puma.desc, default_region(puma.desc))[::29]
    bal = puma.robot.design_variant('counterweight', {'mass_fraction_1': 0.3,
                                                      'mass_fraction_2': 0.6,
                                                      'distance_2': 0.08})
    g = puma.robot.gravity(Q)
    np.testing.assert_allclose(bal.residual_torque(Q)[:, 2], 0.4 * g[:, 2], atol=1e-9)
    full = puma.robot.design_variant('counterweight', {'distance_2': 0.08})
    m_full = full.design.counterweights[1].mass
    assert bal.design.counterweights[1].mass == pytest.approx(0.6 * m_full, rel=1e-12)
    assert m_full * 0.08 == pytest.approx(
        puma.robot.balanced('counterweight').design.counterweights[1].mass * 0.05, rel=1e-12)


def test_pantograph_force_objectives_against_the_delta_statics(analyzers):
    """RMS and max holding torque of a pantograph force F: tau_st - J_3 F (Baradat eq. 9), from
    the closed-form model's statics."""
    an = analyzers['delta']
    ctx = sw._Context(an)
    for F in (0.0, 500.0, 931.0):
        obj, note = sw.evaluate_design(an, 'pantograph', {'platform_force': F}, 0.0,
                                       context=ctx)
        tau = an.robot.model.static_torque(ctx.Q) - an.robot.model.jacobian(ctx.Q)[:, 2, :] * F
        assert obj[0] == pytest.approx(math.sqrt(np.sum(tau ** 2) / len(tau)), rel=1e-12)
        assert obj[1] == pytest.approx(np.max(np.abs(tau)), rel=1e-12)
        assert all(math.isnan(x) for x in obj[3:6]) and note == ''
    assert len(ctx.Q) == len(sw.Workspace(0.7, -1.3, -0.7, 0.1).points())


def test_unbalanced_and_full_designs_against_the_analyser(puma):
    """Fractions 0: the unbalanced arm (MR_w 0, RMS of g); fractions 1: the physical design's
    MR_w, DR_w and failure year as /evaluate_workspace and /project_service_life answer them."""
    obj0, _ = sw.evaluate_design(puma, 'parallelogram', {'stiffness_fraction_1': 0.0,
                                                         'stiffness_fraction_2': 0.0}, 5.0)
    Q = grid(puma.desc, default_region(puma.desc))
    g = puma.robot.gravity(Q)
    assert obj0[0] == pytest.approx(math.sqrt(np.sum(g ** 2) / len(g)), rel=1e-12)
    assert obj0[2] == 0.0
    obj1, _ = sw.evaluate_design(puma, 'parallelogram', {}, 5.0)
    life = puma.service_life('parallelogram', 5.0)
    assert obj1[2] == puma.workspace('parallelogram')[1]['mr_w']
    assert obj1[3] == life.deterioration_rate_mean[-1]
    assert obj1[4] == life.failure_year and obj1[0] < 1e-9


# -- grids and refusals --------------------------------------------------------------------------
def test_default_grids_have_at_least_1000_designs(puma, analyzers):
    for an, mech in ((puma, 'counterweight'), (puma, 'parallelogram'),
                     (analyzers['delta'], 'pantograph')):
        names, X = sw.design_grid(an.robot.sweep_parameters(mech))
        assert len(X) >= 1000 and len(set(map(tuple, X))) == len(X)
        assert X.shape[1] == len(names)
    names, X = sw.design_grid(puma.robot.sweep_parameters('counterweight'),
                              ['distance_2', 'mass_fraction_1'], [0.04, 0.0], [0.06, 1.0],
                              [3, 2])
    assert [tuple(x) for x in X] == list(itertools.product([0.0, 1.0], [1.0], [0.2],
                                                           [0.04, 0.05, 0.06]))


@pytest.mark.parametrize('args, match', [
    ((['nope'], [0], [1], [2]), 'unknown'),
    ((['mass_fraction_1'], [0, 1], [1], [2]), 'same length'),
    ((['mass_fraction_1'], [1], [0], [2]), 'lower'),
    ((['distance_1'], [0.0], [0.3], [2]), 'length must be > 0'),
    ((['mass_fraction_1'], [0], [1], [0]), 'steps'),
    ((['mass_fraction_1', 'mass_fraction_2', 'distance_1'], [0, 0, 0.1], [1, 1, 0.3],
      [100, 100, 11]), 'limit of 100000'),
    ((['mass_fraction_1', 'mass_fraction_1'], [0, 0], [1, 1], [2, 2]), 'twice'),
    (([], [0], [], []), 'without parameter_names'),
])
def test_bad_grids_are_refused(puma, args, match):
    with pytest.raises(RequestError, match=match):
        sw.design_grid(puma.robot.sweep_parameters('counterweight'), *args)


def test_bad_sweeps_are_refused(analyzers):
    jobs = Jobs(Engine('inprocess'))
    for kw, match in ((dict(robot='nope', mechanism='counterweight'), 'unknown robot'),
                      (dict(robot='puma560', mechanism='none'), 'nothing to sweep|no design'),
                      (dict(robot='puma560', mechanism='pantograph'), 'mechanism'),
                      (dict(robot='puma560', mechanism='counterweight', years=2.5), 'whole'),
                      (dict(robot='puma560', mechanism='counterweight', years=101), 'whole'),
                      (dict(robot='puma560', mechanism='counterweight', torque_bound='x'),
                       'torque_bound')):
        with pytest.raises(RequestError, match=match):
            jobs.sweep_plan(analyzers, **kw)


def test_csv_round_trip_is_exact(tmp_path, rng):
    X = rng.normal(size=(7, 3))
    F = rng.normal(size=(7, len(sw.OBJECTIVES)))
    F[2, 3] = np.nan
    notes = ['', 'refused, with a comma', '', '', '', '', '']
    p = sw.write_csv(tmp_path / 's' / 'a.csv', ('a', 'b', 'c'), X, F, notes)
    names, X2, F2, notes2 = sw.read_csv(p)
    assert names == ('a', 'b', 'c') and notes2 == notes
    np.testing.assert_array_equal(X2, X)
    np.testing.assert_array_equal(F2, F)


def brute_front(C):
    return [i for i in range(len(C)) if not any(dominates(C[j], C[i])
                                                for j in range(len(C)) if j != i)]


def test_pareto_set_and_compromise(rng):
    F = np.full((60, len(sw.OBJECTIVES)), np.nan)
    F[:, 0] = rng.uniform(0, 40, 60)
    F[:, 2] = rng.uniform(-0.7, 0.1, 60)
    F[:, 4] = rng.choice([-1.0, 1.0, 2.0, 3.0], 60)
    front = sw.pareto_set(F, 3.0)
    life = np.where(F[:, 4] < 0, 4.0, F[:, 4])
    assert front.tolist() == brute_front(np.column_stack([F[:, 0], -F[:, 2], -life]))
    assert sw.best_design(F, 3.0) in front
    F[:5, 0] = np.nan                     # not evaluated yet: never the best
    assert sw.best_design(F, 3.0) >= 5


# -- the engine's jobs equal the whole evaluation -----------------------------------------------
def test_region_postures_of_grid_rows_are_the_grid(puma):
    region = make_region(puma.desc, samples=[7, 9])
    Q, inside = region_postures(puma.robot, region, 11, 40)
    assert inside.all() and len(inside) == 29
    np.testing.assert_array_equal(Q, grid(puma.desc, region)[11:40])


def test_chunked_delta_map_equals_the_whole_grid(analyzers):
    """A platform-position region, points outside the workspace left out, over chunks."""
    jobs = Jobs(Engine('inprocess'), chunk_postures=37, inline_postures=0)
    args = ('delta', 'pantograph', 0.0, '', [-0.8, -0.8, -1.0], [0.8, 0.8, -1.0], [15, 13, 1])
    region, r = jobs.evaluate_workspace(analyzers, *args)
    region2, r2 = evaluate_workspace(analyzers, *args)
    assert region == region2 and 0 < r['inside'].sum() < region.size
    np.testing.assert_array_equal(r['inside'], r2['inside'])
    for k in ('r_o', 'r_i', 'mr', 'f_o', 'f_i', 'p_o', 'p_i', 'e_o', 'e_i', 'e_o_max'):
        np.testing.assert_array_equal(r[k], r2[k])
    assert (r['mr_w'], r['f_i_w'], r['p_o_w']) == (r2['mr_w'], r2['f_i_w'], r2['p_o_w'])


@pytest.mark.parametrize('years', [0.0, 6.0])
def test_chunked_workspace_equals_the_whole_grid(analyzers, years):
    """Error signs 'worst' (one combination for the whole region, eq. 51) over 7 chunks."""
    jobs = Jobs(Engine('inprocess'), chunk_postures=100, inline_postures=0)
    args = ('puma560', 'counterweight', years, '', [-0.8, 1.9], [0.2, 2.9], [31, 23])
    region, r = jobs.evaluate_workspace(analyzers, *args)
    region2, r2 = evaluate_workspace(analyzers, *args)
    assert region == region2
    for k in ('r_o', 'r_i', 'mr', 'r_e', 'dr'):
        np.testing.assert_array_equal(r[k], r2[k])
    assert (r['mr_w'], r['dr_w']) == (r2['mr_w'], r2['dr_w'])


def test_chunked_workspace_refuses_as_the_whole_grid(analyzers):
    """A region reaching the elbow singularity with service_years > 0: the same refusal."""
    jobs = Jobs(Engine('inprocess'), chunk_postures=50, inline_postures=0)
    elbow = math.atan2(-0.4331, 0.0203)          # a3 and d4 aligned (test_limits.py)
    args = ('puma560', 'counterweight', 3.0, '', [-1.0, elbow - 0.1], [-0.5, elbow + 0.1],
            [11, 31])
    with pytest.raises(RequestError) as a:
        jobs.evaluate_workspace(analyzers, *args)
    with pytest.raises(RequestError) as b:
        evaluate_workspace(analyzers, *args)
    assert str(a.value) == str(b.value) and 'near-singular' in str(a.value)


def test_memory_bound_and_busy_refusals(analyzers):
    jobs = Jobs(Engine('inprocess'), max_memory_mb=16, max_jobs=1)
    with pytest.raises(RequestError, match='max_job_memory_mb = 16 MB'):
        jobs.evaluate_workspace(analyzers, 'puma560', 'none', 0.0, '', [-0.8, 1.9], [0.2, 2.9],
                                [300, 300])
    with jobs.admit('a job'):
        with pytest.raises(RequestError, match='busy'):
            jobs.evaluate_workspace(analyzers, 'puma560', 'none')
    assert jobs.running == 0
    region, r = jobs.evaluate_workspace(analyzers, 'puma560', 'none')     # free again
    assert region.size == 41 * 41


def _slow(chunk):
    time.sleep(0.2)
    return len(chunk)


def test_a_watch_cancels_the_job_and_the_request_gets_the_reason():
    jobs = Jobs(Engine('inprocess'))
    job = Engine('inprocess').submit(_slow, [[1]] * 50)
    with pytest.raises(JobCancelled, match='cancelled after'):
        jobs.wait(job, watch=lambda job: False, period=0.05)
    assert job.done < job.total
    assert issubclass(JobCancelled, RequestError)      # success=false with the reason
    stopped = Jobs(Engine('inprocess'), stopping=lambda: True)   # the node shuts down
    with pytest.raises(JobCancelled):
        stopped.wait(Engine('inprocess').submit(_slow, [[1]] * 50), period=0.05)


@pytest.fixture(scope='module')
def dask_jobs():
    jobs = Jobs(Engine('', n_workers=1), chunk_postures=300, inline_postures=0)
    yield jobs
    jobs.engine.close()


def test_dask_workspace_and_service_life_equal_in_process(analyzers, dask_jobs):
    args = ('puma560', 'parallelogram', 4.0, '', [-0.8, 1.9], [0.2, 2.9], [30, 25])
    region, r = dask_jobs.evaluate_workspace(analyzers, *args)
    _, r2 = evaluate_workspace(analyzers, *args)
    for k in ('r_o', 'r_i', 'r_e', 'dr'):
        np.testing.assert_array_equal(r[k], r2[k])
    one = Analyzers()
    one.load('puma560', make_analyzer)
    life = dask_jobs.project_life(one, 'puma560', 'counterweight', 5.0)
    life2 = project_life(one, 'puma560', 'counterweight', 5.0)
    assert life.deterioration_rate_mean == life2.deterioration_rate_mean
    assert (life.failure_year, life.failure_reason, life.mr_w) == (
        life2.failure_year, life2.failure_reason, life2.mr_w)


def test_dask_sweep_equals_design_by_design(dask_jobs):
    """The chunked sweep on Dask equals the design-by-design evaluation and the in-process
    job, row for row: 3 designs in chunks of 2 (two chunks, the last one partial: the smallest
    grid whose reassembly order can go wrong), with the default error signs (1.5 s a design;
    the full-size sweep is bench/bench_sweep.py's)."""
    one = Analyzers()
    one.load('puma560', make_analyzer)
    plan = dict(names=['mass_fraction_1', 'mass_fraction_2', 'distance_1'],
                lower=[0.0, 0.5, 0.15], upper=[1.0, 1.0, 0.25], steps=[3, 1, 1], years=3.0)
    spec, cols, X = dask_jobs.sweep_plan(one, 'puma560', 'counterweight', **plan)
    assert isinstance(spec.analyzer, AnalyzerSpec)          # rebuilt on the worker
    job = dask_jobs.sweep_job(spec, X, chunk_designs=2)
    F, notes = sw.collect(dask_jobs.wait(job), len(X))
    assert job.done == job.total == 3 and len(set(X[:, 0])) == 3
    for i, x in enumerate(X):
        obj, note = sw.evaluate_design(one.get('puma560'), 'counterweight', dict(zip(cols, x)),
                                       3.0)
        np.testing.assert_allclose(F[i], obj, rtol=1e-12, atol=1e-12)
        assert notes[i] == note
    inproc = Jobs(Engine('inprocess'))
    spec2, _, _ = inproc.sweep_plan(one, 'puma560', 'counterweight', **plan)
    F2, _ = sw.collect(inproc.wait(inproc.sweep_job(spec2, X, chunk_designs=2)), len(X))
    np.testing.assert_array_equal(F, F2)


def test_dask_sweep_keeps_the_worst_error_signs(analyzers, dask_jobs):
    """The analyser's 'worst' error signs (32 models a posture, 20 times the default's cost)
    reach the worker: one design on Dask equals its design-by-design evaluation with them, and
    differs from the default signs' (so the mode made a difference)."""
    plan = dict(names=['mass_fraction_1', 'mass_fraction_2', 'distance_1'],
                lower=[0.5, 0.5, 0.15], upper=[1.0, 1.0, 0.25], steps=[1, 1, 1], years=3.0)
    spec, cols, X = dask_jobs.sweep_plan(analyzers, 'puma560', 'counterweight', **plan)
    assert isinstance(spec.analyzer, AnalyzerSpec) and spec.analyzer.error_signs == 'worst'
    F, notes = sw.collect(dask_jobs.wait(dask_jobs.sweep_job(spec, X)), len(X))
    design = dict(zip(cols, X[0]))
    obj, note = sw.evaluate_design(make_analyzer('puma560', error_signs='worst'),
                                   'counterweight', design, 3.0)
    np.testing.assert_allclose(F[0], obj, rtol=1e-12, atol=1e-12)
    assert notes[0] == note
    default, _ = sw.evaluate_design(make_analyzer('puma560'), 'counterweight', design, 3.0)
    assert not np.allclose(F[0], default, rtol=1e-6, atol=0)

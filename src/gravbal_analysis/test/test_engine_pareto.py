"""The job engine (in process and on an embedded Dask cluster) and the Pareto set of a sweep."""
import itertools
import time

import numpy as np
import pytest

from gravbal_analysis.analysis.engine import Engine, JobCancelled, chunked
from gravbal_analysis.analysis.pareto import dominates, pareto_front


def brute_front(F, maximise):
    C = np.where(np.asarray(maximise), -1.0, 1.0) * np.asarray(F, float)
    C = np.where(np.isnan(C), np.inf, C)
    return [i for i in range(len(C))
            if not any(dominates(C[j], C[i]) for j in range(len(C)) if j != i)]


@pytest.mark.parametrize('n, k', [(1, 2), (50, 2), (300, 3), (200, 4)])
def test_pareto_front_equals_brute_force_dominance(rng, n, k):
    for trial in range(3):
        F = rng.normal(size=(n, k))
        if trial == 1:                    # ties and duplicates
            F = np.round(F, 1)
            F[: n // 4] = F[n // 4: 2 * (n // 4)]
        if trial == 2 and n > 5:          # a NaN objective is the worst
            F[3, 0] = np.nan
        maximise = [bool(x) for x in rng.integers(0, 2, k)]
        assert pareto_front(F, maximise).tolist() == brute_front(F, maximise)


def test_pareto_front_of_a_known_set():
    F = [[1, 5], [2, 4], [3, 3], [2, 5], [4, 1], [4, 4]]
    assert pareto_front(F).tolist() == [0, 1, 2, 4]
    assert pareto_front(F, maximise=[True, True]).tolist() == [3, 5]   # (4, 4) beats (4, 1)


def test_chunked():
    assert chunked(range(7), 3) == [[0, 1, 2], [3, 4, 5], [6]]
    assert chunked([], 3) == []


def test_inprocess_job_progress_results_and_cancel():
    eng = Engine('inprocess')
    job = eng.submit(sum, chunked(range(10), 3), 100)
    assert job.results(timeout=10) == [103, 112, 121, 109]
    assert (job.done, job.total) == (10, 10)

    def slow(chunk):
        time.sleep(0.05)
        return len(chunk)
    job = eng.submit(slow, [[1]] * 200)
    job.cancel()
    with pytest.raises(JobCancelled):
        job.results(timeout=10)
    assert job.done < job.total


@pytest.fixture(scope='module')
def dask_engine():
    eng = Engine('', n_workers=1)
    yield eng
    eng.close()


def test_dask_job_equals_inprocess(dask_engine):
    chunks = chunked([[float(x), float(y)] for x, y in itertools.product(range(5), repeat=2)], 4)
    local = Engine('inprocess').submit(np.sum, chunks).results(timeout=30)
    job = dask_engine.submit(np.sum, chunks)
    assert job.results(timeout=60) == local
    assert job.done == job.total == 25


def test_dask_job_error_and_cancel(dask_engine):
    with pytest.raises(TypeError):
        dask_engine.submit(sum, [['a', 'b']], 0).results(timeout=60)
    job = dask_engine.submit(time.sleep, [[5.0]] * 4)      # sleep takes one number: it fails,
    job.cancel()                                           # but it is cancelled first
    with pytest.raises(JobCancelled):
        job.results(timeout=10)

"""Timing helpers shared by the benchmarks (run them as ``python bench/<script>.py``: this
directory is then on sys.path)."""
import time

__all__ = ['best']


def best(fn, repeat):
    """(fastest wall time of ``repeat`` calls of ``fn()`` in s, the last call's result)."""
    times, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return min(times), out

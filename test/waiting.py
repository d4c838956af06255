"""Waits that end on a stall, not on a clock: the one helper every workspace test waits with.

A wait ends when everything expected has arrived (``done()``), or fails when progress stops:
``progress()`` (a count, a file size, a tuple of states: anything comparable with ``==``) has
not changed for ``stall_s`` seconds. Before the first change the allowance is ``startup_s``
(processes importing Pinocchio and reading a bag under load take minutes to come up). There is
no total deadline: a loss still fails (the count stalls below what is expected), a slow machine
passes, only later.

The two allowances are read from one place, here (environment variables
``GRAVBAL_TEST_STALL_S`` and ``GRAVBAL_TEST_STARTUP_S`` override them).
"""
from __future__ import annotations

import os
import time

__all__ = ['STALL_S', 'STARTUP_S', 'Stalled', 'wait_for', 'wait_count', 'wait_process']

STALL_S = float(os.environ.get('GRAVBAL_TEST_STALL_S', '30'))
STARTUP_S = float(os.environ.get('GRAVBAL_TEST_STARTUP_S', '300'))


class Stalled(AssertionError):
    """Progress stopped before the wait was done."""


def wait_for(done, progress=None, *, what: str = 'the wait', stall_s: float | None = None,
             startup_s: float | None = None, spin=None, poll_s: float = 0.01):
    """Wait until ``done()`` is true; returns the last ``progress()`` value.

    ``progress()`` defaults to ``done()`` itself (a wait for one event: only the start-up
    allowance applies). ``spin`` is called once per round (e.g. ``lambda: rclpy.spin_once(node,
    timeout_sec=0.05)``); without it the wait sleeps ``poll_s``. Raises :class:`Stalled` naming
    ``what``, the last progress and how long it stood still."""
    stall_s = STALL_S if stall_s is None else stall_s
    startup_s = STARTUP_S if startup_s is None else startup_s
    progress = progress or (lambda: bool(done()))
    last = progress()
    moved = False
    since = time.monotonic()
    while not done():
        if spin is not None:
            spin()
        else:
            time.sleep(poll_s)
        now = time.monotonic()
        cur = progress()
        if cur != last:
            last, moved, since = cur, True, now
            continue
        allowance = stall_s if moved else startup_s
        if now - since > allowance:
            phase = 'stalled' if moved else 'never started'
            raise Stalled(f'{what}: {phase} at {last!r}, no progress for {now - since:.1f} s '
                          f'(allowance {allowance:g} s)')
    return progress()


def wait_count(count, want: int, **kw) -> int:
    """Wait until ``count()`` reaches ``want``; fails when the count stops short."""
    kw.setdefault('what', f'waiting for {want}')
    return wait_for(lambda: count() >= want, count, **kw)


def wait_process(proc, progress=None, **kw) -> int:
    """Wait for a subprocess to exit while ``progress()`` (e.g. its output file's size) moves;
    returns its exit code."""
    kw.setdefault('what', f'process {getattr(proc, "args", proc)!r}')
    wait_for(lambda: proc.poll() is not None, progress, **kw)
    return proc.returncode

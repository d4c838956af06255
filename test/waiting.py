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

__all__ = ['STALL_S', 'STARTUP_S', 'Stalled', 'wait_for', 'wait_count', 'wait_process', 'stop_all',
           'spinner', 'wait_graph', 'wait_subscribers', 'wait_publishers', 'wait_future',
           'cpu_ticks', 'activity', 'communicate', 'run', 'read_lines', 'stop']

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


# --- the same waits for the things workspace tests wait on ------------------------------------
# (ROS graph counts, processes and their output). Each is wait_for with a progress measure.

def spinner(node, timeout_s: float = 0.05):
    """``spin=`` for wait_for: one ``rclpy.spin_once`` of ``node`` per round."""
    import rclpy
    return lambda: rclpy.spin_once(node, timeout_sec=timeout_s)


PING = 'gravbal_test_ping'


def handshake(node, publisher, replies, ping, **kw):
    """Publish ``ping`` (a message whose reply carries its header, frame_id ``PING``) until
    ``replies()`` counts one: the node under test then takes from ``publisher`` *and* its
    output reaches us. Matched counts on our side are not enough: under load the node's writer
    can match our reader after ours matched it, and a volatile writer drops what it publishes
    before (a test's first outputs lost, never re-sent)."""
    import rclpy

    def spin():
        publisher.publish(ping)
        rclpy.spin_once(node, timeout_sec=0.2)
    wait_for(lambda: replies() >= 1, replies, what='a reply to the handshake', spin=spin, **kw)


def exchange(node, publisher, subscription, messages, got, **kw) -> list:
    """Publish ``messages`` once the node under test answers ``publisher`` on
    ``subscription`` (whose callback appends to ``got``; :func:`handshake` with a copy of the
    first message as the ping), and wait until ``got`` holds one reply per message (ends on a
    stall: a lost reply fails). The handshake's replies are removed from ``got``, which is
    returned."""
    import copy
    ping = copy.deepcopy(messages[0])
    ping.header.frame_id = PING

    def is_ping(m):
        return m.header.frame_id == PING

    handshake(node, publisher, lambda: sum(map(is_ping, got)), ping, **kw)
    for m in messages:
        publisher.publish(m)
    wait_for(lambda: len(got) - sum(map(is_ping, got)) >= len(messages),
             lambda: len(got), what='a reply per message', spin=spinner(node), **kw)
    got[:] = [m for m in got if not is_ping(m)]
    return got


def wait_graph(node, count, want, **kw):
    """Wait until ``count(topic) >= n`` for every ``topic: n`` of ``want`` (e.g.
    ``node.count_subscribers``): discovery of processes that are starting, so the start-up
    allowance applies until a first match, the stall allowance after it."""
    def counts():
        return tuple(count(t) for t in want)
    kw.setdefault('what', f'graph: {dict(want)}')
    return wait_for(lambda: all(c >= n for c, n in zip(counts(), want.values())), counts,
                    spin=kw.pop('spin', None) or spinner(node, 0.1), **kw)


def wait_subscribers(node, want: dict, **kw):
    """Wait until every ``topic: n`` of ``want`` has at least n subscribers."""
    kw.setdefault('what', f'subscribers {want}')
    return wait_graph(node, node.count_subscribers, want, **kw)


def wait_publishers(node, want: dict, **kw):
    """Wait until every ``topic: n`` of ``want`` has at least n publishers."""
    kw.setdefault('what', f'publishers {want}')
    return wait_graph(node, node.count_publishers, want, **kw)


def wait_future(node, fut, **kw):
    """The reply to one request (``fut`` of ``call_async``): its server answers or the wait
    fails after the stall allowance (one RPC that must answer); returns ``fut.result()``."""
    kw.setdefault('what', 'the reply')
    kw.setdefault('startup_s', STALL_S)
    wait_for(fut.done, spin=spinner(node), **kw)
    return fut.result()


def cpu_ticks(pid: int) -> int:
    """CPU time (clock ticks, user + system, its reaped children's included) of a process; 0
    when it is gone."""
    try:
        with open(f'/proc/{pid}/stat') as f:
            fields = f.read().rsplit(')', 1)[1].split()
        return sum(int(x) for x in fields[11:15])
    except (OSError, IndexError, ValueError):
        return 0


def _size(path) -> int:
    path = os.fspath(path)
    if os.path.isdir(path):
        return sum(_size(os.path.join(path, p)) for p in os.listdir(path))
    try:
        return os.path.getsize(path)
    except OSError:
        return 0


def activity(proc, *paths, extra=None):
    """A progress measure of a running process: its CPU time, the sizes of ``paths`` (files
    or directories it writes) and ``extra()`` (e.g. the output read so far)."""
    return lambda: (cpu_ticks(proc.pid), tuple(_size(p) for p in paths),
                    extra() if extra else None)


def communicate(proc, *paths, **kw):
    """``proc.communicate()`` ended by the process's exit or by a stall of its activity (CPU
    time, output read so far, ``paths``); returns (stdout, stderr) as communicate does (None
    for a stream that is not a pipe). The process is killed when the wait fails."""
    import threading
    bufs = {}

    def reader(name, stream):
        for line in stream:                   # line by line, as it comes
            bufs[name].append(line)

    threads = []
    for name in ('stdout', 'stderr'):
        stream = getattr(proc, name)
        if stream is not None:
            bufs[name] = []
            threads.append(threading.Thread(target=reader, args=(name, stream), daemon=True))
            threads[-1].start()
    out_len = lambda: sum(len(c) for b in list(bufs.values()) for c in list(b))  # noqa: E731
    kw.setdefault('poll_s', 0.2)
    try:
        wait_process(proc, activity(proc, *paths, extra=out_len), **kw)
    except Stalled:
        proc.kill()
        proc.wait()
        raise
    for t in threads:                         # the rest of the output (a child of the
        t.join(STALL_S)                       # process may hold the pipe: not for ever)
    sep = '' if getattr(proc, 'text_mode', False) else b''
    result = []
    for name in ('stdout', 'stderr'):
        if name in bufs:
            stream = getattr(proc, name)
            result.append(sep.join(list(bufs[name])))
        else:
            result.append(None)
    return tuple(result)


def run(cmd, *paths, env=None, cwd=None, **kw):
    """``subprocess.run(cmd, capture_output=True, text=True)`` ended by the command's exit or
    by a stall of its activity (see communicate)."""
    import subprocess
    proc = subprocess.Popen(cmd, env=env, cwd=cwd, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    kw.setdefault('what', f'command {cmd!r}')
    out, err = communicate(proc, *paths, **kw)
    return subprocess.CompletedProcess(cmd, proc.returncode, out, err)


def read_lines(proc, until, lines=None, **kw) -> list:
    """Read ``proc.stdout`` (a text pipe) line by line until ``until(line)`` for a line read
    (its "ready" line, e.g. ``running:``) or the end of the output; progress: the lines read
    and the process's CPU time. Returns every line read (appended to ``lines`` if given)."""
    import select
    lines = [] if lines is None else lines
    state = {'eof': False}

    def step():
        if select.select([proc.stdout], [], [], 0.5)[0]:
            line = proc.stdout.readline()
            if line:
                lines.append(line)
            else:
                state['eof'] = True

    kw.setdefault('what', f'the output of {getattr(proc, "args", proc)!r}')
    wait_for(lambda: state['eof'] or any(until(x) for x in lines),
             lambda: (len(lines), cpu_ticks(proc.pid)), spin=step, **kw)
    return lines


def stop(proc, **kw) -> int:
    """SIGTERM, then wait for the exit while the process is active (CPU time); killed and
    failed when it stalls. Returns the exit code."""
    if proc.poll() is None:
        proc.terminate()
        kw.setdefault('startup_s', STALL_S)
        kw.setdefault('poll_s', 0.1)
        try:
            wait_process(proc, activity(proc), **kw)
        except Stalled:
            proc.kill()
            proc.wait()
            raise
    return proc.wait()


def stop_all(procs, **kw) -> list:
    """Stop several node processes: SIGTERM to all at once, then each waited for while it is
    active (a stall kills it). Returns the exit codes. One after another, a producer would wait
    for the acknowledgements of a consumer already stopped (until Fast DDS's 20 s lease drops
    it) and a consumer would drain a producer that still publishes (until its stop_timeout):
    50 s for a simulator and a balancer, against 0.5 s at once."""
    procs = list(procs)
    for p in procs:
        if p.poll() is None:
            p.terminate()
    kw.setdefault('startup_s', STALL_S)
    kw.setdefault('poll_s', 0.1)
    codes = []
    for p in procs:
        if p.poll() is None:
            try:
                wait_process(p, activity(p), **kw)
            except Stalled:
                p.kill()
        codes.append(p.wait())
    return codes

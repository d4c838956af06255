"""The stall wait (test/waiting.py): fails on a real loss, passes on a slow stream.

A stream of N items is produced by a thread at a given period. The allowances are scaled down
from waiting.STALL_S for this test only (the helper's own check): the stall allowance is 50
periods of the fast stream, 5 of the throttled one.
"""
import threading
import time

import pytest

from waiting import Stalled, wait_count, wait_for

N = 30
PERIOD = 0.01                        # the fast stream: 100 items/s
STALL = 50 * PERIOD                  # this test's stall allowance: 5 periods of the slow stream


def _stream(n_sent, period, box):
    def run():
        for _ in range(n_sent):
            time.sleep(period)
            box.append(1)
    t = threading.Thread(target=run, daemon=True)
    t.start()
    return t


def test_a_stream_that_stops_short_fails():
    box = []
    t = _stream(N - 5, PERIOD, box)            # 5 items are lost
    with pytest.raises(Stalled, match='stalled at 25'):
        wait_count(lambda: len(box), N, stall_s=STALL, startup_s=10 * STALL, what='stream')
    t.join()


def test_a_stream_throttled_to_a_tenth_passes():
    box = []
    t = _stream(N, 10 * PERIOD, box)           # a tenth of the rate: 3 s in all
    t0 = time.monotonic()
    assert wait_count(lambda: len(box), N, stall_s=STALL, startup_s=10 * STALL) == N
    # the whole wait took far longer than any single allowance: no total deadline applied
    assert time.monotonic() - t0 > STALL
    t.join()


def test_a_stream_that_never_starts_fails_after_the_startup_allowance():
    with pytest.raises(Stalled, match='never started'):
        wait_for(lambda: False, lambda: 0, stall_s=STALL, startup_s=2 * STALL, what='nothing')


def test_process_waits_return_what_subprocess_returns(tmp_path):
    import subprocess
    import sys
    from waiting import communicate, read_lines, run, stop
    res = run([sys.executable, '-c', 'import sys; print("out"); print("err", file=sys.stderr);'
               ' sys.exit(3)'])
    assert (res.returncode, res.stdout, res.stderr) == (3, 'out\n', 'err\n')
    proc = subprocess.Popen([sys.executable, '-c', 'import time\nprint("a", flush=True)\n'
                             'print("ready", flush=True)\ntime.sleep(0.5)\nprint("b")'],
                            stdout=subprocess.PIPE, text=True)
    assert read_lines(proc, lambda x: x.startswith('ready')) == ['a\n', 'ready\n']
    assert communicate(proc) == ('b\n', None) and proc.returncode == 0
    proc = subprocess.Popen([sys.executable, '-c', 'import time; time.sleep(60)'])
    assert stop(proc) == -15


def test_a_process_that_hangs_fails_on_a_stall():
    import subprocess
    import sys
    from waiting import communicate
    proc = subprocess.Popen([sys.executable, '-c', 'import time; print("x", flush=True); '
                             'time.sleep(60)'], stdout=subprocess.PIPE, text=True)
    with pytest.raises(Stalled, match='stalled'):
        communicate(proc, stall_s=STALL, startup_s=20 * STALL)
    assert proc.returncode is not None          # killed, not left running


def test_stop_all_signals_every_process_at_once_and_returns_their_codes(tmp_path):
    import subprocess
    import sys
    from waiting import stop_all
    # a child exits 3 on SIGTERM once the file of the other child's SIGTERM exists: signalled
    # one after another, the first would never stop; at once, both do
    code = ('import os, signal, sys, time\n'
            'mine, other = sys.argv[1], sys.argv[2]\n'
            'signal.signal(signal.SIGTERM, lambda *a: open(mine, "w").close())\n'
            'print("ready", flush=True)\n'
            'while not (os.path.exists(mine) and os.path.exists(other)): time.sleep(0.01)\n'
            'sys.exit(3)\n')
    fa, fb = str(tmp_path / 'a'), str(tmp_path / 'b')
    procs = [subprocess.Popen([sys.executable, '-c', code, x, y], stdout=subprocess.PIPE,
                              text=True) for x, y in ((fa, fb), (fb, fa))]
    try:
        assert [p.stdout.readline() for p in procs] == ['ready\n'] * 2   # handlers installed
        assert stop_all(procs, stall_s=10 * STALL) == [3, 3]
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
                p.wait()

"""A serial arm evaluated from several threads at once (the analyser's spinning thread and its
in-process jobs share one loaded robot): every thread gets its own answers.

The reference is a second, private arm loaded from the same description, evaluated in one
thread. With one shared pin.Data, a thread switch between ``forwardKinematics`` and reading
the frame placements it wrote gives one thread the other's end position."""
import sys
import threading

import numpy as np

from gravbal_analysis.robots.loader import load_robot


def test_threads_do_not_share_their_pinocchio_data():
    arm = load_robot('puma560').model
    own = load_robot('puma560').model
    assert own is not arm
    rng = np.random.default_rng(7)
    Qs = [rng.uniform(-2.0, 2.0, (400, arm.nq)) for _ in range(3)]
    want = [own.end_position(Q) for Q in Qs]
    got, errors = [None] * len(Qs), []

    def work(k):
        try:
            for _ in range(5):
                got[k] = np.concatenate([arm.end_position(q[None]) for q in Qs[k]])
                if not np.array_equal(got[k], want[k]):
                    return
        except Exception as exc:  # noqa: BLE001 - reported below
            errors.append(exc)

    old = sys.getswitchinterval()
    sys.setswitchinterval(1e-6)           # switch threads as often as the interpreter can
    try:
        threads = [threading.Thread(target=work, args=(k,)) for k in range(len(Qs))]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
    finally:
        sys.setswitchinterval(old)
    assert not errors
    for k in range(len(Qs)):
        np.testing.assert_array_equal(got[k], want[k])

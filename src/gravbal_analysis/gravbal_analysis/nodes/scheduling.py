"""Real-time scheduling of a node's process: SCHED_FIFO for the live path's nodes.

On 2 cores the live suite at 1 kHz keeps about 0.8 cores busy in the simulators and balancers;
everything else (the recorder, a user's subscribers, a compiler, a CPU-heavy neighbour) shares
the rest. Under the normal scheduler a state then waits for the CPU at every hop, and the end-
to-end latency tail grows with whatever else runs: with two CPU-burning processes beside the
suite, stamp -> BalanceTorque p99 went from under 4 ms to 220 and 1279 ms (BENCHMARKS.md,
``bench/bench_suite.py``). Under SCHED_FIFO a simulator or balancer that wakes up runs at
once, ahead of every normal process, and the tail stays where it is on a quiet machine.

This is what ros2_control's controller_manager does with its ``thread_priority`` parameter
(default 50; it warns and runs on when the system does not allow it). Here the parameter is
``thread_priority`` of the simulator and the balancer (0 = normal scheduling, the default of a
node started alone); ``gravbal up``'s config/gravbal.yaml sets the simulators above the
balancers, so a sample is published on time even while a balancer evaluates a batch.

The policy is set for every thread the process has when it is asked (the Python threads, the
executor's, and the middleware's receive and event threads, which carry the states too); threads
started later inherit it from the thread that starts them. It needs root, CAP_SYS_NICE, or an
RLIMIT_RTPRIO (``ulimit -r``, /etc/security/limits.conf ``rtprio``) of at least the priority;
without, the process keeps its scheduling and the caller is told why. The kernel keeps 5 % of
each second for normal processes (/proc/sys/kernel/sched_rt_runtime_us), so a real-time node that
falls behind cannot lock the machine up.
"""
from __future__ import annotations

import os

__all__ = ['configure_sched_fifo', 'apply_thread_priority', 'thread_priority_param',
           'thread_policies', 'MAX_PRIORITY']

MAX_PRIORITY = 99


def _threads(pid='self') -> list:
    try:
        return sorted(int(t) for t in os.listdir(f'/proc/{pid}/task'))
    except OSError:
        return [0]


def configure_sched_fifo(priority: int) -> str | None:
    """SCHED_FIFO at ``priority`` (1-99) for every thread of this process, or SCHED_OTHER
    (nice unchanged) for 0. Returns None when every thread has it, else why not; on a refusal the
    threads already changed are put back, so the process is never left half real-time."""
    priority = int(priority)
    if not 0 <= priority <= MAX_PRIORITY:
        return f'priority {priority} is outside 0-{MAX_PRIORITY}'
    if not hasattr(os, 'sched_setscheduler'):
        return 'this platform has no sched_setscheduler'
    policy = os.SCHED_FIFO if priority else os.SCHED_OTHER
    done = []
    for tid in _threads():
        try:
            before = (os.sched_getscheduler(tid), os.sched_getparam(tid).sched_priority)
            os.sched_setscheduler(tid, policy, os.sched_param(priority))
            done.append((tid, before))
        except ProcessLookupError:
            continue                        # the thread ended meanwhile
        except OSError as exc:
            for t, (pol, prio) in done:
                try:
                    os.sched_setscheduler(t, pol, os.sched_param(prio))
                except OSError:
                    pass
            limit = _rtprio_limit()
            return (f'cannot set SCHED_FIFO priority {priority}: {exc.strerror or exc} '
                    f'(needs root, CAP_SYS_NICE or an rtprio limit >= {priority}; this '
                    f'process has {limit})')
    return None


def _rtprio_limit() -> str:
    try:
        import resource
        soft, _ = resource.getrlimit(resource.RLIMIT_RTPRIO)
        return 'no limit' if soft == resource.RLIM_INFINITY else f'rtprio {soft}'
    except (ImportError, AttributeError, OSError):
        return 'an unknown rtprio limit'


def thread_policies(pid='self') -> dict:
    """{tid: (policy, priority)} of every thread of process ``pid`` (from /proc: fields 41
    and 40 of each thread's stat; policy 1 is SCHED_FIFO, 0 SCHED_OTHER)."""
    out = {}
    for tid in _threads(pid):
        try:
            with open(f'/proc/{pid}/task/{tid}/stat', 'rb') as f:
                fields = f.read().rsplit(b')', 1)[1].split()
        except OSError:
            continue
        out[tid] = (int(fields[38]), int(fields[37]))    # stat fields 41 and 40, 1-based
    return out


def thread_priority_param():
    """The ``thread_priority`` parameter of a live-path node (``nodes.parameters.Param``)."""
    from .parameters import Param
    return Param('thread_priority', 0, "SCHED_FIFO priority (1-99) of the node's threads, "
                 'ahead of every normal process (needs root, CAP_SYS_NICE or an rtprio limit; '
                 'if refused, a warning and normal scheduling); 0 = normal scheduling',
                 read_only=True, range=(0, MAX_PRIORITY))


def apply_thread_priority(node, priority: int) -> None:
    """``configure_sched_fifo`` for a node's process (nothing for 0), logged either way."""
    if not priority:
        return
    why = configure_sched_fifo(priority)
    if why:
        node.get_logger().warning(f'thread_priority {priority}: {why}; running under normal '
                                  'scheduling')
    else:
        node.get_logger().info(f'threads under SCHED_FIFO priority {priority}')

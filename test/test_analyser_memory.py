"""The analyser's memory under a storm of the largest maps it admits (issue 26, point 4).

The analyser, idle after one small answer of each service and robot, runs with the smallest job
bound (``max_job_memory_mb`` 16) and no map contents in its service events
(``max_event_contents_kb`` 0), so the README's bound is its idle RSS + 64 MB + 16 MB. The storm
keeps three requests in flight, the largest maps that bound admits by the README's estimate (400
bytes per grid posture, 1,200 with the Delta's elastic maps, and the transient of one 1,000-posture
chunk computed in the analyser: 2 kB a posture, 10 kB with elastic maps): PUMA 192 x 192 through
/evaluate_workspace and /map_workspace, the Delta's 75 x 75 plane, and a map one step above the
bound, which must be refused naming it. Busy refusals (one such map fills the bound) are retried
until every kind has been answered with its map a few times.

Asserted: the kernel's peak RSS of the analyser during the storm (VmHWM in /proc/<pid>/status,
reset at the idle reading) stays below the bound; after the storm its RSS comes back within
2x the idle RSS (waited for with test/waiting.py: it fails when the RSS stops falling above that).
"""
import numpy as np
import pytest
import rclpy
from action_msgs.msg import GoalStatus

from gravbal_analysis.nodes.client import ActionCaller
from gravbal_msgs.action import MapWorkspace
from gravbal_msgs.srv import EvaluatePosture, EvaluateWorkspace
from waiting import wait_for

NS = '/memory'
MAX_JOB_MB = 16.0
# README: the bound is the idle RSS + 64 MB + max_job_memory_mb + 1,000 x max_event_contents_kb
BASE_MB = 64.0
PUMA = dict(robot='puma560', mechanism='counterweight', lower=[-0.8, 1.9], upper=[0.2, 2.9],
            samples=[192, 192])          # 36,864 x 400 B + 1,000 x 2 kB <= 16 MiB
DELTA = dict(robot='delta', mechanism='pantograph', lower=[-0.7, -0.7, -1.0],
             upper=[0.7, 0.7, -1.0], samples=[75, 75, 1])    # 5,625 x 1.2 kB + 1,000 x 10 kB
TOO_BIG = dict(PUMA, samples=[200, 200])                     # 40,000 x 400 B + 2 MB > 16 MiB
SUCCESSES = 2                  # answered maps of each kind


def status(pid) -> dict:
    """VmRSS and VmHWM of a process, MB."""
    out = {}
    with open(f'/proc/{pid}/status') as f:
        for line in f:
            key = line.split(':')[0]
            if key in ('VmRSS', 'VmHWM'):
                out[key] = int(line.split()[1]) / 1024.0
    return out


@pytest.fixture(scope='module')
def analyser(processes, caller, tmp_path_factory):
    out = tmp_path_factory.mktemp('memory_output')
    proc = processes('gravbal_analysis', 'analyser', ns=NS, params={
        'output_dir': str(out), 'max_job_memory_mb': MAX_JOB_MB, 'max_event_contents_kb': 0.0})
    assert caller.wait(EvaluateWorkspace, f'{NS}/evaluate_workspace', 120.0)
    # one answer of each service path before the idle reading (the first call's imports)
    r = caller.call(EvaluatePosture, f'{NS}/evaluate_posture', 60.0, robot='puma560',
                    mechanism='counterweight', position=[0.0, -0.5, 3.0])
    assert r.success, r.message
    # and of each robot's map: the first Delta map sizes the pantograph over its 61,325-point
    # workspace (eq. 12), a transient of about 75 MB once (README: part of the base)
    for fields in (PUMA, DELTA):
        r = caller.call(EvaluateWorkspace, f'{NS}/evaluate_workspace', 120.0,
                        **dict(fields, samples=[3, 3] + fields['samples'][2:]))
        assert r.success, r.message
    return proc


def reset_peak(pid):
    """VmHWM := VmRSS (Linux: 5 > /proc/<pid>/clear_refs)."""
    with open(f'/proc/{pid}/clear_refs', 'w') as f:
        f.write('5')


class Storm:
    """Three maps in flight; every reply checked and counted by kind."""

    def __init__(self, node, caller, pid):
        self.node, self.caller, self.pid = node, caller, pid
        self.cli = caller.client(EvaluateWorkspace, f'{NS}/evaluate_workspace')
        self.pending = []            # (kind, future or ActionCaller)
        self.ok = {'puma': 0, 'delta': 0, 'action': 0}
        self.busy = 0
        self.refused_too_big = 0
        self.peak_sampled = 0.0
        self.sent = 0

    def send(self, kind):
        self.sent += 1
        if kind == 'action':
            goal = ActionCaller(self.node, MapWorkspace, f'{NS}/map_workspace', PUMA, 60.0)
            self.pending.append((kind, goal))
            return
        req = EvaluateWorkspace.Request()
        for k, v in {'puma': PUMA, 'delta': DELTA, 'too_big': TOO_BIG}[kind].items():
            setattr(req, k, v)
        self.pending.append((kind, self.cli.call_async(req)))

    def collect(self):
        for kind, f in list(self.pending):
            if not f.done():
                continue
            self.pending.remove((kind, f))
            if kind == 'action':
                st, r = f.result(10.0)
                f.destroy()
                ok = st == GoalStatus.STATUS_SUCCEEDED
            else:
                r = f.result()
                ok = r.success
            if kind == 'too_big':
                assert not ok and 'max_job_memory_mb = 16 MB' in r.message, r.message
                self.refused_too_big += 1
            elif ok:
                n = int(np.prod(r.shape))
                assert n == int(np.prod({'delta': DELTA}.get(kind, PUMA)['samples']))
                assert len(r.acceleration_radius) == n
                assert np.all(np.isfinite(r.acceleration_radius))
                self.ok[kind] += 1
            else:
                assert 'busy' in r.message, r.message
                self.busy += 1

    def spin(self):
        rclpy.spin_once(self.node, timeout_sec=0.05)
        self.peak_sampled = max(self.peak_sampled, status(self.pid)['VmRSS'])
        self.collect()
        wanted = [k for k in ('puma', 'delta', 'action') if self.ok[k] < SUCCESSES]
        in_flight = [k for k, _ in self.pending]
        for kind in wanted:
            if len(self.pending) < 3 and in_flight.count(kind) == 0:
                self.send(kind)
                in_flight.append(kind)
        if self.sent % 7 == 0 and 'too_big' not in in_flight and len(self.pending) < 4:
            self.send('too_big')

    def done(self):
        return all(v >= SUCCESSES for v in self.ok.values()) and not self.pending


def test_rss_bounded_during_and_after_a_storm_of_the_largest_maps(ros_node, caller, analyser):
    pid = analyser.pid
    idle = status(pid)['VmRSS']
    bound = idle + BASE_MB + MAX_JOB_MB
    reset_peak(pid)
    assert status(pid)['VmHWM'] < idle + 2.0
    storm = Storm(ros_node, caller, pid)
    wait_for(storm.done, lambda: (dict(storm.ok), storm.busy, storm.refused_too_big),
             what='the storm of maps', spin=storm.spin)
    during = status(pid)
    assert analyser.poll() is None
    assert storm.refused_too_big >= 1
    # RSS after: the replies' and the action results' memory given back (results kept 10 s)
    after = wait_for(lambda: status(pid)['VmRSS'] <= 2.0 * idle,
                     lambda: round(status(pid)['VmRSS']), what='RSS back within 2x idle',
                     poll_s=0.5)
    print(f'\nanalyser RSS: idle {idle:.1f} MB; storm: peak VmHWM {during["VmHWM"]:.1f} MB '
          f'(sampled peak {storm.peak_sampled:.1f}), bound {bound:.1f} MB; after {after} MB; '
          f'{storm.ok} maps, {storm.busy} busy, {storm.refused_too_big} too big')
    assert during['VmHWM'] < bound, (during, bound)
    assert after <= 2.0 * idle

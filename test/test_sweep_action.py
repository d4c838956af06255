"""Long jobs on a real Dask cluster (issue 13): a `dask scheduler` and a `dask worker` started
here on localhost (stopped by PID), the analyser given `dask_scheduler`.

* a /sweep_designs goal of 6 designs (two chunks, the last one partial; the grid's corners, no
  springs and both springs, checked against closed forms) runs there (the scheduler's own task
  records), its feedback grows to the total, the CSV holds every design, and its values equal
  the in-process evaluation of the same designs (to 1e-12); the Pareto indices equal a
  brute-force dominance check;
* a second goal is cancelled: it ends CANCELED and the scheduler has nothing of it left to run;
* /evaluate_posture is answered all the while, while the jobs are still running;
* a 400 x 400 /evaluate_workspace request (8 chunks of 20,000 postures on the worker, a thousand
  times the work of a cheap call) while 20 /evaluate_posture calls: every cheap call is answered
  before the long reply, and the long reply holds the grid (spot-checked against
  /evaluate_posture at its postures);
* /map_workspace (the action form) equals /evaluate_workspace, feedback to the total.

No timing thresholds: what is asserted holds on any machine (order, counts, values).
"""
import itertools
import os
import shutil
import socket
import subprocess
import sys
import time

import numpy as np
import pytest

from action_msgs.msg import GoalStatus
from gravbal_msgs.action import MapWorkspace, SweepDesigns
from gravbal_msgs.srv import EvaluatePosture, EvaluateWorkspace

from gravbal_analysis.analysis import sweep as sw
from gravbal_analysis.analysis.pareto import dominates
from gravbal_analysis.analysis.requests import make_analyzer
from gravbal_analysis.nodes.client import ActionCaller, executable, start_node, stop_process
from waiting import STALL_S, STARTUP_S, cpu_ticks, spinner, wait_for

NS = '/sweeptest'
POSTURE = dict(robot='puma560', mechanism='counterweight', position=[0.0, -0.5, 3.0])


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


def _dask() -> str:
    exe = shutil.which('dask') or os.path.join(os.path.dirname(sys.executable), 'dask')
    assert os.access(exe, os.X_OK), 'the dask command (distributed) is not installed'
    return exe


@pytest.fixture(scope='module')
def cluster(tmp_path_factory):
    """(scheduler address, a dask Client) of a scheduler and one worker process on localhost."""
    from distributed import Client
    port = _free_port()
    addr = f'tcp://127.0.0.1:{port}'
    logs = tmp_path_factory.mktemp('dask')
    procs = [subprocess.Popen([_dask(), 'scheduler', '--host', '127.0.0.1', '--port', str(port),
                               '--no-dashboard'], stdout=open(logs / 'scheduler.log', 'w'),
                              stderr=subprocess.STDOUT)]
    client = None
    try:
        procs.append(subprocess.Popen(
            [_dask(), 'worker', addr, '--nworkers', '1', '--nthreads', '1', '--no-dashboard',
             '--name', 'gravbal-test-worker'], env=dict(os.environ),
            stdout=open(logs / 'worker.log', 'w'), stderr=subprocess.STDOUT))
        client = Client(addr, timeout=f'{STARTUP_S:g}s')      # processes starting up
        client.wait_for_workers(1, timeout=STARTUP_S)
        yield addr, client
    finally:
        if client is not None:
            client.close()
        for p in reversed(procs):
            stop_process(p, timeout=STALL_S)


@pytest.fixture(scope='module')
def analyser(caller, cluster, tmp_path_factory):
    """The analyser on the cluster; stopped (SIGTERM, by PID) before the cluster is."""
    out = tmp_path_factory.mktemp('sweep_out')
    proc = start_node(executable('gravbal_analysis', 'analyser'), env=dict(os.environ), ns=NS,
                      params={'robots': "['puma560']", 'dask_scheduler': cluster[0],
                              'inline_postures': 0, 'chunk_postures': 20000,
                              'output_dir': str(out)})
    try:
        assert caller.wait(EvaluatePosture, f'{NS}/evaluate_posture')
        yield proc, out
        assert proc.poll() is None, 'the analyser died'
    finally:
        assert stop_process(proc, STALL_S) in (0, -15), 'the analyser did not stop on SIGTERM'


def _scheduler_prefixes(client, now: bool = False) -> dict:
    """{task prefix: {state: count}} as the scheduler records them: how many tasks entered each
    state so far, or (``now``) how many are in it now."""
    def states(dask_scheduler=None, now=False):
        return {k: dict(v.states if now else v.state_counts)
                for k, v in dask_scheduler.task_prefixes.items()}
    return client.run_on_scheduler(states, now=now)


REPLY_S = 2 * STALL_S        # one cheap call while the cluster's worker is busy: must answer


def _result(goal):
    """The goal's (status, result), waited for while its feedback moves."""
    wait_for(goal.done, lambda: len(goal.feedback), spin=goal.spin, what='the goal\'s result')
    return goal.result()


def _final_feedback(goal, total):
    wait_for(lambda: goal.feedback and goal.feedback[-1].done == total,
             lambda: len(goal.feedback), spin=goal.spin, startup_s=STALL_S,
             what='the final feedback')


def _posture(caller) -> tuple:
    r = caller.call(EvaluatePosture, f'{NS}/evaluate_posture', REPLY_S, **POSTURE)
    assert r.success, r.message
    return r


def _run_while(caller, goal, done, cheap):
    """Call /evaluate_posture until ``done()``; record (answered while running) per call."""
    while not done():
        r = _posture(caller)
        cheap.append(not done())
        assert r.acceleration_radius_unbalanced > 0
        goal.spin(0.01)


SWEEP = dict(robot='puma560', mechanism='parallelogram',
             parameter_names=['stiffness_fraction_1', 'stiffness_fraction_2', 'lc_1'],
             lower=[0.0, 0.0, 0.15], upper=[1.0, 1.0, 0.45], steps=[3, 2, 1], service_years=3.0,
             output_name='test_sweep')


def test_sweep_goal_runs_on_the_cluster_and_equals_the_inprocess_evaluation(
        ros_node, caller, analyser, cluster):
    before = _scheduler_prefixes(cluster[1]).get('sweep_chunk', {})
    goal = ActionCaller(ros_node, SweepDesigns, f'{NS}/sweep_designs', SWEEP)
    cheap = []
    _run_while(caller, goal, goal.done, cheap)
    status, result = _result(goal)
    assert status == GoalStatus.STATUS_SUCCEEDED, result.message
    assert result.success, result.message
    total = 3 * 2 * 1          # 6 designs: two chunks of 4 (the last one partial)
    # the feedback: non-decreasing, of the right total, up to the total
    _final_feedback(goal, total)
    done = [f.done for f in goal.feedback]
    assert all(f.total == total for f in goal.feedback)
    assert done == sorted(done) and done[-1] == total
    # cheap calls were answered while the sweep ran, before its result
    assert any(cheap), 'no /evaluate_posture answer arrived while the sweep was running'
    # the scheduler ran the sweep's tasks: ceil(6 / 4) = 2 chunks more in its records
    after = _scheduler_prefixes(cluster[1])['sweep_chunk']
    assert after['memory'] - before.get('memory', 0) == 2        # computed on its worker
    assert after.get('erred', 0) == before.get('erred', 0)
    # the CSV: every design of the grid, in order, with its objectives
    names, X, F, notes = sw.read_csv(result.result_path)
    assert names == ('stiffness_fraction_1', 'stiffness_fraction_2', 'lp_1', 'lc_1', 'lp_2',
                     'lc_2')
    grid = list(itertools.product([0.0, 0.5, 1.0], [0.0, 1.0], [0.2], [0.15], [0.2], [0.2]))
    np.testing.assert_array_equal(X, np.array(grid))
    assert notes == [''] * total and np.isfinite(F).all()
    assert os.path.isfile(result.plot_path) and result.plot_path.endswith('.png')
    # the same designs evaluated in this process, one by one
    an = make_analyzer('puma560')
    for i, x in enumerate(X):
        obj, note = sw.evaluate_design(an, 'parallelogram', dict(zip(names, x)), 3.0)
        np.testing.assert_allclose(F[i], obj, rtol=1e-12, atol=1e-12)
    # the Pareto set: brute-force dominance over (rms torque min, MR_w max, life max)
    life = np.where(F[:, 4] < 0, 4.0, F[:, 4])
    C = np.column_stack([F[:, 0], -F[:, 2], -life])
    brute = [i for i in range(total) if not any(dominates(C[j], C[i]) for j in range(total))]
    assert list(result.pareto_indices) == brute
    # physical sense: with both fractions 1 the residual is 0; with both 0 it is the unbalanced
    unbal = an.robot.gravity(sw.sweep_postures(an.robot)[0])      # Pinocchio's g(q)
    rms0 = np.sqrt(np.sum(unbal ** 2) / len(unbal))
    assert F[0, 0] == pytest.approx(rms0, rel=1e-12)
    assert F[-1, 0] < 1e-9 * rms0
    goal.destroy()


def test_cancelled_sweep_ends_canceled_and_leaves_nothing_on_the_cluster(
        ros_node, caller, analyser, cluster):
    fields = dict(SWEEP, steps=[11, 11, 2], output_name='test_cancel')     # 242 designs
    goal = ActionCaller(ros_node, SweepDesigns, f'{NS}/sweep_designs', fields)
    cheap = []
    _run_while(caller, goal, lambda: goal.feedback and goal.feedback[-1].done > 0, cheap)
    assert goal.cancel().return_code == 0                 # accepted
    status, result = _result(goal)
    assert status == GoalStatus.STATUS_CANCELED
    assert not result.success and 'cancelled' in result.message
    assert goal.feedback[-1].done < goal.feedback[-1].total == 242
    # nothing of it is left to run on the cluster (a chunk that was running finishes)
    active = ('waiting', 'queued', 'processing', 'no-worker')

    def idle():
        states = _scheduler_prefixes(cluster[1], now=True).get('sweep_chunk', {})
        return not any(states.get(s, 0) for s in active)

    def calls():
        _posture(caller)
        time.sleep(0.2)
    wait_for(idle, lambda: _scheduler_prefixes(cluster[1], now=True), spin=calls,
             what='the cancelled sweep\'s tasks gone from the scheduler')
    assert not any(cluster[1].processing().values())       # the worker runs nothing
    _posture(caller)
    goal.destroy()


def test_large_workspace_while_cheap_calls(ros_node, caller, analyser, cluster):
    N, A, B = 400, 17, 19           # the grid; strides of the 20 spot-checked grid points
    cli = caller.client(EvaluateWorkspace, f'{NS}/evaluate_workspace')
    assert caller.wait(EvaluateWorkspace, f'{NS}/evaluate_workspace')
    req = EvaluateWorkspace.Request(robot='puma560', mechanism='counterweight',
                                    lower=[-0.8, 1.9], upper=[0.2, 2.9], samples=[N, N])
    fut = cli.call_async(req)
    answered_first = []
    q2s, q3s = np.linspace(-0.8, 0.2, N), np.linspace(1.9, 2.9, N)   # the grid's axes
    qs = [(float(q2s[A * k]), float(q3s[B * k])) for k in range(1, 21)]
    radii = []
    for q2, q3 in qs:                                    # 20 cheap calls
        r = caller.call(EvaluatePosture, f'{NS}/evaluate_posture', REPLY_S, robot='puma560',
                        mechanism='counterweight', position=[0.0, q2, q3])
        assert r.success, r.message
        answered_first.append(not fut.done())
        radii.append((r.acceleration_radius_unbalanced, r.acceleration_radius))
    assert all(answered_first), f'a cheap call waited for the {N} x {N} map'
    # progress: the analyser's CPU time and the chunks the scheduler has computed
    wait_for(fut.done, lambda: (cpu_ticks(analyser[0].pid),
                                _scheduler_prefixes(cluster[1])),
             spin=spinner(ros_node, 0.5), what='the reply to the large map')
    resp = fut.result()
    assert resp.success, resp.message
    assert list(resp.shape) == [N, N]
    r_o = np.asarray(resp.acceleration_radius_unbalanced).reshape(N, N)
    r_e = np.asarray(resp.acceleration_radius).reshape(N, N)
    for k, (ro, ri) in enumerate(radii, 1):             # the cheap calls' postures are grid points
        assert r_o[A * k, B * k] == pytest.approx(ro, rel=1e-9)
        assert r_e[A * k, B * k] == pytest.approx(ri, rel=1e-9)


def test_map_workspace_action_equals_the_service(ros_node, caller, analyser):
    fields = dict(robot='puma560', mechanism='parallelogram', service_years=4.0,
                  lower=[-0.8, 1.9], upper=[0.2, 2.9], samples=[150, 140])
    goal = ActionCaller(ros_node, MapWorkspace, f'{NS}/map_workspace', fields)
    status, result = _result(goal)
    assert status == GoalStatus.STATUS_SUCCEEDED, result.message
    srv = caller.call(EvaluateWorkspace, f'{NS}/evaluate_workspace', STARTUP_S, **fields)
    assert srv.success, srv.message
    assert result.maneuverability_ratio_mean == srv.maneuverability_ratio_mean
    assert result.deterioration_rate_mean == srv.deterioration_rate_mean
    assert list(result.acceleration_radius) == list(srv.acceleration_radius)
    _final_feedback(goal, 150 * 140)
    assert all(f.total == 150 * 140 for f in goal.feedback)
    goal.destroy()

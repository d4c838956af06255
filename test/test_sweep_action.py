"""Long jobs on a real Dask cluster (issue 13): a `dask scheduler` and a `dask worker` started
here on localhost (stopped by PID), the analyser given `dask_scheduler`.

* a /sweep_designs goal runs there (the scheduler's own task records), its feedback grows to
  the total, the CSV holds every design, and its values equal the in-process evaluation of the
  same designs (to 1e-12); the Pareto indices equal a brute-force dominance check;
* a second goal is cancelled: it ends CANCELED and the scheduler has nothing of it left to run;
* /evaluate_posture is answered all the while, while the jobs are still running;
* a 1000 x 1000 /evaluate_workspace request while 20 /evaluate_posture calls: every cheap call is
  answered before the long reply, and the long reply holds the grid (spot-checked against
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
import rclpy

from action_msgs.msg import GoalStatus
from gravbal_msgs.action import MapWorkspace, SweepDesigns
from gravbal_msgs.srv import EvaluatePosture, EvaluateWorkspace

from gravbal_analysis.analysis import sweep as sw
from gravbal_analysis.analysis.pareto import dominates
from gravbal_analysis.analysis.requests import make_analyzer
from gravbal_analysis.nodes.client import ActionCaller, executable, start_node, stop_process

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
        client = Client(addr, timeout='60s')
        client.wait_for_workers(1, timeout=120)
        yield addr, client
    finally:
        if client is not None:
            client.close()
        for p in reversed(procs):
            stop_process(p)


@pytest.fixture(scope='module')
def analyser(caller, cluster, tmp_path_factory):
    """The analyser on the cluster; stopped (SIGTERM, by PID) before the cluster is."""
    out = tmp_path_factory.mktemp('sweep_out')
    proc = start_node(executable('gravbal_analysis', 'analyser'), env=dict(os.environ), ns=NS,
                      params={'robots': "['puma560']", 'dask_scheduler': cluster[0],
                              'inline_postures': 0, 'chunk_postures': 20000,
                              'output_dir': str(out)})
    try:
        assert caller.wait(EvaluatePosture, f'{NS}/evaluate_posture', 60.0)
        yield proc, out
        assert proc.poll() is None, 'the analyser died'
    finally:
        assert stop_process(proc, 30.0) in (0, -15), 'the analyser did not stop on SIGTERM'


def _scheduler_prefixes(client, now: bool = False) -> dict:
    """{task prefix: {state: count}} as the scheduler records them: how many tasks entered each
    state so far, or (``now``) how many are in it now."""
    def states(dask_scheduler=None, now=False):
        return {k: dict(v.states if now else v.state_counts)
                for k, v in dask_scheduler.task_prefixes.items()}
    return client.run_on_scheduler(states, now=now)


def _posture(caller) -> tuple:
    r = caller.call(EvaluatePosture, f'{NS}/evaluate_posture', 60.0, **POSTURE)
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
             lower=[0.0, 0.0, 0.15], upper=[1.0, 1.0, 0.45], steps=[3, 3, 2], service_years=3.0,
             output_name='test_sweep')


def test_sweep_goal_runs_on_the_cluster_and_equals_the_inprocess_evaluation(
        ros_node, caller, analyser, cluster):
    before = _scheduler_prefixes(cluster[1]).get('sweep_chunk', {})
    goal = ActionCaller(ros_node, SweepDesigns, f'{NS}/sweep_designs', SWEEP)
    cheap = []
    _run_while(caller, goal, goal.done, cheap)
    status, result = goal.result()
    assert status == GoalStatus.STATUS_SUCCEEDED, result.message
    assert result.success, result.message
    total = 3 * 3 * 2
    # the feedback: non-decreasing, of the right total, up to the total
    goal.spin_until(lambda: goal.feedback and goal.feedback[-1].done == total, 30.0,
                    'no final feedback')
    done = [f.done for f in goal.feedback]
    assert all(f.total == total for f in goal.feedback)
    assert done == sorted(done) and done[-1] == total
    # cheap calls were answered while the sweep ran, before its result
    assert any(cheap), 'no /evaluate_posture answer arrived while the sweep was running'
    # the scheduler ran the sweep's tasks: ceil(18 / 4) = 5 chunks more in its records
    after = _scheduler_prefixes(cluster[1])['sweep_chunk']
    assert after['memory'] - before.get('memory', 0) == 5        # computed on its worker
    assert after.get('erred', 0) == before.get('erred', 0)
    # the CSV: every design of the grid, in order, with its objectives
    names, X, F, notes = sw.read_csv(result.result_path)
    assert names == ('stiffness_fraction_1', 'stiffness_fraction_2', 'lp_1', 'lc_1', 'lp_2',
                     'lc_2')
    grid = list(itertools.product([0.0, 0.5, 1.0], [0.0, 0.5, 1.0], [0.2], [0.15, 0.45],
                                  [0.2], [0.2]))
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
    status, result = goal.result()
    assert status == GoalStatus.STATUS_CANCELED
    assert not result.success and 'cancelled' in result.message
    assert goal.feedback[-1].done < goal.feedback[-1].total == 242
    # nothing of it is left to run on the cluster (a chunk that was running finishes)
    active = ('waiting', 'queued', 'processing', 'no-worker')

    def idle():
        states = _scheduler_prefixes(cluster[1], now=True).get('sweep_chunk', {})
        return not any(states.get(s, 0) for s in active)
    deadline = time.monotonic() + 120
    while not idle():
        assert time.monotonic() < deadline, _scheduler_prefixes(cluster[1], now=True)
        _posture(caller)
        time.sleep(0.2)
    assert not any(cluster[1].processing().values())       # the worker runs nothing
    _posture(caller)
    goal.destroy()


def test_large_workspace_while_cheap_calls(ros_node, caller, analyser):
    cli = caller.client(EvaluateWorkspace, f'{NS}/evaluate_workspace')
    assert caller.wait(EvaluateWorkspace, f'{NS}/evaluate_workspace', 30.0)
    req = EvaluateWorkspace.Request(robot='puma560', mechanism='counterweight',
                                    lower=[-0.8, 1.9], upper=[0.2, 2.9], samples=[1000, 1000])
    fut = cli.call_async(req)
    answered_first = []
    q2s, q3s = np.linspace(-0.8, 0.2, 1000), np.linspace(1.9, 2.9, 1000)   # the grid's axes
    qs = [(float(q2s[37 * k]), float(q3s[47 * k])) for k in range(1, 21)]
    radii = []
    for q2, q3 in qs:                                    # 20 cheap calls
        r = caller.call(EvaluatePosture, f'{NS}/evaluate_posture', 60.0, robot='puma560',
                        mechanism='counterweight', position=[0.0, q2, q3])
        assert r.success, r.message
        answered_first.append(not fut.done())
        radii.append((r.acceleration_radius_unbalanced, r.acceleration_radius))
    assert all(answered_first), 'a cheap call waited for the 1000 x 1000 map'
    deadline = time.monotonic() + 900
    while not fut.done():
        assert time.monotonic() < deadline, 'no reply to the 1000 x 1000 map'
        rclpy.spin_once(ros_node, timeout_sec=0.05)
    resp = fut.result()
    assert resp.success, resp.message
    assert list(resp.shape) == [1000, 1000]
    r_o = np.asarray(resp.acceleration_radius_unbalanced).reshape(1000, 1000)
    r_e = np.asarray(resp.acceleration_radius).reshape(1000, 1000)
    for k, (ro, ri) in enumerate(radii, 1):             # the cheap calls' postures are grid points
        assert r_o[37 * k, 47 * k] == pytest.approx(ro, rel=1e-9)
        assert r_e[37 * k, 47 * k] == pytest.approx(ri, rel=1e-9)


def test_map_workspace_action_equals_the_service(ros_node, caller, analyser):
    fields = dict(robot='puma560', mechanism='parallelogram', service_years=4.0,
                  lower=[-0.8, 1.9], upper=[0.2, 2.9], samples=[150, 140])
    goal = ActionCaller(ros_node, MapWorkspace, f'{NS}/map_workspace', fields)
    status, result = goal.result()
    assert status == GoalStatus.STATUS_SUCCEEDED, result.message
    srv = caller.call(EvaluateWorkspace, f'{NS}/evaluate_workspace', 300.0, **fields)
    assert srv.success, srv.message
    assert result.maneuverability_ratio_mean == srv.maneuverability_ratio_mean
    assert result.deterioration_rate_mean == srv.deterioration_rate_mean
    assert list(result.acceleration_radius) == list(srv.acceleration_radius)
    goal.spin_until(lambda: goal.feedback and goal.feedback[-1].done == 150 * 140, 30.0,
                    'no final feedback')
    assert all(f.total == 150 * 140 for f in goal.feedback)
    goal.destroy()

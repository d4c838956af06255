"""The analyser's actions (issue 13): /sweep_designs (gravbal_msgs/action/SweepDesigns) and
/map_workspace (gravbal_msgs/action/MapWorkspace, the action form of /evaluate_workspace).

Each goal runs in its own thread of the analyser's MultiThreadedExecutor (its reentrant
callback group) and waits for its job on the engine, publishing feedback every 0.5 s (done and
total work items; the sweep's best design so far and the size of its Pareto set). A cancel
request cancels the job's tasks on the cluster and the goal ends CANCELED. Every refusal is a
result with success=false and the reason (the goal ends ABORTED); the node keeps serving.
"""
from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
from rclpy.action import ActionServer, CancelResponse, GoalResponse

from gravbal_msgs.action import MapWorkspace, SweepDesigns
from gravbal_msgs.srv import EvaluateWorkspace

from ..analysis import sweep as sw
from ..analysis.engine import JobCancelled
from ..core.errors import RequestError, echo

__all__ = ['RESULT_TIMEOUT', 'serve_actions', 'sweep_path']

#: s a goal's result is kept after the goal ends (rclpy's default, 900 s, kept a 10^6-posture
#: map's 16 MB for 15 minutes): a client asks for it with get_result when its goal is accepted
RESULT_TIMEOUT = 10

_NAME = set('abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-.')


def sweep_path(output_dir: str, name: str, robot: str, mechanism: str) -> Path:
    """output_dir/sweeps/<name>.csv; ``name`` (letters, digits, _ - .; at most 100) or one made
    of robot, mechanism and the time."""
    if name:
        if len(name) > 100 or not set(name) <= _NAME or name.startswith('.'):
            raise RequestError(f'output_name {echo(name)}: at most 100 letters, digits, _ - . '
                               '(not starting with .)')
        stem = name[:-4] if name.endswith('.csv') else name
    else:
        stem = f'{robot}_{mechanism}_{time.strftime("%Y%m%d-%H%M%S")}_{time.time_ns() % 10**6}'
    return (Path(output_dir) / 'sweeps' / f'{stem}.csv').resolve()


def serve_actions(node) -> list:
    """Create the two action servers on ``node`` (an AnalyserNode)."""
    def accept(goal_request):
        return GoalResponse.ACCEPT

    def cancel(goal_handle):
        return CancelResponse.ACCEPT

    def ended(run):
        def execute(goal_handle):
            try:
                return run(node, goal_handle)
            finally:
                node.long_job_ended()
        return execute
    return [ActionServer(node, SweepDesigns, 'sweep_designs', ended(_sweep),
                         goal_callback=accept, cancel_callback=cancel,
                         callback_group=node.long_group, result_timeout=RESULT_TIMEOUT),
            ActionServer(node, MapWorkspace, 'map_workspace', ended(_map),
                         goal_callback=accept, cancel_callback=cancel,
                         callback_group=node.long_group, result_timeout=RESULT_TIMEOUT)]


def _end(goal_handle, result, message, cancelled=False):
    result.success, result.message = False, message
    if cancelled:
        goal_handle.canceled()
    else:
        goal_handle.abort()
    return result


def _sweep(node, goal_handle):
    g = goal_handle.request
    result = SweepDesigns.Result()
    try:
        spec, cols, designs = node.jobs.sweep_plan(
            node.analyzers, g.robot, g.mechanism, list(g.parameter_names), list(g.lower),
            list(g.upper), list(g.steps), g.service_years, g.torque_bound)
        path = sweep_path(node.output_dir, g.output_name, g.robot, g.mechanism)
        total = len(designs)
        with node.jobs.admit(f'a sweep of {total} designs', 64.0 * total * (len(cols) + 16)):
            job = node.jobs.sweep_job(spec, designs)
            node.get_logger().info(f'sweep of {total} {g.robot} {g.mechanism} designs on '
                                   f'{node.engine.describe()}')

            def watch(job):
                if goal_handle.is_cancel_requested or not goal_handle.is_active:
                    return False
                F, _ = sw.collect([r for _, r in job.partial()], total)
                goal_handle.publish_feedback(_sweep_feedback(job, F, cols, designs, spec.years))
                return True
            F, notes = sw.collect(node.jobs.wait(job, watch), total)
    except JobCancelled as exc:
        return _end(goal_handle, result, f'cancelled: {exc}', cancelled=True)
    except RequestError as exc:
        return _end(goal_handle, result, str(exc))
    except Exception as exc:  # noqa: BLE001 - a goal never kills the node
        node.get_logger().error(f'SweepDesigns failed: {echo(exc, 300)}')
        return _end(goal_handle, result, f'internal error: {echo(str(exc), 300)}')
    try:
        sw.write_csv(path, cols, designs, F, notes)
        front = sw.pareto_set(F, spec.years)
        plot = sw.plot_front(path.with_suffix('.png'), F, front, spec.years,
                             f'{g.robot} {g.mechanism}: {total} designs')
    except OSError as exc:
        return _end(goal_handle, result, f'cannot write the sweep to {path}: '
                                         f'{exc.strerror or exc}')
    best = sw.best_design(F, spec.years)
    failed = sum(1 for n in notes if n)
    result.success = True
    result.result_path, result.plot_path = str(path), str(plot)
    result.objective_names = list(sw.OBJECTIVES)
    result.pareto_indices = [int(i) for i in front]
    result.message = (f'{total} designs ({failed} refused, see the note column); Pareto set: '
                      f'{len(front)} designs; best: {_describe(cols, designs, F, best)}')
    goal_handle.succeed()
    return result


def _describe(cols, designs, F, i) -> str:
    if i is None:
        return 'none'
    params = ', '.join(f'{n} = {v:.4g}' for n, v in zip(cols, designs[i]))
    obj = ', '.join(f'{n} = {v:.4g}' for n, v in zip(sw.OBJECTIVES, F[i]) if not math.isnan(v))
    return f'#{i} ({params}): {obj}'


def _sweep_feedback(job, F, cols, designs, years):
    fb = SweepDesigns.Feedback()
    fb.done, fb.total = int(job.done), int(job.total)
    fb.best_parameter_names = list(cols)
    best = sw.best_design(F, years)
    if best is not None:
        fb.best_index = best
        fb.best_parameters = [float(v) for v in designs[best]]
        fb.best_objectives = [float(v) for v in F[best]]
        done = ~np.isnan(F[:, 0])
        fb.pareto_size = int(len(sw.pareto_set(F[done], years)))
    return fb


def _map(node, goal_handle):
    """The /evaluate_workspace service's own fill function, with a progress watch."""
    g = goal_handle.request
    req = EvaluateWorkspace.Request()
    for name in ('robot', 'mechanism', 'service_years', 'torque_bound', 'lower', 'upper',
                 'samples', 'plot_path'):
        setattr(req, name, getattr(g, name))
    state = {'cancelled': False}

    def watch(job):
        if goal_handle.is_cancel_requested or not goal_handle.is_active:
            state['cancelled'] = True
            return False
        fb = MapWorkspace.Feedback()
        fb.done, fb.total = int(job.done), int(job.total)
        goal_handle.publish_feedback(fb)
        return True
    node._watch.fn = watch
    try:
        resp = node.on_evaluate_workspace(req, EvaluateWorkspace.Response())
    finally:
        node._watch.fn = None
    result = MapWorkspace.Result()
    if state['cancelled'] or goal_handle.is_cancel_requested:
        return _end(goal_handle, result, resp.message or 'cancelled', cancelled=True)
    if not resp.success:
        return _end(goal_handle, result, resp.message)
    for name in ('success', 'message', 'maneuverability_ratio_mean', 'deterioration_rate_mean',
                 'acceleration_radius', 'acceleration_radius_unbalanced', 'shape'):
        setattr(result, name, getattr(resp, name))
    goal_handle.succeed()
    return result

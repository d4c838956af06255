"""The gravbal suite for a full ROS 2 Jazzy install: the twin of ``gravbal up``.

    ros2 launch gravbal_analysis gravbal.launch.py [params_file:=FILE] [output_dir:=DIR] \\
        [log_dir:=DIR]

What starts, with which parameters, how the simulators are started and in which order the nodes
stop all come from ``gravbal_analysis.cli.bringup.bring_up``, the function ``gravbal up`` runs
(tested there; ros2 launch is not available from PyPI, so this file's own wiring is tested by
parsing it and against stand-ins of the launch API):

* every node of the parameter file (one ``/<namespace>/<node>:`` section each) with the file's
  parameters and the bring-up's overrides: the simulators held (``autostart: false``), the
  recorder's ``bag_name``; ``output_dir:=DIR`` sets the recorders' and the analysers'
  ``output_dir`` (only when given), ``log_dir:=DIR`` sends each node's output to
  ``DIR/<namespace>_<node>.log``;
* ``gravbal start`` beside them runs ``up``'s start step (every recorded publisher matched,
  then each simulator's ``~/start``) and, when the launch ends, ``up``'s stop: producers first,
  each group waited for, the recorder last.

Stop it with Ctrl-C (or SIGINT to ros2 launch). Every process runs in a session of its own
(``setsid``), so the terminal's SIGINT reaches ros2 launch only; its shutdown sends SIGINT to
``gravbal start`` (also when launch thinks the terminal did), which stops the nodes in order,
and only arms the nodes' escalation timers, longer than the ordered stop may take
(``sigterm_timeout``). SIGTERM to ros2 launch makes it exit without stopping its processes
(upstream behaviour); ``gravbal start`` then gets SIGTERM from the kernel (it asked for it when
its parent dies) and stops the nodes in order itself.
"""
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction, RegisterEventHandler, Shutdown
from launch.event_handlers import OnProcessExit, OnProcessStart
from launch_ros.actions import Node

from gravbal_analysis.cli.bringup import bring_up, default_params_file

START_MARGIN = 30.0     # s gravbal start may take beyond the nodes' ordered stop


class GravbalNode(Node):
    """A node of the suite. While ``gravbal start`` runs it stops the nodes in order, and the
    launch's shutdown only arms the node's escalation timers; once ``gravbal start`` has ended
    (or if it never ran) the shutdown signals the node itself, as upstream launch does (also
    after Ctrl-C: the terminal's SIGINT does not reach a node in a session of its own)."""

    def __init__(self, start_running, **kwargs):
        super().__init__(**kwargs)
        self.__start_running = start_running

    def _shutdown_process(self, context, *, send_sigint):
        return super()._shutdown_process(context, send_sigint=not self.__start_running())


class GravbalStart(Node):
    """``gravbal start``: the launch's shutdown always sends it SIGINT. Upstream launch sends
    none after a SIGINT of its own, assuming the terminal's SIGINT reached its processes; in a
    session of its own, ``gravbal start`` gets the terminal's SIGINT from launch alone (one
    signal: a second one would cut the ordered stop short)."""

    def _shutdown_process(self, context, *, send_sigint):
        return super()._shutdown_process(context, send_sigint=True)


def _bring_up(context):
    cfg = context.launch_configurations
    params_file, output_dir, log_dir = (cfg.get(k, '') for k in
                                        ('params_file', 'output_dir', 'log_dir'))
    plan = bring_up(params_file or None, output_dir or None, log_dir or None)
    state = {'running': False}
    arguments = ['start', '--params', str(plan.params_file), '--bag-name', plan.bag_name]
    if output_dir:
        arguments += ['--output-dir', output_dir]
    if log_dir:
        arguments += ['--log-dir', log_dir]
    start = GravbalStart(package='gravbal_analysis', executable='gravbal', name='gravbal_start',
                         exec_name='gravbal_start', arguments=arguments, prefix='setsid',
                         output='screen',
                         sigterm_timeout=str(plan.stop_budget() + START_MARGIN),
                         on_exit=Shutdown(reason='gravbal start ended'))
    nodes = [GravbalNode(lambda: state['running'],
                         package=n.package, executable=n.executable, namespace=n.namespace,
                         name=n.name, exec_name=n.fqn.strip('/').replace('/', '_'),
                         parameters=[n.params_file] + ([dict(n.overrides)] if n.overrides
                                                       else []),
                         prefix=n.launch_prefix(), output='screen',
                         sigterm_timeout=str(plan.stop_budget()))
             for n in plan.nodes]

    def started(event, context):
        state['running'] = True

    def ended(event, context):
        state['running'] = False
    return [RegisterEventHandler(OnProcessStart(target_action=start, on_start=started)),
            RegisterEventHandler(OnProcessExit(target_action=start, on_exit=ended)),
            *nodes, start]


def generate_launch_description():
    return LaunchDescription([
        DeclareLaunchArgument('params_file', default_value=str(default_params_file()),
                              description='the nodes and their parameters (config/gravbal.yaml)'),
        DeclareLaunchArgument('output_dir', default_value='',
                              description="the recorder's bag and the analyser's plots go there "
                              "(default: each node's output_dir in params_file)"),
        DeclareLaunchArgument('log_dir', default_value='',
                              description="each node's output to <log_dir>/<namespace>_<node>.log "
                              '(default: the screen)'),
        OpaqueFunction(function=_bring_up),
    ])

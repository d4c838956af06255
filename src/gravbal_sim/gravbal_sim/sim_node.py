"""The joint-state simulator node: one robot following a named trajectory.

Publishes sensor_msgs/JointState (names, position, velocity, effort = the unbalanced robot's
inverse-dynamics torque) at ``rate`` Hz. Sample k of a run is the trajectory at k / rate
(``source.JointStateSource.table``: a whole cycle computed in one batch when the node starts or
its trajectory changes) and is stamped t0 + k / rate, t0 the node clock at the run's start. A
thread of the node publishes each sample, pre-serialised (``gravbal_analysis.live.cdr``), when
the monotonic clock reaches its time: the rate comes from the clock and does not drift, and a
thread that was held up publishes the samples it owes at once (with a throttled warning when
that exceeds 50 ms). The executor only serves the services and parameters.

Parameters (``PARAMETERS``; trajectory, speed_level, rate, loop and wait_for_subscribers can
change at run time: a change that does not validate is refused with the reason, an accepted one
restarts a running trajectory from its start; the others are read-only).

Services: ~/start (std_srvs/Trigger): (re)start the trajectory from its beginning; ~/stop: stop
publishing. Both replies say how many messages were published so far.

With ``thread_priority`` > 0 the node's threads run under SCHED_FIFO
(``gravbal_analysis.nodes.scheduling``; ``gravbal up`` sets it above the balancers'), so samples
go out on time whatever else the machine runs.

On SIGINT/SIGTERM the node stops publishing and waits until its subscribers have acknowledged
every message it published (at most ``stop_timeout``) before it exits (``runtime.run_node``).
"""
from __future__ import annotations

import json
import math
import resource
import struct
import sys
import threading
import time

from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from gravbal_analysis.live.cdr import ENCAPSULATION, encode_joint_states
from gravbal_analysis.nodes.parameters import Param, Parameters
from gravbal_analysis.nodes.runtime import run_node
from gravbal_analysis.nodes.scheduling import apply_thread_priority, thread_priority_param
from gravbal_analysis.robots.loader import load_robot

from .source import MAX_RATE, default_trajectory, make_source

__all__ = ['SimNode', 'main', 'PARAMETERS']

LATE_WARNING = 0.05      # s: warn when the thread owes more than this much of the stream
_RESTART = ('trajectory', 'speed_level', 'rate', 'loop')

PARAMETERS = [
    Param('robot', 'puma560', "robot description: a name of gravbal_analysis' data/ or a file "
          'path', read_only=True),
    Param('trajectory', '', "trajectory name in the trajectory data; '' = the robot's first"),
    Param('speed_level', '', "Cartesian trajectories: a speed level; '' = the trajectory's"),
    Param('rate', MAX_RATE, 'publishing rate', unit='Hz', range=(0.01, MAX_RATE)),
    Param('loop', True, 'repeat the trajectory; false: one shot, then stop publishing'),
    Param('wait_for_subscribers', 0, "once started, hold the trajectory's start until the "
          'publisher has this many matched subscribers', range=(0, 1000)),
    Param('autostart', True, 'start publishing at once; otherwise on ~/start', read_only=True),
    Param('topic', '', "JointState output; '' = /<robot>/joint_states", read_only=True),
    Param('frame_id', '', 'header frame_id of the JointStates', read_only=True),
    Param('qos_depth', 10000, 'reliable keep-last depth of the publisher', read_only=True,
          range=(1, 10_000_000)),
    Param('trajectories_file', '', "trajectory data; '' = the package's data/trajectories.yaml",
          read_only=True),
    Param('stop_timeout', 60.0, 'at a stop, the longest wait for the subscribers to acknowledge '
          'every published state', unit='s', read_only=True, range=(0.0, 3600.0)),
    Param('stats_path', '', 'write {"published": N, ...} as JSON there on shutdown',
          read_only=True),
    thread_priority_param(),
]


class SimNode(Node):

    def __init__(self, **kwargs):
        super().__init__('sim', **kwargs)
        self.params = p = Parameters(self, PARAMETERS, self._prepare)
        self.robot = load_robot(p['robot'])
        self.topic = p['topic'] or f'/{self.robot.name}/joint_states'
        self.names = list(self.robot.joint_names)
        self.stop_timeout = p['stop_timeout']
        self._lock = threading.Lock()
        self._wake = threading.Event()
        self._quit = threading.Event()
        self.published = 0
        self.running = self.waiting = False
        self.k = 0
        self.t0 = self.t0_ns = None
        self.late_max = 0.0
        self.stamps = []                   # first and last stamp of the run (ns)
        self.run_published = 0
        self._install(self._build(p.values))
        qos = QoSProfile(depth=p['qos_depth'], reliability=ReliabilityPolicy.RELIABLE)
        self.pub = self.create_publisher(JointState, self.topic, qos)
        self.create_service(Trigger, '~/start', self.on_start)
        self.create_service(Trigger, '~/stop', self.on_stop)
        if p['autostart']:
            self.start()
        # last: loading the robot and computing the trajectory ran under normal scheduling
        apply_thread_priority(self, p['thread_priority'])
        self.thread = threading.Thread(target=self._run, name='publish', daemon=True)
        self.thread.start()

    # -- configuration --------------------------------------------------------------------------
    def _build(self, values):
        """(source, table, messages without stamp) of a configuration; ValueError if invalid."""
        name = values['trajectory'] or default_trajectory(self.robot.name,
                                                          values['trajectories_file'])
        source = make_source(self.robot, name, values['speed_level'], values['loop'],
                             values['trajectories_file'])
        table = source.table(values['rate'])
        bodies = encode_joint_states(self.names, self.params['frame_id'], table.position,
                                     table.velocity, table.effort)
        return source, table, bodies

    def _install(self, built):
        self.source, self.table, self.bodies = built
        self.rate = self.table.rate
        t = self.source.trajectory
        self.get_logger().info(
            f'{self.robot.name}: {t.name} ({t.duration:.2f} s, {len(self.table)} samples, '
            f'{"loop" if self.source.loop else "one shot"}) on {self.topic} at {self.rate:g} Hz')

    def _prepare(self, changes, values):
        if not set(changes) & set(_RESTART):
            return None
        try:
            built = self._build(values)
        except (ValueError, KeyError, TypeError) as exc:
            raise ValueError(str(exc)[:500]) from exc

        def apply():
            with self._lock:
                self._install(built)
                if self.running:
                    self._restart()
            self._wake.set()
        return apply

    # -- publishing -----------------------------------------------------------------------------
    def start(self):
        with self._lock:
            self.running = True
            self._restart()
        self._wake.set()

    def _restart(self):
        self.waiting, self.k, self.run_published, self.stamps = True, 0, 0, []

    def _run(self):
        while not self._quit.is_set():
            self._wake.clear()
            with self._lock:
                delay = self._step()
            self._wake.wait(delay)

    def _step(self) -> float:
        """Publish what is due; returns the time until the next sample (s)."""
        if not self.running:
            return 0.5
        if self.waiting:
            if self.pub.get_subscription_count() < self.params['wait_for_subscribers']:
                return 0.01
            self.waiting = False
            self.t0, self.t0_ns = time.monotonic(), self.get_clock().now().nanoseconds
        now = time.monotonic()
        due = math.floor((now - self.t0) * self.rate) + 1
        K = len(self.table)
        if not self.table.loop:
            due = min(due, K)
        pack, publish, bodies = struct.Struct('<iI').pack, self.pub.publish, self.bodies
        late = (due - self.k - 1) / self.rate
        while self.k < due:
            k = self.k
            ns = self.t0_ns + round(k * 1e9 / self.rate)
            publish(ENCAPSULATION + pack(ns // 1_000_000_000, ns % 1_000_000_000)
                    + bodies[k % K])
            self.k += 1
            self.published += 1
            self.run_published += 1
            if not self.stamps:
                self.stamps = [ns, ns]
            self.stamps[1] = ns
        if late > self.late_max:
            self.late_max = late
        if late > LATE_WARNING:
            self.get_logger().warning(f'{late * 1e3:.0f} ms behind the clock: published '
                                      f'{int(late * self.rate) + 1} states at once',
                                      throttle_duration_sec=5.0)
        if not self.table.loop and self.k >= K:
            self.running = False
            self.get_logger().info(f'trajectory done after {self.published} messages')
            return 0.5
        return max(0.0, self.t0 + self.k / self.rate - time.monotonic())

    # -- services -------------------------------------------------------------------------------
    def on_start(self, req, resp):
        self.start()
        resp.success, resp.message = True, f'started; published {self.published} messages'
        return resp

    def on_stop(self, req, resp):
        with self._lock:
            was = self.running
            self.running = self.waiting = False
            n = self.published
        resp.success = True
        resp.message = f'{"stopped" if was else "not running"}; published {n} messages'
        return resp

    # -- stop -----------------------------------------------------------------------------------
    def begin_stop(self):
        with self._lock:
            self.running = self.waiting = False
        self._quit.set()
        self._wake.set()

    def stop_done(self) -> bool:
        return self.pub.wait_for_all_acked(Duration(nanoseconds=50_000_000))

    def destroy_node(self):
        self._quit.set()
        self._wake.set()
        self.thread.join(timeout=5.0)
        if self.params['stats_path']:
            span = (self.stamps[1] - self.stamps[0]) * 1e-9 if self.stamps else 0.0
            ru = resource.getrusage(resource.RUSAGE_SELF)
            with open(self.params['stats_path'], 'w', encoding='utf-8') as f:
                json.dump({'topic': self.topic, 'published': self.published,
                           'run_published': self.run_published, 'stamp_span_s': span,
                           'late_max_ms': self.late_max * 1e3,
                           'cpu_s': ru.ru_utime + ru.ru_stime}, f)
        self.get_logger().info(f'published {self.published} messages')
        return super().destroy_node()


def main(args=None):
    return run_node(SimNode, args)


if __name__ == '__main__':
    sys.exit(main())

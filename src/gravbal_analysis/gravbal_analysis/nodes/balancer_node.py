"""The balancer node: a gravbal_msgs/BalanceTorque on /balance_torque for every JointState.

For each JointState of its robot it publishes the gravity, compensation and residual torques of
the configured mechanism (``live.stream.BalanceStream``): with velocity and effort in the message,
the residual is the balanced robot's full inverse dynamics for the motion (qdd from the effort by
the unbalanced robot's forward dynamics); otherwise the standing residual. The header is the
JointState's.

Parameters (declared with defaults; robot, mechanism, design and acceleration can be changed at
run time through the parameter service, and a change that does not validate is refused; a robot
whose mechanisms differ needs robot and mechanism set together, with set_parameters_atomically,
or mechanism 'none' first):
  robot (string, 'puma560')          robot description name, YAML or URDF path, or a topic
                                     ('/robot_description'): the URDF published there
  mechanism (string, 'parallelogram') none | counterweight | parallelogram (| pantograph: Delta)
  design (string, 'physical')        physical | thesis
  acceleration (string, 'effort')    effort | none (see live.stream.ACCELERATION_SOURCES)
  topic (string, '')                 input; '' = /<robot>/joint_states (follows robot changes)
  output_topic (string, '/balance_torque')
  qos_depth (int, 1000)              reliable, keep-last depth of both ends
  warn_period (double, 5.0)          s between warnings about skipped (malformed) states
  stats_path (string, '')            write counts and processing-time percentiles as JSON there
                                     on shutdown

A malformed JointState (arrays of different lengths, joint names that are not the robot's,
non-finite values) is skipped with a throttled warning; nothing is published for it.
"""
from __future__ import annotations

import json
import sys
import time
from collections import deque

import numpy as np
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

from gravbal_msgs.msg import BalanceTorque

from ..live.joint_state import MalformedState
from ..live.stream import BalanceStream
from .robot_description import load_robot
from .runtime import run_node

__all__ = ['BalancerNode', 'main']

_RUNTIME = ('robot', 'mechanism', 'design', 'acceleration')


class BalancerNode(Node):

    def __init__(self, **kwargs):
        super().__init__('balancer', **kwargs)
        ro = ParameterDescriptor(read_only=True)
        for name, default in (('robot', 'puma560'), ('mechanism', 'parallelogram'),
                              ('design', 'physical'), ('acceleration', 'effort')):
            self.declare_parameter(name, default)
        for name, default in (('topic', ''), ('output_topic', '/balance_torque'),
                              ('qos_depth', 1000), ('warn_period', 5.0), ('stats_path', '')):
            self.declare_parameter(name, default, ro)
        cfg = {k: self.get_parameter(k).value for k in _RUNTIME}
        self.stream = self._make_stream(cfg)
        self.topic_param = self.get_parameter('topic').value
        self.warn_period = float(self.get_parameter('warn_period').value)
        self.stats_path = self.get_parameter('stats_path').value
        self.qos = QoSProfile(depth=int(self.get_parameter('qos_depth').value),
                              reliability=ReliabilityPolicy.RELIABLE)
        self.pub = self.create_publisher(BalanceTorque, self.get_parameter('output_topic').value,
                                         self.qos)
        self.sub = None
        self._subscribe()
        self.received = self.published = self.skipped = 0
        self.times = deque(maxlen=200_000)   # s per processed message, the latest
        self._pending = None
        self.add_on_set_parameters_callback(self.on_set_parameters)
        self.add_post_set_parameters_callback(self.on_parameters_set)

    # -- configuration --------------------------------------------------------------------------
    @staticmethod
    def _make_stream(cfg, robot=None):
        if robot is None or cfg['robot'] not in (robot.name, robot.source):
            robot = load_robot(cfg['robot'])
        return BalanceStream(robot, cfg['mechanism'], cfg['acceleration'], cfg['design'])

    def _subscribe(self):
        topic = self.topic_param or f'/{self.stream.robot.name}/joint_states'
        if self.sub is not None:
            if self.sub.topic_name == topic:
                return
            self.destroy_subscription(self.sub)
        self.sub = self.create_subscription(JointState, topic, self.on_joint_state, self.qos)
        s = self.stream
        self.get_logger().info(f'{s.robot.name}/{s.mechanism} ({s.design}, acceleration '
                               f'from {s.acceleration}): {topic} -> {self.pub.topic_name}')

    def on_set_parameters(self, params):
        changes = {p.name: p.value for p in params if p.name in _RUNTIME}
        if not changes:
            return SetParametersResult(successful=True)
        s = self.stream
        cfg = dict(robot=s.robot.name, mechanism=s.mechanism, design=s.design,
                   acceleration=s.acceleration)
        cfg.update(changes)
        try:
            self._pending = self._make_stream(cfg, s.robot)
        except (ValueError, TypeError, FileNotFoundError) as exc:
            reason = str(exc)
            if 'robot' in changes and 'mechanism' not in changes and 'mechanism' in reason:
                reason += ('; set robot and mechanism together (set_parameters_atomically), or '
                           'set mechanism none first')
            return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    def on_parameters_set(self, params):
        if self._pending is not None:
            self.stream, self._pending = self._pending, None
            self._subscribe()

    # -- the stream -----------------------------------------------------------------------------
    def on_joint_state(self, msg):
        t0 = time.perf_counter()
        self.received += 1
        try:
            q, s = self.stream.evaluate(msg.name, msg.position, msg.velocity, msg.effort)
        except MalformedState as exc:
            self.skipped += 1
            self.get_logger().warning(f'skipping a JointState ({self.skipped} so far): {exc}',
                                      throttle_duration_sec=self.warn_period)
            return
        out = BalanceTorque()
        out.header = msg.header
        out.robot, out.mechanism = self.stream.robot.name, self.stream.mechanism
        out.joint_names = list(self.stream.robot.joint_names)
        out.position = q.tolist()
        out.gravity_torque = s.gravity.tolist()
        out.compensation_torque = s.compensation.tolist()
        out.residual_torque = s.residual.tolist()
        out.compensation_force.x, out.compensation_force.y, out.compensation_force.z = (
            float(f) for f in s.force)
        self.pub.publish(out)
        self.published += 1
        self.times.append(time.perf_counter() - t0)

    def stats(self) -> dict:
        t = np.array(self.times) * 1e3
        pct = (lambda p: float(np.percentile(t, p))) if t.size else (lambda p: None)
        return {'received': self.received, 'published': self.published, 'skipped': self.skipped,
                'processing_ms': {'p50': pct(50), 'p99': pct(99), 'max': pct(100)}}

    def destroy_node(self):
        st = self.stats()
        self.get_logger().info(f'received {st["received"]}, published {st["published"]}, '
                               f'skipped {st["skipped"]}')
        if self.stats_path:
            with open(self.stats_path, 'w', encoding='utf-8') as f:
                json.dump(st, f)
        return super().destroy_node()


def main(args=None):
    return run_node(BalancerNode, args)


if __name__ == '__main__':
    sys.exit(main())

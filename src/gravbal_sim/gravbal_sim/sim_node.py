"""The joint-state simulator node: one robot following a named trajectory.

Publishes sensor_msgs/JointState (names, position, velocity, effort = the unbalanced robot's
inverse-dynamics torque) at ``rate`` Hz, stamped from the node clock.

Parameters (declared with defaults):
  robot (string, 'puma560')        robot description name
  trajectory (string, '')          name in the trajectory data; '' = the robot's first one
  speed_level (string, '')         Cartesian trajectories: a speed level; '' = the trajectory's
  rate (double, 1000.0)            Hz, 0 < rate <= 1000
  loop (bool, true)                repeat the trajectory; false: one shot, then stop publishing
  autostart (bool, true)           start publishing at once; otherwise on ~/start
  wait_for_subscribers (int, 0)    once started, hold the trajectory's start until the publisher
                                   has this many subscribers
  topic (string, '')               '' = /<robot>/joint_states
  qos_depth (int, 1000)            reliable, keep-last depth of the publisher
  trajectories_file (string, '')   '' = the package's data/trajectories.yaml
  stats_path (string, '')          write {"published": N, ...} as JSON there on shutdown

Services: ~/start (std_srvs/Trigger): (re)start the trajectory from its beginning; ~/stop: stop
publishing. Both replies say how many messages were published so far.
"""
from __future__ import annotations

import json
import sys

from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from gravbal_analysis.robots.loader import load_robot
from gravbal_analysis.nodes.runtime import run_node

from .source import MAX_RATE, default_trajectory, make_source

__all__ = ['SimNode', 'main']


class SimNode(Node):

    def __init__(self, **kwargs):
        super().__init__('sim', **kwargs)
        p = {name: self.declare_parameter(name, default).value for name, default in (
            ('robot', 'puma560'), ('trajectory', ''), ('speed_level', ''), ('rate', 1000.0),
            ('loop', True), ('autostart', True), ('wait_for_subscribers', 0), ('topic', ''),
            ('qos_depth', 1000),
            ('trajectories_file', ''), ('stats_path', ''))}
        rate = float(p['rate'])
        if not 0.0 < rate <= MAX_RATE:
            raise ValueError(f'rate must be in (0, {MAX_RATE:g}] Hz, got {rate}')
        robot = load_robot(p['robot'])
        name = p['trajectory'] or default_trajectory(robot.name, p['trajectories_file'])
        self.source = make_source(robot, name, p['speed_level'], p['loop'],
                                  p['trajectories_file'])
        self.stats_path = p['stats_path']
        self.topic = p['topic'] or f'/{robot.name}/joint_states'
        qos = QoSProfile(depth=int(p['qos_depth']), reliability=ReliabilityPolicy.RELIABLE)
        self.pub = self.create_publisher(JointState, self.topic, qos)
        self.names = self.source.joint_names
        self.published = 0
        self.t0 = None
        self.waiting = False
        self.min_subscribers = int(p['wait_for_subscribers'])
        self.create_service(Trigger, '~/start', self.on_start)
        self.create_service(Trigger, '~/stop', self.on_stop)
        self.timer = self.create_timer(1.0 / rate, self.on_timer)
        if p['autostart']:
            self.start()
        self.get_logger().info(
            f'{robot.name}: {name} ({self.source.trajectory.duration:.2f} s, '
            f'{"loop" if self.source.loop else "one shot"}) on {self.topic} at {rate:g} Hz')

    def start(self):
        self.waiting = True
        self.t0 = None

    def on_timer(self):
        now = self.get_clock().now()
        if self.waiting:
            if self.pub.get_subscription_count() < self.min_subscribers:
                return
            self.waiting, self.t0 = False, now
        if self.t0 is None:
            return
        t = (now - self.t0).nanoseconds * 1e-9
        if self.source.finished(t):
            self.t0 = None
            self.get_logger().info(f'trajectory done after {self.published} messages')
            return
        s = self.source.sample(t)
        msg = JointState()
        msg.header.stamp = now.to_msg()
        msg.name = self.names
        msg.position = s.position.tolist()
        msg.velocity = s.velocity.tolist()
        msg.effort = s.effort.tolist()
        self.pub.publish(msg)
        self.published += 1

    def on_start(self, req, resp):
        self.start()
        resp.success, resp.message = True, f'started; published {self.published} messages'
        return resp

    def on_stop(self, req, resp):
        was = self.t0 is not None or self.waiting
        self.t0, self.waiting = None, False
        resp.success = True
        resp.message = f'{"stopped" if was else "not running"}; published {self.published} messages'
        return resp

    def destroy_node(self):
        if self.stats_path:
            with open(self.stats_path, 'w', encoding='utf-8') as f:
                json.dump({'topic': self.topic, 'published': self.published}, f)
        return super().destroy_node()


def main(args=None):
    return run_node(SimNode, args)


if __name__ == '__main__':
    sys.exit(main())

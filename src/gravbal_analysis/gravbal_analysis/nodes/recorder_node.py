"""The recorder node: gravbal's topics and service calls into a rosbag2-layout MCAP bag.

Subscribes, as raw CDR (the bytes as received: see shared/PLATFORM.md), to every wanted topic
once a publisher shows up in the graph, and writes each message with its reception time, source
timestamp and publisher sequence number through ``bag.BagWriter``. Services are recorded the way
rosbag2 does it: through their service-introspection topics ``<service>/_service_event`` (the
analyser enables them; see ``service_events``).

Parameters (declared with defaults):
  output_dir (string, 'bags')        where the bag directory goes (relative: to the working dir)
  bag_name (string, '')              '' = gravbal_YYYY_MM_DD-HH_MM_SS (local time); a directory
                                     name inside output_dir (no '/', not '..')
  topics (string[])                  /balance_torque, /puma560/joint_states, /delta/joint_states
  services (string[])                /evaluate_posture, /design_balancer, /evaluate_workspace,
                                     /project_service_life
  discover_gravbal (bool, true)      also record any other topic of a gravbal_msgs type and any
                                     /<robot>/joint_states
  qos_depth (int, 1000)              keep-last depth of the subscriptions
  chunk_size (int, 1048576)          bytes of messages per chunk (uncompressed)
  compression (string, 'zstd')       chunk compression: zstd | lz4 | none
  flush_interval (double, 1.0)       s: complete the chunk in progress at least this often, so an
                                     abrupt end loses at most this much
  max_bag_size (int, 0)              bytes per file before a split, 0 = no limit
  max_bag_duration (double, 0.0)     s per file before a split, 0 = no limit
  discovery_period (double, 0.2)     s between graph checks for new topics

On SIGINT/SIGTERM the recorder keeps recording until its publishers have finished: until no
message has arrived for STOP_QUIET seconds (at most ``stop_timeout``, 60 s; a second signal
ends it at once), then it takes what is left in its subscriptions' queues and closes the bag
(footer, index, metadata.yaml). After a SIGKILL every completed chunk is on disk and
metadata.yaml says what they hold (it is rewritten at every flush): ``gravbal bag reindex
<bag>`` finishes the last file and metadata.yaml.

A write that fails (a full disk) stops the recording: the node logs the error and how to
recover (free space, ``gravbal bag reindex <bag>``), closes the file as it is, keeps
metadata.yaml at what the completed chunks hold and exits with code 1.
"""
from __future__ import annotations

import importlib
import sys
import time
from pathlib import Path

import rclpy
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from ..bag.schema import BagError, qos_dict
from ..bag.writer import BagWriter, bag_name
from .runtime import run_node
from .service_events import event_topic

__all__ = ['RecorderNode', 'main', 'message_class', 'DEFAULT_TOPICS', 'DEFAULT_SERVICES']

STOP_QUIET = 0.5      # s without a message before a stopping recorder closes the bag
DEFAULT_TOPICS = ['/balance_torque', '/puma560/joint_states', '/delta/joint_states']
DEFAULT_SERVICES = ['/evaluate_posture', '/design_balancer', '/evaluate_workspace',
                    '/project_service_life']


def message_class(type_name: str):
    """The Python class of ``pkg/msg/Type`` or of a service event ``pkg/srv/Srv_Event``."""
    pkg, ns, name = type_name.split('/')
    mod = importlib.import_module(f'{pkg}.{ns}')
    if ns == 'srv' and name.endswith('_Event'):
        return getattr(mod, name[:-len('_Event')]).Event
    return getattr(mod, name)


def _wanted_by_discovery(name: str, types) -> bool:
    parts = name.strip('/').split('/')
    if any(t.startswith('gravbal_msgs/msg/') for t in types):
        return True
    return len(parts) == 2 and parts[1] == 'joint_states' and 'sensor_msgs/msg/JointState' in types


def check_bag_name(name: str) -> str:
    """A bag name is one directory name: the bag stays inside output_dir."""
    if name and (Path(name).name != name or name in ('.', '..') or '\\' in name):
        raise ValueError(f'bag_name must be a directory name inside output_dir (no path '
                         f'separators, not "." or ".."), got {name!r}')
    return name


class RecorderNode(Node):
    #: the write error that stopped a recorder of this process (the exit code is then 1)
    write_error = None

    def __init__(self, **kwargs):
        super().__init__('recorder', **kwargs)
        p = {name: self.declare_parameter(name, default).value for name, default in (
            ('output_dir', 'bags'), ('bag_name', ''), ('topics', DEFAULT_TOPICS),
            ('services', DEFAULT_SERVICES), ('discover_gravbal', True), ('qos_depth', 1000),
            ('chunk_size', 1 << 20), ('compression', 'zstd'), ('flush_interval', 1.0),
            ('max_bag_size', 0), ('max_bag_duration', 0.0), ('discovery_period', 0.2))}
        # an empty list on the command line arrives as None
        self.wanted = set(p['topics'] or []) | {event_topic(s) for s in p['services'] or []}
        self.discover = bool(p['discover_gravbal'])
        self.depth = int(p['qos_depth'])
        path = Path(p['output_dir']).expanduser() / (check_bag_name(p['bag_name']) or bag_name())
        self.writer = BagWriter(path, int(p['chunk_size']), p['compression'],
                                int(p['max_bag_size']), float(p['max_bag_duration']),
                                custom_data={'recorded_by': 'gravbal recorder'})
        self.path = path
        self.subs = {}
        self._last_flush = time.monotonic()
        self.flush_interval = float(p['flush_interval'])
        self.create_timer(float(p['discovery_period']), self.on_discovery)
        if self.flush_interval > 0:
            self.create_timer(min(self.flush_interval, 0.25), self.on_flush_timer)
        self.get_logger().info(f'recording to {path}')
        self.on_discovery()

    def on_discovery(self):
        for name, types in self.get_topic_names_and_types():
            if name in self.subs or len(types) != 1:
                continue
            if name in self.wanted or (self.discover and _wanted_by_discovery(name, types)):
                self._subscribe(name, types[0])

    def _subscribe(self, name: str, type_name: str):
        pubs = self.get_publishers_info_by_topic(name)
        if not pubs:
            return
        offered = [i.qos_profile for i in pubs]
        # like rosbag2: reliable / transient local only if every publisher offers it
        reliable = all(q.reliability == ReliabilityPolicy.RELIABLE for q in offered)
        latched = all(q.durability == DurabilityPolicy.TRANSIENT_LOCAL for q in offered)
        qos = QoSProfile(depth=self.depth,
                         reliability=(ReliabilityPolicy.RELIABLE if reliable
                                      else ReliabilityPolicy.BEST_EFFORT),
                         durability=(DurabilityPolicy.TRANSIENT_LOCAL if latched
                                     else DurabilityPolicy.VOLATILE))
        try:
            cls = message_class(type_name)
            self.writer.add_topic(name, type_name, [qos_dict(q) for q in offered])
        except OSError as exc:
            self.on_write_error(exc)
            return
        except Exception as exc:  # noqa: BLE001 - an unrecordable topic must not stop the others
            self.get_logger().warning(f'not recording {name} ({type_name}): {exc}')
            self.subs[name] = None
            return
        self.subs[name] = self.create_subscription(
            cls, name, lambda data, info, topic=name: self.on_message(topic, data, info), qos,
            raw=True)
        self.get_logger().info(f'recording {name} ({type_name})')

    def on_message(self, topic, data, info):
        if self.writer.failed is not None:
            return
        try:
            self.writer.write(topic, data, info['received_timestamp'],
                              info['source_timestamp'], info['publication_sequence_number'] or 0)
        except (OSError, BagError) as exc:
            self.on_write_error(exc)

    def on_flush_timer(self):
        now = time.monotonic()
        if now - self._last_flush >= self.flush_interval and self.writer.failed is None:
            try:
                self.writer.flush()
            except (OSError, BagError) as exc:
                self.on_write_error(exc)
            self._last_flush = now

    def on_write_error(self, exc):
        """Stop recording, say how to recover, and end the process (exit code 1)."""
        if RecorderNode.write_error is None:
            RecorderNode.write_error = exc
            self.get_logger().error(f'writing {self.path} failed ({exc}); recording stopped: '
                                    + self.writer.recovery_hint())
            for sub in self.subs.values():
                if sub is not None:
                    self.destroy_subscription(sub)
            self.subs = {k: None for k in self.subs}
            rclpy.try_shutdown()

    # -- stop (runtime.run_node): record until the publishers have finished ----------------------
    stop_timeout = 60.0

    def _count(self) -> int:
        return sum(t.count for t in self.writer.topics.values())

    def begin_stop(self):
        self._stop_seen = (self._count(), time.monotonic())

    def stop_done(self) -> bool:
        self._drain(5000)
        n, since = self._stop_seen
        if self._count() != n:
            self._stop_seen = (self._count(), time.monotonic())
            return False
        return time.monotonic() - since >= STOP_QUIET

    def _drain(self, limit: int):
        """Take what the subscriptions hold, at most ``limit`` messages each (stopping only)."""
        for name, sub in self.subs.items():
            if sub is None:
                continue
            with sub.handle:
                for _ in range(limit):
                    r = sub.handle.take_message(sub.msg_type, True)
                    if r is None:
                        break
                    self.on_message(name, *r)

    def destroy_node(self):
        self._drain(10 ** 9)                    # what is still in the subscriptions' queues
        self.writer.close()
        counts = {n: t.count for n, t in self.writer.topics.items()}
        if self.writer.failed is None:
            self.get_logger().info(f'closed {self.path}: {counts}')
        else:
            print(f'recorder: {self.path} is not closed (writing failed: '
                  f'{self.writer.failed.strerror}); ' + self.writer.recovery_hint(),
                  file=sys.stderr, flush=True)
        return super().destroy_node()


def main(args=None):
    rc = run_node(RecorderNode, args, startup_errors=(ValueError, FileNotFoundError, OSError))
    return 1 if RecorderNode.write_error is not None else rc


if __name__ == '__main__':
    sys.exit(main())

"""Robots from the /robot_description topic, for the analyser and the balancer.

robot_state_publisher publishes the URDF as std_msgs/String on ``/robot_description`` with
reliable, transient-local QoS (a late subscriber still gets the last one). A robot entry that
that is a topic name (starts with ``/``, no ``.``: files end in .urdf or .yaml) names such a
topic; ``/topic:options.yaml`` adds an options
file (models/urdf.py: base_link, tip_link, end_point, balancing, ...). The URDF text becomes a
Robot through the core's :func:`robots.loader.robot_from_urdf`; this module only subscribes.

* ``subscribe_descriptions(node, topics, analyzers, make)``: the analyser's topic entries,
  loaded into its {name: analyser} map (:class:`analysis.requests.Analyzers`) whenever a URDF
  arrives (a republished one replaces its robot); a bad URDF is logged and recorded in
  ``failed``, and the node keeps serving the others.
* ``load_robot(entry)``: ``robots.loader.load_robot`` that also takes a topic entry, for the
  balancer: it waits (``DESCRIPTION_TIMEOUT`` s) for the URDF on the topic.

Both subscribe with ``raw=True`` and take the string's bytes out of the CDR themselves
(``string_bytes``): rclpy would replace bytes that are not UTF-8 by U+FFFD, and the checks of
:mod:`models.description_limits` (size, UTF-8, no DTD, counts, depth, names, numbers, the tree)
must see the document as sent. A refused description is logged (a warning naming the limit or
the defect) and the robots already served stay.
"""
from __future__ import annotations

import os
import struct
import time

from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String

from ..core.errors import RequestError
from ..robots import loader

__all__ = ['DESCRIPTION_QOS', 'DESCRIPTION_TIMEOUT', 'is_topic', 'split_entry',
           'subscribe_descriptions', 'load_robot', 'wait_for_description', 'string_bytes']

#: robot_state_publisher's QoS for /robot_description
DESCRIPTION_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: s a node waits for a URDF on a topic before it gives up (GRAVBAL_DESCRIPTION_TIMEOUT)
DESCRIPTION_TIMEOUT = float(os.environ.get('GRAVBAL_DESCRIPTION_TIMEOUT', '30'))


def is_topic(entry) -> bool:
    """A topic entry: '/name' or '/name:options.yaml' (a topic name has no '.'; a file does)."""
    return isinstance(entry, str) and entry.startswith('/') and '.' not in entry.partition(':')[0]


def split_entry(entry: str) -> tuple:
    """'/topic' or '/topic:options.yaml' -> (topic, options file or None)."""
    topic, _, options = entry.partition(':')
    return topic, options or None


def string_bytes(cdr: bytes) -> bytes:
    """The bytes of a serialised std_msgs/String (CDR: a 4-byte encapsulation header, a uint32
    length counting the terminating NUL, the bytes, the NUL), as sent (not decoded)."""
    cdr = bytes(cdr)
    if len(cdr) < 8 or cdr[0] != 0:
        raise RequestError(f'not a serialised std_msgs/String ({len(cdr)} bytes)')
    n, = struct.unpack('<I' if cdr[1] & 1 else '>I', cdr[4:8])
    if n < 1 or 8 + n > len(cdr):
        raise RequestError(f'not a serialised std_msgs/String (length {n} in {len(cdr)} bytes)')
    return cdr[8:8 + n - 1]


def _robot(text, entry: str):
    topic, options = split_entry(entry)
    return loader.robot_from_urdf(text, source=topic, options_file=options)


def subscribe_descriptions(node, topics, analyzers, make) -> list:
    """Subscribe to the URDF topic entries ``topics``: each URDF that arrives becomes a robot
    whose ``make(robot)`` analyser joins ``analyzers()`` (the node's current {name: analyser}
    map, an :class:`analysis.requests.Analyzers`; a republished URDF replaces its robot). A bad
    URDF is logged and recorded in the map's ``failed``; the node keeps serving the others.
    Returns the subscriptions."""
    log = node.get_logger()
    subs = []
    for entry in topics:
        def on_description(msg, entry=entry):
            built = []

            def build(e):
                try:
                    robot = _robot(string_bytes(msg), e)
                    built.append(robot)
                    return make(robot)
                except RequestError:
                    raise
                except Exception as exc:  # noqa: BLE001 - a description never kills the node
                    raise RequestError(f'{split_entry(e)[0]}: {type(exc).__name__}: '
                                       f'{str(exc)[:500]}') from exc
            err = analyzers().load(entry, build)
            if err:
                log.warning(f'URDF on {split_entry(entry)[0]} not served: {err}')
            else:
                log.info(f'serving {built[0].name} from {split_entry(entry)[0]}')
                for w in getattr(built[0].desc, 'warnings', ()):
                    log.warning(f'{built[0].name} from {split_entry(entry)[0]}: {w}')
        subs.append(node.create_subscription(String, split_entry(entry)[0], on_description,
                                             DESCRIPTION_QOS, raw=True))
    return subs


def wait_for_description(topic: str, timeout: float = DESCRIPTION_TIMEOUT) -> bytes:
    """The URDF published on ``topic``, as bytes (a temporary node waits up to ``timeout``
    s)."""
    import rclpy
    node = rclpy.create_node('gravbal_robot_description_' + str(os.getpid()))
    got = []
    node.create_subscription(String, topic, lambda m: got.append(string_bytes(m)),
                             DESCRIPTION_QOS, raw=True)
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    deadline = time.monotonic() + timeout
    try:
        while not got and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.1)
    finally:
        ex.remove_node(node)
        ex.shutdown()
        node.destroy_node()
    if not got:
        raise RequestError(f'no URDF on {topic} within {timeout:g} s')
    return got[-1]


def load_robot(entry, **options):
    """``robots.loader.load_robot``, and for a topic entry the robot of the URDF published
    there (waits for it)."""
    if is_topic(entry):
        topic, _ = split_entry(entry)
        robot = _robot(wait_for_description(topic), entry)
        robot.source = entry
        return robot
    return loader.load_robot(entry, **options)

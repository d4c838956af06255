"""Service introspection: a node's gravbal services publish their requests and replies.

rclpy service introspection (ROS 2 Iron and later) publishes every request and reply of a
service on the hidden topic ``<service>/_service_event`` (type ``<pkg>/srv/<Srv>_Event``), which
is how rosbag2, and gravbal's recorder, record services.

``enable_service_introspection(node)`` declares the node parameter ``service_introspection``
(``contents``, the default: requests and replies with their fields; ``metadata``: only who
called when; ``off``) and configures every gravbal_msgs service of the node accordingly.

The event publishers keep their last EVENT_HISTORY events for late readers (reliable,
transient local: ``EVENT_QOS``). A recorder's subscription matches the analyser's event
publisher some time after both appear in the graph; calls made meanwhile (right after
``gravbal up`` says running:) were lost from the bag (measured: all three calls of a test, once
in a CI-like run). gravbal's recorder, like rosbag2, subscribes transient local when every
publisher offers it, and so gets them on matching. A volatile subscriber still matches and gets
only new events.
"""
from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.service_introspection import ServiceIntrospectionState

__all__ = ['EVENT_HISTORY', 'EVENT_QOS', 'INTROSPECTION_STATES', 'enable_service_introspection',
           'event_topic']

EVENT_HISTORY = 1000          # events (500 calls) a late reader still gets
EVENT_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=EVENT_HISTORY,
                       reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.TRANSIENT_LOCAL)

INTROSPECTION_STATES = {'off': ServiceIntrospectionState.OFF,
                        'metadata': ServiceIntrospectionState.METADATA,
                        'contents': ServiceIntrospectionState.CONTENTS}


def event_topic(service: str) -> str:
    return service.rstrip('/') + '/_service_event'


def enable_service_introspection(node, default: str = 'contents', package: str = 'gravbal_msgs'):
    """Configure introspection of the node's ``package`` services; returns their names."""
    if not node.has_parameter('service_introspection'):
        node.declare_parameter('service_introspection', default)
    state = node.get_parameter('service_introspection').value
    if state not in INTROSPECTION_STATES:
        raise ValueError(f'service_introspection must be one of {", ".join(INTROSPECTION_STATES)},'
                         f' got {state!r}')
    names = []
    for srv in node.services:
        if srv.srv_type.__module__.split('.')[0] == package:
            srv.configure_introspection(node.get_clock(), EVENT_QOS,
                                        INTROSPECTION_STATES[state])
            names.append(srv.srv_name)
    return names

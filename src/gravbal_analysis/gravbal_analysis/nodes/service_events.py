"""Service introspection: a node's gravbal services publish their requests and replies.

rclpy service introspection (ROS 2 Iron and later) publishes every request and reply of a
service on the hidden topic ``<service>/_service_event`` (type ``<pkg>/srv/<Srv>_Event``), which
is how rosbag2, and gravbal's recorder, record services.

``enable_service_introspection(node)`` declares the node parameter ``service_introspection``
(``contents``, the default: requests and replies with their fields; ``metadata``: only who
called when; ``off``) and configures every gravbal_msgs service of the node accordingly.
"""
from __future__ import annotations

from rclpy.qos import qos_profile_services_default
from rclpy.service_introspection import ServiceIntrospectionState

__all__ = ['INTROSPECTION_STATES', 'enable_service_introspection', 'event_topic']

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
            srv.configure_introspection(node.get_clock(), qos_profile_services_default,
                                        INTROSPECTION_STATES[state])
            names.append(srv.srv_name)
    return names

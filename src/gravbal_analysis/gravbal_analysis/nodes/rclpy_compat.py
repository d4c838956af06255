"""Every use of rclpy's private API in gravbal, in one place, checked at import.

gravbal's live paths take messages and requests off rclpy entities from threads of their own,
outside any executor (the balancer's and the recorder's threads, the analyser's service thread:
``runtime.NotExecuted``), and ``nodes.parameters`` gives read-only parameters their defaults.
rclpy 7 (ROS 2 Jazzy) has no public API for either. What is used instead:

* ``rclpy.impl.implementation_singleton.rclpy_implementation`` (the ``_rclpy_pybind11``
  extension under rclpy's public classes): ``WaitSet`` and its ``clear_entities``,
  ``add_subscription``, ``add_guard_condition``, ``add_service`` and ``wait``; the
  ``take_message`` of a subscription's handle; the ``service_take_request`` and
  ``service_send_response`` of a service's handle; the handles' context managers;
* the public ``handle`` properties of ``Subscription``, ``Service``, ``GuardCondition`` and
  ``Context`` (public names, but what they return is the extension's object);
* ``rclpy.node.Node._set_parameters_atomically_common`` (its ``descriptors`` and
  ``allow_not_set_type`` arguments).

Each use is one function below, with a comment on the public API that is missing. ``check()``
verifies that the installed rclpy has every attribute and argument listed in ``REQUIRED``; it
runs when this module is imported, so a node whose rclpy lacks one fails at start with an
``RclpyCompatError`` that names what is missing and the rclpy version, instead of an
AttributeError in a thread at its first message. rclpy's own ``executors.py`` and
``wait_for_message.py`` make the same calls (rclpy 7.1.5 from the PyPI wheels).

The private functions are bound once, at import: the hot paths (1 kHz per robot) pay no lookup
per call beyond what they paid when they called the handles' methods themselves.
"""
from __future__ import annotations

import contextlib
import importlib
import importlib.metadata
import inspect

__all__ = ['RclpyCompatError', 'REQUIRED', 'check', 'missing', 'rclpy_version', 'wait_set',
           'wait_for_subscription', 'wait_for_services', 'take_raw', 'take_request',
           'send_response', 'set_ignoring_read_only']

IMPL = 'rclpy.impl.implementation_singleton'

#: what this module uses: (the object, as ``module:attribute``, the attribute path on it)
REQUIRED = (
    (f'{IMPL}:rclpy_implementation', 'WaitSet'),
    (f'{IMPL}:rclpy_implementation', 'WaitSet.clear_entities'),
    (f'{IMPL}:rclpy_implementation', 'WaitSet.add_subscription'),
    (f'{IMPL}:rclpy_implementation', 'WaitSet.add_guard_condition'),
    (f'{IMPL}:rclpy_implementation', 'WaitSet.add_service'),
    (f'{IMPL}:rclpy_implementation', 'WaitSet.wait'),
    (f'{IMPL}:rclpy_implementation', 'Subscription.take_message'),
    (f'{IMPL}:rclpy_implementation', 'Subscription.__enter__'),
    (f'{IMPL}:rclpy_implementation', 'Service.service_take_request'),
    (f'{IMPL}:rclpy_implementation', 'Service.service_send_response'),
    (f'{IMPL}:rclpy_implementation', 'Service.__enter__'),
    (f'{IMPL}:rclpy_implementation', 'GuardCondition.__enter__'),
    ('rclpy.subscription:Subscription', 'handle'),
    ('rclpy.service:Service', 'handle'),
    ('rclpy.guard_condition:GuardCondition', 'handle'),
    ('rclpy.context:Context', 'handle'),
    ('rclpy.node:Node', '_set_parameters_atomically_common'),
)
#: arguments a required callable must take, by (object, attribute path)
REQUIRED_ARGUMENTS = {
    ('rclpy.node:Node', '_set_parameters_atomically_common'): ('parameter_list', 'descriptors',
                                                               'allow_not_set_type'),
}
DISTRIBUTIONS = ('rclpy', 'ros-rclpy', 'ros-jazzy-rclpy')


class RclpyCompatError(RuntimeError):
    """The installed rclpy lacks private API that gravbal uses (names it and the version)."""


def rclpy_version() -> str:
    """The installed rclpy's version(s), as its distributions give them ('unknown' if none)."""
    found = []
    for name in DISTRIBUTIONS:
        with contextlib.suppress(importlib.metadata.PackageNotFoundError):
            found.append(f'{name} {importlib.metadata.version(name)}')
    return ', '.join(found) or 'unknown'


def _resolve(spec: str):
    module, _, attr = spec.partition(':')
    return getattr(importlib.import_module(module), attr)


def missing(roots: dict | None = None) -> list[str]:
    """What of ``REQUIRED`` (and ``REQUIRED_ARGUMENTS``) the installed rclpy lacks, each as
    ``module:object.attribute`` (and the argument). ``roots`` replaces objects by name (tests:
    a stand-in module)."""
    roots = roots or {}
    out, objects = [], {}
    for spec, path in REQUIRED:
        if spec not in objects:
            try:
                objects[spec] = roots[spec] if spec in roots else _resolve(spec)
            except (ImportError, AttributeError) as exc:
                objects[spec] = exc
        obj = objects[spec]
        if isinstance(obj, Exception):
            out.append(f'{spec}.{path} ({spec} not importable: {obj})')
            continue
        try:
            for part in path.split('.'):
                obj = getattr(obj, part)
        except AttributeError:
            out.append(f'{spec}.{path}')
            continue
        for arg in REQUIRED_ARGUMENTS.get((spec, path), ()):
            try:
                params = inspect.signature(obj).parameters
            except (TypeError, ValueError):
                params = {}
            if arg not in params:
                out.append(f'{spec}.{path}: argument {arg!r}')
    return out


def check(roots: dict | None = None) -> None:
    """Raise RclpyCompatError naming every missing attribute and the rclpy version."""
    gone = missing(roots)
    if gone:
        raise RclpyCompatError(
            f'the installed rclpy ({rclpy_version()}) lacks the private API gravbal uses '
            f'(nodes/rclpy_compat.py; tested with rclpy 7.1.5, ROS 2 Jazzy): ' + '; '.join(gone))


check()

from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy  # noqa: E402
from rclpy.node import Node as _Node  # noqa: E402

# bound once: the extension's classes' methods, called with the handle as their first argument
_WaitSet = _rclpy.WaitSet
_clear = _rclpy.WaitSet.clear_entities
_add_subscription = _rclpy.WaitSet.add_subscription
_add_guard = _rclpy.WaitSet.add_guard_condition
_add_service = _rclpy.WaitSet.add_service
_wait = _rclpy.WaitSet.wait
_take_message = _rclpy.Subscription.take_message
_take_request = _rclpy.Service.service_take_request
_send_response = _rclpy.Service.service_send_response
_set_atomically = _Node._set_parameters_atomically_common


# -- waiting on a few entities from a thread of one's own ---------------------------------------
# Missing public API: rclpy has no public wait set. Executors build theirs over every entity of
# their nodes (``Executor._wait_for_ready_callbacks``); ``rclpy.wait_for_message`` makes its own
# from this same private WaitSet for one message and one subscription created for it.

def wait_set(node, subscriptions: int = 0, guard_conditions: int = 0, services: int = 0):
    """A wait set of the node's context for that many subscriptions, guard conditions and
    services (no timers, clients or events)."""
    return _WaitSet(subscriptions, guard_conditions, 0, 0, services, 0, node.context.handle)


def wait_for_subscription(ws, sub, guard, timeout_ns: int) -> None:
    """Wait until ``sub`` has a message, ``guard`` is triggered, or ``timeout_ns`` passes."""
    with sub.handle, guard.handle:
        _clear(ws)
        _add_subscription(ws, sub.handle)
        _add_guard(ws, guard.handle)
        _wait(ws, timeout_ns)


def wait_for_services(ws, services, guard, timeout_ns: int) -> None:
    """Wait until one of ``services`` has a request, ``guard`` is triggered, or ``timeout_ns``
    passes."""
    with contextlib.ExitStack() as held:
        for srv in services:
            held.enter_context(srv.handle)
        held.enter_context(guard.handle)
        _clear(ws)
        for srv in services:
            _add_service(ws, srv.handle)
        _add_guard(ws, guard.handle)
        _wait(ws, timeout_ns)


# -- taking messages and requests outside an executor -------------------------------------------
# Missing public API: ``Subscription`` has no take method (only the executor takes, through the
# handle, to call the callback); ``Service`` has none to take a request either.

def take_raw(sub, msg_type, limit) -> list:
    """Up to ``limit`` messages waiting in raw subscription ``sub``, oldest first, each as
    (CDR bytes, message info dict: ``received_timestamp``, ``source_timestamp``,
    ``publication_sequence_number``...); [] if none."""
    out = []
    with sub.handle:
        handle = sub.handle
        while len(out) < limit:
            r = _take_message(handle, msg_type, True)
            if r is None:
                break
            out.append(r)
    return out


def take_request(srv):
    """(request, header) of the next request waiting at ``srv``, or (None, None)."""
    with srv.handle:
        return _take_request(srv.handle, srv.srv_type.Request) or (None, None)


def send_response(srv, response, header) -> None:
    """Send ``response`` to the request of ``header`` (the header ``take_request`` gave).

    Public ``Service.send_response(response, header)`` makes this call too, after type checks
    of the response and the header: this path keeps the extension's call (and its exceptions)
    as the service thread made it before it was moved here; the public one would do."""
    with srv.handle:
        _send_response(srv.handle, response, header.request_id)


# -- parameters ---------------------------------------------------------------------------------
# Missing public API: every public setter refuses a read-only parameter, and declaring one with
# its default instead types an empty-list default as BYTE_ARRAY (``nodes.parameters`` declares by
# type, then sets the default); rclpy's own declaration sets through this method.

def set_ignoring_read_only(node, param):
    """Set ``param`` (an rclpy Parameter already declared) with its own descriptor, as rclpy's
    declaration does (no read-only check, NOT_SET allowed); the SetParametersResult."""
    return _set_atomically(node, [param], {param.name: node.describe_parameter(param.name)},
                           allow_not_set_type=True)

"""The analyser's memory after large replies (issue 26): what holds it and what gives it back.

Measured (a 10^6-float reply, Fast DDS, rclpy Jazzy): the memory that stayed after a storm of
workspace maps was not the allocator's: it was the service introspection history.
``/evaluate_workspace/_service_event`` keeps its last 1,000 events (reliable, transient local:
``service_events.EVENT_QOS``) and, with ``service_introspection: contents``, every reply event
holds the whole map: 12 replies of 25 MB took the server from 65 to 422 MB (375 MB after
``malloc_trim``), and 1,200 small calls after them did not give it back (Fast DDS keeps the
payloads it grew for reuse). With the big events sent as metadata the same 12 replies left it at
89 MB. What remains is the allocator's: glibc keeps freed heap pages and, once it has freed a
large mmapped block, serves blocks up to that size from its heaps (the dynamic mmap threshold).

So, in the analyser:

* :func:`bound_event_contents`: a reply whose array fields hold more than ``max_bytes`` is
  introspected as metadata only (who called when, the sequence number; the request's own event
  keeps its contents). The event history then holds at most EVENT_HISTORY events of at most
  ``max_bytes`` each.
* :func:`fix_mmap_threshold`: blocks of 1 MiB and more (every grid array of a large map) are
  mmapped and go back to the system when freed.
* :func:`trim`: ``malloc_trim(0)`` gives the free heap pages back (called after large replies).
"""
from __future__ import annotations

import ctypes
import ctypes.util
import threading

from rclpy.service_introspection import ServiceIntrospectionState

__all__ = ['MMAP_THRESHOLD', 'bound_event_contents', 'fix_mmap_threshold', 'reply_bytes',
           'rss_bytes', 'trim']

#: blocks of at least this many bytes are mmapped (glibc's default starts at 128 KiB and rises
#: to the largest block freed, up to 32 MiB)
MMAP_THRESHOLD = 1 << 20
_M_MMAP_THRESHOLD = -3      # mallopt parameters (malloc.h)


def _libc():
    try:
        libc = ctypes.CDLL(ctypes.util.find_library('c') or 'libc.so.6')
        libc.malloc_trim  # noqa: B018 - glibc only
        return libc
    except (OSError, AttributeError):
        return None


_LIBC = _libc()


def fix_mmap_threshold(size: int = MMAP_THRESHOLD) -> bool:
    """Fix glibc's mmap threshold at ``size`` bytes (no dynamic rise); False without glibc."""
    return bool(_LIBC is not None and _LIBC.mallopt(_M_MMAP_THRESHOLD, int(size)))


def trim() -> bool:
    """Give the allocator's free pages back to the system; False without glibc."""
    return bool(_LIBC is not None and _LIBC.malloc_trim(0))


def rss_bytes(pid: str | int = 'self') -> int:
    """VmRSS of a process (/proc/<pid>/status), bytes."""
    with open(f'/proc/{pid}/status') as f:
        for line in f:
            if line.startswith('VmRSS:'):
                return int(line.split()[1]) * 1024
    raise ValueError(f'no VmRSS in /proc/{pid}/status')


_SIZES = {'double': 8, 'float': 4, 'boolean': 1, 'octet': 1, 'uint8': 1, 'int8': 1,
          'uint16': 2, 'int16': 2, 'uint32': 4, 'int32': 4, 'uint64': 8, 'int64': 8}


def reply_bytes(msg) -> int:
    """About the serialised size of ``msg``'s sequence and string fields, bytes."""
    n = 0
    for name, kind in msg.get_fields_and_field_types().items():
        v = getattr(msg, name)
        if kind.startswith('sequence<'):
            item = kind[len('sequence<'):].split(',')[0].rstrip('>')
            n += len(v) * _SIZES.get(item, 32)
        elif kind == 'string':
            n += len(v)
    return n


def bound_event_contents(node, service, max_bytes, after=None):
    """Send ``service``'s replies of more than ``max_bytes()`` bytes (:func:`reply_bytes`) with
    introspection metadata only, whatever the node's ``service_introspection`` (read when each
    reply is sent); ``after(size)`` is called after every reply is sent."""
    from .service_events import EVENT_QOS, INTROSPECTION_STATES
    send = service.send_response
    lock = threading.Lock()

    def send_response(response, header):
        size = reply_bytes(response)
        with lock:          # the long services answer from several threads
            state = node.get_parameter('service_introspection').value
            if size <= max_bytes() or state != 'contents':
                send(response, header)
            else:
                service.configure_introspection(node.get_clock(), EVENT_QOS,
                                                ServiceIntrospectionState.METADATA)
                try:
                    send(response, header)
                finally:
                    state = node.get_parameter('service_introspection').value
                    service.configure_introspection(node.get_clock(), EVENT_QOS,
                                                    INTROSPECTION_STATES[state])
        if after is not None:
            after(size)
    service.send_response = send_response

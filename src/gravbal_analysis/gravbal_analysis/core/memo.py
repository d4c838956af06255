"""Per-object caches of what depends only on a model or a design (not on the request).

A single /evaluate_posture request evaluates one posture, where rebuilding what depends only on
the robot (a perturbed Pinocchio model, a geometry check) costs more than the mathematics.
``ObjectCache`` keeps such values per owner object (an arm, a balanced robot), under a key that
holds every other input they depend on (an error state's bytes, ...): a different input is a
different key, never a stale value. The owner is held weakly (the values go with it), each
owner keeps at most ``size`` values (the oldest dropped first), and a lock makes it safe for the
analyser's threads (its long jobs run beside the single requests).

The cached values are shared: callers must treat them as read-only.
"""
from __future__ import annotations

import threading
import weakref

__all__ = ['ObjectCache']


class ObjectCache:
    """{owner (weakly held): {key: value}}, at most ``size`` values per owner."""

    def __init__(self, size: int = 16):
        self.size = size
        self._data = weakref.WeakKeyDictionary()
        self._lock = threading.Lock()

    def get(self, owner, key, make):
        """The value of ``owner`` under ``key``, made by ``make()`` on first use."""
        with self._lock:
            values = self._data.get(owner)
            if values is not None and key in values:
                return values[key]
        value = make()                   # outside the lock: it may be slow, and may recurse
        with self._lock:
            values = self._data.setdefault(owner, {})
            if key not in values:
                while len(values) >= self.size:
                    values.pop(next(iter(values)))
                values[key] = value
            return values[key]

    def clear(self):
        with self._lock:
            self._data.clear()

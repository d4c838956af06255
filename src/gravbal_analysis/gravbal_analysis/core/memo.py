"""Per-object caches of what depends only on a model or a design (not on the request).

A single /evaluate_posture request evaluates one posture, where rebuilding what depends only on
the robot (a perturbed Pinocchio model, a geometry check) costs more than the mathematics.
``ObjectCache`` keeps such values per owner object (an arm, a balanced robot), under a key that
holds every other input they depend on (an error state's bytes, ...): a different input is a
different key, never a stale value. The owner is held weakly (the values go with it) and by
identity (it need not be hashable: a robot description, a frozen dataclass of dicts, is not),
each owner keeps at most ``size`` values (the oldest dropped first), and a lock makes it safe
for the analyser's threads (its long jobs run beside the single requests).

The cached values are shared: callers must treat them as read-only.
"""
from __future__ import annotations

import threading
import weakref

__all__ = ['ObjectCache']


class ObjectCache:
    """{owner (weakly held, by identity): {key: value}}, at most ``size`` values per owner."""

    def __init__(self, size: int = 16):
        self.size = size
        self._data = {}                  # id(owner) -> (weakref to owner, {key: value})
        self._lock = threading.RLock()   # an owner's weakref callback may run inside get

    def _values(self, owner):
        entry = self._data.get(id(owner))
        return entry[1] if entry is not None and entry[0]() is owner else None

    def get(self, owner, key, make):
        """The value of ``owner`` under ``key``, made by ``make()`` on first use."""
        with self._lock:
            values = self._values(owner)
            if values is not None and key in values:
                return values[key]
        value = make()                   # outside the lock: it may be slow, and may recurse
        with self._lock:
            values = self._values(owner)
            if values is None:
                oid = id(owner)
                ref = weakref.ref(owner, lambda r, oid=oid: self._drop(oid, r))
                values = {}
                self._data[oid] = (ref, values)
            if key not in values:
                while len(values) >= self.size:
                    values.pop(next(iter(values)))
                values[key] = value
            return values[key]

    def _drop(self, oid, ref):
        """The owner is gone: its values go (unless its id was already reused)."""
        with self._lock:
            entry = self._data.get(oid)
            if entry is not None and entry[0] is ref:
                del self._data[oid]

    def clear(self):
        with self._lock:
            self._data.clear()

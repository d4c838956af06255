"""``load_robot``: the robot of a description name or file, behind the one interface.

The description file says what it describes (``kind:``; a serial arm when absent): the one place
that knows which robot class serves which kind of description.
"""
from __future__ import annotations

from ..core.errors import RequestError
from ..models.description import load_description
from .base import Robot
from .delta import DeltaRobot
from .parallel_drive import ParallelDriveRobot
from .serial import SerialRobot

__all__ = ['load_robot', 'ROBOT_KINDS']

#: description kind -> (robot class, the options it takes)
ROBOT_KINDS = {'serial': (SerialRobot, ('counterweight_distances',)),
               'delta': (DeltaRobot, ()),
               'parallel_drive': (ParallelDriveRobot, ())}


def load_robot(name_or_path, **options) -> Robot:
    """The robot of a description (name under data/ or a path). ``options`` a robot kind does
    not take (``counterweight_distances`` for the Delta) are ignored; an empty value means the
    data file's. Bad names, files and options raise RequestError naming the problem."""
    try:
        desc = load_description(name_or_path) if isinstance(name_or_path, str) else name_or_path
    except FileNotFoundError as exc:
        raise RequestError(f'unknown robot {name_or_path!r}: {exc}') from exc
    except ValueError as exc:
        raise RequestError(str(exc)) from exc
    kind = getattr(desc, 'kind', 'serial') or 'serial'
    if kind not in ROBOT_KINDS:
        raise RequestError(f'{desc.name}: unknown description kind {kind!r} (known: '
                           f'{", ".join(ROBOT_KINDS)})')
    cls, takes = ROBOT_KINDS[kind]
    return cls(desc, **{k: v for k, v in options.items() if k in takes})

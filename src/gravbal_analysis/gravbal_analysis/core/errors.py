"""The error a request gets when it cannot be answered, and the checks every request shares."""

import numpy as np

__all__ = ['RequestError', 'check_mechanism', 'check_values', 'echo']


def echo(value, limit: int = 80) -> str:
    """repr of ``value`` cut to ``limit`` characters: a message never echoes a huge request."""
    text = repr(value.tolist() if isinstance(value, np.ndarray) else value)
    return text if len(text) <= limit else text[:limit - 3] + '...'


class RequestError(ValueError):
    """A request the analysis cannot answer; the message says why."""


def check_mechanism(mechanism: str, mechanisms, robot: str) -> str:
    """``mechanism`` if it is one of ``mechanisms``, else RequestError naming the choices.
    ``mechanisms`` with a ``check`` method (a serial arm's, :class:`mechanisms.spec.MechanismNames`,
    which also takes joint:mechanism pairs) checks it: the canonical spelling, or its error."""
    check = getattr(mechanisms, 'check', None)
    if check is not None:
        return check(mechanism)
    if mechanism not in mechanisms:
        raise RequestError(f'unknown mechanism {echo(mechanism)} for {robot}: '
                           f'use one of {", ".join(mechanisms)}')
    return mechanism


def check_values(values, joint_names, what: str, robot: str, allow_empty: bool = False):
    """One finite value per joint as an array (None if empty and ``allow_empty``)."""
    v = np.asarray(list(values), float)
    n = len(joint_names)
    if allow_empty and v.size == 0:
        return None
    if v.shape != (n,):
        raise RequestError(f'{what}: {robot} needs {n} values ({", ".join(joint_names)}), '
                           f'got {v.size}')
    if not np.all(np.isfinite(v)):
        raise RequestError(f'{what} must be finite numbers, got {echo(v)}')
    return v

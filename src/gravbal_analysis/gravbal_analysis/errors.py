"""The error a request gets when it cannot be answered."""

__all__ = ['RequestError']


class RequestError(ValueError):
    """A request the analysis cannot answer; the message says why."""

"""nodes/memory.py: the reply size that decides whether a service event carries its contents,
against the serialised message's own length; the glibc calls."""
import pytest
from rclpy.serialization import serialize_message

from gravbal_analysis.nodes.memory import (fix_mmap_threshold, reply_bytes, rss_bytes, trim)
from gravbal_msgs.srv import EvaluateWorkspace


@pytest.mark.parametrize('n', [0, 10, 1000, 100_000])
def test_reply_bytes_is_the_serialised_size_of_the_arrays(n):
    r = EvaluateWorkspace.Response()
    r.acceleration_radius = [1.0] * n
    r.force_radius = [2.0] * n
    r.elastic_displacement = [0.5] * (6 * n)
    r.inside = [True] * n
    r.message = 'x' * 50
    cdr = len(serialize_message(r))
    empty = len(serialize_message(EvaluateWorkspace.Response()))
    # 8 bytes a float, 1 a bool, 1 a character; CDR adds at most 8 bytes of alignment a field
    assert reply_bytes(r) == 8 * 8 * n + n + 50
    assert abs((cdr - empty) - reply_bytes(r)) <= 8 * 4


def test_glibc_calls():
    assert fix_mmap_threshold() is True
    assert trim() in (True, False)            # 1 if memory was released, 0 if none was
    assert 10 * 2 ** 20 < rss_bytes() < 10 * 2 ** 30

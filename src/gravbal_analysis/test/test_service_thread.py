"""nodes.service_thread: services answered by a thread of their own, no executor spinning the
serving node (in process: a server node nobody spins, a client node spun here)."""
import os
import sys
import time
from pathlib import Path

import pytest

os.environ.setdefault('ROS_DOMAIN_ID', str(101 + os.getpid() % 100))
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'

import rclpy  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.qos import QoSProfile  # noqa: E402
from rclpy.service_introspection import ServiceIntrospectionState  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402

from gravbal_analysis.nodes.service_thread import ServiceThread  # noqa: E402

# the workspace tests' stall waits (test/waiting.py): a wait ends when done or on a stall
sys.path.insert(0, str(Path(__file__).resolve().parents[3] / 'test'))
from waiting import wait_for  # noqa: E402


@pytest.fixture
def pair():
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    server = rclpy.create_node(f'st_server_{os.getpid()}', context=ctx)
    client = rclpy.create_node(f'st_client_{os.getpid()}', context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(client)
    yield server, client, ex
    ex.shutdown()
    client.destroy_node()
    server.destroy_node()
    rclpy.try_shutdown(context=ctx)


def _call(cli, ex, window=None):
    """The reply of one Trigger call (waited for with the stall wait), or, with ``window``
    (s): a fixed window to see that no reply comes, the reply or None."""
    def spin():
        ex.spin_once(timeout_sec=0.05)
    wait_for(cli.service_is_ready, what='the service', spin=spin)
    fut = cli.call_async(Trigger.Request())
    if window is None:
        wait_for(fut.done, what='the reply', spin=spin)
        return fut.result()
    end = time.monotonic() + window
    while not fut.done() and time.monotonic() < end:
        spin()
    if not fut.done():
        cli.remove_pending_request(fut)
        return None
    return fut.result()


def test_answers_in_order_survives_a_raising_callback_and_stops(pair):
    server, client, ex = pair
    seen = []

    def answer(req, resp):
        seen.append(len(seen))
        if len(seen) == 3:
            raise RuntimeError('a bug in one request')
        resp.success, resp.message = True, f'call {len(seen)}'
        return resp
    st = ServiceThread(server, [(Trigger, 'st_trigger', answer)]).start()
    cli = client.create_client(Trigger, '/st_trigger')
    replies = [_call(cli, ex, window=2.0) if k == 2 else _call(cli, ex) for k in range(6)]
    assert [r.message if r else None for r in replies] == [
        'call 1', 'call 2', None, 'call 4', 'call 5', 'call 6']
    assert st.answered == 5 and st.thread.is_alive()
    # the executor never takes these services: they are the thread's alone
    assert all(not st.group.can_execute(s) for s in st.services)
    assert st.stop(5.0) and not st.thread.is_alive()
    assert _call(cli, ex, window=1.0) is None    # nobody answers now
    assert len(seen) == 6


def test_service_events_are_published_as_from_an_executor(pair):
    server, client, ex = pair

    def answer(req, resp):
        resp.success, resp.message = True, 'ok'
        return resp
    st = ServiceThread(server, [(Trigger, 'st_events', answer)])
    st.services[0].configure_introspection(server.get_clock(), QoSProfile(depth=100),
                                           ServiceIntrospectionState.CONTENTS)
    events = []
    client.create_subscription(Trigger.Event, '/st_events/_service_event', events.append,
                               QoSProfile(depth=100))
    st.start()
    wait_for(lambda: server.count_subscribers('/st_events/_service_event') >= 1,
             what='the event subscriber', spin=lambda: ex.spin_once(timeout_sec=0.05))
    cli = client.create_client(Trigger, '/st_events')
    for _ in range(3):
        assert _call(cli, ex).message == 'ok'
    count = lambda: len([e for e in events if e.info.event_type in (1, 2)])  # noqa: E731
    wait_for(lambda: count() >= 6, count, what='six events',
             spin=lambda: ex.spin_once(timeout_sec=0.05))
    got = [e.info.event_type for e in events if e.info.event_type in (1, 2)]
    assert got == [1, 2] * 3          # REQUEST_RECEIVED, RESPONSE_SENT for each call
    assert [e.response[0].message for e in events if e.info.event_type == 2] == ['ok'] * 3
    assert st.stop(5.0)

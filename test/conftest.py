"""Workspace-level tests: real node processes, called from this process as a user would.

Every test session uses its own ROS_DOMAIN_ID and localhost-only discovery, and stops every
process it starts.
"""
import os

import pytest

os.environ['ROS_DOMAIN_ID'] = os.environ.get('GRAVBAL_TEST_DOMAIN_ID', str(1 + os.getpid() % 100))
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'

import rclpy  # noqa: E402

from gravbal_analysis.nodes.client import ServiceCaller, executable, start_node  # noqa: E402
from waiting import STALL_S, STARTUP_S, stop_all  # noqa: E402


class Caller(ServiceCaller):
    """ServiceCaller with the allowances of test/waiting.py: a service of a process that is
    starting is waited for with the start-up allowance (STARTUP_S), and a call of a service that
    is up must answer within the stall allowance (STALL_S: one RPC)."""

    def wait(self, srv_type, name, timeout: float = STARTUP_S) -> bool:
        return super().wait(srv_type, name, timeout)

    def call(self, srv_type, name, timeout: float = STALL_S, **fields):
        if not self.wait(srv_type, name):
            raise TimeoutError(f'service {name} not available after {STARTUP_S:g} s')
        return super().call(srv_type, name, timeout, **fields)


@pytest.fixture(scope='session')
def ros_node():
    rclpy.init()
    node = rclpy.create_node('gravbal_test_client')
    yield node
    node.destroy_node()
    rclpy.try_shutdown()


@pytest.fixture(scope='session')
def caller(ros_node):
    return Caller(ros_node)


@pytest.fixture(scope='module')
def processes():
    """Start node processes; all are stopped at the end of the module that started them (a
    session-long one served the next modules too: a leftover /puma560/sim answered the
    ``gravbal up`` of a later module, and a module's analyser kept serving /evaluate_posture
    beside the next module's)."""
    started = []

    def start(package, name, params=None, ns=None):
        proc = start_node(executable(package, name), env=dict(os.environ), params=params, ns=ns)
        started.append(proc)
        return proc

    yield start
    stop_all(started)            # at once: one after another, each waits for the others

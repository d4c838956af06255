"""Calling gravbal's services from Python (the demo, the tests, users' scripts).

Spins with ``spin_once`` until the reply arrives (PLATFORM.md: ``spin_until_future_complete``
with a timeout costs 6-9 ms per call).
"""
from __future__ import annotations

import os
import subprocess
import sys
import time

import rclpy

__all__ = ['ServiceCaller', 'executable', 'start_node', 'stop_process']


class ServiceCaller:
    """Synchronous service calls from one rclpy node."""

    def __init__(self, node):
        self.node = node
        self._clients = {}

    def client(self, srv_type, name):
        key = (srv_type, name)
        if key not in self._clients:
            self._clients[key] = self.node.create_client(srv_type, name)
        return self._clients[key]

    def wait(self, srv_type, name, timeout: float = 30.0) -> bool:
        cli = self.client(srv_type, name)
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if cli.service_is_ready():
                return True
            rclpy.spin_once(self.node, timeout_sec=0.05)
        return False

    def call(self, srv_type, name, timeout: float = 30.0, **fields):
        cli = self.client(srv_type, name)
        if not self.wait(srv_type, name, timeout):
            raise TimeoutError(f'service {name} not available after {timeout} s')
        req = srv_type.Request()
        for k, v in fields.items():
            setattr(req, k, v)
        fut = cli.call_async(req)
        deadline = time.monotonic() + timeout
        while not fut.done():
            if time.monotonic() > deadline:
                cli.remove_pending_request(fut)
                raise TimeoutError(f'service {name} did not answer within {timeout} s')
            rclpy.spin_once(self.node, timeout_sec=0.05)
        return fut.result()


def executable(package: str, name: str) -> list:
    """Command line of an installed executable (install/<pkg>/lib/<pkg>/<name>), or the module."""
    try:
        from ament_index_python.packages import get_package_prefix
        path = os.path.join(get_package_prefix(package), 'lib', package, name)
        if os.access(path, os.X_OK):
            return [path]
    except Exception:  # noqa: BLE001 - not installed: run from the source tree
        pass
    module = {'analyser': 'gravbal_analysis.nodes.analyser_node',
              'balancer': 'gravbal_analysis.nodes.balancer_node',
              'recorder': 'gravbal_analysis.nodes.recorder_node',
              'player': 'gravbal_analysis.nodes.player_node',
              'gravbal': 'gravbal_analysis.cli.main',
              'sim': 'gravbal_sim.sim_node'}[name]
    return [sys.executable, '-m', module]


def start_node(cmd: list, env: dict | None = None, params: dict | None = None,
               ns: str | None = None, **popen):
    """Start a node process with ``--ros-args -p name:=value`` parameters and a namespace."""
    ros_args = [a for k, v in (params or {}).items() for a in ('-p', f'{k}:={v}')]
    if ns:
        ros_args += ['-r', f'__ns:={ns}']
    cmd = list(cmd) + (['--ros-args'] + ros_args if ros_args else [])
    return subprocess.Popen(cmd, env=env, **popen)


def stop_process(proc, timeout: float = 10.0) -> int:
    """SIGTERM (rclpy shuts down cleanly on it), then SIGKILL if it does not stop."""
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout)
    return proc.returncode

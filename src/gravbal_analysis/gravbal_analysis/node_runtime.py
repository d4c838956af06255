"""Running a gravbal node process: init, spin until SIGINT/SIGTERM, clean shutdown.

rclpy's own signal handlers shut the context down on SIGINT and SIGTERM. The executor is spun
with a short timeout so the loop also notices a shutdown that races with the wait set's
creation (rclpy then raises RCLError "context is not valid" instead of returning).
"""
from __future__ import annotations

import sys

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

__all__ = ['run_node']


def run_node(factory, args=None, startup_errors=(ValueError, FileNotFoundError)) -> int:
    """Create the node with ``factory()`` and spin it; returns the process exit code.

    A configuration error raised by the factory (one of ``startup_errors``) is printed and gives
    exit code 2.
    """
    rclpy.init(args=args)
    try:
        node = factory()
    except startup_errors as exc:
        print(f'{getattr(factory, "__name__", "node")}: {exc}', file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        while rclpy.ok():
            executor.spin_once(timeout_sec=0.25)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:  # noqa: BLE001 - the shutdown race surfaces as RCLError
        if rclpy.ok():
            raise
    finally:
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
        rclpy.try_shutdown()
    return 0

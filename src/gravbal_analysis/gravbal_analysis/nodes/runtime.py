"""Running a gravbal node process: init, spin until SIGINT/SIGTERM, clean shutdown.

rclpy's own signal handlers shut the context down on SIGINT and SIGTERM. The executor is spun
with a short timeout so the loop also notices a shutdown that races with the wait set's
creation (rclpy then raises RCLError "context is not valid" instead of returning).

Before ``rclpy.init`` the node loads gravbal's Fast DDS service profile (``use_service_profile``) so
that a service answer is not lost to a client whose response reader is matched late.
"""
from __future__ import annotations

import os
import sys
from pathlib import Path

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

from ..core.share import package_file

__all__ = ['run_node', 'use_service_profile', 'SERVICE_PROFILE']

SERVICE_PROFILE = 'config/fastdds_services.xml'
PROFILE_VARIABLES = ('FASTRTPS_DEFAULT_PROFILES_FILE', 'FASTDDS_DEFAULT_PROFILES_FILE')
FASTDDS_RMWS = ('rmw_fastrtps_cpp', 'rmw_fastrtps_dynamic_cpp')


def use_service_profile(environ=os.environ):
    """Point Fast DDS at ``config/fastdds_services.xml`` unless the user chose a profile file or
    another middleware; returns the path set, or None when the environment is left alone.

    The profile raises the time a service's response writer waits for the client's response
    reader to be matched from Fast DDS's 100 ms to 1 s (see the XML file for why).
    """
    if any(environ.get(v) for v in PROFILE_VARIABLES):
        return None
    if environ.get('RMW_IMPLEMENTATION', FASTDDS_RMWS[0]) not in FASTDDS_RMWS:
        return None
    path = package_file('gravbal_analysis', SERVICE_PROFILE, Path(__file__).parents[2])
    environ['FASTRTPS_DEFAULT_PROFILES_FILE'] = str(path)
    return str(path)


def run_node(factory, args=None, startup_errors=(ValueError, FileNotFoundError),
             executor=None) -> int:
    """Create the node with ``factory()`` and spin it; returns the process exit code.

    A configuration error raised by the factory (one of ``startup_errors``) is printed and gives
    exit code 2. ``executor(node)`` makes the executor (default: a SingleThreadedExecutor; the
    analyser's is a MultiThreadedExecutor, so that its long jobs wait in their own threads).
    """
    use_service_profile()
    rclpy.init(args=args)
    try:
        node = factory()
    except startup_errors as exc:
        print(f'{getattr(factory, "__name__", "node")}: {exc}', file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    executor = executor(node) if executor is not None else SingleThreadedExecutor()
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

"""``gravbal``: bring the suite up without ros2 launch, run the demo, inspect and repair bags.

    gravbal up [--params FILE] [--output-dir DIR] [--duration S] [--log-dir DIR]
    gravbal demo [demo options]
    gravbal sweep ROBOT MECHANISM [sweep options]   (docs/sweep.md)
    gravbal bag info BAG
    gravbal bag reindex BAG

``up`` starts one process per node of the parameter file (default: the package's
config/gravbal.yaml; see its header), consumers first (analyser, recorder, balancers), waits
until the balancers and the recorder subscribe to the simulators' topics, starts the
simulators (their ~/start service), and runs until SIGINT or SIGTERM (or ``--duration``). It then
stops the nodes producers first, each with SIGTERM, so the bag is closed with everything
published, and prints what was recorded. ``--output-dir DIR`` puts the recorder's bag and the
analyser's plots in DIR.
"""
from __future__ import annotations

import argparse
import os
import signal
import sys
import time
from pathlib import Path

from .suite import Suite
from .summary import print_recorded

__all__ = ['main']


def cmd_up(args) -> int:
    """Bring the suite up; SIGINT/SIGTERM at any time, even during the start, stops it (the
    nodes producers first, see cli.suite) within the nodes' own stop times."""
    stop = {'now': False}

    def on_signal(signum, frame):
        stop['now'] = True
    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    suite = Suite(args.params, args.output_dir, None, args.log_dir)
    print(f'gravbal up: {len(suite.specs)} nodes from {suite.params_file} '
          f'(ROS_DOMAIN_ID={os.environ.get("ROS_DOMAIN_ID", "0")})', flush=True)
    suite.start()
    rc = 0
    node = None
    try:
        if not stop['now']:
            import rclpy
            from rclpy.signals import SignalHandlerOptions
            rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
            node = rclpy.create_node('gravbal_up')
        if not stop['now']:
            for w in suite.wait_ready(node, args.timeout, lambda: stop['now']):
                print(f'warning: {w}', flush=True)
        if not stop['now']:
            print('running: ' + ', '.join(suite.procs) + (f'; recording to {suite.bag_path}'
                                                           if suite.bag_path else ''), flush=True)
        t_end = time.monotonic() + args.duration if args.duration > 0 else float('inf')
        while not stop['now'] and time.monotonic() < t_end:
            time.sleep(0.1)
            suite.check_alive()
    except (RuntimeError, TimeoutError) as exc:
        print(f'gravbal up: {exc}', file=sys.stderr, flush=True)
        rc = 1
    finally:
        if node is not None:
            import rclpy
            node.destroy_node()
            rclpy.try_shutdown()
        print('stopping ...', flush=True)
        codes = suite.stop()
        print('stopped: ' + ', '.join(f'{k} ({v})' for k, v in codes.items()), flush=True)
        rc = rc or int(any(v not in (0, -signal.SIGTERM) for v in codes.values()))
    if suite.bag_path and suite.bag_path.is_dir():
        from ..bag.schema import BagError
        try:
            print_recorded(suite.bag_path)
        except BagError as exc:
            print(f'bag: {suite.bag_path}: {exc}', flush=True)
            rc = rc or 1
    return rc


def cmd_bag(args) -> int:
    """``info``: what the bag holds (and whether it was closed); ``reindex``: finish or repair
    every file (bag.reindex), then the same. Exit code 1 when the bag cannot be read or a file
    was refused."""
    from ..bag.reindex import reindex
    from ..bag.schema import BagError
    rc = 0
    try:
        if args.action == 'reindex':
            results = reindex(args.bag)
            for r in results.values():
                print(r.line())
            rc = int(any(r.state == 'refused' for r in results.values()))
        print_recorded(Path(args.bag))
    except (BagError, OSError) as exc:
        print(f'gravbal bag {args.action}: {exc}', file=sys.stderr)
        return 1
    return rc


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ['demo']:
        from .demo import main as demo_main
        return demo_main(argv[1:])
    if argv[:1] == ['sweep']:
        from .sweep import main as sweep_main
        return sweep_main(argv[1:])
    ap = argparse.ArgumentParser(prog='gravbal', description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest='command', required=True)
    up = sub.add_parser('up', help='bring up the whole suite until SIGINT/SIGTERM')
    up.add_argument('--params', help='parameter YAML (default: config/gravbal.yaml)')
    up.add_argument('--output-dir', help='where the bag and the plots go')
    up.add_argument('--duration', type=float, default=0.0, help='stop after S seconds (0: run '
                    'until SIGINT/SIGTERM)')
    up.add_argument('--log-dir', help='write each node\'s output to DIR/<node>.log')
    up.add_argument('--timeout', type=float, default=60.0, help='s to wait for the nodes')
    sub.add_parser('demo', help='the demo (gravbal demo --help)')
    sub.add_parser('sweep', help='a design sweep (gravbal sweep --help)')
    bag = sub.add_parser('bag', help='inspect or repair a bag')
    bag.add_argument('action', choices=('info', 'reindex'))
    bag.add_argument('bag', help='bag directory (or one .mcap file)')
    args = ap.parse_args(argv)
    if args.command == 'up':
        return cmd_up(args)
    return cmd_bag(args)


if __name__ == '__main__':
    sys.exit(main())

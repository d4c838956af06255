"""``gravbal``: bring the suite up without ros2 launch, run the demo, inspect and repair bags.

    gravbal up [--params FILE] [--output-dir DIR] [--duration S] [--log-dir DIR]
    gravbal demo [demo options]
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
import ctypes
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import yaml

__all__ = ['NodeSpec', 'Suite', 'load_suite', 'default_params_file', 'print_live_summary',
           'torque_reductions', 'main']

PACKAGES = {'sim': 'gravbal_sim', 'balancer': 'gravbal_analysis', 'analyser': 'gravbal_analysis',
            'recorder': 'gravbal_analysis', 'player': 'gravbal_analysis'}
START_ORDER = ('analyser', 'recorder', 'balancer', 'player', 'sim')
STOP_ORDER = ('sim', 'player', 'balancer', 'recorder', 'analyser')


def default_params_file() -> Path:
    from .share import package_file
    return package_file('gravbal_analysis', 'config/gravbal.yaml', Path(__file__).parents[1])


@dataclass
class NodeSpec:
    fqn: str                     # /namespace/name
    namespace: str
    name: str
    params: dict = field(default_factory=dict)

    @property
    def package(self) -> str:
        return PACKAGES[self.name]


def load_suite(params_file) -> list:
    """The nodes of a parameter file, in start order; ValueError naming a bad key."""
    with open(params_file, encoding='utf-8') as f:
        raw = yaml.safe_load(f) or {}
    specs = []
    for key, body in raw.items():
        parts = [p for p in str(key).split('/') if p]
        if not parts or parts[-1] not in PACKAGES or not isinstance(body, dict):
            raise ValueError(f'{params_file}: {key!r} is not /<namespace>/<node> with node one of '
                             f'{", ".join(PACKAGES)}')
        specs.append(NodeSpec('/' + '/'.join(parts), '/' + '/'.join(parts[:-1]), parts[-1],
                              dict(body.get('ros__parameters', {}))))
    if len({s.fqn for s in specs}) != len(specs):
        raise ValueError(f'{params_file}: a node appears twice')
    return sorted(specs, key=lambda s: START_ORDER.index(s.name))


def _die_with_parent():
    """Children get SIGTERM when the bring-up dies (Linux), even by SIGKILL."""
    try:
        ctypes.CDLL('libc.so.6', use_errno=True).prctl(1, signal.SIGTERM)   # PR_SET_PDEATHSIG
    except OSError:
        pass


class Suite:
    """The processes of one bring-up."""

    def __init__(self, params_file=None, output_dir=None, env=None, log_dir=None,
                 bag_name=None):
        from .bag import bag_name as _bag_name
        from .client import executable
        self.params_file = Path(params_file or default_params_file()).resolve()
        self.specs = load_suite(self.params_file)
        self.env = dict(os.environ if env is None else env)
        self.output_dir = Path(output_dir).resolve() if output_dir else None
        self.log_dir = Path(log_dir) if log_dir else None
        self.bag_name = bag_name or _bag_name()
        self.procs = {}
        self._executable = executable
        rec = next((s for s in self.specs if s.name == 'recorder'), None)
        self.bag_path = None
        if rec is not None:
            out = self.output_dir or Path(rec.params.get('output_dir', 'bags'))
            self.bag_path = (Path(out) / self.bag_name).resolve()

    def _overrides(self, spec) -> list:
        p = {}
        if spec.name == 'sim':
            p['autostart'] = 'false'
            p['wait_for_subscribers'] = self.expected_subscribers(spec)
        if spec.name == 'recorder':
            p['bag_name'] = self.bag_name
            if self.output_dir:
                p['output_dir'] = str(self.output_dir)
        if spec.name == 'analyser' and self.output_dir:
            p['output_dir'] = str(self.output_dir)
        return [a for k, v in p.items() for a in ('-p', f'{k}:={v}')]

    def start(self):
        for s in self.specs:
            cmd = self._executable(s.package, s.name) + [
                '--ros-args', '-r', f'__ns:={s.namespace}', '-r', f'__node:={s.name}',
                '--params-file', str(self.params_file)] + self._overrides(s)
            out = None
            if self.log_dir:
                self.log_dir.mkdir(parents=True, exist_ok=True)
                out = open(self.log_dir / (s.fqn.strip('/').replace('/', '_') + '.log'), 'w')
            self.procs[s.fqn] = subprocess.Popen(
                cmd, env=self.env, stdout=out, stderr=subprocess.STDOUT if out else None,
                start_new_session=True, preexec_fn=_die_with_parent)
            if out:
                out.close()

    def sims(self):
        return [s for s in self.specs if s.name == 'sim']

    def expected_subscribers(self, sim) -> int:
        """Balancers of the sim's robot, plus the recorder."""
        robot = sim.params.get('robot', 'puma560')
        return sum(s.name == 'balancer' and s.params.get('robot', 'puma560') == robot
                   for s in self.specs) + any(s.name == 'recorder' for s in self.specs)

    def wait_ready(self, node, timeout: float = 60.0) -> list:
        """Wait until every sim's topic has its balancers and the recorder subscribed, and the
        balancers' output the recorder; then start the sims (which also hold their trajectory
        until their publisher has matched those subscribers). Returns warnings."""
        import rclpy
        from std_srvs.srv import Trigger

        from .client import ServiceCaller
        recorder = any(s.name == 'recorder' for s in self.specs)
        want = {}
        for sim in self.sims():
            robot = sim.params.get('robot', 'puma560')
            want[sim.params.get('topic') or f'/{robot}/joint_states'] = \
                self.expected_subscribers(sim)
        if recorder:
            for b in (s for s in self.specs if s.name == 'balancer'):
                want[b.params.get('output_topic', '/balance_torque')] = 1
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline and not all(
                node.count_subscribers(t) >= n for t, n in want.items()):
            rclpy.spin_once(node, timeout_sec=0.1)
            self.check_alive()
        warnings = [f'{t}: {node.count_subscribers(t)} of {n} subscribers'
                    for t, n in want.items() if node.count_subscribers(t) < n]
        caller = ServiceCaller(node)
        for sim in self.sims():
            r = caller.call(Trigger, f'{sim.fqn}/start', timeout=max(1.0, deadline
                                                                     - time.monotonic()))
            if not r.success:
                warnings.append(f'{sim.fqn}/start: {r.message}')
        return warnings

    def check_alive(self):
        dead = {k: p.returncode for k, p in self.procs.items() if p.poll() is not None}
        if dead:
            raise RuntimeError(f'nodes exited early: {dead} (see their output'
                               + (f' in {self.log_dir}' if self.log_dir else '') + ')')

    def stop(self, timeout: float = 20.0) -> dict:
        """SIGTERM producers first, each waited for; SIGKILL what does not stop."""
        codes = {}
        for kind in STOP_ORDER:
            group = [s.fqn for s in self.specs if s.name == kind and s.fqn in self.procs]
            for fqn in group:
                if self.procs[fqn].poll() is None:
                    self.procs[fqn].terminate()
            for fqn in group:
                p = self.procs[fqn]
                try:
                    p.wait(timeout)
                except subprocess.TimeoutExpired:
                    p.kill()
                    p.wait(timeout)
                codes[fqn] = p.returncode
            if kind == 'balancer' and group:
                time.sleep(0.5)       # the recorder takes the last messages off the wire
        return codes


def print_recorded(bag_path):
    from .bag import bag_summary
    summary = bag_summary(bag_path)
    print(f'bag: {bag_path}')
    for topic, (typ, n) in sorted(summary.items()):
        print(f'  {topic:<40s} {n:8d}  {typ}')
    return summary


def torque_reductions(bag_path) -> dict:
    """Actuator torques along the recorded motions, without and with the mechanism.

    {(robot, mechanism): dict(joints, unbalanced, balanced, gravity, states, recorded)} with,
    per joint, (max |tau|, rms tau) of: the unbalanced robot (the JointState effort, its inverse
    dynamics), the balanced robot (BalanceTorque residual, same motion), and g(q); ``states`` is
    the number of BalanceTorques, ``recorded`` that of the robot's JointStates in the bag (fewer
    states than recorded: the balancer fell behind the stream).
    """
    import numpy as np
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState

    from gravbal_msgs.msg import BalanceTorque

    from .bag import read_bag
    effort, bal, recorded = {}, {}, {}
    for m in read_bag(bag_path):
        if m.topic == '/balance_torque':
            b = deserialize_message(m.data, BalanceTorque)
            names, g, r = bal.setdefault((b.robot, b.mechanism), (list(b.joint_names), [], []))
            g.append(list(b.gravity_torque))
            r.append(list(b.residual_torque))
        elif m.topic.endswith('/joint_states'):
            robot = m.topic.strip('/').split('/')[0]
            recorded[robot] = recorded.get(robot, 0) + 1
            js = deserialize_message(m.data, JointState)
            if len(js.effort) == len(js.name):
                effort.setdefault(robot, []).append(list(js.effort))

    def stats(x):
        x = np.array(x)
        return np.abs(x).max(0), np.sqrt((x ** 2).mean(0))
    out = {}
    for (robot, mech), (names, g, r) in bal.items():
        out[(robot, mech)] = dict(joints=names, balanced=stats(r), gravity=stats(g),
                                  unbalanced=stats(effort[robot]) if robot in effort else None,
                                  states=len(r), recorded=recorded.get(robot, 0))
    return out


def print_live_summary(bag_path, plots_dir=None):
    """Messages recorded per topic, torque reductions along the simulated motions, and where
    the bag and the plots are."""
    print('\n== recorded ==')
    print_recorded(bag_path)
    print('\n== actuator torques along the simulated trajectories (N m) ==')
    print('unbalanced: the robot without the mechanism (the JointState effort, inverse dynamics);'
          '\nbalanced: with it (BalanceTorque residual: the balanced robot\'s inverse dynamics of '
          'the same motion); g: gravity alone')
    print(f'{"robot":<8s} {"mechanism":<14s} {"joint":<8s} {"max unbal":>9s} {"max bal":>8s} '
          f'{"red.":>6s}  {"rms unbal":>9s} {"rms bal":>8s} {"red.":>6s}  {"max |g|":>8s}')

    def red(a, b):
        return f'{100 * (1 - b / a):5.1f}%' if a > 1e-9 else '     -'
    for (robot, mech), d in sorted(torque_reductions(bag_path).items()):
        (bm, br), (gm, _) = d['balanced'], d['gravity']
        um, ur = d['unbalanced'] if d['unbalanced'] is not None else (gm * float('nan'),) * 2
        for k, name in enumerate(d['joints']):
            print(f'{robot:<8s} {mech:<14s} {name:<8s} {um[k]:9.2f} {bm[k]:8.2f} '
                  f'{red(um[k], bm[k])}  {ur[k]:9.2f} {br[k]:8.2f} {red(ur[k], br[k])}  '
                  f'{gm[k]:8.2f}')
        if d['states'] >= d['recorded']:      # also: no JointStates recorded
            print(f'{"":<23s} ({d["states"]} states)')
        else:
            print(f'{"":<23s} ({d["states"]} states balanced of {d["recorded"]} recorded: the '
                  'balancer fell behind the stream and dropped the rest)')
    print(f'\nbag: {bag_path}\n  (gravbal bag info {bag_path}; on a full ROS 2 install: '
          f'ros2 bag play {bag_path})')
    if plots_dir:
        print(f'plots and node logs: {plots_dir}')


def cmd_up(args) -> int:
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    stop = {'now': False}

    def on_signal(signum, frame):
        stop['now'] = True
    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    suite = Suite(args.params, args.output_dir, None, args.log_dir)
    print(f'gravbal up: {len(suite.specs)} nodes from {suite.params_file} '
          f'(ROS_DOMAIN_ID={os.environ.get("ROS_DOMAIN_ID", "0")})', flush=True)
    suite.start()
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node('gravbal_up')
    rc = 0
    try:
        for w in suite.wait_ready(node, args.timeout):
            print(f'warning: {w}', flush=True)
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
        node.destroy_node()
        rclpy.try_shutdown()
        codes = suite.stop()
        print('stopped: ' + ', '.join(f'{k} ({v})' for k, v in codes.items()), flush=True)
        rc = rc or int(any(v not in (0, -signal.SIGTERM) for v in codes.values()))
    if suite.bag_path and (suite.bag_path / 'metadata.yaml').is_file():
        print_recorded(suite.bag_path)
    return rc


def cmd_bag(args) -> int:
    from .bag import BagError, reindex
    if args.action == 'reindex':
        try:
            report = reindex(args.bag)
        except BagError as exc:
            print(f'gravbal bag reindex: {exc}', file=sys.stderr)
            return 1
        for name, (n, state) in report.items():
            print(f'{name}: {n} messages ({state})')
    print_recorded(Path(args.bag))
    return 0


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ['demo']:
        from .demo import main as demo_main
        return demo_main(argv[1:])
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
    bag = sub.add_parser('bag', help='inspect or repair a bag')
    bag.add_argument('action', choices=('info', 'reindex'))
    bag.add_argument('bag', help='bag directory')
    args = ap.parse_args(argv)
    if args.command == 'up':
        return cmd_up(args)
    return cmd_bag(args)


if __name__ == '__main__':
    sys.exit(main())

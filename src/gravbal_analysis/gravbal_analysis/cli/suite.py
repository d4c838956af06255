"""The bring-up of the suite (``gravbal up``, the demo): nodes of a parameter file, started as
processes consumers first, the simulators started once everything they feed is subscribed,
stopped producers first.

Nothing is lost at the start: once the graph shows the balancers and the recorder subscribed,
each simulator is told to hold its trajectory until its publisher is matched by every
subscription the graph then shows on its topic, and each balancer to queue the states it takes
until its /balance_torque publisher is matched by every subscription on that topic (their
``wait_for_subscribers``; a count of all, so that a subscriber the bring-up does not know of
cannot stand in for the recorder); then the simulators start. The first JointState of a run
and its BalanceTorque are both in the bag. Nothing is lost at the stop: the nodes get SIGTERM
producers first (simulators, player, balancers, analyser, recorder), each kind waited for; a simulator exits once its subscribers
have acknowledged every state, a balancer once it has published what it had queued and that is
acknowledged, and the recorder once no message has come for a while (``runtime.run_node``).
"""
from __future__ import annotations

import ctypes
import os
import signal
import subprocess
import time
from dataclasses import dataclass, field
from pathlib import Path

import yaml

__all__ = ['NodeSpec', 'Suite', 'load_suite', 'default_params_file', 'START_ORDER', 'STOP_ORDER']

PACKAGES = {'sim': 'gravbal_sim', 'balancer': 'gravbal_analysis', 'analyser': 'gravbal_analysis',
            'recorder': 'gravbal_analysis', 'player': 'gravbal_analysis'}
START_ORDER = ('analyser', 'recorder', 'balancer', 'player', 'sim')
STOP_ORDER = ('sim', 'player', 'balancer', 'analyser', 'recorder')


def default_params_file() -> Path:
    from ..core.share import package_file
    return package_file('gravbal_analysis', 'config/gravbal.yaml', Path(__file__).parents[2])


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


def _set_integer(caller, fqn: str, name: str, value: int, timeout: float):
    """Set an integer parameter of a node; the reason if refused, else ''."""
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    v = ParameterValue(type=ParameterType.PARAMETER_INTEGER, integer_value=int(value))
    r = caller.call(SetParameters, f'{fqn}/set_parameters', timeout=timeout,
                    parameters=[Parameter(name=name, value=v)]).results[0]
    return '' if r.successful else r.reason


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
        from ..bag.writer import bag_name as _bag_name
        from ..nodes.client import executable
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
        if spec.name == 'balancer' and any(s.name == 'recorder' for s in self.specs):
            p['wait_for_subscribers'] = 1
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

    @staticmethod
    def sim_topic(sim) -> str:
        """The JointState topic of a sim: its ``topic``, or /<robot>/joint_states (a URDF's
        robot is its <robot name>)."""
        from ..robots.loader import robot_name
        return sim.params.get('topic') or \
            f'/{robot_name(sim.params.get("robot", "puma560"))}/joint_states'

    def expected_subscribers(self, sim) -> int:
        """Balancers of the sim's robot, plus the recorder."""
        from ..robots.loader import robot_name       # a URDF's robot is its <robot name>
        robot = robot_name(sim.params.get('robot', 'puma560'))
        return sum(s.name == 'balancer' and robot_name(s.params.get('robot', 'puma560')) == robot
                   for s in self.specs) + any(s.name == 'recorder' for s in self.specs)

    def wait_ready(self, node, timeout: float = 60.0, should_stop=lambda: False) -> list:
        """Wait until every sim's topic has its balancers and the recorder subscribed, and the
        balancers' output the recorder; then start the sims (which also hold their trajectory
        until their publisher has matched those subscribers). Returns warnings. Returns at once,
        without starting the sims, when ``should_stop()`` becomes true (a signal)."""
        import rclpy
        from std_srvs.srv import Trigger

        from ..nodes.client import ServiceCaller
        recorder = any(s.name == 'recorder' for s in self.specs)
        want = {self.sim_topic(sim): self.expected_subscribers(sim) for sim in self.sims()}
        if recorder:
            for b in (s for s in self.specs if s.name == 'balancer'):
                want[b.params.get('output_topic', '/balance_torque')] = 1
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline and not all(
                node.count_subscribers(t) >= n for t, n in want.items()):
            if should_stop():
                return []
            rclpy.spin_once(node, timeout_sec=0.1)
            self.check_alive()
        if should_stop():
            return []
        warnings = [f'{t}: {node.count_subscribers(t)} of {n} subscribers'
                    for t, n in want.items() if node.count_subscribers(t) < n]
        caller = ServiceCaller(node)
        # every subscription the graph shows now (ours and any other, a probe, rqt) must be
        # matched before the first state goes out: the sims and balancers hold for that many
        for spec, topic in [(b, b.params.get('output_topic', '/balance_torque'))
                            for b in self.specs if b.name == 'balancer'] + [
                (sim, self.sim_topic(sim)) for sim in self.sims()]:
            n = node.count_subscribers(topic)
            if n and not should_stop():
                why = _set_integer(caller, spec.fqn, 'wait_for_subscribers', n,
                                   max(1.0, deadline - time.monotonic()))
                if why:
                    warnings.append(f'{spec.fqn}: wait_for_subscribers {n}: {why}')
        for sim in self.sims():
            if should_stop():
                break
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

    def stop(self, timeout: float = 120.0) -> dict:
        """SIGTERM producers first, each kind waited for; SIGKILL what does not stop within
        ``timeout`` (longer than the nodes' own stop timeouts)."""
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
        return codes

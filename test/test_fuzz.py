"""Fuzz test (issue 9): hostile requests and parameter changes against the real node processes.

A fixed seed; at least 2,000 requests spread over the analyser's four services, interleaved
with hostile SetParameters on the analyser, then hostile SetParameters on every node of
``NODES`` (adding a node is one entry there). Asserted, for every call: the reply arrives within
``REPLY_BOUND`` (a liveness bound far above any answer's time, not a speed requirement); a
success reply holds only finite numbers within the ranges the ``.srv`` comments document
(read from the .srv files here, independently of the code's checks); a refusal has a message
(of bounded length). At the end no process has died.

Bounded: the counts below, small valid grids, service-life horizons of at most 3 years, and
neither 'worst' error signs (32 models per posture) nor the first-order deterioration method
(its service-life baseline takes 16 times the exact one's 0.5 s) among the valid parameter
values (both are tested in test_analyser_parameters.py).
"""
import math
import os
import random
import re
import time
from dataclasses import dataclass, field
from pathlib import Path

import pytest
import rclpy
from rcl_interfaces.msg import ParameterType
from rcl_interfaces.srv import DescribeParameters, GetParameters, ListParameters, SetParameters
from rclpy.parameter import Parameter, parameter_value_to_python

from gravbal_analysis.mechanisms import registry
from gravbal_analysis.mechanisms.pantograph import MECHANISMS as DELTA_MECHANISMS
from gravbal_analysis.nodes.client import executable, start_node
from gravbal_msgs.srv import (DesignBalancer, EvaluatePosture, EvaluateWorkspace,
                              ProjectServiceLife)
from waiting import STALL_S, stop_all

SEED = 20260913
N_REQUESTS = 2000            # over the four services
N_ANALYSER_PARAMETERS = 250  # SetParameters interleaved with them
N_NODE_PARAMETERS = 150      # SetParameters per node of NODES
REPLY_BOUND = 2 * STALL_S    # s (60 today, test/waiting.py): a reply later than this is lost
MAX_MESSAGE = 2000           # characters: a refusal explains itself without echoing the request
SRV_DIR = Path(__file__).resolve().parents[1] / 'src' / 'gravbal_msgs' / 'srv'
NS = '/fuzz'
ELBOW = math.atan2(-0.4331, 0.0203)      # the PUMA's elbow singularity (q3)
LINKS = {'a2': 0.4318, 'd4': 0.4331}     # wearing links' lengths, m (data/puma560.yaml)


@dataclass
class NodeEntry:
    """A node under test: how to start it and which parameter values are meaningful."""
    name: str
    package: str
    executable: str
    params: dict = field(default_factory=dict)
    valid: dict = field(default_factory=dict)      # parameter -> valid values to try
    skip: tuple = ('use_sim_time',)                # rclpy's own, not the node's
    known_failure: str = ''                        # an open defect: expected to fail (strict)


NODES = [
    NodeEntry('analyser', 'gravbal_analysis', 'analyser', valid={
        'robots': [['puma560', 'delta'], ['puma560'], ['delta', 'puma560'], ['delta']],
        'design': ['physical', 'thesis'],
        'counterweight_distances': [[], [0.3, 0.1], [0.01, 1.0], [0.2, 0.05]],
        'error_signs': ['positive', 'negative'],
        'deterioration_method': ['exact'],   # first_order: 16x slower service life
        'counterweight_wear_ratio': [[], [100.0, 100.0], [2.0, 3.0]],
        'parallelogram_wear_ratio': [[], [0.01, 0.01], [18.13, 9.3]],
        'service_introspection': ['contents', 'metadata', 'off'],
    }),
    NodeEntry('balancer', 'gravbal_analysis', 'balancer',
              params={'topic': f'{NS}/joint_states', 'output_topic': f'{NS}/balance_torque'},
              valid={'robot': ['puma560'], 'mechanism': ['none', 'parallelogram'],
                     'design': ['physical', 'thesis'], 'acceleration': ['effort', 'none']}),
    NodeEntry('sim', 'gravbal_sim', 'sim',
              params={'autostart': False, 'topic': f'{NS}/sim_joint_states'},
              valid={'rate': [250.0, 1000.0], 'loop': [True, False]}),
    NodeEntry('player', 'gravbal_analysis', 'player',        # 'bag': written by ``started``
              params={'exit_when_done': False}),
    NodeEntry('recorder', 'gravbal_analysis', 'recorder',    # its bag goes into the cwd
              params={'topics': f"['{NS}/played_joint_states']", 'services': '[]',
                      'discover_gravbal': False}),
]


def small_bag(directory: Path) -> Path:
    """A closed bag of three JointStates on one topic, for the player."""
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState

    from gravbal_analysis.bag.writer import BagWriter
    w = BagWriter(directory / 'small_bag')
    topic = f'{NS}/played_joint_states'
    w.add_topic(topic, 'sensor_msgs/msg/JointState')
    for k in range(3):
        msg = JointState(name=['joint_1'], position=[0.1 * k])
        w.write(topic, serialize_message(msg), log_time=(k + 1) * 10 ** 6)
    w.close()
    return w.path


# -- the documented ranges, read from the .srv comments ------------------------------------------
_RANGE = re.compile(r'range ([\[(])(-?inf|[-+\de.]+), (-?inf|[-+\de.]+)([\])])')
_NUMERIC = re.compile(r'^(float(32|64)|u?int(8|16|32|64))(\[\])?$')


def documented_ranges(srv: str) -> dict:
    """{reply field: (lo, hi, lo_open, hi_open)} of every numeric reply field of a .srv."""
    out, reply = {}, False
    for line in (SRV_DIR / f'{srv}.srv').read_text().splitlines():
        if line.strip() == '---':
            reply = True
            continue
        m = re.match(r'^(\S+)\s+(\w+)\s*(?:#(.*))?$', line)
        if not (reply and m and _NUMERIC.match(m.group(1))):
            continue
        r = _RANGE.search(m.group(3) or '')
        out[m.group(2)] = ((float(r.group(2)), float(r.group(3)), r.group(1) == '(',
                            r.group(4) == ')') if r else (-math.inf, math.inf, True, True))
    return out


RANGES = {s: documented_ranges(s) for s in ('EvaluatePosture', 'EvaluateWorkspace',
                                            'ProjectServiceLife', 'DesignBalancer')}


def assert_meaningful(srv: str, reply, request: dict):
    """A success reply: finite values within the documented ranges, consistent sizes."""
    for name, (lo, hi, lo_open, hi_open) in RANGES[srv].items():
        v = getattr(reply, name)
        values = list(v) if hasattr(v, '__len__') else [v]
        for x in values:
            assert math.isfinite(x), (srv, name, x, request)
            assert (x > lo if lo_open else x >= lo) and (x < hi if hi_open else x <= hi), \
                (srv, name, x, request)
    if srv == 'EvaluatePosture':
        n = 3
        assert len(reply.gravity_torque) == len(reply.residual_torque) == n
        for e, L in zip(reply.length_error, LINKS.values()):
            assert e <= 0.1 * L * (1 + 1e-12), (e, request)     # at most 10 % of the link
    elif srv == 'EvaluateWorkspace':
        size = math.prod(reply.shape)
        assert len(reply.acceleration_radius) == len(reply.acceleration_radius_unbalanced) == size
    elif srv == 'ProjectServiceLife':
        assert len(reply.length_error) == len(reply.year) * len(reply.wearing_links)
        for k, e in enumerate(reply.length_error):
            assert e <= 0.1 * LINKS[reply.wearing_links[k % len(reply.wearing_links)]] * 1.0001
        assert reply.failure_year == -1.0 or reply.failure_year in list(reply.year)


def assert_refusal(reply, request):
    assert reply.message.strip(), ('refusal without a message', request)
    assert len(reply.message) <= MAX_MESSAGE, (len(reply.message), request)


def call(caller, proc, srv, name, what, **fields):
    """One call, answered within REPLY_BOUND by the process ``proc`` still running (a process
    that dies is reported at once, with ``what`` it was asked, instead of after the bound)."""
    cli = caller.client(srv, name)
    assert caller.wait(srv, name), f'{name} not available ({what})'
    req = srv.Request()
    for k, v in fields.items():
        setattr(req, k, v)
    fut = cli.call_async(req)
    deadline = time.monotonic() + REPLY_BOUND
    while not fut.done():
        assert proc.poll() is None, f'{name}: the node died (exit {proc.returncode}) on {what}'
        if time.monotonic() > deadline:
            cli.remove_pending_request(fut)
            raise AssertionError(f'{name}: no reply within {REPLY_BOUND} s to {what}')
        rclpy.spin_once(caller.node, timeout_sec=0.05)
    return fut.result()


# -- hostile requests ----------------------------------------------------------------------------
HOSTILE_NUMBERS = [math.nan, math.inf, -math.inf, 1e300, -1e300, 1e4, -1e4, 1000.5, -1001.0,
                   5e-324, -5e-324, 1e-300, 2.0 ** 63, -1.0]


def _corrupt(rng, req: dict, hostile: dict):
    """The valid request ``req`` with 0 (40 %) to 3 of its fields replaced by hostile values."""
    k = 0 if rng.random() < 0.4 else rng.randint(1, 3)
    for name in rng.sample(sorted(hostile), min(k, len(hostile))):
        req[name] = hostile[name](rng, req[name])
    return req


def _bad_vector(rng, v):
    k = rng.random()
    if k < 0.5 and v:                                 # one element hostile
        v = list(v)
        v[rng.randrange(len(v))] = rng.choice(HOSTILE_NUMBERS)
        return v
    return [rng.uniform(-3, 3) for _ in range(rng.choice([0, 1, 2, 4, 7, 10000]))]


def _bad_string(choices):
    return lambda rng, _: rng.choice(list(choices) + ['', 'x' * 5000, 'PUMA560', 'none '])


def _bad_years(rng, _):
    return rng.choice([100.0 + 1e-9, 100.5, -1.0, -1e-300, math.nan, math.inf, -math.inf,
                       1e300, 1e4, 101.0])


#: the PUMA's mechanisms: the registry's, and mixed per joint
PUMA_MECHANISMS = list(registry.names()) + ['joint_2:counterweight,joint_3:parallelogram',
                                            'joint_2:parallelogram,joint_3:counterweight']


def _robot_mechanism(rng):
    robot = rng.choices(['puma560', 'delta'], [4, 1])[0]
    mechs = DELTA_MECHANISMS if robot == 'delta' else PUMA_MECHANISMS
    return robot, rng.choice(mechs)


def _good_years(rng, hi=100.0):
    return rng.choice([0.0, 0.0, rng.uniform(0.0, 12.0), rng.uniform(0.0, hi), hi, 12.0, 1e-300])


BAD_ROBOT = _bad_string(['kuka', 'delta', 'puma560'])
BAD_MECHANISM = _bad_string(['magnets', 'pantograph', 'parallelogram', 'joint_2:magnets',
                             'joint_9:counterweight', 'joint_2:counterweight',
                             'joint_2:counterweight,joint_2:parallelogram', ':,', ','])


def posture_request(rng):
    robot, mech = _robot_mechanism(rng)
    if robot == 'delta':
        position = [rng.uniform(0.3, 1.2) for _ in range(3)]
    else:
        position = [rng.uniform(-3.0, 3.0) for _ in range(3)]
        if rng.random() < 0.15:                           # at and near the elbow singularity
            position[2] = ELBOW + rng.choice([0.0, 1e-9, 1e-7, -1e-5, 1e-3, 4e-3, 0.01, 0.05])
    velocity = [] if rng.random() < 0.5 else [rng.uniform(-5.0, 5.0) for _ in range(3)]
    req = dict(robot=robot, mechanism=mech, position=position, velocity=velocity,
               service_years=_good_years(rng) if robot == 'puma560' else 0.0,
               torque_bound=rng.choice(['', 'ellipsoid', 'box']))
    return _corrupt(rng, req, {
        'robot': BAD_ROBOT, 'mechanism': BAD_MECHANISM, 'position': _bad_vector,
        'velocity': lambda rng, v: rng.choice([[1e4] * 3, [-1e160, 0.0, 0.0]]
                                              + [_bad_vector(rng, v or [0.0] * 3)]),
        'service_years': _bad_years, 'torque_bound': _bad_string(['sphere', 'b' * 3000])})


def workspace_request(rng):
    mech = rng.choice(PUMA_MECHANISMS)
    if rng.random() < 0.97:             # a small region of the PUMA's q2 x q3
        lower = [rng.uniform(-2.5, 0.5), rng.uniform(-3.0, 3.0)]
        upper = [x + rng.uniform(0.01, 1.0) for x in lower]
        samples = [rng.randint(1, 10), rng.randint(1, 10)]
    else:                               # the default 41 x 41 region
        lower, upper, samples = [], [], []
    req = dict(robot='puma560', mechanism=mech, service_years=_good_years(rng),
               torque_bound=rng.choice(['', 'box']), lower=lower, upper=upper, samples=samples,
               plot_path=rng.choices(['', 'fuzz/map.png'], [60, 1])[0])
    bounds = lambda rng, _: rng.choice([[-1e308, -1e308], [1e308, 1e308], [math.nan, 0.0],  # noqa
                                        [0.0], [0.0, 1.0, 2.0], [2.0, 2.0], [1001.0, 0.0]])
    return _corrupt(rng, req, {
        'robot': BAD_ROBOT, 'mechanism': BAD_MECHANISM, 'service_years': _bad_years,
        'torque_bound': _bad_string(['sphere']), 'lower': bounds, 'upper': bounds,
        'samples': lambda rng, _: rng.choice([[4294967295, 4294967295], [1000, 1001], [0, 4],
                                              [3], [65536, 65536], [1, 4294967295], [3, 3, 3]]),
        'plot_path': lambda rng, _: rng.choice(['../escape.png', '/tmp/abs.png', 'map.txt',
                                                'x' * 300 + '.png', 'a/' * 3000 + 'b.png',
                                                'fuzz'])})


def life_request(rng):
    req = dict(robot='puma560', mechanism=rng.choice(PUMA_MECHANISMS),
               years=rng.choice([1.0, 2.0, 2.5, 3.0]))
    return _corrupt(rng, req, {
        'robot': BAD_ROBOT, 'mechanism': BAD_MECHANISM,
        'years': lambda rng, _: rng.choice([0.0, 0.5, -1.0, math.nan, math.inf, 100.5, 1e300,
                                            -1e300, 5e-324, 1e4, 101.0])})


def design_request(rng):
    robot, mech = _robot_mechanism(rng)
    return _corrupt(rng, dict(robot=robot, mechanism=mech),
                    {'robot': BAD_ROBOT, 'mechanism': BAD_MECHANISM})


SERVICES = [   # (type, name, request generator, weight)
    (EvaluatePosture, 'evaluate_posture', posture_request, 56),
    (EvaluateWorkspace, 'evaluate_workspace', workspace_request, 25),
    (ProjectServiceLife, 'project_service_life', life_request, 4),
    (DesignBalancer, 'design_balancer', design_request, 15),
]


# -- hostile parameters ----------------------------------------------------------------------
def hostile_values(rng, ptype: int, files: dict):
    """A value that is usually of the declared type but absurd (half the time), else of
    another type."""
    strings = ['', 'bogus', 'x' * 300, 'y' * 100000, '../../etc/passwd', files['broken'],
               files['empty'], files['list'], files['dir'], files['fifo'], 'puma560 ',
               '\u00e9\u4e2d\U0001F600', '1e308', 'nan']
    numbers = [math.nan, math.inf, -math.inf, 0.0, -5.0, 1e9, 1e308, -1e308, 5e-324, -0.0]
    ints = [0, -1, 2 ** 63 - 1, -2 ** 63, 1000000000]
    of_type = {
        ParameterType.PARAMETER_STRING: lambda: rng.choice(strings),
        ParameterType.PARAMETER_DOUBLE: lambda: rng.choice(numbers),
        ParameterType.PARAMETER_INTEGER: lambda: rng.choice(ints),
        ParameterType.PARAMETER_BOOL: lambda: rng.random() < 0.5,
        ParameterType.PARAMETER_STRING_ARRAY: lambda: [rng.choice(strings)
                                                       for _ in range(rng.randint(0, 3))],
        ParameterType.PARAMETER_DOUBLE_ARRAY: lambda: rng.choice([
            [rng.choice(numbers) for _ in range(rng.randint(0, 3))],
            [rng.uniform(-2, 2) for _ in range(rng.choice([1, 3, 5, 10000]))]]),
        ParameterType.PARAMETER_INTEGER_ARRAY: lambda: [rng.choice(ints)
                                                        for _ in range(rng.randint(1, 3))],
        ParameterType.PARAMETER_BOOL_ARRAY: lambda: [True] * rng.randint(0, 3),
    }
    if ptype in of_type and rng.random() < 0.5:
        return of_type[ptype]()
    return of_type[rng.choice(sorted(of_type))]()


_ARRAYS = {ParameterType.PARAMETER_STRING_ARRAY: Parameter.Type.STRING_ARRAY,
           ParameterType.PARAMETER_DOUBLE_ARRAY: Parameter.Type.DOUBLE_ARRAY,
           ParameterType.PARAMETER_INTEGER_ARRAY: Parameter.Type.INTEGER_ARRAY,
           ParameterType.PARAMETER_BOOL_ARRAY: Parameter.Type.BOOL_ARRAY}


def _parameter(name, value, ptype):
    """An empty list takes the declared array type (rclpy would make it a byte array)."""
    if isinstance(value, list) and not value:
        return Parameter(name, _ARRAYS.get(ptype, Parameter.Type.STRING_ARRAY), [])
    return Parameter(name, value=value)


def descriptors(caller, proc, node):
    names = call(caller, proc, ListParameters, f'{node}/list_parameters', 'list').result.names
    d = call(caller, proc, DescribeParameters, f'{node}/describe_parameters', 'describe',
             names=list(names)).descriptors
    return {x.name: x for x in d}


def parameter_storm(rng, caller, proc, node, entry, files, count, between=None):
    """``count`` SetParameters on ``node``: hostile values (most refused), valid ones from
    ``entry.valid``, and undeclared names. ``between()`` runs after each one."""
    desc = descriptors(caller, proc, node)
    names = [n for n in desc if n not in entry.skip]
    assert names, f'{node} declares no parameters'
    got = call(caller, proc, GetParameters, f'{node}/get_parameters', 'get', names=names).values
    defaults = {n: parameter_value_to_python(v) for n, v in zip(names, got)}
    defaults = {n: list(v) if isinstance(v, (list, tuple)) or hasattr(v, 'tolist') else v
                for n, v in defaults.items()}
    for i in range(count):
        name = rng.choice(names + ['not_a_parameter'])
        if name in entry.valid and rng.random() < 0.35:
            value = rng.choice(entry.valid[name])
        else:
            value = hostile_values(rng, desc[name].type if name in desc else 0, files)
        msg = _parameter(name, value, desc[name].type if name in desc else 0).to_parameter_msg()
        shown = repr(value)[:200]
        r = call(caller, proc, SetParameters, f'{node}/set_parameters', f'{name} = {shown}',
                 parameters=[msg])
        res = r.results[0]
        if res.successful:
            got = call(caller, proc, GetParameters, f'{node}/get_parameters', 'get',
                       names=[name]).values[0]
            if got.type == msg.value.type:
                now = parameter_value_to_python(got)
                assert _same(now, value), (node, name, shown, now)
        else:
            assert res.reason.strip(), (node, name, shown)
            assert len(res.reason) <= MAX_MESSAGE, (node, name, len(res.reason))
        if between is not None:
            between(i)
        if res.successful and name in defaults and rng.random() < 0.5:   # back to the default
            r = call(caller, proc, SetParameters, f'{node}/set_parameters', f'{name} restored',
                     parameters=[_parameter(name, defaults[name],
                                            desc[name].type).to_parameter_msg()])
            assert r.results[0].successful, (node, name, r.results[0].reason)


def _same(a, b):
    if isinstance(b, float) and math.isnan(b):
        return math.isnan(a)
    if isinstance(b, list):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    return a == b


@pytest.fixture(scope='module')
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp('fuzz_files')
    (d / 'broken.yaml').write_text('name: [unclosed\n  joints: {')
    (d / 'empty.yaml').write_text('')
    (d / 'list.yaml').write_text('- 1\n- 2\n')
    (d / 'dir.yaml').mkdir()
    os.mkfifo(d / 'fifo.yaml')
    return {k: str(d / f'{k}.yaml') for k in ('broken', 'empty', 'list', 'dir', 'fifo')}


@pytest.fixture(scope='module')
def started(caller, tmp_path_factory):
    """Every node of NODES, run in a temporary directory (relative paths a hostile
    output_dir names stay in it), stopped at the end."""
    cwd = tmp_path_factory.mktemp('fuzz_cwd')
    procs = {}
    try:
        for e in NODES:
            params = dict(e.params)
            if e.name == 'analyser':
                params['output_dir'] = str(cwd / 'output')
            if e.name == 'player':
                params['bag'] = str(small_bag(cwd))
            procs[e.name] = start_node(executable(e.package, e.executable), env=dict(os.environ),
                                       params=params, ns=NS, cwd=str(cwd))
        for e in NODES:
            assert caller.wait(SetParameters, f'{NS}/{e.name}/set_parameters'), e.name
        assert caller.wait(EvaluatePosture, f'{NS}/evaluate_posture')
        yield procs
    finally:
        stop_all(procs.values())


def test_hostile_requests_and_parameters_on_the_analyser(started, caller, files):
    rng = random.Random(SEED)
    entry = NODES[0]
    weights = [w for *_, w in SERVICES]
    counts = {name: [0, 0] for _, name, _, _ in SERVICES}      # [successes, refusals]
    slowest = []

    def request(i):
        srv, name, make, _ = rng.choices(SERVICES, weights)[0]
        req = make(rng)
        t0 = time.monotonic()
        reply = call(caller, started['analyser'], srv, f'{NS}/{name}', repr(req)[:300], **req)
        slowest.append((time.monotonic() - t0, name, repr(req)[:200]))
        if reply.success:
            assert_meaningful(srv.__name__, reply, req)
        else:
            assert_refusal(reply, req)
        counts[name][0 if reply.success else 1] += 1
        if i % 200 == 0:
            assert started['analyser'].poll() is None, 'the analyser died'

    per_parameter = N_REQUESTS // N_ANALYSER_PARAMETERS
    done = [0]

    def between(i):
        for _ in range(per_parameter):
            request(done[0])
            done[0] += 1

    parameter_storm(rng, caller, started['analyser'], f'{NS}/analyser', entry, files,
                    N_ANALYSER_PARAMETERS, between)
    while done[0] < N_REQUESTS:
        between(0)
    assert started['analyser'].poll() is None, 'the analyser died'
    print({k: f'{s} answered, {f} refused' for k, (s, f) in counts.items()})
    slowest.sort(reverse=True)
    print(f'request time: total {sum(t for t, *_ in slowest):.1f} s; slowest:',
          *(f'{t:.2f} s {n} {r}' for t, n, r in slowest[:5]), sep='\n  ')
    assert sum(s + f for s, f in counts.values()) >= 2000
    # the fuzz reached both sides of every service
    assert all(s > 0 and f > 0 for s, f in counts.values()), counts


@pytest.mark.parametrize('entry', [
    pytest.param(e, id=e.name, marks=[pytest.mark.xfail(strict=True, reason=e.known_failure)]
                 if e.known_failure else []) for e in NODES[1:]])
def test_hostile_parameters_on_every_node(started, caller, files, entry):
    rng = random.Random(f'{SEED}-{entry.name}')
    node = f'{NS}/{entry.name}'
    proc = started[entry.name]
    parameter_storm(rng, caller, proc, node, entry, files, N_NODE_PARAMETERS)
    assert proc.poll() is None, f'{entry.name} died'
    assert call(caller, proc, ListParameters, f'{node}/list_parameters', 'list').result.names

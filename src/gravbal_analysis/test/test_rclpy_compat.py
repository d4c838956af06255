"""nodes.rclpy_compat: rclpy's private API in one module, checked against the installed rclpy,
and used nowhere else in the tree."""
import ast
import os
import subprocess
import sys
import time
import types
from pathlib import Path

import pytest

os.environ.setdefault('ROS_DOMAIN_ID', str(101 + os.getpid() % 100))
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'

import rclpy  # noqa: E402
from rcl_interfaces.msg import ParameterDescriptor  # noqa: E402
from rclpy.duration import Duration  # noqa: E402
from rclpy.impl.implementation_singleton import rclpy_implementation  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402
from rclpy.serialization import deserialize_message  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from gravbal_analysis.nodes import rclpy_compat  # noqa: E402

HERE = Path(__file__).resolve()
ROOT = HERE.parents[3]                   # the repository: src/, bench/, test/
COMPAT = HERE.parents[1] / 'gravbal_analysis' / 'nodes' / 'rclpy_compat.py'
IMPL = 'rclpy.impl.implementation_singleton:rclpy_implementation'
#: names that only rclpy_compat.py may use: the extension module and its methods, Node's private
#: setter (as names, attributes, imported modules or strings)
PRIVATE = {'_rclpy', 'rclpy_implementation', 'implementation_singleton', 'rclpy.impl',
           '_rclpy_pybind11', 'take_message', 'service_take_request', 'service_send_response',
           '_set_parameters_atomically', '_set_parameters_atomically_common', 'WaitSet'}


# -- the check ----------------------------------------------------------------------------------
def test_the_installed_rclpy_has_everything_used():
    assert rclpy_compat.missing() == []
    rclpy_compat.check()                  # does not raise
    assert rclpy_compat.rclpy_version() != 'unknown'


def _impl_without(cls_name=None, method=None):
    """A stand-in of rclpy's extension module: its classes, one of them (or one method of
    one) left out."""
    stand_in = types.ModuleType('rclpy_implementation')
    for name in ('WaitSet', 'Subscription', 'Service', 'GuardCondition'):
        if name == cls_name and method is None:
            continue
        real = getattr(rclpy_implementation, name)
        if name == cls_name:
            attrs = {a: getattr(real, a) for a in dir(real)
                     if a != method and not a.startswith('__')}
            attrs['__enter__'] = real.__enter__
            real = type(name, (), attrs)
        setattr(stand_in, name, real)
    return stand_in


def test_a_missing_class_is_named_with_the_version():
    with pytest.raises(rclpy_compat.RclpyCompatError) as err:
        rclpy_compat.check({IMPL: _impl_without('WaitSet')})
    msg = str(err.value)
    assert f'{IMPL}.WaitSet' in msg
    assert f'the installed rclpy ({rclpy_compat.rclpy_version()})' in msg
    # every WaitSet method is reported (they hang off the missing class), nothing else is
    gone = rclpy_compat.missing({IMPL: _impl_without('WaitSet')})
    assert gone == [f'{IMPL}.{p}' for s, p in rclpy_compat.REQUIRED
                    if s == IMPL and p.startswith('WaitSet')]


def test_a_missing_method_is_named():
    with pytest.raises(rclpy_compat.RclpyCompatError,
                       match=r'lacks .*rclpy_implementation\.Subscription\.take_message$'):
        rclpy_compat.check({IMPL: _impl_without('Subscription', 'take_message')})
    assert rclpy_compat.missing({IMPL: _impl_without('Service', 'service_send_response')}) == [
        f'{IMPL}.Service.service_send_response']


def test_a_changed_signature_is_named():
    class NewNode:                       # the private setter without allow_not_set_type
        def _set_parameters_atomically_common(self, parameter_list, descriptors=None):
            pass
    with pytest.raises(rclpy_compat.RclpyCompatError,
                       match="Node._set_parameters_atomically_common: argument "
                             "'allow_not_set_type'"):
        rclpy_compat.check({'rclpy.node:Node': NewNode})


def test_a_module_that_does_not_import_is_named(monkeypatch):
    spec = ('rclpy.no_such_module:Thing', 'handle')
    monkeypatch.setattr(rclpy_compat, 'REQUIRED', rclpy_compat.REQUIRED + (spec,))
    gone = rclpy_compat.missing()
    assert len(gone) == 1 and gone[0].startswith('rclpy.no_such_module:Thing.handle (')
    assert 'not importable' in gone[0]


def test_a_node_module_does_not_import_without_what_it_needs():
    # a process whose rclpy extension lacks WaitSet: the balancer's module fails at import with
    # the clear error, before any node starts a thread
    code = ('from rclpy.impl.implementation_singleton import rclpy_implementation as r\n'
            'del r.WaitSet\n'
            'import gravbal_analysis.nodes.balancer_node\n')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True)
    assert out.returncode != 0
    assert 'RclpyCompatError: the installed rclpy (' in out.stderr
    assert 'rclpy_implementation.WaitSet;' in out.stderr


# -- what the functions do, against rclpy's public side -----------------------------------------
@pytest.fixture
def node():
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    n = rclpy.create_node(f'compat_{os.getpid()}', context=ctx)
    yield n
    n.destroy_node()
    rclpy.try_shutdown(context=ctx)


def test_take_raw_gives_the_published_messages_in_order_up_to_the_limit(node):
    topic = f'/compat_{os.getpid()}'
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    sub = node.create_subscription(JointState, topic, lambda *_: None, qos, raw=True)
    pub = node.create_publisher(JointState, topic, qos)
    guard = node.create_guard_condition(lambda: None)
    ws = rclpy_compat.wait_set(node, subscriptions=1, guard_conditions=1)
    start = time.monotonic()
    while pub.get_subscription_count() < 1 and time.monotonic() - start < 60.0:
        time.sleep(0.01)                                   # discovery, in process
    assert rclpy_compat.take_raw(sub, JointState, 10) == []
    sent = [JointState(name=['a', 'b'], position=[float(i), -float(i)]) for i in range(3)]
    for m in sent:
        pub.publish(m)
    assert pub.wait_for_all_acked(Duration(seconds=30))   # all three in the reader's queue
    t0 = time.monotonic()
    rclpy_compat.wait_for_subscription(ws, sub, guard, 60_000_000_000)
    assert time.monotonic() - t0 < 30.0                   # a message waiting ends the wait
    first = rclpy_compat.take_raw(sub, JointState, 2)
    rest = rclpy_compat.take_raw(sub, JointState, 10)
    assert (len(first), len(rest)) == (2, 1)
    for (data, info), want in zip(first + rest, sent):
        assert isinstance(data, bytes)
        m = deserialize_message(data, JointState)
        assert list(m.name) == list(want.name) and list(m.position) == list(want.position)
        assert info['received_timestamp'] > 0
    assert rclpy_compat.take_raw(sub, JointState, 10) == []
    guard.trigger()                                      # so does a triggered guard condition
    t0 = time.monotonic()
    rclpy_compat.wait_for_subscription(ws, sub, guard, 60_000_000_000)
    assert time.monotonic() - t0 < 30.0


def test_set_ignoring_read_only_sets_what_the_public_setter_refuses(node):
    node.declare_parameter('fixed', Parameter.Type.STRING_ARRAY,
                           ParameterDescriptor(read_only=True))
    refused = node.set_parameters([Parameter('fixed', Parameter.Type.STRING_ARRAY, ['x'])])[0]
    assert not refused.successful and 'read-only' in refused.reason
    result = rclpy_compat.set_ignoring_read_only(
        node, Parameter('fixed', Parameter.Type.STRING_ARRAY, []))
    assert result.successful
    p = node.get_parameter('fixed')
    assert p.type_ == Parameter.Type.STRING_ARRAY and list(p.value) == []


# -- nobody else uses the private API ------------------------------------------------------------
def private_uses(path: Path):
    """(line, name) of every private rclpy name a Python file uses: a name, an attribute, an
    imported module or alias, or a string constant."""
    tree = ast.parse(path.read_text(encoding='utf-8'))
    out = []
    for n in ast.walk(tree):
        names = []
        if isinstance(n, ast.Name):
            names = [n.id]
        elif isinstance(n, ast.Attribute):
            names = [n.attr]
        elif isinstance(n, ast.Import):
            names = [a.name for a in n.names] + [a.asname for a in n.names if a.asname]
        elif isinstance(n, ast.ImportFrom):
            names = [n.module or ''] + [a.name for a in n.names] + [a.asname for a in n.names
                                                                    if a.asname]
        elif isinstance(n, ast.Constant) and isinstance(n.value, str):
            names = [n.value]
        for name in names:
            if name in PRIVATE or any(name.startswith(p + '.') for p in PRIVATE if '.' in p) \
                    or (name or '').startswith('rclpy._') or '.impl.' in (name or ''):
                out.append((n.lineno, name))
    return out


def scanned_files():
    files = []
    for d in ('src', 'bench', 'test', 'scripts', 'docs'):
        files += sorted((ROOT / d).rglob('*.py')) if (ROOT / d).is_dir() else []
    return [p for p in files if p.resolve() not in (COMPAT.resolve(), HERE)]


def test_no_module_but_rclpy_compat_uses_private_rclpy():
    files = scanned_files()
    # the tree is there: the nodes that used the private API are among the files scanned
    names = {p.name for p in files}
    assert {'balancer_node.py', 'service_thread.py', 'recorder_node.py',
            'parameters.py'} <= names, f'scanned {len(files)} files under {ROOT}'
    bad = [f'{p.relative_to(ROOT)}:{line}: {name}' for p in files
           for line, name in private_uses(p)]
    assert not bad, 'private rclpy outside nodes/rclpy_compat.py:\n' + '\n'.join(bad)


def test_the_scan_finds_planted_uses(tmp_path):
    f = tmp_path / 'planted.py'
    f.write_text('from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy\n'
                 'def take(sub):\n'
                 '    with sub.handle:\n'
                 '        return sub.handle.take_message(sub.msg_type, True)\n'
                 'def put(node, p):\n'
                 '    return node._set_parameters_atomically_common([p])\n'
                 "ws = getattr(_rclpy, 'WaitSet')\n", encoding='utf-8')
    found = {name for _, name in private_uses(f)}
    assert {'rclpy.impl.implementation_singleton', 'rclpy_implementation', '_rclpy',
            'take_message', '_set_parameters_atomically_common', 'WaitSet'} <= found
    assert [line for line, name in private_uses(f) if name == 'take_message'] == [4]
    # and the compat module itself, which the scan leaves out, is found by it
    assert private_uses(COMPAT)

"""nodes.parameters: declared with descriptors, start-up values validated, run-time changes
validated before rclpy stores them, applied after (an in-process node; no other process)."""
import os

import pytest

os.environ.setdefault('ROS_DOMAIN_ID', str(101 + os.getpid() % 100))
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'

import rclpy  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402

from gravbal_analysis.nodes.parameters import Param, Parameters  # noqa: E402

SPECS = [
    Param('rate', 1000.0, 'publishing rate', unit='Hz', range=(1e-3, 1000.0)),
    Param('mode', 'a', 'a mode', choices=('a', 'b')),
    Param('depth', 10, 'queue depth', read_only=True, range=(1, 100)),
    Param('lengths', [], 'lengths, one per link', type='double_array', unit='m',
          range=(0.0, 5.0), check=lambda v: None if len(v) in (0, 2) else 'needs 0 or 2 values'),
    Param('names', ['x'], 'names'),
    Param('fixed', [], 'read-only empty list', type='string_array', read_only=True),
]


@pytest.fixture(scope='module', autouse=True)
def ros():
    rclpy.init()
    yield
    rclpy.try_shutdown()


def make(args=(), prepare=None):
    ctx = rclpy.Context()
    rclpy.init(context=ctx, args=['--ros-args', *args])
    node = rclpy.create_node('p', context=ctx)
    return node, Parameters(node, SPECS, prepare)


def test_defaults_descriptors_and_overrides():
    node, p = make(['-p', 'lengths:=[0.3, 0.1]', '-p', 'rate:=250.0'])
    assert p['lengths'] == [0.3, 0.1] and p['rate'] == 250.0 and p['mode'] == 'a'
    assert p['depth'] == 10 and p['names'] == ['x']
    d = node.describe_parameter('rate')
    assert d.floating_point_range[0].to_value == 1000.0 and 'Hz' in d.description
    d = node.describe_parameter('lengths')
    assert d.type == Parameter.Type.DOUBLE_ARRAY.value      # not BYTE_ARRAY
    assert 'each element' in d.additional_constraints
    assert node.describe_parameter('depth').read_only
    # every parameter has its value in rclpy too (ros2 param get), typed as declared
    assert node.get_parameter('lengths').type_ == Parameter.Type.DOUBLE_ARRAY
    assert node.get_parameter('depth').value == 10 and node.get_parameter('mode').value == 'a'
    assert node.describe_parameter('mode').additional_constraints == 'one of: a, b'
    assert list(node.get_parameter('fixed').value) == [] and p['fixed'] == []
    assert node.describe_parameter('fixed').read_only


@pytest.mark.parametrize('args, match', [
    (['-p', 'rate:=0.0'], 'rate'),
    (['-p', 'rate:=5000.0'], 'rate'),
    (['-p', 'mode:=c'], 'mode'),
    (['-p', 'lengths:=[1.0]'], 'needs 0 or 2'),
    (['-p', 'lengths:=[1.0, 9.0]'], 'outside'),
    (['-p', 'lengths:=[1, 2]'], 'lengths'),       # integers where doubles are declared
    (['-p', 'depth:=0'], 'depth'),
])
def test_bad_start_values_raise_value_error_naming_the_parameter(args, match):
    with pytest.raises(ValueError, match=match):
        make(args)


def test_runtime_changes_validated_then_applied():
    applied = []

    def prepare(changes, values):
        if values['mode'] == 'b' and values['rate'] > 500:
            raise ValueError('mode b needs rate <= 500')
        return lambda: applied.append(dict(changes))
    node, p = make(prepare=prepare)
    bad = [Parameter('rate', value=-1.0), Parameter('mode', value='z'),
           Parameter('depth', value=20), Parameter('lengths', value=[1.0]),
           Parameter('rate', value='fast'), Parameter('mode', value='b')]
    for b in bad:
        r = node.set_parameters([b])[0]
        assert not r.successful and r.reason, b.name
    assert p['rate'] == 1000.0 and p['mode'] == 'a' and applied == []
    assert node.get_parameter('rate').value == 1000.0 and node.get_parameter('mode').value == 'a'
    r = node.set_parameters_atomically([Parameter('mode', value='b'),
                                        Parameter('rate', value=400.0)])
    assert r.successful
    assert p['mode'] == 'b' and p['rate'] == 400.0
    assert applied == [{'mode': 'b', 'rate': 400.0}]

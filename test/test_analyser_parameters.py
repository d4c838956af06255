"""The analyser's parameters through ROS, on the real node process: a params file and
``--ros-args -p`` at start-up, SetParameters at run time (applied to the next request, or
refused with the reason and the old configuration kept), and bad start-up values (exit code 2
and the reason)."""
import math
import os
import subprocess
import time
from pathlib import Path

import pytest
import rclpy
from rcl_interfaces.msg import ParameterType
from rcl_interfaces.srv import DescribeParameters, GetParameters, SetParameters
from rclpy.parameter import Parameter, parameter_value_to_python

from gravbal_analysis.nodes.client import executable
from gravbal_msgs.srv import (DesignBalancer, EvaluatePosture, EvaluateWorkspace,
                              ProjectServiceLife)
from waiting import STALL_S, Stalled, run, spinner, stop_all, wait_count, wait_for

POSTURE = [0.0, -0.5, 3.0]
PUMA_FILE = Path(__file__).resolve().parents[1] / 'src/gravbal_analysis/data/puma560.yaml'
#: physical forearm counterweight by hand: |4.8 (0, -0.070) + 1.25 (-0.0203, -0.4141)| / wc_2
FOREARM_MOMENT = math.hypot(1.25 * 0.0203, 4.8 * 0.070 + 1.25 * 0.4141)


def _design(caller, ns):
    r = caller.call(DesignBalancer, f'{ns}/design_balancer', robot='puma560',
                    mechanism='counterweight')
    assert r.success, r.message
    return dict(zip(r.parameter_names, r.parameter_values))


def test_params_file_sets_every_kind_of_value(processes, caller, tmp_path):
    f = tmp_path / 'analyser.yaml'
    f.write_text('/pf2/analyser:\n  ros__parameters:\n'
                 '    robots: [puma560]\n    design: thesis\n'
                 '    counterweight_distances: [0.3, 0.1]\n'
                 '    counterweight_wear_ratio: [3.0, 2.0]\n'
                 f'    output_dir: {tmp_path / "maps"}\n')
    proc = _start_with_file(f, '/pf2')
    assert caller.wait(DesignBalancer, '/pf2/design_balancer'), 'analyser did not start'
    d = _design(caller, '/pf2')
    assert d['physical.counterweight_mass_2'] == pytest.approx(FOREARM_MOMENT / 0.1, rel=1e-9)
    # eq. 3: the masses scale as 1 / wc (18.45 kg at 0.05 m, printed to 4 digits)
    assert d['thesis.eq3_counterweight_mass_2'] == pytest.approx(18.45 * 0.05 / 0.1, rel=3e-4)
    r = caller.call(EvaluatePosture, '/pf2/evaluate_posture', robot='puma560',
                    mechanism='counterweight', position=POSTURE)
    assert r.success and r.design == 'thesis'
    life = caller.call(ProjectServiceLife, '/pf2/project_service_life', robot='puma560',
                       mechanism='counterweight', years=2.0)
    assert life.success, life.message
    assert life.maintenance_interval_years == pytest.approx(12.0 / 3.0)   # horizon / max ratio
    # a2 wears 3 times as fast as the unbalanced arm's 0.4318 mm in 12 years
    assert life.length_error[0] == pytest.approx(3.0 * 0.4318e-3 / 12.0, rel=1e-9)
    delta = caller.call(EvaluatePosture, '/pf2/evaluate_posture', robot='delta',
                        mechanism='none', position=[0.7, 0.7, 0.7])
    assert not delta.success and 'unknown robot' in delta.message
    ws = caller.call(EvaluateWorkspace, '/pf2/evaluate_workspace', robot='puma560',
                     mechanism='none', samples=[3, 3], plot_path='a/m.png')
    assert ws.success, ws.message
    assert (tmp_path / 'maps' / 'a' / 'm.png').read_bytes()[:4] == b'\x89PNG'
    assert proc.poll() is None


def _start_with_file(path, ns):
    cmd = executable('gravbal_analysis', 'analyser') + ['--ros-args', '--params-file', str(path),
                                                        '-r', f'__ns:={ns}']
    proc = subprocess.Popen(cmd, env=dict(os.environ))
    _started.append(proc)
    return proc


_started = []


@pytest.fixture(scope='module', autouse=True)
def _stop_started():
    yield
    stop_all(_started)


@pytest.fixture(scope='module')
def node(processes, caller):
    """One analyser, started with -p values, changed at run time by the tests below."""
    proc = processes('gravbal_analysis', 'analyser', ns='/prm',
                     params={'counterweight_distances': '[0.3, 0.1]'})
    assert caller.wait(SetParameters, '/prm/analyser/set_parameters')
    assert caller.wait(EvaluatePosture, '/prm/evaluate_posture')
    return proc


def set_params(caller, **values):
    msgs = [(v if isinstance(v, Parameter) else Parameter(k, value=v)).to_parameter_msg()
            for k, v in values.items()]
    r = caller.call(SetParameters, '/prm/analyser/set_parameters', parameters=msgs)
    assert len(r.results) == len(msgs)
    return r.results


def get_param(caller, name):
    r = caller.call(GetParameters, '/prm/analyser/get_parameters', names=[name])
    return parameter_value_to_python(r.values[0])


def posture(caller, **fields):
    req = dict(robot='puma560', mechanism='counterweight', position=POSTURE)
    req.update(fields)
    return caller.call(EvaluatePosture, '/prm/evaluate_posture', **req)


def test_ros_args_value_and_descriptors(node, caller):
    d = _design(caller, '/prm')
    assert d['physical.counterweight_mass_2'] == pytest.approx(FOREARM_MOMENT / 0.1, rel=1e-9)
    r = caller.call(DescribeParameters, '/prm/analyser/describe_parameters',
                    names=['counterweight_distances', 'design', 'counterweight_wear_ratio'])
    cwd, design, wear = r.descriptors
    assert cwd.type == ParameterType.PARAMETER_DOUBLE_ARRAY        # not BYTE_ARRAY
    assert wear.type == ParameterType.PARAMETER_DOUBLE_ARRAY
    assert 'm' in cwd.description and '0.01 <= value <= 1' in cwd.additional_constraints
    assert design.additional_constraints == 'one of: physical, thesis'
    assert not any(x.read_only for x in r.descriptors)


@pytest.mark.parametrize('values, match', [
    (dict(design='bogus'), 'design'),
    (dict(error_signs='sideways'), 'error_signs'),
    (dict(deterioration_method='bogus'), 'deterioration_method'),
    (dict(robots=['nonexistent']), 'nonexistent'),
    (dict(robots=Parameter('robots', Parameter.Type.STRING_ARRAY, [])), 'robots'),
    (dict(robots=['x' * 300]), 'robots'),
    (dict(robots=['puma560', str(PUMA_FILE)]), 'two descriptions of the robot \'puma560\''),
    (dict(counterweight_distances=[0.3, 0.1, 0.2]), 'counterweight_distances'),
    (dict(counterweight_distances=[0.3, 5.0]), 'counterweight_distances'),
    (dict(counterweight_distances=[0.3, math.nan]), 'counterweight_distances'),
    (dict(counterweight_wear_ratio=[1.0]), 'wear ratio'),
    (dict(parallelogram_wear_ratio=[1.0, -2.0]), 'parallelogram_wear_ratio'),
    (dict(output_dir=''), 'output_dir'),
    (dict(service_introspection='everything'), 'service_introspection'),
    (dict(design=3), 'expected \'Type.STRING\''),     # rclpy's type check
])
def test_bad_changes_are_refused_with_the_reason_and_change_nothing(node, caller, values,
                                                                    match):
    before = _design(caller, '/prm')
    res = set_params(caller, **values)
    assert not res[0].successful and match in res[0].reason, res[0].reason
    assert _design(caller, '/prm') == before
    assert posture(caller).design == 'physical'
    assert node.poll() is None


def test_a_description_that_does_not_parse_is_refused(node, caller, tmp_path):
    bad = tmp_path / 'broken.yaml'
    bad.write_text('name: [unclosed\n  joints: {')
    res = set_params(caller, robots=['puma560', str(bad)])
    assert not res[0].successful and 'broken.yaml' in res[0].reason
    assert posture(caller, robot='delta', mechanism='none', position=[0.7] * 3).success
    assert node.poll() is None


def test_design_applies_to_the_next_request(node, caller):
    assert set_params(caller, design='thesis')[0].successful
    try:
        assert posture(caller).design == 'thesis' and get_param(caller, 'design') == 'thesis'
        r = caller.call(DesignBalancer, '/prm/design_balancer', robot='puma560',
                        mechanism='parallelogram')
        assert 'thesis design' in r.message
    finally:
        assert set_params(caller, design='physical')[0].successful
    assert posture(caller).design == 'physical'


def test_robots_apply_to_the_next_request(node, caller):
    assert set_params(caller, robots=['puma560'])[0].successful
    try:
        r = posture(caller, robot='delta', mechanism='none', position=[0.7] * 3)
        assert not r.success and 'unknown robot' in r.message
    finally:
        assert set_params(caller, robots=['puma560', 'delta'])[0].successful
    assert posture(caller, robot='delta', mechanism='none', position=[0.7] * 3).success


def test_counterweight_distances_and_wear_ratio_apply(node, caller):
    assert set_params(caller, counterweight_distances=[0.2, 0.05],
                      counterweight_wear_ratio=[4.0, 1.5])[0].successful
    try:
        d = _design(caller, '/prm')
        assert d['physical.counterweight_mass_2'] == pytest.approx(FOREARM_MOMENT / 0.05)
        life = caller.call(ProjectServiceLife, '/prm/project_service_life', robot='puma560',
                           mechanism='counterweight', years=1.0)
        assert life.success and life.maintenance_interval_years == pytest.approx(12.0 / 4.0)
    finally:
        assert set_params(caller, counterweight_distances=[0.3, 0.1],
                          counterweight_wear_ratio=[])[0].successful


def test_deterioration_method_and_error_signs_apply(node, caller):
    """first_order (Cheng eqs. 39-47) and the exact model agree to first order in the errors,
    but not exactly; 'negative' errors deteriorate the radius the other way round."""
    q = [0.0, -0.4, 2.3]
    exact = posture(caller, mechanism='none', position=q, service_years=12.0)
    assert set_params(caller, deterioration_method='first_order')[0].successful
    first = posture(caller, mechanism='none', position=q, service_years=12.0)
    assert set_params(caller, deterioration_method='exact', error_signs='negative')[0].successful
    negative = posture(caller, mechanism='none', position=q, service_years=12.0)
    assert set_params(caller, error_signs='worst')[0].successful
    worst = posture(caller, mechanism='none', position=q, service_years=12.0)
    assert set_params(caller, error_signs='positive')[0].successful
    # the worst of the 32 sign combinations includes all-positive and all-negative
    assert worst.deterioration_rate >= max(exact.deterioration_rate,
                                           negative.deterioration_rate)
    assert exact.success and first.success and negative.success
    assert first.deterioration_rate == pytest.approx(exact.deterioration_rate, abs=1e-5)
    assert first.deterioration_rate != exact.deterioration_rate
    assert negative.deterioration_rate != exact.deterioration_rate
    # to first order, DR is odd in the errors
    assert negative.deterioration_rate == pytest.approx(-exact.deterioration_rate, rel=0.1)


def test_output_dir_applies(node, caller, tmp_path):
    assert set_params(caller, output_dir=str(tmp_path / 'new'))[0].successful
    r = caller.call(EvaluateWorkspace, '/prm/evaluate_workspace', robot='puma560',
                    mechanism='none', samples=[3, 3], plot_path='x.png')
    assert r.success, r.message
    assert (tmp_path / 'new' / 'x.png').is_file()
    (tmp_path / 'file').write_text('')
    res = set_params(caller, output_dir=str(tmp_path / 'file'))
    assert not res[0].successful and 'not a directory' in res[0].reason


def test_service_introspection_applies(node, caller, ros_node):
    from gravbal_msgs.srv import EvaluatePosture as EP
    got = []
    sub = ros_node.create_subscription(EP.Event, '/prm/evaluate_posture/_service_event',
                                       got.append, 100)
    try:
        def window(seconds=2.0):              # a fixed window: to see that nothing comes
            end = time.monotonic() + seconds
            while time.monotonic() < end:
                rclpy.spin_once(ros_node, timeout_sec=0.05)

        def events_of_one_call(expect=2):
            """Events of one call: ``expect`` of them, waited for while they come (a stall
            ends the wait), or (expect=0) those of a 2 s window."""
            n0 = len(got)
            assert posture(caller).success
            if not expect:
                window()
                return len(got) - n0
            try:
                wait_count(lambda: len(got), n0 + expect, spin=spinner(ros_node),
                           startup_s=STALL_S, what='the events of a call')
            except Stalled:
                pass                          # the caller's assertion says how many
            return len(got) - n0

        def matched():                        # a call whose events arrive in a 2 s window
            n0 = len(got)
            assert posture(caller).success
            window()
            return len(got) > n0
        wait_for(matched, what='the event subscription matched')   # the start-up allowance
        assert events_of_one_call() >= 2      # request received, response sent
        assert set_params(caller, service_introspection='off')[0].successful
        assert events_of_one_call(0) == 0
        assert set_params(caller, service_introspection='contents')[0].successful
        assert events_of_one_call() >= 2
    finally:
        ros_node.destroy_subscription(sub)


@pytest.mark.parametrize('args, match', [
    (['-p', 'counterweight_distances:=[0.3, 0.1, 0.2]'], 'counterweight_distances'),
    (['-p', 'counterweight_distances:=[1, 2]'], 'counterweight_distances'),
    (['-p', 'design:=bogus'], 'design'),
    (['-p', 'robots:=[nonexistent]'], 'nonexistent'),
    (['-p', 'parallelogram_wear_ratio:=[0.0, 1.0]'], 'parallelogram_wear_ratio'),
    (['-p', 'service_introspection:=off'], 'needs quotes there'),   # YAML made it a bool
    (['-p', 'max_job_memory_mb:=1024'], '1024.0, not 1024'),         # YAML made it an integer
])
def test_bad_start_values_exit_2_with_the_reason(args, match):
    cmd = executable('gravbal_analysis', 'analyser') + ['--ros-args', *args]
    p = run(cmd, env=dict(os.environ))
    assert p.returncode == 2, p.stderr
    assert match in p.stderr and 'Traceback' not in p.stderr

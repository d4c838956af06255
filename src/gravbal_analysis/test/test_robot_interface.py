"""Every robot behind the one interface (robots/base.py) keeps its relations: the terms, the
inverse and forward dynamics and each balanced robot agree with each other, per robot kind."""
import numpy as np
import pytest

from gravbal_analysis.core.errors import RequestError
from gravbal_analysis.robots.loader import load_robot

#: postures inside each robot's workspace (the Delta's must assemble and be regular)
POSTURES = {'puma560': ([-np.pi, -2.0, 0.5], [np.pi, 0.5, 3.5]),
            'delta': ([0.3, 0.3, 0.3], [0.9, 0.9, 0.9]),
            'mahjoub_fig3_4': ([0.2, -1.4], [1.4, -0.2])}


@pytest.fixture(scope='module', params=sorted(POSTURES))
def robot(request):
    return load_robot(request.param)


@pytest.fixture
def motion(robot, rng):
    lo, hi = POSTURES[robot.name]
    n = 8
    return (rng.uniform(lo, hi, (n, robot.nq)), rng.uniform(-1, 1, (n, robot.nq)),
            rng.uniform(-3, 3, (n, robot.nq)))


def test_inverse_dynamics_is_m_qdd_plus_nle(robot, motion):
    Q, V, A = motion
    t = robot.terms(Q, V)
    assert t.M.shape == (len(Q), robot.nq, robot.nq) and t.J.shape == (len(Q), 3, robot.nq)
    tau = robot.inverse_dynamics(Q, V, A)
    assert tau == pytest.approx(np.einsum('nij,nj->ni', t.M, A) + t.nle, abs=1e-9)
    assert robot.forward_dynamics(Q, V, tau) == pytest.approx(A, abs=1e-9)
    assert robot.gravity(Q) == pytest.approx(robot.terms(Q).nle, abs=1e-12)


def test_jacobian_and_jdqd_by_finite_differences(robot, motion):
    Q, V, _ = motion
    h = 1e-6
    t = robot.terms(Q, V)
    Jfd = np.stack([(robot.end_position(Q + h * e) - robot.end_position(Q - h * e)) / (2 * h)
                    for e in np.eye(robot.nq)], axis=2)
    assert t.J == pytest.approx(Jfd, abs=1e-6)
    # Jd qd = d/dt (J(q(t)) qd) along q(t) = q + t qd
    Jdqd = (np.einsum('nij,nj->ni', robot.terms(Q + h * V).J, V)
            - np.einsum('nij,nj->ni', robot.terms(Q - h * V).J, V)) / (2 * h)
    assert t.jdqd == pytest.approx(Jdqd, abs=1e-5)


def test_every_mechanism_keeps_gravity_equal_compensation_plus_residual(robot, motion):
    Q, V, A = motion
    g = robot.gravity(Q)
    for mech in robot.mechanisms:
        for design in robot.designs:
            bal = robot.balanced(mech, design)
            res = bal.residual_torque(Q)
            assert bal.compensation_torque(Q) + res == pytest.approx(g, abs=1e-9)
            t = bal.terms(Q, V)
            assert t.g == pytest.approx(res, abs=1e-9)
            # the balanced robot's inverse dynamics is its own M qdd + nle
            assert bal.inverse_dynamics(Q, V, A) == pytest.approx(
                np.einsum('nij,nj->ni', t.M, A) + t.nle, abs=1e-9)
            assert bal.force.shape == (3,) and bal.limits.shape == (robot.nq,)
            assert bal is robot.balanced(mech, design)          # sized once
    none = robot.balanced('none')
    assert none.compensation_torque(Q) == pytest.approx(0 * g, abs=1e-12)


def test_bad_choices(robot):
    with pytest.raises(RequestError, match='unknown mechanism'):
        robot.balanced('magnets')
    with pytest.raises(RequestError, match='unknown design'):
        robot.balanced('none', 'ideal')
    with pytest.raises(RequestError, match=f'needs {robot.nq} values'):
        robot.check_values([0.0], 'position')


def test_load_robot_refuses_unknown_names_and_kinds(tmp_path):
    with pytest.raises(RequestError, match='unknown robot'):
        load_robot('nonexistent')
    bad = tmp_path / 'odd.yaml'
    bad.write_text('kind: tensegrity\nname: odd\n')
    with pytest.raises(RequestError, match='malformed|unknown description kind'):
        load_robot(str(bad))

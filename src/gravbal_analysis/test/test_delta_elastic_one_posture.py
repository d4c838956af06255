"""The Delta's one-posture elastic path (``DeltaStiffness.posture_one`` / ``solve_one``,
``elastic._elastic_parts_one``, ``Analyzer.elastic`` and ``report`` at one posture) against the
batched numpy path (``posture``, ``blocks``, ``condense``, ``equivalent_wrench``: eqs. 22-23 over
many postures) to 1e-12 relative, on random workspace postures, with and without payload, with
the pantograph and without a mechanism; postures near the constraint singularity; and refused
postures (unreachable, serial or constraint singular): the same error class and message, and
the same reply message. The flexibility-method check of the model is in test_delta_elastic and
test_single_posture."""
import numpy as np
import pytest

from gravbal_analysis.analysis import elastic as el
from gravbal_analysis.analysis.requests import make_analyzer
from gravbal_analysis.core.errors import RequestError
from gravbal_analysis.models.delta import SINGULAR_TOL

from test_delta_elastic import workspace_points

REL = 1e-12


def close(a, b, rel=REL):
    """|a - b| <= rel max |b| (the row's scale)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    return a.shape == b.shape and np.max(np.abs(a - b)) <= rel * np.max(np.abs(b))


@pytest.fixture(scope='module')
def an():
    return make_analyzer('delta')


@pytest.fixture(scope='module')
def stiff(an):
    return an.robot.stiffness


def rim_singularity(stiff):
    """x of the constraint singularity on the upper rim y = 0, z = -0.7 m (bisection on the
    signed det of the parallelograms' unit normals, the batched numpy formulas)."""
    m = stiff.model

    def det(x):
        P = np.array([[x, 0.0, -0.7]])
        th = m.inverse_kinematics(P, check=False)
        e, _, _, _ = m.forearms(th, P)
        n = np.cross(m.v[None], e)
        n = n / np.linalg.norm(n, axis=-1, keepdims=True)
        return np.linalg.det(n)[0]

    lo, hi = 0.6, 0.7
    assert det(lo) * det(hi) < 0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if det(lo) * det(mid) <= 0 else (mid, hi)
    return lo


@pytest.fixture(scope='module')
def postures(stiff, rng_module):
    """Actuated angles: 300 random workspace postures, 40 near the constraint singularity on
    the upper rim (some refused, some accepted), the cylinder's upper rim around the nearest
    point (-0.3, +-0.6, -0.7) m, and random angles (some unreachable or singular)."""
    m = stiff.model
    P = [workspace_points(rng_module, 300)]
    x0 = rim_singularity(stiff)
    d = np.concatenate([[0.0], np.geomspace(1e-9, 3e-2, 19)])
    P.append(np.stack([x0 + np.concatenate([d, -d]), np.zeros(40), np.full(40, -0.7)], 1))
    a = rng_module.uniform(-np.pi, np.pi, 60)
    P.append(np.stack([0.7 * np.cos(a), 0.7 * np.sin(a), np.full(60, -0.7)], 1))
    P = np.concatenate(P)
    th = m.inverse_kinematics(P, check=False)
    th = th[np.all(np.isfinite(th), axis=1)]
    return np.concatenate([th, rng_module.uniform(-np.pi, np.pi, (100, 3))])


@pytest.fixture(scope='module')
def rng_module():
    return np.random.default_rng(20260301)


def _outcome(f):
    try:
        return f()
    except RequestError as exc:
        return type(exc), str(exc)


def test_posture_one_is_posture(stiff, postures):
    """The same accepted postures (theta, P and the legs) and the same refusals."""
    kinds = set()
    for th in postures:
        old = _outcome(lambda: stiff.posture(theta=th[None]))
        new = _outcome(lambda: stiff.posture_one(th[None]))
        if isinstance(old[0], type):
            assert new == old
            kinds.add((old[0].__name__, 'constraint singularity' in old[1]))
            continue
        assert np.array_equal(new[0], old[0]) and np.array_equal(new[1], old[1])
        e, B = new[2]
        e_ref, B_ref, _, _ = stiff.model.forearms(old[0], old[1])
        assert close(e, e_ref[0], 1e-15) and close(B, B_ref[0], 1e-15)
    # both kinds of refusal: no assembly, and the constraint singularity
    assert {('UnreachableError', False), ('SingularPostureError', True)} <= kinds


def test_near_the_constraint_singularity_some_refused_some_not(stiff, postures):
    m = stiff.model
    P = m.forward_kinematics(postures, check=False)
    ok = np.all(np.isfinite(P), axis=1)
    cm = stiff.constraint_measure(postures[ok], P[ok])
    assert (cm < SINGULAR_TOL).sum() >= 2 and ((cm >= SINGULAR_TOL) & (cm < 1e-4)).sum() >= 10


@pytest.mark.parametrize('mechanism', ['pantograph', 'none'])
@pytest.mark.parametrize('payload', [0.0, 12.5])
def test_one_posture_elastic_is_the_batch(an, stiff, postures, mechanism, payload):
    """Analyzer.elastic at one posture against the same postures as rows of one batch (which
    takes the numpy path), and the same refusals as ``posture`` (the batched check)."""
    good, n_refused = [], 0
    for th in postures:
        ref = _outcome(lambda: stiff.posture(theta=th[None]))
        got = _outcome(lambda: an.elastic(mechanism, th[None], payload))
        if isinstance(ref[0], type):
            assert got == ref
            n_refused += 1
        else:
            good.append((th, got))
    assert n_refused >= 5 and len(good) >= 300
    Q = np.array([th for th, _ in good])
    with_i, without = an.elastic(mechanism, Q, payload)
    for k, (_, (gi, go)) in enumerate(good):
        assert gi.shape == go.shape == (1, 6)
        assert close(gi[0], with_i[k]), k
        assert close(go[0], without[k]), k
    # the balanced force changes the answer with the pantograph only
    F = an.balanced(mechanism).force[2]
    assert (F > 0) == (mechanism == 'pantograph')
    assert np.array_equal(with_i, without) == (F == 0)


@pytest.mark.parametrize('self_weight', [True, False])
@pytest.mark.parametrize('payload', [None, 0.0, 33.0])
def test_elastic_parts_of_one_row_is_the_batch(stiff, postures, self_weight, payload):
    m = stiff.model
    P = m.forward_kinematics(postures, check=False)
    ok = np.all(np.isfinite(P), axis=1)
    th, P = postures[ok], P[ok]
    keep = stiff.constraint_measure(th, P) >= SINGULAR_TOL
    serial, parallel = m.singularity_measures(th, P)
    keep &= (serial.min(axis=1) >= SINGULAR_TOL) & (parallel >= SINGULAR_TOL)
    th, P = th[keep], P[keep]
    dg, d1 = el.elastic_parts(stiff, th, P, payload=payload, self_weight=self_weight)
    for k in range(len(th)):
        og, o1 = el.elastic_parts(stiff, th[k:k + 1], P[k:k + 1], payload=payload,
                                  self_weight=self_weight)
        assert close(og[0], dg[k]), k
        assert close(o1[0], d1[k]), k
        x = el.elastic_displacement(stiff, theta=th[k:k + 1], payload=payload, force=931.0,
                                    self_weight=self_weight)
        assert close(x[0], dg[k] + 931.0 * d1[k]), k


@pytest.mark.parametrize('mechanism', ['pantograph', 'none'])
@pytest.mark.parametrize('payload', [0.0, 12.5])
def test_report_elastic_fields_are_the_batch(an, stiff, postures, mechanism, payload):
    """A reply's elastic fields against the batched rows; at a constraint-singular posture the
    reply has none and its message says why (the batched check's words)."""
    m = stiff.model
    P = m.forward_kinematics(postures, check=False)
    ok = np.all(np.isfinite(P), axis=1)
    th, P = postures[ok], P[ok]
    serial, parallel = m.singularity_measures(th, P)
    th = th[(serial.min(axis=1) >= 1e-3) & (parallel >= 1e-3)][::4]    # evaluate() takes them
    n_singular = 0
    for q in th:
        rep = an.report(mechanism, q.tolist(), (), 0.0, '', payload)
        ref = _outcome(lambda: stiff.posture(theta=q[None]))
        if isinstance(ref[0], type):
            n_singular += 1
            assert rep.elastic_displacement == [] == rep.elastic_displacement_unbalanced
            assert rep.message.endswith(f'; no elastic displacement: {ref[1]}')
            continue
        wi, wo = an.elastic(mechanism, np.vstack([q, q]), payload)
        assert close(rep.elastic_displacement, wi[0])
        assert close(rep.elastic_displacement_unbalanced, wo[0])
        assert 'no elastic displacement' not in rep.message
    assert n_singular >= 1


# -- the one-posture forward kinematics (DeltaModel._forward_one) --------------------------------

def numpy_forward(m, th):
    """forward_kinematics(th, check=True) of one posture through the batched numpy path."""
    B, _, _ = m.elbows(th)
    P = m._platform(th, B, True)
    m.check_singular(th, P)
    return P


def boundary_postures(m, n=12):
    """Reachable postures at the workspace's lateral boundary (bisection on reachability along
    rays at z = -1 m): a leg stretched, the serial measure from ~1e-8 up to ~1e-3."""
    out = []
    for k, a in enumerate(np.linspace(0, 2 * np.pi, n, endpoint=False)):
        d = np.array([np.cos(a), np.sin(a), 0.0])
        lo, hi = 0.0, 3.0
        for _ in range(80):
            mid = 0.5 * (lo + hi)
            ok = np.isfinite(m.inverse_kinematics(np.array([[0, 0, -1.0]]) + mid * d,
                                                  check=False)).all()
            lo, hi = (mid, hi) if ok else (lo, mid)
        for back in (0.0, 1e-12, 1e-9, 1e-7, 1e-5):
            out.append(m.inverse_kinematics(np.array([[0, 0, -1.0]]) + (lo - back) * d,
                                            check=False)[0])
    return np.array(out)


def test_forward_one_is_the_numpy_path(stiff, postures):
    """P of one posture (Python floats) against the numpy formulas to 1e-12 relative (bit for
    bit on the numpy build this was written on: counted, not asserted), and the same refusals
    (unassembled, serial, parallel and nothing else) with the same messages."""
    m = stiff.model
    th_all = np.concatenate([postures, boundary_postures(m)])
    kinds, n_python, n_equal = set(), 0, 0
    for th in th_all:
        th = th[None]
        ref = _outcome(lambda: numpy_forward(m, th))
        m._last_fk = None
        got = _outcome(lambda: m.forward_kinematics(th))
        one = m._forward_one(th)
        if isinstance(ref[0], type):
            assert got == ref
            assert one is None
            kinds.add((ref[0].__name__, ref[1].split(': ')[-1].split(' (')[0]))
            continue
        assert not isinstance(got[0], type), got
        assert close(got, ref) and got.shape == (1, 3)
        if one is not None:
            n_python += 1
            n_equal += np.array_equal(one, ref)
    assert n_python >= 400 and n_equal >= 1
    assert kinds == {('UnreachableError', 'the parallelograms cannot be assembled'),
                     ('SingularPostureError', 'serial singularity')}


def test_forward_one_cache_and_batches(stiff, postures):
    """A posture asked alone and as a row of a batch: the same P (1e-12); the remembered last
    posture is returned as a copy (changing it changes nothing)."""
    m = stiff.model
    th = postures[:50]
    P = m.forward_kinematics(th, check=False)
    ok = np.all(np.isfinite(P), axis=1)
    for k in np.flatnonzero(ok)[:30]:
        a = m.forward_kinematics(th[k:k + 1])
        a[0, 0] += 1.0                                  # the caller's copy
        b = m.forward_kinematics(th[k:k + 1])
        assert close(b[0], P[k])

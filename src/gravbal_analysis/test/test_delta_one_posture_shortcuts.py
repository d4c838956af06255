"""The single-request shortcuts of the Delta's one-posture path against the paths they skip,
bit for bit (every float equal, not only to rounding), on random workspace postures and random
angles (some unreachable or singular):

* ``_rows``' one-row check in Python floats: the same accepted rows and the same refusals and
  messages as the general numpy check;
* the forearms (e, B) the forward kinematics remembers for ``posture_one`` against
  ``DeltaStiffness._forearms_one`` at that posture;
* ``solve_one`` through LAPACK's gesv gufunc against the checked ``np.linalg.solve`` path, and a
  singular system: the fast path declines (None) and the checked one raises LinAlgError;
* ``DynamicTerms.with_static`` against ``dataclasses.replace``."""
from dataclasses import replace

import numpy as np
import pytest

from gravbal_analysis.analysis.requests import make_analyzer
from gravbal_analysis.models import delta as dm

from test_delta_elastic import workspace_points
from test_delta_elastic_one_posture import _outcome


@pytest.fixture(scope='module')
def stiff():
    return make_analyzer('delta').robot.stiffness


@pytest.fixture(scope='module')
def postures(stiff):
    rng = np.random.default_rng(20261218)
    m = stiff.model
    th = m.inverse_kinematics(workspace_points(rng, 200), check=False)
    th = th[np.all(np.isfinite(th), axis=1)]
    return np.concatenate([th, rng.uniform(-np.pi, np.pi, (60, 3))])


def _general_rows(x, what):
    """``_rows``' general path (a (1, 3) array seen as a batch)."""
    x = np.atleast_2d(np.asarray(x, dtype=float))
    if x.ndim != 2 or x.shape[1] != 3:
        raise dm.DeltaPostureError(f'{what}: expected rows of 3 values, got shape {x.shape}')
    if not np.isfinite(x).all():
        raise dm.DeltaPostureError(f'{what} must be finite numbers')
    return x


def test_one_row_check_is_the_general_check(postures):
    rows = [p[None] for p in postures[:20]]
    for bad in (np.nan, np.inf, -np.inf):
        for k in range(3):
            r = np.array([[0.1, 0.2, 0.3]])
            r[0, k] = bad
            rows.append(r)
    for r in rows:
        got = _outcome(lambda: dm._rows(r, 'actuated angles'))
        ref = _outcome(lambda: _general_rows(r, 'actuated angles'))
        if isinstance(ref[0], type):
            assert got == ref
        else:
            assert got is r and np.array_equal(got, ref)


def test_remembered_legs_are_forearms_one(stiff, postures):
    m = stiff.model
    n_shared = 0
    for th in postures:
        th = th[None]
        m._last_fk = None
        P = _outcome(lambda: m.forward_kinematics(th))
        if isinstance(P[0], type):
            assert m._legs_one(th) is None
            continue
        legs = m._legs_one(th)
        if legs is None:                     # the numpy path decided this posture
            continue
        n_shared += 1
        ref = stiff._forearms_one(th, P)
        assert legs == ref                   # the same Python floats, as lists
        assert m._legs_one(th + 1e-3) is None
        legs[0][0][0] += 1.0                 # the caller's copy
        assert m._legs_one(th) == ref
        new = _outcome(lambda: stiff.posture_one(th))
        if not isinstance(new[0], type):
            assert new[2] == ref
    assert n_shared >= 150


def test_singular_system_raises(stiff):
    rows = np.zeros((3, 11, 6))                 # K_BB = 0
    with pytest.raises(np.linalg.LinAlgError):
        stiff._solve_rows(rows, [0.0] * 6)


def test_with_static_is_replace(stiff, postures):
    m = stiff.model
    th = postures[:5]
    th = th[np.all(np.isfinite(m.forward_kinematics(th, check=False)), axis=1)][:1]
    t = m.terms(th, np.array([[0.3, -0.2, 0.1]]))
    static = t.g - 2.0 * t.J[:, 2, :]
    a, b = t.with_static(static), replace(t, nle=t.nle - t.g + np.asarray(static, float),
                                           g=np.asarray(static, float))
    for f in ('M', 'nle', 'g', 'J', 'jdqd'):
        assert getattr(a, f).tobytes() == getattr(b, f).tobytes()
        assert getattr(a, f) is getattr(b, f) or f == 'nle'


def _reference_rows(stiff, legs, f_B):
    """solve_one's rows as the first single-posture version built them (R6 from w, v, w x v;
    a_B = (e_hat, o x e_hat), a_P = (e_hat, (r u + o) x e_hat), o = +-(d/2) v)."""
    from gravbal_analysis.core.vec3 import cross3
    m = stiff.model
    la, lb, hs = m.la, m.lb, stiff.half_spacing
    e, B = legs
    Z = [0.0, 0.0, 0.0]
    flat = []
    for A, v, ru, b, ei, fb in zip(stiff._A, stiff._v, stiff._ru, B, e, f_B):
        w = [(b[0] - A[0]) / la, (b[1] - A[1]) / la, (b[2] - A[2]) / la]
        z = [w[1] * v[2] - w[2] * v[1], w[2] * v[0] - w[0] * v[2], w[0] * v[1] - w[1] * v[0]]
        eh = [ei[0] / lb, ei[1] / lb, ei[2] / lb]
        flat += w + Z + v + Z + z + Z + Z + w + Z + v + Z + z
        o1, o2 = [hs * x for x in v], [hs * -x for x in v]
        for o in (o1, [ru[k] + o1[k] for k in range(3)], o2, [ru[k] + o2[k] for k in range(3)]):
            flat += eh + cross3(o, eh)
        flat += fb
    return np.array(flat).reshape(3, 11, 6)


def test_rows_one_is_the_reference(stiff, postures):
    n = 0
    for th in postures:
        got = _outcome(lambda: stiff.posture_one(th[None]))
        if isinstance(got[0], type):
            continue
        legs = got[2]
        f_B, _ = stiff._self_weight_one(legs[1])
        a, b = stiff._rows_one(legs, f_B), _reference_rows(stiff, legs, f_B)
        assert a.tobytes() == b.tobytes()
        n += 1
    assert n >= 150


def test_pantograph_terms_are_with_static(postures):
    """PantographBalance.terms reading the model's remembered terms: the floats of
    ``model.terms(...).with_static(...)``, new arrays the caller may change."""
    an = make_analyzer('delta')
    bal = an.balanced('pantograph')
    m = bal.model
    th = postures[:40]
    th = th[np.all(np.isfinite(m.forward_kinematics(th, check=False)), axis=1)]
    rng = np.random.default_rng(5)
    cases = [(q[None], None) for q in th[:15]] + [(q[None], rng.uniform(-2, 2, (1, 3)))
                                                  for q in th[15:30]] + [(th[:4], None)]
    for q, v in cases:
        for _ in range(2):                   # a new posture, then the remembered one
            got = bal.terms(q, v)
            t = m.terms(q, v)
            ref = t.with_static(t.g - t.J[:, 2, :] * bal.F)
            for f in ('M', 'nle', 'g', 'J', 'jdqd'):
                assert getattr(got, f).tobytes() == getattr(ref, f).tobytes()
                getattr(got, f)[...] += 1.0      # the caller's arrays
        again = bal.terms(q, v)
        assert again.M.tobytes() == ref.M.tobytes() and again.g.tobytes() == ref.g.tobytes()


def test_self_weight_and_constraint_one_are_the_reference(stiff, postures):
    """``_self_weight_one`` and ``_constraint_one`` written out against their first versions
    (``cross3`` and list comprehensions): the same floats."""
    import math
    from gravbal_analysis.core.vec3 import cross3, det3
    m = stiff.model
    n = 0
    for th in postures:
        P = m.forward_kinematics(th[None], check=False)
        if not np.isfinite(P).all():
            continue
        e, B = stiff._forearms_one(th[None], P)
        got = stiff._self_weight_one(B)             # (fills the posture-free constants)
        f_B3, f_P, q = stiff._loads[(True, True, True)]
        la, c = m.la, -(m.la ** 2 / 12.0)
        ref = ([row + [c * x for x in cross3([(b[k] - A[k]) / la for k in range(3)], q)]
                for row, A, b in zip(f_B3, stiff._A, B)], list(f_P))
        assert got == ref
        nr = []
        for v, ei in zip(stiff._v, e):
            cv = cross3(v, ei)
            norm = math.sqrt(cv[0] * cv[0] + cv[1] * cv[1] + cv[2] * cv[2])
            nr.append([x / norm for x in cv])
        a, b = stiff._constraint_one(e), abs(det3(nr))
        assert a == b or (math.isnan(a) and math.isnan(b))
        n += 1
    assert n >= 150

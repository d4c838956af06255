"""Deterioration rate (Cheng 2011 eqs. 50-51) of an arm whose kinematic parameters carry errors.

DR_p = (r_i - r_e) / r_i (eq. 50): r_i is the acceleration radius as built, r_e the radius with
the errors. The error state after t years of service comes from controller ageing
(:mod:`ageing`, every joint's theta) and joint wear (:mod:`wear`, the wearing links' lengths).

Methods:
* exact: the Pinocchio model is rebuilt with the perturbed Table 2 rows (error_model.perturbed_arm),
  and J, M and g are all re-evaluated.
* first_order: the corrected Jacobian of eqs. 39-47 (error_model.first_order_jacobian), with M and
  g of the perturbed model. The thesis corrects J only. M and g change to first order too, so
  the two methods agree to first order only if both carry those changes. Their difference then
  shrinks quadratically with the errors (tested).

Signs: the thesis gives magnitudes only. ``signs`` is 'positive' (the default, deterministic:
angles lead and lengths grow), 'negative', an explicit +-1 list per error component
(``error_components``: theta of each aged joint, then each wearing link), or 'worst', which
tries every combination and keeps the largest DR (per posture, or per region for DR_w).
"""
from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from . import ageing, error_model
from ..mechanisms.balancer import BalancedArm
from .radius import balanced_radius
from ..core.errors import RequestError
from ..core.memo import ObjectCache

__all__ = ['SIGN_MODES', 'METHODS', 'AgeingState', 'error_components', 'ageing_state',
           'error_state', 'sign_vectors', 'perturbed_balanced', 'request_errors',
           'deterioration_rate', 'rate']

SIGN_MODES = ('positive', 'negative', 'worst')
METHODS = ('exact', 'first_order')
_P = {p: i for i, p in enumerate(error_model.PARAMETERS)}


@dataclass(frozen=True)
class AgeingState:
    """Error magnitudes after ``years`` of service."""

    years: float
    angular_error_deg: float
    wearing_links: tuple          # names
    length_error: tuple           # m, per wearing link


def error_components(desc) -> list:
    """(row index, parameter index, name) of every error the ageing model sets."""
    em = desc.error_model
    comps = [(j - 1, _P['theta'], f'theta_{j}') for j in em['ageing']['joints']]
    comps += [(lk['row'] - 1, _P[lk['parameter']], lk['name']) for lk in em['wear']['links']]
    return comps


def wearing_link_lengths(desc) -> list:
    """|a| or |d| of every wearing link (m), Table 2's nominal rows; a robot constant, kept
    per description (a request with service_years needs it twice)."""
    return list(_CONSTANTS.get(desc, 'lengths', lambda: _wearing_link_lengths(desc)))


_CONSTANTS = ObjectCache(64)      # per description: its constants and recent ageing states


def _wearing_link_lengths(desc) -> tuple:
    rows = error_model.nominal_rows(desc)
    return tuple(abs(rows[lk['row'] - 1, _P[lk['parameter']]])
                 for lk in desc.error_model['wear']['links'])


def ageing_state(desc, years: float, wear_ratios) -> AgeingState:
    """Angular error (Table 1 column 2: ``ageing.angular_error_deg``) and length errors
    (columns 3-8: ``wear.length_error``, linear Archard wear, eq. 58) after ``years``: a pure
    function of (description, years, wear ratios), kept per description (frozen, shared)."""
    ratios = tuple(wear_ratios)
    if type(years) not in (float, int) or not all(type(r) in (float, int) for r in ratios):
        return _ageing_state(desc, years, ratios)      # arrays, numpy scalars: not kept
    key = (type(years), years, tuple(type(r) for r in ratios), ratios)
    return _STATES.get(desc, key, lambda: _ageing_state(desc, years, ratios))


_STATES = ObjectCache(32)


def _ageing_state(desc, years, wear_ratios) -> AgeingState:
    em = desc.error_model
    ag, wr = em['ageing'], em['wear']
    ang = float(ageing.angular_error_deg(years, ag['final_error_deg'], ag['horizon_years']))
    from .wear import length_error
    lengths = wearing_link_lengths(desc)
    le = tuple(float(length_error(years, L, r, wr['allowable_fraction'], wr['horizon_years']))
               for L, r in zip(lengths, wear_ratios))
    return AgeingState(years, ang, tuple(lk['name'] for lk in wr['links']), le)


def error_state(desc, state: AgeingState, signs) -> np.ndarray:
    """The (rows, 5) error state for an ageing state and a +-1 sign per component."""
    comps = error_components(desc)
    mags = ([np.radians(state.angular_error_deg)] * len(desc.error_model['ageing']['joints'])
            + list(state.length_error))
    E = np.zeros(_CONSTANTS.get(desc, 'shape', lambda: error_model.nominal_rows(desc).shape))
    for (row, par, _), m, s in zip(comps, mags, signs):
        E[row, par] += s * m
    return E


def sign_vectors(desc, signs) -> list:
    """The sign combinations to evaluate for a ``signs`` option."""
    m = len(error_components(desc))
    if isinstance(signs, str):
        if signs in ('', 'positive'):
            return [np.ones(m)]
        if signs == 'negative':
            return [-np.ones(m)]
        if signs == 'worst':
            return [np.array(c, float) for c in itertools.product((1.0, -1.0), repeat=m)]
        raise RequestError(f'unknown error signs {signs!r}: use one of {", ".join(SIGN_MODES)} '
                           f'or {m} values of +1/-1')
    s = np.asarray(signs, float)
    if s.shape != (m,) or not np.all(np.abs(s) == 1.0):
        names = ', '.join(c[2] for c in error_components(desc))
        raise RequestError(f'error signs need {m} values of +1/-1 ({names}), got {list(signs)}')
    return [s]


def perturbed_balanced(bal: BalancedArm, E) -> BalancedArm:
    """``bal`` with its kinematic parameters carrying the error state ``E`` (exact method: the
    model rebuilt, error_model.perturbed_arm), the same design and payload. Built once per
    (balanced robot, error state) and then shared (read-only): a request with service_years
    rebuilds no Pinocchio model."""
    E = np.asarray(E, float)
    return _PERTURBED.get(bal, (E.shape, E.tobytes()), lambda: _perturbed_balanced(bal, E))


_PERTURBED = ObjectCache(16)


def request_errors(bal: BalancedArm, state: AgeingState, signs='positive') -> tuple:
    """(signs s, error state E, perturbed balanced robot or None where E is zero) for every
    sign combination of ``signs`` (``sign_vectors``) at the ageing state ``state``: what a
    request with service_years evaluates besides the posture, a pure function of (bal, state,
    signs), kept per balanced robot (read-only arrays, shared)."""
    key = (state, signs if isinstance(signs, str) else tuple(float(x) for x in signs))
    return _ERRORS.get(bal, key, lambda: _request_errors(bal, state, signs))


_ERRORS = ObjectCache(4)         # per balanced robot: 'worst' keeps 2^m models per state


def _request_errors(bal, state, signs) -> tuple:
    out = []
    for s in sign_vectors(bal.base.desc, signs):
        E = error_state(bal.base.desc, state, s)
        pbal = perturbed_balanced(bal, E) if np.any(E) else None
        s.flags.writeable = False
        E.flags.writeable = False
        out.append((s, E, pbal))
    return tuple(out)


def rate(r_i, r_e) -> np.ndarray:
    """DR_p = (r_i - r_e) / r_i (eq. 50) of every posture (arrays of radii), 0 where r_i = 0."""
    r_i, r_e = np.asarray(r_i, float), np.asarray(r_e, float)
    d = r_i - r_e
    return np.divide(d, r_i, out=np.zeros_like(d), where=r_i > 0)


def _perturbed_balanced(bal: BalancedArm, E) -> BalancedArm:
    pbal = BalancedArm(error_model.perturbed_arm(bal.base, E), bal.design)
    pbal.payload_weight = getattr(bal, 'payload_weight', None)   # the payload stays (radius.py)
    return pbal


def _r_e(bal: BalancedArm, Q, V, bound, E, method, pbal=None):
    pbal = perturbed_balanced(bal, E) if pbal is None else pbal
    J = error_model.first_order_jacobian(bal.base.desc, Q, E) if method == 'first_order' else None
    return balanced_radius(pbal, Q, V, bound, J=J).radius


def deterioration_rate(bal: BalancedArm, Q, state: AgeingState, V=None, bound='ellipsoid',
                       signs='positive', method='exact', per='posture', r_i=None):
    """DR_p (eq. 50) for every posture. Returns (dr, r_i, r_e, signs used).

    ``per`` = 'posture': with signs='worst' each posture takes its own worst combination;
    'region': one combination for all, the one with the largest mean DR (eq. 51).
    ``r_i``: the as-built radii, if already known.
    """
    if method not in METHODS:
        raise RequestError(f'unknown method {method!r}: use one of {", ".join(METHODS)}')
    Q = np.atleast_2d(np.asarray(Q, float))
    if r_i is None:
        r_i = balanced_radius(bal, Q, V, bound).radius
    best = None
    try:
        hash(state)
        combos = request_errors(bal, state, signs)      # kept: 'worst' has 2^m models
    except TypeError:                                   # an ageing state of arrays
        combos = [(s, error_state(bal.base.desc, state, s), None)
                  for s in sign_vectors(bal.base.desc, signs)]
    for s, E, pbal in combos:
        r_e = (_r_e(bal, Q, V, bound, E, method, pbal) if np.any(E)
               else r_i)                                # as built: DR = 0
        dr = rate(r_i, r_e)
        if best is None:
            best = (dr, r_e, np.tile(s, (len(Q), 1)))
        elif per == 'posture':
            worse = dr > best[0]
            best = (np.where(worse, dr, best[0]), np.where(worse, r_e, best[1]),
                    np.where(worse[:, None], s, best[2]))
        elif dr.mean() > best[0].mean():
            best = (dr, r_e, np.tile(s, (len(Q), 1)))
    return best[0], r_i, best[1], best[2]

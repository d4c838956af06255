"""The acceleration radius of a balanced robot, for every posture (Cheng 2011 eqs. 27-30, 54, 57).

Any balanced robot (``Robot.balanced``: :class:`mechanisms.balancer.BalancedArm`,
:class:`mechanisms.pantograph.PantographBalance`) gives its terms M, c + residual, J and Jd qd;
:func:`core.acceleration_radius.image_map` turns them into the image of the torque set (any
number of joints) and :func:`core.acceleration_radius.image_radius` into the radius. The thesis
designs are idealised (the balanced robot's gravity taken as zero, Cheng's assumption): their
standing torque is then zero in the radius, while the residual torque reported stays what the
mechanism leaves. A payload (``Robot.balanced(..., payload=m)``) is not the mechanism's to
balance: an idealised design's standing torque is then the payload's alone, -J^T (m g_vec).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..core.acceleration_radius import SCALAR_ROWS, image_map, image_radius, image_radius_rows
from .force_capability import force_set_3

__all__ = ['RadiusResult', 'balanced_radius', 'balanced_radii', 'idealised_static']


@dataclass
class RadiusResult:
    radius: np.ndarray          # (N,) m/s^2
    singular: np.ndarray        # (N,) bool
    residual: np.ndarray        # (N, n) torque still needed with the mechanism, standing
    terms: object = None        # the balanced robot's DynamicTerms
    #: per posture, (J, limits, (U, sigma)) of the force set A = L^-1 J^T of terms.J (nested
    #: lists), decomposed with the radius (``balanced_radii``'s ``force_limits``), or None
    force_svd: object = None


def balanced_radius(bal, Q, V=None, bound: str = 'ellipsoid', J=None,
                    rows=None) -> RadiusResult:
    """Acceleration radius of a balanced robot for every posture (rows of Q, and of V).

    ``J`` replaces the model's end-point Jacobian (the first-order corrected one of Cheng
    eqs. 39-47); ``rows``: the task coordinates (a planar arm's two; None: all three)."""
    return balanced_radii([bal], Q, V, bound, rows, J=J)[0]


#: ``balanced_radii`` stacks the robots' image maps into one batch up to this many rows in all
#: (a single request, small batches); larger batches (workspace maps) are evaluated robot by
#: robot, so that their peak memory does not grow
STACK_ROWS = 1024


def balanced_radii(bals, Q, V=None, bound: str = 'ellipsoid', rows=None, J=None,
                   force_limits=None) -> list:
    """``balanced_radius`` of several balanced robots at the same postures: a RadiusResult per
    robot. Each robot's terms come from its own model; with equal torque limits their image maps
    and radii are evaluated as one stacked batch (eqs. 27-30 row by row, so every row gets the
    numbers it gets alone): a request's robot with and without its mechanism costs one numpy
    evaluation instead of two. ``force_limits``: a single request's ellipsoid radii also
    decompose the force sets L^-1 J^T of these limits (Mahjoub ch. 4, ``capability_rows``) in
    their LAPACK call (RadiusResult.force_svd)."""
    Q = np.atleast_2d(np.asarray(Q, float))
    parts = []
    for bal in bals:
        t = bal.terms(Q, V)
        static = idealised_static(bal, t) if bal.design.idealised else t.g
        Jt, jdqd = (t.J if J is None else J), t.jdqd
        if rows is not None:
            Jt, jdqd = Jt[:, list(rows)], jdqd[:, list(rows)]
        parts.append((t, Jt, static, jdqd, np.asarray(bal.limits, float)))
    limits = parts[0][4]
    lim = limits.tolist()
    same_limits = all(p[4] is limits or p[4].tolist() == lim for p in parts[1:])
    if (len(parts) * len(Q) <= SCALAR_ROWS and same_limits
            and all(p[1].shape[1:] == (3, 3) for p in parts)):
        # a single request's few rows (3-joint arm, all task rows): the scalar kernel, on the
        # rows as Python lists (tau0 = static + (c + g - g): the batched path's operations)
        M, Jr, tau0, jd = [], [], [], []
        for t, Jt, static, jdqd, _ in parts:
            M += t.M.tolist()
            Jr += Jt.tolist()
            jd += jdqd.tolist()
            for s, c, g in zip(static.tolist(), t.nle.tolist(), t.g.tolist()):
                tau0.append([s[0] + (c[0] - g[0]), s[1] + (c[1] - g[1]), s[2] + (c[2] - g[2])])
        extra, which = [], []
        if (force_limits is not None and J is None and rows is None
                and bound in ('', 'ellipsoid')       # (a J that is not finite: no SVD of it)
                and all(math.isfinite(x) for Jk in Jr for row in Jk for x in row)):
            flim = [float(x) for x in force_limits]
            for Jk in Jr:                   # the rows' distinct J (here the model's J)
                if Jk not in which:
                    which.append(Jk)
                    extra.append(force_set_3(Jk, flim))
        r, singular, svds = image_radius_rows(M, Jr, tau0, jd, lim, bound, extra=extra)
        n = len(Q)
        out = []
        for k, p in enumerate(parts):
            fsvd = (None if not svds else
                    [(Jk, flim, svds[which.index(Jk)]) for Jk in Jr[k * n:(k + 1) * n]])
            out.append(RadiusResult(np.array(r[k * n:(k + 1) * n], float),
                                    np.array(singular[k * n:(k + 1) * n], bool), p[0].g, p[0],
                                    fsvd))
        return out
    if len(parts) > 1 and len(parts) * len(Q) <= STACK_ROWS and same_limits:
        A, a0, singular = image_map(
            np.concatenate([p[0].M for p in parts]), np.concatenate([p[1] for p in parts]),
            np.concatenate([p[2] for p in parts]),
            velocity_terms=np.concatenate([p[0].nle - p[0].g for p in parts]),
            jdqd=np.concatenate([p[3] for p in parts]), limits=limits)
        r = image_radius(A, a0, bound)
        n = len(Q)
        return [RadiusResult(r[k * n:(k + 1) * n], singular[k * n:(k + 1) * n], p[0].g, p[0])
                for k, p in enumerate(parts)]
    out = []
    for t, Jt, static, jdqd, lim in parts:
        A, a0, singular = image_map(t.M, Jt, static, velocity_terms=t.nle - t.g, jdqd=jdqd,
                                    limits=lim)
        out.append(RadiusResult(image_radius(A, a0, bound), singular, t.g, t))
    return out


def idealised_static(bal, t) -> np.ndarray:
    """The standing torque of an idealised design (gravity taken as balanced): zero, or the
    payload's -J^T (m g_vec) when the balanced robot holds one (``payload_weight``)."""
    w = getattr(bal, 'payload_weight', None)
    if w is None:
        return np.zeros_like(t.g)
    return -np.einsum('kij,i->kj', t.J, np.asarray(w, float))

"""True force capability (Mahjoub 1990 ch. 4): force radius and payload capacity, batched.

Sign convention. F is the task force: the force the end point applies to its surroundings
(eq. 4.4, tau = J^T F). Holding the arm still while applying F takes the motor torque

    tau_m = s(q) + J^T F,

s(q) the static torque (g(q) = dU/dq for the bare arm; the residual g(q) - tau_mechanism with a
balancing mechanism). With the generalized weight W (J^T W = -s, see generalized_weight.py),
tau_m = J^T (F - W): Mahjoub's eq. of sec. 4.4, the force ellipsoid (F - W)^T B (F - W) = P with
B = J K J^T (eqs. 4.6-4.7), shifted to the tip of W. The torque bound is the ellipsoid
||L^-1 tau_m|| <= 1 (eq. 4.2 with P = 1 and K_mi = L_i, L = diag(limits): Cheng 2011 eq. 26) or
the box |tau_m,i| <= limit_i (Cheng eq. 23). In the end point's task coordinates F_t (``rows``,
as in generalized_weight.py) the force set is

    {F_t : ||A F_t + h|| <= 1}  (ellipsoid),   {F_t : |A F_t + h|_i <= 1}  (box),
    A = L^-1 J_t^T  (n x m),   h = L^-1 s  (n,).

Force radius: the largest force magnitude the end point can apply in every direction while it
holds the arm, i.e. the distance from the origin to the boundary of the force set (0 where the
motors cannot even hold the arm). With m = n (a square task Jacobian) the set has the form
core.acceleration_radius.radius_ellipsoid / radius_box solve, with W = A. Where A is not square
(a redundant arm, n > m) or not of full rank (a singular posture: the set is a cylinder along
the forces the structure carries), the ellipsoid case is reduced here to a square one: with
A = U diag(s) V^T, r = rank A, p = U^T h, ||A F + h||^2 = ||diag(s_r) V_r^T F + p_r||^2 +
||p_rest||^2, so the set is {y = V_r^T F : ||diag(s_r) y + p_r|| <= c}, c^2 = 1 - ||p_rest||^2,
and the distance is radius_ellipsoid(diag(s_r)/c, p_r/c) (|F| >= |y|, equality on the nearest
boundary point). The box radius min_i (1 - |h_i|) / ||a_i|| holds for any A.

Payload capacity: the largest mass m >= 0 at the end point that the arm holds (kg). The end
point then pushes up on the mass with F = -m g_vec (the gravity vector g_vec), so
tau_m(m) = s + m b, b = -J^T g_vec, and the feasible masses are an interval (a quadratic in m for
the ellipsoid, one slab per motor for the box). The computation needs no J^-1, so it holds at
singular postures too.
"""
from __future__ import annotations

import numpy as np

import math

from ..core.acceleration_radius import (BOUNDS, SCALAR_ROWS, _nearest_boundary_one, radius_box,
                                        radius_ellipsoid)
from .generalized_weight import SINGULAR_TOL, task_jacobian

__all__ = ['RANK_TOL', 'force_set', 'force_radius', 'payload_interval', 'payload_capacity',
           'capability_small', 'capability_rows', 'force_set_3']

#: singular values of A below this fraction of the largest count as 0 (exactly singular postures)
RANK_TOL = 1e-12
#: ``capability_rows`` solves J^T W = -static by cofactors where cond_F(J) = ||J||_F ||J^-1||_F
#: is at most this: its error and the SVD's are both about cond eps, so that they agree to
#: well under 1e-12 of |W| (random PUMA postures: median 7, 3.6 % above 100; the Delta's
#: below 10); more ill-conditioned rows take the SVD of J, as ``generalized_weight`` does
COND_COFACTOR = 100.0


def _check_bound(bound):
    if bound in ('', 'ellipsoid'):
        return 'ellipsoid'
    if bound == 'box':
        return 'box'
    raise ValueError(f'unknown torque_bound {bound!r}: use one of {", ".join(BOUNDS)}')


def _static(static, N, n):
    static = np.atleast_2d(np.asarray(static, float))
    if static.shape != (N, n):
        raise ValueError(f'static torque shape {static.shape} does not match ({N}, {n})')
    return static


def force_set(J, static, limits, rows=None):
    """A = L^-1 J_t^T (N, n, m) and h = L^-1 static (N, n): the force set is ||A F_t + h|| <= 1."""
    Jt, _ = task_jacobian(J, rows)
    N, m, n = Jt.shape
    Linv = 1.0 / np.asarray(limits, float)
    if Linv.shape != (n,) or not np.all(Linv > 0):
        raise ValueError(f'need {n} positive torque limits, got {limits!r}')
    A = Linv[None, :, None] * np.swapaxes(Jt, 1, 2)
    h = Linv[None, :] * _static(static, N, n)
    return A, h


def _radius_ellipsoid_any(A, h, rank_tol=RANK_TOL):
    """Distance from 0 to the boundary of {F : ||A F + h|| <= 1} for any A (N, n, m)."""
    N, n, m = A.shape
    U, s, Vt = np.linalg.svd(A, full_matrices=True)       # U (N, n, n), s (N, min(n, m))
    rank = np.sum(s > rank_tol * s[:, :1], axis=1)
    if n == m and np.all(rank == m):
        return radius_ellipsoid(A, h)
    p = np.einsum('kji,kj->ki', U, h)                     # U^T h
    out = np.zeros(N)
    for r in np.unique(rank):
        idx = np.flatnonzero(rank == r)
        c2 = 1.0 - np.einsum('ki,ki->k', p[idx, r:], p[idx, r:])
        ok = c2 > 0.0
        if r == 0:                                        # A = 0: every force or none
            out[idx] = np.where(ok, np.inf, 0.0)
            continue
        c = np.sqrt(np.where(ok, c2, 1.0))[:, None]
        Wr = np.zeros((len(idx), r, r))
        Wr[:, np.arange(r), np.arange(r)] = s[idx, :r] / c
        out[idx] = np.where(ok, radius_ellipsoid(Wr, p[idx, :r] / c), 0.0)
    return out


def force_radius(J, static, limits, bound: str = 'ellipsoid', rows=None):
    """Force radius (N,), N: the force the end point can apply in every direction (ch. 4).

    J (N, 3, n), static (N, n) the holding torque (g(q) or the residual with a mechanism),
    limits (n,) N m, ``rows`` the task coordinates (planar arm in x-z: (0, 2)). 0 where the
    motors cannot hold the arm.
    """
    bound = _check_bound(bound)
    A, h = force_set(J, static, limits, rows)
    if bound == 'box':
        return radius_box(A, h)
    return _radius_ellipsoid_any(A, h)


def payload_interval(J, static, limits, gravity, bound: str = 'ellipsoid'):
    """[m_lo, m_hi] (kg, each (N,)) of end-point masses the arm can hold; NaN where none can.

    tau_m(m) = static + m b, b = -J^T gravity (J (N, 3, n), gravity (3,) m/s^2). m_lo < 0 means
    the arm could also push down on the end point; +-inf where b = 0 on a side.
    """
    bound = _check_bound(bound)
    J = np.asarray(J, float)
    N, _, n = J.shape
    Linv = 1.0 / np.asarray(limits, float)
    if Linv.shape != (n,) or not np.all(Linv > 0):
        raise ValueError(f'need {n} positive torque limits, got {limits!r}')
    h = Linv[None, :] * _static(static, N, n)
    b = Linv[None, :] * np.einsum('kij,i->kj', J, -np.asarray(gravity, float))
    if bound == 'ellipsoid':
        bb = np.einsum('ki,ki->k', b, b)
        hb = np.einsum('ki,ki->k', h, b)
        hh = np.einsum('ki,ki->k', h, h)
        disc = hb ** 2 - bb * (hh - 1.0)
        with np.errstate(divide='ignore', invalid='ignore'):
            root = np.sqrt(np.where(disc >= 0.0, disc, np.nan))
            lo = (-hb - root) / bb
            hi = (-hb + root) / bb
        flat = ~(bb > 0.0)
        lo = np.where(flat, np.where(hh <= 1.0, -np.inf, np.nan), lo)
        hi = np.where(flat, np.where(hh <= 1.0, np.inf, np.nan), hi)
        return lo, hi
    with np.errstate(divide='ignore', invalid='ignore'):
        a1 = (-1.0 - h) / b
        a2 = (1.0 - h) / b
    zero = b == 0.0
    ok0 = np.abs(h) <= 1.0
    row_lo = np.where(zero, np.where(ok0, -np.inf, np.inf), np.minimum(a1, a2))
    row_hi = np.where(zero, np.where(ok0, np.inf, -np.inf), np.maximum(a1, a2))
    lo = np.max(row_lo, axis=1)
    hi = np.min(row_hi, axis=1)
    empty = ~(lo <= hi)
    return np.where(empty, np.nan, lo), np.where(empty, np.nan, hi)


def payload_capacity(J, static, limits, gravity, bound: str = 'ellipsoid'):
    """Payload capacity (N,), kg: the largest mass m >= 0 at the end point the arm can hold.

    0 where no mass m >= 0 can be held (the motors cannot hold the arm); inf where the payload
    loads no motor (b = 0). With a mechanism, ``static`` is the residual torque.
    """
    _, hi = payload_interval(J, static, limits, gravity, bound)
    return np.where(hi >= 0.0, hi, 0.0)


def capability_small(J, static, limits, gravity, bound: str = 'ellipsoid'):
    """(W (K, 3), force radius (K,), payload capacity (K,)) of a few rows (at most SCALAR_ROWS)
    of a square 3-joint robot (J (K, 3, 3), all task rows): ``generalized_weight``,
    ``force_radius`` and ``payload_capacity`` of a single request, the same numbers to rounding
    (``capability_rows``, on the rows as lists). None where the batched functions take a branch
    this does not (a rank-deficient force set, a zero row of it, a number that is not finite):
    the caller then uses them."""
    J = np.asarray(J, float)
    if len(J) > SCALAR_ROWS or J.shape[1:] != (3, 3):
        _check_bound(bound)
        return None
    out = capability_rows(J.tolist(), np.asarray(static, float).tolist(),
                          [float(x) for x in limits], [float(x) for x in gravity], bound)
    return None if out is None else tuple(np.array(x, float) for x in out)


def _cofactors_3(J):
    """(cofactor matrix C of J, det J) of one 3 x 3 (nested lists): J^-1 = C^T / det J."""
    (a, b, c), (d, e, f), (g, h, i) = J
    C = ((e * i - f * h, f * g - d * i, d * h - e * g),
         (c * h - b * i, a * i - c * g, b * g - a * h),
         (b * f - c * e, c * d - a * f, a * e - b * d))
    return C, a * C[0][0] + b * C[0][1] + c * C[0][2]


def force_set_3(J, limits) -> list:
    """The force set's A = L^-1 J^T (module doc) of one 3 x 3 J, limits 3 floats, as nested
    lists (``capability_rows``'s, to the bit)."""
    Linv = [1.0 / x for x in limits]
    return [[Linv[i] * J[j][i] for j in range(3)] for i in range(3)]


def capability_rows(J, static, limits, gravity, bound: str = 'ellipsoid', svd=None):
    """``capability_small`` of rows given as Python lists: J[k] (3 x 3), static[k], limits,
    gravity (3 floats each). Returns (W rows, force radii, payload capacities) as lists, or None
    (``capability_small``).

    In Python floats: the generalized weight (Mahjoub sec. 3.3) W = -J^-T static by cofactors,
    W_m = -sum_i C_mi static_i / det J (Cramer's rule; the SVD route, ``_capability_svd``, where
    J is ill-conditioned, cond_F(J) > COND_COFACTOR), the force radius for the box bound
    (min_i (1 - |h_i|) / ||a_i||, Cheng eq. 23 on the force set of the module doc) and the
    payload capacity (``payload_interval``). The ellipsoid's force radius (eq. 4.2: the force
    set's boundary distance) takes one LAPACK ``svd`` of the force sets A = L^-1 J^T with
    distinct J, and the secular equation in floats (``_nearest_boundary_one``). ``svd``: per
    row, None or the (U, sigma) lists of its A = ``force_set_3(J[k], limits)`` already taken
    (``balanced_radii``'s LAPACK call): those rows need no call of their own."""
    bound = _check_bound(bound)
    K = len(J)
    if K > SCALAR_ROWS:
        return None
    Linv = [1.0 / x for x in limits]
    grav = [-x for x in gravity]
    distinct, first = [], []        # rows with distinct J; first[k]: the first row with J[k]
    for k in range(K):
        for d in distinct:
            if J[d] == J[k]:
                first.append(d)
                break
        else:
            distinct.append(k)
            first.append(k)
    cof = {}
    for d in distinct:
        C, det = _cofactors_3(J[d])
        nJ = math.sqrt(sum(x * x for row in J[d] for x in row))
        nC = math.sqrt(sum(x * x for row in C for x in row))
        if not (det != 0.0 and nJ * nC <= COND_COFACTOR * abs(det)):
            return _capability_svd(J, static, limits, gravity, bound)
        cof[d] = (C, det)
    A = {d: force_set_3(J[d], limits) for d in distinct}
    if bound == 'ellipsoid':                        # one LAPACK call for every distinct A
        given = {d: svd[d] for d in distinct if svd is not None and svd[d] is not None}
        need = [d for d in distinct if d not in given]
        if need:
            U_, s_, _ = np.linalg.svd(np.array([A[d] for d in need]), full_matrices=False)
            given.update(zip(need, zip(U_.tolist(), s_.tolist())))
        svd = given
    W, fr, pc = [], [], []
    for k in range(K):
        d = first[k]
        Jk, st = J[k], static[k]
        h = [Linv[0] * st[0], Linv[1] * st[1], Linv[2] * st[2]]
        (C0, C1, C2), det = cof[d]
        r0, r1, r2 = -st[0], -st[1], -st[2]
        W.append([(C0[0] * r0 + C0[1] * r1 + C0[2] * r2) / det,
                  (C1[0] * r0 + C1[1] * r1 + C1[2] * r2) / det,
                  (C2[0] * r0 + C2[1] * r1 + C2[2] * r2) / det])
        r = _force_radius_row(bound, *(svd[d] if bound == 'ellipsoid' else (None, None)),
                              A[d], h)
        if r is None:
            return None
        fr.append(r)
        hi = _payload_hi(Jk, h, Linv, grav, bound)
        pc.append(hi if hi >= 0.0 else 0.0)
        if not (math.isfinite(fr[-1]) and math.isfinite(pc[-1])):
            return None
    return W, fr, pc


def _force_radius_row(bound, U, s, A, h):
    """The force radius (Mahjoub ch. 4) of one row in floats: the distance from 0 to the
    boundary of the force set {A u + h}, scaled by L^-1 (h = L^-1 static); for the ellipsoid
    from the SVD (U, s) of A = L^-1 J^T, for the box from A's rows (the slabs
    |A_i f + h_i| <= 1). None where the batched functions take another branch (a
    rank-deficient ellipsoid, a zero row of A)."""
    if bound == 'ellipsoid':
        if not (s[1] > RANK_TOL * s[0] and s[2] > RANK_TOL * s[0]):
            return None                                 # rank-deficient: _radius_ellipsoid_any
        p = [U[0][i] * h[0] + U[1][i] * h[1] + U[2][i] * h[2] for i in range(3)]
        ok = p[0] * p[0] + p[1] * p[1] + p[2] * p[2] < 1.0 and s[0] > 0.0 and s[2] > 0.0
        return _nearest_boundary_one(s, p) if ok else 0.0
    rn = [math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]) for a in A]
    if not all(x > 0.0 for x in rn):
        return None
    r = min((1.0 - abs(h[i])) / rn[i] for i in range(3))
    return r if math.isfinite(r) and r > 0.0 else 0.0


def _payload_hi(Jk, h, Linv, grav, bound):
    """``payload_interval``'s upper end for one row in floats: tau_m(m) = static + m b,
    b = -J^T g_vec, scaled by L^-1 (h = L^-1 static); the ellipsoid's larger root of
    ||h + m b||^2 = 1, the box's smallest upper end of the slabs |h_i + m b_i| <= 1."""
    b = [Linv[j] * (Jk[0][j] * grav[0] + Jk[1][j] * grav[1] + Jk[2][j] * grav[2])
         for j in range(3)]
    if bound == 'ellipsoid':
        bb = b[0] * b[0] + b[1] * b[1] + b[2] * b[2]
        hb = h[0] * b[0] + h[1] * b[1] + h[2] * b[2]
        hh = h[0] * h[0] + h[1] * h[1] + h[2] * h[2]
        if not bb > 0.0:
            return math.inf if hh <= 1.0 else math.nan
        disc = hb * hb - bb * (hh - 1.0)
        return (-hb + math.sqrt(disc)) / bb if disc >= 0.0 else math.nan
    lo, hi = -math.inf, math.inf
    for i in range(3):
        if b[i] == 0.0:
            ok0 = abs(h[i]) <= 1.0
            rlo, rhi = (-math.inf, math.inf) if ok0 else (math.inf, -math.inf)
        else:
            a1, a2 = (-1.0 - h[i]) / b[i], (1.0 - h[i]) / b[i]
            rlo, rhi = min(a1, a2), max(a1, a2)
        lo, hi = max(lo, rlo), min(hi, rhi)
    return hi if lo <= hi else math.nan


def _capability_svd(J, static, limits, gravity, bound: str = 'ellipsoid'):
    """``capability_rows`` with the generalized weight from the SVD of J (the pseudo-inverse
    of ``generalized_weight``), for rows where J is ill-conditioned. Lists in, lists out."""
    K = len(J)
    J = np.array(J, float)
    Linv = [1.0 / float(x) for x in limits]
    grav = [-float(x) for x in gravity]
    st = np.asarray(static, float).tolist()
    Jl = J.tolist()
    keys = [J[k].tobytes() for k in range(K)]
    first = {}                                          # J's bytes -> its first row
    for k, key in enumerate(keys):
        first.setdefault(key, k)
    rows = sorted(first.values())
    # J = U diag(s) Vt (generalized weight) and A = L^-1 J^T (force set), once per distinct J
    A = np.array([[[Linv[i] * Jl[k][j][i] for j in range(3)] for i in range(3)] for k in rows])
    nJ = len(rows)
    if bound == 'ellipsoid':                # one LAPACK call for the SVDs of J and of A
        U_, s_, V_ = (x.tolist() for x in np.linalg.svd(np.concatenate([J[rows], A]),
                                                         full_matrices=False))
        UJ, sJ, VJ, UA, sA = U_[:nJ], s_[:nJ], V_[:nJ], U_[nJ:], s_[nJ:]
    else:
        UJ, sJ, VJ = (x.tolist() for x in np.linalg.svd(J[rows], full_matrices=False))
    Al = A.tolist()
    W, fr, pc = [], [], []
    for k in range(K):
        d = rows.index(first[keys[k]])
        h = [Linv[i] * st[k][i] for i in range(3)]
        # generalized weight (generalized_weight.py): W = -(J^T)^+ static
        U, sv, Vt = UJ[d], sJ[d], VJ[d]
        rhs = [-x for x in st[k]]
        inv = [1.0 / x if x > SINGULAR_TOL * sv[0] else 0.0 for x in sv]
        y = [(Vt[i][0] * rhs[0] + Vt[i][1] * rhs[1] + Vt[i][2] * rhs[2]) * inv[i]
             for i in range(3)]
        W.append([U[i][0] * y[0] + U[i][1] * y[1] + U[i][2] * y[2] for i in range(3)])
        r = _force_radius_row(bound, *((UA[d], sA[d]) if bound == 'ellipsoid' else (None, None)),
                              Al[d], h)
        if r is None:
            return None
        fr.append(r)
        hi = _payload_hi(Jl[k], h, Linv, grav, bound)
        pc.append(hi if hi >= 0.0 else 0.0)
        if not (math.isfinite(fr[-1]) and math.isfinite(pc[-1])):
            return None
    return W, fr, pc

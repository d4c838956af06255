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
motors cannot even hold the arm). These are the sets of Cheng's eq. 28 form, with W = A:
core.acceleration_radius.radius_ellipsoid_set and radius_box_set. Where A is not square (a
redundant arm, n > m) or not of full rank (a singular posture: the set is a cylinder along the
forces the structure carries), the ellipsoid case reduces to a square one: with
A = U diag(s) V^T, r = rank A, p = U_r^T h, ||A F + h||^2 = ||diag(s_r) V_r^T F + p||^2 +
||h - U_r p||^2, so the set is {y = V_r^T F : ||diag(s_r) y + p|| <= c},
c^2 = 1 - ||h - U_r p||^2, and the distance is that of (diag(s_r)/c, p/c) (|F| >= |y|,
equality on the nearest boundary point). The box radius min_i (1 - |h_i|) / ||a_i|| holds for
any A.

Payload capacity: the largest mass m >= 0 at the end point that the arm holds (kg). The end
point then pushes up on the mass with F = -m g_vec (the gravity vector g_vec), so
tau_m(m) = s + m b, b = -J^T g_vec, and the feasible masses are an interval (a quadratic in m for
the ellipsoid, one slab per motor for the box). The computation needs no J^-1, so it holds at
singular postures too.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from ..core.acceleration_radius import BOUNDS, radius_box_set, radius_ellipsoid_set
from .generalized_weight import task_jacobian

__all__ = ['RANK_TOL', 'force_set', 'force_radius', 'payload_interval', 'payload_capacity']

#: singular values of A below this fraction of the largest count as 0 (exactly singular postures)
RANK_TOL = 1e-12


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


def force_radius(J, static, limits, bound: str = 'ellipsoid', rows=None):
    """Force radius (N,), N: the force the end point can apply in every direction (ch. 4).

    J (N, 3, n), static (N, n) the holding torque (g(q) or the residual with a mechanism),
    limits (n,) N m, ``rows`` the task coordinates (planar arm in x-z: (0, 2)). 0 where the
    motors cannot hold the arm.
    """
    bound = _check_bound(bound)
    A, h = force_set(J, static, limits, rows)
    if bound == 'box':
        return radius_box_set(A, h)
    return radius_ellipsoid_set(A, h, RANK_TOL)


@njit(cache=True, error_model='numpy')
def _payload_rows(J, static, Linv, gravity, box):
    """payload_interval's [m_lo, m_hi] per row: h = L^-1 static, b = L^-1 J^T (-gravity); the
    ellipsoid's roots of ||h + m b||^2 = 1, the box's intersection of the slabs
    |h_i + m b_i| <= 1."""
    N, _, n = J.shape
    lo = np.empty(N)
    hi = np.empty(N)
    h = np.empty(n)
    b = np.empty(n)
    for k in range(N):
        for j in range(n):
            h[j] = Linv[j] * static[k, j]
            x = 0.0
            for i in range(3):
                x += J[k, i, j] * -gravity[i]
            b[j] = Linv[j] * x
        if not box:
            bb = 0.0
            hb = 0.0
            hh = 0.0
            for j in range(n):
                bb += b[j] * b[j]
                hb += h[j] * b[j]
                hh += h[j] * h[j]
            if not bb > 0.0:                     # the payload loads no motor
                lo[k], hi[k] = (-np.inf, np.inf) if hh <= 1.0 else (np.nan, np.nan)
                continue
            disc = hb * hb - bb * (hh - 1.0)
            root = np.sqrt(disc) if disc >= 0.0 else np.nan
            lo[k] = (-hb - root) / bb
            hi[k] = (-hb + root) / bb
            continue
        a, c = -np.inf, np.inf
        for j in range(n):
            if b[j] == 0.0:
                if not abs(h[j]) <= 1.0:
                    a, c = np.inf, -np.inf
                continue
            a1, a2 = (-1.0 - h[j]) / b[j], (1.0 - h[j]) / b[j]
            a, c = max(a, min(a1, a2)), min(c, max(a1, a2))
        lo[k], hi[k] = (a, c) if a <= c else (np.nan, np.nan)
    return lo, hi


def payload_interval(J, static, limits, gravity, bound: str = 'ellipsoid'):
    """[m_lo, m_hi] (kg, each (N,)) of end-point masses the arm can hold; NaN where none can.

    tau_m(m) = static + m b, b = -J^T gravity (J (N, 3, n), gravity (3,) m/s^2). m_lo < 0 means
    the arm could also push down on the end point; +-inf where b = 0 on a side.
    """
    bound = _check_bound(bound)
    J = np.ascontiguousarray(J, dtype=float)
    N, _, n = J.shape
    Linv = 1.0 / np.asarray(limits, float)
    if Linv.shape != (n,) or not np.all(Linv > 0):
        raise ValueError(f'need {n} positive torque limits, got {limits!r}')
    return _payload_rows(J, np.ascontiguousarray(_static(static, N, n)), Linv,
                         np.ascontiguousarray(gravity, dtype=float), bound == 'box')


def payload_capacity(J, static, limits, gravity, bound: str = 'ellipsoid'):
    """Payload capacity (N,), kg: the largest mass m >= 0 at the end point the arm can hold.

    0 where no mass m >= 0 can be held (the motors cannot hold the arm); inf where the payload
    loads no motor (b = 0). With a mechanism, ``static`` is the residual torque.
    """
    _, hi = payload_interval(J, static, limits, gravity, bound)
    return np.where(hi >= 0.0, hi, 0.0)

"""Acceleration radius (Cheng 2011 sec. 2.2, eqs. 12-30), exact, batched.

With the dynamics tau = M qdd + c + g (eq. 20) and the end-point kinematics xdd = J qdd + Jd qd
(eq. 19; the thesis prints ``J qd`` in eq. 22, a typo for ``Jd qd``), the normalised torque that
produces an end-point acceleration a is (eq. 28)

    tau_hat = L^-1 tau = W a + h,   W = L^-1 M J^-1,   h = L^-1 (c + g - M J^-1 Jd qd).

The reachable accelerations are {a : ||W a + h||_2 <= 1} for the ellipsoidal bound of eq. 26 (an
ellipsoid whose centre is shifted by gravity and velocity terms, eq. 30) and
{a : |W a + h|_i <= 1} for the box bound |tau_i| <= tau_i^limit of eq. 23. The acceleration
radius is the radius of the largest ball centred on the origin that fits in that set: the
acceleration the end point can reach in every direction.

* The thesis's shortcut r = 1 / sqrt(lambda_max(Q)), Q = W^T W, holds only when h = 0 (no gravity,
  standing still). Here the exact distance from the origin to the shifted ellipsoid's boundary
  is computed (a one-dimensional secular equation, solved by bisection for all postures at once).
* Box: the set is a parallelepiped whose faces are w_i . a = +-1 - h_i (w_i the rows of W), so
  the radius is min_i (1 - |h_i|) / ||w_i||, in closed form.
* When the actuators cannot even hold the arm there (||h|| >= 1, resp. max |h_i| >= 1), the
  origin is outside the set and the radius is 0. Singular postures (J not invertible) also give
  0 and are flagged.
"""
from __future__ import annotations

import numpy as np

__all__ = ['BOUNDS', 'torque_map', 'radius_ellipsoid', 'radius_box', 'acceleration_radius']

BOUNDS = ('ellipsoid', 'box')

#: J is called singular when |det J| / prod_i ||J e_i|| (Hadamard ratio) is below this.
SINGULAR_TOL = 1e-8


def torque_map(M, J, static, velocity_terms=None, jdqd=None, limits=None,
               singular_tol: float = SINGULAR_TOL):
    """W = L^-1 M J^-1 and h = L^-1 (c + static - M J^-1 Jd qd) for N postures (eq. 28).

    M (N, n, n), J (N, n, n) square (the end point has as many coordinates as the arm has
    joints), static (N, n) the torque that holds the arm standing still (g(q) unbalanced, the
    residual with a mechanism), velocity_terms (N, n) c(q, qd), jdqd (N, n), limits (n,).
    Returns (W, h, singular) with singular a bool (N,) mask; W and h are zero where singular.
    """
    M = np.asarray(M, float)
    J = np.asarray(J, float)
    N, n, _ = M.shape
    if J.shape != (N, n, n):
        raise ValueError(f'J must be square and match M: got {J.shape} for M {M.shape}')
    # Hadamard ratio |det J| / prod ||J_col|| in [0, 1]: 0 exactly at a singularity
    hadamard = np.abs(np.linalg.det(J)) / np.prod(np.linalg.norm(J, axis=1), axis=1)
    singular = ~(hadamard > singular_tol)
    Jreg = np.where(singular[:, None, None], np.eye(n), J)
    Jinv = np.linalg.inv(Jreg)
    MJinv = M @ Jinv
    tau0 = np.array(static, float, copy=True)
    if velocity_terms is not None:
        tau0 = tau0 + velocity_terms
    if jdqd is not None and np.any(jdqd):
        tau0 = tau0 - np.einsum('kij,kj->ki', MJinv, jdqd)
    Linv = 1.0 / np.asarray(limits, float)
    W = Linv[None, :, None] * MJinv
    h = Linv[None, :] * tau0
    W[singular] = 0.0
    h[singular] = 0.0
    return W, h, singular


def radius_box(W, h):
    """Exact radius for |tau_i| <= limit_i: min_i (1 - |h_i|) / ||w_i||, 0 if the arm can't hold."""
    W = np.asarray(W, float)
    h = np.asarray(h, float)
    rn = np.linalg.norm(W, axis=2)
    with np.errstate(divide='ignore', invalid='ignore'):
        r = np.min((1.0 - np.abs(h)) / rn, axis=1)
    return np.where(np.isfinite(r) & (r > 0.0), r, 0.0)


def radius_ellipsoid(W, h, iterations: int = 56):
    """Exact radius for ||L^-1 tau|| <= 1: distance from 0 to the boundary of ||W a + h|| = 1.

    In the singular-value frame of W = U diag(s) V^T, with p = U^T h, the nearest boundary point
    satisfies z_i = p_i / (1 - u rho_i), rho_i = s_i^2 / s_0^2, where u in [0, 1) is the root of
    sum z_i^2 = 1 (monotone in u: bisection). The component along the largest singular value is
    taken from the constraint itself, which also covers the degenerate case p_0 = 0 (u = 1).
    The distance is ||(z - p) / s||. With h = 0 this is 1/s_0 = 1/sqrt(lambda_max(W^T W)), the
    thesis's standing-posture formula.
    """
    W = np.asarray(W, float)
    h = np.asarray(h, float)
    U, s, _ = np.linalg.svd(W)
    p = np.einsum('kji,kj->ki', U, h)                  # U^T h
    inside = np.einsum('ki,ki->k', p, p) < 1.0
    ok = inside & (s[:, 0] > 0.0) & (s[:, -1] > 0.0)
    s_safe = np.where(ok[:, None], s, 1.0)
    rho = (s_safe / s_safe[:, :1]) ** 2
    lo = np.zeros(len(W))
    hi = np.ones(len(W))

    def nearest(u):           # z_i(u); a zero p_i stays 0 even where 1 - u rho_i underflows
        den = 1.0 - u[:, None] * rho
        return np.divide(p, den, out=np.zeros_like(p), where=(p != 0.0) & (den > 0.0))

    for _ in range(iterations):
        u = 0.5 * (lo + hi)
        z = nearest(u)
        f = np.einsum('ki,ki->k', z, z) - 1.0
        neg = f < 0.0
        lo = np.where(neg, u, lo)
        hi = np.where(neg, hi, u)
    z = nearest(lo)
    rest = np.einsum('ki,ki->k', z[:, 1:], z[:, 1:])
    sign0 = np.where(p[:, 0] < 0.0, -1.0, 1.0)
    z[:, 0] = sign0 * np.sqrt(np.clip(1.0 - rest, 0.0, None))
    r = np.linalg.norm((z - p) / s_safe, axis=1)
    return np.where(ok, r, 0.0)


def acceleration_radius(W, h, bound: str = 'ellipsoid'):
    """Radius for the named torque bound ('ellipsoid', eq. 26, or 'box', eq. 23)."""
    if bound in ('', 'ellipsoid'):
        return radius_ellipsoid(W, h)
    if bound == 'box':
        return radius_box(W, h)
    raise ValueError(f'unknown torque_bound {bound!r}: use one of {", ".join(BOUNDS)}')

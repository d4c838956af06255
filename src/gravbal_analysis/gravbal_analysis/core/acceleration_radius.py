"""Acceleration radius (Cheng 2011 sec. 2.2, eqs. 12-30), exact, batched, for any number of
joints.

With the dynamics tau = M qdd + c + g (eq. 20) and the end-point kinematics xdd = J qdd + Jd qd
(eq. 19; the thesis prints ``J qd`` in eq. 22, a typo for ``Jd qd``), the end point's linear
acceleration for the normalised torque u = L^-1 tau (L = diag of the torque limits) is

    a = A u + a0,   A = J M^-1 L (3 x n),   a0 = Jd qd - J M^-1 (c + g)

(``image_map``). The reachable accelerations are the image of the torque set: an ellipsoid
{A u + a0 : ||u|| <= 1} for the ellipsoidal bound of eq. 26, shifted by gravity and velocity
terms (eq. 30), and a zonotope {A u + a0 : |u_i| <= 1} for the box bound |tau_i| <= limit_i of
eq. 23. For n = 3 joints A is invertible and these are eq. 28's {a : ||W a + h|| <= 1},
W = A^-1 = L^-1 M J^-1, h = -W a0 (``torque_map``); for n > 3 (a redundant arm: UR5, Panda) the
null space of A adds nothing and the image is still an ellipsoid, resp. a zonotope, in R^3.
The acceleration radius is the radius of the largest ball centred on the origin that fits in
the set: the acceleration the end point can reach in every direction.

* Ellipsoid: with A = U diag(sigma) V^T, the set is {a0 + U diag(sigma) v : ||v|| <= 1}. The
  thesis's shortcut r = 1 / sqrt(lambda_max(W^T W)) = sigma_min holds only when a0 = 0 (no
  gravity, standing still). Here the exact distance from the origin to the shifted ellipsoid's
  boundary is computed: the nearest boundary point solves a one-dimensional secular equation
  (``_nearest_boundary``), solved by safeguarded Newton iteration, all postures at once.
* Box: a zonotope's facets are spanned by pairs of its generators A e_i, A e_j (in R^3), so its
  facet normals are d = (A e_i x A e_j) / |.|, and the radius is
  min over the pairs of sum_k |d . A e_k| - |d . a0|. For n = 3 (a parallelepiped) this is
  min_i (1 - |h_i|) / ||w_i||, w_i the rows of W.
* When the actuators cannot even hold the arm there (the origin is outside the set) the radius is
  0. Singular postures (J of rank < 3) also give 0 and are flagged.
"""
from __future__ import annotations

import math

import numpy as np

from .vec3 import hadamard_ratio_3

__all__ = ['BOUNDS', 'image_map', 'image_radius', 'radius_ellipsoid_image', 'radius_box_image',
           'image_radius_rows', 'torque_map', 'radius_ellipsoid',
           'radius_box', 'acceleration_radius', 'singular_postures']

BOUNDS = ('ellipsoid', 'box')

#: J is called singular when |det J| / prod_i ||J e_i|| (Hadamard ratio) is below this; for
#: n != 3, sqrt(det(J J^T)) / prod_r ||J_r|| (its rows' Gram determinant).
SINGULAR_TOL = 1e-8
#: the secular equation's iterations stop when |F(u)| is below this (F = 1 - 1/||z(u)||)
SECULAR_TOL = 1e-15
#: at most this many iterations (a bisection step when Newton's leaves the bracket)
SECULAR_ITERATIONS = 80
#: the hard case is taken when the part of p along the largest s is at most this (||p|| < 1):
#: then the root u lies within about HARD_CASE_TOL of the pole u = 1, closer than Newton's
#: iterates can resolve (1 - u rounds to 0 below 1.1e-16, and z_0 = p_0 / (1 - u) divides by 0),
#: and the distance differs from the hard case's by O(HARD_CASE_TOL). Symmetric postures give
#: such p_0 from rounding alone (the Delta's y = 0 plane: p_0 ~ 1e-16).
HARD_CASE_TOL = 1e-13
#: up to this many rows are solved one by one in Python floats (``_nearest_boundary_one``: no
#: array overhead), more at once in numpy; both are the same iteration (a single request's
#: rows: with and without the mechanism, one posture, get the same numbers either way)
SCALAR_ROWS = 4
#: Newton starts no closer to the pole than this (1 - u stays representable)
_POLE_GAP = 4.0 * np.finfo(float).eps


def singular_postures(J, singular_tol: float = SINGULAR_TOL) -> np.ndarray:
    """(N,) bool: J (N, 3, n) has rank < 3 (Hadamard ratio below ``singular_tol``)."""
    J = np.asarray(J, float)
    N, m, n = J.shape
    with np.errstate(divide='ignore', invalid='ignore'):    # a zero column or row: singular
        if m == n:    # |det J| / prod ||J e_i||, in [0, 1]: 0 exactly at a singularity
            ratio = np.abs(np.linalg.det(J)) / np.prod(np.linalg.norm(J, axis=1), axis=1)
        else:
            G = J @ np.transpose(J, (0, 2, 1))
            ratio = np.sqrt(np.clip(np.linalg.det(G), 0.0, None)) / np.prod(
                np.linalg.norm(J, axis=2), axis=1)
    return ~(ratio > singular_tol)


def image_map(M, J, static, velocity_terms=None, jdqd=None, limits=None,
              singular_tol: float = SINGULAR_TOL):
    """A = J M^-1 L and a0 = Jd qd - J M^-1 (c + static) for N postures (see the module doc).

    M (N, n, n), J (N, m, n) with m <= n task coordinates (3: the end point's linear
    acceleration; 2: a planar arm's), static (N, n) the torque that holds the arm standing still
    (g(q) unbalanced, the residual with a mechanism), velocity_terms (N, n) c(q, qd), jdqd
    (N, m), limits (n,). Returns (A (N, m, n), a0 (N, m), singular (N,) bool); A and a0 are zero
    where singular.
    """
    M = np.asarray(M, float)
    J = np.asarray(J, float)
    N, n, _ = M.shape
    if J.ndim != 3 or J.shape[0] != N or J.shape[2] != n or not 2 <= J.shape[1] <= n:
        raise ValueError(f'J must be (N, m, n), 2 <= m <= n, and match M: got {J.shape} for M '
                         f'{M.shape}')
    m = J.shape[1]
    singular = singular_postures(J, singular_tol)
    tau0 = np.array(static, float, copy=True)
    if velocity_terms is not None:
        tau0 = tau0 + velocity_terms
    X = np.linalg.solve(M, np.concatenate([np.transpose(J, (0, 2, 1)), tau0[:, :, None]], 2))
    A = np.transpose(X[:, :, :m], (0, 2, 1)) * np.asarray(limits, float)[None, None, :]
    a0 = -np.einsum('kij,kj->ki', J, X[:, :, m])
    if jdqd is not None:
        a0 = a0 + jdqd
    A[singular] = 0.0
    a0[singular] = 0.0
    return A, a0, singular


def _nearest_boundary(s, p):
    """min ||(z - p) / s|| over the unit sphere ||z|| = 1, for ||p|| < 1 (N rows; s (N, 3)
    positive, descending).

    Lagrange: z_i = p_i / (1 - u rho_i), rho_i = s_i^2 / s_0^2, with u in [0, 1) the root of
    sum z_i^2 = 1 (increasing in u). Newton's method on F(u) = 1 - 1/||z(u)||, which is
    increasing, convex and nearly linear near the pole u = 1 (the trust-region secular equation
    of Moré and Sorensen 1983). Started right of the root, at u = 1 - |p_top| where the pole
    terms alone give ||z|| = 1, Newton's iterates decrease monotonically to it; they are kept
    inside the bracket [lo, hi] of the root all the same (a bisection step otherwise), for all
    rows at once until |F| < SECULAR_TOL or the step is below the float spacing at u (typically
    3-5 steps). The component along the largest
    s is then taken from the constraint itself, which also covers the degenerate case p_0 = 0
    where the root is u = 1 (Moré and Sorensen's "hard case"), and its neighbourhood
    |p_0| <= HARD_CASE_TOL, where the root is closer to the pole than floats resolve.
    """
    N = len(s)
    if N <= SCALAR_ROWS:           # a single request's few rows: the same in plain floats
        return np.array([_nearest_boundary_one(a, b) for a, b in zip(s.tolist(), p.tolist())])
    rho = (s / s[:, :1]) ** 2
    lo, hi, u = np.zeros(N), np.ones(N), np.zeros(N)
    # hard case: nothing along the largest s and the other terms stay inside at the pole
    top = rho >= 1.0 - 1e-14
    rest = np.divide(p, 1.0 - rho, out=np.zeros_like(p), where=~top)
    ptop = np.sqrt(np.einsum('ki,ki->k', np.where(top, p, 0.0), np.where(top, p, 0.0)))
    hard = (ptop <= HARD_CASE_TOL) & (np.einsum('ki,ki->k', rest, rest) <= 1.0)
    u = np.where(hard, 1.0, np.minimum(1.0 - ptop, 1.0 - _POLE_GAP))   # right of the root
    active = ~hard
    with np.errstate(divide='ignore', invalid='ignore'):    # rows already done may divide by 0
        for _ in range(SECULAR_ITERATIONS):
            if not active.any():
                break
            den = 1.0 - u[:, None] * rho
            z = np.where(p != 0.0, p / den, 0.0)       # a zero p_i stays 0 at the pole too
            n2 = np.einsum('ki,ki->k', z, z)
            F = 1.0 - 1.0 / np.sqrt(n2)
            dF = np.einsum('ki,ki->k', z * z, rho / den) / (n2 * np.sqrt(n2))
            step = u - F / dF
            neg = ~(F >= 0.0)                   # F < 0, or n2 = 0 (p = 0): left of the root
            lo = np.where(active & neg, u, lo)
            hi = np.where(active & ~neg, u, hi)
            # converged: F at rounding level, or a Newton step below the float spacing at u
            done = (np.abs(F) < SECULAR_TOL) | (np.abs(step - u) <= 4e-16) | (hi - lo <= 4e-16)
            inside = (step > lo) & (step < hi)
            u = np.where(active & ~done, np.where(inside, step, 0.5 * (lo + hi)), u)
            active &= ~done
    den = 1.0 - u[:, None] * rho
    z = np.divide(p, den, out=np.zeros_like(p), where=(p != 0.0) & (den > 0.0))
    rest = np.einsum('ki,ki->k', z[:, 1:], z[:, 1:])
    sign0 = np.where(p[:, 0] < 0.0, -1.0, 1.0)
    z[:, 0] = sign0 * np.sqrt(np.clip(1.0 - rest, 0.0, None))
    return np.linalg.norm((z - p) / s, axis=1)


def _newton_step(u, F, dF, lo, hi):
    """One safeguarded Newton step of the one-row secular iteration: the bracket [lo, hi]
    shrinks to the side of u that F's sign gives, and the next u is the Newton step when it
    stays inside, else the bisection. Returns (u, lo, hi, done); done: converged, u kept."""
    step = u - F / dF if dF > 0.0 else math.nan
    if F < 0.0:
        lo = u
    else:
        hi = u
    if abs(F) < SECULAR_TOL or abs(step - u) <= 4e-16 or hi - lo <= 4e-16:
        return u, lo, hi, True
    return (step if lo < step < hi else 0.5 * (lo + hi)), lo, hi, False


def _nearest_boundary_one(s, p) -> float:
    """``_nearest_boundary`` for one row, in Python floats (no array overhead): the same
    Newton iteration from the same start, the same stopping rules."""
    if len(s) == 3:
        return _nearest_boundary_3(s, p)
    rho = [(x / s[0]) ** 2 for x in s]
    top = [r >= 1.0 - 1e-14 for r in rho]
    ptop = math.sqrt(sum(x * x for x, t in zip(p, top) if t))
    rest = sum((x / (1.0 - r)) ** 2 for x, r, t in zip(p, rho, top) if not t and x != 0.0)
    lo, hi = 0.0, 1.0

    def z_of(u):
        return [x / (1.0 - u * r) if x != 0.0 and 1.0 - u * r > 0.0 else 0.0
                for x, r in zip(p, rho)]
    if ptop <= HARD_CASE_TOL and rest <= 1.0:
        u = 1.0
    else:
        u = min(1.0 - ptop, 1.0 - _POLE_GAP)
        for _ in range(SECULAR_ITERATIONS):
            z = z_of(u)
            n2 = sum(x * x for x in z)
            if n2 == 0.0:
                lo = u
                u = 0.5 * (lo + hi)
                continue
            F = 1.0 - 1.0 / math.sqrt(n2)
            dF = sum(x * x * r / (1.0 - u * r) for x, r in zip(z, rho) if x != 0.0) / n2 ** 1.5
            u, lo, hi, done = _newton_step(u, F, dF, lo, hi)
            if done:
                break
    z = z_of(u)
    rest = sum(x * x for x in z[1:])
    z[0] = math.copysign(math.sqrt(max(1.0 - rest, 0.0)), -1.0 if p[0] < 0.0 else 1.0)
    return math.sqrt(sum(((a - b) / c) ** 2 for a, b, c in zip(z, p, s)))


def _nearest_boundary_3(s, p) -> float:
    """``_nearest_boundary_one`` written out for three coordinates (the PUMA's and the Delta's
    rows): the same operations in the same order (Python's ``sum`` adds from the left, as
    here; ``z_of`` and ``_newton_step`` inlined, 1 - u rho_i computed once per iterate), so
    the same floats, at a third of the interpreter's cost."""
    s0, s1, s2 = s
    p0, p1, p2 = p
    r0, r1, r2 = (s0 / s0) ** 2, (s1 / s0) ** 2, (s2 / s0) ** 2
    t0, t1, t2 = r0 >= 1.0 - 1e-14, r1 >= 1.0 - 1e-14, r2 >= 1.0 - 1e-14
    ptop = math.sqrt((p0 * p0 if t0 else 0.0) + (p1 * p1 if t1 else 0.0)
                     + (p2 * p2 if t2 else 0.0))
    rest = 0.0
    if not t0 and p0 != 0.0:
        rest += (p0 / (1.0 - r0)) ** 2
    if not t1 and p1 != 0.0:
        rest += (p1 / (1.0 - r1)) ** 2
    if not t2 and p2 != 0.0:
        rest += (p2 / (1.0 - r2)) ** 2
    lo, hi = 0.0, 1.0
    if ptop <= HARD_CASE_TOL and rest <= 1.0:
        u = 1.0
    else:
        u = min(1.0 - ptop, 1.0 - _POLE_GAP)
        nz0, nz1, nz2 = p0 != 0.0, p1 != 0.0, p2 != 0.0
        sqrt = math.sqrt
        for _ in range(SECULAR_ITERATIONS):
            d0, d1, d2 = 1.0 - u * r0, 1.0 - u * r1, 1.0 - u * r2
            z0 = p0 / d0 if nz0 and d0 > 0.0 else 0.0
            z1 = p1 / d1 if nz1 and d1 > 0.0 else 0.0
            z2 = p2 / d2 if nz2 and d2 > 0.0 else 0.0
            n2 = z0 * z0 + z1 * z1 + z2 * z2
            if n2 == 0.0:
                lo = u
                u = 0.5 * (lo + hi)
                continue
            F = 1.0 - 1.0 / sqrt(n2)
            dF = 0.0
            if z0 != 0.0:
                dF += z0 * z0 * r0 / d0
            if z1 != 0.0:
                dF += z1 * z1 * r1 / d1
            if z2 != 0.0:
                dF += z2 * z2 * r2 / d2
            dF = dF / n2 ** 1.5
            # _newton_step: the bracket shrinks to F's side of u; Newton inside it, else bisection
            step = u - F / dF if dF > 0.0 else math.nan
            if F < 0.0:
                lo = u
            else:
                hi = u
            if abs(F) < SECULAR_TOL or abs(step - u) <= 4e-16 or hi - lo <= 4e-16:
                break
            u = step if lo < step < hi else 0.5 * (lo + hi)
    d1, d2 = 1.0 - u * r1, 1.0 - u * r2
    z1 = p1 / d1 if p1 != 0.0 and d1 > 0.0 else 0.0
    z2 = p2 / d2 if p2 != 0.0 and d2 > 0.0 else 0.0
    z0 = math.copysign(math.sqrt(max(1.0 - (z1 * z1 + z2 * z2), 0.0)),
                       -1.0 if p0 < 0.0 else 1.0)
    a, b, c = (z0 - p0) / s0, (z1 - p1) / s1, (z2 - p2) / s2
    return math.sqrt(a ** 2 + b ** 2 + c ** 2)       # ** 2 as above: pow, not a * a


def radius_ellipsoid_image(A, a0):
    """Exact radius of {A u + a0 : ||u|| <= 1} (A (N, m, n), n >= m): the distance from the
    origin to its boundary, 0 if the origin is not inside or A has rank < m.

    With A = U diag(sigma) V^T and c = U^T a0 the set is {b : ||(b - c) / sigma|| <= 1}; in the
    unit-ball coordinates z = (b - c) / sigma the origin is p = -c / sigma and
    ||b|| = ||(z - p) / s||, s = 1 / sigma (``_nearest_boundary``).
    """
    A = np.asarray(A, float)
    a0 = np.asarray(a0, float)
    U, sigma, _ = np.linalg.svd(A, full_matrices=False)
    sigma = sigma[:, ::-1]                              # ascending: s = 1/sigma descending
    U = U[:, :, ::-1]
    c = np.einsum('kji,kj->ki', U, a0)                  # U^T a0
    ok = sigma[:, 0] > 0.0
    sig = np.where(ok[:, None], sigma, 1.0)
    p = -c / sig
    ok &= np.einsum('ki,ki->k', p, p) < 1.0
    r = np.zeros(len(A))
    if np.any(ok):
        r[ok] = _nearest_boundary(1.0 / sig[ok], p[ok])
    return r


def radius_box_image(A, a0, parallel_tol: float = 1e-12):
    """Exact radius of the zonotope {A u + a0 : |u_i| <= 1}: the smallest distance from the
    origin to a facet plane, min over the pairs i < j of generators of
    sum_k |d . A e_k| - |d . a0|, d = (A e_i x A e_j) / |.|; 0 if the origin is not inside.
    Pairs of parallel generators (|A e_i x A e_j| <= parallel_tol |A e_i| |A e_j|) span no
    facet. In the plane (A (N, 2, n)) the facets are the generators themselves, d their
    normals."""
    A = np.asarray(A, float)
    a0 = np.asarray(a0, float)
    n = A.shape[2]
    g = np.linalg.norm(A, axis=1)
    if A.shape[1] == 2:
        C = np.stack([-A[:, 1], A[:, 0]], axis=1)                   # (N, 2, n)
        norm, valid = g, g > 0.0
    elif A.shape[1] == 3:
        i, j = np.triu_indices(n, 1)
        C = np.cross(A[:, :, i], A[:, :, j], axis=1)               # (N, 3, pairs)
        norm = np.linalg.norm(C, axis=1)
        valid = norm > parallel_tol * g[:, i] * g[:, j]
    else:
        raise ValueError(f'box radius in {A.shape[1]} task coordinates: 2 or 3 only')
    D = C / np.where(valid, norm, 1.0)[:, None, :]
    support = np.abs(np.einsum('kcp,kcj->kpj', D, A)).sum(axis=2)
    offset = np.abs(np.einsum('kcp,kc->kp', D, a0))
    r = np.min(np.where(valid, support - offset, np.inf), axis=1)
    return np.where(np.isfinite(r) & (r > 0.0), r, 0.0)


def image_radius(A, a0, bound: str = 'ellipsoid'):
    """Radius for the named torque bound ('ellipsoid', eq. 26, or 'box', eq. 23) from
    ``image_map``'s A and a0."""
    if bound in ('', 'ellipsoid'):
        return radius_ellipsoid_image(A, a0)
    if bound == 'box':
        return radius_box_image(A, a0)
    raise ValueError(f'unknown torque_bound {bound!r}: use one of {", ".join(BOUNDS)}')


def _cholesky_solve_3(M, B):
    """X = M^-1 B for one symmetric positive definite 3 x 3 M (a mass matrix) and the columns
    B (a list of 3-lists), by M = L L^T in Python floats (Golub and Van Loan alg. 4.2.1, then
    the two triangular solves); None when M is not exactly symmetric or not positive definite
    (the caller then uses LAPACK). The forward error is that of LAPACK's LU solve, about
    cond(M) eps: both are backward stable (Higham 2002, thms. 9.4 and 10.3)."""
    (m00, m01, m02), (m10, m11, m12), (m20, m21, m22) = M
    if m01 != m10 or m02 != m20 or m12 != m21 or not m00 > 0.0:
        return None
    l00 = math.sqrt(m00)
    l10, l20 = m10 / l00, m20 / l00
    d1 = m11 - l10 * l10
    if not d1 > 0.0:
        return None
    l11 = math.sqrt(d1)
    l21 = (m21 - l20 * l10) / l11
    d2 = m22 - l20 * l20 - l21 * l21
    if not d2 > 0.0:
        return None
    l22 = math.sqrt(d2)
    out = []
    for b0, b1, b2 in B:
        y0 = b0 / l00
        y1 = (b1 - l10 * y0) / l11
        x2 = (b2 - l20 * y0 - l21 * y1) / l22 / l22
        x1 = (y1 - l21 * x2) / l11
        out.append(((y0 - l10 * x1 - l20 * x2) / l00, x1, x2))
    return out


def image_radius_rows(M, J, tau0, jdqd, limits, bound: str = 'ellipsoid',
                      singular_tol: float = SINGULAR_TOL, extra=()):
    """``image_map`` then ``image_radius`` for a few rows (at most SCALAR_ROWS) of a square
    3-joint robot (the PUMA's and the Delta's single requests), the same numbers as the batched
    pair to rounding, with the rows given as Python lists: M[k], J[k] (3 x 3 nested lists),
    tau0[k] = static + c(q, qd), jdqd[k] (3-lists), limits (3 floats). Returns (radius list,
    singular list, extra's SVDs): ``extra``, more 3 x 3 matrices (nested lists) whose SVDs the
    caller needs, are decomposed in the same LAPACK call when there is one (the ellipsoid
    bound): a list of (U, sigma) lists per matrix, else [].

    A single request pays for the batched functions' array set-up (masks, broadcasts, einsum
    parsing: about 25 numpy calls per row) more than for the mathematics. Here the image map
    (eqs. 27-30: A = J M^-1 L, a0 = Jd qd - J M^-1 tau0) is solved in Python floats
    (``_cholesky_solve_3``; LAPACK where M is not symmetric positive definite), the ellipsoid
    radius (eq. 26) takes one LAPACK ``svd`` for every row and the secular equation in floats
    (``_nearest_boundary_3``), the box radius (eq. 23) is floats only (``_box_radius_3``)."""
    if bound not in BOUNDS and bound != '':
        raise ValueError(f'unknown torque_bound {bound!r}: use one of {", ".join(BOUNDS)}')
    K = len(M)
    l0, l1, l2 = limits
    As, a0s, singular = [], [], []
    prev_J, prev_sing = None, False
    for k in range(K):
        Jk = J[k]
        if Jk != prev_J:                                    # rows with the same J share it
            prev_J = Jk
            prev_sing = not hadamard_ratio_3(Jk) > singular_tol   # NaN (a zero column)
        singular.append(prev_sing)
        if prev_sing:
            As.append(None)
            a0s.append(None)
            continue
        (j00, j01, j02), (j10, j11, j12), (j20, j21, j22) = Jk
        t = tau0[k]
        B = ((j00, j01, j02), (j10, j11, j12), (j20, j21, j22), t)    # [J^T | tau0], columns
        X = _cholesky_solve_3(M[k], B)
        if X is None:
            X = np.linalg.solve(np.array(M[k]), np.array(B).T).T.tolist()
        x0, x1, x2, xt = X                      # X[r] = M^-1 (J^T e_r), xt = M^-1 tau0
        As.append([[x0[0] * l0, x0[1] * l1, x0[2] * l2],
                   [x1[0] * l0, x1[1] * l1, x1[2] * l2],
                   [x2[0] * l0, x2[1] * l1, x2[2] * l2]])
        jd = jdqd[k]
        a0s.append([-(j00 * xt[0] + j01 * xt[1] + j02 * xt[2]) + jd[0],
                    -(j10 * xt[0] + j11 * xt[1] + j12 * xt[2]) + jd[1],
                    -(j20 * xt[0] + j21 * xt[1] + j22 * xt[2]) + jd[2]])
    r = [0.0] * K
    live = [k for k in range(K) if As[k] is not None]
    if bound == 'box':
        for k in live:
            r[k] = _box_radius_3(As[k], a0s[k])
        return r, singular, []
    if not live and not extra:
        return r, singular, []
    U, sigma, _ = np.linalg.svd(np.array([As[k] for k in live] + list(extra)),
                                full_matrices=False)
    U, sigma = U.tolist(), sigma.tolist()
    for k, Uk, sg in zip(live, U, sigma):
        s2, s1, s0 = sg                                     # ascending: s0 the smallest
        if not s0 > 0.0:
            continue
        (u00, u01, u02), (u10, u11, u12), (u20, u21, u22) = Uk
        e0, e1, e2 = a0s[k]
        # p = -U^T a0 / sigma, U's columns taken smallest sigma first
        p = [-(u02 * e0 + u12 * e1 + u22 * e2) / s0, -(u01 * e0 + u11 * e1 + u21 * e2) / s1,
             -(u00 * e0 + u10 * e1 + u20 * e2) / s2]
        if not p[0] * p[0] + p[1] * p[1] + p[2] * p[2] < 1.0:
            continue
        r[k] = _nearest_boundary_3([1.0 / s0, 1.0 / s1, 1.0 / s2], p)
    n = len(live)
    return r, singular, list(zip(U[n:], sigma[n:]))


def _box_radius_3(A, a0, parallel_tol: float = 1e-12) -> float:
    """``radius_box_image`` of one 3 x 3 image map, in Python floats."""
    cols = [[A[0][j], A[1][j], A[2][j]] for j in range(3)]
    g = [math.sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]) for c in cols]
    r = math.inf
    for i, j in ((0, 1), (0, 2), (1, 2)):
        x, y = cols[i], cols[j]
        C = (x[1] * y[2] - x[2] * y[1], x[2] * y[0] - x[0] * y[2], x[0] * y[1] - x[1] * y[0])
        norm = math.sqrt(C[0] * C[0] + C[1] * C[1] + C[2] * C[2])
        if not norm > parallel_tol * g[i] * g[j]:
            continue
        D = (C[0] / norm, C[1] / norm, C[2] / norm)
        support = sum(abs(D[0] * c[0] + D[1] * c[1] + D[2] * c[2]) for c in cols)
        r = min(r, support - abs(D[0] * a0[0] + D[1] * a0[1] + D[2] * a0[2]))
    return r if math.isfinite(r) and r > 0.0 else 0.0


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
    singular = singular_postures(J, singular_tol)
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


def radius_ellipsoid(W, h):
    """Exact radius for ||L^-1 tau|| <= 1 in eq. 28's form: distance from 0 to the boundary of
    ||W a + h|| = 1 (W (N, 3, 3)).

    In the singular-value frame of W = U diag(s) V^T, with p = U^T h, the nearest boundary point
    is ``_nearest_boundary(s, p)``. With h = 0 this is 1/s_0 = 1/sqrt(lambda_max(W^T W)), the
    thesis's standing-posture formula.
    """
    W = np.asarray(W, float)
    h = np.asarray(h, float)
    U, s, _ = np.linalg.svd(W)
    p = np.einsum('kji,kj->ki', U, h)                  # U^T h
    ok = (np.einsum('ki,ki->k', p, p) < 1.0) & (s[:, 0] > 0.0) & (s[:, -1] > 0.0)
    r = np.zeros(len(W))
    if np.any(ok):
        r[ok] = _nearest_boundary(s[ok], p[ok])
    return r


def acceleration_radius(W, h, bound: str = 'ellipsoid'):
    """Radius for the named torque bound ('ellipsoid', eq. 26, or 'box', eq. 23)."""
    if bound in ('', 'ellipsoid'):
        return radius_ellipsoid(W, h)
    if bound == 'box':
        return radius_box(W, h)
    raise ValueError(f'unknown torque_bound {bound!r}: use one of {", ".join(BOUNDS)}')

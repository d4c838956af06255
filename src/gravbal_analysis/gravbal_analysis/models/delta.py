"""The Delta robot of Baradat et al. 2008 (sec. 3): closed-form kinematics, statics, dynamics.

Pure numpy (no Pinocchio: the Delta is a closed chain with a closed-form model). Every function
takes arrays of postures: theta (N, 3) actuated angles, P (N, 3) platform positions.

Geometry (base frame, z up, REP 103). Leg i has its actuator at A_i = R u_i, u_i = (cos phi_i,
sin phi_i, 0), its arm A_i B_i of length l_A turning about the horizontal axis e_z x u_i, and its
parallelogram ("forearm") B_i C_i of length l_B ending at C_i = P + r u_i on the platform.

    B_i = A_i + l_A (cos theta_i u_i - sin theta_i e_z)      theta_i > 0: arm below horizontal

Only R - r enters the kinematics, statics and dynamics (the parallelograms keep the platform
parallel to the base, so C_i moves with P).

Sign of torques: ``tau`` is the torque the actuator applies, conjugate to theta_i, so the torque
that holds the robot still is tau = dV/dtheta (V the potential energy). The paper's M^st
(eqs. 5-7) is the torque of the gravity forces, sum J^T G, which is -tau; its eq. 9
"M + J^T (0, 0, F)" is then the same as tau - J^T (0, 0, F) here, F > 0 pushing up.

Dynamics (eqs. 13-14) with lumped masses (Codourey's simplification of Miller & Clavel's
Lagrange model, the paper's ref. [43]):

* arm i: uniform rod about the actuator axis (inertia I_arm), its centre P_1i at l_A/2;
* elbow B_i: the joint mass m_3 plus half the parallelogram, m_3 + m_2/2;
* platform P: the platform with its device, m, plus the other halves, m + 3 m_2/2.

The split of the parallelogram's mass m_2 between its ends is exact for the potential energy
(its centre is the midpoint, eq. 5's M_2), so statics are exact. For the kinetic energy a slender
uniform rod with end velocities v_B, v_C has m_2/6 (v_B^2 + v_B.v_C + v_C^2) while the lumped
pair has m_2/4 (v_B^2 + v_C^2): lumping adds m_2/12 |v_B - v_C|^2, i.e. it gives the rod a
rotary inertia m_2 l_B^2/4 about its centre instead of m_2 l_B^2/12 (three times too much).
``lumping='rod'`` removes that excess (exact for slender rods): M_rod = M - m_2/6 sum D_i^T D_i,
D_i = J_Bi - J, and the inverse dynamics use the exact rod inertia forces.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..core.errors import RequestError
from ..core.terms import DynamicTerms

__all__ = ['DeltaPostureError', 'UnreachableError', 'SingularPostureError', 'DeltaModel',
           'LUMPINGS', 'SINGULAR_TOL']

#: a posture is singular when a normalised determinant (see ``singularity_measures``) is below
SINGULAR_TOL = 1e-6
LUMPINGS = ('half', 'rod')
_EZ = np.array([0.0, 0.0, 1.0])
#: ``_kinematics`` levels: what it computes beyond P and the singularity measures
_FK, _JAC, _STATIC, _MOVING = 0, 1, 2, 3
#: ``_kinematics`` row status: assembled; parallel-singular (collinear sphere centres); unassembled
_OK, _DEGENERATE, _UNASSEMBLED = 0, 1, 2


class DeltaPostureError(RequestError):
    """A Delta posture the model cannot evaluate (a ValueError; the message says why)."""


class UnreachableError(DeltaPostureError):
    """No assembly of the legs reaches this platform position / these actuated angles."""


class SingularPostureError(DeltaPostureError):
    """A singular posture: J (serial singularity) or the forearm matrix (parallel) is singular."""


def _rows(x, what):
    if not (type(x) is np.ndarray and x.ndim == 2 and x.dtype == np.float64
            and x.flags.c_contiguous):        # the kernels' one compiled layout
        x = np.ascontiguousarray(np.atleast_2d(np.asarray(x, dtype=float)))
    if x.ndim != 2 or x.shape[1] != 3:
        raise DeltaPostureError(f'{what}: expected rows of 3 values, got shape {x.shape}')
    if not np.isfinite(x).all():
        raise DeltaPostureError(f'{what} must be finite numbers')
    return x


def _fmt(v):
    return '(' + ', '.join(f'{e:.4g}' for e in v) + ')'


# -- the kernels: each equation once, a posture per loop iteration (numba) -------------------------

@njit(cache=True)
def _legs_row(q, A, u, la, X, B, dB):
    """The elbows of one posture (module docstring): X_i = cos q_i u_i - sin q_i e_z,
    B_i = A_i + l_A X_i, dB_i/dq_i = l_A (-sin q_i u_i - cos q_i e_z); d2B_i/dq_i^2 = -l_A X_i."""
    for i in range(3):
        c, s = math.cos(q[i]), math.sin(q[i])
        for k in range(3):
            ez = 1.0 if k == 2 else 0.0
            X[i, k] = c * u[i, k] - s * ez
            B[i, k] = A[i, k] + la * X[i, k]
            dB[i, k] = la * (-s * u[i, k] - c * ez)


@njit(cache=True)
def _platform_row(B, ru, lb, P):
    """Forward kinematics of one posture from its elbows B (3 legs, 3): writes P, returns _OK,
    _DEGENERATE or _UNASSEMBLED.

    C_i = P + r u_i lies on the sphere of radius l_B about B_i, so P lies on the three spheres
    of radius l_B about S_i = B_i - r u_i. Their differences, 2 (S_j - S_0).P = |S_j|^2 -
    |S_0|^2 (j = 1, 2), are a line P = P0 + t n, n = (S_1 - S_0) x (S_2 - S_0), P0 its point
    nearest the origin (least norm, the 2 x 2 Gram system by Cramer's rule); |P - S_0| = l_B
    is then a quadratic in t, and the platform is the root below the centres (the Delta's
    working assembly). |n| <= SINGULAR_TOL l_B^2: the centres are (nearly) collinear, P is
    not determined (a parallel singularity)."""
    s0x, s0y, s0z = B[0, 0] - ru[0, 0], B[0, 1] - ru[0, 1], B[0, 2] - ru[0, 2]
    d1x, d1y, d1z = B[1, 0] - ru[1, 0] - s0x, B[1, 1] - ru[1, 1] - s0y, B[1, 2] - ru[1, 2] - s0z
    d2x, d2y, d2z = B[2, 0] - ru[2, 0] - s0x, B[2, 1] - ru[2, 1] - s0y, B[2, 2] - ru[2, 2] - s0z
    nx, ny, nz = d1y * d2z - d1z * d2y, d1z * d2x - d1x * d2z, d1x * d2y - d1y * d2x
    nn = nx * nx + ny * ny + nz * nz
    if not math.sqrt(nn) > SINGULAR_TOL * lb * lb:
        return _DEGENERATE
    # D's rows 2 d_j, rhs_j = |S_j|^2 - |S_0|^2 = d_j.(d_j + 2 S_0)
    ax, ay, az, bx, by, bz = 2 * d1x, 2 * d1y, 2 * d1z, 2 * d2x, 2 * d2y, 2 * d2z
    r0 = d1x * (d1x + 2 * s0x) + d1y * (d1y + 2 * s0y) + d1z * (d1z + 2 * s0z)
    r1 = d2x * (d2x + 2 * s0x) + d2y * (d2y + 2 * s0y) + d2z * (d2z + 2 * s0z)
    g00, g01, g11 = ax * ax + ay * ay + az * az, ax * bx + ay * by + az * bz, \
        bx * bx + by * by + bz * bz
    det = g00 * g11 - g01 * g01                  # 16 nn > 0 in exact arithmetic
    if not det > 0.0:
        return _DEGENERATE
    y0, y1 = (g11 * r0 - g01 * r1) / det, (g00 * r1 - g01 * r0) / det
    p0x, p0y, p0z = y0 * ax + y1 * bx, y0 * ay + y1 * by, y0 * az + y1 * bz
    wx, wy, wz = p0x - s0x, p0y - s0y, p0z - s0z
    b = 2 * (nx * wx + ny * wy + nz * wz)
    disc = b * b - 4 * nn * (wx * wx + wy * wy + wz * wz - lb * lb)
    if not disc >= 0.0:
        return _UNASSEMBLED
    root = math.sqrt(disc)
    t1, t2 = (-b - root) / (2 * nn), (-b + root) / (2 * nn)
    t = t1 if p0z + t1 * nz <= p0z + t2 * nz else t2
    P[0], P[1], P[2] = p0x + t * nx, p0y + t * ny, p0z + t * nz
    return _OK


#: ``_kinematics``' output columns (one array: numba boxes each returned array at a cost)
_P, _STATUS, _SERIAL, _PARALLEL, _J, _M, _G, _JDQD, _NLE, _BAD, _COLS = (
    slice(0, 3), 3, slice(4, 7), 7, slice(8, 17), slice(17, 26), slice(26, 29), slice(29, 32),
    slice(32, 35), 35, 36)


@njit(cache=True)
def _kinematics(theta, thetad, P_in, level, c):
    """Every posture's P (forward kinematics, or ``P_in`` when it has the rows), status, the
    singularity measures and, by ``level``, J (eq. 8), the lumped model's M and tau_st, and
    with velocities Jd thd and nle (eqs. 5-8, 13-14):

    * e_i = C_i - B_i = P + r u_i - B_i, b_i = e_i.dB_i; serial_i = |b_i| / (l_A l_B), zero
      when arm and parallelogram are aligned; parallel = |det E| / l_B^3, E the rows e_i,
      zero when the parallelograms are coplanar (det E = e_0.(e_1 x e_2));
    * from e_i.(Pd - dB_i thd_i) = 0: E Pd = diag(b) thd, J = E^-1 diag(b), E^-1 = adj(E) /
      det E, its column i (e_(i+1) x e_(i+2)) / det E;
    * M = I_leg 1 + m_P J^T J (the lumped masses, module docstring);
    * tau_st (eqs. 5-7): the arm, elbow and a part (1 - f) of each parallelogram move with
      theta_i alone, the platform and the rest with P: tau_st_i = kB dB_i.G + kP (J^T G)_i,
      G the weight of a unit mass, kB = -(m_1 c/l_A + m_2 (1 - f) + m_3), kP = -(3 f m_2 + m);
    * differentiating e_i.e_i = l_B^2 twice: E Pdd = diag(b) thdd + w, w_i = e_i.d2B_i thd_i^2
      - |Pd - dB_i thd_i|^2, so Jd thd = E^-1 w, and nle = tau_st + m_P J^T Jd thd.

    ``c``: the model's constants (``DeltaModel._c``: A, u, r u, l_A, l_B, G, kB, kP, m_P,
    I_leg). Returns (N, _COLS) (the column slices above); rows that are not assembled (status
    not _OK) are NaN, and _BAD is 1 where a row is unassembled or a measure < SINGULAR_TOL."""
    n = theta.shape[0]
    given = P_in.shape[0] == n
    A, u, ru = c[0:9].reshape(3, 3), c[9:18].reshape(3, 3), c[18:27].reshape(3, 3)
    la, lb, G = c[27], c[28], c[29:32]
    kB, kP, mP, I_leg = c[32], c[33], c[34], c[35]
    out = np.full((n, 36), np.nan)
    X, B, dB = np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3))
    e, Ei, p = np.empty((3, 3)), np.empty((3, 3)), np.empty(3)
    b, w, pd = np.empty(3), np.empty(3), np.empty(3)
    J, M = np.empty((3, 3)), np.empty((3, 3))
    for k in range(n):
        o = out[k]
        o[3] = _OK
        o[35] = 1.0
        _legs_row(theta[k], A, u, la, X, B, dB)
        if given:
            p[:] = P_in[k]
        else:
            st = _platform_row(B, ru, lb, p)
            if st != _OK:
                o[3] = st
                continue
        o[0:3] = p
        bad = False
        for i in range(3):
            for q in range(3):
                e[i, q] = p[q] + ru[i, q] - B[i, q]
            b[i] = e[i, 0] * dB[i, 0] + e[i, 1] * dB[i, 1] + e[i, 2] * dB[i, 2]
            o[4 + i] = abs(b[i]) / (la * lb)
            bad = bad or not o[4 + i] >= SINGULAR_TOL
        for i in range(3):                          # column i of adj(E): e_(i+1) x e_(i+2)
            j, h = (i + 1) % 3, (i + 2) % 3
            Ei[0, i] = e[j, 1] * e[h, 2] - e[j, 2] * e[h, 1]
            Ei[1, i] = e[j, 2] * e[h, 0] - e[j, 0] * e[h, 2]
            Ei[2, i] = e[j, 0] * e[h, 1] - e[j, 1] * e[h, 0]
        det = e[0, 0] * Ei[0, 0] + e[0, 1] * Ei[1, 0] + e[0, 2] * Ei[2, 0]
        o[7] = abs(det) / (lb * lb * lb)
        o[35] = 1.0 if bad or not o[7] >= SINGULAR_TOL else 0.0
        if level < _JAC:
            continue
        for r in range(3):
            for i in range(3):
                Ei[r, i] /= det
                J[r, i] = Ei[r, i] * b[i]
                o[8 + 3 * r + i] = J[r, i]
        if level < _STATIC:
            continue
        for i in range(3):
            for j in range(3):
                M[i, j] = mP * (J[0, i] * J[0, j] + J[1, i] * J[1, j] + J[2, i] * J[2, j])
            M[i, i] += I_leg
            o[17 + 3 * i:20 + 3 * i] = M[i]
            o[26 + i] = (kB * (dB[i, 0] * G[0] + dB[i, 1] * G[1] + dB[i, 2] * G[2])
                         + kP * (J[0, i] * G[0] + J[1, i] * G[1] + J[2, i] * G[2]))
        if level < _MOVING:
            continue
        v = thetad[k]
        for r in range(3):
            pd[r] = J[r, 0] * v[0] + J[r, 1] * v[1] + J[r, 2] * v[2]
        for i in range(3):
            ed2 = 0.0
            for q in range(3):
                d = pd[q] - dB[i, q] * v[i]
                ed2 += d * d
            w[i] = -la * (e[i, 0] * X[i, 0] + e[i, 1] * X[i, 1] + e[i, 2] * X[i, 2]) \
                * v[i] * v[i] - ed2
        for r in range(3):
            o[29 + r] = Ei[r, 0] * w[0] + Ei[r, 1] * w[1] + Ei[r, 2] * w[2]
        for i in range(3):
            o[32 + i] = o[26 + i] + mP * (J[0, i] * o[29] + J[1, i] * o[30] + J[2, i] * o[31])
    return out


def _col(out, c):
    """Column(s) ``c`` of ``_kinematics``' output as a new C-contiguous array: (N,) or (N, 3),
    (N, 3, 3) for J and M."""
    x = np.ascontiguousarray(out[:, c])
    return x.reshape(-1, 3, 3) if x.ndim == 2 and x.shape[1] == 9 else x


@njit(cache=True)
def _elbows(theta, A, u, la):
    """B, dB/dtheta, d2B/dtheta^2 (N, 3 legs, 3) of every posture (``_legs_row``)."""
    n = theta.shape[0]
    B, dB, d2B = np.empty((n, 3, 3)), np.empty((n, 3, 3)), np.empty((n, 3, 3))
    X = np.empty((3, 3))
    for k in range(n):
        _legs_row(theta[k], A, u, la, X, B[k], dB[k])
        for i in range(3):
            for c in range(3):
                d2B[k, i, c] = -la * X[i, c]
    return B, dB, d2B


class DeltaModel:
    """Kinematics, statics (eqs. 5-8) and lumped-mass dynamics (eqs. 13-14) of a Delta.

    ``desc`` is a :class:`description.DeltaDescription`. Every posture-dependent quantity comes
    from the kernel ``_kinematics`` (one implementation for one posture and for 10^6).
    """

    def __init__(self, desc):
        self.desc = desc
        g = desc.geometry
        self.R, self.r = g.base_radius, g.platform_radius
        self.la, self.lb = g.arm_length, g.forearm_length
        phi = np.radians(np.asarray(g.actuator_angles_deg, float))
        self.u = np.stack([np.cos(phi), np.sin(phi), np.zeros(3)], axis=1)     # (3 legs, 3)
        self.v = np.cross(_EZ, self.u)                                       # arm axes
        self.A = self.R * self.u
        self._ru = self.r * self.u                                           # C_i - P
        m = desc.masses
        self.g = float(np.linalg.norm(desc.gravity))
        self.up = -np.asarray(desc.gravity, float) / self.g
        self.m_arm, self.c_arm = m.arm, m.arm_centre * self.la
        self.m_fore, self.m_elbow, self.m_plat = m.forearm, m.elbow, m.platform
        self.fore_centre = m.forearm_centre
        self.I_arm = m.arm_inertia
        # lumped masses (module docstring)
        self.m_B = self.m_elbow + (1.0 - self.fore_centre) * self.m_fore
        self.m_P = self.m_plat + 3 * self.fore_centre * self.m_fore
        self.I_leg = self.I_arm + self.m_B * self.la ** 2
        self._G = -self.g * self.up                                          # unit-mass weight
        f = self.fore_centre
        self._kB = -(self.m_arm * (self.c_arm / self.la) + self.m_fore * (1.0 - f) + self.m_elbow)
        self._kP = -(3 * f * self.m_fore + self.m_plat)
        self._none = np.empty((0, 3))
        self._c = np.concatenate([self.A.ravel(), self.u.ravel(), self._ru.ravel(),
                                  [self.la, self.lb], self._G,
                                  [self._kB, self._kP, self.m_P, self.I_leg]])
        self.limits = np.asarray(desc.torque_limits, float)
        self.nq = 3
        self.joint_names = tuple(desc.joint_names)
        # compile (or load from numba's cache) the kernels now, not in the first request
        # (unchecked: any posture of any geometry will do)
        self._kin(np.full((1, 3), 0.7), np.zeros((1, 3)), level=_MOVING, check=False)
        self.elbows(np.zeros((1, 3)))

    def _kin(self, theta, thetad=None, P=None, level=_FK, check=True):
        """``_kinematics`` (N, _COLS) of checked rows theta (and thetad, P); ``check``: raise
        for unassembled or singular postures (``_raise_status``, ``_raise_singular``)."""
        out = _kinematics(theta, self._none if thetad is None else thetad,
                          self._none if P is None else P, level, self._c)
        if check and out[:, _BAD].any():
            status = out[:, _STATUS]
            if status.any():
                self._raise_status(theta, status)
            self._raise_singular(theta, out[:, _P], out[:, _SERIAL], out[:, _PARALLEL],
                                 SINGULAR_TOL)
        return out

    # -- kinematics ---------------------------------------------------------------------------
    def elbows(self, theta):
        """B_i for every posture, (N, 3 legs, 3), and dB_i/dtheta_i, d2B_i/dtheta_i^2."""
        th = np.ascontiguousarray(np.atleast_2d(np.asarray(theta, float)))
        return _elbows(th, self.A, self.u, self.la)

    def inverse_kinematics(self, P, check: bool = True):
        """Actuated angles (N, 3) of platform positions P (N, 3), elbows out (closed form).

        Leg i in its own plane: with p = P + (r - R) u_i, rho = p.u_i, t = p.v_i, z = p_z the
        constraint |C_i - B_i| = l_B reads rho cos(theta) - z sin(theta) = K,
        K = (|p|^2 + l_A^2 - l_B^2) / (2 l_A), so theta = psi - acos(K / s), s = hypot(rho, z),
        psi = atan2(-z, rho) (the other root, psi + acos, folds the elbow in under the arm).
        ``check``: raise UnreachableError / SingularPostureError; otherwise NaN rows where
        unreachable.
        """
        P = _rows(P, 'platform position')
        p = P[:, None, :] + (self.r - self.R) * self.u[None]
        rho = np.einsum('nij,ij->ni', p, self.u)
        z = p[..., 2]
        K = (np.einsum('nij,nij->ni', p, p) + self.la ** 2 - self.lb ** 2) / (2 * self.la)
        s = np.hypot(rho, z)
        with np.errstate(divide='ignore', invalid='ignore'):
            ratio = K / s
        bad = ~(np.abs(ratio) <= 1.0)
        theta = np.arctan2(-z, rho) - np.arccos(np.clip(ratio, -1.0, 1.0))
        theta = np.where(bad, np.nan, theta)
        if check:
            rows = np.flatnonzero(bad.any(axis=1))
            if rows.size:
                k = rows[0]
                raise UnreachableError(
                    f'platform position {_fmt(P[k])} m is outside the Delta\'s workspace '
                    f'(leg {int(np.flatnonzero(bad[k])[0]) + 1} cannot reach it)')
            self.check_singular(theta, P)
        return theta

    def forward_kinematics(self, theta, check: bool = True):
        """Platform position (N, 3) of actuated angles theta (N, 3) (closed form,
        ``_platform_row``). ``check``: raise SingularPostureError / UnreachableError for a
        singular or unassembled posture; otherwise such rows are NaN (unassembled) or returned
        (singular)."""
        return _col(self._kin(_rows(theta, 'actuated angles'), check=check), _P)

    def _raise_status(self, theta, status):
        rows = np.flatnonzero(status == _DEGENERATE)
        if rows.size:
            raise SingularPostureError(
                f'singular posture at actuated angles {_fmt(theta[rows[0]])} rad: parallel '
                f'singularity (the spheres of the three parallelograms have collinear '
                f'centres, the platform position is not determined)')
        rows = np.flatnonzero(status)
        raise UnreachableError(
            f'actuated angles {_fmt(theta[rows[0]])} rad: the parallelograms cannot be '
            f'assembled (no platform position)')

    def forearms(self, theta, P):
        """e_i = C_i - B_i, (N, 3 legs, 3), with B and its derivatives."""
        B, dB, d2B = self.elbows(theta)
        C = np.asarray(P, float)[:, None, :] + self._ru[None]
        return C - B, B, dB, d2B

    def singularity_measures(self, theta, P):
        """(serial (N, 3), parallel (N,)) normalised determinants, both in [0, 1]
        (``_kinematics``): serial_i = |e_i . dB_i/dtheta_i| / (l_A l_B), zero when arm and
        parallelogram are aligned (J loses rank: boundary of the workspace); parallel =
        |det E| / l_B^3, E the rows e_i: zero when the parallelograms are coplanar (J
        unbounded)."""
        theta, P = _rows(theta, 'actuated angles'), _rows(P, 'platform position')
        out = self._kin(theta, P=P, check=False)
        return _col(out, _SERIAL), _col(out, _PARALLEL)

    def check_singular(self, theta, P, tol: float = SINGULAR_TOL):
        serial, parallel = self.singularity_measures(theta, P)
        self._raise_singular(theta, P, serial, parallel, tol)

    def _raise_singular(self, theta, P, serial, parallel, tol):
        bad = (serial.min(axis=1) < tol) | (parallel < tol)
        rows = np.flatnonzero(bad)
        if rows.size:
            k = rows[0]
            kind = ('parallel singularity (the parallelograms are coplanar)'
                    if parallel[k] < tol else
                    f'serial singularity (arm and parallelogram of leg '
                    f'{int(np.argmin(serial[k])) + 1} are aligned)')
            raise SingularPostureError(
                f'singular posture at actuated angles {_fmt(np.asarray(theta)[k])} rad, '
                f'platform {_fmt(np.asarray(P)[k])} m: {kind}')

    def regular_postures(self, P):
        """theta (N, 3) of platform positions P (N, 3) and the mask (N,) of those reachable
        and regular (no serial or parallel singularity: every measure of
        ``singularity_measures`` >= SINGULAR_TOL); theta is NaN where unreachable."""
        P = _rows(P, 'platform position')
        theta = self.inverse_kinematics(P, check=False)
        ok = np.all(np.isfinite(theta), axis=1)
        if ok.any():
            idx = np.flatnonzero(ok)
            out = self._kin(theta[idx], P=P[idx], check=False)
            ok[idx[out[:, _BAD] != 0.0]] = False
        return theta, ok

    def _at(self, theta, thetad=None, P=None, level=_JAC):
        """``_kinematics`` at given postures: P None, from the forward kinematics (checked);
        else at those platform positions (unchecked, the caller's)."""
        theta = _rows(theta, 'actuated angles')
        if thetad is not None:
            thetad = _rows(thetad, 'actuated velocities')
        if P is None:
            return self._kin(theta, thetad, level=level)
        return self._kin(theta, thetad, _rows(P, 'platform position'), level, check=False)

    def jacobian(self, theta, P=None):
        """J = dP/dtheta (N, 3, 3) (eq. 8, last): from e_i.(Pdot - dB_i theta_i dot) = 0,
        E Pdot = diag(e_i.dB_i) theta dot, J = E^-1 diag(e_i.dB_i) (``_kinematics``)."""
        return _col(self._at(theta, P=P), _J)

    def jdqd(self, theta, thetad, P=None, J=None):
        """Jd theta dot: the platform acceleration at zero theta ddot, (N, 3) (``_kinematics``).

        Differentiating e_i.e_i = l_B^2 twice: E Pdd = diag(e_i.dB_i) thdd + w,
        w_i = e_i.d2B_i thd_i^2 - |Pd - dB_i thd_i|^2. (``J``: unused, J is recomputed.)
        """
        return _col(self._at(theta, thetad, P, _MOVING), _JDQD)

    # -- statics ------------------------------------------------------------------------------
    def potential_energy(self, theta):
        """V (J) relative to the base plane: arms, parallelograms, elbows, platform."""
        theta = np.atleast_2d(np.asarray(theta, float))
        P = self.forward_kinematics(theta)
        B, _, _ = self.elbows(theta)
        up = self.up
        hA = self.A @ up
        hB = B @ up
        hP = P @ up
        f = self.fore_centre
        h1 = hA + (self.c_arm / self.la) * (hB - hA)
        h2 = (1 - f) * hB + f * hP[:, None]
        return self.g * (self.m_arm * h1.sum(1) + self.m_fore * h2.sum(1)
                         + self.m_elbow * hB.sum(1) + self.m_plat * hP)

    def static_torque(self, theta, P=None):
        """Holding torque (N, 3), N m: eq. 5, M^st (sign: see module), the lumped form of
        ``_kinematics`` (its per-body terms, eqs. 5-8, are written out in the tests'
        ``delta_reference``)."""
        return _col(self._at(theta, P=P, level=_STATIC), _G)

    # -- dynamics -----------------------------------------------------------------------------
    def mass_matrix(self, theta, P=None, lumping: str = 'half', J=None):
        """Joint-space inertia (N, 3, 3) of the lumped model: diag(I_arm + m_B l_A^2) + m_P J^T J;
        ``lumping='rod'`` subtracts the excess m_2/6 sum D_i^T D_i (module docstring).
        (``J``: unused, J is recomputed.)"""
        out = self._at(theta, P=P, level=_STATIC)
        M = _col(out, _M)
        if lumping == 'rod':
            self._check_rod()
            D = self._rod_D(theta, _col(out, _P), _col(out, _J))
            M = M - self.m_fore / 6.0 * np.einsum('nkji,nkjl->nil', D, D)
        elif lumping != 'half':
            raise ValueError(f'unknown lumping {lumping!r}: use one of {", ".join(LUMPINGS)}')
        return M

    def _check_rod(self):
        if self.fore_centre != 0.5:
            raise ValueError("lumping='rod' models a uniform parallelogram: its centre must be "
                             f'mid-forearm (forearm_centre 0.5), not {self.fore_centre}')

    def _rod_D(self, theta, P, J):
        """D_i = J_Bi - J (N, 3 legs, 3, 3): v_B_i - v_C_i = D_i theta dot."""
        _, _, dB, _ = self.forearms(theta, P)
        D = -np.repeat(J[:, None], 3, axis=1)
        for i in range(3):
            D[:, i, :, i] += dB[:, i]
        return D

    def inverse_dynamics(self, theta, thetad, thetadd, lumping: str = 'half', P=None):
        """Actuator torques (N, 3) along a motion (eq. 13 with the lumped masses):

        tau = M thdd + nle = I_leg thdd + tau_st + J^T m_P Pdd, Pdd = J thdd + Jd thd (the
        virtual work of the lumped masses). ``lumping='rod'`` adds the exact slender-rod
        correction -m_2/6 sum D_i^T (a_B_i - a_P).
        """
        thetadd = _rows(thetadd, 'actuated accelerations')
        out = self._at(theta, thetad, P, _MOVING)
        P, J, M, jdqd, nle = (_col(out, c) for c in (_P, _J, _M, _JDQD, _NLE))
        tau = (M @ thetadd[..., None])[..., 0] + nle
        if lumping == 'rod':
            self._check_rod()
            theta, thetad = _rows(theta, 'actuated angles'), _rows(thetad, 'actuated velocities')
            Pdd = (J @ thetadd[..., None])[..., 0] + jdqd
            _, _, dB, d2B = self.forearms(theta, P)
            aB = dB * thetadd[..., None] + d2B * (thetad ** 2)[..., None]
            D = self._rod_D(theta, P, J)
            tau = tau - self.m_fore / 6.0 * np.einsum('nkji,nkj->ni', D, aB - Pdd[:, None, :])
        elif lumping != 'half':
            raise ValueError(f'unknown lumping {lumping!r}: use one of {", ".join(LUMPINGS)}')
        return tau

    def velocity_torque(self, theta, thetad, P=None, J=None, jdqd=None):
        """c(theta, thetad) of the lumped model: m_P J^T Jd thd, (N, 3)."""
        out = self._at(theta, thetad, P, _MOVING)
        return _col(out, _NLE) - _col(out, _G)

    # -- the batched terms every robot model gives (core.terms) -----------------------------------
    def terms(self, theta, thetad=None) -> DynamicTerms:
        """M, c + tau_st, tau_st, J and Jd thd for every posture of the lumped model (eqs. 5-8,
        13-14, ``_kinematics``); the end point is the platform centre P. Raises for unreachable
        or singular postures (UnreachableError, SingularPostureError)."""
        theta = _rows(theta, 'actuated angles')
        if thetad is not None:
            thetad = _rows(thetad, 'actuated velocities')
            if thetad.shape != theta.shape:
                raise DeltaPostureError(f'velocity shape {thetad.shape} does not match positions '
                                        f'{theta.shape}')
        out = self._kin(theta, thetad, level=_STATIC if thetad is None else _MOVING)
        J, M, g = _col(out, _J), _col(out, _M), _col(out, _G)
        if thetad is None:
            nle, jdqd = g.copy(), np.zeros((len(theta), 3))
        else:
            nle, jdqd = _col(out, _NLE), _col(out, _JDQD)
        return DynamicTerms(M=M, nle=nle, g=g, J=J, jdqd=jdqd)

    def gravity(self, theta) -> np.ndarray:
        """Holding torque tau_st (eq. 5) for every posture, (N, 3), N m: ``terms``' g."""
        return self.terms(theta).g

    def end_position(self, theta) -> np.ndarray:
        """Platform centre P (N, 3), m, base frame."""
        return self.forward_kinematics(theta)

    def forward_dynamics(self, theta, thetad, tau) -> np.ndarray:
        """theta ddot with M thdd + c + tau_st = tau for every row (the lumped model), (N, 3)."""
        t = self.terms(theta, thetad)
        rhs = np.atleast_2d(np.asarray(tau, float)) - t.nle
        return np.linalg.solve(t.M, rhs[..., None])[..., 0]

    def joint_motion(self, P, Pd, Pdd):
        """theta, theta dot, theta ddot (each (N, 3)) of a platform motion (closed form IK,
        thd = J^-1 Pd, thdd = J^-1 (Pdd - Jd thd))."""
        P = _rows(P, 'platform position')
        theta = self.inverse_kinematics(P)
        J = self.jacobian(theta, P)
        thd = np.linalg.solve(J, np.asarray(Pd, float)[..., None])[..., 0]
        thdd = np.linalg.solve(J, (np.asarray(Pdd, float) - self.jdqd(theta, thd, P, J))[..., None])
        return theta, thd, thdd[..., 0]

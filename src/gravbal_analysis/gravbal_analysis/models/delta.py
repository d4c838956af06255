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

from ..core.errors import RequestError
from ..core.terms import DynamicTerms
from ..core.vec3 import cross, det3

__all__ = ['DeltaPostureError', 'UnreachableError', 'SingularPostureError', 'DeltaModel',
           'LUMPINGS', 'SINGULAR_TOL']

#: a posture is singular when a normalised determinant (see ``singularity_measures``) is below
SINGULAR_TOL = 1e-6
LUMPINGS = ('half', 'rod')
#: ``terms`` of at most this many postures runs in Python floats (``DeltaModel._terms_rows``)
ROWS_MAX = 8
_EZ = np.array([0.0, 0.0, 1.0])


class DeltaPostureError(RequestError):
    """A Delta posture the model cannot evaluate (a ValueError; the message says why)."""


class UnreachableError(DeltaPostureError):
    """No assembly of the legs reaches this platform position / these actuated angles."""


class SingularPostureError(DeltaPostureError):
    """A singular posture: J (serial singularity) or the forearm matrix (parallel) is singular."""


def _rows(x, what):
    if type(x) is np.ndarray and x.shape == (1, 3) and x.dtype == np.float64:
        # one posture (a single request): the same checks in Python floats
        a, b, c = x[0].tolist()
        if not (math.isfinite(a) and math.isfinite(b) and math.isfinite(c)):
            raise DeltaPostureError(f'{what} must be finite numbers')
        return x
    if not (type(x) is np.ndarray and x.ndim == 2 and x.dtype == np.float64):
        x = np.atleast_2d(np.asarray(x, dtype=float))
    if x.ndim != 2 or x.shape[1] != 3:
        raise DeltaPostureError(f'{what}: expected rows of 3 values, got shape {x.shape}')
    if not np.isfinite(x).all():
        raise DeltaPostureError(f'{what} must be finite numbers')
    return x


def _fmt(v):
    return '(' + ', '.join(f'{e:.4g}' for e in v) + ')'


class DeltaModel:
    """Kinematics, statics (eqs. 5-8) and lumped-mass dynamics (eqs. 13-14) of a Delta.

    ``desc`` is a :class:`description.DeltaDescription`.
    """

    def __init__(self, desc):
        self.desc = desc
        g = desc.geometry
        self.R, self.r = g.base_radius, g.platform_radius
        self.la, self.lb = g.arm_length, g.forearm_length
        phi = np.radians(np.asarray(g.actuator_angles_deg, float))
        self.u = np.stack([np.cos(phi), np.sin(phi), np.zeros(3)], axis=1)     # (3 legs, 3)
        self.v = cross(_EZ, self.u)                                          # arm axes
        self.A = self.R * self.u
        self._ru = self.r * self.u[None]                                     # C_i - P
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
        self._I_leg_eye = self.I_leg * np.eye(3)[None]
        self._G = -self.g * self.up                                          # unit-mass weight
        # the same constants as Python floats, for ``_terms_rows``
        self._consts = (tuple(map(tuple, self.A.tolist())), tuple(map(tuple, self.u.tolist())),
                        tuple(map(tuple, self._ru[0].tolist())), tuple(self._G.tolist()))
        self.limits = np.asarray(desc.torque_limits, float)
        self.nq = 3
        self.joint_names = tuple(desc.joint_names)
        # the last single posture's forward kinematics and terms: (key bytes, value); the model
        # is not changed after construction, so its posture is the whole key
        self._last_fk = None
        self._last_terms = None

    # -- kinematics ---------------------------------------------------------------------------
    def elbows(self, theta):
        """B_i for every posture, (N, 3 legs, 3), and dB_i/dtheta_i, d2B_i/dtheta_i^2."""
        th = np.asarray(theta, float)
        c, s = np.cos(th)[..., None], np.sin(th)[..., None]
        u = self.u[None]
        B = self.A[None] + self.la * (c * u - s * _EZ)
        dB = self.la * (-s * u - c * _EZ)
        d2B = -self.la * (c * u - s * _EZ)
        return B, dB, d2B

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
        """Platform position (N, 3) of actuated angles theta (N, 3) (closed form).

        C_i lies on the sphere of radius l_B about B_i, so P lies on the three spheres of radius
        l_B about S_i = B_i - r u_i. Their differences give a line P = P0 + t n,
        n = (S_2 - S_1) x (S_3 - S_1); |P - S_1| = l_B then is a quadratic in t. The platform is
        taken below the spheres' centres (the lower root): the Delta's working assembly.
        """
        th = _rows(theta, 'actuated angles')
        if check and len(th) == 1:         # one posture: the last one's answer, if the same
            key, last = th.tobytes(), self._last_fk
            if last is not None and last[0] == key:
                return last[1].copy()
            legs = []
            P = self._forward_kinematics(th, check, legs)
            self._last_fk = (key, P.copy(), legs or None)
            return P
        return self._forward_kinematics(th, check)

    def _legs_one(self, th):
        """The forearms (e, B) of ``forearms`` for the last single posture of
        ``forward_kinematics`` (1, 3), as new lists (legs, 3) of Python floats, when that posture
        is ``th`` and ``_forward_one`` computed it (else None): the floats of
        ``DeltaStiffness._forearms_one`` at that posture and its P, which are the same
        operations in the same order (B_i = A_i + l_A (c u_i - s e_z), e_i = (P + r u_i) - B_i)."""
        last = self._last_fk
        if last is None or last[2] is None or last[0] != th.tobytes():
            return None
        e, B = last[2]
        return [r[:] for r in e], [r[:] for r in B]

    def _forward_kinematics(self, th, check, legs=None):
        if check and len(th) == 1:
            P = self._forward_one(th, legs)
            if P is not None:
                return P
        B, _, _ = self.elbows(th)
        P = self._platform(th, B, check)
        if check:
            self.check_singular(th, P)
        return P

    def _platform(self, th, B, check):
        """P of ``forward_kinematics`` from the elbows B (N, 3 legs, 3); ``check``: raise for a
        degenerate or unassembled posture (the singularity check is the caller's)."""
        S = B - self._ru
        S0, S1, S2 = S[:, 0], S[:, 1], S[:, 2]
        n = cross(S1 - S0, S2 - S0)
        nn = np.einsum('ij,ij->i', n, n)
        sq = np.einsum('nij,nij->ni', S, S)
        # P0: the line's point nearest the origin, solving 2 (S_j - S_1).P = |S_j|^2 - |S_1|^2
        # in least norm, P0 = D^T (D D^T)^-1 rhs; the 2 x 2 Gram system by Cramer's rule
        D = 2 * (S[:, 1:] - S[:, :1])                      # (N, 2, 3)
        rhs = sq[:, 1:] - sq[:, :1]
        G = D @ np.transpose(D, (0, 2, 1))                 # (N, 2, 2)
        g00, g01, g11 = G[:, 0, 0], G[:, 0, 1], G[:, 1, 1]
        if not (nn > 0).all():                             # identity added where n = 0
            one = np.where(nn > 0, 0.0, 1.0)
            g00, g11 = g00 + one, g11 + one
        det = g00 * g11 - g01 * G[:, 1, 0]
        r0, r1 = rhs[:, 0], rhs[:, 1]
        y = np.stack(((g11 * r0 - g01 * r1) / det, (g00 * r1 - G[:, 1, 0] * r0) / det), axis=1)
        P0 = np.einsum('nji,nj->ni', D, y)
        w = P0 - S0
        a = np.where(nn > 0, nn, 1.0)
        b = 2 * np.einsum('ij,ij->i', n, w)
        c = np.einsum('ij,ij->i', w, w) - self.lb ** 2
        disc = b * b - 4 * a * c
        # |n| ~ 0: the centres S_i are (nearly) collinear or coincide, P is not determined
        degenerate = ~(np.sqrt(nn) > SINGULAR_TOL * self.lb ** 2)
        bad = ~(disc >= 0.0) | degenerate
        root = np.sqrt(np.where(bad, 0.0, disc))
        t1, t2 = (-b - root) / (2 * a), (-b + root) / (2 * a)
        z1, z2 = P0[:, 2] + t1 * n[:, 2], P0[:, 2] + t2 * n[:, 2]
        t = np.where(z1 <= z2, t1, t2)
        P = P0 + t[:, None] * n
        if not bad.any():
            return P
        if check:
            rows = np.flatnonzero(degenerate)
            if rows.size:
                raise SingularPostureError(
                    f'singular posture at actuated angles {_fmt(th[rows[0]])} rad: parallel '
                    f'singularity (the spheres of the three parallelograms have collinear '
                    f'centres, the platform position is not determined)')
            rows = np.flatnonzero(bad)
            raise UnreachableError(
                f'actuated angles {_fmt(th[rows[0]])} rad: the parallelograms cannot be '
                f'assembled (no platform position)')
        return np.where(bad[:, None], np.nan, P)

    def _forward_one(self, th, legs=None):
        """``_forward_kinematics(th, check=True)`` of one posture (1, 3) in Python floats: P
        (1, 3), or None where the numpy path decides (a degenerate, unassembled or singular
        posture: it raises with its message, or, at a measure within rounding of SINGULAR_TOL,
        accepts).

        The same formulas as ``_platform`` (the three spheres of radius l_B about
        S_i = B_i - r u_i) in the same operations: numpy's three-term einsum dot products add
        (x_0 y_0 + x_2 y_2) + x_1 y_1, and the 2 x 2 Gram matrix D D^T stays one numpy product
        (its BLAS kernel fuses multiply-adds); so P is numpy's to the bit on this numpy build,
        and otherwise to rounding. The singularity measures of ``singularity_measures``
        (|e_i.dB_i| / (l_A l_B), |det E| / l_B^3) are checked in Python floats. ``legs``: a
        list that receives the forearms e and elbows B (lists, legs x 3) of an accepted
        posture."""
        A, U, RU, _ = self._consts
        la, lb = self.la, self.lb
        cs, sn = np.cos(th[0]).tolist(), np.sin(th[0]).tolist()
        B, S, dB = [], [], []
        for (ax, ay, az), (ux, uy, uz), (rx, ry, rz), c, s in zip(A, U, RU, cs, sn):
            b = (ax + la * (c * ux - s * 0.0), ay + la * (c * uy - s * 0.0),
                 az + la * (c * uz - s * 1.0))
            B.append(b)
            S.append((b[0] - rx, b[1] - ry, b[2] - rz))
            dB.append((la * (-s * ux - c * 0.0), la * (-s * uy - c * 0.0),
                       la * (-s * uz - c * 1.0)))
        (s0x, s0y, s0z), S1, S2 = S
        d1x, d1y, d1z = S1[0] - s0x, S1[1] - s0y, S1[2] - s0z
        d2x, d2y, d2z = S2[0] - s0x, S2[1] - s0y, S2[2] - s0z
        nx, ny, nz = d1y * d2z - d1z * d2y, d1z * d2x - d1x * d2z, d1x * d2y - d1y * d2x
        nn = (nx * nx + nz * nz) + ny * ny
        if not (nn > 0 and math.sqrt(nn) > SINGULAR_TOL * lb ** 2):
            return None
        sq = [(x * x + z * z) + y * y for x, y, z in S]
        D = [[2 * d1x, 2 * d1y, 2 * d1z], [2 * d2x, 2 * d2y, 2 * d2z]]
        Da = np.array(D)
        (g00, g01), (g10, g11) = (Da @ Da.T).tolist()
        det = g00 * g11 - g01 * g10
        r0, r1 = sq[1] - sq[0], sq[2] - sq[0]
        y0, y1 = (g11 * r0 - g01 * r1) / det, (g00 * r1 - g10 * r0) / det
        p0 = [D[0][i] * y0 + D[1][i] * y1 for i in range(3)]
        wx, wy, wz = p0[0] - s0x, p0[1] - s0y, p0[2] - s0z
        b = 2 * ((nx * wx + nz * wz) + ny * wy)
        disc = b * b - 4 * nn * (((wx * wx + wz * wz) + wy * wy) - lb ** 2)
        if not disc >= 0.0:
            return None
        root = math.sqrt(disc)
        t1, t2 = (-b - root) / (2 * nn), (-b + root) / (2 * nn)
        t = t1 if p0[2] + t1 * nz <= p0[2] + t2 * nz else t2
        P = [p0[0] + t * nx, p0[1] + t * ny, p0[2] + t * nz]
        # singularity_measures: e_i = P + r u_i - B_i
        e = [[P[k] + ru[k] - bi[k] for k in range(3)] for ru, bi in zip(RU, B)]
        tol, s_min = SINGULAR_TOL, la * lb
        for ei, di in zip(e, dB):
            if not abs((ei[0] * di[0] + ei[2] * di[2]) + ei[1] * di[1]) / s_min >= tol:
                return None
        if not abs(det3(e)) / lb ** 3 >= tol:
            return None
        if legs is not None:
            legs += (e, [list(b) for b in B])
        return np.array([P])

    def forearms(self, theta, P):
        """e_i = C_i - B_i, (N, 3 legs, 3), with B and its derivatives."""
        B, dB, d2B = self.elbows(theta)
        C = np.asarray(P, float)[:, None, :] + self.r * self.u[None]
        return C - B, B, dB, d2B

    def singularity_measures(self, theta, P):
        """(serial (N, 3), parallel (N,)) normalised determinants, both in [0, 1].

        serial_i = |e_i . dB_i/dtheta_i| / (l_A l_B): zero when arm and parallelogram are aligned
        (J loses rank: boundary of the workspace); parallel = |det E| / l_B^3, E the rows e_i:
        zero when the parallelograms are coplanar (J unbounded).
        """
        e, _, dB, _ = self.forearms(theta, P)
        serial = np.abs(np.einsum('nij,nij->ni', e, dB)) / (self.la * self.lb)
        parallel = np.abs(np.linalg.det(e)) / self.lb ** 3
        return serial, parallel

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

    def jacobian(self, theta, P=None):
        """J = dP/dtheta (N, 3, 3) (eq. 8, last): from e_i.(Pdot - dB_i theta_i dot) = 0,
        E Pdot = diag(e_i.dB_i) theta dot, J = E^-1 diag(e_i.dB_i)."""
        theta = np.atleast_2d(np.asarray(theta, float))
        P = self.forward_kinematics(theta) if P is None else np.atleast_2d(P)
        e, _, dB, _ = self.forearms(theta, P)
        b = np.einsum('nij,nij->ni', e, dB)
        return np.linalg.solve(e, b[:, :, None] * np.eye(3)[None])

    def jdqd(self, theta, thetad, P=None, J=None):
        """Jd theta dot: the platform acceleration at zero theta ddot, (N, 3).

        Differentiating e_i.e_i = l_B^2 twice: E Pdd = diag(e_i.dB_i) thdd + w,
        w_i = e_i.d2B_i thd_i^2 - |Pd - dB_i thd_i|^2.
        """
        theta = np.atleast_2d(np.asarray(theta, float))
        thetad = np.atleast_2d(np.asarray(thetad, float))
        P = self.forward_kinematics(theta) if P is None else np.atleast_2d(P)
        J = self.jacobian(theta, P) if J is None else J
        e, _, dB, d2B = self.forearms(theta, P)
        Pd = np.einsum('nij,nj->ni', J, thetad)
        ed = Pd[:, None, :] - dB * thetad[..., None]
        w = np.einsum('nij,nij->ni', e, d2B) * thetad ** 2 - np.einsum('nij,nij->ni', ed, ed)
        return np.linalg.solve(e, w[..., None])[..., 0]

    def constraint_matrices(self, theta, P=None):
        """Miller & Clavel's constraint Jacobian (ref. [43], eqs. 13-14) and B.

        Constraints Gamma_i = |C_i - B_i|^2 - l_B^2 = 0 in the coordinates (x, y, z, theta_1..3):
        A (N, 3, 6) = dGamma/d(P, theta), B = (first three columns of A)^-1. Then
        J = -B diag(A_{i,i+3}), i.e. the torque of the vertical force in eq. 14 is
        B_{3i} A_{i,i+3} F = -J_{3i} F (the paper prints B_{i3}).
        """
        theta = np.atleast_2d(np.asarray(theta, float))
        P = self.forward_kinematics(theta) if P is None else np.atleast_2d(P)
        e, _, dB, _ = self.forearms(theta, P)
        A = np.zeros((len(theta), 3, 6))
        A[:, :, :3] = 2 * e
        idx = np.arange(3)
        A[:, idx, idx + 3] = -2 * np.einsum('nij,nij->ni', e, dB)
        return A, np.linalg.inv(A[:, :, :3])

    def centre_jacobians(self, theta, P=None):
        """Jacobians of eq. 8, each (N, 3 legs, 3, 3) (J is (N, 3, 3)):
        J1 of the arm centres P_1i, J2 of the parallelogram centres P_2i, J3 of the elbows B_i.
        Column n of J_ji is d(OP_ji)/dtheta_n; P_1i and B_i depend on theta_i only."""
        theta = np.atleast_2d(np.asarray(theta, float))
        P = self.forward_kinematics(theta) if P is None else np.atleast_2d(P)
        J = self.jacobian(theta, P)
        _, _, dB, _ = self.forearms(theta, P)
        J3 = np.zeros((len(theta), 3, 3, 3))
        for i in range(3):
            J3[:, i, :, i] = dB[:, i]
        J1 = (self.c_arm / self.la) * J3
        f = self.fore_centre
        J2 = (1.0 - f) * J3 + f * J[:, None]
        return {'J1': J1, 'J2': J2, 'J3': J3, 'J': J}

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

    def static_torque_terms(self, theta, P=None):
        """The four terms of eq. 5 as holding torques (N, 4, 3): arms, parallelograms, elbow
        joints, platform (eqs. 6-7 with the sign of this module: tau = -sum J^T G)."""
        jac = self.centre_jacobians(theta, P)
        G = -self.g * self.up                                     # unit-mass weight
        masses = (self.m_arm, self.m_fore, self.m_elbow)
        terms = [-m * np.einsum('nkji,j->ni', jac[key], G)        # sum over legs k of J^T G
                 for m, key in zip(masses, ('J1', 'J2', 'J3'))]
        terms.append(-self.m_plat * np.einsum('nji,j->ni', jac['J'], G))
        return np.stack(terms, axis=1)

    def static_torque(self, theta, P=None):
        """Holding torque (N, 3), N m: eq. 5, M^st = sum of the four terms (sign: see module)."""
        return self.static_torque_terms(theta, P).sum(axis=1)

    # -- dynamics -----------------------------------------------------------------------------
    def mass_matrix(self, theta, P=None, lumping: str = 'half', J=None):
        """Joint-space inertia (N, 3, 3) of the lumped model: diag(I_arm + m_B l_A^2) + m_P J^T J;
        ``lumping='rod'`` subtracts the excess m_2/6 sum D_i^T D_i (module docstring)."""
        theta = np.atleast_2d(np.asarray(theta, float))
        P = self.forward_kinematics(theta) if P is None else np.atleast_2d(P)
        J = self.jacobian(theta, P) if J is None else J
        M = self.I_leg * np.eye(3)[None] + self.m_P * np.transpose(J, (0, 2, 1)) @ J
        if lumping == 'rod':
            self._check_rod()
            D = self._rod_D(theta, P, J)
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

        tau = I_leg thdd + g_arm + J^T m_P (Pdd - g_vec)   (virtual work of the lumped masses),
        where g_arm is the elbow/arm part of the static torque, Pdd = J thdd + Jd thd.
        ``lumping='rod'`` adds the exact slender-rod correction -m_2/6 sum D_i^T (a_B_i - a_P).
        """
        theta = np.atleast_2d(np.asarray(theta, float))
        thetad = np.atleast_2d(np.asarray(thetad, float))
        thetadd = np.atleast_2d(np.asarray(thetadd, float))
        P = self.forward_kinematics(theta) if P is None else np.atleast_2d(P)
        J = self.jacobian(theta, P)
        Pdd = np.einsum('nij,nj->ni', J, thetadd) + self.jdqd(theta, thetad, P, J)
        tau = self.I_leg * thetadd + self.static_torque(theta, P)
        tau = tau + self.m_P * np.einsum('nji,nj->ni', J, Pdd)
        if lumping == 'rod':
            self._check_rod()
            _, _, dB, d2B = self.forearms(theta, P)
            aB = dB * thetadd[..., None] + d2B * (thetad ** 2)[..., None]
            D = self._rod_D(theta, P, J)
            tau = tau - self.m_fore / 6.0 * np.einsum('nkji,nkj->ni', D, aB - Pdd[:, None, :])
        elif lumping != 'half':
            raise ValueError(f'unknown lumping {lumping!r}: use one of {", ".join(LUMPINGS)}')
        return tau

    def velocity_torque(self, theta, thetad, P=None, J=None, jdqd=None):
        """c(theta, thetad) of the lumped model: m_P J^T Jd thd, (N, 3)."""
        theta = np.atleast_2d(np.asarray(theta, float))
        P = self.forward_kinematics(theta) if P is None else np.atleast_2d(P)
        J = self.jacobian(theta, P) if J is None else J
        jdqd = self.jdqd(theta, thetad, P, J) if jdqd is None else jdqd
        return self.m_P * np.einsum('nji,nj->ni', J, jdqd)

    # -- the batched terms every robot model gives (core.terms) -----------------------------------
    def terms(self, theta, thetad=None) -> DynamicTerms:
        """M, c + tau_st, tau_st, J and Jd thd for every posture of the lumped model (eqs. 5-8,
        13-14); the end point is the platform centre P. Raises for unreachable or singular
        postures (UnreachableError, SingularPostureError).

        One posture (a single request, a live state) is remembered: asked again for the same
        posture and velocity (the robot without and with its pantograph share this model) the
        model returns copies of the same terms."""
        t = self._terms_kept(theta, thetad)
        if t[1] is None:
            return t[0]
        t = t[0]
        return DynamicTerms(M=t.M.copy(), nle=t.nle.copy(), g=t.g.copy(), J=t.J.copy(),
                            jdqd=t.jdqd.copy())

    def _terms_kept(self, theta, thetad=None):
        """``terms``' work: (terms, None) for a batch (new arrays, the caller's), or (the
        remembered terms of one posture, True): those arrays are the model's, to read, not to
        change or hand out (``terms`` copies them)."""
        theta = _rows(theta, 'actuated angles')
        if thetad is not None:
            thetad = _rows(thetad, 'actuated velocities')
            if thetad.shape != theta.shape:
                raise DeltaPostureError(f'velocity shape {thetad.shape} does not match positions '
                                        f'{theta.shape}')
        if len(theta) != 1:
            return self._terms(theta, thetad), None
        key = (theta.tobytes(), None if thetad is None else thetad.tobytes())
        last = self._last_terms
        if last is None or last[0] != key:
            last = (key, self._terms(theta, thetad))
            self._last_terms = last
        return last[1], True

    def _terms(self, theta, thetad) -> DynamicTerms:
        """The terms of validated postures: in Python floats up to ROWS_MAX postures (a live
        batch), else in numpy; a bad posture raises from ``_terms_batch`` either way."""
        if len(theta) <= ROWS_MAX:
            t = self._terms_rows(theta, thetad)
            if t is not None:
                return t
        return self._terms_batch(theta, thetad)

    def _terms_batch(self, theta, thetad) -> DynamicTerms:
        """``terms`` in one pass: the elbows, forward kinematics, forearms, E^-1 and J once per
        call (the public methods each recompute them), the same formulas:

        * P: ``forward_kinematics`` from the elbows B (``_platform``);
        * singular: serial |e_i.dB_i| / (l_A l_B), parallel |det E| / l_B^3 < SINGULAR_TOL
          (``singularity_measures``; det E = e_1.(e_2 x e_3));
        * E^-1 = adj(E) / det E, its column i (e_(i+1) x e_(i+2)) / det E (the cofactors of the
          rows e_i); J = E^-1 diag(e_i.dB_i) (``jacobian``);
        * tau_st (eqs. 5-7, ``static_torque_terms`` summed): the arm, parallelogram and elbow
          terms are multiples of dB_i.G (P_1i, B_i and a part (1 - f) of P_2i move with
          theta_i only), the platform and the rest of P_2i multiples of J^T G: tau_st_i =
          -(m_1 c/l_A + m_2 (1 - f) + m_3) dB_i.G - (3 f m_2 + m) (J^T G)_i, G the unit weight;
        * M = I_leg 1 + m_P J^T J (``mass_matrix``), Jd thd = E^-1 w (``jdqd``), c = m_P J^T Jd
          thd (``velocity_torque``)."""
        c, s = np.cos(theta)[..., None], np.sin(theta)[..., None]
        X = c * self.u[None] - s * _EZ
        B = self.A[None] + self.la * X                                   # ``elbows``
        dB = self.la * (-s * self.u[None] - c * _EZ)
        P = self._platform(theta, B, True)
        e = P[:, None, :] + self._ru - B                                 # ``forearms``
        b = np.einsum('nij,nij->ni', e, dB)
        # cof[:, i] = e_(i+1) x e_(i+2): the columns of adj(E)
        cof = cross(e[:, (1, 2, 0)], e[:, (2, 0, 1)])
        det = np.einsum('nj,nj->n', e[:, 0], cof[:, 0])
        serial = np.abs(b) / (self.la * self.lb)
        parallel = np.abs(det) / self.lb ** 3
        if not ((serial >= SINGULAR_TOL).all() and (parallel >= SINGULAR_TOL).all()):
            self._raise_singular(theta, P, serial, parallel, SINGULAR_TOL)
        Einv = np.transpose(cof, (0, 2, 1)) / det[:, None, None]
        J = Einv * b[:, None, :]
        JT = np.transpose(J, (0, 2, 1))
        M = self._I_leg_eye + self.m_P * (JT @ J)
        f = self.fore_centre
        kB = -(self.m_arm * (self.c_arm / self.la) + self.m_fore * (1.0 - f) + self.m_elbow)
        kP = -(3 * f * self.m_fore + self.m_plat)
        G = self._G
        g = kB * (dB @ G) + kP * (JT @ G)
        if thetad is None:
            return DynamicTerms(M=M, nle=g.copy(), g=g, J=J, jdqd=np.zeros((len(theta), 3)))
        Pd = (J @ thetad[..., None])[..., 0]
        ed = Pd[:, None, :] - dB * thetad[..., None]
        w = ((-self.la) * np.einsum('nij,nij->ni', e, X) * thetad ** 2
             - np.einsum('nij,nij->ni', ed, ed))                          # d2B = -l_A X
        jdqd = (Einv @ w[..., None])[..., 0]
        nle = g + self.m_P * (JT @ jdqd[..., None])[..., 0]
        return DynamicTerms(M=M, nle=nle, g=g, J=J, jdqd=jdqd)

    def _terms_rows(self, theta, thetad):
        """``_terms_batch`` in Python floats, a posture at a time, the same formulas written out
        per component: for a few postures (the live balancer's batches of 1-3) numpy's per-call
        overhead outweighs the arithmetic. None when a posture is degenerate, unassembled or
        singular (or not finite): ``_terms_batch`` then raises with its message."""
        A, U, RU, (Gx, Gy, Gz) = self._consts
        la, lb, tol = self.la, self.lb, SINGULAR_TOL
        lb2, n_min, s_min, p_min = lb ** 2, SINGULAR_TOL * lb ** 2, la * lb, lb ** 3
        mla, mP, I_leg = -la, self.m_P, self.I_leg
        f = self.fore_centre
        kB = -(self.m_arm * (self.c_arm / self.la) + self.m_fore * (1.0 - f) + self.m_elbow)
        kP = -(3 * f * self.m_fore + self.m_plat)
        sqrt, cos, sin = math.sqrt, math.cos, math.sin
        V = None if thetad is None else thetad.tolist()
        Ms, gs, nles, Js, jds = [], [], [], [], []
        for k, row in enumerate(theta.tolist()):
            legs = []
            for q, (ax, ay, az), (ux, uy, _), (rx, ry, rz) in zip(row, A, U, RU):
                c, s = cos(q), sin(q)
                xx, xy, xz = c * ux, c * uy, -s                  # X = c u - s e_z (u_z = 0)
                bx, by, bz = ax + la * xx, ay + la * xy, az + la * xz        # B = A + l_A X
                legs.append((xx, xy, xz, bx, by, bz,                         # dB, S = B - r u
                             la * (-s * ux), la * (-s * uy), la * (-c), bx - rx, by - ry, bz - rz))
            L0, L1, L2 = legs
            # forward kinematics (``_platform``): the line of the three spheres' centres S_i
            s0x, s0y, s0z = L0[9:]
            d1x, d1y, d1z = L1[9] - s0x, L1[10] - s0y, L1[11] - s0z
            d2x, d2y, d2z = L2[9] - s0x, L2[10] - s0y, L2[11] - s0z
            nx, ny, nz = d1y * d2z - d1z * d2y, d1z * d2x - d1x * d2z, d1x * d2y - d1y * d2x
            nn = nx * nx + ny * ny + nz * nz
            if not sqrt(nn) > n_min:
                return None
            sq0 = s0x * s0x + s0y * s0y + s0z * s0z
            r0 = L1[9] * L1[9] + L1[10] * L1[10] + L1[11] * L1[11] - sq0
            r1 = L2[9] * L2[9] + L2[10] * L2[10] + L2[11] * L2[11] - sq0
            ax, ay, az, bx, by, bz = 2 * d1x, 2 * d1y, 2 * d1z, 2 * d2x, 2 * d2y, 2 * d2z  # D
            g00 = ax * ax + ay * ay + az * az
            g01 = ax * bx + ay * by + az * bz
            g11 = bx * bx + by * by + bz * bz
            det = g00 * g11 - g01 * g01                      # 16 nn > 0 in exact arithmetic
            if not det > 0.0:
                return None
            y0, y1 = (g11 * r0 - g01 * r1) / det, (g00 * r1 - g01 * r0) / det
            p0x, p0y, p0z = y0 * ax + y1 * bx, y0 * ay + y1 * by, y0 * az + y1 * bz
            wx, wy, wz = p0x - s0x, p0y - s0y, p0z - s0z
            b = 2 * (nx * wx + ny * wy + nz * wz)
            disc = b * b - 4 * nn * (wx * wx + wy * wy + wz * wz - lb2)
            if not disc >= 0.0:
                return None
            root = sqrt(disc)
            t1, t2 = (-b - root) / (2 * nn), (-b + root) / (2 * nn)
            t = t1 if p0z + t1 * nz <= p0z + t2 * nz else t2
            px, py, pz = p0x + t * nx, p0y + t * ny, p0z + t * nz
            # forearms e_i = P + r u_i - B_i, b_i = e_i.dB_i, the singularity measures
            e = []
            for L, (rx, ry, rz) in zip(legs, RU):
                ex, ey, ez = px + rx - L[3], py + ry - L[4], pz + rz - L[5]
                e.append((ex, ey, ez, ex * L[6] + ey * L[7] + ez * L[8]))
            (e0x, e0y, e0z, b0), (e1x, e1y, e1z, b1), (e2x, e2y, e2z, b2) = e
            if not (abs(b0) / s_min >= tol and abs(b1) / s_min >= tol
                    and abs(b2) / s_min >= tol):
                return None
            # E^-1: column i is e_(i+1) x e_(i+2) / det E
            c0 = (e1y * e2z - e1z * e2y, e1z * e2x - e1x * e2z, e1x * e2y - e1y * e2x)
            c1 = (e2y * e0z - e2z * e0y, e2z * e0x - e2x * e0z, e2x * e0y - e2y * e0x)
            c2 = (e0y * e1z - e0z * e1y, e0z * e1x - e0x * e1z, e0x * e1y - e0y * e1x)
            det = e0x * c0[0] + e0y * c0[1] + e0z * c0[2]
            if not abs(det) / p_min >= tol:
                return None
            Ei = [(c0[r] / det, c1[r] / det, c2[r] / det) for r in range(3)]
            (j00, j01, j02), (j10, j11, j12), (j20, j21, j22) = J = [
                (x0 * b0, x1 * b1, x2 * b2) for x0, x1, x2 in Ei]
            m01 = mP * (j00 * j01 + j10 * j11 + j20 * j21)
            m02 = mP * (j00 * j02 + j10 * j12 + j20 * j22)
            m12 = mP * (j01 * j02 + j11 * j12 + j21 * j22)
            Ms.append(((I_leg + mP * (j00 * j00 + j10 * j10 + j20 * j20), m01, m02),
                       (m01, I_leg + mP * (j01 * j01 + j11 * j11 + j21 * j21), m12),
                       (m02, m12, I_leg + mP * (j02 * j02 + j12 * j12 + j22 * j22))))
            JTG = (j00 * Gx + j10 * Gy + j20 * Gz, j01 * Gx + j11 * Gy + j21 * Gz,
                   j02 * Gx + j12 * Gy + j22 * Gz)
            g = tuple(kB * (L[6] * Gx + L[7] * Gy + L[8] * Gz) + kP * h
                      for L, h in zip(legs, JTG))
            gs.append(g)
            Js.append(J)
            if V is None:
                continue
            v = V[k]
            Pdx = j00 * v[0] + j01 * v[1] + j02 * v[2]
            Pdy = j10 * v[0] + j11 * v[1] + j12 * v[2]
            Pdz = j20 * v[0] + j21 * v[1] + j22 * v[2]
            w = []
            for L, (ex, ey, ez, _), vi in zip(legs, e, v):
                dx, dy, dz = Pdx - L[6] * vi, Pdy - L[7] * vi, Pdz - L[8] * vi   # e_i dot
                w.append(mla * (ex * L[0] + ey * L[1] + ez * L[2]) * (vi * vi)    # d2B = -l_A X
                         - (dx * dx + dy * dy + dz * dz))
            jd = [x0 * w[0] + x1 * w[1] + x2 * w[2] for x0, x1, x2 in Ei]
            jds.append(jd)
            nles.append([g[0] + mP * (j00 * jd[0] + j10 * jd[1] + j20 * jd[2]),
                         g[1] + mP * (j01 * jd[0] + j11 * jd[1] + j21 * jd[2]),
                         g[2] + mP * (j02 * jd[0] + j12 * jd[1] + j22 * jd[2])])
        g = np.array(gs)
        if V is None:
            nle, jdqd = g.copy(), np.zeros((len(gs), 3))
        else:
            nle, jdqd = np.array(nles), np.array(jds)
        return DynamicTerms(M=np.array(Ms), nle=nle, g=g, J=np.array(Js), jdqd=jdqd)

    def gravity(self, theta) -> np.ndarray:
        """Holding torque tau_st (eq. 5) for every posture, (N, 3), N m: ``terms``' g (the same
        floats as the balanced robots' terms, so a mechanism that adds nothing compensates
        exactly 0; ``static_torque`` sums eqs. 5-7's terms, equal to rounding)."""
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

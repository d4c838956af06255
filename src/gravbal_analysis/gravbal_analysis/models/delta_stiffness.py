"""The Delta's Cartesian stiffness matrix (Baradat et al. 2008, sec. 5, eq. 22, Table 4).

Matrix structural analysis (the direct stiffness method) of the Delta's legs, numba kernels
over postures (one posture and a map alike) like :mod:`gravbal_analysis.models.delta` (whose
notation it uses: A_i, B_i, C_i = P + r u_i, the actuator axis v_i = e_z x u_i,
e_i = C_i - B_i).

The structure of leg i:

* **arm A_i B_i**: a straight 3D Timoshenko beam (Table 4: area A, second moments I_y, I_z;
  E = 70 GPa, nu = 0.346 give G = E / (2 (1 + nu))), clamped at A_i. The actuator is locked and
  taken rigid together with its gearbox and the base. Local axes: x along the arm
  w_i = (B_i - A_i) / l_A, y = v_i (the actuator axis), z = w_i x v_i.
* **elbow bar**: rigid, fixed to the arm's end (the T of Clavel's Delta, ref. [42]); it carries
  the two rods' upper joints at T_i+- = B_i +- (d/2) v_i. The elbow's mass m_3 is at B_i.
* **parallelogram**: two rods T_i+- -> L_i+- = C_i +- (d/2) v_i, both parallel to e_i, of
  length l_B, with ball joints at both ends (Clavel's design). A rod pinned at both ends carries
  only its axial force: it is an axial spring E A_rod / l_B. Its bending (Table 4's I_y, I_z) and
  torsion cannot carry load and so do not enter K; they only decide the rod's own sag.
* **platform**: rigid, with its node at P.

Each node has six coordinates q = (translation, small rotation vector), in the base frame. A point
Q of a rigid body with node N moves by u_N + theta_N x (Q - N), so the elongation of a rod is
a_P . q_P - a_B . q_B with a = (e_hat, rho x e_hat), rho the joint's offset from the node. Per leg
the stiffness in (q_B, q_P) is

    K_BB = K_arm + k sum a_B a_B^T,   K_BP = -k sum a_B a_P^T,   K_PP = k sum a_P a_P^T,

K_arm the cantilever's tip block of the 12 x 12 beam element. Condensing the elbows' coordinates
(static condensation, the Schur complement) gives eq. 22's 6 x 6 matrix at the platform,

    K = sum_i (K_PP,i - K_BP,i^T K_BB,i^-1 K_BP,i),      F = K dX,

dX = (dx, dy, dz, dphi_x, dphi_y, dphi_z), F = (F_x, F_y, F_z, M_x, M_y, M_z) at P. Loads on the
legs (the links' own weight) condense to an equivalent platform wrench
F_eq = f_P - sum_i K_BP,i^T K_BB,i^-1 f_B,i, so that dX = K^-1 F_eq is exact for them too.

The arm's weight is a uniform line load; its consistent (work-equivalent) nodal load at B_i is
q l_A / 2 and the moment -(l_A^2 / 12) w_i x q, exact for the nodal displacements of both
Euler-Bernoulli and Timoshenko elements. A rod's weight goes to its two ends by the lever rule
(exact for a pinned-pinned rod).

With ball-jointed rods the structure is statically determinate: the six rod forces follow from
the platform's equilibrium alone. The tests use this for an independent flexibility-method
derivation of K^-1.

Constraint singularity. Each parallelogram blocks only the platform's rotation about its plane's
normal n_i = v_i x e_i (rotations about v_i and e_i leave both rods' lengths unchanged). Where
n_1, n_2, n_3 become coplanar the platform can turn with no rod stretched and K loses rank,
although the translational kinematics are regular (the Delta's constraint singularity with
ball-jointed parallelograms). ``constraint_measure`` = |det(n_1, n_2, n_3)| (unit normals) in
[0, 1]; a posture below ``SINGULAR_TOL`` raises ``SingularPostureError``. In gravbal's workspace
it comes nearest (7.7e-4) at the cylinder's upper rim, (-0.3, +-0.6, -0.7) m; on the z = -1 m
plane it stays above 0.6.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from .delta import SINGULAR_TOL, DeltaModel, SingularPostureError, _fmt, _legs_row, _rows

__all__ = ['beam_element_stiffness', 'DeltaStiffness']


def beam_element_stiffness(length: float, E: float, G: float, section) -> np.ndarray:
    """12 x 12 stiffness of a straight 3D beam in its local axes (x along the beam).

    Coordinates (u, v, w, theta_x, theta_y, theta_z) of node 1 then node 2. Timoshenko beam
    (Przemieniecki's element): Phi_y = 12 E I_z / (kappa G A L^2) for bending in the x-y plane,
    Phi_z = 12 E I_y / (kappa G A L^2) in the x-z plane; kappa = 0 gives Euler-Bernoulli.
    ``section`` is a :class:`description.BeamSection`.
    """
    L = float(length)
    A, Iy, Iz, J = (section.area, section.second_moment_y, section.second_moment_z,
                    section.torsion_constant)
    kappa = section.shear_coefficient
    phi_y = 12 * E * Iz / (kappa * G * A * L ** 2) if kappa > 0 else 0.0
    phi_z = 12 * E * Iy / (kappa * G * A * L ** 2) if kappa > 0 else 0.0
    K = np.zeros((12, 12))

    def put(i, j, value):
        K[i, j] = K[j, i] = value

    ea, gj = E * A / L, G * J / L
    put(0, 0, ea), put(6, 6, ea), put(0, 6, -ea)
    put(3, 3, gj), put(9, 9, gj), put(3, 9, -gj)
    # bending in x-y: v (1, 7) and theta_z (5, 11)
    a = E * Iz / ((1 + phi_y) * L ** 3)
    put(1, 1, 12 * a), put(7, 7, 12 * a), put(1, 7, -12 * a)
    put(1, 5, 6 * L * a), put(1, 11, 6 * L * a), put(5, 7, -6 * L * a), put(7, 11, -6 * L * a)
    put(5, 5, (4 + phi_y) * L ** 2 * a), put(11, 11, (4 + phi_y) * L ** 2 * a)
    put(5, 11, (2 - phi_y) * L ** 2 * a)
    # bending in x-z: w (2, 8) and theta_y (4, 10)
    b = E * Iy / ((1 + phi_z) * L ** 3)
    put(2, 2, 12 * b), put(8, 8, 12 * b), put(2, 8, -12 * b)
    put(2, 4, -6 * L * b), put(2, 10, -6 * L * b), put(4, 8, 6 * L * b), put(8, 10, 6 * L * b)
    put(4, 4, (4 + phi_z) * L ** 2 * b), put(10, 10, (4 + phi_z) * L ** 2 * b)
    put(4, 10, (2 - phi_z) * L ** 2 * b)
    return K


# -- the kernels (numba): one implementation for one posture and for a map ------------------------

@njit(cache=True)
def _gauss_solve(K, rhs):
    """Solves K X = rhs in place (X in ``rhs``; K is destroyed): Gaussian elimination with
    partial pivoting. False when a pivot is zero or not finite (a singular system)."""
    n, m = K.shape[0], rhs.shape[1]
    for c in range(n):
        p, best = c, abs(K[c, c])
        for r in range(c + 1, n):
            if abs(K[r, c]) > best:
                p, best = r, abs(K[r, c])
        if not (best > 0.0 and best < np.inf):
            return False
        if p != c:
            for j in range(n):
                K[c, j], K[p, j] = K[p, j], K[c, j]
            for j in range(m):
                rhs[c, j], rhs[p, j] = rhs[p, j], rhs[c, j]
        for r in range(c + 1, n):
            f = K[r, c] / K[c, c]
            if f != 0.0:
                for j in range(c, n):
                    K[r, j] -= f * K[c, j]
                for j in range(m):
                    rhs[r, j] -= f * rhs[c, j]
    for c in range(n - 1, -1, -1):
        for j in range(m):
            s = rhs[c, j]
            for k in range(c + 1, n):
                s -= K[c, k] * rhs[k, j]
            rhs[c, j] = s / K[c, c]
    return True


@njit(cache=True)
def _leg_blocks(A, v, ru, B, e, la, lb, hs, k_rod, arm_local, KA, KBB, KBP, KPP):
    """One leg's blocks in the base frame (module docstring): the arm's tip stiffness
    KA = R6^T K_22 R6, R's rows w = (B - A) / l_A, v, w x v; then K_BB = KA + k sum a_B a_B^T,
    K_BP = -k sum a_B a_P^T, K_PP = k sum a_P a_P^T over the two rods, a_B = (e_hat, o x e_hat),
    a_P = (e_hat, (r u + o) x e_hat), o = +-(d/2) v."""
    R6 = np.zeros((6, 6))
    for c in range(3):
        w = (B[c] - A[c]) / la
        R6[0, c] = R6[3, 3 + c] = w
        R6[1, c] = R6[4, 3 + c] = v[c]
    for c in range(3):
        j, h = (c + 1) % 3, (c + 2) % 3
        R6[2, c] = R6[5, 3 + c] = R6[0, j] * v[h] - R6[0, h] * v[j]
    T = arm_local @ R6
    for a in range(6):
        for b in range(6):
            s = 0.0
            for c in range(6):
                s += R6[c, a] * T[c, b]
            KA[a, b] = s
            KBB[a, b] = s
            KBP[a, b] = 0.0
            KPP[a, b] = 0.0
    aB, aP = np.empty(6), np.empty(6)
    for sign in (1.0, -1.0):
        for c in range(3):
            aB[c] = aP[c] = e[c] / lb
        for c in range(3):
            j, h = (c + 1) % 3, (c + 2) % 3
            oj, oh = sign * hs * v[j], sign * hs * v[h]
            aB[3 + c] = oj * aB[h] - oh * aB[j]
            aP[3 + c] = (ru[j] + oj) * aP[h] - (ru[h] + oh) * aP[j]
        for a in range(6):
            for b in range(6):
                KBB[a, b] += k_rod * aB[a] * aB[b]
                KBP[a, b] -= k_rod * aB[a] * aP[b]
                KPP[a, b] += k_rod * aP[a] * aP[b]


@njit(cache=True)
def _loads_row(A, B, c, flags, fB, fP):
    """The consistent nodal loads of one posture (module docstring): fB (3 legs, 6) on the
    elbows, fP (6) at P. ``flags`` = (arms, rods, elbows, mass at P): the arm's weight (half at
    B_i, and the moment -(l_A^2 / 12) w_i x q of the uniform load q = m_1 g / l_A,
    w_i = (B_i - A_i) / l_A), the rods' (the lever rule: (1 - f) m_2 g at B_i, f m_2 g at C_i,
    i.e. at P with the moment r u_i x f m_2 g), the elbows' m_3 g at B_i, and a point mass at P."""
    la, g = c[36], c[40:43]
    m_arm, m_elbow, m_fore, fc = c[43], c[44], c[45], c[46]
    ru = c[27:36].reshape(3, 3)
    q = m_arm * g / la
    fP[:] = 0.0
    for i in range(3):
        fB[i, :] = 0.0
        for a in range(3):
            fB[i, a] = (flags[0] * 0.5 * m_arm + flags[2] * m_elbow
                        + flags[1] * (1.0 - fc) * m_fore) * g[a]
            fP[a] += flags[1] * fc * m_fore * g[a]
        for a in range(3):
            j, h = (a + 1) % 3, (a + 2) % 3
            wj, wh = (B[i, j] - A[i, j]) / la, (B[i, h] - A[i, h]) / la
            fB[i, 3 + a] = flags[0] * -(la * la / 12.0) * (wj * q[h] - wh * q[j])
            fP[3 + a] += flags[1] * fc * m_fore * (ru[i, j] * g[h] - ru[i, h] * g[j])
    for a in range(3):
        fP[a] += flags[3] * g[a]


@njit(cache=True)
def _self_weight(theta, flags, c):
    """``_loads_row`` of every posture: (N, 24), f_B (3 x 6) then f_P (6) per row."""
    n = theta.shape[0]
    A, u = c[0:9].reshape(3, 3), c[9:18].reshape(3, 3)
    out = np.empty((n, 24))
    X, B, dB, fB, fP = (np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3)),
                        np.empty((3, 6)), np.empty(6))
    for k in range(n):
        _legs_row(theta[k], A, u, c[36], X, B, dB)
        _loads_row(A, B, c, flags, fB, fP)
        out[k, :18] = fB.ravel()
        out[k, 18:] = fP
    return out


@njit(cache=True)
def _stiffness(theta, P, flags, keep, c, arm_local):
    """Eqs. 22-23 at every posture (theta, P): K (6 x 6) by static condensation of the elbows,
    K = sum_i K_PP,i - K_BP,i^T K_BB,i^-1 K_BP,i; with the loads of ``flags``
    (``_loads_row``; none when ``flags`` is empty) the equivalent platform wrench
    F_eq = f_P - sum_i K_BP,i^T K_BB,i^-1 f_B,i and K^-1 [F_eq | e_z] (dX_gravity, dX_1).

    ``c``: the constants of ``DeltaStiffness._c``. Returns (N, 49): K (36), dX_gravity (6),
    dX_1 (6), ok (1: 0 where a system is singular, its row NaN); and, when ``keep``, the legs'
    blocks (N, 4, 3 legs, 6, 6): the arm's tip stiffness, K_BB, K_BP, K_PP."""
    n = theta.shape[0]
    A, u, v, ru = (c[0:9].reshape(3, 3), c[9:18].reshape(3, 3), c[18:27].reshape(3, 3),
                   c[27:36].reshape(3, 3))
    la, lb, hs, k_rod = c[36], c[37], c[38], c[39]
    loads = flags.shape[0] == 4
    out = np.full((n, 49), np.nan)
    kept = np.empty((n if keep else 0, 4, 3, 6, 6))
    X, B, dB = np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3))
    e, fB, F = np.empty(3), np.zeros((3, 6)), np.zeros(6)
    KA, KBB, KBP, KPP = np.empty((6, 6)), np.empty((6, 6)), np.empty((6, 6)), np.empty((6, 6))
    K, rhs, sol = np.empty((6, 6)), np.empty((6, 7)), np.empty((6, 2))
    for k in range(n):
        _legs_row(theta[k], A, u, la, X, B, dB)
        if loads:
            _loads_row(A, B, c, flags, fB, F)
        K[:] = 0.0
        ok = True
        for i in range(3):
            for a in range(3):
                e[a] = P[k, a] + ru[i, a] - B[i, a]
            _leg_blocks(A[i], v[i], ru[i], B[i], e, la, lb, hs, k_rod, arm_local,
                        KA, KBB, KBP, KPP)
            if keep:
                kept[k, 0, i] = KA
                kept[k, 1, i] = KBB
                kept[k, 2, i] = KBP
                kept[k, 3, i] = KPP
            rhs[:, :6] = KBP
            rhs[:, 6] = fB[i]
            if not _gauss_solve(KBB, rhs):          # rhs: K_BB^-1 [K_BP | f_B]
                ok = False
                break
            for a in range(6):
                for b in range(6):
                    s = KPP[a, b]
                    for q in range(6):
                        s -= KBP[q, a] * rhs[q, b]
                    K[a, b] += s
                s = 0.0
                for q in range(6):
                    s += KBP[q, a] * rhs[q, 6]
                F[a] -= s
        if not ok:
            continue
        out[k, :36] = K.ravel()
        out[k, 48] = 1.0
        if loads:
            sol[:, 0] = F
            sol[:, 1] = 0.0
            sol[2, 1] = 1.0
            if not _gauss_solve(K, sol):
                out[k, 48] = 0.0
                continue
            out[k, 36:42] = sol[:, 0]
            out[k, 42:48] = sol[:, 1]
        else:
            out[k, 48] = 1.0
    return out, kept


@njit(cache=True)
def _constraint(theta, P, c):
    """|det(n_1, n_2, n_3)| (N,) of the parallelograms' unit normals n_i = v_i x e_i."""
    m = theta.shape[0]
    A, u, v, ru = (c[0:9].reshape(3, 3), c[9:18].reshape(3, 3), c[18:27].reshape(3, 3),
                   c[27:36].reshape(3, 3))
    out = np.empty(m)
    X, B, dB, nrm, e = (np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3)),
                        np.empty(3))
    for k in range(m):
        _legs_row(theta[k], A, u, c[36], X, B, dB)
        for i in range(3):
            for a in range(3):
                e[a] = P[k, a] + ru[i, a] - B[i, a]
            c0 = v[i, 1] * e[2] - v[i, 2] * e[1]
            c1 = v[i, 2] * e[0] - v[i, 0] * e[2]
            c2 = v[i, 0] * e[1] - v[i, 1] * e[0]
            s = math.sqrt(c0 * c0 + c1 * c1 + c2 * c2)
            nrm[i, 0], nrm[i, 1], nrm[i, 2] = c0 / s, c1 / s, c2 / s
        out[k] = abs(nrm[0, 0] * (nrm[1, 1] * nrm[2, 2] - nrm[1, 2] * nrm[2, 1])
                     - nrm[0, 1] * (nrm[1, 0] * nrm[2, 2] - nrm[1, 2] * nrm[2, 0])
                     + nrm[0, 2] * (nrm[1, 0] * nrm[2, 1] - nrm[1, 1] * nrm[2, 0]))
    return out


class DeltaStiffness:
    """Eq. 22's Cartesian stiffness K of a Delta (module docstring), batched over postures.

    ``model`` is a :class:`delta.DeltaModel`; ``data`` a :class:`description.DeltaStiffnessData`
    (default: the description's ``stiffness`` section). Postures are platform positions P (N, 3)
    or actuated angles theta (N, 3); unreachable and singular postures raise the model's
    ``UnreachableError`` / ``SingularPostureError``. Every quantity comes from the kernel
    ``_stiffness`` (one implementation for one posture and for a map).
    """

    def __init__(self, model: DeltaModel, data=None):
        data = model.desc.stiffness if data is None else data
        if data is None:
            raise ValueError(f'{model.desc.name}: the description has no stiffness section '
                             f'(sec. 5, Table 4)')
        if data.rod_joints != 'spherical':
            raise ValueError(f'rod_joints {data.rod_joints!r}: only ball-jointed rods '
                             f'("spherical") are modelled')
        self.model, self.data = model, data
        E, G = data.youngs_modulus, data.shear_modulus
        self.E, self.G = E, G
        self.arm_local = np.ascontiguousarray(
            beam_element_stiffness(model.la, E, G, data.arm)[6:, 6:])
        self.k_rod = E * data.rod.area / model.lb
        self.half_spacing = 0.5 * data.rod_spacing
        if model.desc.masses.arm_centre != 0.5:
            raise ValueError('the stiffness model loads the arm by its weight as a uniform '
                             f'beam: arm_centre must be 0.5, not {model.desc.masses.arm_centre}')
        m, md = model, model.desc.masses
        self._c = np.concatenate([m.A.ravel(), m.u.ravel(), m.v.ravel(), m._ru.ravel(),
                                  [m.la, m.lb, self.half_spacing, self.k_rod],
                                  np.asarray(m.desc.gravity, float),
                                  [md.arm, md.elbow, md.forearm, md.forearm_centre]])
        self._no_loads = np.empty(0)
        # compile (or load from numba's cache) the kernels now, not in the first request
        # (unchecked: any posture of any geometry will do)
        theta = np.full((1, 3), 0.7)
        P = model.forward_kinematics(theta, check=False)
        for flags, keep in ((np.zeros(4), False), (self._no_loads, True)):
            _stiffness(theta, P, flags, keep, self._c, self.arm_local)
        _self_weight(theta, np.zeros(4), self._c)
        _constraint(theta, P, self._c)

    # -- postures ------------------------------------------------------------------------------
    def posture(self, P=None, theta=None):
        """(theta, P), both (N, 3), from either; checked (reachable, not singular)."""
        m = self.model
        if (P is None) == (theta is None):
            raise ValueError('give either platform positions P or actuated angles theta')
        if theta is None:
            P = _rows(P, 'platform position')
            theta = m.inverse_kinematics(P)
        else:
            theta = _rows(theta, 'actuated angles')
            P = m.forward_kinematics(theta)
        bad = np.flatnonzero(_constraint(theta, P, self._c) < SINGULAR_TOL)
        if bad.size:
            k = bad[0]
            raise SingularPostureError(
                f'singular posture at platform {_fmt(P[k])} m: constraint singularity (the '
                f'three parallelograms\' normals are coplanar, the platform can turn)')
        return theta, P

    def regular_postures(self, P):
        """``DeltaModel.regular_postures`` (theta (N, 3), mask (N,)) with the constraint
        singularity also left out (``constraint_measure`` < SINGULAR_TOL)."""
        theta, ok = self.model.regular_postures(P)
        if ok.any():
            idx = np.flatnonzero(ok)
            ok[idx[_constraint(theta[idx], _rows(P, 'platform position')[idx], self._c)
                   < SINGULAR_TOL]] = False
        return theta, ok

    def constraint_measure(self, theta, P) -> np.ndarray:
        """|det(n_1, n_2, n_3)| (N,) of the parallelograms' unit normals n_i = v_i x e_i, in
        [0, 1]: zero at the constraint singularity (module docstring)."""
        return _constraint(_rows(theta, 'actuated angles'), _rows(P, 'platform position'),
                           self._c)

    def _run(self, theta, P, flags=None, keep=False):
        """``_stiffness`` at checked postures (rows of 3 floats, as ``posture`` gives them);
        a singular system raises LinAlgError."""
        theta = np.ascontiguousarray(np.atleast_2d(theta), dtype=float)
        P = np.ascontiguousarray(np.atleast_2d(P), dtype=float)
        out, kept = _stiffness(theta, P, self._no_loads if flags is None else flags, keep,
                               self._c, self.arm_local)
        if not out[:, 48].all():
            raise np.linalg.LinAlgError('Singular matrix')
        return out, kept

    def blocks(self, theta, P):
        """The legs' stiffness blocks in the base frame: K_BB, K_BP, K_PP (N, 3, 6, 6)."""
        kept = self._run(theta, P, keep=True)[1]
        return kept[:, 1], kept[:, 2], kept[:, 3]

    def arm_stiffness(self, theta, P):
        """The arms' tip stiffness in the base frame (N, 3, 6, 6): R6^T K_22 R6."""
        return self._run(theta, P, keep=True)[1][:, 0]

    # -- eq. 22 --------------------------------------------------------------------------------
    def matrix(self, P=None, theta=None) -> np.ndarray:
        """K (N, 6, 6) of eq. 22 at platform positions P or actuated angles theta: the wrench
        (F, M) at P, in the base frame, that holds the displacement (dx, dy, dz, dphi)."""
        return self.condensed(*self.posture(P, theta))

    def condensed(self, theta, P) -> np.ndarray:
        """K (N, 6, 6) of eq. 22 at given postures (theta, P), not checked for singularity."""
        return self._run(theta, P)[0][:, :36].reshape(-1, 6, 6)

    def displacements(self, theta, P, *, arms=True, rods=True, elbows=True, mass=0.0):
        """(K^-1 F_eq, K^-1 e_z), (N, 6) each, at checked postures (eqs. 22-23,
        ``_stiffness``): F_eq the platform wrench equivalent to the legs' own weight (the
        parts of ``self_weight_loads`` asked for) and ``mass`` kg at P."""
        flags = np.array([float(arms), float(rods), float(elbows), float(mass)])
        out = self._run(theta, P, flags)[0]
        return out[:, 36:42].copy(), out[:, 42:48].copy()

    def self_weight_loads(self, theta, P, arms=True, rods=True, elbows=True):
        """Nodal loads of the legs' own weight: f_B (N, 3, 6) at the elbow nodes and f_P (N, 6)
        at the platform node (consistent loads, ``_loads_row``; module docstring)."""
        flags = np.array([float(arms), float(rods), float(elbows), 0.0])
        out = _self_weight(_rows(theta, 'actuated angles'), flags, self._c)
        return out[:, :18].reshape(-1, 3, 6), out[:, 18:].copy()

"""The Delta's Cartesian stiffness matrix (Baradat et al. 2008, sec. 5, eq. 22, Table 4).

Matrix structural analysis (the direct stiffness method) of the Delta's legs, pure numpy and
batched over postures like :mod:`gravbal_analysis.models.delta` (whose notation it uses:
A_i, B_i, C_i = P + r u_i, the actuator axis v_i = e_z x u_i, e_i = C_i - B_i).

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

from ..core.vec3 import cross, cross3, det3
from .delta import SINGULAR_TOL, DeltaModel, SingularPostureError, _fmt, _rows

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


class DeltaStiffness:
    """Eq. 22's Cartesian stiffness K of a Delta (module docstring), batched over postures.

    ``model`` is a :class:`delta.DeltaModel`; ``data`` a :class:`description.DeltaStiffnessData`
    (default: the description's ``stiffness`` section). Postures are platform positions P (N, 3)
    or actuated angles theta (N, 3); unreachable and singular postures raise the model's
    ``UnreachableError`` / ``SingularPostureError``.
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
        self.arm_local = beam_element_stiffness(model.la, E, G, data.arm)[6:, 6:]
        self.k_rod = E * data.rod.area / model.lb
        self.half_spacing = 0.5 * data.rod_spacing
        if model.desc.masses.arm_centre != 0.5:
            raise ValueError('the stiffness model loads the arm by its weight as a uniform '
                             f'beam: arm_centre must be 0.5, not {model.desc.masses.arm_centre}')
        # per-robot constants of the single-posture path (``_geometry_one``, self-weight loads)
        m = model
        self._u, self._v, self._A = m.u.tolist(), m.v.tolist(), m.A.tolist()
        self._ru = (m.r * m.u).tolist()
        self._loads = {}                         # (arms, rods, elbows) -> (f_B, f_P) constants
        self._unit_rhs = np.zeros((6, 2))        # solve_one's right-hand sides: [F_eq | e_z]
        self._unit_rhs[2, 1] = 1.0
        # solve_one's per-leg constants: the rods' joint offsets rho from B (+-(d/2) v) and
        # from P (r u +- (d/2) v)
        hs = self.half_spacing
        self._rho = []
        for v, ru in zip(self._v, self._ru):
            o1, o2 = [hs * x for x in v], [hs * -x for x in v]
            self._rho.append((o1, [ru[k] + o1[k] for k in range(3)],
                              o2, [ru[k] + o2[k] for k in range(3)]))
        # and as one flat tuple per leg: A, v, then the offsets o1, q1, o2, q2
        self._legc = [tuple(A) + tuple(v) + tuple(x for o in rho for x in o)
                      for A, v, rho in zip(self._A, self._v, self._rho)]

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
        bad = np.flatnonzero(self.constraint_measure(theta, P) < SINGULAR_TOL)
        if bad.size:
            k = bad[0]
            raise SingularPostureError(
                f'singular posture at platform {_fmt(P[k])} m: constraint singularity (the '
                f'three parallelograms\' normals are coplanar, the platform can turn)')
        return theta, P

    def constraint_measure(self, theta, P) -> np.ndarray:
        """|det(n_1, n_2, n_3)| (N,) of the parallelograms' unit normals n_i = v_i x e_i, in
        [0, 1]: zero at the constraint singularity (module docstring)."""
        if len(theta) == 1:                      # a single request: Python floats
            return np.array([self._constraint_one(self._forearms_one(theta, P)[0])])
        e, _, _, _ = self.model.forearms(theta, P)
        n = cross(self.model.v[None], e)
        n = n / np.linalg.norm(n, axis=-1, keepdims=True)
        return np.abs(np.linalg.det(n))

    def posture_one(self, theta):
        """``posture(theta=theta)`` of one posture (1, 3), checked the same way (the same
        errors and messages): (theta, P) both (1, 3), and the legs (e, B) of ``_forearms_one``
        for :meth:`solve_one`, so that the geometry is built once per request."""
        m = self.model
        theta = _rows(theta, 'actuated angles')
        if len(theta) != 1:
            raise ValueError(f'posture_one takes one posture, got {len(theta)}')
        P = m.forward_kinematics(theta)
        legs = m._legs_one(theta)               # the forward kinematics' own, if it made them
        if legs is None:
            legs = self._forearms_one(theta, P)
        if self._constraint_one(legs[0]) < SINGULAR_TOL:
            raise SingularPostureError(
                f'singular posture at platform {_fmt(P[0])} m: constraint singularity (the '
                f'three parallelograms\' normals are coplanar, the platform can turn)')
        return theta, P, legs

    def _constraint_one(self, e) -> float:
        """``constraint_measure`` of one posture from its forearms e (lists), Python floats."""
        n = []
        for (v0, v1, v2), (e0, e1, e2) in zip(self._v, e):
            c0, c1, c2 = v1 * e2 - v2 * e1, v2 * e0 - v0 * e2, v0 * e1 - v1 * e0     # v x e
            norm = math.sqrt(c0 * c0 + c1 * c1 + c2 * c2)
            n.append((c0 / norm, c1 / norm, c2 / norm))
        return abs(det3(n))

    def _forearms_one(self, theta, P):
        """``model.forearms`` (e, B) of one posture, as lists (legs, 3), in Python floats: the
        same operations in the same order."""
        m = self.model
        th = np.asarray(theta, float)[0]
        cs, sn = np.cos(th).tolist(), np.sin(th).tolist()
        la, r = m.la, m.r
        p = np.asarray(P, float)[0].tolist()
        e, B = [], []
        for A, u, c, s_ in zip(self._A, self._u, cs, sn):
            b = [A[0] + la * (c * u[0] - s_ * 0.0), A[1] + la * (c * u[1] - s_ * 0.0),
                 A[2] + la * (c * u[2] - s_ * 1.0)]
            B.append(b)
            e.append([p[k] + r * u[k] - b[k] for k in range(3)])
        return e, B

    def _geometry_one(self, theta, P):
        """``geometry`` of one posture (N = 1): the same arrays, built in Python floats."""
        m = self.model
        la, lb, hs = m.la, m.lb, self.half_spacing
        e, B = self._forearms_one(theta, P)
        R, EH, AB, AP = [], [], [], []
        for A, v, ru, b, ei in zip(self._A, self._v, self._ru, B, e):
            w = [(b[k] - A[k]) / la for k in range(3)]
            R.append([w, v, cross3(w, v)])
            eh = [x / lb for x in ei]
            EH.append(eh)
            offs = ([hs * x for x in v], [hs * -x for x in v])
            AB.append([eh + cross3(o, eh) for o in offs])
            AP.append([eh + cross3([ru[k] + o[k] for k in range(3)], eh) for o in offs])
        return {'R': np.array([R]), 'e_hat': np.array([EH]), 'B': np.array([B]),
                'a_B': np.array([AB]), 'a_P': np.array([AP])}

    def geometry(self, theta, P):
        """Per leg (N, 3 legs, ...): arm rotation R (rows: local x, y, z), the rods' unit
        direction e_hat and the joint rows a_B, a_P (N, 3, 2 rods, 6)."""
        if len(theta) == 1:
            return self._geometry_one(theta, P)
        m = self.model
        e, B, _, _ = m.forearms(theta, P)
        w = (B - m.A[None]) / m.la
        v = np.broadcast_to(m.v[None], w.shape)
        R = np.stack([w, v, cross(w, v)], axis=-2)
        eh = e / m.lb
        off = self.half_spacing * np.stack([v, -v], axis=2)            # (N, 3, 2, 3)
        rho_P = m.r * m.u[None, :, None, :] + off
        ehr = np.broadcast_to(eh[:, :, None, :], off.shape)
        a_B = np.concatenate([ehr, cross(off, ehr)], axis=-1)
        a_P = np.concatenate([ehr, cross(rho_P, ehr)], axis=-1)
        return {'R': R, 'e_hat': eh, 'B': B, 'a_B': a_B, 'a_P': a_P}

    def arm_stiffness(self, R):
        """The arms' tip stiffness in the base frame (N, 3, 6, 6): R6^T K_22 R6."""
        R6 = np.zeros(R.shape[:-2] + (6, 6))
        R6[..., :3, :3] = R
        R6[..., 3:, 3:] = R
        return np.swapaxes(R6, -1, -2) @ self.arm_local @ R6

    def blocks(self, theta, P):
        """The legs' stiffness blocks: K_BB, K_BP (N, 3, 6, 6) and K_PP (N, 3, 6, 6)."""
        g = self.geometry(theta, P)
        k = self.k_rod
        a_B, a_P = g['a_B'], g['a_P']
        K_BB = self.arm_stiffness(g['R']) + k * np.einsum('nlri,nlrj->nlij', a_B, a_B)
        K_BP = -k * np.einsum('nlri,nlrj->nlij', a_B, a_P)
        K_PP = k * np.einsum('nlri,nlrj->nlij', a_P, a_P)
        return K_BB, K_BP, K_PP, g

    # -- eq. 22 --------------------------------------------------------------------------------
    def matrix(self, P=None, theta=None) -> np.ndarray:
        """K (N, 6, 6) of eq. 22 at platform positions P or actuated angles theta: the wrench
        (F, M) at P, in the base frame, that holds the displacement (dx, dy, dz, dphi)."""
        theta, P = self.posture(P, theta)
        return self.condense(*self.blocks(theta, P)[:3])

    @staticmethod
    def condense(K_BB, K_BP, K_PP):
        """Eq. 22's K (N, 6, 6) from the legs' blocks: sum_i K_PP,i - K_BP,i^T K_BB,i^-1 K_BP,i."""
        X = np.linalg.solve(K_BB, K_BP)
        return (K_PP - np.swapaxes(K_BP, -1, -2) @ X).sum(axis=1)

    def self_weight_loads(self, theta, P, arms=True, rods=True, elbows=True):
        """Nodal loads of the legs' own weight: f_B (N, 3, 6) at the elbow nodes and f_P (N, 6)
        at the platform node (consistent loads; module docstring)."""
        m = self.model
        g = np.asarray(m.desc.gravity, float)
        n = len(theta)
        if n == 1:                      # a single request: the posture-free parts are constants
            _, B = self._forearms_one(theta, np.zeros((1, 3)))
            f_B, f_P = self._self_weight_one(B, arms, rods, elbows)
            return np.array([f_B]), np.array([f_P])
        return self._self_weight_loads(theta, arms, rods, elbows, g)

    def _self_weight_one(self, B, arms=True, rods=True, elbows=True):
        """``self_weight_loads`` of one posture from its elbows B (lists, ``_forearms_one``):
        f_B (3 legs x 6) and f_P (6), new lists in Python floats. The posture-free parts are
        kept constants; the arm's consistent moment -(l_A^2 / 12) w_i x q depends on the
        posture (module docstring)."""
        m = self.model
        key = (bool(arms), bool(rods), bool(elbows))
        if key not in self._loads:
            g = np.asarray(m.desc.gravity, float)
            f_B, f_P = self._self_weight_loads(np.zeros((1, 3)), arms, rods, elbows, g)
            self._loads[key] = ([row[:3] for row in f_B[0].tolist()], f_P[0].tolist(),
                                (m.m_arm * g / m.la).tolist())
        f_B3, f_P, q = self._loads[key]
        if not arms:
            return [row + [0.0, 0.0, 0.0] for row in f_B3], list(f_P)
        la, c = m.la, -(m.la ** 2 / 12.0)
        qx, qy, qz = q
        f_B = []
        for row, (a0, a1, a2), (b0, b1, b2) in zip(f_B3, self._A, B):
            w0, w1, w2 = (b0 - a0) / la, (b1 - a1) / la, (b2 - a2) / la     # c (w x q)
            f_B.append(row + [c * (w1 * qz - w2 * qy), c * (w2 * qx - w0 * qz),
                              c * (w0 * qy - w1 * qx)])
        return f_B, list(f_P)

    def _self_weight_loads(self, theta, arms, rods, elbows, g):
        m = self.model
        n = len(theta)
        f_B = np.zeros((n, 3, 6))
        f_P = np.zeros((n, 6))
        if arms:
            B, _, _ = m.elbows(theta)
            w = (B - m.A[None]) / m.la
            q = m.m_arm * g / m.la
            f_B[..., :3] += 0.5 * m.m_arm * g
            f_B[..., 3:] += -(m.la ** 2 / 12.0) * cross(w, q)
        if elbows:
            f_B[..., :3] += m.m_elbow * g
        if rods:
            fc = m.fore_centre
            f_B[..., :3] += (1.0 - fc) * m.m_fore * g      # the rods' joints sit symmetrically
            f_P[:, :3] += 3 * fc * m.m_fore * g            # about B_i and C_i: no moment at B;
            f_P[:, 3:] += cross(m.r * m.u, fc * m.m_fore * g).sum(axis=0)   # sum u_i = 0
        return f_B, f_P

    def equivalent_wrench(self, f_B, f_P, blocks):
        """The platform wrench (N, 6) equivalent to nodal loads f_B on the elbows and f_P on
        the platform: F_eq = f_P - sum_i K_BP,i^T K_BB,i^-1 f_B,i."""
        K_BB, K_BP = blocks[0], blocks[1]
        y = np.linalg.solve(K_BB, np.asarray(f_B, float)[..., None])[..., 0]
        return np.asarray(f_P, float) - np.einsum('nlij,nli->nj', K_BP, y)

    def solve_one(self, legs, f_B, f_P):
        """Eqs. 22-23 at one posture, with two right-hand sides: (K^-1 F_eq, K^-1 e_z), both
        (6,), F_eq the platform wrench equivalent to the elbow loads f_B (3 legs x 6) and the
        platform load f_P (6) (``equivalent_wrench``), e_z = (0, 0, 1, 0, 0, 0).

        ``legs`` is (e, B) of ``_forearms_one``. The same matrices as ``blocks`` and
        ``condense`` (module docstring, eq. 22's static condensation): the rods' rows
        a = (e_hat, rho x e_hat) of the three legs at once give K_BB, K_BP, K_PP from one
        einsum sum_r [a_B | a_P]_r^T [a_B | a_P]_r; one LAPACK call solves
        K_BB,i [X_i | y_i] = [K_BP,i | f_B,i] for the three legs, and one more
        K [dX_g | dX_1] = [F_eq | e_z] (eq. 22, dX = K^-1 F; eq. 23's F_bal e_z term).

        The operations are ``blocks``' and ``condense``'s, to the bit: K = sum K_PP - K_PB X
        cancels most of K_PP (the arm is far softer than the rods), so one ulp moved in K_BB
        (a BLAS product for the rods' Gram sums, fused multiply-adds, instead of einsum's)
        moves dX by ~1e-11 relative."""
        return self._solve_rows(self._rows_one(legs, f_B), f_P)

    def _rows_one(self, legs, f_B):
        """``solve_one``'s rows (3 legs x 11 x 6): R6 (6 rows), the two rods' [a_B | a_P]
        (2 x 2 rows of 6) and f_B, in Python floats (``_geometry_one``'s operations)."""
        la, lb = self.model.la, self.model.lb
        e, B = legs
        flat = []                 # per leg (11 x 6): R6, the 2 rods' a_B and a_P, f_B
        for ((a0, a1, a2, v0, v1, v2, o1x, o1y, o1z, q1x, q1y, q1z, o2x, o2y, o2z, q2x, q2y,
              q2z), (b0, b1, b2), (e0, e1, e2), fb) in zip(self._legc, B, e, f_B):
            wx, wy, wz = (b0 - a0) / la, (b1 - a1) / la, (b2 - a2) / la
            zx, zy, zz = wy * v2 - wz * v1, wz * v0 - wx * v2, wx * v1 - wy * v0    # w x v
            hx, hy, hz = e0 / lb, e1 / lb, e2 / lb                                    # e_hat
            # R6 = [[R, 0], [0, R]], R's rows w, v, w x v; then per rod a_B = (e_hat, o x
            # e_hat), a_P = (e_hat, q x e_hat) (``cross3``'s operations)
            flat += (wx, wy, wz, 0.0, 0.0, 0.0, v0, v1, v2, 0.0, 0.0, 0.0,
                     zx, zy, zz, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, wx, wy, wz,
                     0.0, 0.0, 0.0, v0, v1, v2, 0.0, 0.0, 0.0, zx, zy, zz,
                     hx, hy, hz, o1y * hz - o1z * hy, o1z * hx - o1x * hz, o1x * hy - o1y * hx,
                     hx, hy, hz, q1y * hz - q1z * hy, q1z * hx - q1x * hz, q1x * hy - q1y * hx,
                     hx, hy, hz, o2y * hz - o2z * hy, o2z * hx - o2x * hz, o2x * hy - o2y * hx,
                     hx, hy, hz, q2y * hz - q2z * hy, q2z * hx - q2x * hz, q2x * hy - q2y * hx)
            flat += fb
        return np.fromiter(flat, float, 198).reshape(3, 11, 6)

    def _solve_rows(self, rows, f_P):
        """``solve_one``'s numpy part from its rows (3 legs x 11 x 6: R6, the rods' a_B | a_P,
        f_B); a singular system raises LinAlgError (``np.linalg.solve``)."""
        R6 = rows[:, :6]
        a = rows[:, 6:10].reshape(3, 2, 12)                  # (3 legs, 2 rods, [a_B | a_P])
        G = np.einsum('lri,lrj->lij', a, a)                  # (3, 12, 12)
        k = self.k_rod
        K_BB = R6.transpose(0, 2, 1) @ self.arm_local @ R6 + k * G[:, :6, :6]
        K_BP = -k * G[:, :6, 6:]
        X = np.linalg.solve(K_BB, np.concatenate((K_BP, rows[:, 10:].transpose(0, 2, 1)), 2))
        K = (k * G[:, 6:, 6:] - K_BP.transpose(0, 2, 1) @ X[:, :, :6]).sum(axis=0)
        rhs = self._unit_rhs.copy()                          # [0 | e_z]
        rhs[:, 0] = f_P
        rhs[:, 0] -= np.einsum('lij,li->j', K_BP, X[:, :, 6])
        sol = np.linalg.solve(K, rhs)
        return sol[:, 0], sol[:, 1]

    def solve(self, theta, P, wrench, f_B=None):
        """Displacements under a platform wrench (N, 6) plus optional elbow loads f_B (N, 3, 6):
        returns dX (N, 6) at P and the elbows' q_B (N, 3, 6), both in the base frame."""
        blocks = self.blocks(theta, P)
        K_BB, K_BP, K_PP, _ = blocks
        K = self.condense(K_BB, K_BP, K_PP)
        f_B = np.zeros((len(theta), 3, 6)) if f_B is None else np.asarray(f_B, float)
        F = self.equivalent_wrench(f_B, wrench, blocks)
        dX = np.linalg.solve(K, F[..., None])[..., 0]
        q_B = np.linalg.solve(K_BB, (f_B - np.einsum('nlij,nj->nli', K_BP, dX))[..., None])
        return dX, q_B[..., 0]

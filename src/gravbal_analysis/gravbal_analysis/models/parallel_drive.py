"""Planar parallel-drive arm (Mahjoub 1990 Fig. 3.4): closed-form kinematics and dynamics.

Pure numpy, batched over postures (rows of an (N, 2) array), with the same methods and shapes
as :class:`gravbal_analysis.models.serial_arm.ArmModel`.

Geometry (base frame, REP 103: z up). The arm moves in the vertical x-z plane of the base frame;
the shoulder (joint 1) is the origin. Link 1 (the lower arm, length L1) turns about the shoulder,
link 2 (the upper arm, length L2) about the elbow at the end of link 1. Both motors sit at the
base (a parallel drive, Mahjoub's appendix C: the upper arm is driven through a parallelogram),
so the coordinates are the absolute angles of the two links from the horizontal, theta_1 and
theta_2, measured from +x towards +z, in rad:

    p = (L1 c1 + L2 c2, 0, L1 s1 + L2 s2)                               (eq. 3.5: x1 = x, x2 = z)

and motor i's torque tau_i is the generalised force conjugate to theta_i (positive towards
increasing theta_i). Link i's centre of mass lies at h_i along the link from its joint (h_i < 0:
behind the joint, a counterweighted link); the payload m_p is a point mass at the end point.
The drive's parallelogram rods are massless (Mahjoub models the primary links only).

Lagrange's equations with the absolute angles:

* potential energy (eqs. 3.1-3.2, over g0): U = g0 (A1 s1 + A2 s2),
  A1 = m1 h1 + (m2 + m_p) L1, A2 = m2 h2 + m_p L2 (kg m);
* kinetic energy T = 1/2 qd^T M qd with (eq. 5.3, with the payload added)
  M11 = I1 + m1 h1^2 + (m2 + m_p) L1^2, M22 = I2 + m2 h2^2 + m_p L2^2,
  M12 = A2 L1 cos(theta_1 - theta_2);
* tau = M qdd + c + g, g = dU/dq = g0 (A1 c1, A2 c2), and from d/dt dT/dqd - dT/dq,
  c = A2 L1 sin(theta_1 - theta_2) (theta_2d^2, -theta_1d^2).

Singular postures: sin(theta_1 - theta_2) = 0, the outer (theta_1 = theta_2) and inner
(theta_1 - theta_2 = +-pi) singularity circles of sec. 3.2.
"""
from __future__ import annotations

import numpy as np

from .description import ParallelDriveDescription
from ..core.terms import DynamicTerms

__all__ = ['ParallelDriveModel', 'TASK_ROWS']

#: rows of the base-frame end-point coordinates the arm moves in (x and z; y is normal to it)
TASK_ROWS = (0, 2)


class ParallelDriveModel:
    """Kinematics and dynamics of a :class:`ParallelDriveDescription` (two links, one plane).

    ``payload`` (kg) replaces the description's m_p when given.
    """

    task_rows = TASK_ROWS

    def __init__(self, desc: ParallelDriveDescription, payload: float | None = None):
        self.desc = desc
        l1, l2 = desc.links
        self.L1, self.L2 = l1.length, l2.length
        self.payload = float(desc.payload if payload is None else payload)
        if not (np.isfinite(self.payload) and self.payload >= 0.0):
            raise ValueError(f'{desc.name}: payload must be a mass >= 0 kg, got {payload!r}')
        mp = self.payload
        self.g0 = -float(desc.gravity[2])
        self.gravity_vector = np.asarray(desc.gravity, float)
        self.up = np.array([0.0, 0.0, 1.0])
        # eq. 3.2 without g: U = g0 (A1 sin th1 + A2 sin th2)
        self.A1 = l1.mass * l1.com + (l2.mass + mp) * l1.length
        self.A2 = l2.mass * l2.com + mp * l2.length
        # eq. 5.3 with the payload
        self.M11 = l1.inertia + l1.mass * l1.com ** 2 + (l2.mass + mp) * l1.length ** 2
        self.M22 = l2.inertia + l2.mass * l2.com ** 2 + mp * l2.length ** 2
        self.k12 = self.A2 * l1.length
        self.nq = 2
        self.limits = np.asarray(desc.torque_limits, float)
        self.joint_names = list(desc.joint_names)

    def with_payload(self, payload: float) -> 'ParallelDriveModel':
        """The same arm holding another payload m_p (kg) at its end point."""
        return ParallelDriveModel(self.desc, payload)

    # -- helpers --------------------------------------------------------------------------------
    def _postures(self, Q):
        Q = np.atleast_2d(np.asarray(Q, dtype=float))
        if Q.ndim != 2 or Q.shape[1] != 2:
            raise ValueError(f'{self.desc.name}: expected 2 joint positions per posture, '
                             f'got shape {Q.shape}')
        return Q

    def _rows_like(self, Q, X, what):
        X = np.atleast_2d(np.asarray(X, dtype=float))
        if X.shape != Q.shape:
            raise ValueError(f'{what} shape {X.shape} does not match positions {Q.shape}')
        return X

    # -- kinematics -----------------------------------------------------------------------------
    def end_position(self, Q) -> np.ndarray:
        """End-point position in the base frame, (N, 3), m (eq. 3.5; y = 0)."""
        Q = self._postures(Q)
        c, s = np.cos(Q), np.sin(Q)
        out = np.zeros((len(Q), 3))
        out[:, 0] = self.L1 * c[:, 0] + self.L2 * c[:, 1]
        out[:, 2] = self.L1 * s[:, 0] + self.L2 * s[:, 1]
        return out

    def jacobian(self, Q) -> np.ndarray:
        """End-point linear Jacobian, base frame, (N, 3, 2); row 1 (y) is 0 (eq. 4.12)."""
        Q = self._postures(Q)
        c, s = np.cos(Q), np.sin(Q)
        J = np.zeros((len(Q), 3, 2))
        J[:, 0, 0], J[:, 0, 1] = -self.L1 * s[:, 0], -self.L2 * s[:, 1]
        J[:, 2, 0], J[:, 2, 1] = self.L1 * c[:, 0], self.L2 * c[:, 1]
        return J

    def jdqd(self, Q, V) -> np.ndarray:
        """Jd qd: end-point acceleration at zero qdd, (N, 3)."""
        Q = self._postures(Q)
        V = self._rows_like(Q, V, 'velocity')
        c, s = np.cos(Q), np.sin(Q)
        w2 = V ** 2
        out = np.zeros((len(Q), 3))
        out[:, 0] = -self.L1 * c[:, 0] * w2[:, 0] - self.L2 * c[:, 1] * w2[:, 1]
        out[:, 2] = -self.L1 * s[:, 0] * w2[:, 0] - self.L2 * s[:, 1] * w2[:, 1]
        return out

    def inverse_kinematics(self, P) -> np.ndarray:
        """(theta_1, theta_2) of end-point positions P (N, 3) (or (N, 2) as (x, z)), (N, 2).

        The branch theta_2 <= theta_1 <= theta_2 + pi that Mahjoub studies (sec. 3.2); rows out
        of the work volume |L1 - L2| <= |p| <= L1 + L2 are NaN. With d = theta_1 - theta_2,
        |p|^2 = L1^2 + L2^2 + 2 L1 L2 cos d and p = Rot(theta_1) (L1 + L2 cos d, -L2 sin d).
        """
        P = np.atleast_2d(np.asarray(P, dtype=float))
        if P.shape[1] == 3:
            x, z = P[:, 0], P[:, 2]
        elif P.shape[1] == 2:
            x, z = P[:, 0], P[:, 1]
        else:
            raise ValueError(f'end-point positions: expected rows of 3 (x, y, z) or 2 (x, z) '
                             f'values, got shape {P.shape}')
        L1, L2 = self.L1, self.L2
        cd = (x ** 2 + z ** 2 - L1 ** 2 - L2 ** 2) / (2 * L1 * L2)
        bad = ~(np.abs(cd) <= 1.0)
        d = np.arccos(np.clip(cd, -1.0, 1.0))
        th1 = np.arctan2(z, x) + np.arctan2(L2 * np.sin(d), L1 + L2 * np.cos(d))
        Q = np.stack([th1, th1 - d], axis=1)
        Q[bad] = np.nan
        return Q

    def singularity_measure(self, Q) -> np.ndarray:
        """|sin(theta_1 - theta_2)| = |det J| / (L1 L2), 0 on the singularity circles, (N,)."""
        Q = self._postures(Q)
        return np.abs(np.sin(Q[:, 0] - Q[:, 1]))

    # -- statics and dynamics -------------------------------------------------------------------
    def potential_energy(self, Q) -> np.ndarray:
        """U = g0 (A1 sin theta_1 + A2 sin theta_2), J, relative to the shoulder (eq. 3.1)."""
        Q = self._postures(Q)
        return self.g0 * (self.A1 * np.sin(Q[:, 0]) + self.A2 * np.sin(Q[:, 1]))

    def gravity(self, Q) -> np.ndarray:
        """g(q) = dU/dq = g0 (A1 cos theta_1, A2 cos theta_2), the holding torque, (N, 2), N m."""
        Q = self._postures(Q)
        return self.g0 * np.stack([self.A1 * np.cos(Q[:, 0]), self.A2 * np.cos(Q[:, 1])], axis=1)

    def mass_matrix(self, Q) -> np.ndarray:
        """M(q), (N, 2, 2), kg m^2 (eq. 5.3 with the payload)."""
        Q = self._postures(Q)
        M = np.empty((len(Q), 2, 2))
        M[:, 0, 0] = self.M11
        M[:, 1, 1] = self.M22
        M[:, 0, 1] = M[:, 1, 0] = self.k12 * np.cos(Q[:, 0] - Q[:, 1])
        return M

    def velocity_terms(self, Q, V) -> np.ndarray:
        """c(q, qd) = A2 L1 sin(theta_1 - theta_2) (theta_2d^2, -theta_1d^2), (N, 2), N m."""
        Q = self._postures(Q)
        V = self._rows_like(Q, V, 'velocity')
        s = self.k12 * np.sin(Q[:, 0] - Q[:, 1])
        return np.stack([s * V[:, 1] ** 2, -s * V[:, 0] ** 2], axis=1)

    def terms(self, Q, V=None) -> DynamicTerms:
        """M, c + g, g, J and Jd qd for every posture (rows of Q, and of V when given)."""
        Q = self._postures(Q)
        g = self.gravity(Q)
        nle = g.copy()
        jdqd = np.zeros((len(Q), 3))
        if V is not None:
            V = self._rows_like(Q, V, 'velocity')
            nle = nle + self.velocity_terms(Q, V)
            jdqd = self.jdqd(Q, V)
        return DynamicTerms(M=self.mass_matrix(Q), nle=nle, g=g, J=self.jacobian(Q), jdqd=jdqd)

    def inverse_dynamics(self, Q, V, A) -> np.ndarray:
        """tau = M(q) qdd + c(q, qd) + g(q) for every row, (N, 2), N m."""
        Q = self._postures(Q)
        V, A = self._rows_like(Q, V, 'velocity'), self._rows_like(Q, A, 'acceleration')
        return (np.einsum('kij,kj->ki', self.mass_matrix(Q), A) + self.velocity_terms(Q, V)
                + self.gravity(Q))

    def forward_dynamics(self, Q, V, Tau) -> np.ndarray:
        """qdd with M(q) qdd + c(q, qd) + g(q) = tau for every row, (N, 2), rad/s^2."""
        Q = self._postures(Q)
        V, T = self._rows_like(Q, V, 'velocity'), self._rows_like(Q, Tau, 'torque')
        rhs = T - self.velocity_terms(Q, V) - self.gravity(Q)
        return np.linalg.solve(self.mass_matrix(Q), rhs[..., None])[..., 0]

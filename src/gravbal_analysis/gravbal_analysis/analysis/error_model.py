"""Kinematic errors: the modified D-H transform with beta and the corrected Jacobian (Cheng 2011
sec. 2.4, eqs. 33-49).

The error state is a (rows, 5) array Delta(theta, d, a, alpha, beta) per row of Table 2 as
printed (standard D-H, eq. 12; the data file's ``error_model.dh_table``). Two ways to use it:

* exact: ``perturbed_arm`` rebuilds the Pinocchio model with the perturbed rows, so that J, M and g
  are all re-evaluated. Links, counterweights and springs stay fixed to their joints. The model's
  joint frames are Craig frames (the data file's reading of Tables 3-4). The perturbed geometry
  is expressed in them through the constant transforms X_i from the standard frame i-1 to the
  Craig frame i: placement_i = X_{i-1}^-1 B_{i-1}(Delta) X_i Rz(dtheta_i), where
  B_k = Tz(d) Tx(a) Rx(alpha) Ry(beta) of row k (eq. 33 without its Rz(theta)).
* first order: ``first_order_jacobian`` is eqs. 39-47. The corrected frames are
  T^C_k = (I + sum_{j<=k} T_{j-1} dA_j T_{j-1}^-1) T_k with dA_j = sum_p D_p Delta p_j (eqs. 35-37),
  and J^C = J + dJ, where dJ_i = dz_{i-1} x (p_n - p_{i-1}) + z_{i-1} x (dp_n - dp_{i-1}).

Typos in the thesis's printed generators (eq. 36), checked by a test against finite differences:
the matrices printed as D_a and D_alpha are swapped. The printed "D_a" is a rotation about x_i
(it is D_alpha), and the printed "D_alpha" is a translation along x_i (it is D_a). In D_beta the
(1, 4) entry is printed -a S(theta) S(alpha) - d C(theta) C(alpha). The derivative, and eq. 37's
own expansion, give +a S(theta) S(alpha) - d C(theta) C(alpha).
"""
from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..core.memo import ObjectCache
from ..core.vec3 import cross
from ..models.serial_arm import ArmModel

__all__ = ['PARAMETERS', 'nominal_rows', 'dh_transform', 'generators', 'std_chain',
           'perturbed_placements', 'perturbed_arm', 'dh_jacobian', 'first_order_jacobian']

PARAMETERS = ('theta', 'd', 'a', 'alpha', 'beta')


def nominal_rows(desc) -> np.ndarray:
    """Table 2 rows as (theta offset, d, a, alpha, beta), (rows, 5)."""
    table = desc.error_model['dh_table']
    return np.array([[0.0, float(r['d']), float(r['a']), np.radians(float(r['alpha_deg'])), 0.0]
                     for r in table])


def _rz(t):
    c, s = np.cos(t), np.sin(t)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])


def _rx(t):
    c, s = np.cos(t), np.sin(t)
    return np.array([[1.0, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1]])


def _ry(t):
    c, s = np.cos(t), np.sin(t)
    return np.array([[c, 0, s, 0], [0, 1.0, 0, 0], [-s, 0, c, 0], [0, 0, 0, 1]])


def _tr(x=0.0, y=0.0, z=0.0):
    T = np.eye(4)
    T[:3, 3] = (x, y, z)
    return T


# generator of each factor in its own frame: d/dp factor(p) = E factor(p)
_E = {
    'theta': np.array([[0, -1.0, 0, 0], [1, 0, 0, 0], [0, 0, 0, 0], [0, 0, 0, 0]]),
    'd': np.array([[0, 0, 0, 0], [0, 0, 0, 0], [0, 0, 0, 1.0], [0, 0, 0, 0]]),
    'a': np.array([[0, 0, 0, 1.0], [0, 0, 0, 0], [0, 0, 0, 0], [0, 0, 0, 0]]),
    'alpha': np.array([[0, 0, 0, 0], [0, 0, -1.0, 0], [0, 1, 0, 0], [0, 0, 0, 0]]),
    'beta': np.array([[0, 0, 1.0, 0], [0, 0, 0, 0], [-1, 0, 0, 0], [0, 0, 0, 0]]),
}


def _factors(theta, d, a, alpha, beta):
    return [_rz(theta), _tr(z=d), _tr(x=a), _rx(alpha), _ry(beta)]


def dh_transform(theta, d, a, alpha, beta=0.0) -> np.ndarray:
    """Eq. 33: A' = Rz(theta) Tz(d) Tx(a) Rx(alpha) Ry(beta)."""
    out = np.eye(4)
    for f in _factors(theta, d, a, alpha, beta):
        out = out @ f
    return out


def generators(theta, d, a, alpha, beta=0.0) -> dict:
    """D_p of eq. 35-36 with dA/dp = D_p A: the factor's generator moved to the frame i-1."""
    fac = _factors(theta, d, a, alpha, beta)
    out = {}
    prefix = np.eye(4)
    for name, f in zip(PARAMETERS, fac):
        out[name] = prefix @ _E[name] @ np.linalg.inv(prefix)
        prefix = prefix @ f
    return out


def std_chain(rows, q_full) -> list:
    """Frames T_0 = I, T_k = T_{k-1} A_k(q_k + theta_k, ...) of the standard D-H chain."""
    T = [np.eye(4)]
    for row, q in zip(rows, q_full):
        T.append(T[-1] @ dh_transform(q + row[0], *row[1:]))
    return T


def _q_full(rows, q):
    q = np.asarray(q, float)
    return np.concatenate([q, np.zeros(len(rows) - len(q))])


def _craig_offsets(arm: ArmModel, rows) -> tuple:
    """X_1..X_n (joint frames) and X_end: standard frame -> Craig frame, constant (checked).

    They depend only on the nominal arm and the rows: computed once per (arm, rows)."""
    rows = np.asarray(rows, float)
    return _OFFSETS.get(arm, (rows.shape, rows.tobytes()), lambda: _craig_offsets_of(arm, rows))


_OFFSETS = ObjectCache(4)


def _craig_offsets_of(arm: ArmModel, rows) -> list:
    m, d = arm.model, arm.model.createData()
    q0 = np.zeros(arm.nq)
    pin.framesForwardKinematics(m, d, q0)
    T = std_chain(rows, _q_full(rows, q0))
    X = []
    for i in range(1, arm.nq + 1):
        Xi = np.linalg.inv(T[i - 1]) @ d.oMi[i].homogeneous
        if not (np.allclose(Xi[:3, 2], [0, 0, 1], atol=1e-9)
                and np.allclose(Xi[:2, 3], 0, atol=1e-9)):
            raise ValueError(f'Table 2 row {i} and the model disagree on joint {i}\'s axis')
        X.append(Xi)
    X.append(np.linalg.inv(T[len(rows)]) @ d.oMf[arm.end_frame].homogeneous)
    for x in X:
        x.flags.writeable = False        # shared by every later call (_OFFSETS)
    return tuple(X)


def perturbed_placements(arm: ArmModel, errors) -> tuple:
    """Joint placements and end placement of the arm whose Table 2 rows carry ``errors``."""
    nominal = arm if arm.placements is None else arm.with_placements(None)
    rows = nominal_rows(arm.desc)
    errors = np.asarray(errors, float)
    if errors.shape != rows.shape:
        raise ValueError(f'error state must be {rows.shape} (rows x {PARAMETERS}), '
                         f'got {errors.shape}')
    X = _craig_offsets(nominal, rows)
    P = rows + errors

    def B(k):      # row k without its Rz(theta)
        return dh_transform(0.0, *P[k][1:])

    n = arm.nq
    joints = []
    for i in range(n):             # joint i+1
        left = np.eye(4) if i == 0 else np.linalg.inv(X[i - 1]) @ B(i - 1)
        joints.append(pin.SE3(left @ X[i] @ _rz(P[i][0])))
    end = np.linalg.inv(X[n - 1]) @ B(n - 1)
    for k in range(n, len(rows)):  # fixed rows after the last joint (theta_k = 0 + error)
        end = end @ _rz(P[k][0]) @ B(k)
    end = end @ X[n]
    return joints, pin.SE3(end)


def perturbed_arm(arm: ArmModel, errors) -> ArmModel:
    """The same arm and masses, its kinematic parameters carrying ``errors`` (exact method)."""
    return arm.with_placements(perturbed_placements(arm, errors))


def _frames(rows, Q):
    """Standard-chain frames for all postures: (N, rows+1, 4, 4)."""
    return np.array([std_chain(rows, _q_full(rows, q)) for q in Q])


def dh_jacobian(desc, Q) -> np.ndarray:
    """Eqs. 15-17 on Table 2's chain: linear Jacobian of the end point, (N, 3, n)."""
    rows = nominal_rows(desc)
    Q = np.atleast_2d(np.asarray(Q, float))
    T = _frames(rows, Q)
    n = Q.shape[1]
    z = T[:, :n, :3, 2]
    r = T[:, -1:, :3, 3] - T[:, :n, :3, 3]
    return np.transpose(cross(z, r), (0, 2, 1))


def first_order_jacobian(desc, Q, errors) -> np.ndarray:
    """Eqs. 39-47: J^C = J + dJ, first order in ``errors``, (N, 3, n)."""
    rows = nominal_rows(desc)
    errors = np.asarray(errors, float)
    Q = np.atleast_2d(np.asarray(Q, float))
    N, n = Q.shape
    T = _frames(rows, Q)                                  # (N, K+1, 4, 4)
    K = len(rows)
    Tinv = np.linalg.inv(T)
    delta = np.zeros((N, 4, 4))                           # running sum of T_{j-1} dA_j T_{j-1}^-1
    dT = np.zeros_like(T)
    for j in range(1, K + 1):
        row = rows[j - 1]
        for k in range(N):
            theta = (Q[k, j - 1] if j - 1 < n else 0.0) + row[0]
            D = generators(theta, *row[1:])
            dA = sum(D[p] * errors[j - 1, i] for i, p in enumerate(PARAMETERS))
            delta[k] += T[k, j - 1] @ dA @ Tinv[k, j - 1]
        dT[:, j] = delta @ T[:, j]
    z = T[:, :n, :3, 2]
    dz = dT[:, :n, :3, 2]
    r = T[:, -1:, :3, 3] - T[:, :n, :3, 3]
    dr = dT[:, -1:, :3, 3] - dT[:, :n, :3, 3]
    J = cross(z, r) + cross(dz, r) + cross(z, dr)
    return np.transpose(J, (0, 2, 1))

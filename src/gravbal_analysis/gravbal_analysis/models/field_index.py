"""Generalized gravitational field of a parallel-drive arm and its field indices (Mahjoub 1990).

The arm of Fig. 3.4 (models/parallel_drive.py): absolute link angles theta_1, theta_2 from the
horizontal, lengths L1, L2, masses m1, m2, centres h1, h2 along the links, payload m_p at the end.

* Potential (eqs. 3.1-3.2): U = g0 (A1 sin theta_1 + A2 sin theta_2),
  A1 = m1 h1 + (m2 + m_p) L1, A2 = m2 h2 + m_p L2. Here A1, A2 are in kg m (the thesis folds
  g into them); U_max = A1 + A2 (both links vertical, for A1, A2 >= 0).
* Normalised potential (eqs. 3.3-3.4): u = a1 sin theta_1 + a2 sin theta_2,
  a_i = A_i / (A1 + A2); in Cartesian coordinates eq. 3.6.
* Local field index (eq. 6.1, printed "a1/L1 a2/L2", read as the ratio
  phi_l = (a1 / L1) / (a2 / L2): the only reading that gives eq. 6.3 from eq. 3.7 and eq. 6.5
  from eq. 6.4); in the physical parameters eq. 6.2. phi_l = 0: A1 = 0 (tau_1 = 0 everywhere,
  sec. 6.3); phi_l = 1: flat field (sec. 6.4, eq. 6.6); phi_l = inf: A2 = 0 (tau_2 = 0, sec. 6.6).
* Global field index (eq. 6.4): phi_g = (a1 - a2) / (a1 + a2) = a1 - a2, the level u_dis of the
  first equipotential line that touches the inner singularity circle (at its lowest point,
  theta_1 = pi/2, theta_2 = -pi/2); from phi_l, eq. 6.5.
* Slope of the equipotential lines in Cartesian space (eq. 6.3):
  dz/dx = (1 - phi_l) / (phi_l tan theta_2 - tan theta_1).
* Flat field (eq. 6.7): m2 / m1 = (h1 / L1) / (h2 / L2 - 1), independent of the payload; then
  W = (0, 0, -g0 A2 / L2) = (0, 0, -g0 (m2 h2 / L2 + m_p)) everywhere (eq. 6.9; the printed
  eq. 6.10, -(L2/L1 m2 + m_p) g, has L2/L1 where h2/L2 belongs).
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ['potential_coefficients', 'normalized_coefficients', 'local_field_index',
           'local_field_index_from_masses', 'global_field_index', 'global_from_local',
           'flat_field_mass_ratio', 'normalized_potential', 'normalized_potential_xz',
           'equipotential_slope', 'field_indices']


def potential_coefficients(m1, m2, h1, h2, L1, L2, mp=0.0):
    """(A1, A2), kg m: eq. 3.2 over g, U = g0 (A1 sin theta_1 + A2 sin theta_2)."""
    return m1 * h1 + (m2 + mp) * L1, m2 * h2 + mp * L2


def normalized_coefficients(A1, A2):
    """(a1, a2) = (A1, A2) / (A1 + A2) (eq. 3.4); NaN if A1 + A2 = 0."""
    s = A1 + A2
    if s == 0:
        return math.nan, math.nan
    return A1 / s, A2 / s


def local_field_index(A1, A2, L1, L2):
    """phi_l = (a1 / L1) / (a2 / L2) = A1 L2 / (A2 L1) (eq. 6.1), dimensionless.

    +-inf when A2 = 0 (the sign of A1; sec. 6.6), NaN when A1 = A2 = 0.
    """
    if A2 == 0:
        return math.copysign(math.inf, A1) if A1 != 0 else math.nan
    return (A1 * L2) / (A2 * L1)


def local_field_index_from_masses(m1, m2, h1, h2, L1, L2, mp=0.0):
    """Eq. 6.2: (m2/m1 + h1/L1 + mp/m1) / (m2/m1 h2/L2 + mp/m1), dimensionless (m1 > 0)."""
    den = m2 / m1 * h2 / L2 + mp / m1
    num = m2 / m1 + h1 / L1 + mp / m1
    if den == 0:
        return math.copysign(math.inf, num) if num != 0 else math.nan
    return num / den


def global_field_index(A1, A2):
    """phi_g = (a1 - a2) / (a1 + a2) = (A1 - A2) / (A1 + A2) (eq. 6.4), in [-1, 1] for A_i >= 0."""
    s = A1 + A2
    if s == 0:
        return math.nan
    return (A1 - A2) / s


def global_from_local(phi_l, L1, L2):
    """Eq. 6.5: phi_g = (phi_l - L2/L1) / (phi_l + L2/L1); 1 for phi_l = inf."""
    if math.isinf(phi_l):
        return 1.0
    return (phi_l - L2 / L1) / (phi_l + L2 / L1)


def flat_field_mass_ratio(h1, h2, L1, L2):
    """m2 / m1 that makes the field flat (eq. 6.7; phi_l = 1 for any payload)."""
    return (h1 / L1) / (h2 / L2 - 1.0)


def normalized_potential(Q, a1, a2):
    """u = a1 sin theta_1 + a2 sin theta_2 (eq. 3.3) for postures Q (N, 2)."""
    Q = np.atleast_2d(np.asarray(Q, float))
    return a1 * np.sin(Q[:, 0]) + a2 * np.sin(Q[:, 1])


def normalized_potential_xz(P, a1, a2, L1, L2):
    """u(x1, x2) in Cartesian coordinates (eq. 3.6), branch theta_2 <= theta_1, for P (N, 2).

    x1 = x (horizontal), x2 = z (up); r = (x1^2 + x2^2 + L1^2 - L2^2) / (2 L1) is the end
    point's projection on the lower arm, p . e1 = r; NaN outside the work volume.
    """
    P = np.atleast_2d(np.asarray(P, float))
    x1, x2 = P[:, 0], P[:, 1]
    rho2 = x1 ** 2 + x2 ** 2
    r = (rho2 + L1 ** 2 - L2 ** 2) / (2 * L1)
    with np.errstate(invalid='ignore'):
        root = np.sqrt(rho2 - r ** 2)
    return a2 / L2 * x2 + (a1 - L1 / L2 * a2) * (r * x2 + x1 * root) / rho2


def equipotential_slope(Q, phi_l):
    """dz/dx of the equipotential line through each posture (eq. 6.3), Q (N, 2)."""
    Q = np.atleast_2d(np.asarray(Q, float))
    return (1.0 - phi_l) / (phi_l * np.tan(Q[:, 1]) - np.tan(Q[:, 0]))


def field_indices(model) -> dict:
    """Local and global field index of a ParallelDriveModel (its links and payload).

    Returns {'local_field_index', 'global_field_index', 'A1', 'A2'} (indices dimensionless,
    A_i in kg m).
    """
    A1, A2 = model.A1, model.A2
    return {'local_field_index': local_field_index(A1, A2, model.L1, model.L2),
            'global_field_index': global_field_index(A1, A2), 'A1': A1, 'A2': A2}

"""The auxiliary parallelogram approach (Cheng 2011 sec. 2.1.2.3, eqs. 9-11; eqs. 55-57; Table 6).

Each balanced link i carries, through an auxiliary parallelogram, a vertical auxiliary link of
height lp_i standing on joint i; a zero-free-length spring of stiffness k_i joins its top to the
point at lc_i along link i. Its energy is

    V_i = k_i / 2 |lc_i w_i - lp_i z|^2 = k_i / 2 (lc_i^2 + lp_i^2) - k_i lc_i lp_i (z . w_i)

with w_i the world direction of the attachment (link i's frame times a fixed in-plane unit u_i)
and z the upward vertical (the parallelogram keeps the auxiliary link vertical). The
generalised force it supplies at joint j <= i is

    tau_j = -dV_i/dq_j = k_i lc_i lp_i z . (a_j x w_i),    a_j = world axis of joint j.

Balance needs k_i lc_i lp_i u_i = g S_i (S_i the in-plane first moment of link i alone plus the
links it carries lumped at the next joint), i.e. eqs. 9-10 with the products m l c written as
S_i. Auxiliary links are massless (thesis sec. 5, item 5), so M is unchanged (eq. 56 with
m_p = m_h = 0): no inertia is added to the model.

Two designs (docs/DESIGNS.md): physical, k_i = g |S_i| / (lp_i lc_i) with u_i along S_i, which
keeps gravity plus spring energy constant (tested); thesis, Table 6's printed k_i with u_i on
the link's line. Eqs. 9-10 give the printed 1074.34 and 220.42 N/m only with the thesis's
reading of Table 4 (r_z as along-link centre distances).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..models.serial_arm import ArmModel, dh_placement
from .counterweight import link_direction

__all__ = ['Spring', 'spring_torque', 'spring_energy', 'physical_springs', 'thesis_springs',
           'eq9_eq10_stiffness', 'own_first_moment']


@dataclass(frozen=True)
class Spring:
    joint: str
    stiffness: float           # N/m
    lp: float                  # m
    lc: float                  # m
    direction: tuple           # unit vector in the joint's frame (x, y, 0)


def attachment_directions(arm: ArmModel, springs, Q):
    """World direction w_i of each spring's attachment and the joint axes, from one FK pass."""
    R = arm.joint_rotations(Q)                                   # (N, n, 3, 3)
    for s in springs:
        k = arm.joint_ids[s.joint] - 1
        yield s, R[:, k] @ np.asarray(s.direction, float), R[:, :k + 1, :, 2]


def spring_torque(arm: ArmModel, springs, Q) -> np.ndarray:
    """Generalised force (N m) the springs supply at every joint, (N, n)."""
    Q = np.atleast_2d(np.asarray(Q, float))
    out = np.zeros((len(Q), arm.nq))
    for s, w, axes in attachment_directions(arm, springs, Q):
        # z . (a_j x w) = a_j . (w x z); as rows, w x z = w [z]_x (much faster than np.cross
        # for the single states of the live balancer)
        z = arm.up
        wxz = w @ np.array([[0.0, -z[2], z[1]], [z[2], 0.0, -z[0]], [-z[1], z[0], 0.0]])
        out[:, :axes.shape[1]] += s.stiffness * s.lc * s.lp * np.einsum('kjc,kc->kj', axes, wxz)
    return out


def spring_energy(arm: ArmModel, springs, Q) -> np.ndarray:
    """Elastic energy (J) of the springs, (N,), from the attachment and auxiliary-link points."""
    Q = np.atleast_2d(np.asarray(Q, float))
    out = np.zeros(len(Q))
    for s, w, _ in attachment_directions(arm, springs, Q):
        d = s.lc * w - s.lp * arm.up
        out += 0.5 * s.stiffness * np.einsum('kc,kc->k', d, d)
    return out


def own_first_moment(arm: ArmModel, joint: str) -> np.ndarray:
    """In-plane first moment of link ``joint`` alone with its distal links lumped at the next joint.

    Subtree moment minus the child's subtree moment about the child joint (rotated into this
    frame at q = 0). Returns (x, y, 0) in kg m.
    """
    _, S = arm.subtree_first_moment(joint)
    names = arm.desc.joint_names
    i = names.index(joint)
    if i + 1 < len(names):
        child = arm.desc.joints[i + 1]
        _, Sc = arm.subtree_first_moment(child.name)
        S = S - dh_placement(child.alpha_prev, child.a_prev, child.d).rotation @ Sc
    return np.array([S[0], S[1], 0.0])


def physical_springs(arm: ArmModel, joints, lp, lc):
    """Springs that keep gravity plus elastic energy constant: k_i = g |S_i| / (lp_i lc_i)."""
    g = float(np.linalg.norm(arm.desc.gravity))
    springs = []
    for j, p, c in zip(joints, lp, lc):
        S = own_first_moment(arm, j)
        n = np.linalg.norm(S)
        springs.append(Spring(j, g * n / (p * c), float(p), float(c), tuple(S / n)))
    return springs


def thesis_springs(arm: ArmModel, joints, lp, lc, stiffness):
    """Table 6: the printed stiffnesses, attachment on the link's line."""
    return [Spring(j, float(k), float(p), float(c), tuple(link_direction(arm, j)))
            for j, p, c, k in zip(joints, lp, lc, stiffness)]


def eq9_eq10_stiffness(masses, moments, lengths, lp, lc, g):
    """Cheng eqs. (9)-(10) (eq. 11 with massless auxiliary links).

    k_i = (m_i l_ic + l_i sum_{j>i} m_j) g / (lp_i lc_i), ``moments[i]`` = m_i l_ic.
    """
    n = len(masses)
    return [(moments[i] + lengths[i] * sum(masses[i + 1:])) * g / (lp[i] * lc[i])
            for i in range(n)]

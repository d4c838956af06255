"""The counterweight approach (Cheng 2011 sec. 2.1.1, eqs. 1-3; inertia eqs. 52-53; Table 5).

A point counterweight on each balanced link moves the centre of mass of that link and of
everything it carries onto the joint axis, from the last link to the first (eq. 3). The balanced
inertia (eqs. 52-53) is not written by hand: the counterweights are point masses of the
Pinocchio model, whose CRBA gives M_cw (eq. 54). For a point mass cm at distance wc with
cm wc = m c this is exactly eq. 52's I + (1 + m/cm) m c^2 (tested).

Two designs (see docs/DESIGNS.md):

* physical: sized from the model so that it really balances. The counterweight of link i sits at
  the distance wc_i of Table 5 from joint axis i, diametrically opposite the in-plane first moment
  S_i of the link and what it carries (so it also cancels the small off-line centre offsets of
  Table 4's r_x / r_y), with mass |S_i| / wc_i.
* thesis: Table 5's printed masses at wc_i behind the joint on the link's line, and the
  balanced arm's gravity taken as zero, as the thesis does. Eq. 3 with the thesis's reading of
  its tables reproduces the printed forearm mass 18.45 kg but gives 72.69 kg, not the printed
  70.62 kg, for the upper arm; both numbers are reported.
"""
from __future__ import annotations

import numpy as np

from ..models.serial_arm import ArmModel, ExtraMass, dh_placement

__all__ = ['physical_counterweights', 'thesis_counterweights', 'eq3_counterweight_masses',
           'link_direction']


def link_direction(arm: ArmModel, joint: str) -> np.ndarray:
    """Unit vector, in joint's frame and plane, from joint ``joint`` to the next joint (or end point)."""
    names = arm.desc.joint_names
    i = names.index(joint)
    if i + 1 < len(names):
        nxt = arm.desc.joints[i + 1]
        p = dh_placement(nxt.alpha_prev, nxt.a_prev, nxt.d).translation
    elif arm.end_parent == arm.joint_ids[joint]:
        p = arm.end_placement.translation
    else:
        raise ValueError(f'{joint} carries neither a joint nor the end point')
    v = np.array([p[0], p[1], 0.0])
    return v / np.linalg.norm(v)


def physical_counterweights(arm: ArmModel, joints, distances):
    """Point counterweights that put each subtree's centre of mass on its joint axis (eq. 3).

    Sized from the last joint to the first, each including the ones already placed distally.
    Returns the list of ExtraMass.
    """
    placed = []
    for joint, wc in reversed(list(zip(joints, distances))):
        model = arm.with_masses(placed)
        _, S = model.subtree_first_moment(joint)
        S = np.array([S[0], S[1], 0.0])
        norm = np.linalg.norm(S)
        if norm == 0.0:
            continue
        placed.append(ExtraMass(joint, norm / wc, tuple(-wc * S / norm)))
    return list(reversed(placed))


def thesis_counterweights(arm: ArmModel, joints, distances, masses):
    """Table 5: the printed masses, at wc behind each joint on the link's line."""
    return [ExtraMass(j, float(m), tuple(-wc * link_direction(arm, j)))
            for j, wc, m in zip(joints, distances, masses)]


def eq3_counterweight_masses(masses, moments, lengths, distances):
    """Cheng eq. (3): cm_i = (m_i c_i + l_i sum_{j>i} (cm_j + m_j)) / wc_i.

    ``moments[i]`` is m_i c_i (any payload the link carries lumped in), ``lengths[i]`` l_i.
    """
    n = len(masses)
    cm = [0.0] * n
    for i in reversed(range(n)):
        distal = sum(cm[j] + masses[j] for j in range(i + 1, n))
        cm[i] = (moments[i] + lengths[i] * distal) / distances[i]
    return cm

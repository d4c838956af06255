"""Joint wear (Archard, Cheng 2011 eq. 58) and the joint normal forces that drive it.

Archard: H / S = K p. The wear depth H is proportional to the sliding distance S and the contact
pressure p. Every design runs the same duty (same S) with the same joints (same K and area), so
a design's wear rate is the unbalanced arm's rate times the ratio of the normal forces its joints
carry (sec. 5). Calibration: the unbalanced arm's wearing links lose allowable_fraction (1/1000)
of their length over the horizon (12 years), linearly in time. For a2 = 0.4318 m that is
3.60e-5 m per year (Table 1 prints 3.58e-5, i.e. 0.43 mm / 12).

Joint normal force model (documented in docs/service_life.md):
* weights: the joint carries the weight of everything from it on, counterweights included. With
  the thesis's counterweights this gives (23.45 + 70.62 + 18.45) / 23.45 = 4.80 at the shoulder
  and (6.05 + 18.45) / 6.05 = 4.05 at the elbow, which are Table 1's ratios.
* the mechanism's elements (:meth:`mechanisms.element.Element.joint_forces`) may load the pin
  beyond the weight, and the pin carries what every element of the design adds (a design mixed
  per joint has several): the springs (parallelograms) pull link i towards the top of the
  vertical auxiliary link standing on joint i, so the joint's pin carries |W + F_s| from the
  link and |F_s| from the auxiliary link, averaged over the analysis region.
"""
from __future__ import annotations

import numpy as np

from ..mechanisms.balancer import BalancedArm

__all__ = ['joint_normal_force', 'wear_ratio', 'length_error']


def joint_normal_force(bal: BalancedArm, Q, joint: str) -> np.ndarray:
    """Normal force (N) on joint ``joint`` for every standing posture, (N,): |W + sum F_e| +
    sum P_e over the design's elements that load the pin (``Element.joint_forces``), W the
    weight of the subtree the joint carries (the elements' masses included)."""
    Q = np.atleast_2d(np.asarray(Q, float))
    arm = bal.arm
    mass, _ = arm.subtree_first_moment(joint)
    W = mass * np.asarray(arm.desc.gravity, float)            # weight of the subtree
    F, P = None, None
    for e in bal.design.elements:                             # every element loading the pin
        f = e.joint_forces(arm, Q, joint)
        if f is not None:
            F = f[0] if F is None else F + f[0]
            P = f[1] if P is None else P + f[1]
    if F is None:
        return np.full(len(Q), np.linalg.norm(W))
    return np.linalg.norm(W[None, :] + F, axis=1) + P


def wear_ratio(bal: BalancedArm, unbalanced: BalancedArm, Q, joint: str) -> float:
    """Mean normal force of the balanced arm's joint over that of the unbalanced arm."""
    return float(np.mean(joint_normal_force(bal, Q, joint))
                 / np.mean(joint_normal_force(unbalanced, Q, joint)))


def length_error(t, link_length: float, ratio: float = 1.0, allowable_fraction: float = 1e-3,
                 horizon_years: float = 12.0):
    """Length error (m) of a wearing link after t years (linear Archard wear)."""
    t = np.asarray(t, float)
    return ratio * allowable_fraction * link_length * t / horizon_years

"""Which joints of a serial arm a mechanism balances, and why from the tip inward.

Hou, DeSilva and Wright 1980 (sec. 4a, "gravitational force compensation") write the static
torque of each joint from the masses it carries; with the counterweight condition c_3 = 0 the
forearm no longer loads the joints before it, which decouples the arm. Generalised: gravity on
everything joint k carries (its distal subtree, centre of mass c_k, mass m_k) gives joint k the
torque a_k . ((c_k - o_k) x m_k g). It vanishes in every posture exactly when c_k lies on the
axis a_k in every posture, and a mechanism fitted to link k can put it there only if c_k is
fixed in link k, i.e. when every joint distal to k already holds its own subtree's centre of
mass on its axis. So the joints are balanced from the tip inward (Cheng 2011 eq. 3 and eqs.
9-11 are this recursion for a planar arm), and a joint whose distal subtree moves with an
unbalanced joint cannot be balanced exactly.

The balanced joints are the description's ``balancing.joints`` when given (exactly those; the
ones that cannot be balanced are reported). By default they are the revolute joints whose axes
are horizontal in the zero posture and that carry mass (``candidate_joints``), closed towards
the tip: a joint distal to one of them whose subtree would otherwise move off its axis is
balanced too (reported as such).
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ['ON_AXIS', 'HORIZONTAL', 'candidate_joints', 'requested_joints', 'per_joint',
           'proximal_requested']

#: kg m: a first moment across a joint axis below this is zero (torque below ~1e-8 N m)
ON_AXIS = 1e-9
#: |axis . up| below this: the axis is horizontal (1e-3 rad; URDFs round pi/2 to 1.5708)
HORIZONTAL = 1e-3


def candidate_joints(arm) -> list:
    """Revolute joints whose axes are horizontal at q = 0 and whose subtrees have mass."""
    R = arm.joint_rotations(np.zeros((1, arm.nq)))
    axes = arm.joint_axes(None, R)[0]
    out = []
    for k, name in enumerate(arm.joint_names):
        if arm.joint_kinds[k] != 'revolute':
            continue
        if abs(axes[k] @ arm.up) < HORIZONTAL and arm.subtree_first_moment(name)[0] > 0.0:
            out.append(name)
    return out


def requested_joints(arm) -> tuple:
    """(joints in chain order, explicit): the description's balancing.joints, or the
    candidates."""
    given = (arm.desc.balancing or {}).get('joints')
    if given:
        unknown = [j for j in given if j not in arm.joint_ids]
        if unknown:
            raise ValueError(f'{arm.desc.name}: balancing.joints {unknown} are not joints of the '
                             f'arm ({", ".join(arm.joint_names)})')
        return [j for j in arm.joint_names if j in given], True
    return candidate_joints(arm), False


def proximal_requested(arm, joints) -> list:
    """For every joint, whether one of ``joints`` lies before it on the chain."""
    want = set(joints)
    return [any(n in want for n in arm.joint_names[:k]) for k in range(arm.nq)]


def per_joint(arm, spec, default: float, what: str):
    """The value of a sizing parameter (m) for each joint, as a function of the joint name.

    ``spec``: empty (``default`` for every joint), a number (for every joint), a list (one per
    joint of the description's balancing.joints, in its order) or {joint: value}."""
    name = arm.desc.name
    given = list((arm.desc.balancing or {}).get('joints') or [])
    out = {}
    if spec is None or (isinstance(spec, (list, tuple)) and not spec):
        pass
    elif isinstance(spec, dict):
        out = {str(k): float(v) for k, v in spec.items()}
    elif isinstance(spec, (list, tuple)):
        if len(spec) == 1:
            default = float(spec[0])
        elif not given or len(spec) != len(given):
            raise ValueError(f'{name}: {what} needs one number, {{joint: value}}, or one value '
                             f'per joint of balancing.joints ({len(given)}), got {list(spec)}')
        else:
            out = {j: float(v) for j, v in zip(given, spec)}
    else:
        default = float(spec)
    for v in list(out.values()) + [default]:
        if not (math.isfinite(v) and v > 0):
            raise ValueError(f'{name}: {what} must be positive numbers (m), got {spec!r}')
    return lambda joint: out.get(joint, default)

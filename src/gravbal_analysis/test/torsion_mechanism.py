"""A torsion spring mechanism that exists only in the tests (not a test module): at the last
joint the description balances (the PUMA's elbow), generalised force tau_j = -k (q_j - q0),
energy k/2 (q_j - q0)^2, sized as k = -dg_j/dq_j at q_j = q0 (the other joints at 0). Used by
test_mechanism_registry.py (registered in a fixture) and, through ``torsion_plugin``, by the
workspace test test/test_custom_mechanism.py (a node's ``mechanism_modules``)."""
from __future__ import annotations

import numpy as np

from gravbal_analysis.mechanisms.balancer import BalancerDesign
from gravbal_analysis.mechanisms.element import Element, Force, Mechanism, SweepParameter

NAME = 'torsion_spring'


class _TorsionForce(Force):
    def __init__(self, index, k, q0, n):
        self.index, self.k, self.q0, self.n = index, k, q0, n

    def __call__(self, Q, R=None):
        Q = np.atleast_2d(Q)
        out = np.zeros((len(Q), self.n))
        out[:, self.index] = -self.k * (Q[:, self.index] - self.q0)
        return out


class TorsionSpring(Element):
    mechanism = NAME

    def __init__(self, joint, k, q0):
        self.joints, self.k, self.q0 = (joint,), k, q0

    def prepare(self, arm):
        return _TorsionForce(arm.joint_ids[self.joints[0]] - 1, self.k, self.q0, arm.nq)

    def potential_energy(self, arm, Q):
        q = np.atleast_2d(Q)[:, arm.joint_ids[self.joints[0]] - 1]
        return 0.5 * self.k * (q - self.q0) ** 2


def _slope(arm, joint, q0, h=1e-5):
    """dg_j/dq_j at q_j = q0 (others 0) by central differences of the arm's gravity."""
    j = arm.joint_ids[joint] - 1
    q = np.zeros((2, arm.nq))
    q[:, j] = q0 + h, q0 - h
    g = arm.gravity(q)[:, j]
    return (g[0] - g[1]) / (2 * h)


class TorsionMechanism(Mechanism):
    """On the last joint the description balances (the PUMA's elbow), q0 = 2.4 rad."""

    name = NAME
    designs = ('physical',)
    Q0 = 2.4

    @classmethod
    def _joint(cls, arm):
        joints = (arm.desc.balancing or {}).get('joints') or arm.joint_names[1:]
        return list(joints)[-1]

    @classmethod
    def _design(cls, arm, prefix, fraction=1.0, q0=None):
        joint, q0 = cls._joint(arm), cls.Q0 if q0 is None else q0
        k = -fraction * _slope(arm, joint, q0)
        return BalancerDesign(NAME, 'physical', elements=(TorsionSpring(joint, k, q0),),
                              parameters=((f'{prefix}.torsion_stiffness_1', k, 'N m/rad'),
                                          (f'{prefix}.torsion_rest_angle_1', q0, 'rad')),
                              balanced_joints=(joint,))

    @classmethod
    def design(cls, arm, design='physical'):
        return cls._design(arm, 'physical')

    @classmethod
    def sweep_parameters(cls, arm, balanced_joints):
        return [SweepParameter('stiffness_fraction_1', 1.0, '1', 0.0, 1.0, 3, 'fraction of k'),
                SweepParameter('rest_angle_1', cls.Q0, 'rad', cls.Q0, cls.Q0, 1, 'q0')]

    @classmethod
    def variant(cls, arm, balanced_joints, values):
        return cls._design(arm, 'sweep', values.get('stiffness_fraction_1', 1.0),
                           values.get('rest_angle_1'))

"""The dynamic terms every robot model gives for a batch of postures (Cheng 2011 eqs. 18-22).

With tau = M(q) qdd + c(q, qd) + g(q) (eq. 20) and the end point's acceleration
xdd = J(q) qdd + Jd(q, qd) qd (eq. 19), these five arrays are all the acceleration radius, the
balancers and the live nodes need from a model, whatever the robot (serial arm, Delta, ...).
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

__all__ = ['DynamicTerms']


@dataclass
class DynamicTerms:
    """Per-posture terms of Cheng eq. (20)/(22), stacked over N postures."""

    M: np.ndarray              # (N, n, n) joint-space inertia
    nle: np.ndarray            # (N, n) c(q, qd) + g(q): the torque at zero qdd
    g: np.ndarray              # (N, n) g(q): the torque that holds the robot standing still
    J: np.ndarray              # (N, 3, n) end-point linear Jacobian, base frame
    jdqd: np.ndarray           # (N, 3) Jd qd, end-point acceleration at zero qdd

    def with_static(self, static) -> 'DynamicTerms':
        """The same terms with another standing torque (a balancer's residual replacing g):
        nle keeps its velocity part c(q, qd)."""
        static = np.asarray(static, float)
        if type(self) is not DynamicTerms:
            return replace(self, nle=self.nle - self.g + static, g=static)
        # ``replace``'s result, built directly (it calls __init__ with every field)
        return DynamicTerms(M=self.M, nle=self.nle - self.g + static, g=static, J=self.J,
                            jdqd=self.jdqd)

"""Serial arms described in Craig's modified D-H form (data/puma560.yaml): the Pinocchio model of
:mod:`models.serial_arm` with counterweights and springs with auxiliary parallelograms (Cheng
2011 ch. II-III), and the kinematic error, ageing and wear model of ch. IV when the data file has
one."""
from __future__ import annotations

import math

from ..core.errors import RequestError
from ..mechanisms.balancer import MECHANISMS, BalancedArm, design_balancer
from ..models.serial_arm import ArmModel
from .base import Robot

__all__ = ['SerialRobot']


class SerialRobot(Robot):
    """A serial arm; ``counterweight_distances`` replaces the data file's wc_i (Table 5)."""

    kind = 'serial'
    mechanisms = MECHANISMS

    def __init__(self, desc, counterweight_distances=None):
        if counterweight_distances:
            d = [float(x) for x in counterweight_distances]
            n = len(desc.balancing['joints'])
            if len(d) != n or not all(math.isfinite(x) and x > 0 for x in d):
                raise RequestError(f'counterweight_distances needs {n} positive numbers, got {d}')
            desc.balancing['counterweight']['distance'] = d
        super().__init__(desc, ArmModel(desc))
        self.error_model = desc.error_model or None
        self.analysis_region = desc.analysis_region or None

    @property
    def base(self) -> ArmModel:
        return self.model

    def _balance(self, mechanism: str, design: str) -> BalancedArm:
        return BalancedArm(self.model, design_balancer(self.model, mechanism, design))

"""The Delta of Baradat et al. 2008 (data/delta.yaml) with its pantograph: the closed-form model
of :mod:`models.delta` and the constant vertical platform force of eq. 12 (physical design,
sized over the data file's workspace) or the paper's printed 931 N (thesis design)."""
from __future__ import annotations

from ..core.errors import RequestError
from ..mechanisms.pantograph import (MECHANISMS, PantographBalance, Workspace,
                                     design_pantograph, design_variant, static_study,
                                     sweep_parameters)
from ..models.delta import DeltaModel
from .base import Robot

__all__ = ['DeltaRobot']


class DeltaRobot(Robot):
    """Positions are the three actuated arm angles (rad, below the horizontal); the end point is
    the platform centre. Unreachable and singular postures raise RequestError subclasses."""

    kind = 'delta'
    mechanisms = MECHANISMS

    def __init__(self, desc):
        super().__init__(desc, DeltaModel(desc))
        self.force_workspace = Workspace.from_dict(desc.workspace)
        self._study = None

    @property
    def study(self):
        """Eqs. 10-12 and 18 over the force workspace (computed once)."""
        if self._study is None:
            self._study = static_study(self.model, self.force_workspace)
        return self._study

    def joint_motion(self, P, Pd, Pdd):
        """theta, theta dot, theta ddot (each (N, 3)) of a platform motion."""
        return self.model.joint_motion(P, Pd, Pdd)

    def _balance(self, mechanism: str, design: str) -> PantographBalance:
        study = self.study if mechanism != 'none' else None
        return PantographBalance(self.model, design_pantograph(self.model, mechanism, design,
                                                               study))

    def sweep_parameters(self, mechanism: str) -> list:
        if self.check_mechanism(mechanism) == 'none':
            raise RequestError(f'{self.name}: mechanism none has no design parameters to sweep')
        return sweep_parameters(self.study)

    def design_variant(self, mechanism: str, values: dict) -> PantographBalance:
        self.sweep_parameters(mechanism)
        return PantographBalance(self.model, design_variant(values, self.study))

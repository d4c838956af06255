"""The Delta of Baradat et al. 2008 (data/delta.yaml) with its pantograph: the closed-form model
of :mod:`models.delta` and the constant vertical platform force of eq. 12 (physical design,
sized over the data file's workspace) or the paper's printed 931 N (thesis design); the
stiffness model of sec. 5 (:mod:`models.delta_stiffness`) when the data file has one."""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..core.errors import RequestError
from ..mechanisms.pantograph import (MECHANISMS, PantographBalance, Workspace,
                                     design_pantograph, design_variant, static_study,
                                     sweep_parameters)
from ..models.delta import DeltaModel
from ..models.delta_stiffness import DeltaStiffness
from .base import Robot

__all__ = ['DeltaRobot', 'REGION_AXES']

#: the axes of the Delta's workspace regions: platform coordinates, m, base frame
REGION_AXES = ('x', 'y', 'z')


class DeltaRobot(Robot):
    """Positions are the three actuated arm angles (rad, below the horizontal); the end point is
    the platform centre. Unreachable and singular postures raise RequestError subclasses.

    Workspace regions are grids of platform positions (x, y, z; ``analysis_region`` of the data
    file: Fig. 11's z = -1 m plane); a grid point is inside when it lies in the workspace
    cylinder of eqs. 10-12 (the one the pantograph is sized over) and is reachable and regular
    (no serial, parallel or constraint singularity)."""

    kind = 'delta'
    mechanisms = MECHANISMS
    region_unit = 'm'

    def __init__(self, desc):
        super().__init__(desc, DeltaModel(desc))
        self.force_workspace = Workspace.from_dict(desc.workspace)
        self._study = None
        self.stiffness = DeltaStiffness(self.model) if desc.stiffness is not None else None
        region = desc.analysis_region or None
        if region is not None and tuple(region.get('axes', ())) != REGION_AXES:
            raise ValueError(f'{desc.name}: analysis_region.axes must be the platform '
                             f'coordinates {list(REGION_AXES)}, got {region.get("axes")}')
        self.analysis_region = region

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

    def _loaded(self, balanced: PantographBalance, payload: float) -> PantographBalance:
        """The payload on the platform: the model with masses.platform + payload (it already
        holds the 70 kg device, data/delta.yaml), the pantograph's force unchanged."""
        d = self.desc
        model = DeltaModel(replace(d, masses=replace(d.masses,
                                                     platform=d.masses.platform + payload)))
        return PantographBalance(model, balanced.design)

    def region_postures(self, axes, columns):
        """Platform positions (x, y, z columns) -> (theta of the points inside, inside mask)."""
        P = np.stack([np.asarray(c, float) for c in columns], axis=1)
        ws = self.force_workspace
        slack = 1e-9
        inside = ((P[:, 0] ** 2 + P[:, 1] ** 2 <= ws.radius ** 2 * (1 + 1e-12))
                  & (P[:, 2] >= ws.z_min - slack) & (P[:, 2] <= ws.z_max + slack))
        theta = np.full_like(P, np.nan)
        if inside.any():
            idx = np.flatnonzero(inside)
            regular = (self.model if self.stiffness is None else self.stiffness).regular_postures
            theta[idx], ok = regular(P[idx])
            inside[idx[~ok]] = False
        return theta[inside], inside

    def sweep_parameters(self, mechanism: str) -> list:
        if self.check_mechanism(mechanism) == 'none':
            raise RequestError(f'{self.name}: mechanism none has no design parameters to sweep')
        return sweep_parameters(self.study)

    def design_variant(self, mechanism: str, values: dict) -> PantographBalance:
        self.sweep_parameters(mechanism)
        return PantographBalance(self.model, design_variant(values, self.study))

"""Serial arms: the Pinocchio model of :mod:`models.serial_arm` (a D-H description, e.g.
data/puma560.yaml) or of :mod:`models.urdf` (a URDF) with counterweights and springs with
auxiliary parallelograms (Cheng 2011 ch. II-III), or any registered mechanism, alone or mixed
per joint (:mod:`mechanisms.spec`), and the kinematic error, ageing and wear model
of ch. IV when the description has one."""
from __future__ import annotations

import math

import numpy as np

from ..core.errors import RequestError
from ..core.errors import check_mechanism
from ..mechanisms import registry
from ..mechanisms.balancer import BalancedArm, design_balancer, design_variant, sweep_parameters
from ..mechanisms.decoupling import candidate_joints
from ..mechanisms.spec import MechanismNames, named_designs, parse
from ..models.serial_arm import ArmModel, ExtraMass
from ..models.urdf import UrdfArm
from .base import Robot

__all__ = ['SerialRobot', 'UrdfRobot']


class SerialRobot(Robot):
    """A serial arm; ``counterweight_distances`` replaces the description's wc_i (Table 5): one
    per balanced joint of the description, or one for all."""

    kind = 'serial'

    @property
    def mechanisms(self) -> tuple:
        """'none' and every registered mechanism (:mod:`mechanisms.registry`); it also takes
        mechanisms mixed per joint, joint:mechanism pairs (:mod:`mechanisms.spec`):
        ``check_mechanism`` gives a spec's canonical spelling."""
        names = registry.names()
        cached = self.__dict__.get('_mechanism_names')
        if cached is None or cached[0] is not names:      # the registry changed
            cached = self.__dict__['_mechanism_names'] = (
                names, MechanismNames(names, self.joint_names, self.name, self.named_designs))
        return cached[1]

    def check_mechanism(self, mechanism) -> str:
        """The canonical spelling of a mechanism spec (a plain name is itself), or
        RequestError naming the problem (:func:`mechanisms.spec.parse`)."""
        return self.mechanisms.check(mechanism)

    def __init__(self, desc, counterweight_distances=None, model=None):
        for key in desc.balancing or {}:     # a section of a mechanism nobody registered
            if key not in ('joints', registry.MIXED):
                check_mechanism(key, registry.sized(),
                                f'{desc.name} (its description\'s balancing section)')
        if counterweight_distances:
            d = [float(x) for x in counterweight_distances]
            n = len(desc.balancing.get('joints') or ())
            if len(d) not in (1, n) or not all(math.isfinite(x) and x > 0 for x in d):
                raise RequestError('counterweight_distances needs one positive number (m) for '
                                   'every balanced joint' + (f' or {n}, one per joint of '
                                                             'balancing.joints' if n > 1 else '')
                                   + f', got {d}')
            if n > 1 and len(d) == 1:          # one distance for every balanced joint
                d = d * n
            desc.balancing.setdefault('counterweight', {})['distance'] = d
        super().__init__(desc, model or ArmModel(desc))
        #: the designs mixed per joint its description names (balancing.mixed): {name: pairs}
        self.named_designs = named_designs(desc.balancing, self.joint_names, self.name)
        self.error_model = desc.error_model or None
        self.analysis_region = desc.analysis_region or None
        self.position_limits = self.model.position_limits
        self.velocity_limits = self.model.velocity_limits

    @property
    def base(self):
        return self.model

    @property
    def supply_hint(self) -> str:
        return f'its description ({self.desc.path})'

    def designs_of(self, mechanism: str) -> tuple:
        spec = parse(self.check_mechanism(mechanism), self.joint_names, self.name)
        if spec.mixed:                      # mechanisms per joint: the physical design only
            return ('physical',)
        mech = registry.find(spec.name)
        return tuple(d for d in self.designs if mech is None or d in mech.designs)

    def _balance(self, mechanism: str, design: str) -> BalancedArm:
        return BalancedArm(self.model, design_balancer(self.model, mechanism, design))

    def _loaded(self, balanced: BalancedArm, payload: float) -> BalancedArm:
        """The payload as a point mass fixed to the end point's joint at the end point (the
        PUMA's wrist centre): Pinocchio's model of the arm with the extra mass."""
        arm = self.model
        mass = ExtraMass(arm.model.names[arm.end_parent], payload,
                         tuple(float(x) for x in arm.end_placement.translation))
        return BalancedArm(arm.with_masses([mass]), balanced.design)

    def _swept_joints(self, mechanism: str):
        if self.check_mechanism(mechanism) == 'none':
            raise RequestError(f'{self.name}: mechanism none has no design parameters to sweep')
        return self.balanced(mechanism).design.balanced_joints

    def sweep_parameters(self, mechanism: str) -> list:
        joints = self._swept_joints(mechanism)
        try:
            return sweep_parameters(self.model, self.check_mechanism(mechanism), joints)
        except ValueError as exc:
            raise RequestError(str(exc)) from exc

    def design_variant(self, mechanism: str, values: dict) -> BalancedArm:
        joints = self._swept_joints(mechanism)
        return BalancedArm(self.model, design_variant(self.model, self.check_mechanism(mechanism),
                                                      joints, values))


class UrdfRobot(SerialRobot):
    """A serial arm from a URDF (:func:`models.urdf.load_urdf`). Only the physical designs:
    Cheng's printed Tables 5-6 (the thesis design) belong to the PUMA 560's D-H data file.

    Without an ``analysis_region`` option the workspace maps cover the first two default
    balanced joints (or the first two joints) over their position limits within [-pi, pi], on
    a 21 x 21 grid, the other joints at 0.
    """

    kind = 'urdf'
    designs = ('physical',)

    def __init__(self, desc, counterweight_distances=None):
        super().__init__(desc, counterweight_distances, UrdfArm(desc))
        if not desc.analysis_region and self.nq >= 2:
            axes = (candidate_joints(self.model) + [j for j in self.joint_names])
            axes = list(dict.fromkeys(axes))[:2]
            idx = [self.joint_names.index(a) for a in axes]
            lo, hi = self.position_limits
            desc.analysis_region.update(
                axes=axes, samples=[21, 21],
                lower=[float(np.clip(lo[i], -np.pi, np.pi)) for i in idx],
                upper=[float(np.clip(hi[i], -np.pi, np.pi)) for i in idx])
            self.analysis_region = desc.analysis_region

    @property
    def supply_hint(self) -> str:
        return self.desc.options_hint

"""Counterweights for a planar parallel-drive arm (Mahjoub 1990 ch. 3, 6; Cheng 2011 eq. 3's idea).

With both motors at the base and the absolute link angles as coordinates, the potential energy
is U = g0 (A1 sin theta_1 + A2 sin theta_2) (Mahjoub eq. 3.2), A1 = m1 h1 + (m2 + mp) L1,
A2 = m2 h2 + mp L2. A point counterweight mc_2 at d_2 behind the elbow on link 2's line and mc_1
at d_1 behind the shoulder on link 1's line give

    A2' = A2 - mc_2 d_2,    A1' = A1 + mc_2 L1 - mc_1 d_1

(link 1 carries link 2's counterweight at the elbow, like the payload), so the physical design
mc_2 = A2 / d_2, mc_1 = (A1 + mc_2 L1) / d_1 makes U constant: no gravity torque in any
posture (balanced from the tip inward, as Hou 1980 and Cheng eq. 3 do). The counterweights are
point masses: they move each link's centre of mass and add m d^2 to its inertia, which the
balanced model's M(q) carries (Cheng eqs. 52-53 in this arm's form). A negative mass is not a
counterweight: an arm whose link is over-balanced already (a negative mc_i) is refused. The
thesis design is the physical one (Mahjoub sizes no counterweights).
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..models.parallel_drive import ParallelDriveModel
from . import registry
from .balancer import DESIGNS, BalancerDesign

__all__ = ['MECHANISMS', 'counterweight_masses', 'design_parallel_drive', 'ParallelDriveBalance']

#: Mahjoub's arms' mechanisms: none, or counterweights (registered for the robot kind
#: 'parallel_drive': :func:`.registry.names_of_kind`)
MECHANISMS = registry.register_robot_kind('parallel_drive', ('counterweight',))


def counterweight_masses(A1, A2, L1, distances):
    """(mc_1, mc_2), kg, that make A1' = A2' = 0 (module doc)."""
    d1, d2 = (float(d) for d in distances)
    mc2 = A2 / d2
    return (A1 + mc2 * L1) / d1, mc2


def _with_point_mass(link, mass, at):
    """A link with a point mass at ``at`` along it (m from its joint): new mass, centre, inertia."""
    m = link.mass + mass
    com = (link.mass * link.com + mass * at) / m
    inertia = (link.inertia + link.mass * (link.com - com) ** 2 + mass * (at - com) ** 2)
    return replace(link, mass=m, com=com, inertia=inertia)


def design_parallel_drive(model: ParallelDriveModel, mechanism: str, design: str):
    """(BalancerDesign, balanced ParallelDriveModel) of ``mechanism`` for the arm."""
    if design not in DESIGNS:
        raise ValueError(f'unknown design {design!r}: use one of {", ".join(DESIGNS)}')
    if mechanism == 'none':
        return BalancerDesign('none', design), model
    if mechanism not in MECHANISMS:
        raise ValueError(f'unknown mechanism {mechanism!r}: use one of {", ".join(MECHANISMS)}')
    desc = model.desc
    try:
        distances = [float(d) for d in desc.balancing['counterweight']['distance']]
    except (KeyError, TypeError):
        raise ValueError(f'{desc.name}: no counterweight distances (balancing: counterweight: '
                         'distance: [d1, d2] in its description)') from None
    if len(distances) != 2 or not all(np.isfinite(d) and d > 0 for d in distances):
        raise ValueError(f'{desc.name}: counterweight distances must be two positive numbers')
    mc1, mc2 = counterweight_masses(model.A1, model.A2, model.L1, distances)
    if mc1 < 0 or mc2 < 0:
        raise ValueError(f'{desc.name}: a counterweight would need a negative mass (mc_1 = '
                         f'{mc1:.4g} kg, mc_2 = {mc2:.4g} kg): the link is already over-balanced')
    l1, l2 = desc.links
    links = (_with_point_mass(l1, mc1, -distances[0]), _with_point_mass(l2, mc2, -distances[1]))
    balanced = ParallelDriveModel(replace(desc, links=links), model.payload)
    params = []
    for i, (m, d) in enumerate(zip((mc1, mc2), distances), 1):
        params += [(f'{design}.counterweight_mass_{i}', float(m), 'kg'),
                   (f'{design}.counterweight_distance_{i}', d, 'm')]
    return BalancerDesign(mechanism, design, parameters=tuple(params)), balanced


class ParallelDriveBalance:
    """The arm with its counterweights fitted: a balanced robot (the interface of
    :class:`balancer.BalancedArm`) whose model is the counterweighted arm's."""

    force = np.zeros(3)

    def __init__(self, model: ParallelDriveModel, design: BalancerDesign,
                 balanced: ParallelDriveModel):
        self.base, self.design, self.mechanism, self.arm = model, design, design.mechanism, balanced
        self.limits = model.limits

    def residual_torque(self, Q) -> np.ndarray:
        return self.arm.gravity(Q)

    def compensation_torque(self, Q) -> np.ndarray:
        return self.base.gravity(Q) - self.arm.gravity(Q)

    def terms(self, Q, V=None):
        return self.arm.terms(Q, V)

    def inverse_dynamics(self, Q, V, A) -> np.ndarray:
        return self.arm.inverse_dynamics(Q, V, A)

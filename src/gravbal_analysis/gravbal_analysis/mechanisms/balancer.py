"""Balancer designs and the balanced arm they make (Cheng 2011 ch. II-III).

``design_balancer(arm, mechanism, design)`` sizes a mechanism ('none', 'counterweight',
'parallelogram') for any serial arm (:class:`models.serial_arm.SerialArm`) in one of two designs
('physical', the default, or 'thesis': Cheng's printed Tables 5-6, for the D-H descriptions that
carry them), for the balanced joints of :mod:`.decoupling`, and
``BalancedArm`` evaluates the balanced robot: its inertia (with counterweights: eqs. 52-54),
the torque it still needs to stand (residual), and the torque the mechanism supplies
(compensation = gravity of the unbalanced arm - residual).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from . import counterweight as cw
from . import parallelogram as pg
from .decoupling import per_joint, requested_joints
from ..models.serial_arm import SerialArm
from ..core.errors import check_mechanism

__all__ = ['MECHANISMS', 'DESIGNS', 'BalancerDesign', 'BalancedArm', 'design_balancer',
           'thesis_sizing', 'SweepParameter', 'sweep_parameters', 'design_variant']

MECHANISMS = ('none', 'counterweight', 'parallelogram')
DESIGNS = ('physical', 'thesis')
#: m: counterweight distance wc, auxiliary-link height lp and attachment distance lc of a joint
#: whose description gives none (Table 5-6's order of magnitude)
DEFAULT_SIZE = {'distance': 0.2, 'lp': 0.2, 'lc': 0.2}


@dataclass(frozen=True)
class BalancerDesign:
    mechanism: str
    design: str
    counterweights: tuple = ()          # ExtraMass
    springs: tuple = ()                 # parallelogram.Spring
    idealised: bool = False             # thesis: the balanced arm's gravity is taken as zero
    parameters: tuple = field(default_factory=tuple)   # (name, value, unit)
    balanced_joints: tuple = ()         # the joints parameters _1, _2, ... belong to
    notes: tuple = ()                   # why a requested joint is not balanced, or an extra is


class BalancedArm:
    """The arm with a balancer fitted: a *balanced robot* as the analysis and the live nodes use it.

    Every balanced robot (this one, :class:`pantograph.PantographBalance`) has: ``mechanism``,
    ``design`` (a BalancerDesign: its ``parameters`` and ``idealised``), ``limits`` (torque
    limits), ``force`` (a platform balancer's force, base frame; zeros here), ``terms(Q, V)``
    (the balanced robot's M, nle, J, Jd qd, with g the standing residual), ``residual_torque``,
    ``compensation_torque`` and ``inverse_dynamics``.
    """

    force = np.zeros(3)

    def __init__(self, base: SerialArm, design: BalancerDesign):
        self.base = base
        self.design = design
        self.mechanism = design.mechanism
        self.arm = base.with_masses(design.counterweights) if design.counterweights else base
        self.limits = self.arm.limits
        # the springs' constants, prepared once (eqs. 55-57: parallelogram.SpringTorque)
        self._springs = pg.SpringTorque(self.arm, design.springs) if design.springs else None

    def compensation_torque(self, Q) -> np.ndarray:
        """Torque the mechanism supplies at each joint, (N, n): g_unbalanced - residual."""
        return self.base.gravity(Q) - self.residual_torque(Q)

    def spring_torque(self, Q) -> np.ndarray:
        """Generalised force the springs supply at every joint, (N, n); zero without springs."""
        if not self.design.springs:
            return np.zeros((len(np.atleast_2d(Q)), self.arm.nq))
        return self._springs(self.arm.joint_rotations(Q))   # pg.spring_torque's floats

    def residual_torque(self, Q, gravity=None) -> np.ndarray:
        """Actuator torque that holds the balanced arm standing still, (N, n), N m.

        ``gravity``: g(q) of the balanced arm's model if already computed. This is what the
        fitted mechanism really leaves, also for the thesis design, whose idealisation (gravity
        taken as zero) only enters the acceleration radius.
        """
        tau = self.arm.gravity(Q) if gravity is None else np.array(gravity, float)
        return tau - self.spring_torque(Q) if self.design.springs else tau

    def terms(self, Q, V=None):
        """The balanced arm's M (counterweights included, eqs. 52-54), c + residual, residual,
        J and Jd qd (springs and auxiliary links massless: M unchanged, eq. 56)."""
        t = self.arm.terms(Q, V)
        return t.with_static(self.residual_torque(Q, t.g)) if self.design.springs else t

    def inverse_dynamics(self, Q, V, A) -> np.ndarray:
        """Actuator torque along a motion with the mechanism fitted, (N, n):
        M_b qdd + c_b + g_b - tau_spring."""
        tau = self.arm.inverse_dynamics(Q, V, A)
        return tau - self.spring_torque(Q) if self.design.springs else tau

    def potential_energy(self, Q) -> np.ndarray:
        """Gravity plus spring energy (J) of the balanced arm."""
        e = self.arm.potential_energy(Q)
        if self.design.springs:
            e = e + pg.spring_energy(self.arm, self.design.springs, Q)
        return e


def thesis_sizing(arm: SerialArm) -> dict:
    """Eqs. 3, 9, 10 evaluated with the thesis's own reading of Tables 3-4 (data file's
    ``thesis_reading``): c_i = |r_z|, l_1 = a_2, l_2 = d_4, the wrist lumped into the forearm at
    d_4 (eq. 3) or at its r_z (eq. 10). Returns {'eq3': [cm_1, cm_2], 'eq9_10': [k_1, k_2]}.
    """
    desc = arm.desc
    tr, bal = desc.thesis_reading, desc.balancing
    idx = [desc.joint_index(j) for j in bal['joints']]
    m = [desc.joints[i].mass for i in idx]
    wrist = sum(p.mass for p in desc.point_masses)
    c = tr['com_distance']
    lengths = tr['link_length']
    masses = [m[0], m[1] + wrist]
    eq3 = cw.eq3_counterweight_masses(
        masses, [m[0] * c[0], m[1] * c[1] + wrist * tr['wrist_distance_eq3']], lengths,
        bal['counterweight']['distance'])
    g = float(np.linalg.norm(desc.gravity))
    par = bal['parallelogram']
    k = pg.eq9_eq10_stiffness(
        masses, [m[0] * c[0], m[1] * c[1] + wrist * tr['wrist_distance_eq10']], lengths,
        par['lp'], par['lc'], g)
    return {'eq3': eq3, 'eq9_10': k}


def _cw_parameters(prefix, joints, masses):
    """Per balanced joint i: mass, distance from the joint axis, position in the joint frame."""
    out = []
    for i, j in enumerate(joints, 1):
        m = masses.get(j)
        p = np.zeros(3) if m is None else np.asarray(m.position, float)
        out += [(f'{prefix}.counterweight_mass_{i}', 0.0 if m is None else m.mass, 'kg'),
                (f'{prefix}.counterweight_distance_{i}', float(np.linalg.norm(p)), 'm'),
                (f'{prefix}.counterweight_x_{i}', float(p[0]) + 0.0, 'm'),
                (f'{prefix}.counterweight_y_{i}', float(p[1]) + 0.0, 'm'),
                (f'{prefix}.counterweight_z_{i}', float(p[2]) + 0.0, 'm')]
    return out


def _spring_parameters(prefix, joints, springs, lp, lc):
    out = []
    for i, j in enumerate(joints, 1):
        s = springs.get(j)
        u = np.zeros(3) if s is None else np.asarray(s.direction, float)
        out += [(f'{prefix}.spring_stiffness_{i}', 0.0 if s is None else s.stiffness, 'N/m'),
                (f'{prefix}.spring_lp_{i}', lp(j) if s is None else s.lp, 'm'),
                (f'{prefix}.spring_lc_{i}', lc(j) if s is None else s.lc, 'm'),
                (f'{prefix}.spring_direction_x_{i}', float(u[0]), '1'),
                (f'{prefix}.spring_direction_y_{i}', float(u[1]), '1'),
                (f'{prefix}.spring_direction_z_{i}', float(u[2]), '1')]
    return out


def design_balancer(arm: SerialArm, mechanism: str, design: str = 'physical') -> BalancerDesign:
    """Size ``mechanism`` for ``arm``. Parameters are named ``<design>.<name>_<i>``, with i the
    number of the balanced joint (1 = the first on the chain; the thesis's link numbering);
    ``balanced_joints`` names them. The physical design balances the joints of
    :mod:`.decoupling` from the tip inward; the thesis design needs the description's printed
    Table 5-6 values and thesis_reading."""
    check_mechanism(mechanism, MECHANISMS, arm.desc.name)
    if design not in DESIGNS:
        raise ValueError(f'unknown design {design!r}: use one of {", ".join(DESIGNS)}')
    if mechanism == 'none':
        return BalancerDesign('none', design)
    bal = arm.desc.balancing
    joints, explicit = requested_joints(arm)
    par = bal.get(mechanism) or {}
    if design == 'physical':
        if mechanism == 'counterweight':
            wc = per_joint(arm, par.get('distance'), DEFAULT_SIZE['distance'],
                           'counterweight distance')
            masses, notes = cw.physical_counterweights(arm, joints, wc, close=not explicit)
            return BalancerDesign(
                mechanism, design, counterweights=tuple(m for m in masses.values() if m),
                parameters=tuple(_cw_parameters('physical', masses, masses)),
                balanced_joints=tuple(masses), notes=tuple(notes))
        lp = per_joint(arm, par.get('lp'), DEFAULT_SIZE['lp'], 'parallelogram lp')
        lc = per_joint(arm, par.get('lc'), DEFAULT_SIZE['lc'], 'parallelogram lc')
        springs, notes = pg.physical_springs(arm, joints, lp, lc, close=not explicit)
        return BalancerDesign(
            mechanism, design, springs=tuple(s for s in springs.values() if s),
            parameters=tuple(_spring_parameters('physical', springs, springs, lp, lc)),
            balanced_joints=tuple(springs), notes=tuple(notes))
    if not arm.desc.thesis_reading or not explicit:
        raise ValueError(f'{arm.desc.name}: the thesis design needs Cheng\'s printed Tables 5-6 '
                         'and thesis_reading in the description (the PUMA 560\'s data file); '
                         'use the physical design')
    joints = list(bal['joints'])
    if mechanism == 'counterweight':
        masses = cw.thesis_counterweights(arm, joints, par['distance'], par['thesis_mass'])
        eq3 = thesis_sizing(arm)['eq3']
        params = _cw_parameters('thesis', joints, dict(zip(joints, masses))) + [
            (f'thesis.eq3_counterweight_mass_{i}', v, 'kg') for i, v in enumerate(eq3, 1)]
        return BalancerDesign(mechanism, design, counterweights=tuple(masses), idealised=True,
                              parameters=tuple(params), balanced_joints=tuple(joints))
    springs = pg.thesis_springs(arm, joints, par['lp'], par['lc'], par['thesis_stiffness'])
    k = thesis_sizing(arm)['eq9_10']
    params = _spring_parameters('thesis', joints, dict(zip(joints, springs)), None, None) + [
        (f'thesis.eq9_10_spring_stiffness_{i}', v, 'N/m') for i, v in enumerate(k, 1)]
    return BalancerDesign(mechanism, design, springs=tuple(springs), idealised=True,
                          parameters=tuple(params), balanced_joints=tuple(joints))


@dataclass(frozen=True)
class SweepParameter:
    """A design parameter a sweep varies: its physical-design value (``default``), unit, and the
    default grid (``lower``..``upper`` in ``steps`` values; steps 1: the default only)."""

    name: str
    default: float
    unit: str
    lower: float
    upper: float
    steps: int
    meaning: str


def _sizes(arm, mechanism):
    """(requested joints, explicit, {size name: joint -> m}) of the physical design."""
    joints, explicit = requested_joints(arm)
    par = arm.desc.balancing.get(mechanism) or {}
    names = ('distance',) if mechanism == 'counterweight' else ('lp', 'lc')
    what = {'distance': 'counterweight distance', 'lp': 'parallelogram lp',
            'lc': 'parallelogram lc'}
    return joints, explicit, {n: per_joint(arm, par.get(n), DEFAULT_SIZE[n], what[n])
                              for n in names}


def sweep_parameters(arm: SerialArm, mechanism: str, balanced_joints) -> list:
    """The design parameters of a sweep of ``mechanism`` on a serial arm, per balanced joint i
    (1 = the first on the chain, as the design's parameters): counterweight ``mass_fraction_i``
    (of the mass that balances the joint fully, eq. 3) and ``distance_i`` (wc_i); parallelogram
    ``stiffness_fraction_i`` (of eqs. 9-11's k_i) and ``lp_i``, ``lc_i``. Defaults: the
    physical design (fractions 1).

    The default grid varies every fraction over [0, 1] and the first two lengths over
    [0.5, 1.5] x their value in 3 steps, with as many fraction steps as give at least 1,000
    designs (11 each for two balanced joints: 11 x 11 x 3 x 3 = 1,089)."""
    check_mechanism(mechanism, MECHANISMS[1:], arm.desc.name)
    _, _, sizes = _sizes(arm, mechanism)
    n = len(balanced_joints)
    if n == 0:
        raise ValueError(f'{arm.desc.name}: the {mechanism} balances no joint: nothing to sweep')
    frac = 'mass_fraction' if mechanism == 'counterweight' else 'stiffness_fraction'
    lengths = [(f'{s}_{i}', sizes[s](j)) for i, j in enumerate(balanced_joints, 1)
               for s in sizes]
    varied = lengths[:2]
    steps = max(2, math.ceil((1000 / 3 ** len(varied)) ** (1.0 / n) - 1e-9))
    meaning = {'distance': 'counterweight distance wc from the joint axis',
               'lp': 'auxiliary link height lp', 'lc': 'spring attachment distance lc'}
    out = [SweepParameter(f'{frac}_{i}', 1.0, '1', 0.0, 1.0, steps,
                          f'fraction of the full balance of {j}')
           for i, j in enumerate(balanced_joints, 1)]
    for name, v in lengths:
        k = 3 if (name, v) in varied else 1
        out.append(SweepParameter(name, v, 'm', 0.5 * v if k > 1 else v,
                                  1.5 * v if k > 1 else v, k,
                                  f'{meaning[name.rsplit("_", 1)[0]]} of balanced joint '
                                  f'{balanced_joints[int(name.rsplit("_", 1)[1]) - 1]}'))
    return out


def design_variant(arm: SerialArm, mechanism: str, balanced_joints, values: dict
                   ) -> BalancerDesign:
    """The physical design of ``mechanism`` with the sweep parameters ``values`` ({name: value},
    names of :func:`sweep_parameters`; a parameter not given keeps the physical value): partial
    counterweights (``counterweight.physical_counterweights`` with a fraction) or springs
    (``parallelogram.physical_springs`` with a fraction), at the given lengths."""
    joints, explicit, sizes = _sizes(arm, mechanism)
    index = {j: i for i, j in enumerate(balanced_joints, 1)}
    frac = 'mass_fraction' if mechanism == 'counterweight' else 'stiffness_fraction'

    def value(name, default):
        return lambda j: float(values.get(f'{name}_{index[j]}', default(j))
                               if j in index else default(j))
    fraction = value(frac, lambda j: 1.0)
    if mechanism == 'counterweight':
        masses, notes = cw.physical_counterweights(
            arm, joints, value('distance', sizes['distance']), close=not explicit,
            fraction=fraction)
        return BalancerDesign(
            mechanism, 'physical', counterweights=tuple(m for m in masses.values() if m),
            parameters=tuple(_cw_parameters('sweep', masses, masses)),
            balanced_joints=tuple(masses), notes=tuple(notes))
    lp, lc = value('lp', sizes['lp']), value('lc', sizes['lc'])
    springs, notes = pg.physical_springs(arm, joints, lp, lc, close=not explicit,
                                         fraction=fraction)
    return BalancerDesign(
        mechanism, 'physical', springs=tuple(s for s in springs.values() if s),
        parameters=tuple(_spring_parameters('sweep', springs, springs, lp, lc)),
        balanced_joints=tuple(springs), notes=tuple(notes))

"""Design sweeps: which balancer to fit (issue 13). A grid over a mechanism's design parameters,
every design evaluated over the robot's analysis region, and the Pareto set of the designs.

Parameters (``Robot.sweep_parameters``, :mod:`mechanisms.balancer` and :mod:`.pantograph`):
counterweights: ``mass_fraction_i`` of the full balance (eq. 3) and ``distance_i`` (wc_i);
parallelograms: ``stiffness_fraction_i`` of eqs. 9-11's k_i and ``lp_i``, ``lc_i``; mechanisms
mixed per joint (``joint_2:counterweight,joint_3:parallelogram``): each balanced joint i its
own mechanism's (``mass_fraction_1``, ``distance_1``, ``stiffness_fraction_2``, ``lp_2``,
``lc_2``: :mod:`mechanisms.mixed`); the Delta's pantograph: ``platform_force`` (Baradat et al.
2008 eq. 9). Defaults: the physical design.

Objectives of a design (the CSV's columns after its parameters):

* ``rms_torque``: sqrt(sum over postures and joints of tau^2 / postures), the holding torque the
  actuators still supply (the balanced robot's standing residual), N m; Baradat et al. eq. 10's
  RMS (summed over the actuators, averaged over the postures);
* ``max_torque``: the largest |tau_i| over the postures and joints, N m;
* ``mr_w``: the workspace mean maneuverability ratio (Cheng eq. 32) as built;
* ``dr_w``: the workspace mean deterioration rate (eq. 51) after N years of service;
* ``failure_year``: the first year the design is unacceptable against the unbalanced arm's
  baseline (ch. IV, :mod:`.service_life`), -1 if none within N years;
* ``maintenance_interval_years`` (ch. IV) and ``added_mass`` (kg of counterweights).

Robots without an error model (the Delta) have NaN for the service-life objectives. The region
is the robot's analysis region (the PUMA 560: 41 x 41 postures over q2 x q3); the Delta, which
has none, takes its force workspace (eqs. 10-12) on a 0.1 m grid (:func:`sweep_postures`).

The Pareto set (:mod:`.pareto`) is taken over (rms_torque: lower is better, mr_w: higher,
service life: longer), the service life being the failure year, or N + 1 when the design lasts
the N years.
"""
from __future__ import annotations

import csv
import itertools
import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..core.errors import RequestError, echo
from ..mechanisms.pantograph import Workspace
from .analyzer import Analyzer
from .limits import MAX_YEARS, shown
from .pareto import pareto_front
from .service_life import project_service_life
from .workspace import default_region, region_postures

__all__ = ['OBJECTIVES', 'PARETO', 'MAX_DESIGNS', 'DELTA_SPACING', 'SweepSpec', 'DesignRobot',
           'design_grid', 'sweep_postures', 'evaluate_design', 'evaluate_balanced',
           'sweep_chunk', 'collect', 'pareto_set', 'best_design', 'write_csv', 'read_csv',
           'plot_front']

OBJECTIVES = ('rms_torque', 'max_torque', 'mr_w', 'dr_w', 'failure_year',
              'maintenance_interval_years', 'added_mass')
UNITS = {'rms_torque': 'N m', 'max_torque': 'N m', 'mr_w': '1', 'dr_w': '1',
         'failure_year': 'years', 'maintenance_interval_years': 'years', 'added_mass': 'kg'}
#: the Pareto objectives: (column, maximise)
PARETO = (('rms_torque', False), ('mr_w', True), ('service_life', True))
MAX_DESIGNS = 100_000
#: m, grid step of the Delta's force workspace in a sweep
DELTA_SPACING = 0.1


@dataclass(frozen=True)
class SweepSpec:
    """What every design of one sweep shares (picklable: a worker rebuilds the robot from
    ``analyzer``, an ``analysis.jobs.AnalyzerSpec`` or, in process, the Analyzer itself)."""

    analyzer: object
    mechanism: str
    names: tuple             # parameter names, the CSV's parameter columns
    years: float             # N (0 for robots without an error model)
    bound: str = 'ellipsoid'


class DesignRobot:
    """The robot with one swept design of ``mechanism`` fitted (every other mechanism and
    everything else is the robot's): what an Analyzer of that design evaluates."""

    def __init__(self, robot, mechanism: str, balanced):
        self._robot, self._balanced_design = robot, balanced
        self._mechanism = robot.check_mechanism(mechanism)     # its canonical spelling

    def __getattr__(self, name):
        return getattr(self._robot, name)

    def balanced(self, mechanism: str, design: str = 'physical', payload: float = 0.0):
        if mechanism == self._mechanism or self._robot.check_mechanism(mechanism) == \
                self._mechanism:
            if payload:
                raise RequestError('a design sweep evaluates its designs without payload')
            return self._balanced_design
        return self._robot.balanced(mechanism, design, payload)


def design_grid(params, names=(), lower=(), upper=(), steps=()) -> tuple:
    """(parameter names, designs (D, P) array) of a grid over ``params`` (SweepParameter s).

    Empty ``names``: every parameter over its default grid. Otherwise the named ones over
    lower..upper in ``steps`` values (linspace) and the others at their defaults. Designs are
    the cartesian product, the last parameter fastest. Bad grids raise RequestError."""
    by_name = {p.name: p for p in params}
    names, lower, upper, steps = list(names), list(lower), list(upper), list(steps)
    if not names and (lower or upper or steps):
        raise RequestError('lower/upper/steps given without parameter_names')
    if names:
        if not (len(lower) == len(upper) == len(steps) == len(names)):
            raise RequestError(f'parameter_names, lower, upper and steps need the same length, '
                               f'got {len(names)}, {len(lower)}, {len(upper)}, {len(steps)}')
        unknown = [n for n in names if n not in by_name]
        if unknown:
            raise RequestError(f'parameter_names: unknown {shown(unknown)}; this mechanism has '
                               f'{", ".join(by_name)}')
        if len(set(names)) != len(names):
            raise RequestError(f'parameter_names: a parameter is named twice: {shown(names)}')
    axes = []
    for p in params:
        if not names:
            lo, hi, k = p.lower, p.upper, p.steps
        elif p.name in names:
            i = names.index(p.name)
            lo, hi, k = float(lower[i]), float(upper[i]), int(steps[i])
            if not (math.isfinite(lo) and math.isfinite(hi)) or not 0.0 <= lo <= hi <= 1000.0:
                raise RequestError(f'{p.name}: lower {shown(lo)} and upper {shown(hi)} need '
                                   '0 <= lower <= upper <= 1000')
            if p.unit == 'm' and lo <= 0.0:
                raise RequestError(f'{p.name}: a length must be > 0 m, got lower {shown(lo)}')
            if not 1 <= k <= 1000:
                raise RequestError(f'{p.name}: steps {shown(k)} is outside [1, 1000]')
        else:
            lo, hi, k = p.default, p.default, 1
        axes.append(np.linspace(lo, hi, k) if k > 1 else np.array([lo]))
    count = math.prod(len(a) for a in axes)
    if count > MAX_DESIGNS:
        raise RequestError(f'steps: {count} designs is more than the limit of {MAX_DESIGNS}')
    designs = np.array(list(itertools.product(*axes)), float).reshape(count, len(params))
    return tuple(p.name for p in params), designs


def sweep_postures(robot) -> tuple:
    """(postures Q, Region or None, description) a sweep evaluates a design over: a platform
    robot's force workspace (the Delta's cylinder its pantograph is sized over, eqs. 10-12), else
    the robot's default analysis region (the grid points in its workspace)."""
    ws = getattr(robot, 'force_workspace', None)
    if ws is not None:
        ws = Workspace(ws.radius, ws.z_min, ws.z_max, DELTA_SPACING)
        P = ws.points()
        return robot.model.inverse_kinematics(P), None, (
            f'{len(P)} platform positions of the force workspace on a {DELTA_SPACING} m grid')
    if robot.analysis_region is None:
        raise RequestError(f'sweeps: {robot.name} has no analysis region (an analysis_region '
                           f'section: add one to {robot.supply_hint})')
    region = default_region(robot.desc)
    Q, _ = region_postures(robot, region)
    return Q, region, f'{region.size} postures over {" x ".join(region.axes)}'


class _Context:
    """What one process keeps for the designs of a sweep: the analyser, the postures, the
    unbalanced baseline of the service life (shared by every design)."""

    def __init__(self, an: Analyzer):
        self.an = an
        self.Q, self.region, self.what = sweep_postures(an.robot)
        self.cache = {}


_CONTEXTS = {}


def _context(spec: SweepSpec) -> _Context:
    key = spec.analyzer if not isinstance(spec.analyzer, Analyzer) else id(spec.analyzer)
    ctx = _CONTEXTS.get(key)
    if ctx is None:
        an = spec.analyzer if isinstance(spec.analyzer, Analyzer) else spec.analyzer.build()
        ctx = _CONTEXTS[key] = _Context(an)
        if len(_CONTEXTS) > 8:                      # a worker serving many sweeps
            _CONTEXTS.pop(next(iter(_CONTEXTS)))
    return ctx


def evaluate_design(an: Analyzer, mechanism: str, values: dict, years: float,
                    bound: str = 'ellipsoid', context=None) -> tuple:
    """(objectives in OBJECTIVES order, note) of the design ``values`` of ``mechanism``.

    A design the analysis refuses (a wear beyond the error model, DR not meaningful) has NaN
    objectives (those it could not evaluate) and the reason in the note."""
    return evaluate_balanced(an, mechanism, an.robot.design_variant(mechanism, values), years,
                             bound, context)


def evaluate_balanced(an: Analyzer, mechanism: str, bal, years: float,
                      bound: str = 'ellipsoid', context=None, design: str = 'physical'):
    """:func:`evaluate_design` of a balanced robot ``bal`` (also the standard designs: the
    references ``gravbal sweep`` prints); ``design`` 'thesis' takes Table 1's wear ratios for
    the thesis parallelograms, as the Analyzer does."""
    ctx = context or _Context(an)
    robot = an.robot
    view = DesignRobot(robot, mechanism, bal)
    dan = Analyzer(view, design, error_signs=an.error_signs,
                   deterioration_method=an.deterioration_method,
                   wear_ratio_override=an.wear_ratio_override)
    dan.__dict__['_service_life_cache'] = ctx.cache       # the unbalanced baseline, once
    tau = bal.residual_torque(ctx.Q)
    rms = float(np.sqrt(np.sum(tau ** 2) / len(tau)))
    mx = float(np.max(np.abs(tau)))
    mass = float(sum(m.mass for m in getattr(bal.design, 'counterweights', ())))
    nan = float('nan')

    def as_built():
        return float(np.mean(dan.evaluate(mechanism, ctx.Q, None, bound)[2]))
    if robot.error_model is None or ctx.region is None or years <= 0:
        return (rms, mx, as_built(), nan, nan, nan, mass), ''
    try:
        dan.check_wear(mechanism, years, 'service_years')
        life = project_service_life(dan, mechanism, years, ctx.region, bound, dan.error_signs,
                                    dan.deterioration_method)
    except RequestError as exc:
        return (rms, mx, as_built(), nan, nan, nan, mass), echo(str(exc), 300)
    return (rms, mx, float(life.mr_w), float(life.deterioration_rate_mean[-1]),
            float(life.failure_year), float(life.maintenance_interval_years), mass), ''


def sweep_chunk(items, spec: SweepSpec) -> list:
    """The engine's task: (design index, objectives, note) of each (index, values) of ``items``."""
    ctx = _context(spec)
    out = []
    for index, values in items:
        obj, note = evaluate_design(ctx.an, spec.mechanism, dict(zip(spec.names, values)),
                                    spec.years, spec.bound, ctx)
        out.append((int(index), obj, note))
    return out


def check_years(robot, years: float) -> float:
    """N of a sweep: ``years`` (an integer in [1, 100]), 0 = the error model's horizon; 0 for a
    robot without an error model."""
    if robot.error_model is None:
        return 0.0
    if not math.isfinite(years) or not 0.0 <= years <= MAX_YEARS or years != int(years):
        raise RequestError(f'service_years {shown(years)}: a whole number of years in [0, '
                           f'{MAX_YEARS:g}] (0 = the horizon of the error model)')
    return float(years or int(robot.error_model['ageing']['horizon_years']))


def collect(results, count: int) -> tuple:
    """(objectives (count, len(OBJECTIVES)), notes) from the chunks' results (NaN rows for
    designs not evaluated)."""
    F = np.full((count, len(OBJECTIVES)), np.nan)
    notes = [''] * count
    for chunk in results:
        for index, obj, note in chunk or ():
            F[index] = obj
            notes[index] = note
    return F, notes


def _pareto_costs(F, years: float) -> np.ndarray:
    life = F[:, OBJECTIVES.index('failure_year')]
    life = np.where(life < 0, years + 1.0, life)
    return np.column_stack([F[:, OBJECTIVES.index('rms_torque')],
                            F[:, OBJECTIVES.index('mr_w')], life])


def pareto_set(F, years: float) -> np.ndarray:
    """Row indices of the Pareto set over PARETO (NaN objectives count as worst)."""
    return pareto_front(_pareto_costs(F, years), [m for _, m in PARETO])


def best_design(F, years: float = 0.0) -> int | None:
    """The design reported as best: the compromise of the Pareto set (the ideal-point method):
    among the Pareto designs of the rows evaluated (objectives not NaN), the one closest to the
    ideal point (lowest RMS torque, highest MR_w, longest life, each over the designs
    evaluated) when every Pareto objective is scaled to [0, 1] over them. None if no row is
    evaluated."""
    rows = np.flatnonzero(~np.isnan(F[:, 0]))
    if len(rows) == 0:
        return None
    C = _pareto_costs(F[rows], years) * np.where([m for _, m in PARETO], -1.0, 1.0)
    C = C[:, ~np.all(np.isnan(C), axis=0)]
    C = np.where(np.isnan(C), np.nanmax(C, axis=0), C)
    lo, hi = C.min(axis=0), C.max(axis=0)
    Z = (C - lo) / np.where(hi > lo, hi - lo, 1.0)
    front = pareto_front(Z)
    d = np.sqrt(np.sum(Z[front] ** 2, axis=1))
    return int(rows[front[int(np.argmin(d))]])


def write_csv(path, names, designs, F, notes) -> Path:
    """One row per design: index, its parameters, every objective (17 significant digits: the
    floats read back exactly), note."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix('.csv.part')
    with open(tmp, 'w', newline='') as f:
        w = csv.writer(f)
        w.writerow(['index', *names, *OBJECTIVES, 'note'])
        for i, (x, obj, note) in enumerate(zip(designs, F, notes)):
            w.writerow([i, *(format(float(v), '.17g') for v in x),
                        *(format(float(v), '.17g') for v in obj), note])
    os.replace(tmp, path)
    return path


def read_csv(path) -> tuple:
    """(parameter names, designs, objectives, notes) of a sweep CSV."""
    with open(path, newline='') as f:
        rows = list(csv.reader(f))
    head = rows[0]
    k = head.index(OBJECTIVES[0])
    names = tuple(head[1:k])
    body = rows[1:]
    X = np.array([[float(v) for v in r[1:k]] for r in body]).reshape(len(body), len(names))
    F = np.array([[float(v) for v in r[k:k + len(OBJECTIVES)]] for r in body]).reshape(
        len(body), len(OBJECTIVES))
    return names, X, F, [r[-1] for r in body]


def plot_front(path, F, front, years: float, title: str) -> Path:
    """RMS holding torque against MR_w, coloured by service life; the Pareto set marked."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    C = _pareto_costs(F, years)
    fig, ax = plt.subplots(figsize=(7.5, 5), constrained_layout=True)
    life = C[:, 2]
    sc = ax.scatter(C[:, 0], C[:, 1], c=np.where(np.isnan(life), 0.0, life), s=10,
                    cmap='viridis', alpha=0.6, label='designs')
    if len(front):
        ax.scatter(C[front, 0], C[front, 1], s=40, facecolors='none', edgecolors='red',
                   label=f'Pareto set ({len(front)})')
    if not np.all(np.isnan(life)):
        cb = fig.colorbar(sc, ax=ax)
        cb.set_label(f'service life (years; {years + 1:g} = lasts {years:g} years)')
    ax.axhline(0.0, color='grey', lw=0.8)
    ax.set_xlabel('RMS holding torque (N m)')
    ax.set_ylabel('MR_w (eq. 32)')
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(loc='best')
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path

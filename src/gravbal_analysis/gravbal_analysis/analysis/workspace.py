"""Workspace means and maps (Cheng 2011 eqs. 32 and 51).

MR_w and DR_w are the means of MR_p and DR_p over a region of joint space, sampled on a regular
grid (the integrals of eqs. 32 and 51 by the midpoint rule on a uniform grid). For the PUMA the
region is q2 x q3: q1 does not change any radius (the gravity field is symmetric about joint 1's
axis). The thesis's Fig. 13 region is not in its text. The default, in the data file's
``analysis_region``, is a pick-and-place region in front of the arm, away from singular postures.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..core.errors import RequestError
from .limits import MAX_POINTS, NEAR_SINGULAR, check_request, hadamard_ratio, shown

__all__ = ['MAX_POINTS', 'Region', 'default_region', 'make_region', 'grid', 'resolve_plot_path',
           'plot_maps', 'plot_run_chart', 'evaluate_region', 'grid_rows', 'region_points',
           'combine_region']


@dataclass(frozen=True)
class Region:
    axes: tuple            # joint names
    lower: tuple           # rad
    upper: tuple           # rad
    samples: tuple         # grid points per axis

    @property
    def shape(self):
        return tuple(self.samples)

    @property
    def size(self):
        return int(np.prod(self.samples))


def default_region(desc) -> Region:
    r = desc.analysis_region
    return Region(tuple(r['axes']), tuple(map(float, r['lower'])), tuple(map(float, r['upper'])),
                  tuple(map(int, r['samples'])))


def make_region(desc, lower=(), upper=(), samples=(), evaluations: int = 1) -> Region:
    """A checked region; empty fields take the data file's default.

    Bounds and sample counts are checked against :mod:`.limits` (finite, within
    MAX_JOINT_ANGLE, 1 <= samples); the grid's size times ``evaluations`` (the error-sign
    combinations a request evaluates at every point) may not exceed MAX_POINTS postures."""
    d = default_region(desc)
    n = len(d.axes)
    fields = {'lower': list(lower), 'upper': list(upper), 'samples': list(samples)}
    for name, v in fields.items():
        if v and len(v) != n:
            raise RequestError(f'{name} needs {n} values (axes {", ".join(d.axes)}), got {len(v)}')
    check_request('EvaluateWorkspace', **{k: v for k, v in fields.items() if v})
    lower = tuple(float(x) for x in lower) or d.lower
    upper = tuple(float(x) for x in upper) or d.upper
    samples = tuple(int(x) for x in samples) or d.samples
    for ax, lo, hi in zip(d.axes, lower, upper):
        if not lo < hi:
            raise RequestError(f'region bounds inverted or empty on {ax}: lower {lo} >= upper '
                               f'{hi}')
    size = math.prod(samples)              # Python integers: no overflow
    if size * evaluations > MAX_POINTS:
        per = f' x {evaluations} error-sign combinations' if evaluations > 1 else ''
        raise RequestError(f'samples {shown(list(samples))}: a grid of {size} points{per} is '
                           f'larger than the limit of {MAX_POINTS} postures per request')
    return Region(d.axes, lower, upper, samples)


def axis_values(region: Region):
    return [np.linspace(lo, hi, s) if s > 1 else np.array([0.5 * (lo + hi)])
            for lo, hi, s in zip(region.lower, region.upper, region.samples)]


def grid(desc, region: Region) -> np.ndarray:
    """Postures of the region's grid, row-major (last axis fastest), other joints at 0."""
    names = list(desc.joint_names)
    idx = [names.index(a) for a in region.axes]
    mesh = np.meshgrid(*axis_values(region), indexing='ij')
    Q = np.zeros((region.size, len(names)))
    for i, m in zip(idx, mesh):
        Q[:, i] = m.ravel()
    return Q


def grid_rows(desc, region: Region, start: int, stop: int) -> np.ndarray:
    """Rows ``start:stop`` of :func:`grid` (the same values), without building the whole grid."""
    names = list(desc.joint_names)
    idx = np.unravel_index(np.arange(start, stop), region.shape)
    Q = np.zeros((stop - start, len(names)))
    for a, v, i in zip(region.axes, axis_values(region), idx):
        Q[:, names.index(a)] = v[i]
    return Q


def resolve_plot_path(output_dir: str, plot_path: str) -> Path:
    """``plot_path`` under ``output_dir``; anything that escapes it, is not .png, holds a NUL
    or a name longer than the file system allows (255 bytes a name, 4096 a path), is refused."""
    if '\0' in plot_path or len(plot_path.encode('utf-8', 'surrogatepass')) > 4096 or any(
            len(part.encode('utf-8', 'surrogatepass')) > 255 for part in plot_path.split('/')):
        raise RequestError(f'plot_path {shown(plot_path)}: no NUL, names of at most 255 bytes, '
                           'at most 4096 bytes in all')
    if os.path.isabs(plot_path):
        raise RequestError(f'plot_path must be relative to the output directory, got '
                           f'{shown(plot_path)}')
    if not plot_path.lower().endswith('.png'):
        raise RequestError(f'plot_path must name a .png file, got {shown(plot_path)}')
    root = Path(output_dir).resolve()
    p = (root / plot_path).resolve()
    if root != p and root not in p.parents:
        raise RequestError(f'plot_path {shown(plot_path)} escapes the output directory {root}')
    return p


def _plt():
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    return plt


def plot_maps(path: Path, region: Region, maps: dict, title: str) -> Path:
    """Side-by-side maps over the region (like Cheng Figs. 14, 16, 18, 19-30)."""
    plt = _plt()
    x, y = axis_values(region)
    fig, axes = plt.subplots(1, len(maps), figsize=(4.6 * len(maps), 4.0), constrained_layout=True)
    axes = np.atleast_1d(axes)
    for ax, (name, values) in zip(axes, maps.items()):
        im = ax.pcolormesh(y, x, np.asarray(values).reshape(region.shape), shading='auto',
                           cmap='viridis')
        ax.set_xlabel(f'{region.axes[1]} (rad)')
        ax.set_ylabel(f'{region.axes[0]} (rad)')
        ax.set_title(name)
        fig.colorbar(im, ax=ax)
    fig.suptitle(title)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_run_chart(path: Path, series: dict, title: str) -> Path:
    """DR_w per year of service for several designs (Cheng Fig. 31)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 4), constrained_layout=True)
    for name, (years, dr) in series.items():
        ax.plot(years, 100.0 * np.asarray(dr), marker='o', label=name)
    ax.set_xlabel('years in service')
    ax.set_ylabel('DR_w (%)')
    ax.grid(True, alpha=0.3)
    ax.legend()
    ax.set_title(title)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def evaluate_region(an, mechanism: str, region: Region, years: float = 0.0,
                    bound: str = 'ellipsoid', signs='positive', method: str = 'exact',
                    wear_ratios=None) -> dict:
    """MR_w (eq. 32) and DR_w (eq. 51) over ``region`` for the analyser ``an``'s design.

    Returns the grids (row-major): r_o, r_i, mr and, when years > 0, r_e and dr, plus the means
    and the ageing state used. The same as :func:`region_points` over the whole grid followed
    by :func:`combine_region` (the engine runs region_points on chunks of the grid's rows).
    """
    if years > 0 and wear_ratios is None:
        wear_ratios = an.wear_ratios(mechanism)
    Q = grid(an.desc, region)
    return combine_region(region, [region_points(an, mechanism, Q, years, bound, signs, method,
                                                 wear_ratios)])


def region_points(an, mechanism: str, Q, years: float = 0.0, bound: str = 'ellipsoid',
                  signs='positive', method: str = 'exact', wear_ratios=None) -> dict:
    """The pointwise part of :func:`evaluate_region` for the postures ``Q`` (rows of the grid, or
    a chunk of them): r_o, r_i, mr and, when years > 0, whether each posture is near-singular
    and DR_p and r_e of every error-sign combination (``signs``: 'worst' picks one combination
    for the whole region in :func:`combine_region`, eq. 51)."""
    from . import deterioration as de
    r_o, r_i, mr, res, _ = an.evaluate(mechanism, Q, None, bound)
    out = {'r_o': r_o, 'r_i': r_i, 'mr': mr, 'years': years}
    if years > 0:
        ratios = an.wear_ratios(mechanism) if wear_ratios is None else wear_ratios
        state = de.ageing_state(an.desc, years, ratios)
        bal = an.balanced(mechanism)
        drs, res_ = [], []
        for s in de.sign_vectors(an.desc, signs):
            dr, _, r_e, _ = de.deterioration_rate(bal, Q, state, None, bound, list(s), method,
                                                  per='region', r_i=r_i)
            drs.append(dr)
            res_.append(r_e)
        out.update(near_singular=hadamard_ratio(res.terms.J) < NEAR_SINGULAR, state=state,
                   dr_by_sign=np.array(drs), r_e_by_sign=np.array(res_))
    return out


def combine_region(region: Region, parts: list) -> dict:
    """:func:`evaluate_region`'s result from the :func:`region_points` of consecutive chunks of
    the region's grid rows (in order): the grids joined, the means over the whole region, and
    the refusals of postures where DR is not meaningful (:mod:`.limits`)."""
    cat = (lambda key: np.concatenate([p[key] for p in parts])) if len(parts) > 1 else (
        lambda key: parts[0][key])
    r_o, r_i, mr = cat('r_o'), cat('r_i'), cat('mr')
    out = {'r_o': r_o, 'r_i': r_i, 'mr': mr, 'mr_w': float(np.mean(mr)),
           'r_e': r_i, 'dr': np.zeros_like(r_i), 'dr_w': 0.0, 'state': None}
    if parts[0]['years'] > 0:
        _refuse_where(region, cat('near_singular'),
                      f'within the near-singular zone (Hadamard ratio of J < {NEAR_SINGULAR:g})')
        drs = (np.concatenate([p['dr_by_sign'] for p in parts], axis=1) if len(parts) > 1
               else parts[0]['dr_by_sign'])
        res_ = (np.concatenate([p['r_e_by_sign'] for p in parts], axis=1) if len(parts) > 1
                else parts[0]['r_e_by_sign'])
        best = 0             # deterioration_rate(per='region'): the first largest mean DR
        for k in range(1, len(drs)):
            if drs[k].mean() > drs[best].mean():
                best = k
        dr, r_e = drs[best], res_[best]
        _refuse_where(region, ~((dr >= -1.0) & (dr <= 1.0)),
                      'where r_i is too close to 0 for a deterioration rate in [-1, 1]')
        out.update(r_e=r_e, dr=dr, dr_w=float(np.mean(dr)), state=parts[0]['state'])
    return out


def _refuse_where(region: Region, bad, what: str):
    """RequestError naming how many grid postures are ``what`` and the first of them: the
    deterioration rate (eq. 50) is not meaningful there (see :mod:`.limits`)."""
    if not np.any(bad):
        return
    k = int(np.argmax(bad))
    at = ', '.join(f'{a} = {x:.6g}' for a, x in zip(region.axes, _axis_point(region, k)))
    raise RequestError(f'lower/upper: {int(np.sum(bad))} of {len(bad)} grid postures are {what} '
                       f'(first at {at} rad): the deterioration rate is not meaningful there; '
                       'choose a region away from them, or service_years 0')


def _axis_point(region: Region, k: int):
    idx = np.unravel_index(k, region.shape)
    return [v[i] for v, i in zip(axis_values(region), idx)]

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

__all__ = ['MAX_POINTS', 'Region', 'default_region', 'make_region', 'grid', 'resolve_plot_path',
           'plot_maps', 'plot_run_chart']

#: largest grid a request may ask for
MAX_POINTS = 10 ** 6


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


def make_region(desc, lower=(), upper=(), samples=()) -> Region:
    """A checked region; empty fields take the data file's default."""
    d = default_region(desc)
    lower = tuple(float(x) for x in lower) or d.lower
    upper = tuple(float(x) for x in upper) or d.upper
    samples = tuple(int(x) for x in samples) or d.samples
    n = len(d.axes)
    for name, v in (('lower', lower), ('upper', upper), ('samples', samples)):
        if len(v) != n:
            raise RequestError(f'{name} needs {n} values (axes {", ".join(d.axes)}), got {len(v)}')
    if not all(math.isfinite(x) for x in lower + upper):
        raise RequestError(f'region bounds must be finite, got lower={lower} upper={upper}')
    for ax, lo, hi in zip(d.axes, lower, upper):
        if not lo < hi:
            raise RequestError(f'region bounds inverted or empty on {ax}: lower {lo} >= upper {hi}')
    if any(s < 1 for s in samples):
        raise RequestError(f'samples must be >= 1 per axis, got {samples}')
    size = int(np.prod(samples, dtype=np.int64))
    if size > MAX_POINTS:
        raise RequestError(f'grid of {size} points is larger than the limit of {MAX_POINTS}')
    return Region(d.axes, lower, upper, samples)


def axis_values(region: Region):
    return [np.linspace(lo, hi, s) if s > 1 else np.array([0.5 * (lo + hi)])
            for lo, hi, s in zip(region.lower, region.upper, region.samples)]


def grid(desc, region: Region) -> np.ndarray:
    """Postures of the region's grid, row-major (last axis fastest), other joints at 0."""
    idx = [desc.joint_index(a) for a in region.axes]
    mesh = np.meshgrid(*axis_values(region), indexing='ij')
    Q = np.zeros((region.size, len(desc.joint_names)))
    for i, m in zip(idx, mesh):
        Q[:, i] = m.ravel()
    return Q


def resolve_plot_path(output_dir: str, plot_path: str) -> Path:
    """``plot_path`` under ``output_dir``; anything that escapes it, or is not .png, is refused."""
    if os.path.isabs(plot_path):
        raise RequestError(f'plot_path must be relative to the output directory, got {plot_path!r}')
    if not plot_path.lower().endswith('.png'):
        raise RequestError(f'plot_path must name a .png file, got {plot_path!r}')
    root = Path(output_dir).resolve()
    p = (root / plot_path).resolve()
    if root != p and root not in p.parents:
        raise RequestError(f'plot_path {plot_path!r} escapes the output directory {root}')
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
    and the ageing state used.
    """
    from . import deterioration as de
    Q = grid(an.desc, region)
    r_o, r_i, mr, *_ = an.evaluate(mechanism, Q, None, bound)
    out = {'r_o': r_o, 'r_i': r_i, 'mr': mr, 'mr_w': float(np.mean(mr)),
           'r_e': r_i, 'dr': np.zeros_like(r_i), 'dr_w': 0.0, 'state': None}
    if years > 0:
        ratios = an.wear_ratios(mechanism) if wear_ratios is None else wear_ratios
        state = de.ageing_state(an.desc, years, ratios)
        dr, _, r_e, _ = de.deterioration_rate(an.balanced(mechanism), Q, state, None, bound,
                                              signs, method, per='region', r_i=r_i)
        out.update(r_e=r_e, dr=dr, dr_w=float(np.mean(dr)), state=state)
    return out

"""The Delta's elastic positioning errors and their reduction by the pantograph (Baradat et al.
2008, sec. 5: eqs. 22-23, Tables 4-5, Fig. 11).

dX = K^-1 F (eq. 22) with K from :class:`models.delta_stiffness.DeltaStiffness` and F the gravity
load; with the pantograph's constant vertical force F_bal at P, dX_bal = K^-1 (F_bal + F)
(eq. 23, F_bal = (0, 0, F_bal, 0, 0, 0)). dX = (dx, dy, dz) in m and (dphi_x, dphi_y, dphi_z) in
rad, small rotations about the base axes, of the platform centre P.

The load (the reading of sec. 5 is documented in docs/delta.md): the robot of sec. 3.1 under its
own weight, i.e.

* at P: the platform with its joints, ``masses.platform - stiffness.payload`` = 79 - 70 = 9 kg,
  and the payload (the medical device, 70 kg by default; sec. 3.1's m = 79 kg "platform, joints
  and medical device", sec. 6.3's load of 690 N);
* on the legs (``self_weight``): the arms (uniform beams), the elbow joints at B_i and the
  parallelograms' rods (half of each at either end).

F_bal = 931 N (sec. 5) is eq. 12's force for that same robot; gravbal's own eq. 12 force is
``pantograph.static_study(...).force`` = 931.7 N.

Displacements are linear in the loads, so the maps are computed as dX = dX_gravity + F_bal dX_1,
dX_1 = K^-1 e_z: one factorisation serves every force.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..core.errors import RequestError

__all__ = ['COMPONENTS', 'UNITS', 'MAX_MAP_POINTS', 'ElasticMaxima', 'ElasticMap',
           'elastic_displacement', 'elastic_parts', 'elastic_map', 'paper_table5',
           'plot_elastic_maps']

#: the components of dX, in order
COMPONENTS = ('dx', 'dy', 'dz', 'dphi_x', 'dphi_y', 'dphi_z')
#: their SI units
UNITS = ('m', 'm', 'm', 'rad', 'rad', 'rad')
#: largest map a request may ask for (grid points)
MAX_MAP_POINTS = 10 ** 6


def _payload(stiffness, payload):
    p = stiffness.data.payload if payload is None else float(payload)
    if not (math.isfinite(p) and p >= 0):
        raise RequestError(f'payload must be a finite mass >= 0 kg, got {payload!r}')
    return p


def _platform_own_mass(stiffness):
    """The platform and its joints without the payload (kg): masses.platform - payload (the
    loader checks that it is >= 0)."""
    return stiffness.model.desc.masses.platform - stiffness.data.payload


def elastic_parts(stiffness, theta, P, *, payload=None, self_weight: bool = True):
    """(dX_gravity, dX_1), both (N, 6), at checked postures (theta, P):

    dX_gravity = K^-1 F for the weight of the payload (kg at P; None: the data file's 70 kg) and,
    when ``self_weight``, of the robot itself (platform with its joints at P, arms, elbows and
    parallelograms on the legs); dX_1 = K^-1 (0, 0, 1, 0, 0, 0), the displacement per newton
    of upward force at P. dX for a pantograph force F_bal is dX_gravity + F_bal dX_1 (eq. 23).
    Both from ``DeltaStiffness.displacements`` (eq. 22's condensation, F the equivalent wrench).
    """
    s = stiffness
    mass = _payload(s, payload) + (_platform_own_mass(s) if self_weight else 0.0)
    return s.displacements(theta, P, arms=self_weight, rods=self_weight, elbows=self_weight,
                           mass=mass)


def elastic_displacement(stiffness, P=None, *, theta=None, payload=None, force: float = 0.0,
                         self_weight: bool = True) -> np.ndarray:
    """The platform's elastic displacement dX (N, 6) at reachable postures (eqs. 22-23).

    stiffness: a :class:`models.delta_stiffness.DeltaStiffness`.
    P: platform positions (N, 3) m, or ``theta``: actuated angles (N, 3) rad (exactly one).
    payload: kg carried at P (the medical device); None: the data file's (70 kg, sec. 5).
    force: the pantograph's constant upward force F_bal at P, N (0: unbalanced, eq. 22;
        931 N: Table 5's balanced case, eq. 23).
    self_weight: include the robot's own weight (platform with joints, arms, elbows,
        parallelograms); False: the payload alone.
    Returns rows (dx, dy, dz, dphi_x, dphi_y, dphi_z): m and rad, base frame. Unreachable or
    singular postures raise the model's UnreachableError / SingularPostureError (RequestErrors).
    """
    if not np.isfinite(force):
        raise RequestError(f'force must be a finite number of newtons, got {force!r}')
    theta, P = stiffness.posture(P, theta)
    dg, d1 = elastic_parts(stiffness, theta, P, payload=payload, self_weight=self_weight)
    return dg + float(force) * d1


@dataclass(frozen=True)
class ElasticMaxima:
    """Table 5: max |dX| per component over a map, unbalanced and balanced, and the gains."""

    unbalanced: np.ndarray          # (6,) m, m, m, rad, rad, rad
    balanced: np.ndarray            # (6,)
    gain: np.ndarray                # (6,) 1 - balanced / unbalanced (0.975 = 97.5 %)

    def rows(self):
        """(component, unit, unbalanced, balanced, gain) per component."""
        return [(c, u, float(a), float(b), float(g)) for c, u, a, b, g in
                zip(COMPONENTS, UNITS, self.unbalanced, self.balanced, self.gain)]


@dataclass(frozen=True)
class ElasticMap:
    """dX over a grid of platform positions at height z (Fig. 11). Arrays are indexed [ix, iy];
    points outside the region, unreachable or singular, are NaN with ``inside`` False."""

    z: float                        # m
    x: np.ndarray                   # (nx,) m
    y: np.ndarray                   # (ny,) m
    inside: np.ndarray              # (nx, ny) bool: evaluated points
    unbalanced: np.ndarray          # (nx, ny, 6): dX without the pantograph (eq. 22)
    balanced: np.ndarray            # (nx, ny, 6): with F_bal (eq. 23)
    force: float                    # F_bal, N
    payload: float                  # kg at P
    self_weight: bool
    radius: float                   # m, the disk the grid was cut to (inf: none)

    @property
    def n_points(self) -> int:
        return int(self.inside.sum())

    def maxima(self) -> ElasticMaxima:
        """Largest |dX| per component over the evaluated points, and the gains (Table 5)."""
        u = np.abs(self.unbalanced[self.inside]).max(axis=0)
        b = np.abs(self.balanced[self.inside]).max(axis=0)
        with np.errstate(divide='ignore', invalid='ignore'):
            gain = np.where(u > 0, 1.0 - b / u, 0.0)
        return ElasticMaxima(u, b, gain)


def _axis(lo, hi, spacing):
    n = int(np.floor((hi - lo) / spacing + 1e-9))
    return lo + spacing * np.arange(n + 1)


def elastic_map(stiffness, z=None, *, force: float, radius=None, spacing: float = 0.01,
                x=None, y=None, payload=None, self_weight: bool = True) -> ElasticMap:
    """Unbalanced and balanced dX over a horizontal grid of platform positions (Fig. 11).

    z: height of the plane, m (None: the data file's ``plane_z``, -1 m).
    force: the pantograph's upward force F_bal, N (Table 5: 931 N).
    The grid: ``x`` and ``y`` axis values (m) if given; otherwise a square grid of step
    ``spacing`` (m) through x = y = 0, cut to the disk x^2 + y^2 <= radius^2 (None: the data
    file's workspace radius, 0.7 m; ``np.inf``: no cut, given x and y). Points outside the disk,
    unreachable or singular (kinematic or constraint singularity) are left out (NaN, ``inside``
    False) instead of raising.
    payload, self_weight: the load, as in :func:`elastic_displacement`.
    """
    s = stiffness
    m = s.model
    z = s.data.plane_z if z is None else float(z)
    R = float(m.desc.workspace['radius']) if radius is None else float(radius)
    for name, v in (('z', z), ('force', force)):
        if not np.isfinite(v):
            raise RequestError(f'{name} must be a finite number, got {v!r}')
    if not R > 0:
        raise RequestError(f'radius must be > 0 m, got {radius!r}')
    if x is None or y is None:
        if x is not None or y is not None:
            raise RequestError('give both x and y axis values, or neither')
        if not (np.isfinite(spacing) and spacing > 0):
            raise RequestError(f'spacing must be > 0 m, got {spacing!r}')
        if not np.isfinite(R):
            raise RequestError('a grid without x and y values needs a finite radius')
        n = int(np.floor(R / spacing + 1e-9))
        x = y = spacing * np.arange(-n, n + 1)
    x, y = np.asarray(x, float).ravel(), np.asarray(y, float).ravel()
    if x.size == 0 or y.size == 0 or not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        raise RequestError('x and y must be non-empty arrays of finite values')
    if x.size * y.size > MAX_MAP_POINTS:
        raise RequestError(f'a map of {x.size * y.size} points is larger than the limit of '
                           f'{MAX_MAP_POINTS}')
    X, Y = np.meshgrid(x, y, indexing='ij')
    P = np.stack([X.ravel(), Y.ravel(), np.full(X.size, z)], axis=1)
    inside = X.ravel() ** 2 + Y.ravel() ** 2 <= R ** 2 * (1 + 1e-12)
    theta = np.full_like(P, np.nan)
    if inside.any():
        idx = np.flatnonzero(inside)
        theta[idx], ok = s.regular_postures(P[idx])
        inside[idx[~ok]] = False
    unb = np.full((len(P), 6), np.nan)
    bal = np.full((len(P), 6), np.nan)
    if inside.any():
        dg, d1 = elastic_parts(s, theta[inside], P[inside], payload=payload,
                               self_weight=self_weight)
        unb[inside] = dg
        bal[inside] = dg + float(force) * d1
    shape = X.shape
    return ElasticMap(z=z, x=x, y=y, inside=inside.reshape(shape),
                      unbalanced=unb.reshape(shape + (6,)), balanced=bal.reshape(shape + (6,)),
                      force=float(force), payload=_payload(s, payload),
                      self_weight=bool(self_weight), radius=R)


def paper_table5(desc) -> ElasticMaxima:
    """Table 5 as printed (data file's ``paper.table5``), for comparison."""
    t = desc.paper['table5']
    return ElasticMaxima(np.asarray(t['unbalanced'], float), np.asarray(t['balanced'], float),
                         np.asarray(t['gain'], float))


def plot_elastic_maps(path, emap: ElasticMap, title: str = '') -> Path:
    """Fig. 11: six surfaces over (x, y), one panel per component of dX (mm, mrad), the
    unbalanced robot dark gray and the balanced one light gray, as in the paper."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig = plt.figure(figsize=(10, 13), constrained_layout=True)
    X, Y = np.meshgrid(emap.x, emap.y, indexing='ij')
    scale = (1e3,) * 6                      # m -> mm, rad -> mrad
    labels = ('(a) dx (mm)', '(b) dy (mm)', '(c) dz (mm)', '(d) dphi_x (mrad)',
              '(e) dphi_y (mrad)', '(f) dphi_z (mrad)')
    stride = max(1, int(np.ceil(max(X.shape) / 60)))
    order = (0, 3, 1, 4, 2, 5)             # the paper's layout: (a)(d) / (b)(e) / (c)(f)
    for k, c in enumerate(order):
        ax = fig.add_subplot(3, 2, k + 1, projection='3d')
        for data, color, name in ((emap.unbalanced, '0.25', 'unbalanced'),
                                  (emap.balanced, '0.8', f'balanced, F = {emap.force:.0f} N')):
            Z = scale[c] * data[..., c]
            ax.plot_surface(X, Y, Z, color=color, rstride=stride, cstride=stride,
                            linewidth=0, antialiased=False, alpha=0.9, label=name)
        ax.set_xlabel('x (m)')
        ax.set_ylabel('y (m)')
        ax.set_title(labels[c])
        if k == 0:
            ax.legend(loc='upper left', fontsize=8)
    own = " and the robot's own weight" if emap.self_weight else ''
    load = f'payload {emap.payload:g} kg' + own
    fig.suptitle(title or f'Delta: elastic errors at z = {emap.z:g} m, {load}; unbalanced (dark) '
                          f'and F = {emap.force:.0f} N (light) (Baradat et al. 2008, Fig. 11)')
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path

"""Named trajectories, read from data (``data/trajectories.yaml``), sampled in closed form.

A trajectory is a sequence of segments, each giving position, velocity and acceleration as
functions of time, analytically (so the three are consistent by construction; the tests check it
by finite differences):

* joint space (``space: joint``): rest-to-rest quintic moves between waypoints,
  q(s) = q0 + (q1 - q0)(10 s^3 - 15 s^4 + 6 s^5), s = t / T, and dwells. A ``raster`` is expanded
  into such waypoints: a boustrophedon over a two-joint box (by default the robot's
  ``analysis_region``).
* Cartesian (``space: cartesian``, the Delta's platform): lines and circular arcs, each traversed
  rest-to-rest along its arc length with a smooth speed profile bounded by a speed level's
  maximum velocity v and acceleration a (Baradat 2008 Table 2): the acceleration rises to a with a
  sin^2 edge, holds, falls back to 0 as the speed reaches v, a cruise at v, and the mirror image
  to stop (``SmoothProfile``). A segment too short to reach v peaks lower. On arcs the speed and
  tangential acceleration are lowered so that the whole acceleration vector stays within a.

``load_trajectories(path)`` returns {name: TrajectorySpec}; ``spec.build(speed_level, region)``
gives a ``Trajectory`` with ``sample(t) -> (p, v, a)`` (each (n,)) and ``duration``.
"""
from __future__ import annotations

import bisect
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

__all__ = ['Segment', 'Trajectory', 'TrajectorySpec', 'load_trajectories', 'trajectories_file',
           'quintic', 'smooth_profile']


def trajectories_file() -> Path:
    """The package's trajectory data (installed share dir, else the source tree);
    ``GRAVBAL_TRAJECTORIES`` overrides."""
    env = os.environ.get('GRAVBAL_TRAJECTORIES')
    if env:
        return Path(env)
    from gravbal_analysis.core.share import package_file
    return package_file('gravbal_sim', 'data/trajectories.yaml', Path(__file__).parents[1])


# -- 1-D profiles: (position, velocity, acceleration) of a normalised or metric coordinate ------
def quintic(t, T):
    """Rest-to-rest quintic from 0 to 1 in time T: (s, ds/dt, d2s/dt2)."""
    u = min(max(t / T, 0.0), 1.0)
    s = u ** 3 * (10 - 15 * u + 6 * u * u)
    ds = 30 * u * u * (1 - u) ** 2 / T
    dds = 60 * u * (1 - u) * (1 - 2 * u) / T ** 2
    return s, ds, dds


#: share of each acceleration phase spent ramping the acceleration up and down (sin^2 edges)
RAMP_FRACTION = 0.2


def _ramp(t, A, Tj):
    """Acceleration rising as A sin^2(pi t / (2 Tj)), t in [0, Tj]: (p, v, a) from rest."""
    if Tj == 0.0:
        return 0.0, 0.0, A
    w = math.pi / Tj
    return (A / 2 * (t * t / 2 + (math.cos(w * t) - 1) / w ** 2),
            A / 2 * (t - math.sin(w * t) / w), A / 2 * (1 - math.cos(w * t)))


@dataclass(frozen=True)
class SmoothProfile:
    """Rest-to-rest travel of length L: |speed| <= v_peak, |acceleration| <= a.

    Each acceleration phase (duration t_acc) ramps the acceleration up over t_ramp with a sin^2
    edge, holds a, and ramps it down the same way; then a cruise at v_peak (t_cruise) and the
    mirror image to stop. Acceleration and velocity are continuous.
    """

    length: float
    v_peak: float
    a: float
    t_acc: float
    t_ramp: float
    t_cruise: float

    @property
    def duration(self):
        return 2 * self.t_acc + self.t_cruise

    def _up(self, t):
        """Acceleration phase, t in [0, t_acc]."""
        A, Tj, Ta = self.a, self.t_ramp, self.t_acc
        Th = Ta - 2 * Tj
        if t <= Tj:
            return _ramp(t, A, Tj)
        p1, v1, _ = _ramp(Tj, A, Tj)
        if t <= Tj + Th:
            tau = t - Tj
            return p1 + v1 * tau + A * tau * tau / 2, v1 + A * tau, A
        s = Ta - t                        # the ramp down mirrors the ramp up
        ps, vs, as_ = _ramp(s, A, Tj)
        return self.v_peak * Ta / 2 - (self.v_peak * s - ps), self.v_peak - vs, as_

    def __call__(self, t):
        t = min(max(t, 0.0), self.duration)
        if t <= self.t_acc:
            return self._up(t)
        d_acc = self.v_peak * self.t_acc / 2
        if t <= self.t_acc + self.t_cruise:
            return d_acc + self.v_peak * (t - self.t_acc), self.v_peak, 0.0
        p, v, a = self._up(self.duration - t)
        return self.length - p, v, -a


def smooth_profile(length: float, v: float, a: float) -> SmoothProfile:
    """The fastest such profile over ``length`` with peak speed <= v and acceleration <= a."""
    if not (length >= 0 and v > 0 and a > 0):
        raise ValueError(f'profile needs length >= 0, v > 0, a > 0 (got {length}, {v}, {a})')
    k = 1 - RAMP_FRACTION / 2           # speed gained per acceleration phase = k a t_acc
    v_peak = min(v, math.sqrt(a * length * k))
    if v_peak == 0.0:
        return SmoothProfile(0.0, 0.0, a, 0.0, 0.0, 0.0)
    t_acc = v_peak / (a * k)
    d_acc = v_peak * t_acc / 2
    return SmoothProfile(length, v_peak, a, t_acc, RAMP_FRACTION * t_acc / 2,
                         max(0.0, (length - 2 * d_acc) / v_peak))


# -- segments -------------------------------------------------------------------------------
@dataclass
class Segment:
    duration: float
    kind: str                      # 'move' | 'dwell' | 'line' | 'arc'
    start: np.ndarray
    end: np.ndarray
    fn: object = None              # t -> (p, v, a) within the segment

    def sample(self, t):
        if self.fn is None:        # dwell
            z = np.zeros_like(self.start)
            return self.start.copy(), z, z.copy()
        return self.fn(t)


def _move(q0, q1, T):
    d = q1 - q0

    def fn(t):
        s, ds, dds = quintic(t, T)
        return q0 + s * d, ds * d, dds * d
    return Segment(T, 'move', q0, q1, fn)


def _line(p0, p1, prof: SmoothProfile):
    L = float(np.linalg.norm(p1 - p0))
    u = (p1 - p0) / L if L > 0 else np.zeros(3)

    def fn(t):
        s, ds, dds = prof(t)
        return p0 + s * u, ds * u, dds * u
    return Segment(prof.duration, 'line', p0, p1, fn)


def _arc(p0, centre, normal, angle, prof: SmoothProfile):
    r_vec = p0 - centre
    r = float(np.linalg.norm(r_vec))
    e1 = r_vec / r
    e2 = np.cross(normal, e1)

    def point(th):
        return centre + r * (math.cos(th) * e1 + math.sin(th) * e2)

    sign = 1.0 if angle >= 0 else -1.0

    def fn(t):
        s, ds, dds = prof(t)
        th = sign * s / r
        c, sn = math.cos(th), math.sin(th)
        tangent = sign * (-sn * e1 + c * e2)  # dp/ds
        inward = -(c * e1 + sn * e2) / r      # d2p/ds2
        return point(th), ds * tangent, dds * tangent + ds * ds * inward
    return Segment(prof.duration, 'arc', p0, point(angle), fn)


class Trajectory:
    """Segments back to back; ``sample(t)`` clamps t to [0, duration]."""

    def __init__(self, name: str, robot: str, space: str, segments, description: str = ''):
        self.name, self.robot, self.space, self.description = name, robot, space, description
        self.segments = list(segments)
        self.starts = np.cumsum([0.0] + [s.duration for s in self.segments[:-1]]).tolist()
        self.duration = float(sum(s.duration for s in self.segments))

    @property
    def start(self):
        return self.segments[0].start

    @property
    def end(self):
        return self.segments[-1].end

    def sample(self, t: float):
        t = min(max(float(t), 0.0), self.duration)
        k = max(0, bisect.bisect_right(self.starts, t) - 1)
        return self.segments[k].sample(t - self.starts[k])

    def sample_many(self, times):
        out = [self.sample(t) for t in times]
        return tuple(np.array([o[i] for o in out]) for i in range(3))


# -- specs from YAML ------------------------------------------------------------------------
def _vec(x, n, what):
    v = np.array([float(e) for e in x])
    if v.shape != (n,) or not np.all(np.isfinite(v)):
        raise ValueError(f'{what}: expected {n} finite numbers, got {x!r}')
    return v


def _positive(x, what):
    x = float(x)
    if not (math.isfinite(x) and x > 0):
        raise ValueError(f'{what} must be a positive number, got {x}')
    return x


@dataclass
class TrajectorySpec:
    name: str
    raw: dict
    speed_levels: dict = field(default_factory=dict)

    @property
    def robot(self) -> str:
        return self.raw['robot']

    @property
    def space(self) -> str:
        return self.raw.get('space', 'joint')

    @property
    def levels(self) -> list:
        return list(self.raw.get('speed_levels', []))

    def build(self, speed_level: str = '', region=None) -> Trajectory:
        """The trajectory; ``region`` (lower, upper) for a raster over the analysis region."""
        r, name = self.raw, self.name
        if self.space == 'joint':
            if 'raster' in r:
                wps = _raster_waypoints(r['raster'], region, name)
            else:
                wps = r['waypoints']
            segs = _joint_segments(wps, name)
        elif self.space == 'cartesian':
            level = speed_level or r.get('speed_level') or (self.levels[0] if self.levels else '')
            if self.levels and level not in self.levels:
                raise ValueError(f'trajectory {name}: unknown speed level {level!r}: '
                                 f'use one of {", ".join(self.levels)}')
            if level not in self.speed_levels:
                raise ValueError(f'trajectory {name}: speed level {level!r} is not defined')
            lv = self.speed_levels[level]
            segs = _cartesian_segments(r, _positive(lv['v'], 'v'), _positive(lv['a'], 'a'), name)
        else:
            raise ValueError(f'trajectory {name}: unknown space {self.space!r}')
        return Trajectory(name, self.robot, self.space, segs, r.get('description', ''))


def _joint_segments(wps, name):
    if not wps or 'q' not in wps[0]:
        raise ValueError(f'trajectory {name}: the first waypoint needs q')
    q = _vec(wps[0]['q'], len(wps[0]['q']), f'{name} waypoint 0')
    segs = []
    for k, w in enumerate(wps[1:], 1):
        if 'dwell' in w:
            segs.append(Segment(_positive(w['dwell'], f'{name} waypoint {k} dwell'), 'dwell', q, q))
            continue
        q1 = _vec(w['q'], len(q), f'{name} waypoint {k}')
        segs.append(_move(q, q1, _positive(w['move'], f'{name} waypoint {k} move')))
        q = q1
    if not segs:
        raise ValueError(f'trajectory {name}: needs at least two waypoints')
    return segs


def _raster_waypoints(spec, region, name):
    """Boustrophedon over axes (i, j) of a box: rows of constant axis i, sweeping axis j."""
    base = [float(x) for x in spec['q']]
    i, j = spec['axes']
    if spec.get('region', 'analysis_region') == 'analysis_region' and 'lower' not in spec:
        if region is None:
            raise ValueError(f'trajectory {name}: the raster needs the robot\'s analysis_region')
        lower, upper = region
    else:
        lower, upper = spec['lower'], spec['upper']
    rows = int(spec['rows'])
    if rows < 2:
        raise ValueError(f'trajectory {name}: a raster needs rows >= 2')
    move, step = _positive(spec['sweep'], 'sweep'), _positive(spec['step'], 'step')
    dwell = float(spec.get('dwell', 0.0))
    wps = [{'q': list(base)}]

    def at(a, b):
        q = list(base)
        q[i], q[j] = a, b
        return q

    first = at(lower[0], lower[1])
    wps.append({'q': first, 'move': step})
    for r in range(rows):
        a = lower[0] + (upper[0] - lower[0]) * r / (rows - 1)
        b0, b1 = (lower[1], upper[1]) if r % 2 == 0 else (upper[1], lower[1])
        if r:
            wps.append({'q': at(a, b0), 'move': step})
        wps.append({'q': at(a, b1), 'move': move})
        if dwell > 0:
            wps.append({'dwell': dwell})
    wps.append({'q': list(base), 'move': float(spec.get('return', move))})
    return wps


def _cartesian_segments(r, v, a, name):
    p = _vec(r['start'], 3, f'{name} start')
    segs = []
    for k, s in enumerate(r['segments']):
        what = f'{name} segment {k}'
        if 'dwell' in s:
            segs.append(Segment(_positive(s['dwell'], what), 'dwell', p, p))
        elif 'line' in s:
            p1 = _vec(s['line'], 3, what)
            segs.append(_line(p, p1, smooth_profile(float(np.linalg.norm(p1 - p)), v, a)))
            p = p1
        elif 'arc' in s:
            c = _vec(s['arc']['centre'], 3, f'{what} centre')
            n = _vec(s['arc'].get('normal', [0, 0, 1]), 3, f'{what} normal')
            n = n / np.linalg.norm(n)
            ang = math.radians(float(s['arc']['angle_deg']))
            rad = float(np.linalg.norm(p - c))
            if rad == 0 or abs(np.dot(p - c, n)) > 1e-9 * max(rad, 1.0):
                raise ValueError(f'{what}: the start point must lie in the arc\'s plane, '
                                 'off centre')
            # tangential and centripetal acceleration each <= a / sqrt 2, so |acc| <= a
            v_arc = min(v, math.sqrt(a * rad / math.sqrt(2)))
            seg = _arc(p, c, n, ang, smooth_profile(abs(ang) * rad, v_arc, a / math.sqrt(2)))
            segs.append(seg)
            p = seg.end
        else:
            raise ValueError(f'{what}: expected line, arc or dwell, got {sorted(s)}')
    return segs


def load_trajectories(path=None) -> dict:
    """{name: TrajectorySpec} of a trajectory data file (default: the package's)."""
    p = Path(path) if path else trajectories_file()
    with open(p, encoding='utf-8') as f:
        raw = yaml.safe_load(f)
    levels = raw.get('speed_levels', {})
    out = {}
    for name, spec in raw['trajectories'].items():
        if 'robot' not in spec:
            raise ValueError(f'{p}: trajectory {name} has no robot')
        out[name] = TrajectorySpec(name, spec, levels)
    return out

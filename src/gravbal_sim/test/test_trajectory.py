"""The trajectory data and its sampling: position, velocity and acceleration agree by finite
differences, every trajectory closes, the limits and regions in the data hold."""
import math

import numpy as np
import pytest

from gravbal_analysis.models.description import load_description
from gravbal_sim.trajectory import load_trajectories, quintic, smooth_profile

SPECS = load_trajectories()
PUMA_REGION = load_description('puma560').analysis_region


def region():
    return PUMA_REGION['lower'], PUMA_REGION['upper']


def built():
    """Every trajectory at every speed level."""
    out = []
    for name, spec in SPECS.items():
        for level in spec.levels or ['']:
            out.append(pytest.param(spec, level, id=f'{name}{"@" + level if level else ""}'))
    return out


def _fd_check(traj, h=1e-7, n=4001):
    t = np.linspace(h, traj.duration - h, n)
    p, v, a = traj.sample_many(t)
    pp, vp, ap = traj.sample_many(t + h)
    pm, vm, am = traj.sample_many(t - h)
    scale_v = max(1.0, np.abs(v).max())
    scale_a = max(1.0, np.abs(a).max())
    assert np.abs((pp - pm) / (2 * h) - v).max() < 1e-6 * scale_v
    assert np.abs((vp - vm) / (2 * h) - a).max() < 1e-5 * scale_a
    # continuity at every segment boundary: left and right limits of p, v and a agree
    eps = 1e-9
    for tb in traj.starts[1:]:
        left, right = traj.sample(tb - eps), traj.sample(tb + eps)
        for x, y in zip(left, right):
            assert np.abs(x - y).max() < 1e-6


@pytest.mark.parametrize('spec, level', built())
def test_position_velocity_acceleration_consistent(spec, level):
    traj = spec.build(level, region())
    _fd_check(traj)


@pytest.mark.parametrize('spec, level', built())
def test_trajectories_close_and_start_and_end_at_rest(spec, level):
    traj = spec.build(level, region())
    p0, v0, a0 = traj.sample(0.0)
    p1, v1, a1 = traj.sample(traj.duration)
    assert p1 == pytest.approx(p0, abs=1e-12)
    for x in (v0, a0, v1, a1):
        assert np.abs(x).max() < 1e-12


def test_quintic_by_hand():
    # s = 10u^3 - 15u^4 + 6u^5 at u = 1/2: 1/2, ds/dt = 30/16 / T, d2s/dt2 = 0
    s, ds, dds = quintic(1.0, 2.0)
    assert (s, ds, dds) == pytest.approx((0.5, 15 / 16, 0.0))
    s, ds, dds = quintic(0.5, 2.0)   # u = 1/4
    assert s == pytest.approx(10 / 64 - 15 / 256 + 6 / 1024)
    assert dds == pytest.approx(60 * 0.25 * 0.75 * 0.5 / 4)


def test_smooth_profile_reaches_and_respects_its_limits():
    prof = smooth_profile(0.8, 0.79, 1.05)
    t = np.linspace(0, prof.duration, 20001)
    s, v, a = (np.array(x) for x in zip(*(prof(x) for x in t)))
    assert s[-1] == pytest.approx(0.8, abs=1e-12)
    assert v.max() == pytest.approx(0.79, rel=1e-9) and a.max() == pytest.approx(1.05, rel=1e-6)
    assert np.all(v >= -1e-15)
    short = smooth_profile(0.01, 0.79, 1.05)          # too short to reach v
    tt = np.linspace(0, short.duration, 2001)
    assert max(short(x)[1] for x in tt) < 0.79
    assert short(short.duration)[0] == pytest.approx(0.01, abs=1e-15)


def test_pick_and_place_stays_in_the_analysis_region():
    traj = SPECS['puma560_pick_and_place'].build()
    p, _, _ = traj.sample_many(np.linspace(0, traj.duration, 5001))
    lo, hi = np.array(PUMA_REGION['lower']), np.array(PUMA_REGION['upper'])
    axes = [load_description('puma560').joint_index(j) for j in PUMA_REGION['axes']]
    assert np.all(p[:, axes] >= lo - 1e-12) and np.all(p[:, axes] <= hi + 1e-12)
    assert np.ptp(p[:, 0]) == pytest.approx(1.2)        # joint 1 swings between pick and place


def test_raster_sweeps_the_whole_region():
    traj = SPECS['puma560_workspace_raster'].build('', region())
    p, _, _ = traj.sample_many(np.linspace(0, traj.duration, 20001))
    lo, hi = PUMA_REGION['lower'], PUMA_REGION['upper']
    assert p[:, 1].min() == pytest.approx(lo[0]) and p[:, 1].max() == pytest.approx(hi[0])
    assert p[:, 2].min() == pytest.approx(lo[1]) and p[:, 2].max() == pytest.approx(hi[1])
    assert np.all(p[:, 0] == 0.0)


@pytest.mark.parametrize('name', ['delta_fig14_line_circle', 'delta_table8_line'])
@pytest.mark.parametrize('level', ['table2_slow', 'table2_medium', 'table2_fast'])
def test_delta_speed_levels_bound_speed_and_acceleration(name, level):
    traj = SPECS[name].build(level)
    lv = SPECS[name].speed_levels[level]
    _, v, a = traj.sample_many(np.linspace(0, traj.duration, 40001))
    speed, acc = np.linalg.norm(v, axis=1), np.linalg.norm(a, axis=1)
    assert speed.max() <= lv['v'] * (1 + 1e-9)
    assert acc.max() <= lv['a'] * (1 + 1e-9)
    if name == 'delta_table8_line':     # the 800 mm line is long enough to reach Table 2's v
        assert speed.max() == pytest.approx(lv['v'], rel=1e-9)


def test_table8_points_lie_on_an_800_mm_line():
    pts = np.array(SPECS['delta_table8_line'].raw['table8_points_mm']) / 1000.0
    traj = SPECS['delta_table8_line'].build()
    p0, p1 = traj.start, traj.segments[0].end
    assert p0 == pytest.approx(pts[0]) and p1 == pytest.approx(pts[-1])
    u = (p1 - p0) / np.linalg.norm(p1 - p0)
    off = (pts - p0) - np.outer((pts - p0) @ u, u)
    assert np.linalg.norm(off, axis=1).max() < 1.5e-3       # within 1.5 mm of the line
    assert np.linalg.norm(p1 - p0) == pytest.approx(0.8, abs=0.005)


def test_fig14_path_is_the_delta_data_files_reconstruction():
    rec = load_description('delta').trajectory      # gravbal_analysis/data/delta.yaml
    top, bottom, centre = (np.array(rec[k], float) for k in
                           ('line_top', 'line_bottom', 'circle_centre'))
    traj = SPECS['delta_fig14_line_circle'].build('table2_slow')
    line, arc = traj.segments[0], next(s for s in traj.segments if s.kind == 'arc')
    assert line.start == pytest.approx(top) and line.end == pytest.approx(bottom)
    t = np.linspace(0, arc.duration, 1001)
    p = np.array([arc.sample(x)[0] for x in t])
    rho = np.linalg.norm(bottom - centre)
    assert np.linalg.norm(p - centre, axis=1) == pytest.approx(rho, abs=1e-12)
    assert p[:, 2] == pytest.approx(centre[2], abs=1e-12)
    # the full turn: the angle covered is 2 pi
    ang = np.unwrap(np.arctan2(p[:, 1] - centre[1], p[:, 0] - centre[0]))
    assert abs(ang[-1] - ang[0]) == pytest.approx(2 * math.pi, abs=1e-9)


def test_bad_specs_are_rejected(tmp_path):
    f = tmp_path / 't.yaml'
    f.write_text('speed_levels: {s: {a: 1.0, v: 1.0}}\ntrajectories:\n'
                 '  a: {robot: puma560, space: joint,\n'
                 '      waypoints: [{q: [0, 0, 0]}, {q: [1, 1], move: 1}]}\n'
                 '  b: {robot: puma560, space: joint,\n'
                 '      waypoints: [{q: [0, 0, 0]}, {q: [1, 1, 1], move: -1}]}\n'
                 '  c: {robot: delta, space: cartesian, speed_levels: [s], start: [0, 0, 0],'
                 ' segments: [{line: [0, 0, 1]}]}\n')
    specs = load_trajectories(f)
    with pytest.raises(ValueError, match='expected 3'):
        specs['a'].build()
    with pytest.raises(ValueError, match='positive'):
        specs['b'].build()
    with pytest.raises(ValueError, match='unknown speed level'):
        specs['c'].build('fast')

"""Robot descriptions: the one loader of gravbal's robot data files (YAML under ``data/``).

A description is plain data (dataclasses of floats); :mod:`gravbal_analysis.models.serial_arm`
turns it into a Pinocchio model. The file ``data/puma560.yaml`` documents how Cheng 2011
Tables 2-6 are read.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import yaml

__all__ = ['JointSpec', 'PointMass', 'EndPoint', 'RobotDescription', 'load_description',
           'data_dir', 'DeltaGeometry', 'DeltaMasses', 'DeltaDescription', 'BeamSection',
           'DeltaStiffnessData', 'ROD_JOINTS', 'PlanarLink', 'ParallelDriveDescription']


def data_dir() -> Path:
    """Directory holding the robot data files.

    ``GRAVBAL_DATA_DIR`` overrides; otherwise the package's installed share directory, falling back
    to the source tree's ``data/`` (tests run from source).
    """
    env = os.environ.get('GRAVBAL_DATA_DIR')
    if env:
        return Path(env)
    here = Path(__file__).resolve().parent
    candidates = [here.parents[1] / 'data']
    try:  # installed layout: <prefix>/share/gravbal_analysis/data
        from ament_index_python.packages import get_package_share_directory
        candidates.insert(0, Path(get_package_share_directory('gravbal_analysis')) / 'data')
    except Exception:  # noqa: BLE001 - not installed or no ament index: use the source tree
        pass
    for c in candidates:
        if c.is_dir():
            return c
    return candidates[-1]


@dataclass(frozen=True)
class JointSpec:
    """A revolute joint in Craig's modified D-H form and the link it carries."""

    name: str
    alpha_prev: float          # rad
    a_prev: float              # m
    d: float                   # m
    torque_limit: float        # N m
    mass: float                # kg
    r: tuple                   # centre of mass as tabulated (see data file), m
    inertia: tuple             # (Ixx, Iyy, Izz) about the centre of mass, kg m^2


@dataclass(frozen=True)
class EndPoint:
    """The point whose acceleration is evaluated (Cheng eq. 13: frame n)."""

    parent: str
    alpha_prev: float
    a_prev: float
    d: float


@dataclass(frozen=True)
class PointMass:
    name: str
    frame: str                 # 'end_point' or a joint name
    mass: float
    r: tuple


@dataclass(frozen=True)
class RobotDescription:
    name: str
    description: str
    gravity: tuple
    joints: tuple
    end_point: EndPoint
    point_masses: tuple = ()
    balancing: dict = field(default_factory=dict)
    thesis_reading: dict = field(default_factory=dict)
    error_model: dict = field(default_factory=dict)
    analysis_region: dict = field(default_factory=dict)
    path: str = ''

    @property
    def joint_names(self) -> list:
        return [j.name for j in self.joints]

    @property
    def torque_limits(self):
        return [j.torque_limit for j in self.joints]

    def joint_index(self, name: str) -> int:
        try:
            return self.joint_names.index(name)
        except ValueError:
            raise KeyError(f'{self.name} has no joint {name!r} '
                           f'(joints: {self.joint_names})') from None


def _vec(x, n, what):
    v = tuple(float(e) for e in x)
    if len(v) != n or not all(math.isfinite(e) for e in v):
        raise ValueError(f'{what}: expected {n} finite numbers, got {x!r}')
    return v


def load_description(name_or_path: str) -> RobotDescription:
    """Load a robot description by name (``puma560``, ``delta``) or by path to a YAML file.

    Returns a RobotDescription (serial arm), a DeltaDescription for a ``kind: delta`` file, or
    a ParallelDriveDescription for a ``kind: parallel_drive`` file.
    """
    p = Path(name_or_path)
    if p.suffix not in ('.yaml', '.yml'):
        p = data_dir() / f'{name_or_path}.yaml'
    if not p.is_file():
        raise FileNotFoundError(f'no robot description file {p}')
    with open(p, encoding='utf-8') as f:
        raw = yaml.safe_load(f)
    if isinstance(raw, dict) and raw.get('kind') == 'delta':
        return _load_delta(raw, p)
    if isinstance(raw, dict) and raw.get('kind') == 'parallel_drive':
        return _load_parallel_drive(raw, p)
    try:
        joints = tuple(
            JointSpec(name=j['name'], alpha_prev=math.radians(float(j['alpha_prev_deg'])),
                      a_prev=float(j['a_prev']), d=float(j['d']),
                      torque_limit=float(j['torque_limit']), mass=float(j['link']['mass']),
                      r=_vec(j['link']['r'], 3, f"{j['name']}.r"),
                      inertia=_vec(j['link']['inertia'], 3, f"{j['name']}.inertia"))
            for j in raw['joints'])
        e = raw['end_point']
        end = EndPoint(parent=e['parent'], alpha_prev=math.radians(float(e['alpha_prev_deg'])),
                       a_prev=float(e['a_prev']), d=float(e['d']))
        pms = tuple(PointMass(name=m['name'], frame=m['frame'], mass=float(m['mass']),
                              r=_vec(m['r'], 3, f"{m['name']}.r"))
                    for m in raw.get('point_masses', []))
        desc = RobotDescription(name=raw['name'], description=raw.get('description', ''),
                                gravity=_vec(raw['gravity'], 3, 'gravity'), joints=joints,
                                end_point=end, point_masses=pms,
                                balancing=raw.get('balancing', {}),
                                thesis_reading=raw.get('thesis_reading', {}),
                                error_model=raw.get('error_model', {}),
                                analysis_region=raw.get('analysis_region', {}), path=str(p))
    except (KeyError, TypeError) as exc:
        raise ValueError(f'{p}: malformed robot description ({exc!r})') from exc
    for j in desc.joints:
        if j.torque_limit <= 0 or j.mass < 0:
            raise ValueError(f'{p}: {j.name} needs a positive torque limit and a mass >= 0')
    return desc


# -- parallel robots: the Delta of Baradat et al. 2008 (data/delta.yaml) ---------------------------

@dataclass(frozen=True)
class DeltaGeometry:
    """Delta geometry (m, deg); only base_radius - platform_radius enters the model."""

    base_radius: float              # R: actuator axes' distance from the base centre
    platform_radius: float          # r: parallelogram ends' distance from the platform centre P
    arm_length: float               # l_AiBi
    forearm_length: float           # l_BiCi (parallelogram)
    actuator_angles_deg: tuple      # phi_i of the three actuators about the vertical axis


@dataclass(frozen=True)
class DeltaMasses:
    """Masses (kg) and centres (fraction of the link from its first end) of sec. 3.1."""

    arm: float                      # m_1i, centre P_1i
    arm_centre: float               # l_AiP1i / l_AiBi
    arm_inertia: float              # kg m^2 about the actuator axis (dynamics only)
    forearm: float                  # m_2i, parallelogram, centre P_2i
    forearm_centre: float           # l_BiP2i / l_BiCi
    elbow: float                    # m_3i, joint at B_i
    platform: float                 # m, platform + joints + device, centre P


#: rod-end joints of the parallelograms the stiffness model knows (models/delta_stiffness.py)
ROD_JOINTS = ('spherical',)


@dataclass(frozen=True)
class BeamSection:
    """A link's cross-section as a beam (Baradat et al. 2008, Table 4), SI units."""

    area: float                     # m^2
    second_moment_y: float          # m^4, about the section's local y axis
    second_moment_z: float          # m^4, about its local z axis
    torsion_constant: float         # m^4 (Saint-Venant J; I_y + I_z for a round tube)
    shear_coefficient: float        # kappa: shear area kappa A (Timoshenko); 0 = Euler-Bernoulli


@dataclass(frozen=True)
class DeltaStiffnessData:
    """Link parameters of sec. 5 (Table 4) and the stiffness model's reconstructed choices."""

    youngs_modulus: float           # E, Pa
    poisson_ratio: float            # nu; G = E / (2 (1 + nu))
    arm: BeamSection                # links A_iB_i
    rod: BeamSection                # one rod of a parallelogram
    rod_spacing: float              # d, m: the rods at B_i +- (d/2) v_i and C_i +- (d/2) v_i
    rod_joints: str                 # 'spherical': ball joints at both rod ends
    payload: float                  # kg, sec. 5: the medical device, part of masses.platform
    plane_z: float                  # m, altitude of Fig. 11 and Table 5

    @property
    def shear_modulus(self) -> float:
        return self.youngs_modulus / (2.0 * (1.0 + self.poisson_ratio))


@dataclass(frozen=True)
class DeltaDescription:
    """A Delta robot as data (``kind: delta``); :mod:`gravbal_analysis.delta` models it."""

    name: str
    description: str
    gravity: tuple
    geometry: DeltaGeometry
    masses: DeltaMasses
    joint_names: tuple
    torque_limits: tuple            # N m per actuator (acceleration radius)
    workspace: dict                 # region the pantograph force is optimised over (eqs. 10-12)
    trajectory: dict                # the dynamic cases' path and timing (eqs. 15-21, Table 2)
    paper: dict                     # the paper's printed results, for comparison
    path: str = ''
    kind: str = 'delta'
    stiffness: DeltaStiffnessData | None = None   # sec. 5 (Table 4); None: no stiffness model
    analysis_region: dict = field(default_factory=dict)   # platform positions x, y, z (m)


def _load_delta(raw: dict, p: Path) -> DeltaDescription:
    def num(d, k, positive=True):
        v = float(d[k])
        if not math.isfinite(v) or (positive and v <= 0) or v < 0:
            raise ValueError(f'{p}: {k} must be a {"positive" if positive else ">= 0"} number, '
                             f'got {d[k]!r}')
        return v

    try:
        g, m, a = raw['geometry'], raw['masses'], raw['actuators']
        geom = DeltaGeometry(base_radius=num(g, 'base_radius', False),
                             platform_radius=num(g, 'platform_radius', False),
                             arm_length=num(g, 'arm_length'),
                             forearm_length=num(g, 'forearm_length'),
                             actuator_angles_deg=_vec(g['actuator_angles_deg'], 3,
                                                      'actuator_angles_deg'))
        masses = DeltaMasses(**{k: num(m, k, False) for k in (
            'arm', 'arm_centre', 'arm_inertia', 'forearm', 'forearm_centre', 'elbow',
            'platform')})
        names = tuple(str(n) for n in a['names'])
        limits = _vec(a['torque_limit'], 3, 'actuators.torque_limit')
        desc = DeltaDescription(name=raw['name'], description=raw.get('description', ''),
                                gravity=_vec(raw['gravity'], 3, 'gravity'), geometry=geom,
                                masses=masses, joint_names=names, torque_limits=limits,
                                workspace=dict(raw['workspace']),
                                trajectory=dict(raw.get('trajectory', {})),
                                paper=dict(raw.get('paper', {})), path=str(p),
                                stiffness=(_delta_stiffness(raw['stiffness'], p, num)
                                           if 'stiffness' in raw else None),
                                analysis_region=dict(raw.get('analysis_region') or {}))
    except (KeyError, TypeError) as exc:
        raise ValueError(f'{p}: malformed Delta description ({exc!r})') from exc
    if len(names) != 3 or min(limits) <= 0:
        raise ValueError(f'{p}: a Delta needs 3 actuator names and 3 positive torque limits')
    if not (0 <= masses.arm_centre <= 1 and 0 <= masses.forearm_centre <= 1):
        raise ValueError(f'{p}: arm_centre and forearm_centre are fractions in [0, 1]')
    if desc.stiffness is not None and desc.stiffness.payload > masses.platform:
        raise ValueError(f'{p}: stiffness.payload ({desc.stiffness.payload} kg) is part of '
                         f'masses.platform ({masses.platform} kg) and cannot exceed it')
    return desc


def _delta_stiffness(s: dict, p: Path, num) -> DeltaStiffnessData:
    """The ``stiffness`` section of a Delta file (Table 4 and the model's choices)."""
    def section(d, what):
        try:
            sec = BeamSection(**{k: num(d, k, k == 'area' or k.startswith(('second', 'torsion')))
                                 for k in ('area', 'second_moment_y', 'second_moment_z',
                                           'torsion_constant', 'shear_coefficient')})
        except KeyError as exc:
            raise ValueError(f'{p}: stiffness.{what} needs {exc.args[0]}') from None
        return sec

    nu = float(s['poisson_ratio'])
    if not -1.0 < nu < 0.5:
        raise ValueError(f'{p}: poisson_ratio must lie in (-1, 0.5), got {nu}')
    joints = str(s.get('rod_joints', 'spherical'))
    if joints not in ROD_JOINTS:
        raise ValueError(f'{p}: rod_joints {joints!r}: the stiffness model knows '
                         f'{", ".join(ROD_JOINTS)}')
    z = float(s['plane_z'])
    if not math.isfinite(z):
        raise ValueError(f'{p}: plane_z must be a finite number, got {s["plane_z"]!r}')
    return DeltaStiffnessData(youngs_modulus=num(s, 'youngs_modulus'), poisson_ratio=nu,
                              arm=section(s['arm'], 'arm'), rod=section(s['rod'], 'rod'),
                              rod_spacing=num(s, 'rod_spacing'), rod_joints=joints,
                              payload=num(s, 'payload', False), plane_z=z)


# -- planar parallel-drive arms: Mahjoub 1990 Figs. 3.4, 6.1, 6.8, 6.15, 6.22 ------------------

@dataclass(frozen=True)
class PlanarLink:
    """One link of a planar parallel-drive arm (Mahjoub 1990 Fig. 3.4)."""

    name: str
    length: float              # L_i, m, joint to joint (link 2: elbow to end point)
    mass: float                # m_i, kg
    com: float                 # h_i, m, centre of mass along the link from its joint (may be < 0)
    inertia: float             # I_i, kg m^2, about the centre of mass, normal to the plane


@dataclass(frozen=True)
class ParallelDriveDescription:
    """A two-link arm in a vertical plane, both links driven from the base (a parallel drive).

    ``kind: parallel_drive``. The positions are the absolute angles of the links from the
    horizontal (Mahjoub's theta_1, theta_2); :mod:`gravbal_analysis.models.parallel_drive`
    models it.
    """

    name: str
    description: str
    gravity: tuple             # m/s^2, base frame (z up): (0, 0, -g0)
    links: tuple               # two PlanarLink: lower arm, upper arm
    payload: float             # m_p, kg, point mass at the end of link 2 (eq. 3.2)
    joint_names: tuple
    torque_limits: tuple       # N m per motor (force radius, payload, acceleration radius)
    analysis_region: dict
    thesis: dict               # the thesis's printed values, for comparison only
    path: str = ''
    kind: str = 'parallel_drive'
    balancing: dict = field(default_factory=dict)   # counterweight distances (mechanisms)


def _load_parallel_drive(raw: dict, p: Path) -> ParallelDriveDescription:
    def num(d, k, sign=0):
        v = float(d[k])
        if not math.isfinite(v) or (sign > 0 and v <= 0) or (sign == 0 and v < 0):
            raise ValueError(f'{p}: {k} must be a {"positive" if sign > 0 else ">= 0"} number, '
                             f'got {d[k]!r}')
        return v

    try:
        links = tuple(PlanarLink(name=str(e['name']), length=num(e, 'length', 1),
                                 mass=num(e, 'mass'), com=num(e, 'com', -1),
                                 inertia=num(e, 'inertia'))
                      for e in raw['links'])
        a = raw['actuators']
        names = tuple(str(n) for n in a['names'])
        limits = _vec(a['torque_limit'], 2, 'actuators.torque_limit')
        desc = ParallelDriveDescription(
            name=raw['name'], description=raw.get('description', ''),
            gravity=_vec(raw['gravity'], 3, 'gravity'), links=links,
            payload=num(raw, 'payload'), joint_names=names, torque_limits=limits,
            analysis_region=dict(raw.get('analysis_region', {})),
            thesis=dict(raw.get('thesis', {})), path=str(p),
            balancing=dict(raw.get('balancing', {})))
    except (KeyError, TypeError) as exc:
        raise ValueError(f'{p}: malformed parallel-drive description ({exc!r})') from exc
    if len(links) != 2 or len(names) != 2 or min(limits) <= 0:
        raise ValueError(f'{p}: a parallel-drive arm needs 2 links, 2 actuator names and 2 '
                         f'positive torque limits')
    g = desc.gravity
    if g[0] != 0.0 or g[1] != 0.0 or not g[2] < 0.0:
        raise ValueError(f'{p}: gravity must be (0, 0, -g0) with g0 > 0 (base z up), got {g}')
    return desc

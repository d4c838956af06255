"""Serial arms from URDF: the description (what the URDF and its options say) and the model.

``load_urdf(source, text=None, **options)`` reads a URDF file (or the URDF text, as
robot_state_publisher publishes it on ``/robot_description``) and returns a
:class:`UrdfDescription`; :class:`UrdfArm` is its Pinocchio model (``buildModelFromXML``), a
:class:`models.serial_arm.SerialArm` like the D-H arms.

What is taken from the URDF:

* the arm: the movable joints (revolute, continuous, prismatic) of the chain from ``base_link``
  to ``tip_link``, in chain order. Defaults: the root link, and the child of the last movable
  joint reached from it before the tree branches (so a gripper's fingers, two movable joints
  side by side, are off the chain). Every other movable joint is held at 0 and its links' masses
  count (Pinocchio's ``buildReducedModel``);
* torque limits from ``<limit effort>``, position and velocity limits from ``<limit>``;
* the end point: the origin of ``tip_link``, or the frame (link or joint) named ``end_point``;
* the robot's name (its service name) from ``<robot name>``; gravity (0, 0, -9.81) m/s^2 in the
  root link's frame (REP 103: z up).

Options come from a small YAML file beside the URDF, ``<stem>.gravbal.yaml`` (``OPTIONS_SUFFIX``),
and from ``load_urdf``'s keyword arguments, which win: ``name``, ``base_link``, ``tip_link``,
``end_point``, ``gravity``, ``torque_limits`` ({joint: N m}, replacing ``<limit effort>``),
``balancing`` (``joints``: the balanced joints; a section per mechanism, by its registered
name (:mod:`mechanisms.registry`), e.g. ``counterweight: {distance}``, ``parallelogram: {lp,
lc}``: a number for every balanced joint, a list, or {joint: value}; ``mixed``: designs mixed
per joint by name, ``{name: {joint: mechanism}}``, :mod:`mechanisms.spec`),
``analysis_region`` and ``error_model`` (as in data/puma560.yaml; a URDF has neither).
docs/urdf.md documents them.

Every URDF first passes the checks of :mod:`models.description_limits` (size, UTF-8, no DTD
or entity, element count and nesting, link and joint counts, names, finite numbers, masses and
inertias, the tree and its depth), which refuse it with a message naming the limit or the
defect; Pinocchio's first parse of it runs on a thread with a big stack (its parser recurses
once per chain level). A URDF gravbal cannot use raises :class:`UrdfError` naming the cause:
not XML or not a ``<robot>``, a floating or planar joint (a floating base), a link with two
parents or a loop (a closed chain), no movable joint on the chain, a chain link without
``<inertial>``, a joint without a positive effort limit, a mimic joint on the chain, a
joint-space inertia that is singular (a joint that moves no mass or inertia).
"""
from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin
import yaml

from .description_limits import UrdfError, check_urdf, run_with_stack
from .serial_arm import SerialArm

__all__ = ['UrdfError', 'UrdfDescription', 'UrdfArm', 'load_urdf', 'options_path',
           'OPTIONS_SUFFIX', 'OPTIONS']

OPTIONS_SUFFIX = '.gravbal.yaml'
#: the options a URDF robot takes (from the YAML beside it or from load_urdf's arguments)
OPTIONS = ('name', 'description', 'base_link', 'tip_link', 'end_point', 'gravity',
           'torque_limits', 'balancing', 'analysis_region', 'error_model')
MOVABLE = ('revolute', 'continuous', 'prismatic')
JOINT_TYPES = MOVABLE + ('fixed', 'floating', 'planar')
DEFAULT_GRAVITY = (0.0, 0.0, -9.81)


@dataclass(frozen=True)
class UrdfDescription:
    """A serial arm described by a URDF and its options (see the module doc)."""

    name: str
    description: str
    urdf: str                        # the URDF text, as read
    base_link: str
    tip_link: str
    end_point: str                   # frame (link or joint name) whose origin is the end point
    joint_names: tuple               # the chain's movable joints, in chain order
    joint_types: tuple               # 'revolute' | 'continuous' | 'prismatic'
    torque_limits: tuple             # N m (N for prismatic joints)
    lower: tuple                     # position limits (rad or m; -inf/inf for continuous)
    upper: tuple
    velocity_limits: tuple           # rad/s or m/s; inf where the URDF gives none
    held_joints: tuple               # movable joints off the chain, held at 0
    end_carried: tuple = ()          # fixed joints whose links hang from the end point
    gravity: tuple = DEFAULT_GRAVITY
    balancing: dict = field(default_factory=dict)
    thesis_reading: dict = field(default_factory=dict)
    error_model: dict = field(default_factory=dict)
    analysis_region: dict = field(default_factory=dict)
    path: str = ''                   # the URDF file, or the topic it came from
    options_path: str = ''           # the options file read, if any
    kind: str = 'urdf'
    warnings: tuple = ()             # what the checks report without refusing (inertias)

    def joint_index(self, name: str) -> int:
        try:
            return self.joint_names.index(name)
        except ValueError:
            raise KeyError(f'{self.name} has no joint {name!r} (joints: '
                           f'{list(self.joint_names)})') from None

    @property
    def options_hint(self) -> str:
        """Where the data a URDF lacks goes (for error messages)."""
        if self.path and Path(self.path).is_file():
            return f'{options_path(self.path).name} beside {self.path}'
        return (f'the options of {self.path} (a <name>{OPTIONS_SUFFIX} file, see '
                'docs/urdf.md)')


@dataclass
class _Joint:
    name: str
    type: str
    parent: str
    child: str
    limit: dict
    mimic: bool


def options_path(urdf_path) -> Path:
    """The options file beside a URDF: ``<stem>.gravbal.yaml``."""
    p = Path(urdf_path)
    return p.with_name(p.stem + OPTIONS_SUFFIX)


def _parse(text, source: str):
    """The checked URDF (models.description_limits: size, encoding, no DTD, counts, names,
    numbers, inertias, the tree and its depth) and its joints."""
    checked = check_urdf(text, source)
    joints = []
    for el in checked.joints:                # direct children only (not ros2_control's)
        t = el.get('type', '')
        name = el.get('name')
        if t not in JOINT_TYPES:
            raise UrdfError(f'{source}: joint {name} has an unknown type {t!r}')
        lim = el.find('limit')
        joints.append(_Joint(name, t, el.find('parent').get('link'),
                             el.find('child').get('link'),
                             dict(lim.attrib) if lim is not None else {},
                             el.find('mimic') is not None))
    return checked, joints


def _tree(checked, joints, source):
    """parent joint of every link; the root link. Rejects floating bases (the checks refused
    closed chains, links with two parents and undefined links)."""
    floating = [j.name for j in joints if j.type in ('floating', 'planar')]
    if floating:
        raise UrdfError(f'{source}: floating base: joint {", ".join(floating)} is floating or '
                        'planar; gravbal needs a fixed-base arm (revolute, continuous, '
                        'prismatic and fixed joints)')
    by_child = {j.child: j for j in joints}
    return {c: by_child[c] for c in checked.parent_of}, checked.root_link


def _default_tip(base, joints, source):
    """Child of the last movable joint reached from ``base`` before the tree branches."""
    children = {}
    for j in joints:
        children.setdefault(j.parent, []).append(j)

    def has_movable(joint):
        stack = [joint]
        while stack:
            j = stack.pop()
            if j.type in MOVABLE:
                return True
            stack.extend(children.get(j.child, []))
        return False

    link, tip = base, None
    while True:
        branches = [j for j in children.get(link, []) if has_movable(j)]
        if len(branches) != 1:
            break
        j = branches[0]
        if j.type in MOVABLE:
            tip = j.child
        link = j.child
    if tip is None:
        raise UrdfError(f'{source}: no movable joint (revolute, continuous, prismatic) below '
                        f'{base}' + (f' before the tree branches at {link}: name tip_link'
                                     if children.get(link) else ''))
    return tip


def _read_options(options_file, given: dict, source: str) -> tuple:
    opts = {}
    path = ''
    if options_file is not None and Path(options_file).is_file():
        path = str(options_file)
        with open(options_file, encoding='utf-8') as f:
            raw = yaml.safe_load(f) or {}
        if not isinstance(raw, dict):
            raise UrdfError(f'{path}: the options file must be a mapping')
        opts.update(raw)
    opts.update({k: v for k, v in given.items() if v not in (None, '', [], {})})
    unknown = sorted(set(opts) - set(OPTIONS))
    if unknown:
        raise UrdfError(f'{path or source}: unknown options {", ".join(unknown)} (known: '
                        f'{", ".join(OPTIONS)})')
    return opts, path


def _number(x, what, source, positive=False):
    try:
        v = float(x)
    except (TypeError, ValueError):
        raise UrdfError(f'{source}: {what} is not a number: {x!r}') from None
    if math.isnan(v) or (positive and not v > 0):
        raise UrdfError(f'{source}: {what} must be {"a positive" if positive else "a"} number, '
                        f'got {x!r}')
    return v


def load_urdf(source: str, text: str | None = None, options_file=None,
              **options) -> UrdfDescription:
    """The description of a URDF file (``source``), or of URDF ``text`` received from
    ``source`` (a topic name). ``options_file`` defaults to ``<stem>.gravbal.yaml`` beside a
    file; ``options`` override it. Raises UrdfError naming what is wrong."""
    if text is None:
        p = Path(source)
        if not p.is_file():
            raise FileNotFoundError(f'no URDF file {p}')
        text = p.read_bytes()            # checked (size, UTF-8) by models.description_limits
        if options_file is None:
            options_file = options_path(p)
    opts, opts_path = _read_options(options_file, options, source)
    checked, joints = _parse(text, source)
    xml_root, links, text = checked.root, checked.links, checked.text
    parent_of, root = _tree(checked, joints, source)
    base = str(opts.get('base_link') or root)
    if base not in links:
        raise UrdfError(f'{source}: base_link {base!r} is not a link of the URDF')
    tip = str(opts.get('tip_link') or _default_tip(base, joints, source))
    if tip not in links:
        raise UrdfError(f'{source}: tip_link {tip!r} is not a link of the URDF')
    path, cur = [], tip
    while cur != base:
        if cur not in parent_of:
            raise UrdfError(f'{source}: tip_link {tip} is not below base_link {base}')
        path.append(parent_of[cur])
        cur = parent_of[cur].parent
    chain = [j for j in reversed(path) if j.type in MOVABLE]
    if not chain:
        raise UrdfError(f'{source}: no movable joint (revolute, continuous, prismatic) between '
                        f'{base} and {tip}')
    mimic = [j.name for j in chain if j.mimic]
    if mimic:
        raise UrdfError(f'{source}: joint {", ".join(mimic)} on the chain mimics another joint;'
                        ' gravbal needs independent joints (move tip_link or base_link)')
    bare = [f'{j.child} (moved by {j.name})' for j in chain
            if links[j.child].find('inertial') is None]
    if bare:
        raise UrdfError(f'{source}: missing inertials: link {", ".join(bare)} has no '
                        '<inertial>; gravbal needs every moving link\'s mass and inertia')
    names = tuple(j.name for j in chain)
    limits_override = opts.get('torque_limits') or {}
    if not isinstance(limits_override, dict) or set(limits_override) - set(names):
        raise UrdfError(f'{opts_path or source}: torque_limits must map joints of the chain '
                        f'({", ".join(names)}) to N m, got {limits_override!r}')
    effort, lower, upper, vel, missing = [], [], [], [], []
    for j in chain:
        e = limits_override.get(j.name, j.limit.get('effort', 0.0))
        e = _number(e, f'the effort limit of {j.name}', source)
        if not e > 0:
            missing.append(j.name)
        effort.append(e)
        if j.type == 'continuous':
            lower.append(-math.inf)
            upper.append(math.inf)
        else:
            lower.append(_number(j.limit.get('lower', 0.0), f'{j.name} lower', source))
            upper.append(_number(j.limit.get('upper', 0.0), f'{j.name} upper', source))
        v = _number(j.limit.get('velocity', 0.0), f'{j.name} velocity', source)
        vel.append(v if v > 0 else math.inf)
    if missing:
        raise UrdfError(f'{source}: joint {", ".join(missing)} has no <limit effort> > 0: the '
                        'acceleration radius needs torque limits; give them as torque_limits '
                        f'in {Path(source).stem}{OPTIONS_SUFFIX}')
    gravity = opts.get('gravity', DEFAULT_GRAVITY)
    try:
        gravity = tuple(_number(x, 'gravity', source) for x in gravity)
    except TypeError:
        raise UrdfError(f'{source}: gravity must be 3 numbers, got {gravity!r}') from None
    if len(gravity) != 3 or not np.linalg.norm(gravity) > 0:
        raise UrdfError(f'{source}: gravity must be 3 numbers, not all zero, got {gravity}')
    end = str(opts.get('end_point') or tip)
    by_name = {j.name: j for j in joints}
    end_link = by_name[end].child if end in by_name else end
    carried, stack = [], [end_link]
    while stack:                     # links fixed to the end point's link, and below it
        ln = stack.pop()
        for j in joints:
            if j.parent == ln and j.type == 'fixed':
                carried.append(j.name)
                stack.append(j.child)
    if end_link in parent_of and parent_of[end_link].type == 'fixed':
        carried.append(parent_of[end_link].name)     # the end link's own inertia
    balancing = dict(opts.get('balancing') or {})
    for key, section in balancing.items():      # each mechanism's section, a copy
        if isinstance(section, dict):
            balancing[key] = dict(section)
    return UrdfDescription(
        name=str(opts.get('name') or xml_root.get('name') or Path(source).stem),
        description=str(opts.get('description') or f'URDF arm from {source}'), urdf=text,
        base_link=base, tip_link=tip, end_point=end, joint_names=names,
        joint_types=tuple(j.type for j in chain), torque_limits=tuple(effort),
        lower=tuple(lower), upper=tuple(upper), velocity_limits=tuple(vel),
        held_joints=tuple(j.name for j in joints if j.type in MOVABLE and j.name not in names),
        end_carried=tuple(carried),
        gravity=gravity, balancing=balancing, error_model=dict(opts.get('error_model') or {}),
        analysis_region=dict(opts.get('analysis_region') or {}), path=str(source),
        options_path=opts_path, warnings=checked.warnings)


def _pinocchio_xml(text: str) -> str:
    """The URDF with continuous joints written as revolute ones (one coordinate each, the
    angle, instead of Pinocchio's (cos, sin) pair); the dynamics are the same."""
    root = ET.fromstring(text)
    for el in root.findall('joint'):
        if el.get('type') == 'continuous':
            el.set('type', 'revolute')
            lim = el.find('limit')
            if lim is None:
                lim = ET.SubElement(el, 'limit')
            lim.set('lower', '-1e9')
            lim.set('upper', '1e9')
            lim.set('effort', lim.get('effort', '0'))
            lim.set('velocity', lim.get('velocity', '0'))
    return ET.tostring(root, encoding='unicode')


def _nominal_model(desc: UrdfDescription):
    """Pinocchio model of the chain (other movable joints held at 0) and its end frame id.
    Pinocchio's parser recurses once per chain level: it runs on a thread with a big stack
    (models.description_limits.run_with_stack; the chain depth was checked)."""
    try:
        full = run_with_stack(pin.buildModelFromXML, _pinocchio_xml(desc.urdf))
    except Exception as exc:  # noqa: BLE001 - Pinocchio's parser raises plain RuntimeError
        raise UrdfError(f'{desc.path}: Pinocchio cannot build the model: {exc}') from exc
    held = [full.getJointId(n) for n in desc.held_joints if full.existJointName(n)]
    model = pin.buildReducedModel(full, held, pin.neutral(full)) if held else full
    model.name = desc.name
    model.gravity = pin.Motion(np.array(desc.gravity, float), np.zeros(3))
    got = tuple(model.names[k] for k in range(1, model.njoints))
    if got != desc.joint_names:
        raise UrdfError(f'{desc.path}: the model\'s joints {got} are not the chain '
                        f'{desc.joint_names} (a movable joint above base_link?)')
    if not model.existFrame(desc.end_point):
        raise UrdfError(f'{desc.path}: end_point {desc.end_point!r} is not a link or joint of '
                        'the URDF')
    f = model.frames[model.getFrameId(desc.end_point)]
    end = model.addFrame(pin.Frame('gravbal_end_point', f.parentJoint, 0, f.placement,
                                   pin.FrameType.OP_FRAME))
    carried = [k for k, fr in enumerate(model.frames) if fr.type == pin.FrameType.FIXED_JOINT
               and fr.name in desc.end_carried and fr.parentJoint == f.parentJoint]
    return model, end, carried


class UrdfArm(SerialArm):
    """The Pinocchio model of a URDF arm (see the module doc), optionally with extra point
    masses and other joint placements (``SerialArm.with_masses``, ``with_placements``)."""

    def __init__(self, desc: UrdfDescription, extra_masses=(), placements=None, _nominal=None):
        nominal = _nominal or _nominal_model(desc)
        self._nominal = nominal
        model = pin.Model(nominal[0])
        end, carried = nominal[1], nominal[2]
        if placements is not None:
            for k, X in enumerate(placements[0], 1):
                model.jointPlacements[k] = X
            # the links fixed to the end point move with it (as a D-H arm's end-point masses)
            delta = placements[1] * model.frames[end].placement.inverse()
            jid = model.frames[end].parentJoint
            for k in carried:
                fr = model.frames[k]
                inertia = fr.placement.act(fr.inertia)
                model.inertias[jid] = model.inertias[jid] - inertia + delta.act(inertia)
            model.frames[end].placement = placements[1]
        self.extra_masses = tuple(extra_masses)
        self._append_extra_masses(model)
        self._setup(desc, model, end, desc.torque_limits, extra_masses, placements)
        self.position_limits = (np.array(desc.lower, float), np.array(desc.upper, float))
        self.velocity_limits = np.array(desc.velocity_limits, float)
        if _nominal is None:
            self._check_inertia()

    def _derive(self, extra_masses, placements) -> 'UrdfArm':
        return UrdfArm(self.desc, extra_masses, placements, self._nominal)

    def _check_inertia(self):
        M = self.terms(np.zeros((1, self.nq))).M[0]
        if not np.all(np.linalg.eigvalsh(M) > 1e-12 * max(1.0, np.max(np.abs(M)))):
            idle = [n for n, m in zip(self.joint_names, np.diag(M)) if not m > 0]
            raise UrdfError(f'{self.desc.path}: the joint-space inertia is singular'
                            + (f': joint {", ".join(idle)} moves no mass or inertia' if idle
                               else ' at the zero posture') + ' (check the <inertial> elements)')

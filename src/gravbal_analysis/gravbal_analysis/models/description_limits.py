"""The checks every robot description (URDF) passes before Pinocchio, or any parser but expat,
sees it: from a file, a parameter or the ``/robot_description`` topic.

``check_urdf(data, source)`` takes the document (bytes or str) and returns a
:class:`CheckedUrdf` (the parsed tree, its links and joints, the tree's parents and root, the
chain depth), or raises :class:`DescriptionRefused` whose message names the limit or the
defect, e.g. ``robot description refused: 5,000 links > the limit of 1,000 (max_links)``. In
order, cheapest first, each before anything that a hostile document could make expensive:

1. size: at most ``max_bytes`` bytes (a longer str is refused before it is encoded);
2. encoding: UTF-8 (the byte offset of the first bad byte is named); ROS strings are UTF-8;
3. a streaming scan with expat alone (no tree is built): no DTD (``<!DOCTYPE``), no entity
   declaration and no external entity: an entity bomb ("billion laughs") is refused at its
   ``<!DOCTYPE``, before any expansion (this is gravbal's one check for it; expat 2.5's own
   amplification limit is behind it); at most ``max_elements`` elements, nested at most
   ``max_depth`` deep (the scan stops at the first element over either limit);
4. then the tree (xml.etree, which the scan made safe: bounded and without entities): a
   ``<robot>`` root; at most ``max_links`` links and ``max_joints`` joints; names (robot, links,
   joints): present, 1 to ``max_name_length`` printable characters without white space, unique
   among the links and among the joints;
5. numbers of every link and joint (origin, axis, mass, inertia, limit, dynamics, mimic,
   safety_controller, calibration, geometry): decimal and finite (no ``nan``, ``inf``), with the
   count the element needs (3 for a vector); masses >= 0 (URDF allows 0: frames, our PUMA's
   link 1); inertia matrices (symmetric by construction: six values) positive semi-definite
   within ``inertia_tolerance`` (kg m^2, plus the same fraction of the largest principal
   moment). The triangle inequality of the principal moments (I1 + I2 >= I3) is checked within
   the same tolerance but only reported (``CheckedUrdf.warnings``): published data violate it,
   gravbal's own PUMA 560 (Cheng 2011 Table 4: link 1 has only I_zz, link 3 0.066 + 0.0125 <
   0.086 kg m^2) and 16 of the 139 URDFs of example-robot-data 6.0.0 (ANYmal, PR2, Tiago, Go1,
   Allegro), and the dynamics stay defined for any positive semi-definite inertia;
6. the kinematic tree: every joint names a ``<parent>`` and a ``<child>`` link the URDF
   defines, no link has two parents, one root, no loop, and the chain depth (joints from the
   root to the deepest link) at most ``max_chain_depth``.

Why these limits (:data:`LIMITS`). The largest of the 139 URDFs of example-robot-data 6.0.0
(Tiago dual arm): 211 kB, 3,851 elements, nesting 7, 130 links, 129 joints, chain depth 21;
every one has names of printable characters without white space (``/``, ``.``, ``-`` occur)
and none has a DTD (all pass but romeo_laas_small.urdf, whose link ``body`` has a principal
moment of -0.021 kg m^2, and ur3.urdf, a stub without links). The limits are 20x (4 MiB), 26x
(100,000 elements), 9x (nesting 64), 7.7x (1,000 links and joints) and 12x (chain depth 256)
above that. The chain depth is what Pinocchio and gravbal pay for:

* Pinocchio's URDF parser (libpinocchio_parsers, Pinocchio 4.1.0) recurses once per level,
  ~2.2 KiB of stack each (measured with a chain of revolute joints, SIGSEGV between the
  levels given: a thread stack of 1 MiB 448-467, 4 MiB 1,867-1,887, 8 MiB (the main thread's
  default) 3,753-3,772, 16 MiB 7,523-7,542; the 5,000-link chain of issue 26 crashed the
  analyser). gravbal therefore checks the depth first and parses on a thread with a 64 MiB
  stack (``PARSE_STACK_BYTES``, :func:`run_with_stack`): 20,000 levels parse on it (measured;
  the crash depths above extrapolate to ~30,000), 78x the limit, whatever the calling thread's
  stack (``ulimit -s``) is. The stack is reserved
  address space: only the pages used become memory.
* Pinocchio's model grows with the square of the depth (peak RSS of the parse over the 77 MB of
  an interpreter with Pinocchio: +11 MB at 500 levels, +290 MB at 3,000, over 13 GB at
  30,000), and gravbal's set-up of a serial arm with it (model, joint-space inertia check,
  balancer candidates) takes 0.6 s for a 128-joint chain, 4.4 s for 256 and 42 s for 500
  (measured): at 256 a description loads in seconds.
"""
from __future__ import annotations

import math
import re
import threading
import xml.etree.ElementTree as ET
from dataclasses import dataclass, fields
from xml.parsers import expat

import numpy as np

__all__ = ['DescriptionLimits', 'LIMITS', 'UrdfError', 'DescriptionRefused', 'CheckedUrdf',
           'check_document', 'check_urdf', 'run_with_stack', 'PARSE_STACK_BYTES',
           'limits_table']


class UrdfError(ValueError):
    """A URDF (or its options) gravbal cannot use; the message names the cause."""


class DescriptionRefused(UrdfError):
    """A robot description over a limit of :data:`LIMITS` or with a defect (see the module)."""


@dataclass(frozen=True)
class DescriptionLimits:
    """The limits of a robot description (the module doc says why these values)."""

    max_bytes: int = 4 * 1024 * 1024        # document size, bytes (UTF-8)
    max_elements: int = 100_000             # XML elements
    max_depth: int = 64                     # XML nesting depth (the root is 1)
    max_links: int = 1000                   # <link> elements
    max_joints: int = 1000                  # <joint> elements
    max_chain_depth: int = 256              # joints from the root link to the deepest link
    max_name_length: int = 256              # characters of a robot, link or joint name
    inertia_tolerance: float = 1e-6         # kg m^2 (and this fraction of the largest moment)


#: the limits every description is checked against
LIMITS = DescriptionLimits()

#: thread stack (bytes) of the first Pinocchio parse of a description (see the module doc)
PARSE_STACK_BYTES = 64 * 1024 * 1024

_DOC = {'max_bytes': 'document size (bytes of UTF-8)', 'max_elements': 'XML elements',
        'max_depth': 'XML nesting depth', 'max_links': '`<link>` elements',
        'max_joints': '`<joint>` elements',
        'max_chain_depth': 'kinematic chain depth (joints from the root link)',
        'max_name_length': 'characters of a robot, link or joint name',
        'inertia_tolerance': 'kg m^2 (plus this fraction of the largest principal moment) '
                             'an inertia may miss positive semi-definiteness by'}


def limits_table(limits: DescriptionLimits = LIMITS) -> str:
    """The limits as a Markdown table (README, docs/urdf.md)."""
    rows = ['| limit | value | what |', '|---|---|---|']
    for f in fields(limits):
        v = getattr(limits, f.name)
        rows.append(f'| `{f.name}` | {v:,} | {_DOC[f.name]} |' if isinstance(v, int) else
                    f'| `{f.name}` | {v:g} | {_DOC[f.name]} |')
    return '\n'.join(rows)


def _refuse(source, what):
    raise DescriptionRefused(f'{source}: robot description refused: {what}')


def _over(source, what, got, limits, name):
    _refuse(source, f'{got:,} {what} > the limit of {getattr(limits, name):,} ({name})')


def check_document(data, source: str, limits: DescriptionLimits = LIMITS) -> str:
    """Steps 1-2: the document as str, if its size is within ``max_bytes`` and it is UTF-8."""
    if isinstance(data, str):
        if len(data) > limits.max_bytes:          # every character is at least one byte
            _over(source, 'characters', len(data), limits, 'max_bytes')
        try:
            raw = data.encode('utf-8')
        except UnicodeEncodeError as exc:           # a lone surrogate (str from surrogateescape)
            _refuse(source, f'not UTF-8: character {exc.start} is {data[exc.start]!r}')
    elif isinstance(data, (bytes, bytearray, memoryview)):
        raw = bytes(data)
    else:
        raise DescriptionRefused(f'{source}: robot description refused: a document is text, '
                                 f'not {type(data).__name__}')
    if len(raw) > limits.max_bytes:
        _over(source, 'bytes', len(raw), limits, 'max_bytes')
    if isinstance(data, str):
        return data
    try:
        return raw.decode('utf-8')
    except UnicodeDecodeError as exc:
        _refuse(source, f'not UTF-8: byte {exc.start} is 0x{raw[exc.start]:02x} ({exc.reason})')


class _Scan:
    """Step 3: expat handlers counting elements and depth, refusing DTDs and entities."""

    def __init__(self, source, limits):
        self.source, self.limits = source, limits
        self.elements = self.depth = 0

    def start(self, tag, attrs):
        self.elements += 1
        self.depth += 1
        if self.elements > self.limits.max_elements:
            _over(self.source, 'XML elements (or more)', self.elements, self.limits,
                  'max_elements')
        if self.depth > self.limits.max_depth:
            _over(self.source, 'levels of XML nesting (or more)', self.depth, self.limits,
                  'max_depth')

    def end(self, tag):
        self.depth -= 1

    def doctype(self, *args):
        _refuse(self.source, 'a DTD (<!DOCTYPE ...>): DTDs and entity declarations are refused '
                '(entity expansion, "billion laughs")')

    def entity(self, name, *args):
        _refuse(self.source, f'an entity declaration ({name}): entities are refused')

    def external(self, *args):
        _refuse(self.source, 'an external entity reference: entities are refused')


def _scan(text: str, source: str, limits: DescriptionLimits):
    s = _Scan(source, limits)
    p = expat.ParserCreate()
    p.SetParamEntityParsing(expat.XML_PARAM_ENTITY_PARSING_NEVER)
    p.StartElementHandler, p.EndElementHandler = s.start, s.end
    p.StartDoctypeDeclHandler = s.doctype
    p.EntityDeclHandler = s.entity
    p.UnparsedEntityDeclHandler = s.entity
    p.ExternalEntityRefHandler = s.external
    try:
        p.Parse(text, True)
    except expat.ExpatError as exc:
        raise UrdfError(f'{source}: not a URDF (XML error: {expat.ErrorString(exc.code)}: '
                        f'line {exc.lineno}, column {exc.offset})') from None


#: printable characters without white space, 1 or more
_NAME = re.compile(r'[^\s]+')


def _check_name(source, what, name, limits):
    if name is None or name == '':
        _refuse(source, f'{what} has no name')
    if len(name) > limits.max_name_length:
        _refuse(source, f'{what} name of {len(name):,} characters > the limit of '
                f'{limits.max_name_length} (max_name_length)')
    if not (_NAME.fullmatch(name) and name.isprintable()):
        bad = next(c for c in name if c.isspace() or not c.isprintable())
        _refuse(source, f'{what} name {name[:80]!r} has the character {bad!r} (names are '
                'printable characters without white space)')


#: the numeric attributes of a URDF's links and joints: {element: {attribute: count}}
NUMBERS = {
    'origin': {'xyz': 3, 'rpy': 3}, 'axis': {'xyz': 3}, 'mass': {'value': 1},
    'inertia': {k: 1 for k in ('ixx', 'ixy', 'ixz', 'iyy', 'iyz', 'izz')},
    'limit': {k: 1 for k in ('lower', 'upper', 'effort', 'velocity')},
    'dynamics': {'damping': 1, 'friction': 1}, 'mimic': {'multiplier': 1, 'offset': 1},
    'safety_controller': {k: 1 for k in ('soft_lower_limit', 'soft_upper_limit',
                                         'k_position', 'k_velocity')},
    'calibration': {'rising': 1, 'falling': 1}, 'box': {'size': 3},
    'cylinder': {'radius': 1, 'length': 1}, 'sphere': {'radius': 1}, 'mesh': {'scale': 3},
}
_DECIMAL = re.compile(r'[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?')


def _numbers(source, where, el):
    spec = NUMBERS.get(el.tag)
    if not spec:
        return
    for attr, count in spec.items():
        raw = el.get(attr)
        if raw is None:
            continue
        parts = raw.split()
        if len(parts) != count or not all(_DECIMAL.fullmatch(p) for p in parts) or not all(
                math.isfinite(float(p)) for p in parts):
            _refuse(source, f'{where}: <{el.tag} {attr}="{raw[:80]}">: expected {count} finite '
                    f'decimal number{"s" if count > 1 else ""}')


def _inertial(source, link_name, link, limits, warnings):
    el = link.find('inertial')
    if el is None:
        return
    m = el.find('mass')
    if m is not None and m.get('value') is not None and float(m.get('value')) < 0:
        _refuse(source, f'link {link_name}: negative mass {m.get("value")} kg')
    i = el.find('inertia')
    if i is None:
        return
    g = {k: float(i.get(k, '0')) for k in ('ixx', 'ixy', 'ixz', 'iyy', 'iyz', 'izz')}
    M = np.array([[g['ixx'], g['ixy'], g['ixz']], [g['ixy'], g['iyy'], g['iyz']],
                  [g['ixz'], g['iyz'], g['izz']]])
    ev = np.linalg.eigvalsh(M)
    tol = limits.inertia_tolerance * (1.0 + max(abs(ev[-1]), abs(ev[0])))
    if ev[0] < -tol:
        _refuse(source, f'link {link_name}: the inertia is not positive semi-definite '
                f'(principal moments {ev[0]:.6g}, {ev[1]:.6g}, {ev[2]:.6g} kg m^2; '
                f'inertia_tolerance {limits.inertia_tolerance:g})')
    if ev[0] + ev[1] < ev[2] - tol:
        warnings.append(f'link {link_name}: the principal moments {ev[0]:.6g}, {ev[1]:.6g}, '
                        f'{ev[2]:.6g} kg m^2 break the triangle inequality (I1 + I2 >= I3)')


@dataclass
class CheckedUrdf:
    """A URDF that passed :func:`check_urdf`."""

    text: str                   # the document
    root: ET.Element            # <robot>
    links: dict                 # {name: <link>}
    joints: list                # the <joint> elements (direct children of <robot>)
    parent_of: dict             # {child link: <joint>}
    root_link: str
    chain_depth: int            # joints from root_link to the deepest link
    warnings: tuple = ()


def check_urdf(data, source: str, limits: DescriptionLimits = LIMITS) -> CheckedUrdf:
    """Steps 1-6 of the module doc; DescriptionRefused (or UrdfError: not XML, not a URDF)."""
    text = check_document(data, source, limits)
    _scan(text, source, limits)
    root = ET.fromstring(text)
    if root.tag != 'robot':
        raise UrdfError(f'{source}: not a URDF (the root element is <{root.tag}>, not <robot>)')
    if root.get('name') is not None:
        _check_name(source, 'the robot', root.get('name'), limits)
    link_els, joint_els = root.findall('link'), root.findall('joint')
    if len(link_els) > limits.max_links:
        _over(source, 'links', len(link_els), limits, 'max_links')
    if len(joint_els) > limits.max_joints:
        _over(source, 'joints', len(joint_els), limits, 'max_joints')
    if not link_els:
        raise UrdfError(f'{source}: the URDF has no <link>')
    links, warnings = {}, []
    for el in link_els:
        name = el.get('name')
        _check_name(source, f'a link (number {len(links) + 1})' if not name else 'link',
                    name, limits)
        if name in links:
            _refuse(source, f'duplicate link name {name!r}')
        links[name] = el
        for sub in el.iter():
            _numbers(source, f'link {name}', sub)
        _inertial(source, name, el, limits, warnings)
    seen = set()
    parent_of = {}
    for el in joint_els:
        name = el.get('name')
        _check_name(source, 'a joint' if not name else 'joint', name, limits)
        if name in seen:
            _refuse(source, f'duplicate joint name {name!r}')
        seen.add(name)
        for sub in el.iter():
            _numbers(source, f'joint {name}', sub)
        parent, child = el.find('parent'), el.find('child')
        if parent is None or child is None or not parent.get('link') or not child.get('link'):
            raise DescriptionRefused(f'{source}: robot description refused: joint {name} needs '
                                     '<parent link=...> and <child link=...>')
        for ln in (parent.get('link'), child.get('link')):
            if ln not in links:
                raise DescriptionRefused(
                    f'{source}: robot description refused: joint {name} refers to a link '
                    f'{ln[:80]!r} that the URDF does not define')
        c = child.get('link')
        if c in parent_of:
            raise DescriptionRefused(
                f'{source}: robot description refused: closed chain: link {c} is the child of '
                f'joints {parent_of[c].get("name")} and {name} (two parents); gravbal needs a '
                'tree')
        parent_of[c] = el
    roots = [ln for ln in links if ln not in parent_of]
    if len(roots) != 1:
        _refuse(source, 'closed chain: no root link (the joints form a loop)' if not roots else
                f'links {", ".join(r[:80] for r in roots[:10])}'
                f'{" ..." if len(roots) > 10 else ""} are not connected (several roots)')
    children = {}
    for c, j in parent_of.items():
        children.setdefault(j.find('parent').get('link'), []).append(c)
    depth, frontier, reached = 0, [roots[0]], 1
    while frontier:                          # breadth first from the root: depth and reach
        nxt = [c for ln in frontier for c in children.get(ln, ())]
        if not nxt:
            break
        depth += 1
        if depth > limits.max_chain_depth:
            _over(source, 'joints of chain depth (or more)', depth, limits, 'max_chain_depth')
        reached += len(nxt)
        frontier = nxt
    if reached != len(links):                # links in a loop: not reachable from the root
        loop = sorted(set(links) - {roots[0]} - _below(roots[0], children))
        _refuse(source, f'closed chain: links {", ".join(loop[:10])}'
                f'{" ..." if len(loop) > 10 else ""} form a loop (joint cycle)')
    return CheckedUrdf(text, root, links, joint_els, parent_of, roots[0], depth,
                       tuple(warnings))


def _below(root, children):
    out, stack = set(), [root]
    while stack:
        for c in children.get(stack.pop(), ()):
            if c not in out:
                out.add(c)
                stack.append(c)
    return out


_STACK_LOCK = threading.Lock()


def run_with_stack(fn, *args, stack_bytes: int = PARSE_STACK_BYTES):
    """``fn(*args)`` on a new thread with a ``stack_bytes`` stack (its result or exception); for
    Pinocchio's recursive URDF parser (see the module doc)."""
    out = {}

    def target():
        try:
            out['value'] = fn(*args)
        except BaseException as exc:  # noqa: BLE001 - re-raised in the caller's thread
            out['error'] = exc
    with _STACK_LOCK:                         # threading.stack_size is process-wide
        old = threading.stack_size(stack_bytes)
        try:
            t = threading.Thread(target=target, name='gravbal-parse', daemon=True)
            t.start()
        finally:
            threading.stack_size(old)
    t.join()
    if 'error' in out:
        raise out['error']
    return out['value']

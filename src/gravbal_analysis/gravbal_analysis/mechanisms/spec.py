"""The mechanism a request names: one registered name, or mechanisms mixed per joint.

Every ``mechanism`` field and parameter is a *spec*: a name of :mod:`.registry` ('none',
'counterweight', 'parallelogram', or one a user registered), which means that mechanism on
every joint it balances, or joint:mechanism pairs separated by commas,
``"joint_2:counterweight,joint_3:parallelogram"``: each named joint balanced by its mechanism,
from the tip inward (:mod:`.mixed`), the other joints not balanced. In data files (YAML) the
pairs are a map, ``{joint_2: counterweight, joint_3: parallelogram}``, which :func:`parse` takes
as well: a robot's description may name such designs in its ``balancing.mixed`` section
(``{name: {joint: mechanism}}``), and the name is then one of that robot's mechanisms
(:class:`MechanismNames`; :func:`named_designs` checks the section). :func:`parse` is the one
reader of a spec; its canonical spelling (``MechanismSpec.name``) lists the pairs in chain
order, ``joint:mechanism`` joined by ``,`` without spaces, and is what a balanced robot is
cached and named by. A plain name is its own canonical spelling (a named design: its pairs').
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from ..core.errors import RequestError, check_mechanism, echo
from . import registry

__all__ = ['MechanismSpec', 'parse', 'spelling', 'MechanismNames', 'named_designs', 'PAIRS',
           'JOINT']

#: separates the pairs of a spec, and a pair's joint from its mechanism
PAIRS, JOINT = ',', ':'


@dataclass(frozen=True)
class MechanismSpec:
    """A parsed spec: ``name`` its canonical spelling; ``pairs`` ((joint, mechanism), ...) in
    chain order for a per-joint spec, () for a plain name."""

    name: str
    pairs: tuple = ()

    @property
    def mixed(self) -> bool:
        """Mechanisms given per joint (even one pair, or every pair the same mechanism)."""
        return bool(self.pairs)

    @property
    def mechanisms(self) -> tuple:
        """The registered names the spec uses, each once, in chain order of first use."""
        return (tuple(dict.fromkeys(m for _, m in self.pairs)) if self.pairs
                else (self.name,))

    def joints_of(self, mechanism: str) -> tuple:
        return tuple(j for j, m in self.pairs if m == mechanism)


def spelling(value) -> str:
    """The string form of a spec given as a string or a {joint: mechanism} map (data files)."""
    if isinstance(value, Mapping):
        return PAIRS.join(f'{j}{JOINT}{m}' for j, m in value.items())
    return value


def parse(value, joint_names=None, robot: str = 'a serial arm') -> MechanismSpec:
    """The :class:`MechanismSpec` of ``value`` (a string or a {joint: mechanism} map), checked
    against the registry and, when given, the arm's ``joint_names`` (chain order). Every
    defect is a RequestError naming it: an unknown mechanism (with the registered names), an
    unknown joint (with the arm's joints), a joint named twice, 'none' in a pair, a pair
    without its joint or its mechanism."""
    names = registry.names()
    if joint_names is not None:
        joint_names = tuple(joint_names)
    key = (value, joint_names, robot) if isinstance(value, str) else None
    hit = _PARSED.get(key) if key is not None else None
    if hit is not None and hit[0] is names:       # the same registry: the same answer
        return hit[1]
    spec = _parse(value, joint_names, robot)
    if key is not None:
        if len(_PARSED) >= 1024:
            _PARSED.clear()
        _PARSED[key] = (names, spec)
    return spec


#: (value, joint names, robot) -> (the registry's names then, MechanismSpec): a request names
#: its mechanism several times on the way (the checks, the balanced robot's cache key)
_PARSED: dict = {}


def _parse(value, joint_names, robot) -> MechanismSpec:
    text = spelling(value)
    if not isinstance(text, str):
        raise RequestError(f'mechanism must be a name or joint:mechanism pairs, got '
                           f'{echo(value)}')
    if JOINT not in text and PAIRS not in text:
        return MechanismSpec(check_mechanism(text, registry.names(), robot))
    pairs, seen = [], set()
    for item in text.split(PAIRS):
        joint, sep, mech = (s.strip() for s in item.partition(JOINT))
        if not sep or not joint or not mech:
            raise RequestError(
                f'mechanism {echo(text)}: {echo(item.strip())} is not a joint:mechanism pair '
                f'(e.g. joint_2:counterweight,joint_3:parallelogram; a plain name means that '
                f'mechanism on every joint it balances: one of {", ".join(registry.names())})')
        if mech == registry.NONE:
            raise RequestError(f'mechanism {echo(text)}: {joint}:{registry.NONE}: leave a joint '
                               'without a mechanism out of the pairs')
        if mech not in registry.sized():
            raise RequestError(f'mechanism {echo(text)}: unknown mechanism {echo(mech)} at '
                               f'{echo(joint)} for {robot}: use one of '
                               f'{", ".join(registry.sized())}')
        if joint_names is not None and joint not in joint_names:
            raise RequestError(f'mechanism {echo(text)}: unknown joint {echo(joint)} for '
                               f'{robot}: its joints are {", ".join(joint_names)}')
        if joint in seen:
            raise RequestError(f'mechanism {echo(text)}: joint {joint} is named twice')
        seen.add(joint)
        pairs.append((joint, mech))
    if joint_names is not None:
        order = {j: i for i, j in enumerate(joint_names)}
        pairs.sort(key=lambda p: order[p[0]])
    return MechanismSpec(PAIRS.join(f'{j}{JOINT}{m}' for j, m in pairs), tuple(pairs))


class MechanismNames(tuple):
    """A robot's mechanism names ('none' and the registry's, as every list shows them, then
    the designs its description names, ``named``: {name: canonical pairs}) that also takes
    per-joint specs: ``check(spec)`` is the canonical spelling of a valid spec (a named design:
    its pairs'), or RequestError (:func:`core.errors.check_mechanism` asks it)."""

    def __new__(cls, names, joint_names, robot: str, named=None):
        named = dict(named or {})
        self = super().__new__(cls, tuple(names) + tuple(named))
        self.joint_names, self.robot, self.named = tuple(joint_names), robot, named
        return self

    def check(self, value) -> str:
        if type(value) is str and tuple.__contains__(self, value):   # a plain name: itself
            return self.named.get(value, value)
        if isinstance(value, str) and JOINT not in value and PAIRS not in value:
            check_mechanism(value, tuple(self), self.robot)        # unknown: these names
        return parse(value, self.joint_names, self.robot).name

    def __contains__(self, value) -> bool:
        try:
            self.check(value)
        except RequestError:
            return False
        return True


def named_designs(balancing: dict, joint_names, robot: str) -> dict:
    """{name: canonical pairs} of a description's ``balancing.mixed`` section ({name: {joint:
    mechanism}} or {name: "joint:mechanism,..."}); RequestError for a section that is not a
    map, a name that is empty, has "," or ":" or is a registered one, or pairs :func:`parse`
    refuses."""
    section = (balancing or {}).get(registry.MIXED)
    if section is None:
        return {}
    where = f'{robot}: balancing.{registry.MIXED}'
    if not isinstance(section, Mapping):
        raise RequestError(f'{where} needs {{name: {{joint: mechanism}}}}, got {echo(section)}')
    out = {}
    for name, pairs in section.items():
        if (not isinstance(name, str) or not name or PAIRS in name or JOINT in name
                or name in registry.names()):
            raise RequestError(f'{where}: {echo(name)} needs a name of its own (not one of '
                               f'{", ".join(registry.names())}; no "," or ":")')
        spec = parse(pairs, joint_names, robot)
        if not spec.mixed:
            raise RequestError(f'{where}.{name}: needs joint: mechanism pairs, got '
                               f'{echo(pairs)}')
        out[name] = spec.name
    return out

"""Type definitions for bags: rosbag2's ros2msg schema text, RIHS01 type hashes and the QoS form.

From the installed interface files (share/<pkg>/msg|srv): ``message_definition`` builds the
"complete message definition" rosbag2 writes as an MCAP schema, ``type_hash`` reads a type's
RIHS01 hash, ``qos_dict`` gives rosbag2 Jazzy's YAML form of an rclpy QoS profile.
"""
from __future__ import annotations

import json
import re
from pathlib import Path

__all__ = ['BagError', 'message_definition', 'type_hash', 'qos_dict']

_SEP = '=' * 80
_PRIMITIVES = {'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16',
               'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring'}
#: rmw's infinite duration, as rosbag2 writes it
_INFINITE = {'sec': 9223372036, 'nsec': 854775807}



class BagError(ValueError):
    """A bag that cannot be read or written as asked."""


def _share(pkg: str) -> Path:
    from ament_index_python.packages import get_package_share_directory
    return Path(get_package_share_directory(pkg))


def _split_type(name: str):
    parts = name.split('/')
    if len(parts) == 2:
        return parts[0], 'msg', parts[1]
    if len(parts) == 3:
        return tuple(parts)
    raise BagError(f'not a ROS 2 type name: {name!r}')


def _field_types(text: str, pkg: str):
    """Full names of the non-primitive field types of a .msg text (rosbag2's rule)."""
    out = []
    for line in text.splitlines():
        line = line.split('#', 1)[0].strip()
        if not line:
            continue
        typ = re.sub(r'\[.*\]$', '', line.split()[0])
        typ = re.sub(r'<=\d+$', '', typ)            # bounded strings
        if typ in _PRIMITIVES:
            continue
        if '/' not in typ:
            typ = 'std_msgs/Header' if typ == 'Header' else f'{pkg}/{typ}'
        p, ns, t = _split_type(typ)
        out.append(f'{p}/{ns}/{t}')
    return out


def _srv_parts(pkg: str, srv: str):
    text = (_share(pkg) / 'srv' / f'{srv}.srv').read_text(encoding='utf-8')
    parts = re.split(r'^---\s*$', text, maxsplit=1, flags=re.M)
    if len(parts) != 2:
        raise BagError(f'{pkg}/srv/{srv}.srv has no --- separator')
    return parts[0].strip('\n') + '\n', parts[1].strip('\n') + '\n'


def _definition_text(full: str) -> str:
    pkg, ns, t = _split_type(full)
    if ns == 'srv':
        for suffix, k in (('_Request', 0), ('_Response', 1)):
            if t.endswith(suffix):
                return _srv_parts(pkg, t[:-len(suffix)])[k]
        if t.endswith('_Event'):
            s = t[:-len('_Event')]
            return (f'service_msgs/msg/ServiceEventInfo info\n'
                    f'{pkg}/srv/{s}_Request[<=1] request\n'
                    f'{pkg}/srv/{s}_Response[<=1] response\n')
    path = _share(pkg) / ns / f'{t}.msg'
    if not path.is_file():
        raise BagError(f'no definition of {full} ({path})')
    return path.read_text(encoding='utf-8')


def message_definition(type_name: str) -> str:
    """rosbag2's ros2msg "complete message definition" of a type, dependencies depth first."""
    root = '/'.join(_split_type(type_name))
    seen = {root}

    def expand(full):
        text = _definition_text(full).rstrip('\n')
        parts = [text]
        for dep in _field_types(text, _split_type(full)[0]):
            if dep not in seen:
                seen.add(dep)
                parts.append(f'{_SEP}\nMSG: {dep}\n' + expand(dep))
        return '\n'.join(parts)
    return expand(root) + '\n'


def type_hash(type_name: str) -> str:
    """RIHS01 hash of a message type from its .json type description; '' if unknown."""
    pkg, ns, t = _split_type(type_name)
    try:
        path = _share(pkg) / ns / f'{t}.json'
        for h in json.loads(path.read_text(encoding='utf-8'))['type_hashes']:
            if h['type_name'] == f'{pkg}/{ns}/{t}':
                return h['hash_string']
    except Exception:  # noqa: BLE001 - no hash is acceptable (the field is optional)
        pass
    return ''


def qos_dict(qos) -> dict:
    """rosbag2 Jazzy's YAML form of an rclpy QoSProfile."""
    def name(policy):
        return getattr(policy, 'name', str(policy)).lower()

    def dur(d):
        ns = d.nanoseconds
        return dict(_INFINITE) if ns >= 2 ** 63 - 1 else {'sec': ns // 10 ** 9, 'nsec': ns % 10 ** 9}
    return {'history': name(qos.history), 'depth': int(qos.depth),
            'reliability': name(qos.reliability), 'durability': name(qos.durability),
            'deadline': dur(qos.deadline), 'lifespan': dur(qos.lifespan),
            'liveliness': name(qos.liveliness),
            'liveliness_lease_duration': dur(qos.liveliness_lease_duration),
            'avoid_ros_namespace_conventions': bool(qos.avoid_ros_namespace_conventions)}

"""rosbag2-layout MCAP bags: writing, reading, re-indexing (no rclpy; the recorder and player wrap it).

A bag is a directory holding ``metadata.yaml`` (rosbag2 version 9) and ``<bag>_<k>.mcap`` files:

* MCAP profile ``ros2``; one schema per type, encoding ``ros2msg``: the type's .msg text, then for
  each nested type a line of 80 ``=``, ``MSG: pkg/msg/Dep`` and its text (rosbag2's
  "complete message definition"); service events (``pkg/srv/Svc_Event``, the topics rclpy
  service introspection publishes) get the equivalent definition built from the .srv file;
* channels with message encoding ``cdr`` and metadata ``offered_qos_profiles`` (YAML, rosbag2
  Jazzy's form) and, for message types, ``topic_type_hash`` (RIHS01, from the type's .json);
* messages as the CDR bytes received, log time = reception, publish time = the source timestamp,
  sequence = the publisher's sequence number;
* zstd (or lz4) compressed chunks. ``BagWriter.flush`` completes the chunk in progress and hands
  it to the operating system, so after an abrupt end (SIGKILL) every completed chunk is on disk;
  ``reindex`` turns such a file back into a complete, indexed MCAP and rewrites metadata.yaml.
* split into a new file when a file reaches ``max_bag_size`` bytes or ``max_bag_duration`` s.
"""
from __future__ import annotations

import datetime as _dt
import json
import os
import re
import struct
from dataclasses import dataclass, field
from pathlib import Path

import yaml
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.stream_reader import CRCValidationError, StreamReader
from mcap.records import Channel, Message, Schema
from mcap.writer import CompressionType, Writer

__all__ = ['BagWriter', 'BagError', 'message_definition', 'type_hash', 'qos_dict', 'read_bag',
           'bag_files', 'bag_summary', 'reindex', 'bag_name', 'COMPRESSIONS', 'ROSBAG2_VERSION']

ROSBAG2_VERSION = 9
COMPRESSIONS = {'zstd': CompressionType.ZSTD, 'lz4': CompressionType.LZ4,
                'none': CompressionType.NONE}
_SEP = '=' * 80
_PRIMITIVES = {'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16',
               'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring'}
#: rmw's infinite duration, as rosbag2 writes it
_INFINITE = {'sec': 9223372036, 'nsec': 854775807}


class BagError(ValueError):
    """A bag that cannot be read or written as asked."""


# -- type definitions -------------------------------------------------------------------------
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


def bag_name(now: _dt.datetime | None = None, prefix: str = 'gravbal') -> str:
    """``gravbal_YYYY_MM_DD-HH_MM_SS`` (rosbag2's naming, local time)."""
    return (now or _dt.datetime.now()).strftime(f'{prefix}_%Y_%m_%d-%H_%M_%S')


# -- writing ----------------------------------------------------------------------------------
@dataclass
class _Topic:
    name: str
    type: str
    qos: list
    hash: str = ''
    count: int = 0


@dataclass
class _File:
    path: Path
    start: int | None = None       # ns, first log time
    end: int | None = None
    count: int = 0


class BagWriter:
    """Writes one bag directory; see the module doc. Not thread-safe."""

    def __init__(self, path, chunk_size: int = 1 << 20, compression: str = 'zstd',
                 max_bag_size: int = 0, max_bag_duration: float = 0.0, custom_data=None):
        if compression not in COMPRESSIONS:
            raise BagError(f'unknown compression {compression!r}: use one of {", ".join(COMPRESSIONS)}')
        if chunk_size <= 0 or max_bag_size < 0 or max_bag_duration < 0:
            raise BagError('chunk_size must be > 0, max_bag_size and max_bag_duration >= 0')
        self.path = Path(path)
        if self.path.exists():
            raise BagError(f'{self.path} exists already')
        self.path.mkdir(parents=True)
        self.chunk_size, self.compression = int(chunk_size), compression
        self.max_bag_size, self.max_bag_duration = int(max_bag_size), float(max_bag_duration)
        self.custom_data = dict(custom_data or {})
        self.topics: dict[str, _Topic] = {}
        self.files: list[_File] = []
        self._pending = 0              # bytes in the chunk in progress
        self._open_file()

    # files
    def _open_file(self):
        f = _File(self.path / f'{self.path.name}_{len(self.files)}.mcap')
        self._stream = open(f.path, 'wb')
        # chunks are completed by ``flush`` (size, time or split), never behind our back
        self._writer = Writer(self._stream, chunk_size=1 << 62,
                              compression=COMPRESSIONS[self.compression])
        self._writer.start(profile='ros2', library='gravbal recorder')
        self._channels = {}
        self.files.append(f)
        for t in self.topics.values():
            self._register(t)
        self._stream.flush()
        self.write_metadata()

    def _register(self, t: _Topic):
        schema = self._writer.register_schema(t.type, 'ros2msg',
                                              message_definition(t.type).encode('utf-8'))
        meta = {'offered_qos_profiles': yaml.safe_dump(t.qos, sort_keys=False) if t.qos else ''}
        if t.hash:
            meta['topic_type_hash'] = t.hash
        self._channels[t.name] = self._writer.register_channel(t.name, 'cdr', schema, meta)

    def add_topic(self, name: str, type_name: str, qos_profiles=()):
        """Declare a topic (before its first message); qos_profiles: dicts of ``qos_dict``."""
        if name in self.topics:
            return
        h = '' if type_name.endswith('_Event') and '/srv/' in type_name else type_hash(type_name)
        t = _Topic(name, type_name, list(qos_profiles), h)
        self._register(t)
        self.topics[name] = t

    def write(self, topic: str, data: bytes, log_time: int, publish_time: int = 0,
              sequence: int = 0):
        f = self.files[-1]
        if f.count and self._should_split(f, log_time):
            self.split()
            f = self.files[-1]
        self._writer.add_message(self._channels[topic], log_time, bytes(data),
                                 publish_time or log_time, sequence & 0xFFFFFFFF)
        t = self.topics[topic]
        t.count += 1
        f.count += 1
        f.start = log_time if f.start is None else min(f.start, log_time)
        f.end = log_time if f.end is None else max(f.end, log_time)
        self._pending += len(data) + 31
        if self._pending >= self.chunk_size:
            self.flush()

    def _should_split(self, f: _File, log_time: int) -> bool:
        if self.max_bag_duration and (log_time - f.start) >= self.max_bag_duration * 1e9:
            return True
        return bool(self.max_bag_size and self._stream.tell() + self._pending >= self.max_bag_size)

    def flush(self):
        """Complete the chunk in progress and pass it to the OS (survives the process's end)."""
        self._writer.flush()
        self._pending = 0

    def split(self):
        self._close_file()
        self._open_file()

    def _close_file(self):
        self._writer.finish()
        self._stream.close()

    def close(self):
        self._close_file()
        self.write_metadata()

    @property
    def message_count(self) -> int:
        return sum(t.count for t in self.topics.values())

    def write_metadata(self):
        _write_metadata(self.path, list(self.topics.values()),
                        [(f.path.name, f.start, f.end, f.count) for f in self.files],
                        self.compression, self.custom_data)


def _write_metadata(path: Path, topics, files, compression: str, custom_data=None):
    starts = [s for _, s, _, _ in files if s is not None]
    ends = [e for _, _, e, _ in files if e is not None]
    start = min(starts) if starts else 0
    info = {
        'version': ROSBAG2_VERSION,
        'storage_identifier': 'mcap',
        'duration': {'nanoseconds': (max(ends) - start) if ends else 0},
        'starting_time': {'nanoseconds_since_epoch': start},
        'message_count': sum(t.count for t in topics),
        'topics_with_message_count': [
            {'topic_metadata': {'name': t.name, 'type': t.type, 'serialization_format': 'cdr',
                                'offered_qos_profiles': t.qos,
                                'type_description_hash': t.hash},
             'message_count': t.count} for t in topics],
        # compression is per chunk inside the MCAP files (rosbag2's storage preset), not per file
        'compression_format': '',
        'compression_mode': '',
        'relative_file_paths': [name for name, *_ in files],
        'files': [{'path': name, 'starting_time': {'nanoseconds_since_epoch': s or 0},
                   'duration': {'nanoseconds': (e - s) if s is not None else 0},
                   'message_count': n} for name, s, e, n in files],
        'custom_data': dict(custom_data or {}, chunk_compression=compression) or None,
        'ros_distro': os.environ.get('ROS_DISTRO', 'jazzy'),
    }
    tmp = path / 'metadata.yaml.tmp'
    tmp.write_text(yaml.safe_dump({'rosbag2_bagfile_information': info}, sort_keys=False),
                   encoding='utf-8')
    os.replace(tmp, path / 'metadata.yaml')


# -- reading ----------------------------------------------------------------------------------
def bag_files(path) -> list:
    """The .mcap files of a bag directory (metadata.yaml's order), or [path] for a file."""
    p = Path(path)
    if p.is_file():
        return [p]
    meta = p / 'metadata.yaml'
    if meta.is_file():
        info = yaml.safe_load(meta.read_text(encoding='utf-8'))['rosbag2_bagfile_information']
        return [p / Path(x).name for x in info['relative_file_paths']]
    files = sorted(p.glob('*.mcap'), key=lambda x: (len(x.name), x.name))
    if not files:
        raise BagError(f'{p}: no metadata.yaml and no .mcap files')
    return files


@dataclass
class BagMessage:
    topic: str
    type: str
    data: bytes
    log_time: int
    publish_time: int
    sequence: int
    qos: list = field(default_factory=list)


def _iter_records(path: Path, state: dict):
    """Records of an MCAP file in order, chunk CRCs validated, up to the end or a truncation.

    ``state['complete']`` is False afterwards when the file ends in the middle of a record (an
    abrupt end) or a chunk fails its CRC: everything before it has been yielded."""
    state['complete'] = False
    with open(path, 'rb') as f:
        try:
            yield from StreamReader(f, validate_crcs=True).records
        except (McapError, CRCValidationError, EOFError, ValueError, OSError, struct.error):
            return
    state['complete'] = True


def _decode_qos(meta: dict) -> list:
    text = meta.get('offered_qos_profiles', '')
    try:
        q = yaml.safe_load(text) if text else []
    except yaml.YAMLError:
        return []
    return q if isinstance(q, list) else []


def read_bag(path, topics=None):
    """Messages of a bag (directory or .mcap), file by file in the order they were written.

    A truncated file (the recorder was killed) is read up to its last complete chunk."""
    for fp in bag_files(path):
        schemas, channels = {}, {}
        for r in _iter_records(fp, {}):
            if isinstance(r, Schema):
                schemas[r.id] = r
            elif isinstance(r, Channel):
                if r.id not in channels:
                    channels[r.id] = (r.topic, schemas[r.schema_id].name, _decode_qos(r.metadata))
            elif isinstance(r, Message):
                topic, typ, qos = channels[r.channel_id]
                if topics is not None and topic not in topics:
                    continue
                yield BagMessage(topic, typ, r.data, r.log_time, r.publish_time, r.sequence, qos)


def bag_summary(path) -> dict:
    """{topic: (type, message count)} of a bag, from metadata.yaml."""
    info = yaml.safe_load((Path(path) / 'metadata.yaml').read_text(encoding='utf-8'))
    return {t['topic_metadata']['name']: (t['topic_metadata']['type'], t['message_count'])
            for t in info['rosbag2_bagfile_information']['topics_with_message_count']}


def _file_is_complete(fp: Path) -> bool:
    try:
        with open(fp, 'rb') as f:
            return make_reader(f).get_summary() is not None
    except Exception:  # noqa: BLE001 - unreadable footer: not complete
        return False


def reindex(path, compression: str = 'zstd') -> dict:
    """Repair and re-index a bag directory after an abrupt end; rewrite metadata.yaml.

    A file without a valid summary (the recorder was killed) is rewritten with every message of
    its completed chunks, indexed and closed; complete files are kept as they are. Returns
    {file name: (messages kept, 'complete' | 'repaired')}.
    """
    p = Path(path)
    files = sorted(p.glob('*.mcap'), key=lambda x: (len(x.name), x.name))
    if not files:
        raise BagError(f'{p}: no .mcap files to re-index')
    topics: dict[str, _Topic] = {}
    entries, report = [], {}
    for fp in files:
        complete = _file_is_complete(fp)
        records = list(_iter_records(fp, {}))
        schemas = {r.id: r for r in records if isinstance(r, Schema)}
        channels = {r.id: r for r in records if isinstance(r, Channel)}
        msgs = [r for r in records if isinstance(r, Message)]
        if not complete:
            _rewrite(fp, schemas, channels, msgs, compression)
        for ch in channels.values():
            if ch.topic not in topics:
                topics[ch.topic] = _Topic(ch.topic, schemas[ch.schema_id].name,
                                          _decode_qos(ch.metadata),
                                          ch.metadata.get('topic_type_hash', ''))
        for m in msgs:
            topics[channels[m.channel_id].topic].count += 1
        times = [m.log_time for m in msgs]
        entries.append((fp.name, min(times) if times else None, max(times) if times else None,
                        len(msgs)))
        report[fp.name] = (len(msgs), 'complete' if complete else 'repaired')
    _write_metadata(p, list(topics.values()), entries, compression,
                    {'reindexed_by': 'gravbal bag reindex'})
    return report


def _rewrite(fp: Path, schemas, channels, msgs, compression):
    tmp = fp.with_suffix('.mcap.tmp')
    with open(tmp, 'wb') as f:
        w = Writer(f, compression=COMPRESSIONS[compression])
        w.start(profile='ros2', library='gravbal bag reindex')
        sid = {k: w.register_schema(s.name, s.encoding, s.data) for k, s in schemas.items()}
        cid = {k: w.register_channel(c.topic, c.message_encoding, sid[c.schema_id], c.metadata)
               for k, c in channels.items()}
        for m in msgs:
            w.add_message(cid[m.channel_id], m.log_time, m.data, m.publish_time, m.sequence)
        w.finish()
    os.replace(tmp, fp)

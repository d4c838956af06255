"""Writing rosbag2-layout MCAP bags (no rclpy; the recorder wraps it; :mod:`.reader` reads them,
:mod:`.reindex` repairs them).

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
import os
from dataclasses import dataclass
from pathlib import Path

import yaml
from mcap.writer import CompressionType, Writer

from .schema import BagError, message_definition, type_hash

__all__ = ['BagWriter', 'TopicInfo', 'bag_name', 'write_metadata', 'COMPRESSIONS',
           'ROSBAG2_VERSION']

ROSBAG2_VERSION = 9
COMPRESSIONS = {'zstd': CompressionType.ZSTD, 'lz4': CompressionType.LZ4,
                'none': CompressionType.NONE}


def bag_name(now: _dt.datetime | None = None, prefix: str = 'gravbal') -> str:
    """``gravbal_YYYY_MM_DD-HH_MM_SS`` (rosbag2's naming, local time)."""
    return (now or _dt.datetime.now()).strftime(f'{prefix}_%Y_%m_%d-%H_%M_%S')


@dataclass
class TopicInfo:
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
        self.topics: dict[str, TopicInfo] = {}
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

    def _register(self, t: TopicInfo):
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
        t = TopicInfo(name, type_name, list(qos_profiles), h)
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
        write_metadata(self.path, list(self.topics.values()),
                        [(f.path.name, f.start, f.end, f.count) for f in self.files],
                        self.compression, self.custom_data)


def write_metadata(path: Path, topics, files, compression: str, custom_data=None):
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



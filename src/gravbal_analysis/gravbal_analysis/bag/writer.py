"""Writing rosbag2-layout MCAP bags (no rclpy; the recorder wraps it; :mod:`.reader` reads them,
:mod:`.reindex` repairs them).

A bag is a directory holding ``metadata.yaml`` (rosbag2 version 9) and ``<bag>_<k>.mcap`` files:

* MCAP profile ``ros2``; one schema record per type (rosbag2 Jazzy's): for messages encoding
  ``ros2msg``, the type's .msg text, then for each dependency a line of 80 ``=``,
  ``MSG: <dependency as the field spells it>`` and its text (``schema.message_definition``);
  service events (``pkg/srv/Svc_Event``, the topics rclpy service introspection publishes) in
  the ``ros2idl`` form that Foxglove and rosbags read (``schema.service_event_definition``);
* schema and channel records are written outside the chunks too (before the first chunk that
  uses them), so that a reader of a damaged file finds them without that chunk;
* channels with message encoding ``cdr`` and metadata ``offered_qos_profiles`` (YAML, rosbag2
  Jazzy's form) and ``topic_type_hash`` (RIHS01, from the type's .json; rosbag2 always writes
  the key), the same hash as ``type_description_hash`` in metadata.yaml;
* messages as the CDR bytes received, log time = reception, publish time = the source timestamp,
  sequence = the publisher's sequence number; each chunk holds its messages in log-time order
  (a stable sort when the chunk is completed: the recorder takes one subscription after the
  other, so a take of one topic can end after the next take of another began), so log times
  step back only from one chunk to the next, never inside a chunk;
* zstd (or lz4) compressed chunks. ``BagWriter.flush`` completes the chunk in progress and hands
  it to the operating system, so after an abrupt end (SIGKILL) every completed chunk is on disk;
  metadata.yaml is rewritten after every flush with what the completed chunks hold, so it is
  at most one flush behind the files after an abrupt end; ``reindex`` turns such a file back
  into a complete, indexed MCAP and rewrites metadata.yaml.
* a write that fails (a full disk: ENOSPC) marks the writer failed: ``close`` then closes the
  file without the footer it cannot write and leaves metadata.yaml as the last flush wrote it
  (or rewrites it, space permitting); ``recovery_hint`` says how to finish the bag.
* split into a new file when a file reaches ``max_bag_size`` bytes or ``max_bag_duration`` s.
"""
from __future__ import annotations

import datetime as _dt
import os
from dataclasses import dataclass
from operator import itemgetter
from pathlib import Path

import yaml
from mcap.data_stream import RecordBuilder
from mcap.records import Channel, Schema
from mcap.writer import CompressionType, Writer

from .schema import BagError, schema_for, type_hash

__all__ = ['BagWriter', 'TopicInfo', 'bag_name', 'write_metadata', 'COMPRESSIONS',
           'ROSBAG2_VERSION']

ROSBAG2_VERSION = 9
_DUMPER = getattr(yaml, 'CSafeDumper', yaml.SafeDumper)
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
            raise BagError(f'unknown compression {compression!r}: use one of '
                           + ', '.join(COMPRESSIONS))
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
        self.failed: OSError | None = None    # the write error that stopped the writer
        self._pending = 0              # bytes in the chunk in progress
        self._chunk = []               # its messages: (log_time, channel, data, publish, seq)
        self._definitions = {}         # type -> (encoding, text)
        self._durable = None           # (topic counts, file entries) at the last flush
        self._open_file()

    # files
    def _open_file(self):
        f = _File(self.path / f'{self.path.name}_{len(self.files)}.mcap')
        self._stream = open(f.path, 'wb')
        # chunks are completed by ``flush`` (size, time or split), never behind our back
        self._writer = Writer(self._stream, chunk_size=1 << 62,
                              compression=COMPRESSIONS[self.compression])
        self._writer.start(profile='ros2', library='gravbal recorder')
        self._channels, self._schemas = {}, {}
        self.files.append(f)
        for t in self.topics.values():
            self._register(t)
        self._stream.flush()
        self._mark_durable()

    def _complete_chunk(self):
        """Write the chunk in progress to the file, its messages in log-time order (stable:
        messages of one log time keep the order they were written in)."""
        msgs, self._chunk = self._chunk, []
        msgs.sort(key=itemgetter(0))
        add = self._writer.add_message
        for log_time, channel, data, publish_time, sequence in msgs:
            add(channel, log_time, data, publish_time, sequence)
        self._writer.flush()

    def _register(self, t: TopicInfo):
        """Schema (once per type) and channel of a topic, outside the chunks and in them."""
        self._complete_chunk()         # complete the chunk in progress: records go after it
        if t.type not in self._definitions:
            self._definitions[t.type] = schema_for(t.type)
        encoding, text = self._definitions[t.type]
        out = RecordBuilder()
        if t.type not in self._schemas:
            sid = self._writer.register_schema(t.type, encoding, text.encode('utf-8'))
            self._schemas[t.type] = sid
            Schema(id=sid, name=t.type, encoding=encoding, data=text.encode('utf-8')).write(out)
        meta = {'offered_qos_profiles': yaml.safe_dump(t.qos, sort_keys=False) if t.qos else '',
                'topic_type_hash': t.hash}
        cid = self._writer.register_channel(t.name, 'cdr', self._schemas[t.type], meta)
        Channel(id=cid, topic=t.name, message_encoding='cdr', schema_id=self._schemas[t.type],
                metadata=meta).write(out)
        self._stream.write(out.end())
        self._channels[t.name] = cid

    def add_topic(self, name: str, type_name: str, qos_profiles=()):
        """Declare a topic (before its first message); qos_profiles: dicts of ``qos_dict``."""
        if name in self.topics:
            return
        self._check()
        t = TopicInfo(name, type_name, list(qos_profiles), type_hash(type_name))
        self._guard(self._register, t)
        self.topics[name] = t

    def write(self, topic: str, data: bytes, log_time: int, publish_time: int = 0,
              sequence: int = 0):
        self._check()
        f = self.files[-1]
        if f.count and self._should_split(f, log_time):
            self._guard(self.split)
            f = self.files[-1]
        self._chunk.append((log_time, self._channels[topic], bytes(data),
                            publish_time or log_time, sequence & 0xFFFFFFFF))
        t = self.topics[topic]
        t.count += 1
        f.count += 1
        f.start = log_time if f.start is None else min(f.start, log_time)
        f.end = log_time if f.end is None else max(f.end, log_time)
        self._pending += len(data) + 31
        if self._pending >= self.chunk_size:
            self.flush()

    def write_batch(self, messages):
        """Write ``(topic, data, log_time, publish_time, sequence)`` records in their order: the
        same file as ``write`` of each in turn (chunks completed and files split at the same
        messages), with the bookkeeping done once per batch instead of once per message."""
        if self.max_bag_size or self.max_bag_duration:     # a split may fall inside the batch
            for m in messages:
                self.write(*m)
            return
        self._check()
        add, channels = self._chunk.append, self._channels
        counts, lo, hi, pending, limit = {}, None, None, self._pending, self.chunk_size
        for topic, data, log_time, publish_time, sequence in messages:
            add((log_time, channels[topic], bytes(data), publish_time or log_time,
                 sequence & 0xFFFFFFFF))
            counts[topic] = counts.get(topic, 0) + 1
            if lo is None:
                lo = hi = log_time
            elif log_time < lo:
                lo = log_time
            elif log_time > hi:
                hi = log_time
            pending += len(data) + 31
            if pending >= limit:
                self._pending = pending
                self._account(counts, lo, hi)
                counts, lo, hi = {}, None, None
                self.flush()
                add = self._chunk.append
                pending = 0
        self._pending = pending
        self._account(counts, lo, hi)

    def _account(self, counts: dict, lo, hi):
        """Add the counts and log-time range of messages written to the current file."""
        f = self.files[-1]
        for topic, n in counts.items():
            self.topics[topic].count += n
            f.count += n
        if lo is not None:
            f.start = lo if f.start is None else min(f.start, lo)
            f.end = hi if f.end is None else max(f.end, hi)

    def _should_split(self, f: _File, log_time: int) -> bool:
        if self.max_bag_duration and (log_time - f.start) >= self.max_bag_duration * 1e9:
            return True
        return bool(self.max_bag_size and self._stream.tell() + self._pending >= self.max_bag_size)

    def _check(self):
        if self.failed is not None:
            raise BagError(f'{self.path}: writing failed earlier ({self.failed.strerror}); '
                           + self.recovery_hint())

    def _guard(self, fn, *args):
        try:
            return fn(*args)
        except OSError as exc:
            self.failed = exc
            raise

    def flush(self):
        """Complete the chunk in progress and pass it to the OS (survives the process's end);
        then metadata.yaml says what the completed chunks hold."""
        self._check()
        self._guard(self._complete_chunk)
        self._pending = 0
        self._mark_durable()

    def _mark_durable(self):
        self._durable = ({n: t.count for n, t in self.topics.items()},
                         [(f.path.name, f.start, f.end, f.count) for f in self.files])
        self._guard(self.write_metadata)

    def split(self):
        self._close_file()
        self._open_file()

    def _close_file(self):
        self._complete_chunk()
        self._writer.finish()
        self._stream.close()

    def close(self):
        """Finish the file and metadata.yaml. After a write error: close the file as it is
        (no footer: ``gravbal bag reindex`` finishes it) and keep metadata.yaml at what the
        completed chunks held (rewritten if space permits)."""
        if self.failed is None:
            try:
                self._close_file()
                self.write_metadata()
                return
            except OSError as exc:
                self.failed = exc
        try:
            self._stream.close()
        except OSError:
            pass                      # the buffered tail cannot be written either
        try:
            self.write_metadata(durable=True)
        except OSError:
            pass                      # metadata.yaml stays as the last flush wrote it

    def recovery_hint(self) -> str:
        n = sum(self._durable[0].values()) if self._durable else 0
        return (f'the completed chunks on disk hold at least {n} messages (metadata.yaml says '
                f'so); free some space and run `gravbal bag reindex {self.path}` to finish '
                'the bag')

    @property
    def message_count(self) -> int:
        return sum(t.count for t in self.topics.values())

    def write_metadata(self, durable: bool = False):
        """metadata.yaml of every message written (or, durable=True, of the last flush)."""
        if durable and self._durable is not None:
            counts, files = self._durable
            topics = [TopicInfo(t.name, t.type, t.qos, t.hash, counts.get(n, 0))
                      for n, t in self.topics.items()]
        else:
            topics = list(self.topics.values())
            files = [(f.path.name, f.start, f.end, f.count) for f in self.files]
        write_metadata(self.path, topics, files, self.compression, self.custom_data)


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
    try:
        tmp.write_text(yaml.dump({'rosbag2_bagfile_information': info}, sort_keys=False,
                                 Dumper=_DUMPER), encoding='utf-8')
        os.replace(tmp, path / 'metadata.yaml')
    except OSError:
        tmp.unlink(missing_ok=True)    # never leave a .tmp behind (a full disk)
        raise

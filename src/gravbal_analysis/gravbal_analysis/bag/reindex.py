"""Re-indexing a bag: finish files the recorder did not close, repair damaged ones, rewrite
metadata.yaml. A repair never destroys what it cannot improve (rosbag2's reindexer is the
model: the files are read, never edited in place).

For each .mcap file of the bag (:func:`reindex_file`):

1. the salvage reader (:mod:`.salvage`) reads every intact chunk; a file it cannot read at all
   (not MCAP, empty, random bytes, a FIFO, a directory) is refused with the reason and left
   alone;
2. a file that is closed, intact and whose index agrees is kept as it is (``complete``);
3. otherwise the messages read are written to ``<file>.reindex.tmp`` beside it, indexed and
   closed, **in log-time order** (a stable sort by log time, as rosbag2's reindexer writes; a
   killed recorder's file can step back in log time from one chunk to the next, and messages
   of one log time keep their order in the file), in chunks of ``CHUNK_SIZE`` bytes with
   their message indexes, in ``mcap``'s Writer layout; the new file is read back (its summary
   and Statistics by ``mcap``'s reader, its chunks, CRCs checked, and messages by the salvage
   reader) and replaces the original only if it holds every message that was readable before
   (``repaired``). What it reads back is compared, message by message, with what it wrote
   (topic, channel and schema records, log time, publish time, sequence, the data's bytes), and
   what it wrote is the recovered messages sorted: the same messages as recovered, whatever
   order they were in before. When bytes of the original could not be read (damage, not
   just a cut-off end), the original is kept beside it as ``<file>.damaged``. Any failure (a
   full disk, a failed check) removes the ``.tmp`` and leaves the original as it was
   (``refused``).

Then metadata.yaml is rewritten from what the files hold (also through a .tmp that is removed
on failure).
"""
from __future__ import annotations

import os
import struct
import zlib
from collections import Counter
from dataclasses import dataclass, field
from operator import attrgetter
from pathlib import Path

from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.reader import make_reader
from mcap.records import (Channel, Chunk, ChunkIndex, DataEnd, Header, Schema, Statistics,
                          SummaryOffset)

from .reader import bag_files, decode_qos, read_metadata
from .salvage import MAGIC as MCAP0_MAGIC
from .salvage import bulk, scan_file
from .schema import BagError
from .writer import COMPRESSIONS, TopicInfo, write_metadata

__all__ = ['reindex', 'reindex_file', 'FileResult']

CHUNK_SIZE = 1 << 20        # bytes of messages per chunk of a repaired file (mcap's default)
_MSG = struct.Struct('<BQHIQQ')   # a Message record's opcode, length and fields before the data


@dataclass
class FileResult:
    name: str
    state: str                  # 'complete' | 'repaired' | 'refused'
    before: int = 0             # messages readable before (every intact chunk)
    after: int = 0              # messages the file holds now
    notes: list = field(default_factory=list)
    scan: object = None

    def line(self) -> str:
        text = f'{self.name}: {self.state}: '
        if self.state == 'refused':
            text += f'{self.after} messages kept as they were'
        elif self.state == 'complete':
            text += f'{self.after} messages, closed and intact (left as it is)'
        else:
            text += f'{self.after} messages recovered ({self.before} readable before)'
        return text + ''.join(f'; {n}' for n in self.notes)


def _compress(compression: str, data: bytes) -> tuple:
    if compression == 'zstd':
        import zstandard
        return 'zstd', zstandard.compress(data)
    if compression == 'lz4':
        import lz4.frame
        return 'lz4', lz4.frame.compress(data)
    return '', data


def _write(tmp: Path, scan, keep, compression: str, chunk_size: int = CHUNK_SIZE):
    """The new file: header, schemas and channels (before the first chunk and in the summary),
    the messages of ``keep`` in their order in chunks of about ``chunk_size`` bytes, each followed
    by its message indexes, then DataEnd, the summary (schemas, channels, statistics, chunk
    indexes, summary offsets) and the footer with the summary's CRC: the layout of ``mcap``'s
    own Writer (whose records this uses for everything but the messages and their indexes,
    which are packed here: mcap's per-message writing costs more than the rest of a repair).
    """
    sids, cids, schemas, channels = {}, {}, [], []
    used = sorted({m.channel_id for m in keep})
    for cid in used + [c for c in scan.channels if c not in set(used)]:   # empty ones too
        c = scan.channels[cid]
        if c.schema_id not in sids:
            sch = scan.schemas.get(c.schema_id)
            sids[c.schema_id] = len(schemas) + 1 if sch is not None else 0
            if sch is not None:
                schemas.append(Schema(id=sids[c.schema_id], name=sch.name,
                                      encoding=sch.encoding, data=sch.data))
        cids[cid] = len(channels)
        channels.append(Channel(id=len(channels), schema_id=sids[c.schema_id], topic=c.topic,
                                message_encoding=c.message_encoding, metadata=c.metadata))
    out = RecordBuilder()
    Header(profile='ros2', library='gravbal bag reindex').write(out)
    for r in schemas + channels:
        r.write(out)
    with open(tmp, 'wb') as f:
        f.write(MCAP0_MAGIC)
        pos = len(MCAP0_MAGIC) + out.count
        f.write(out.end())
        chunk_indexes, counts = [], {}
        lo_all = hi_all = None
        ordered = keep                  # in the order given (reindex_file: by log time)
        i, n = 0, len(ordered)
        pack_msg = _MSG.pack
        while i < n:
            body, index, size = [], {}, 0
            lo = ordered[i].log_time
            while i < n and size < chunk_size:
                m = ordered[i]
                c = cids[m.channel_id]
                rec = pack_msg(5, len(m.data) + 22, c, m.sequence, m.log_time, m.publish_time)
                index.setdefault(c, []).extend((m.log_time, size))
                body.append(rec)
                body.append(m.data)
                size += 31 + len(m.data)
                i += 1
            hi = ordered[i - 1].log_time
            records = b''.join(body)
            name, data = _compress(compression, records)
            chunk = RecordBuilder()
            Chunk(compression=name, data=data, message_start_time=lo, message_end_time=hi,
                  uncompressed_crc=zlib.crc32(records), uncompressed_size=len(records)
                  ).write(chunk)
            chunk_bytes = chunk.end()
            chunk_start = pos
            f.write(chunk_bytes)
            pos += len(chunk_bytes)
            offsets, idx_start = {}, pos
            for c, entries in sorted(index.items()):
                counts[c] = counts.get(c, 0) + len(entries) // 2
                payload = struct.pack(f'<{len(entries)}Q', *entries)
                rec = struct.pack('<BQHI', 7, 6 + len(payload), c, len(payload)) + payload
                offsets[c] = pos
                f.write(rec)
                pos += len(rec)
            chunk_indexes.append(ChunkIndex(
                message_start_time=lo, message_end_time=hi, chunk_start_offset=chunk_start,
                chunk_length=len(chunk_bytes), message_index_offsets=offsets,
                message_index_length=pos - idx_start, compression=name,
                compressed_size=len(data), uncompressed_size=len(records)))
            lo_all = lo if lo_all is None else min(lo_all, lo)
            hi_all = hi if hi_all is None else max(hi_all, hi)
        end = RecordBuilder()
        DataEnd(data_section_crc=0).write(end)
        f.write(end.end())
        pos += 13
        summary_start = pos
        summary, offsets = RecordBuilder(), RecordBuilder()
        stats = Statistics(message_count=n, schema_count=len(schemas),
                           channel_count=len(channels), attachment_count=0, metadata_count=0,
                           chunk_count=len(chunk_indexes), message_start_time=lo_all or 0,
                           message_end_time=hi_all or 0,
                           channel_message_counts={c: counts[c] for c in sorted(counts)})
        for op, group in ((Opcode.SCHEMA, schemas), (Opcode.CHANNEL, channels),
                          (Opcode.STATISTICS, [stats]), (Opcode.CHUNK_INDEX, chunk_indexes)):
            if group:
                g0 = summary.count
                for r in group:
                    r.write(summary)
                SummaryOffset(group_opcode=op, group_start=summary_start + g0,
                              group_length=summary.count - g0).write(offsets)
        summary_offset_start = summary_start + summary.count
        tail = summary.end() + offsets.end()
        footer = struct.pack('<BQQQ', Opcode.FOOTER, 20, summary_start, summary_offset_start)
        crc = zlib.crc32(tail + footer)
        f.write(tail + footer + struct.pack('<I', crc) + MCAP0_MAGIC)
        f.flush()
        os.fsync(f.fileno())


def _channel_identity(scan, cid):
    c = scan.channels.get(cid)
    if c is None:
        return None
    sch = scan.schemas.get(c.schema_id)
    return (c.topic, c.message_encoding, dict(c.metadata),
            (sch.name, sch.encoding, sch.data) if sch is not None else None)


def _verify(tmp: Path, scan, written: list) -> str | None:
    """None if the new file is closed, indexed, CRC-valid and holds exactly ``written``: the
    recovered messages in the order they were written (a stable sort of them by log time: a
    permutation, so the same messages as recovered whatever their order before).

    Two readers: ``mcap``'s (the summary, its CRC, the Statistics record: messages per topic)
    and the salvage reader (every chunk's CRC; every message read back and compared with the
    one written: topic, channel and schema records, log time, publish time, sequence and the
    data's bytes)."""
    with open(tmp, 'rb') as f:
        summary = make_reader(f, validate_crcs=True).get_summary()
    if summary is None or summary.statistics is None:
        return 'the new file has no summary'
    topic = {c: ch.topic for c, ch in scan.channels.items()}
    per_topic = Counter(topic[m.channel_id] for m in written)
    indexed = Counter()
    for c, n in summary.statistics.channel_message_counts.items():
        indexed[summary.channels[c].topic if c in summary.channels else None] += n
    total = len(written)
    if summary.statistics.message_count != total or +indexed != +per_topic:
        return (f'the new file indexes {summary.statistics.message_count} messages, '
                f'not {total}')
    back = scan_file(tmp)
    if not back.closed or back.summary_messages != total or len(back.messages) != total:
        return 'the new file does not read back closed and intact: ' + back.describe()
    same = {}                      # (old channel, new channel) -> records equal
    for k, (a, b) in enumerate(zip(written, back.messages)):
        pair = (a.channel_id, b.channel_id)
        if pair not in same:
            same[pair] = _channel_identity(scan, pair[0]) == _channel_identity(back, pair[1])
        if not (same[pair] and a.log_time == b.log_time and a.data == b.data
                and a.sequence == b.sequence and a.publish_time == b.publish_time):
            return (f'the messages read back differ from the ones recovered (message {k} of '
                    f'{total}, {topic[a.channel_id]} at log time {a.log_time})')
    return None


def reindex_file(fp, compression: str = 'zstd') -> FileResult:
    """Finish or repair one .mcap file (module doc); never raises for a bad file."""
    with bulk():
        return _reindex_file(fp, compression)


def _reindex_file(fp, compression: str) -> FileResult:
    fp = Path(fp)
    res = FileResult(fp.name, 'refused')
    try:
        scan = scan_file(fp)
    except BagError as exc:
        res.notes.append(f'cannot read it: {exc}')
        return res
    res.scan = scan
    keep = [m for m in scan.messages if m.channel_id in scan.channels]
    res.before = res.after = len(keep)
    if len(keep) < len(scan.messages):
        res.notes.append(f'{len(scan.messages) - len(keep)} messages whose channel record is '
                         'lost cannot be attributed to a topic')
    if scan.closed and scan.summary_messages == len(scan.messages):
        res.state = 'complete'
        return res
    if not keep and not scan.channels and scan.damaged:
        res.notes.append('nothing readable in it: ' + scan.describe())
        return res
    res.notes.append(scan.describe())
    tmp = fp.with_name(fp.name + '.reindex.tmp')
    written = sorted(keep, key=attrgetter('log_time'))     # stable: ties keep file order
    try:
        _write(tmp, scan, written, compression)
        problem = _verify(tmp, scan, written)
        if problem:
            res.notes.append(f'not replaced: {problem}')
            return res
        if scan.damaged:
            damaged = fp.with_name(fp.name + '.damaged')
            os.replace(fp, damaged)
            res.notes.append(f'the original is kept as {damaged.name}')
        os.replace(tmp, fp)
        res.state = 'repaired'
    except OSError as exc:
        res.notes.append(f'not replaced: writing the repaired file failed ({exc.strerror}; it '
                         f'needs about {fp.stat().st_size} bytes free beside it)')
    finally:
        tmp.unlink(missing_ok=True)
    return res


def reindex(path, compression: str = 'zstd') -> dict:
    """Finish or repair every file of a bag (directory or one .mcap file) and rewrite the
    directory's metadata.yaml from what the files hold. Returns {file name: FileResult};
    BagError when there is no bag to work on or metadata.yaml cannot be written."""
    p = Path(path)
    if compression not in COMPRESSIONS:
        raise BagError(f'unknown compression {compression!r}')
    files = bag_files(p)
    results = {fp.name: reindex_file(fp, compression) for fp in files}
    if not p.is_dir():
        return results
    custom = {}
    try:
        custom = dict(read_metadata(p).get('custom_data') or {})
    except BagError:
        pass
    custom['reindexed_by'] = 'gravbal bag reindex'
    topics: dict[str, TopicInfo] = {}
    entries = []
    for fp in files:
        scan = results[fp.name].scan      # what the file holds now: a repaired file holds the
        if scan is None:                  # messages of the scan that have a channel
            continue                      # refused and unreadable: not part of the bag
        times = []
        for ch in scan.channels.values():
            if ch.topic not in topics:
                s = scan.schemas.get(ch.schema_id)
                topics[ch.topic] = TopicInfo(ch.topic, s.name if s else '',
                                             decode_qos(ch.metadata),
                                             ch.metadata.get('topic_type_hash', ''))
        n = 0
        for m in scan.messages:
            ch = scan.channels.get(m.channel_id)
            if ch is not None:
                topics[ch.topic].count += 1
                times.append(m.log_time)
                n += 1
        entries.append((fp.name, min(times) if times else None, max(times) if times else None,
                        n))
    try:
        write_metadata(p, list(topics.values()), entries, compression, custom)
    except OSError as exc:
        raise BagError(f'{p}: metadata.yaml could not be rewritten ({exc.strerror}); the '
                       'files are ' + ', '.join(r.line() for r in results.values())) from exc
    return results

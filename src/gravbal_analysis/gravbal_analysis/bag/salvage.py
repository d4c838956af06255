"""Reading what is intact in an MCAP file, whatever happened to it (the salvage reader).

An MCAP file is the magic ``\\x89MCAP0\\r\\n``, then records, each an opcode byte, a uint64
little-endian length and that many bytes of body, then the magic again. Messages live inside
Chunk records (opcode 0x06), whose body carries the CRC-32 of its uncompressed records, so a
chunk is either provably intact or skipped. A file that the recorder did not close (SIGKILL, a
full disk) ends in the middle of a record and has no footer; one byte damaged anywhere breaks
the readers that check the header, the footer or the summary.

``scan_file`` walks the records from the front and keeps every Schema, Channel and Message of
the data section and of every chunk whose CRC holds. Where a record cannot be read (a damaged
length, an unknown opcode, a chunk whose CRC or decompression fails) it searches forward for the
next intact chunk (a chunk at an offset whose fields are consistent, whose compression is known,
and whose records decompress to the size and CRC the chunk states), so one damaged chunk costs
its own messages and no others. The summary section is read when the footer and the summary
CRC are valid; it only adds Schemas and Channels (messages are counted from the chunks).

The result says what the file holds and what was lost: damaged regions (offset, bytes,
reason), a cut-off tail, whether the header and the footer/summary are intact.

``scan_indexed`` is the fast way for a file that was closed: it reads the summary (its CRC
checked; the Statistics record's message counts per channel, the Schema and Channel records)
and checks the data section without parsing a message: every top-level record from the
header to DataEnd is where the one before says, every chunk's own lengths and compression
agree, and the Schema and Channel records outside the chunks equal the summary's. With
``verify`` (the default) every chunk's CRC is checked too (decompressed in C, its records not
walked: about 230 MB of file per CPU second); without it nothing is decompressed and the time
does not grow with the messages (``gravbal bag info`` without ``--verify``: damage inside a
chunk's compressed bytes is then found by the readers that walk the messages, which check
every CRC). When any of that fails (or the file has no summary, no Statistics or chunks
without CRCs) it returns None and ``scan_file`` reads the file as above, so a damaged file
is described the same way whichever reads it first. Its result has ``counts`` but no
``messages`` (``from_summary``); ``loaded()`` reads them.
"""
from __future__ import annotations

import gc
import io
import mmap
import os
import stat
import struct
import zlib
from collections import namedtuple
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

from mcap.data_stream import ReadDataStream
from mcap.records import Channel, Schema, Statistics

from .schema import BagError

__all__ = ['MAGIC', 'FileScan', 'MessageRecord', 'scan_file', 'scan_indexed',
           'check_regular_file', 'bulk']

MAGIC = b'\x89MCAP0\r\n'
OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK = 1, 2, 3, 4, 5, 6
OP_STATISTICS, OP_DATA_END = 0x0B, 0x0F
_KNOWN_OPS = frozenset(range(1, 0x10))
_FOOTER_LEN = 1 + 8 + 20 + len(MAGIC)      # opcode, length, body, magic
#: a record length beyond this is damage, not data (chunks are ~1 MiB; 4 GiB is generous)
_MAX_RECORD = 1 << 32
_COMPRESSIONS = ('', 'zstd', 'lz4')
_HEAD = struct.Struct('<BQ')           # a record's opcode and length
_MSG = struct.Struct('<HIQQ')          # a Message's channel id, sequence, log and publish time


@contextmanager
def bulk():
    """The cyclic garbage collector paused while a walk makes 10^5-10^7 acyclic objects (it
    would traverse all of them again and again: a third to a half of a scan's time), and
    restored as it was afterwards."""
    was = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was:
            gc.enable()


#: a Message record of a chunk: the fields of ``mcap.records.Message``, as a named tuple (made
#: in C by ``_record``: a walk makes one per message)
MessageRecord = namedtuple('MessageRecord', 'channel_id sequence log_time publish_time data')
_new_tuple = tuple.__new__


def _record(fields: tuple, data: bytes) -> MessageRecord:
    return _new_tuple(MessageRecord, fields + (data,))


def check_regular_file(path) -> Path:
    """The path if it is a regular file; BagError saying what it is otherwise (a FIFO or a
    device would block a reader, a directory is not a file)."""
    p = Path(path)
    try:
        mode = os.stat(p).st_mode
    except OSError as exc:
        raise BagError(f'{p}: {exc.strerror}') from exc
    if stat.S_ISDIR(mode):
        raise BagError(f'{p} is a directory, not an .mcap file')
    if not stat.S_ISREG(mode):
        raise BagError(f'{p} is not a regular file (a FIFO, socket or device): not read')
    return p


@dataclass
class FileScan:
    """What ``scan_file`` found in one file."""
    path: Path
    size: int = 0
    header_ok: bool = False           # magic and Header record intact
    library: str = ''
    footer_ok: bool = False           # footer, summary and their CRC intact (an indexed file)
    summary_messages: int | None = None   # the Statistics record's count, when footer_ok
    schemas: dict = field(default_factory=dict)     # id -> Schema
    channels: dict = field(default_factory=dict)    # id -> Channel
    messages: list = field(default_factory=list)    # Message records, in file order
    chunks: int = 0                   # intact chunks read
    damaged: list = field(default_factory=list)     # (offset, bytes, reason) skipped
    truncated_at: int | None = None   # offset of a record the file ends in
    data_end: bool = False            # the DataEnd record was reached (the recorder closed it)
    counts: dict = field(default_factory=dict)      # channel id -> messages in the file
    statistics: object = None         # the summary's Statistics record, when footer_ok
    from_summary: bool = False        # scan_indexed: counts from the summary, no messages read

    @property
    def message_count(self) -> int:
        return sum(self.counts.values()) if self.from_summary else len(self.messages)

    def loaded(self) -> 'FileScan':
        """This scan with its messages (a scan of ``scan_indexed`` reads them now)."""
        return scan_file(self.path) if self.from_summary else self

    @property
    def closed(self) -> bool:
        """Written to the end and indexed: the recorder closed it and nothing is damaged."""
        return self.footer_ok and self.header_ok and not self.damaged

    @property
    def lost_bytes(self) -> int:
        return sum(n for _, n, _ in self.damaged)

    def describe(self) -> str:
        """One line: what the file holds and what is wrong with it."""
        parts = [f'{self.message_count} messages in {self.chunks} intact chunks']
        if not self.header_ok:
            parts.append('header damaged')
        if self.damaged:
            parts.append(f'{len(self.damaged)} damaged region(s), {self.lost_bytes} bytes '
                         'skipped (' + '; '.join(f'at {o}: {r}' for o, _, r in self.damaged[:3])
                         + (' ...' if len(self.damaged) > 3 else '') + ')')
        if self.truncated_at is not None:
            parts.append(f'cut off at byte {self.truncated_at} of a record (not closed)')
        elif not self.data_end:
            parts.append('no end of data (not closed)')
        if self.data_end and not self.footer_ok:
            parts.append('footer or summary damaged (not indexed)')
        return ', '.join(parts)


def _parse(cls, body: bytes):
    return cls.read(ReadDataStream(io.BytesIO(body)))


def _record_at(data: bytes, pos: int, end: int):
    """(opcode, body start, body end) of a plausible record at pos, or None."""
    if pos + 9 > end:
        return None
    op = data[pos]
    (length,) = struct.unpack_from('<Q', data, pos + 1)
    if op not in _KNOWN_OPS or length > _MAX_RECORD:
        return None
    return op, pos + 9, pos + 9 + length


def _decompress(compression: str, payload: bytes, size: int) -> bytes:
    if compression == '':
        return payload
    if compression == 'zstd':
        import zstandard
        return zstandard.ZstdDecompressor().decompress(payload, max_output_size=size)
    import lz4.frame
    return lz4.frame.decompress(payload)


def _chunk_fields(body):
    """(compression, uncompressed size, CRC, offset of the records) of a Chunk body (bytes or
    a memoryview), its own fields checked (lengths, a known compression), nothing
    decompressed; raises ValueError when they disagree."""
    if len(body) < 8 * 3 + 4 + 4:
        raise ValueError('chunk too short')
    _, _, usize, crc, clen = struct.unpack_from('<QQQII', body, 0)
    if clen > 8:
        raise ValueError('bad compression name length')
    off = 32
    compression = bytes(body[off:off + clen]).decode('ascii', errors='replace')
    if compression not in _COMPRESSIONS:
        raise ValueError(f'unknown compression {compression!r}')
    off += clen
    if off + 8 > len(body):
        raise ValueError('chunk too short')
    (rlen,) = struct.unpack_from('<Q', body, off)
    off += 8
    if off + rlen != len(body) or usize > _MAX_RECORD:
        raise ValueError('chunk lengths disagree')
    return compression, usize, crc, off


def _chunk_records(body: bytes):
    """The uncompressed records of a Chunk body; raises ValueError when it is not intact."""
    compression, usize, crc, off = _chunk_fields(body)
    try:
        records = _decompress(compression, body[off:], usize)
    except Exception as exc:     # noqa: BLE001 - any decompression failure is damage
        raise ValueError(f'{compression} decompression failed ({exc})') from exc
    if len(records) != usize:
        raise ValueError(f'uncompressed size {len(records)} != {usize}')
    if crc and zlib.crc32(records) != crc:
        raise ValueError('CRC mismatch')
    return records


class _Scanner:
    def __init__(self, scan: FileScan, data: bytes):
        self.s, self.data = scan, data
        self.failed = set()           # offsets of records that failed: never tried again
        self.loose = ({}, {})         # schemas, channels outside chunks (no CRC covers them)

    def take(self, op: int, body: bytes, in_chunk: bool, where: int = 0) -> None:
        """Keep a record; schemas and channels from a chunk (CRC-checked) win over the copies
        outside the chunks, which are used only for ids no chunk or summary has."""
        s = self.s
        if op in (OP_SCHEMA, OP_CHANNEL):
            r = _parse(Schema if op == OP_SCHEMA else Channel, body)
            verified = s.schemas if op == OP_SCHEMA else s.channels
            if in_chunk:
                verified.setdefault(r.id, r)
            else:
                self.loose[op == OP_CHANNEL].setdefault(r.id, (r, where, len(body) + 9))
        elif op == OP_MESSAGE:
            if len(body) < 22:
                raise ValueError('message record too short')
            s.messages.append(_record(_MSG.unpack_from(body, 0), body[22:]))

    def chunk(self, body: bytes) -> None:
        """Take the records of an intact chunk (ValueError if it is not): all of them or, when
        one is malformed, none. Messages are parsed here in one loop (the chunks hold nearly
        every record of a file)."""
        records = _chunk_records(body)
        n, p, msgs, others = len(records), 0, [], []
        head, msg, new, add = _HEAD.unpack_from, _MSG.unpack_from, _new_tuple, msgs.append
        while p < n:
            if p + 9 > n:
                raise ValueError('malformed records inside the chunk')
            op, length = head(records, p)
            b0 = p + 9
            p = b0 + length
            if p > n:
                raise ValueError('malformed records inside the chunk')
            if op == OP_MESSAGE:
                if length < 22:
                    raise ValueError('malformed records inside the chunk')
                add(new(MessageRecord, msg(records, b0) + (records[b0 + 22:p],)))
            elif op not in _KNOWN_OPS:
                raise ValueError('malformed records inside the chunk')
            elif op in (OP_SCHEMA, OP_CHANNEL):
                others.append((op, records[b0:p]))
        for op, b in others:
            self.take(op, b, True)
        self.s.messages.extend(msgs)
        self.s.chunks += 1

    def next_chunk(self, start: int, end: int):
        """Offset of the next intact chunk at or after start, or None."""
        data = self.data
        p = data.find(b'\x06', start, end)
        while p != -1:
            rec = _record_at(data, p, end)
            if rec is not None and rec[2] <= end and p not in self.failed:
                try:
                    _chunk_records(data[rec[1]:rec[2]])
                    return p
                except ValueError:
                    pass
            p = data.find(b'\x06', p + 1, end)
        return None

    def walk(self, pos: int, end: int, indexed: bool) -> None:
        """Records from pos to end. After a failure the search for the next intact chunk
        starts at the end of the last intact chunk (``anchor``), so that a damaged length that
        jumped over intact chunks does not lose them."""
        s, data = self.s, self.data
        anchor = pos
        while pos < end:
            rec = _record_at(data, pos, end)
            reason = None
            if rec is None:
                if end - pos < 9 and not indexed:
                    s.truncated_at = pos
                    return
                reason = 'unreadable record'
            elif rec[2] > end:
                reason = 'record length runs past the end of the data'
            else:
                op, b0, b1 = rec
                try:
                    if op == OP_CHUNK:
                        self.chunk(data[b0:b1])
                        anchor = b1
                    elif op == OP_DATA_END:
                        s.data_end = True
                        return
                    elif op in (OP_SCHEMA, OP_CHANNEL, OP_MESSAGE):
                        self.take(op, data[b0:b1], False, pos)
                    elif op == OP_HEADER and pos == len(MAGIC):
                        rs = ReadDataStream(io.BytesIO(data[b0:b1]))
                        rs.read_prefixed_string()
                        s.library = rs.read_prefixed_string()
                except Exception as exc:      # noqa: BLE001 - a damaged record of any kind
                    why = exc.args[0] if isinstance(exc, ValueError) and exc.args else repr(exc)
                    reason = f'record {op:#04x}: {why}'
            if reason is None:
                pos = rec[2]
                continue
            self.failed.add(pos)
            nxt = self.next_chunk(anchor, end)
            if nxt is None:
                if rec is not None and rec[2] > end and not indexed:
                    s.truncated_at = pos         # the file was cut in this record
                else:
                    s.damaged.append((pos, end - pos, reason))
                return
            if nxt > pos:
                s.damaged.append((pos, nxt - pos, reason))
            else:
                s.damaged.append((pos, 0, reason + '; an earlier record length was damaged'))
            pos = nxt


def _read_summary(scan: FileScan, data: bytes):
    """Footer and summary, when intact: adds their schemas and channels; returns the offset the
    data section ends at (the summary's start), or None."""
    n = len(data)
    if n < len(MAGIC) + _FOOTER_LEN or data[-len(MAGIC):] != MAGIC:
        return None
    f = n - _FOOTER_LEN
    if data[f] != OP_FOOTER or struct.unpack_from('<Q', data, f + 1)[0] != 20:
        return None
    summary_start, offsets_start, crc = struct.unpack_from('<QQI', data, f + 9)
    if summary_start == 0:
        return None
    if not (len(MAGIC) < summary_start <= f) or (offsets_start and not
                                                 summary_start <= offsets_start <= f):
        return None
    if crc and zlib.crc32(data[summary_start:f + 9 + 16]) != crc:
        return None
    pos, stats = summary_start, None
    found = []
    while pos < f:
        rec = _record_at(data, pos, f)
        if rec is None or rec[2] > f:
            return None
        found.append((rec[0], data[rec[1]:rec[2]]))
        pos = rec[2]
    try:
        for op, body in found:
            if op == OP_SCHEMA:
                r = _parse(Schema, body)
                scan.schemas.setdefault(r.id, r)
            elif op == OP_CHANNEL:
                r = _parse(Channel, body)
                scan.channels.setdefault(r.id, r)
            elif op == OP_STATISTICS:
                stats = _parse(Statistics, body)
    except Exception:      # noqa: BLE001 - a summary that does not parse is not intact
        return None
    scan.footer_ok = True
    scan.statistics = stats
    scan.summary_messages = stats.message_count if stats is not None else None
    return summary_start


def _header_ok(data: bytes, end: int) -> bool:
    """The Header record right after the magic: two strings that fill its body exactly."""
    rec = _record_at(data, len(MAGIC), end)
    if rec is None or rec[0] != OP_HEADER or rec[2] > end or rec[2] - rec[1] < 8:
        return False
    (n1,) = struct.unpack_from('<I', data, rec[1])
    if rec[1] + 4 + n1 + 4 > rec[2]:
        return False
    (n2,) = struct.unpack_from('<I', data, rec[1] + 4 + n1)
    return rec[1] + 8 + n1 + n2 == rec[2]


def scan_file(path) -> FileScan:
    """Everything intact in an MCAP file (module doc). BagError if it is not a regular file or
    holds nothing recognisable as MCAP."""
    with bulk():
        return _scan_file(path)


def _scan_file(path) -> FileScan:
    p = check_regular_file(path)
    try:
        data = p.read_bytes()
    except OSError as exc:
        raise BagError(f'{p}: {exc.strerror}') from exc
    scan = FileScan(p, len(data))
    data_stop = _read_summary(scan, data)
    end = len(data) if data_stop is None else data_stop
    magic = data[:len(MAGIC)] == MAGIC
    walker = _Scanner(scan, data)
    start = len(MAGIC)
    scan.header_ok = magic and _header_ok(data, end)
    if len(data) <= len(MAGIC):
        raise BagError(f'{p}: {len(data)} bytes, not an MCAP file')
    if not magic:
        scan.damaged.append((0, len(MAGIC), 'magic bytes damaged'))
    walker.walk(start, end, data_stop is not None)
    for verified, loose in zip((scan.schemas, scan.channels), walker.loose):
        for k, (r, where, size) in loose.items():
            if k in verified and verified[k] != r:
                scan.damaged.append((where, size, f'the {type(r).__name__} record {k} outside '
                                     'the chunks differs from its CRC-checked copy'))
            verified.setdefault(k, r)
    if not (magic or scan.chunks or scan.messages or scan.footer_ok):
        raise BagError(f'{p}: not an MCAP file (no MCAP magic and no intact record)')
    counts = scan.counts
    for m in scan.messages:
        counts[m.channel_id] = counts.get(m.channel_id, 0) + 1
    return scan


def _library(data, end: int) -> str:
    rec = _record_at(data, len(MAGIC), end)
    rs = ReadDataStream(io.BytesIO(data[rec[1]:rec[2]]))
    rs.read_prefixed_string()
    return rs.read_prefixed_string()


def _indexed(p: Path, data, verify: bool = True) -> FileScan | None:
    """``scan_indexed`` on the file's bytes (module doc)."""
    scan = FileScan(p, len(data))
    end = _read_summary(scan, data)
    stats = scan.statistics
    if end is None or stats is None or data[:len(MAGIC)] != MAGIC or not _header_ok(data, end):
        return None
    scan.header_ok = True
    scan.library = _library(data, end)
    summary = (dict(scan.schemas), dict(scan.channels))
    pos, chunks = len(MAGIC), 0
    while pos < end:
        rec = _record_at(data, pos, end)
        if rec is None or rec[2] > end:
            return None
        op, b0, b1 = rec
        try:
            if op == OP_CHUNK:
                if b1 - b0 < 28 or not struct.unpack_from('<I', data, b0 + 24)[0]:
                    return None               # no CRC: nothing proves it intact
                if verify:
                    _chunk_records(data[b0:b1])
                else:
                    _chunk_fields(memoryview(data)[b0:b1])
                chunks += 1
            elif op in (OP_SCHEMA, OP_CHANNEL):
                r = _parse(Schema if op == OP_SCHEMA else Channel, data[b0:b1])
                if summary[op == OP_CHANNEL].get(r.id) != r:
                    return None
            elif op == OP_MESSAGE and b1 - b0 < 22:
                return None
            elif op == OP_DATA_END:
                if b1 != end:
                    return None
                scan.data_end = True
            elif op == OP_HEADER and pos != len(MAGIC):
                return None
        except Exception:      # noqa: BLE001 - anything that does not read: scan_file decides
            return None
        pos = b1
    counts = dict(stats.channel_message_counts)
    if (not scan.data_end or chunks != stats.chunk_count
            or sum(counts.values()) != stats.message_count
            or any(c not in scan.channels for c in counts)):
        return None
    scan.chunks, scan.counts, scan.from_summary = chunks, counts, True
    return scan


def scan_indexed(path, verify: bool = True) -> FileScan | None:
    """What a closed, intact file holds, from its summary (module doc; ``verify``: every
    chunk's CRC checked too); None when that cannot be shown (``scan_file`` then reads it).
    BagError if it is not a regular file."""
    p = check_regular_file(path)
    try:
        with open(p, 'rb') as f:
            data = mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ)
    except (OSError, ValueError):         # empty, or cannot be mapped: scan_file says why
        return None
    try:
        return _indexed(p, data, verify)
    finally:
        data.close()

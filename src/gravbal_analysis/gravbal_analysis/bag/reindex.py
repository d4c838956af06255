"""Re-indexing a bag: finish files the recorder did not close, repair damaged ones, rewrite
metadata.yaml. A repair never destroys what it cannot improve (rosbag2's reindexer is the
model: the files are read, never edited in place).

For each .mcap file of the bag (:func:`reindex_file`):

1. the salvage reader (:mod:`.salvage`) reads every intact chunk; a file it cannot read at all
   (not MCAP, empty, random bytes, a FIFO, a directory) is refused with the reason and left
   alone;
2. a file that is closed, intact and whose index agrees is kept as it is (``complete``);
3. otherwise the messages read are written to ``<file>.reindex.tmp`` beside it, indexed and
   closed; the new file is read back (chunk CRCs checked, every message compared with what was
   read) and replaces the original only if it holds every message that was readable before
   (``repaired``). When bytes of the original could not be read (damage, not just a cut-off
   end), the original is kept beside it as ``<file>.damaged``. Any failure (a full disk, a
   failed check) removes the ``.tmp`` and leaves the original as it was (``refused``).

Then metadata.yaml is rewritten from what the files hold (also through a .tmp that is removed
on failure).
"""
from __future__ import annotations

import os
import zlib
from dataclasses import dataclass, field
from pathlib import Path

from mcap.reader import NonSeekingReader, make_reader
from mcap.writer import Writer

from .reader import bag_files, decode_qos, read_metadata
from .salvage import scan_file
from .schema import BagError
from .writer import COMPRESSIONS, TopicInfo, write_metadata

__all__ = ['reindex', 'reindex_file', 'FileResult']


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


def _key(topic, m):
    return (topic, m.log_time, m.publish_time, m.sequence, zlib.crc32(m.data), len(m.data))


def _write(tmp: Path, scan, keep, compression: str):
    with open(tmp, 'wb') as f:
        w = Writer(f, compression=COMPRESSIONS[compression])
        w.start(profile='ros2', library='gravbal bag reindex')
        sids, cids = {}, {}
        for ch in sorted({m.channel_id for m in keep}):
            c = scan.channels[ch]
            if c.schema_id not in sids:
                s = scan.schemas.get(c.schema_id)
                sids[c.schema_id] = (w.register_schema(s.name, s.encoding, s.data)
                                     if s is not None else 0)
            cids[ch] = w.register_channel(c.topic, c.message_encoding, sids[c.schema_id],
                                          c.metadata)
        for c in scan.channels.values():       # channels without messages: keep them too
            if c.id not in cids:
                s = scan.schemas.get(c.schema_id)
                if c.schema_id not in sids:
                    sids[c.schema_id] = (w.register_schema(s.name, s.encoding, s.data)
                                         if s is not None else 0)
                cids[c.id] = w.register_channel(c.topic, c.message_encoding,
                                                sids[c.schema_id], c.metadata)
        for m in keep:
            w.add_message(cids[m.channel_id], m.log_time, m.data, m.publish_time, m.sequence)
        w.finish()
        f.flush()
        os.fsync(f.fileno())


def _verify(tmp: Path, expected: list) -> str | None:
    """None if the new file is closed, indexed, CRC-valid and holds exactly ``expected``."""
    with open(tmp, 'rb') as f:
        summary = make_reader(f, validate_crcs=True).get_summary()
    if summary is None or summary.statistics is None:
        return 'the new file has no summary'
    if summary.statistics.message_count != len(expected):
        return (f'the new file indexes {summary.statistics.message_count} messages, '
                f'not {len(expected)}')
    with open(tmp, 'rb') as f:
        got = [_key(ch.topic, m)
               for _, ch, m in NonSeekingReader(f, validate_crcs=True).iter_messages()]
    if got != expected:
        return 'the messages read back differ from the ones recovered'
    return None


def reindex_file(fp, compression: str = 'zstd') -> FileResult:
    """Finish or repair one .mcap file (module doc); never raises for a bad file."""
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
    expected = [_key(scan.channels[m.channel_id].topic, m) for m in keep]
    try:
        _write(tmp, scan, keep, compression)
        problem = _verify(tmp, expected)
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
        r = results[fp.name]
        try:
            scan = scan_file(fp) if r.state != 'complete' else r.scan
        except BagError:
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


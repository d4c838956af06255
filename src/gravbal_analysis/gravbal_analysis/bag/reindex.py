"""Re-indexing a bag after an abrupt end: complete every cut file and rewrite metadata.yaml."""
from __future__ import annotations

import os
from pathlib import Path

from mcap.reader import make_reader
from mcap.records import Channel, Message, Schema
from mcap.writer import Writer

from .reader import decode_qos, iter_records
from .schema import BagError
from .writer import COMPRESSIONS, TopicInfo, write_metadata

__all__ = ['reindex']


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
    topics: dict[str, TopicInfo] = {}
    entries, report = [], {}
    for fp in files:
        complete = _file_is_complete(fp)
        records = list(iter_records(fp, {}))
        schemas = {r.id: r for r in records if isinstance(r, Schema)}
        channels = {r.id: r for r in records if isinstance(r, Channel)}
        msgs = [r for r in records if isinstance(r, Message)]
        if not complete:
            _rewrite(fp, schemas, channels, msgs, compression)
        for ch in channels.values():
            if ch.topic not in topics:
                topics[ch.topic] = TopicInfo(ch.topic, schemas[ch.schema_id].name,
                                          decode_qos(ch.metadata),
                                          ch.metadata.get('topic_type_hash', ''))
        for m in msgs:
            topics[channels[m.channel_id].topic].count += 1
        times = [m.log_time for m in msgs]
        entries.append((fp.name, min(times) if times else None, max(times) if times else None,
                        len(msgs)))
        report[fp.name] = (len(msgs), 'complete' if complete else 'repaired')
    write_metadata(p, list(topics.values()), entries, compression,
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

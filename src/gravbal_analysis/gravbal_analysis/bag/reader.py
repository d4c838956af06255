"""Reading rosbag2-layout MCAP bags: the files of a bag, its messages in order, its summary.

A file cut short by an abrupt end (the recorder was killed) is read up to its last complete
chunk; chunk CRCs are validated.
"""
from __future__ import annotations

import struct
from dataclasses import dataclass, field
from pathlib import Path

import yaml
from mcap.exceptions import McapError
from mcap.records import Channel, Message, Schema
from mcap.stream_reader import CRCValidationError, StreamReader

from .schema import BagError

__all__ = ['bag_files', 'BagMessage', 'iter_records', 'decode_qos', 'read_bag',
           'bag_summary']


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


def iter_records(path: Path, state: dict):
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


def decode_qos(meta: dict) -> list:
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
        for r in iter_records(fp, {}):
            if isinstance(r, Schema):
                schemas[r.id] = r
            elif isinstance(r, Channel):
                if r.id not in channels:
                    channels[r.id] = (r.topic, schemas[r.schema_id].name, decode_qos(r.metadata))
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

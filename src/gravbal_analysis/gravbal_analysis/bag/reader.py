"""Reading rosbag2-layout MCAP bags: the files of a bag, its messages in order, its state.

Every file is read with the salvage reader (:mod:`.salvage`): every chunk whose CRC holds, also
from a file the recorder did not close (killed, full disk) or that is damaged; ``inspect_bag``
says what the files hold against what metadata.yaml says, and what is wrong with them.
A bag is a directory (metadata.yaml and .mcap files) or a single .mcap file.

``inspect_bag`` reads a closed file from its summary (``salvage.scan_indexed``: the Statistics
record's counts per channel, the Schema and Channel records, every chunk's CRC checked without
walking the messages), and walks the messages only of a file that was not closed or is
damaged; either way it reports the same. Walking readers (``read_bag``,
``BagReport.messages_of``: the player, the summaries) decode a channel's topic, type and QoS
once per channel, not once per message.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import yaml

from .salvage import check_regular_file, scan_file, scan_indexed
from .schema import BagError

__all__ = ['bag_files', 'BagMessage', 'decode_qos', 'read_bag', 'read_metadata', 'bag_summary',
           'BagReport', 'inspect_bag']


def read_metadata(path) -> dict:
    """``rosbag2_bagfile_information`` of a bag directory's metadata.yaml; BagError saying what
    is wrong with it (missing, not YAML, not rosbag2's layout)."""
    meta = Path(path) / 'metadata.yaml'
    try:
        text = check_regular_file(meta).read_text(encoding='utf-8')
    except UnicodeDecodeError as exc:
        raise BagError(f'{meta}: not text ({exc.reason})') from exc
    except OSError as exc:
        raise BagError(f'{meta}: {exc.strerror}') from exc
    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise BagError(f'{meta}: not valid YAML ({str(exc).splitlines()[0]})') from exc
    info = doc.get('rosbag2_bagfile_information') if isinstance(doc, dict) else None
    if not isinstance(info, dict):
        raise BagError(f'{meta}: no rosbag2_bagfile_information mapping')
    topics = info.get('topics_with_message_count', [])
    files = info.get('relative_file_paths', [])
    ok = isinstance(topics, list) and isinstance(files, list) and all(
        isinstance(t, dict) and isinstance(t.get('topic_metadata'), dict)
        and isinstance(t['topic_metadata'].get('name'), str)
        and isinstance(t['topic_metadata'].get('type'), str)
        and isinstance(t.get('message_count', 0), int) for t in topics) and all(
        isinstance(f, str) for f in files)
    if not ok:
        raise BagError(f'{meta}: topics_with_message_count or relative_file_paths is not '
                       "rosbag2's layout")
    return info


def bag_files(path, notes: list | None = None) -> list:
    """The .mcap files of a bag: [path] for a file; for a directory metadata.yaml's files that
    exist, then any other ``*.mcap`` in it (a split the metadata does not list yet). With a
    broken metadata.yaml the directory's ``*.mcap`` files, and the reason appended to notes."""
    p = Path(path)
    if not p.exists():
        raise BagError(f'{p}: no such bag (directory or .mcap file)')
    if not p.is_dir():
        return [check_regular_file(p)]
    listed = []
    try:
        listed = [p / Path(x).name for x in read_metadata(p).get('relative_file_paths', [])]
    except BagError as exc:
        if notes is not None:
            notes.append(f'{exc}; reading the .mcap files of the directory')
    found = sorted((x for x in p.glob('*.mcap')), key=lambda x: (len(x.name), x.name))
    files = [x for x in listed if x.exists()] + [x for x in found if x not in listed]
    if notes is not None:
        notes.extend(f'{x.name} is listed in metadata.yaml but missing' for x in listed
                     if not x.exists())
    if not files:
        raise BagError(f'{p}: no .mcap files')
    return files


@dataclass(slots=True)
class BagMessage:
    """One message; ``qos`` is its channel's offered QoS profiles (one list shared by the
    messages of a channel: do not modify it)."""
    topic: str
    type: str
    data: bytes
    log_time: int
    publish_time: int
    sequence: int
    qos: list = field(default_factory=list)


def decode_qos(meta: dict) -> list:
    text = meta.get('offered_qos_profiles', '')
    try:
        q = yaml.safe_load(text) if text else []
    except yaml.YAMLError:
        return []
    return q if isinstance(q, list) else []


def _channel_info(scan, topics=None) -> dict:
    """{channel id: (topic, type, qos)} of a scan's channels (of ``topics``): the per-channel
    work, done once per channel."""
    out = {}
    for cid, ch in scan.channels.items():
        if topics is None or ch.topic in topics:
            schema = scan.schemas.get(ch.schema_id)
            out[cid] = (ch.topic, schema.name if schema else '', decode_qos(ch.metadata))
    return out


def _messages(scan, topics=None):
    info = _channel_info(scan, topics)
    for r in scan.messages:
        i = info.get(r.channel_id)
        if i is not None:
            yield BagMessage(i[0], i[1], r.data, r.log_time, r.publish_time, r.sequence, i[2])


def read_bag(path, topics=None):
    """Messages of a bag (directory or .mcap), file by file in the order they were written:
    every intact chunk, also of a file that was not closed or is damaged."""
    for fp in bag_files(path):
        yield from _messages(scan_file(fp), topics)


def bag_summary(path) -> dict:
    """{topic: (type, message count)} of a bag directory, from metadata.yaml."""
    info = read_metadata(path)
    return {t['topic_metadata']['name']: (t['topic_metadata']['type'], t.get('message_count', 0))
            for t in info.get('topics_with_message_count', [])}


@dataclass
class BagReport:
    """What a bag's files hold (``inspect_bag``)."""
    path: Path
    scans: list                         # salvage.FileScan per file
    topics: dict                        # {topic: (type, messages readable in the files)}
    metadata: dict | None               # {topic: (type, count)} of metadata.yaml, None if bad
    notes: list                         # problems found, one line each

    @property
    def closed(self) -> bool:
        """Every file closed by its writer and intact, metadata.yaml agrees with the files."""
        return (all(s.closed for s in self.scans) and self.metadata is not None
                and {t: n for t, (_, n) in self.metadata.items() if n}
                == {t: n for t, (_, n) in self.topics.items() if n})

    @property
    def messages(self) -> int:
        return sum(n for _, n in self.topics.values())

    def messages_of(self, topics=None):
        """The messages of the files read, file by file in the order they were written (a
        file inspected from its summary is read now)."""
        for scan in self.scans:
            yield from _messages(scan.loaded(), topics)

    def problems(self) -> list:
        """What is wrong with the bag, one line each (empty for a closed, intact bag)."""
        out = list(self.notes)
        for s in self.scans:
            if not s.closed:
                out.append(f'{s.path.name}: {s.describe()}')
        if self.orphans:
            out.append(f'{self.orphans} messages whose channel record is lost are not counted')
        if self.metadata is not None:
            meta = {t: n for t, (_, n) in self.metadata.items()}
            files = {t: n for t, (_, n) in self.topics.items()}
            diff = [f'{t} {meta.get(t, 0)} (files: {files.get(t, 0)})'
                    for t in sorted(set(meta) | set(files)) if meta.get(t, 0) != files.get(t, 0)]
            if diff:
                out.append('metadata.yaml lists ' + ', '.join(diff))
        return out

    @property
    def orphans(self) -> int:
        """Messages whose channel record is lost (they cannot be attributed to a topic)."""
        return sum(n for s in self.scans for c, n in s.counts.items() if c not in s.channels)


def inspect_bag(path, verify: bool = True) -> BagReport:
    """What every file of a bag holds: from its summary when it was closed and is intact,
    else by scanning it (module doc; ``verify``: a closed file's chunk CRCs are checked too,
    ``salvage.scan_indexed``); BagError if it has none that can be read at all."""
    p = Path(path)
    notes = []
    files = bag_files(p, notes)
    scans, topics = [], {}
    for fp in files:
        try:
            s = scan_indexed(fp, verify) or scan_file(fp)
        except BagError as exc:
            notes.append(str(exc))
            continue
        scans.append(s)
        # topics in the order of their first message's channel, as the files hold them
        for cid, n in s.counts.items():
            ch = s.channels.get(cid)
            if ch is not None:
                sch = s.schemas.get(ch.schema_id)
                typ, m = topics.get(ch.topic, (sch.name if sch else '', 0))
                topics[ch.topic] = (typ, m + n)
        for ch in s.channels.values():
            if ch.topic not in topics:
                sch = s.schemas.get(ch.schema_id)
                topics[ch.topic] = (sch.name if sch else '', 0)
    if not scans:
        raise BagError(f'{p}: no readable .mcap file (' + '; '.join(notes) + ')')
    metadata = None
    if p.is_dir():
        try:
            metadata = bag_summary(p)
        except BagError as exc:
            if not any(str(exc) in n for n in notes):
                notes.append(str(exc))
    return BagReport(p, scans, topics, metadata, notes)

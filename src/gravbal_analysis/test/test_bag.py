"""Bags written by gravbal_analysis.bag, read back by independent readers.

CDR bytes come from rosbags' own serializer (not from the code under test); the bags are read
with the ``mcap`` reader (chunk CRCs validated) and with rosbags' AnyReader, which parses the
stored ros2msg schemas, checks them against the recorded RIHS01 type hashes and deserializes
every message. A killed recorder is simulated by cutting a file in the middle of a chunk; the
number of messages that must survive is counted by walking the MCAP records by hand.
"""
import struct
from pathlib import Path

import numpy as np
import pytest
import yaml
import zstandard
from mcap.reader import NonSeekingReader, make_reader
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from gravbal_analysis.bag.reader import read_bag
from gravbal_analysis.bag.reindex import reindex
from gravbal_analysis.bag.schema import message_definition, type_hash
from gravbal_analysis.bag.writer import BagWriter, bag_name

STORE = get_typestore(Stores.ROS2_JAZZY)
QOS = [{'history': 'unknown', 'depth': 0, 'reliability': 'reliable', 'durability': 'volatile',
        'deadline': {'sec': 9223372036, 'nsec': 854775807},
        'lifespan': {'sec': 9223372036, 'nsec': 854775807}, 'liveliness': 'automatic',
        'liveliness_lease_duration': {'sec': 9223372036, 'nsec': 854775807},
        'avoid_ros_namespace_conventions': False}]


def joint_state_cdr(k):
    JS = STORE.types['sensor_msgs/msg/JointState']
    H = STORE.types['std_msgs/msg/Header']
    T = STORE.types['builtin_interfaces/msg/Time']
    msg = JS(header=H(stamp=T(sec=k // 1000, nanosec=(k % 1000) * 10 ** 6), frame_id=''),
             name=['joint_1', 'joint_2', 'joint_3'], position=np.array([0.1 * k, 0.2, 0.3]),
             velocity=np.array([1.0, 2.0, 3.0]), effort=np.array([k * 1.0, -1.0, 0.5]))
    return STORE.serialize_cdr(msg, 'sensor_msgs/msg/JointState')


def write_bag(path, n=3000, **kw):
    w = BagWriter(path, **kw)
    w.add_topic('/puma560/joint_states', 'sensor_msgs/msg/JointState', QOS)
    t0 = 1_800_000_000 * 10 ** 9
    for k in range(n):
        w.write('/puma560/joint_states', joint_state_cdr(k), t0 + k * 10 ** 6, t0 + k * 10 ** 6 - 5,
                sequence=k + 1)
    return w


def test_message_definitions_carry_their_dependencies():
    js = message_definition('sensor_msgs/msg/JointState')
    assert js.splitlines()[0].startswith('#') or 'std_msgs/Header header' in js
    assert f'{"=" * 80}\nMSG: std_msgs/msg/Header\n' in js
    assert f'{"=" * 80}\nMSG: builtin_interfaces/msg/Time\n' in js
    bt = message_definition('gravbal_msgs/msg/BalanceTorque')
    for dep in ('std_msgs/msg/Header', 'builtin_interfaces/msg/Time', 'geometry_msgs/msg/Vector3'):
        assert bt.count(f'MSG: {dep}\n') == 1
    ev = message_definition('gravbal_msgs/srv/EvaluatePosture_Event')
    assert ev.startswith('service_msgs/msg/ServiceEventInfo info\n')
    for dep in ('service_msgs/msg/ServiceEventInfo', 'gravbal_msgs/srv/EvaluatePosture_Request',
                'gravbal_msgs/srv/EvaluatePosture_Response'):
        assert f'MSG: {dep}\n' in ev
    assert type_hash('sensor_msgs/msg/JointState').startswith('RIHS01_')


def test_bag_reads_back_with_mcap_and_rosbags(tmp_path):
    path = tmp_path / bag_name()
    w = write_bag(path, chunk_size=20_000)
    w.close()
    files = sorted(path.glob('*.mcap'))
    assert [f.name for f in files] == [f'{path.name}_0.mcap']
    with open(files[0], 'rb') as f:
        reader = make_reader(f, validate_crcs=True)
        summary = reader.get_summary()
        assert reader.get_header().profile == 'ros2'
        assert summary.statistics.message_count == 3000 and summary.statistics.chunk_count > 5
        assert all(c.compression == 'zstd' for c in summary.chunk_indexes)
        (schema,) = summary.schemas.values()
        (channel,) = summary.channels.values()
        assert (schema.name, schema.encoding) == ('sensor_msgs/msg/JointState', 'ros2msg')
        assert channel.message_encoding == 'cdr'
        assert yaml.safe_load(channel.metadata['offered_qos_profiles']) == QOS
        seq = [m.sequence for _, _, m in reader.iter_messages()]
    assert seq == list(range(1, 3001))
    with open(files[0], 'rb') as f:     # the whole data section, every chunk CRC checked
        assert sum(1 for _ in NonSeekingReader(f, validate_crcs=True).iter_messages()) == 3000
    meta = yaml.safe_load((path / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['version'] == 9 and meta['storage_identifier'] == 'mcap'
    assert meta['message_count'] == 3000
    assert meta['duration']['nanoseconds'] == 2999 * 10 ** 6
    with AnyReader([path]) as r:
        (conn,) = r.connections
        assert conn.msgcount == 3000
        got = [r.deserialize(raw, conn.msgtype) for conn, _, raw in r.messages()]
    assert [m.effort[0] for m in got] == [float(k) for k in range(3000)]
    assert got[7].name == ['joint_1', 'joint_2', 'joint_3']


def test_split_by_size_and_by_duration(tmp_path):
    w = write_bag(tmp_path / 'by_size', chunk_size=10_000, max_bag_size=60_000)
    w.close()
    by_size = sorted((tmp_path / 'by_size').glob('*.mcap'))
    assert len(by_size) > 2
    assert all(f.stat().st_size < 60_000 + 12_000 for f in by_size)
    w = write_bag(tmp_path / 'by_time', max_bag_duration=1.0)     # 3 s of messages
    w.close()
    assert len(list((tmp_path / 'by_time').glob('*.mcap'))) == 3
    for bag in ('by_size', 'by_time'):
        with AnyReader([tmp_path / bag]) as r:
            effort = [r.deserialize(raw, c.msgtype).effort[0] for c, _, raw in r.messages()]
        assert effort == [float(k) for k in range(3000)]
        assert [m.sequence for m in read_bag(tmp_path / bag)] == list(range(1, 3001))


def complete_chunk_messages(data: bytes) -> int:
    """Messages (opcode 0x05) inside the chunks (0x06) that are wholly in ``data``, by hand."""
    assert data[:8] == b'\x89MCAP0\r\n'
    pos, n = 8, 0
    while pos + 9 <= len(data):
        op, length = data[pos], struct.unpack_from('<Q', data, pos + 1)[0]
        body = data[pos + 9: pos + 9 + length]
        if len(body) < length:
            break
        if op == 0x06:
            # start u64, end u64, uncompressed size u64, crc u32, compression string, records
            off = 28
            clen = struct.unpack_from('<I', body, off)[0]
            comp = body[off + 4: off + 4 + clen].decode()
            off += 4 + clen
            rlen = struct.unpack_from('<Q', body, off)[0]
            recs = body[off + 8: off + 8 + rlen]
            usize = struct.unpack_from('<Q', body, 16)[0]
            recs = zstandard.ZstdDecompressor().decompress(recs, max_output_size=usize) \
                if comp == 'zstd' else recs
            p = 0
            while p < len(recs):
                n += recs[p] == 0x05
                p += 9 + struct.unpack_from('<Q', recs, p + 1)[0]
        pos += 9 + length
    return n


def test_a_cut_file_is_repaired_up_to_its_last_complete_chunk(tmp_path):
    path = tmp_path / 'killed'
    w = write_bag(path, chunk_size=20_000)
    w.flush()
    # the recorder dies here: the file on disk stops somewhere in the middle of the next chunk
    fp = w.files[-1].path
    w._stream.flush()
    data = fp.read_bytes()
    cut = len(data) - 700
    fp.write_bytes(data[:cut])
    expected = complete_chunk_messages(data[:cut])
    assert 0 < expected < 3000
    assert sum(1 for _ in read_bag(path)) == expected     # readable as it is, up to the cut
    report = reindex(path)
    assert report == {fp.name: (expected, 'repaired')}
    with open(fp, 'rb') as f:
        reader = make_reader(f, validate_crcs=True)
        assert reader.get_summary().statistics.message_count == expected
        assert [m.sequence for _, _, m in reader.iter_messages()] == list(range(1, expected + 1))
    with AnyReader([path]) as r:
        assert sum(1 for c, _, raw in r.messages() if r.deserialize(raw, c.msgtype)) == expected
    # a second re-index keeps the complete file as it is
    assert reindex(path) == {fp.name: (expected, 'complete')}


def test_service_event_schema_parses_in_rosbags(tmp_path):
    from rosbags.typesys import get_types_from_msg
    types = get_types_from_msg(message_definition('gravbal_msgs/srv/DesignBalancer_Event'),
                               'gravbal_msgs/srv/DesignBalancer_Event')
    fields = dict(types['gravbal_msgs/srv/msg/DesignBalancer_Event'][1])
    assert set(fields) == {'info', 'request', 'response'}
    assert Path(tmp_path).is_dir()

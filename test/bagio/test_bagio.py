"""Tests for fuzzy_irl_ros.bagio: rosbag2-compatible MCAP bags.

Each bag is checked against two independent readers besides ours:
rosbags (AnyReader, strict: profile, schema parsing and RIHS01 hash check) and
mcap + mcap_ros2 (decodes with the embedded ros2msg schema).
"""

from __future__ import annotations

import array
import os
import random
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
import yaml

from fuzzy_irl_ros.bagio import (
    BagDeserializeError,
    BagEmptyError,
    BagError,
    BagFormatError,
    BagNotFoundError,
    BagProfileError,
    BagReader,
    BagSchemaError,
    BagTypeNotFoundError,
    BagWriteError,
    BagWriter,
    schema_text,
    type_hash,
)
from fuzzy_irl_ros.bagio.schema import SEPARATOR, find_interface_file

REPO = Path(__file__).resolve().parents[2]

TOPICS = {
    "/robot_pose": "geometry_msgs/msg/PoseStamped",
    "/features": "std_msgs/msg/Float64MultiArray",
    "/status": "std_msgs/msg/String",
    "/markers": "visualization_msgs/msg/MarkerArray",
}


# --------------------------------------------------------------------- helpers
def _pose(i):
    from geometry_msgs.msg import PoseStamped

    m = PoseStamped()
    m.header.stamp.sec = 1000 + i
    m.header.stamp.nanosec = (i * 7919) % 1_000_000_000
    m.header.frame_id = "map"
    m.pose.position.x = i * 0.5
    m.pose.position.y = -i / 3.0
    m.pose.position.z = 1e-3 * i
    m.pose.orientation.z = 0.25
    m.pose.orientation.w = 0.968
    return m


def _features(i):
    from std_msgs.msg import Float64MultiArray, MultiArrayDimension

    m = Float64MultiArray()
    m.layout.dim = [MultiArrayDimension(label="feat", size=3 + i % 4, stride=3 + i % 4)]
    m.layout.data_offset = i % 2
    m.data = [float(i) + k / 7.0 for k in range(3 + i % 4)]
    return m


def _status(i):
    from std_msgs.msg import String

    return String(data=f"step {i} ok \u00e9")


def _markers(i):
    from geometry_msgs.msg import Point
    from std_msgs.msg import ColorRGBA
    from visualization_msgs.msg import Marker, MarkerArray

    out = MarkerArray()
    for k in range(2):
        mk = Marker()
        mk.header.frame_id = "map"
        mk.header.stamp.sec = i
        mk.ns = "traj"
        mk.id = 10 * i + k
        mk.type = Marker.LINE_STRIP
        mk.action = Marker.ADD
        mk.pose.position.x = float(i)
        mk.pose.orientation.w = 1.0
        mk.scale.x = 0.05
        mk.color = ColorRGBA(r=1.0, g=0.5, b=0.25, a=1.0)
        mk.lifetime.sec = 2
        mk.points = [Point(x=float(j), y=float(i), z=0.0) for j in range(3)]
        mk.colors = [ColorRGBA(r=0.0, g=1.0, b=0.0, a=0.5)]
        mk.text = f"m{k}"
        mk.texture.format = "png"
        mk.mesh_file.filename = "x.stl"
        out.markers.append(mk)
    return out


MAKERS = {
    "/robot_pose": _pose,
    "/features": _features,
    "/status": _status,
    "/markers": _markers,
}


def plain(obj, ref):
    """Comparable plain value of ``obj`` (rclpy, rosbags or mcap_ros2 message),
    walked with the field names of the rclpy message ``ref``."""
    if hasattr(ref, "get_fields_and_field_types"):
        return {name: plain(getattr(obj, name), getattr(ref, name))
                for name in ref.get_fields_and_field_types()}
    if isinstance(ref, (list, tuple)) and ref and hasattr(ref[0], "get_fields_and_field_types"):
        assert len(obj) == len(ref)
        return [plain(o, r) for o, r in zip(obj, ref)]
    if isinstance(ref, (list, tuple, array.array, bytes)) or type(ref).__name__ == "ndarray":
        return [x.item() if hasattr(x, "item") else x for x in obj]
    return obj.item() if hasattr(obj, "item") else obj


def write_sample_bag(path: Path, n: int = 60, **kw) -> dict:
    """Write the four topics, n messages each, interleaved. Returns {log_time: (topic, msg)}."""
    expected = {}
    with BagWriter(path, **kw) as bag:
        bag.add_topic("/robot_pose", TOPICS["/robot_pose"], {"reliability": "best_effort", "depth": 5})
        bag.add_topic("/features", TOPICS["/features"])
        bag.add_topic("/status", TOPICS["/status"], {"durability": "transient_local", "depth": 1})
        bag.add_topic("/markers", TOPICS["/markers"])
        t = 1_700_000_000_000_000_000
        for i in range(n):
            for topic, make in MAKERS.items():
                t += 1000
                msg = make(i)
                bag.write_message(topic, msg, t, publish_time_ns=t - 17)
                expected[t] = (topic, msg)
    return expected


@pytest.fixture(scope="module")
def sample(tmp_path_factory):
    path = tmp_path_factory.mktemp("bags") / "sample"
    expected = write_sample_bag(path)
    return path, expected


# ---------------------------------------------------------------------- schema
def test_schema_text_posestamped_layout():
    text = schema_text("geometry_msgs/msg/PoseStamped")
    root = find_interface_file("geometry_msgs/msg/PoseStamped").read_text()
    assert text.startswith(root)
    msg_lines = [ln for ln in text.splitlines() if ln.startswith("MSG: ")]
    assert msg_lines == [
        "MSG: geometry_msgs/Pose",
        "MSG: geometry_msgs/Point",
        "MSG: geometry_msgs/Quaternion",
        "MSG: std_msgs/Header",
        "MSG: builtin_interfaces/Time",
    ]
    # each block: newline, 80 '=', newline, MSG line, newline, verbatim .msg text
    pose = find_interface_file("geometry_msgs/msg/Pose").read_text()
    assert f"\n{'=' * 80}\nMSG: geometry_msgs/Pose\n{pose}" in text
    assert text.count(SEPARATOR) == 5
    assert "MSG: geometry_msgs/msg/" not in text


def test_schema_text_deep_tree_each_dep_once():
    text = schema_text("visualization_msgs/MarkerArray")
    names = [ln[5:] for ln in text.splitlines() if ln.startswith("MSG: ")]
    assert len(names) == len(set(names))
    for dep in ("visualization_msgs/Marker", "visualization_msgs/UVCoordinate",
                "visualization_msgs/MeshFile", "sensor_msgs/CompressedImage",
                "std_msgs/Header", "builtin_interfaces/Time", "builtin_interfaces/Duration",
                "geometry_msgs/Pose", "std_msgs/ColorRGBA"):
        assert dep in names
    # depth first: Header (needed by CompressedImage) comes right after it, Time after Header
    assert names.index("std_msgs/Header") == names.index("sensor_msgs/CompressedImage") + 1
    assert names.index("builtin_interfaces/Time") == names.index("std_msgs/Header") + 1


def test_type_hash_and_unknown_type():
    assert type_hash("std_msgs/msg/String").startswith("RIHS01_")
    with pytest.raises(BagTypeNotFoundError) as ei:
        schema_text("nonexistent_msgs/msg/Foo")
    assert "nonexistent_msgs/msg/Foo" in str(ei.value)
    with pytest.raises(BagTypeNotFoundError):
        type_hash("geometry_msgs/msg/NoSuchType")


def test_import_does_not_import_rclpy():
    code = "import sys, fuzzy_irl_ros.bagio; assert 'rclpy' not in sys.modules, 'rclpy imported'"
    env = dict(os.environ, PYTHONPATH=str(REPO))
    subprocess.run([sys.executable, "-c", code], check=True, env=env, cwd=str(REPO), timeout=120)


# -------------------------------------------------------------- reading back
def test_roundtrip_three_readers_agree(sample):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    from rosbags.highlevel import AnyReader

    path, expected = sample
    times = sorted(expected)

    # (a) ours
    ours = list(BagReader(path).read_messages())
    assert [m.log_time_ns for m in ours] == times
    for m in ours:
        topic, src = expected[m.log_time_ns]
        assert m.topic == topic and m.type_name == TOPICS[topic]
        assert m.publish_time_ns == m.log_time_ns - 17
        assert plain(m.msg, src) == plain(src, src)

    # (b) rosbags: no default typestore -- AnyReader builds its typestore from the
    # ros2msg schemas embedded in the bag and checks them against topic_type_hash.
    for target in (path, path / f"{path.name}_0.mcap"):
        with AnyReader([target]) as ar:
            got = []
            for conn, ts, raw in ar.messages():
                got.append((ts, conn.topic, conn.msgtype, ar.deserialize(raw, conn.msgtype)))
            assert "visualization_msgs/msg/UVCoordinate" in ar.typestore.fielddefs
        assert [g[0] for g in got] == times
        for ts, topic, msgtype, msg in got:
            etopic, src = expected[ts]
            assert (topic, msgtype) == (etopic, TOPICS[etopic])
            assert plain(msg, src) == plain(src, src)

    # (c) mcap + mcap_ros2 decoder (uses the embedded schema text)
    with open(path / f"{path.name}_0.mcap", "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == "ros2"
        got = [(m.message.log_time, m.channel.topic, m.schema.name, m.decoded_message)
               for m in reader.iter_decoded_messages(log_time_order=True)]
    assert [g[0] for g in got] == times
    for ts, topic, name, msg in got:
        etopic, src = expected[ts]
        assert (topic, name) == (etopic, TOPICS[etopic])
        assert plain(msg, src) == plain(src, src)


def test_raw_messages_and_topics(sample):
    path, expected = sample
    r = BagReader(path)
    assert not r.recovered
    assert r.topics() == {t: (ty, 60) for t, ty in TOPICS.items()}
    assert r.message_count == len(expected)
    only = list(r.messages(["/status"]))
    assert len(only) == 60 and {m.topic for m in only} == {"/status"}
    assert all(isinstance(m.data, bytes) for m in only)
    single = list(r.messages("/robot_pose"))
    assert len(single) == 60
    assert r.start_time_ns == min(expected) and r.end_time_ns == max(expected)


def test_channel_metadata(sample):
    from mcap.reader import make_reader

    path, _ = sample
    with open(path / f"{path.name}_0.mcap", "rb") as f:
        summary = make_reader(f).get_summary()
    by_topic = {c.topic: c for c in summary.channels.values()}
    assert set(by_topic) == set(TOPICS)
    for topic, ch in by_topic.items():
        assert ch.message_encoding == "cdr"
        schema = summary.schemas[ch.schema_id]
        assert schema.encoding == "ros2msg" and schema.name == TOPICS[topic]
        assert ch.metadata["topic_type_hash"] == type_hash(TOPICS[topic])
        qos = yaml.safe_load(ch.metadata["offered_qos_profiles"])
        assert isinstance(qos, list) and len(qos) == 1
        assert set(qos[0]) == {"history", "depth", "reliability", "durability", "deadline",
                               "lifespan", "liveliness", "liveliness_lease_duration",
                               "avoid_ros_namespace_conventions"}
        assert qos[0]["deadline"] == {"sec": 9223372036, "nsec": 854775807}
    q = yaml.safe_load(by_topic["/robot_pose"].metadata["offered_qos_profiles"])[0]
    assert (q["history"], q["depth"], q["reliability"], q["durability"], q["liveliness"]) == (
        "keep_last", 5, "best_effort", "volatile", "automatic")
    assert len(summary.chunk_indexes) >= 1
    assert all(ci.message_index_offsets for ci in summary.chunk_indexes)


def test_metadata_yaml(sample):
    path, expected = sample
    text = (path / "metadata.yaml").read_text()
    assert "&id" not in text and "*id" not in text
    info = yaml.safe_load(text)["rosbag2_bagfile_information"]
    assert info["version"] == 9
    assert info["storage_identifier"] == "mcap"
    assert info["message_count"] == len(expected)
    assert info["relative_file_paths"] == [f"{path.name}_0.mcap"]
    assert info["starting_time"]["nanoseconds_since_epoch"] == min(expected)
    assert info["duration"]["nanoseconds"] == max(expected) - min(expected)
    assert info["files"][0]["path"] == f"{path.name}_0.mcap"
    assert info["files"][0]["message_count"] == len(expected)
    assert info["ros_distro"] == "jazzy"
    assert {"compression_format", "compression_mode", "custom_data"} <= set(info)
    counts = {}
    for t in info["topics_with_message_count"]:
        md = t["topic_metadata"]
        counts[md["name"]] = t["message_count"]
        assert md["type"] == TOPICS[md["name"]]
        assert md["serialization_format"] == "cdr"
        assert md["type_description_hash"] == type_hash(md["type"])
        assert isinstance(md["offered_qos_profiles"], list)
        assert md["offered_qos_profiles"][0]["history"] == "keep_last"
    assert counts == {t: 60 for t in TOPICS}
    # metadata.yaml and the in-file rosbag2 record agree; the bare .mcap carries it
    bare = BagReader(path / f"{path.name}_0.mcap")
    assert bare.metadata == info
    assert BagReader(path).metadata == info


def test_bare_mcap_and_dir_without_metadata(sample, tmp_path):
    path, expected = sample
    bare = tmp_path / "copy.mcap"
    shutil.copy(path / f"{path.name}_0.mcap", bare)
    r = BagReader(bare)
    assert r.topics() == BagReader(path).topics()
    assert len(list(r.read_messages())) == len(expected)
    d = tmp_path / "nometa"
    d.mkdir()
    shutil.copy(path / f"{path.name}_0.mcap", d / "nometa_0.mcap")
    assert BagReader(d).message_count == len(expected)


def test_uncompressed_and_lz4(tmp_path):
    for comp in ("none", "lz4", None):
        p = tmp_path / f"bag_{comp}"
        expected = write_sample_bag(p, n=5, compression=comp)
        msgs = list(BagReader(p).read_messages())
        assert [m.log_time_ns for m in msgs] == sorted(expected)
        from rosbags.highlevel import AnyReader

        with AnyReader([p]) as ar:
            assert sum(1 for _ in ar.messages()) == len(expected)


def test_out_of_order_log_times(tmp_path):
    from std_msgs.msg import String

    p = tmp_path / "ooo"
    times = list(range(1000, 1400, 2)) + list(range(1001, 1401, 2))  # two interleaved runs
    with BagWriter(p, chunk_size=512) as bag:
        for t in times:
            bag.write_message("/s", String(data=str(t)), t)
    got = [(m.log_time_ns, m.msg.data) for m in BagReader(p).read_messages()]
    assert got == [(t, str(t)) for t in sorted(times)]


def test_write_raw_bytes_and_qos_object(tmp_path):
    from rclpy.qos import QoSProfile, ReliabilityPolicy, DurabilityPolicy
    from rclpy.serialization import serialize_message
    from std_msgs.msg import String

    p = tmp_path / "raw"
    qos = QoSProfile(depth=7, reliability=ReliabilityPolicy.BEST_EFFORT,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
    with BagWriter(p) as bag:
        bag.add_topic("/chatter", "std_msgs/String", qos)
        bag.add_topic("/chatter", "std_msgs/msg/String")  # same type again: no-op
        for i in range(10):
            bag.write("/chatter", serialize_message(String(data=f"hi {i}")), 10 + i)
        with pytest.raises(BagWriteError):
            bag.add_topic("/chatter", "geometry_msgs/msg/PoseStamped")
        with pytest.raises(BagWriteError) as ei:
            bag.write("/nope", b"\x00\x01\x00\x00", 1)
        assert "raw_0.mcap" in str(ei.value) and "/nope" in str(ei.value)
        with pytest.raises(BagTypeNotFoundError) as ei:
            bag.add_topic("/x", "nonexistent_msgs/msg/Foo")
        assert "nonexistent_msgs/msg/Foo" in str(ei.value) and "raw_0.mcap" in str(ei.value)
    bag.close()  # idempotent
    with pytest.raises(BagWriteError):
        bag.write("/chatter", b"", 1)
    r = BagReader(p)
    q = yaml.safe_load(r.topic_metadata("/chatter")["offered_qos_profiles"])[0]
    assert (q["depth"], q["reliability"], q["durability"]) == (7, "best_effort", "transient_local")
    assert [m.msg.data for m in r.read_messages()] == [f"hi {i}" for i in range(10)]


def test_writer_refuses_nonempty_dir(tmp_path):
    d = tmp_path / "busy"
    d.mkdir()
    (d / "x").write_text("x")
    with pytest.raises(BagWriteError) as ei:
        BagWriter(d)
    assert "busy" in str(ei.value)


# ----------------------------------------------------------------- recovery
def _chunk_layout(mcap):
    """[(chunk end offset, messages in chunk)] from the complete file, via the mcap library."""
    from mcap.data_stream import ReadDataStream
    from mcap.reader import make_reader
    from mcap.records import Chunk, Message
    from mcap.stream_reader import breakup_chunk

    out = []
    with open(mcap, "rb") as f:
        for ci in make_reader(f).get_summary().chunk_indexes:
            f.seek(ci.chunk_start_offset + 9)
            chunk = Chunk.read(ReadDataStream(f))
            n = sum(isinstance(x, Message) for x in breakup_chunk(chunk, validate_crc=True))
            out.append((ci.chunk_start_offset + ci.chunk_length, n))
    return out


def _multi_chunk_file(tmp_path, n=400):
    p = tmp_path / "multi"
    expected = write_sample_bag(p, n=n, chunk_size=4096)
    mcap = p / "multi_0.mcap"
    layout = _chunk_layout(mcap)
    assert len(layout) > 10
    return mcap, expected, max(c for _, c in layout)


def _check_recovered(reader, expected, min_count):
    msgs = list(reader.read_messages())
    assert len(msgs) >= min_count
    times = sorted(expected)
    # a prefix of what was written, each message intact
    assert [m.log_time_ns for m in msgs] == times[:len(msgs)]
    for m in msgs:
        topic, src = expected[m.log_time_ns]
        assert m.topic == topic
        assert plain(m.msg, src) == plain(src, src)
    assert reader.topics()  # types known
    assert sum(c for _, c in reader.topics().values()) == len(msgs)
    return msgs


def test_truncated_file_recovery(tmp_path):
    mcap, expected, per_chunk = _multi_chunk_file(tmp_path)
    total = len(expected)
    data = mcap.read_bytes()
    from rosbags.highlevel import AnyReader, AnyReaderError

    with pytest.raises(AnyReaderError, match="File end magic is invalid"):  # rosbags cannot read a cut file; we can
        cut_probe = tmp_path / "probe.mcap"
        cut_probe.write_bytes(data[: len(data) // 2])
        with AnyReader([cut_probe]) as ar:
            list(ar.messages())
    layout = _chunk_layout(mcap)
    for frac in (0.5, 0.73, 0.97):
        size = int(len(data) * frac)
        cut = tmp_path / f"cut_{frac}.mcap"
        cut.write_bytes(data[:size])
        complete = sum(n for end, n in layout if end <= size)  # messages in whole chunks
        r = BagReader(cut)
        assert r.recovered is True
        msgs = _check_recovered(r, expected, complete)
        # exactly the complete chunks: at most the one cut chunk is lost
        assert len(msgs) == complete
        if frac < 0.9:  # cut inside the data section
            assert total - per_chunk * len([1 for end, _ in layout if end > size]) <= len(msgs) < total
    # cut just before the footer: everything is still there
    cut = tmp_path / "cut_tail.mcap"
    cut.write_bytes(data[:-10])
    r = BagReader(cut)
    assert r.recovered
    assert len(_check_recovered(r, expected, total)) == total


def test_complete_file_crcs(sample):
    """Chunk CRCs and the footer's summary CRC are right (checked independently)."""
    import struct
    import zlib

    from mcap.stream_reader import StreamReader

    path, expected = sample
    mcap = path / f"{path.name}_0.mcap"
    with open(mcap, "rb") as f:
        n = sum(type(r).__name__ == "Message" for r in StreamReader(f, validate_crcs=True).records)
    assert n == len(expected)
    data = mcap.read_bytes()
    footer = data[-8 - 29:-8]
    assert footer[0] == 0x02
    summary_start, summary_offset_start, crc = struct.unpack_from("<QQI", footer, 9)
    assert 0 < summary_start <= summary_offset_start < len(data)
    assert zlib.crc32(data[summary_start:len(data) - 8 - 4]) == crc


def test_read_while_writing(tmp_path):
    """An open writer's flushed chunks are readable (recovered) before close."""
    from std_msgs.msg import String

    p = tmp_path / "live"
    bag = BagWriter(p, flush_interval_s=0.0)  # every write closes its chunk
    for i in range(5):
        bag.write_message("/s", String(data=str(i)), 100 + i)
    r = BagReader(p / "live_0.mcap")
    assert r.recovered
    assert [m.msg.data for m in r.read_messages()] == [str(i) for i in range(5)]
    bag.write_message("/s", String(data="5"), 105)
    bag.close()
    r = BagReader(p)
    assert not r.recovered and r.message_count == 6


def test_truncation_never_raises_foreign_exceptions(tmp_path):
    mcap, expected, per_chunk = _multi_chunk_file(tmp_path, n=80)
    data = mcap.read_bytes()
    rng = random.Random(1234)
    cuts = sorted({rng.randrange(0, len(data)) for _ in range(60)} | {1, 8, 9, 20, 60})
    for c in cuts:
        p = tmp_path / "t.mcap"
        p.write_bytes(data[:c])
        try:
            r = BagReader(p)
            n = sum(1 for _ in r.read_messages())
            assert r.recovered
            assert n >= 0
        except BagError as exc:
            assert "t.mcap" in str(exc)
            assert "\n" not in str(exc)


def test_killed_writer_is_recovered(tmp_path):
    """A real writer process SIGKILLed mid-run: no metadata.yaml, no footer."""
    bag = tmp_path / "killed"
    script = textwrap.dedent(f"""
        import os, signal
        from fuzzy_irl_ros.bagio import BagWriter
        from std_msgs.msg import String
        w = BagWriter({str(bag)!r}, chunk_size=2048)
        for i in range(3000):
            w.write_message("/s", String(data="msg %d" % i), 1000 + i)
        os.kill(os.getpid(), signal.SIGKILL)
    """)
    env = dict(os.environ, PYTHONPATH=str(REPO))
    proc = subprocess.run([sys.executable, "-c", script], env=env, cwd=str(REPO), timeout=120)
    assert proc.returncode != 0
    assert not (bag / "metadata.yaml").exists()
    r = BagReader(bag)
    assert r.recovered
    msgs = list(r.read_messages())
    assert 3000 - 200 <= len(msgs) <= 3000
    assert [m.msg.data for m in msgs] == [f"msg {i}" for i in range(len(msgs))]
    assert r.topics() == {"/s": ("std_msgs/msg/String", len(msgs))}


# ------------------------------------------------------------------- errors
def _assert_bag_error(exc_info, cls, name):
    assert isinstance(exc_info.value, cls)
    assert isinstance(exc_info.value, BagError)
    assert name in str(exc_info.value)
    assert "\n" not in str(exc_info.value)


def test_error_missing_path(tmp_path):
    with pytest.raises(BagError) as ei:
        BagReader(tmp_path / "no_such_bag")
    _assert_bag_error(ei, BagNotFoundError, "no_such_bag")


def test_error_empty_file_and_empty_dir(tmp_path):
    f = tmp_path / "empty.mcap"
    f.write_bytes(b"")
    with pytest.raises(BagError) as ei:
        BagReader(f)
    _assert_bag_error(ei, BagEmptyError, "empty.mcap")
    d = tmp_path / "emptydir"
    d.mkdir()
    with pytest.raises(BagError) as ei:
        BagReader(d)
    _assert_bag_error(ei, BagEmptyError, "emptydir")


def test_error_not_mcap(tmp_path):
    f = tmp_path / "notes.mcap"
    f.write_text("this is not an mcap file at all\n" * 10)
    with pytest.raises(BagError) as ei:
        BagReader(f)
    _assert_bag_error(ei, BagFormatError, "notes.mcap")
    g = tmp_path / "garbage.mcap"
    g.write_bytes(b"\x89MCAP0\r\n" + bytes(range(256)) * 4)
    with pytest.raises(BagError) as ei:
        BagReader(g)
    _assert_bag_error(ei, BagFormatError, "garbage.mcap")


def test_error_corrupt_chunk(sample, tmp_path):
    path, _ = sample
    data = bytearray((path / f"{path.name}_0.mcap").read_bytes())
    from mcap.reader import make_reader

    with open(path / f"{path.name}_0.mcap", "rb") as f:
        ci = make_reader(f).get_summary().chunk_indexes[0]
    pos = ci.chunk_start_offset + ci.chunk_length - 20  # inside compressed data
    data[pos] ^= 0xFF
    data[pos + 1] ^= 0x55
    bad = tmp_path / "flipped.mcap"
    bad.write_bytes(bytes(data))
    with pytest.raises(BagError) as ei:
        r = BagReader(bad)
        list(r.messages())
    _assert_bag_error(ei, BagFormatError, "flipped.mcap")


def test_random_corruption_only_bag_errors(sample, tmp_path):
    path, _ = sample
    src = (path / f"{path.name}_0.mcap").read_bytes()
    rng = random.Random(99)
    for k in range(40):
        data = bytearray(src)
        for _ in range(rng.randint(1, 8)):
            data[rng.randrange(8, len(data))] = rng.randrange(256)
        p = tmp_path / "fuzz.mcap"
        p.write_bytes(bytes(data))
        try:
            r = BagReader(p)
            r.topics()
            for _ in r.read_messages():
                pass
        except BagError as exc:
            assert "fuzz.mcap" in str(exc) and "\n" not in str(exc)


def test_error_wrong_profile(tmp_path):
    from mcap.writer import Writer

    f = tmp_path / "plain.mcap"
    with open(f, "wb") as fh:
        w = Writer(fh)
        w.start()  # default profile ''
        sid = w.register_schema("std_msgs/msg/String", "ros2msg", b"string data\n")
        cid = w.register_channel("/s", "cdr", sid, {})
        w.add_message(cid, 1, b"\x00\x01\x00\x00\x01\x00\x00\x00\x00\x00\x00\x00", 1)
        w.finish()
    with pytest.raises(BagError) as ei:
        BagReader(f)
    _assert_bag_error(ei, BagProfileError, "plain.mcap")


def test_error_require_schema_mismatch(sample):
    path, _ = sample
    r = BagReader(path)
    assert r.require({"/robot_pose": "geometry_msgs/msg/PoseStamped",
                      "/status": "std_msgs/String"}) is r
    from geometry_msgs.msg import PoseStamped

    r.require("/robot_pose", PoseStamped)
    with pytest.raises(BagError) as ei:
        r.require({"/robot_pose": "geometry_msgs/msg/Pose2D"})
    _assert_bag_error(ei, BagSchemaError, "sample")
    msg = str(ei.value)
    assert "/robot_pose" in msg and "geometry_msgs/msg/Pose2D" in msg and "geometry_msgs/msg/PoseStamped" in msg
    assert ei.value.topic == "/robot_pose"
    assert ei.value.found == "geometry_msgs/msg/PoseStamped"
    with pytest.raises(BagSchemaError) as ei:
        r.require({"/missing": "std_msgs/msg/String"})
    assert "/missing" in str(ei.value) and "sample" in str(ei.value)


def test_error_deserialize(tmp_path):
    p = tmp_path / "badcdr"
    with BagWriter(p) as bag:
        bag.add_topic("/robot_pose", "geometry_msgs/msg/PoseStamped")
        bag.write("/robot_pose", b"\x00\x01\x00\x00\xff\xff", 5)
    r = BagReader(p)
    assert len(list(r.messages())) == 1  # raw read is fine
    with pytest.raises(BagError) as ei:
        list(r.read_messages())
    _assert_bag_error(ei, BagDeserializeError, "badcdr")
    assert "/robot_pose" in str(ei.value)


def test_error_metadata_yaml_problems(sample, tmp_path):
    path, _ = sample
    d = tmp_path / "badmeta"
    shutil.copytree(path, d)
    (d / "metadata.yaml").write_text("rosbag2_bagfile_information: [unclosed\n")
    with pytest.raises(BagError) as ei:
        BagReader(d)
    _assert_bag_error(ei, BagFormatError, "metadata.yaml")
    d2 = tmp_path / "lostfile"
    shutil.copytree(path, d2)
    (d2 / f"{path.name}_0.mcap").unlink()
    with pytest.raises(BagError) as ei:
        BagReader(d2)
    _assert_bag_error(ei, BagNotFoundError, f"{path.name}_0.mcap")


def test_error_unknown_message_type_in_bag(tmp_path):
    """A bag whose type has no Python class here: read_messages names it; raw read works."""
    from mcap.writer import Writer

    f = tmp_path / "foreign.mcap"
    with open(f, "wb") as fh:
        w = Writer(fh)
        w.start(profile="ros2")
        sid = w.register_schema("foreign_msgs/msg/Thing", "ros2msg", b"int32 a\n")
        cid = w.register_channel("/thing", "cdr", sid, {"offered_qos_profiles": ""})
        w.add_message(cid, 1, b"\x00\x01\x00\x00\x05\x00\x00\x00", 1)
        w.finish()
    r = BagReader(f)
    assert r.topics() == {"/thing": ("foreign_msgs/msg/Thing", 1)}
    assert len(list(r.messages())) == 1
    with pytest.raises(BagError) as ei:
        list(r.read_messages())
    _assert_bag_error(ei, BagTypeNotFoundError, "foreign.mcap")
    assert "foreign_msgs/msg/Thing" in str(ei.value)


def test_reads_bags_from_other_writers(tmp_path):
    """Bags written by rosbags' rosbag2 writer and by mcap_ros2's writer read with ours."""
    from mcap_ros2.writer import Writer as Ros2Writer
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_JAZZY)
    String = ts.types["std_msgs/msg/String"]
    d = tmp_path / "by_rosbags"
    with Writer(d, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        c = w.add_connection("/s", "std_msgs/msg/String", typestore=ts)
        for i in range(10):
            w.write(c, 100 + i, ts.serialize_cdr(String(data=f"x{i}"), "std_msgs/msg/String"))
    r = BagReader(d).require({"/s": "std_msgs/msg/String"})
    assert [m.msg.data for m in r.read_messages()] == [f"x{i}" for i in range(10)]

    f = tmp_path / "by_mcap_ros2.mcap"
    with open(f, "wb") as fh:
        w = Ros2Writer(fh)
        schema = w.register_msgdef("std_msgs/msg/String", "string data\n")
        for i in range(5):
            w.write_message("/t", schema, {"data": f"y{i}"}, log_time=200 + i, publish_time=200 + i)
        w.finish()
    r = BagReader(f)
    assert r.topics() == {"/t": ("std_msgs/msg/String", 5)}
    assert [m.msg.data for m in r.read_messages()] == [f"y{i}" for i in range(5)]

"""Generated corruptions of every bag the project reads: our reader (``BagReader``), ``fuzzy-irl bag recover`` and
the expert player's checks (``bagio.playback.open_playback``). Truncation at any byte, flipped bytes, a wrong magic,
garbage records spliced in, byte ranges overwritten, and metadata.yaml files whose fields have the wrong types.

Oracle: the bag reads, or the failure is one ``BagError`` whose text is one line naming the file (the CLI: one
``error:`` line on stderr and exit 2; the player turns that error into its one logged line and exit 2, see
test/bagio/test_bag_roundtrip.py); never another exception, never a hang (each example has a deadline). A bag that
``bag recover`` writes is read by rosbags and the mcap library, message for message.

Hypothesis runs derandomised with a fixed ``max_examples`` per property, so the suite is deterministic;
``-s`` prints how many cases each property saw.
"""

from __future__ import annotations

import contextlib
import io
import shutil
import struct
import tempfile
from datetime import timedelta
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fuzzy_irl_ros.bagio import BagError, BagReader, BagWriter

MAGIC = b"\x89MCAP0\r\n"


def fuzz(max_examples: int):
    """Derandomised (the same cases on every run), no example database, a deadline per case (a hang fails)."""
    return settings(max_examples=max_examples, derandomize=True, database=None, deadline=timedelta(seconds=5),
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large], print_blob=True)


SEEN: dict[str, int] = {}


def _count(name: str) -> None:
    SEEN[name] = SEEN.get(name, 0) + 1


@pytest.fixture(scope="module", autouse=True)
def _report_counts():
    yield
    for name, n in sorted(SEEN.items()):
        print(f"\n{name}: {n} generated cases")


def _write_bag(path: Path, compression: str) -> Path:
    """Poses, episode markers and strings, chunk_size 1 KiB: the file has many chunks."""
    from geometry_msgs.msg import PoseStamped
    from std_msgs.msg import String, UInt32

    with BagWriter(path, chunk_size=1024, compression=compression) as bag:
        bag.add_topic("/soccer/robot_pose", "geometry_msgs/msg/PoseStamped")
        bag.add_topic("/soccer/ball_pose", "geometry_msgs/msg/PoseStamped")
        bag.add_topic("/soccer/episode", "std_msgs/msg/UInt32", {"durability": "transient_local", "depth": 1})
        bag.add_topic("/soccer/event", "std_msgs/msg/String")
        t = 1_000_000
        for i in range(40):
            if i % 10 == 0:
                bag.write_message("/soccer/episode", UInt32(data=i // 10 + 1), t)
            for topic in ("/soccer/robot_pose", "/soccer/ball_pose"):
                t += 1000
                p = PoseStamped()
                p.header.stamp.sec, p.header.frame_id, p.pose.position.x = i, "field", i * 0.1
                bag.write_message(topic, p, t)
            if i % 10 == 9:
                bag.write_message("/soccer/event", String(data="goal"), t + 1)
    return path


@pytest.fixture(scope="module")
def bags(tmp_path_factory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("fuzz_src")
    return {c: _write_bag(root / f"bag_{c}", c) for c in ("zstd", "none")}


# ------------------------------------------------------------------ corruptions
def _record_boundaries(data: bytes) -> list[int]:
    """Offsets where records start (after the magic), walking the length fields of the intact file."""
    out, pos = [], 8
    while pos + 9 <= len(data) - 8:
        out.append(pos)
        pos += 9 + struct.unpack_from("<Q", data, pos + 1)[0]
    return out


@st.composite
def corrupted(draw, sources: dict) -> tuple[str, bytes]:
    """``(description, bytes)``: a corruption of one of the source files."""
    kind = draw(st.sampled_from(["truncate", "flip", "magic", "garbage_record", "overwrite"]))
    compression = draw(st.sampled_from(sorted(sources)))
    data = sources[compression]
    if kind == "truncate":
        cut = draw(st.integers(0, len(data)))
        return f"{compression} cut at {cut}", data[:cut]
    buf = bytearray(data)
    if kind == "flip":
        flips = draw(st.lists(st.tuples(st.integers(0, len(data) - 1), st.integers(1, 255)), min_size=1, max_size=8))
        for pos, x in flips:
            buf[pos] ^= x
        return f"{compression} flips {flips}", bytes(buf)
    if kind == "magic":
        at_end = draw(st.booleans())
        bad = draw(st.binary(min_size=8, max_size=8).filter(lambda b: b != MAGIC))
        if at_end:
            buf[-8:] = bad
        else:
            buf[:8] = bad
        return f"{compression} magic {'tail' if at_end else 'head'} {bad!r}", bytes(buf)
    if kind == "garbage_record":
        at = draw(st.sampled_from(_record_boundaries(data)) | st.integers(0, len(data)))
        op = draw(st.integers(0, 255))
        payload = draw(st.binary(max_size=64))
        length = draw(st.sampled_from([len(payload), 0, 2**63, 2**64 - 1]) | st.integers(0, 2**64 - 1))
        rec = bytes([op]) + struct.pack("<Q", length) + payload
        return f"{compression} record op {op} len {length} at {at}", bytes(buf[:at]) + rec + bytes(buf[at:])
    start = draw(st.integers(0, len(data) - 1))
    junk = draw(st.binary(min_size=1, max_size=256))
    buf[start:start + len(junk)] = junk
    return f"{compression} overwrite {len(junk)} bytes at {start}", bytes(buf[:max(len(data), start + len(junk))])


_SCALARS = st.none() | st.booleans() | st.integers(-2**70, 2**70) | st.floats(allow_nan=True) | st.text(max_size=20)
_VALUES = st.recursive(_SCALARS, lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner,
                                                                                               max_size=4), max_leaves=12)


@st.composite
def bad_metadata(draw, original: dict) -> str:
    """metadata.yaml text: the real one with fields given values of wrong types, or another document entirely."""
    kind = draw(st.sampled_from(["fields", "document", "text"]))
    if kind == "text":
        return draw(st.text(max_size=200))
    if kind == "document":
        return yaml.safe_dump(draw(_VALUES))
    info = dict(original["rosbag2_bagfile_information"])
    for key in draw(st.lists(st.sampled_from(sorted(info) + ["extra"]), min_size=1, max_size=4, unique=True)):
        info[key] = draw(_VALUES)
    return yaml.safe_dump({"rosbag2_bagfile_information": info}, allow_unicode=True)


def _read_everything(path: Path) -> int:
    reader = BagReader(path)
    reader.topics()
    reader.start_time_ns, reader.end_time_ns
    n = sum(1 for _ in reader.messages())
    for _ in reader.read_messages():
        pass
    return n


def _assert_one_line(exc: BagError, name: str) -> None:
    text = str(exc)
    assert "\n" not in text and text.strip() == text and name in text, repr(text)


# ------------------------------------------------------------------ properties
def test_reader_on_corrupted_files(bags):
    sources = {c: next(p.glob("*.mcap")).read_bytes() for c, p in bags.items()}

    @fuzz(500)
    @given(corrupted(sources))
    def prop(case):
        _count("BagReader, corrupted .mcap")
        what, data = case
        with tempfile.TemporaryDirectory() as d:
            f = Path(d) / "fuzzed.mcap"
            f.write_bytes(data)
            try:
                _read_everything(f)
            except BagError as exc:
                _assert_one_line(exc, "fuzzed.mcap")

    prop()


def test_reader_on_bad_metadata_yaml(bags):
    src = bags["zstd"]
    original = yaml.safe_load((src / "metadata.yaml").read_text())

    @fuzz(200)
    @given(bad_metadata(original))
    def prop(text):
        _count("BagReader, bad metadata.yaml")
        with tempfile.TemporaryDirectory() as d:
            bag = Path(d) / "fuzzed_bag"
            shutil.copytree(src, bag)
            (bag / "metadata.yaml").write_text(text, encoding="utf-8")
            try:
                _read_everything(bag)
            except BagError as exc:
                _assert_one_line(exc, "fuzzed_bag")

    prop()


def _recover_cli(src: Path, out: Path) -> tuple[int, str, str]:
    from fuzzy_irl_ros import cli

    stdout, stderr = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr):
        rc = cli.main(["bag", "recover", str(src), str(out)])
    return rc, stdout.getvalue(), stderr.getvalue()


def _read_by_the_others(out: Path) -> tuple[int, int]:
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    from rosbags.highlevel import AnyReader

    with AnyReader([out]) as reader:
        n_rosbags = sum(1 for c, _t, raw in reader.messages() if reader.deserialize(raw, c.msgtype) is not None)
    with open(next(out.glob("*.mcap")), "rb") as f:
        n_mcap = sum(1 for _ in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages())
    return n_rosbags, n_mcap


def test_bag_recover_on_corrupted_files(bags):
    sources = {c: next(p.glob("*.mcap")).read_bytes() for c, p in bags.items()}
    outcomes = {0: 0, 2: 0}

    @fuzz(30)
    @given(corrupted(sources))
    def prop(case):
        _count("fuzzy-irl bag recover, corrupted .mcap")
        what, data = case
        with tempfile.TemporaryDirectory() as d:
            src, out = Path(d) / "fuzzed.mcap", Path(d) / "recovered"
            src.write_bytes(data)
            rc, stdout, stderr = _recover_cli(src, out)
            assert rc in outcomes, (rc, stdout, stderr)
            outcomes[rc] += 1
            if rc == 2:
                assert stdout == "" and stderr.count("\n") == 1 and stderr.startswith("error: "), stderr
                assert "fuzzed.mcap" in stderr or "recovered" in stderr, stderr
                return
            assert stderr == "" and stdout.startswith("bag recover: ") and stdout.count("\n") == 1, stdout
            ours = BagReader(out)
            assert not ours.recovered and ours.message_count > 0
            # the copy is closed and valid: both independent readers take every message of it
            assert _read_by_the_others(out) == (ours.message_count, ours.message_count)
            # and it keeps exactly what our reader salvages from the damaged file
            assert [m.data for m in ours.messages()] == [m.data for m in BagReader(src, scan=True).messages()]

    prop()
    print(f"\nbag recover outcomes: {outcomes[0]} recovered, {outcomes[2]} refused (error: line, exit 2)")
    assert outcomes[0] > 0 and outcomes[2] > 0  # both paths were exercised


def test_player_checks_on_corrupted_files(bags):
    from fuzzy_irl_ros.bagio.playback import open_playback
    from fuzzy_irl_ros.nodes.expert_player import REQUIRED_TYPES, SOCCER_TYPES

    src = bags["zstd"]
    sources = {c: next(p.glob("*.mcap")).read_bytes() for c, p in bags.items()}
    original = yaml.safe_load((src / "metadata.yaml").read_text())

    @fuzz(300)
    @given(st.one_of(corrupted(sources).map(lambda c: ("mcap", c[1])), bad_metadata(original).map(
        lambda t: ("metadata", t))))
    def prop(case):
        _count("expert_player bag checks, corrupted .mcap or metadata.yaml")
        kind, payload = case
        with tempfile.TemporaryDirectory() as d:
            bag = Path(d) / "fuzzed_bag"
            shutil.copytree(src, bag)
            if kind == "mcap":
                next(bag.glob("*.mcap")).write_bytes(payload)
            else:
                (bag / "metadata.yaml").write_text(payload, encoding="utf-8")
            try:
                plan = open_playback(bag, required=REQUIRED_TYPES, known=SOCCER_TYPES)
            except BagError as exc:
                _assert_one_line(exc, "fuzzed_bag")
                return
            assert set(REQUIRED_TYPES) <= set(plan.topics)
            assert all(plan.counts[t] > 0 for t in REQUIRED_TYPES)

    prop()

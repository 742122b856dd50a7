"""recorder -> bag -> (rosbags, mcap_ros2) -> expert_player -> subscriber: identical messages.

All nodes are real subprocesses (``.venv/bin/fuzzy-irl <node> --ros-args ...``) in the
session's loopback environment (conftest).
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

rclpy = pytest.importorskip("rclpy")

from geometry_msgs.msg import PoseStamped  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.serialization import deserialize_message  # noqa: E402
from std_msgs.msg import String, UInt32  # noqa: E402

from fuzzy_irl_ros.bagio import BagReader  # noqa: E402
from fuzzy_irl_ros.nodes import interfaces as ifc  # noqa: E402

pytestmark = pytest.mark.ros  # starts ROS 2 nodes or processes (DDS on loopback)

FUZZY_IRL = os.path.join(os.path.dirname(sys.executable), "fuzzy-irl")
POSE_T, TEXT_T = "/rt/pose", "/rt/text"
N = 60


def start(node, *ros_args):
    env = dict(os.environ)
    assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    return subprocess.Popen([FUZZY_IRL, node, "--ros-args", *ros_args], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def finish(proc, sig=None, timeout=20.0) -> str:
    if proc.poll() is None and sig is not None:
        proc.send_signal(sig)
    try:
        out, _ = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, _ = proc.communicate(timeout=5)
    return out


def messages():
    out = []
    for i in range(N):
        p = ifc.pose_stamped(PoseStamped, ifc.time_msg(__import__("builtin_interfaces.msg").msg.Time, i * 10**8),
                             0.01 * i, -0.02 * i, 0.05 * i)
        out.append((POSE_T, p))
        if i % 3 == 0:
            out.append((TEXT_T, String(data=f"msg {i} ünïcode")))
    return out


class Talker:
    def __init__(self, ctx):
        self.node = rclpy.create_node("rt_talker", context=ctx)
        self.ex = SingleThreadedExecutor(context=ctx)
        self.ex.add_node(self.node)
        self.pubs = {POSE_T: self.node.create_publisher(PoseStamped, POSE_T, ifc.RELIABLE_STREAM),
                     TEXT_T: self.node.create_publisher(String, TEXT_T, ifc.RELIABLE_STREAM)}
        self.latched = self.node.create_publisher(UInt32, "/rt/latched", ifc.LATCHED)

    def wait_subscribed(self, timeout=20.0):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if all(p.get_subscription_count() > 0 for p in self.pubs.values()):
                time.sleep(0.5)
                return True
            self.ex.spin_once(timeout_sec=0.05)
        return False

    def publish_all(self):
        for topic, msg in messages():
            self.pubs[topic].publish(msg)
            time.sleep(0.002)

    def destroy(self):
        self.ex.shutdown()
        self.node.destroy_node()


def record(tmp_path, ctx, sig, name="bag"):
    out_dir = tmp_path / name
    talker = Talker(ctx)
    talker.latched.publish(UInt32(data=42))  # latched before the recorder starts
    rec = start("recorder", "-p", f"output:={out_dir}",
                "-p", f"topics:=[{POSE_T},{TEXT_T},/rt/latched]", "-p", "flush_interval_s:=0.2")
    try:
        assert talker.wait_subscribed(), "recorder did not subscribe"
        talker.publish_all()
        time.sleep(1.0)  # delivered, and flushed (flush_interval_s 0.2)
        if sig == signal.SIGKILL:
            rec.kill()
            out = finish(rec)
        else:
            out = finish(rec, sig)
    finally:
        talker.destroy()
        if rec.poll() is None:
            rec.kill()
            finish(rec)
    return out_dir, rec.returncode, out


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """One bag recorded with SIGINT, shared by the reading/replay tests."""
    import rclpy.context

    ctx = rclpy.context.Context()
    rclpy.init(context=ctx)
    try:
        yield record(tmp_path_factory.mktemp("rec"), ctx, signal.SIGINT)
    finally:
        rclpy.shutdown(context=ctx)


def expected():
    """The published messages per topic. (Compared as messages: CDR alignment padding
    bytes are not initialised by the serializer, so two serializations may differ.)"""
    out = {POSE_T: [], TEXT_T: []}
    for topic, msg in messages():
        out[topic].append(msg)
    return out


def decoded(topic, raws):
    cls = PoseStamped if topic == POSE_T else String
    return [deserialize_message(r, cls) for r in raws]


def bag_bytes(bag, topic):
    return [m.data for m in BagReader(bag).messages([topic])]


def test_sigint_closes_bag_and_rosbags_reads_it(recorded):
    bag, rc, out = recorded
    assert rc == 0, out
    assert (bag / "metadata.yaml").is_file() and "closed" in out
    from rosbags.highlevel import AnyReader

    want = expected()
    with AnyReader([bag]) as reader:
        got = {POSE_T: [], TEXT_T: [], "/rt/latched": []}
        for conn, _t, raw in reader.messages():
            got[conn.topic].append((raw, reader.deserialize(raw, conn.msgtype)))
        assert decoded(POSE_T, [r for r, _ in got[POSE_T]]) == want[POSE_T]
        assert decoded(TEXT_T, [r for r, _ in got[TEXT_T]]) == want[TEXT_T]
        assert [r for r, _ in got[POSE_T]] == bag_bytes(bag, POSE_T)
        assert got[TEXT_T][1][1].data == "msg 3 ünïcode"
        assert got[POSE_T][5][1].pose.position.x == pytest.approx(0.05)
        assert [m.data for _, m in got["/rt/latched"]] == [42]  # transient_local recorded


def test_mcap_ros2_decoder_reads_bag(recorded):
    bag, _rc, _out = recorded
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    mcaps = sorted(bag.glob("*.mcap"))
    with open(mcaps[0], "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == "ros2"
        poses = [m for _s, ch, _m, m in reader.iter_decoded_messages(topics=[POSE_T])]
    assert len(poses) == N
    assert [p.pose.position.y for p in poses] == pytest.approx([-0.02 * i for i in range(N)])


@pytest.mark.slow
@pytest.mark.parametrize("rate", [0.0, 4.0])
def test_replay_gives_identical_messages(recorded, rate, rclpy_context):
    bag, _rc, _out = recorded
    node = rclpy.create_node("rt_listener", context=rclpy_context)
    ex = SingleThreadedExecutor(context=rclpy_context)
    ex.add_node(node)
    got = {POSE_T: [], TEXT_T: []}
    for t, cls in ((POSE_T, PoseStamped), (TEXT_T, String)):
        node.create_subscription(cls, "/demo" + t, lambda raw, _t=t: got[_t].append(raw),
                                 ifc.RELIABLE_STREAM, raw=True)
    # wait_topics: this bag has none of the default (demonstration) topics, which would play it at once, before
    # this listener has matched the player on a loaded machine
    player = start("expert_player", "-p", f"bag:={bag}", "-p", f"rate:={rate}", "-p", "wait_for_subscribers:=1",
                   "-p", f"topics:=[{POSE_T},{TEXT_T}]", "-p", f"wait_topics:=[{POSE_T},{TEXT_T}]",
                   "-p", f"expect_types:=[{POSE_T}=geometry_msgs/msg/PoseStamped]")
    want = {t: bag_bytes(bag, t) for t in (POSE_T, TEXT_T)}
    try:
        deadline = time.monotonic() + 40
        t_first = t_last = None
        while time.monotonic() < deadline and (len(got[POSE_T]) < N or player.poll() is None):
            ex.spin_once(timeout_sec=0.02)
            if got[POSE_T] and t_first is None:
                t_first = time.monotonic()
            if len(got[POSE_T]) == N and t_last is None:
                t_last = time.monotonic()
        ex.spin_once(timeout_sec=0.2)
        out = finish(player)
    finally:
        ex.shutdown()
        node.destroy_node()
        if player.poll() is None:
            player.kill()
            finish(player)
    assert player.returncode == 0, out
    assert got[POSE_T] == want[POSE_T]  # the very bytes of the bag, in order
    assert got[TEXT_T] == want[TEXT_T]
    assert decoded(POSE_T, got[POSE_T]) == expected()[POSE_T]
    if rate > 0:
        # recorded span (~N * 2 ms plus publish cost) / 4: well under the recording, but not instant
        times = [m.log_time_ns for m in BagReader(bag).messages([POSE_T])]
        span = (times[-1] - times[0]) * 1e-9
        assert t_last - t_first >= 0.7 * span / rate


def test_sigterm_closes_bag(tmp_path, rclpy_context):
    bag, rc, out = record(tmp_path, rclpy_context, signal.SIGTERM)
    assert rc == 0, out
    assert (bag / "metadata.yaml").is_file()
    r = BagReader(bag)
    assert not r.recovered
    assert r.topics()[POSE_T] == ("geometry_msgs/msg/PoseStamped", N)


def test_sigkill_loses_at_most_the_open_chunk(tmp_path, rclpy_context):
    bag, rc, _out = record(tmp_path, rclpy_context, signal.SIGKILL)
    assert rc == -signal.SIGKILL
    assert not (bag / "metadata.yaml").exists()
    r = BagReader(bag)
    assert r.recovered
    # everything was flushed (flush_interval_s 0.2, 1 s of quiet before the kill): nothing lost
    assert r.topics()[POSE_T][1] == N
    assert decoded(POSE_T, [m.data for m in r.messages([POSE_T])]) == expected()[POSE_T]
    # and the player accepts the recovered bag
    out = finish(start("expert_player", "-p", f"bag:={bag}", "-p", "rate:=0.0", "-p", "start_delay_s:=0.0",
                       "-p", "ack_timeout_s:=0.1", "-p", "expect_types:=['']"), timeout=30)
    assert "recovered" in out and "played" in out, out


def _player_error(bag_arg, *extra):
    proc = start("expert_player", "-p", f"bag:={bag_arg}", *extra)
    out = finish(proc, timeout=30)
    return proc.returncode, out


def _assert_one_error_line(rc, out, name):
    assert rc == 2, out  # a bad bag is bad input
    assert "Traceback" not in out, out
    errors = [ln for ln in out.splitlines() if "[ERROR]" in ln]
    assert len(errors) == 1, out
    assert name in errors[0], out


def test_player_missing_bag(tmp_path):
    missing = tmp_path / "no_such_bag"
    rc, out = _player_error(missing)
    _assert_one_error_line(rc, out, str(missing))


def test_player_truncated_bag(tmp_path, recorded):
    src = sorted(recorded[0].glob("*.mcap"))[0]
    trunc = tmp_path / "truncated.mcap"
    trunc.write_bytes(src.read_bytes()[:40])  # header only: nothing recoverable
    rc, out = _player_error(trunc)
    _assert_one_error_line(rc, out, str(trunc))


def test_player_corrupt_bag(tmp_path):
    bad = tmp_path / "corrupt.mcap"
    bad.write_bytes(os.urandom(4096))
    rc, out = _player_error(bad)
    _assert_one_error_line(rc, out, str(bad))


def test_player_truncated_to_no_poses(tmp_path, recorded):
    """Only the head of the file survives: the required pose topic has no messages left."""
    src = sorted(recorded[0].glob("*.mcap"))[0]
    trunc = tmp_path / "cut.mcap"
    trunc.write_bytes(src.read_bytes()[:len(src.read_bytes()) // 10])
    rc, out = _player_error(trunc, "-p", f"expect_types:=[{POSE_T}=geometry_msgs/msg/PoseStamped]")
    _assert_one_error_line(rc, out, str(trunc))


def test_player_corrupt_chunk(tmp_path, recorded):
    src = sorted(recorded[0].glob("*.mcap"))[0]
    from mcap.reader import make_reader

    with open(src, "rb") as fh:
        chunk = make_reader(fh).get_summary().chunk_indexes[0]
    data = bytearray(src.read_bytes())
    # The middle of the first chunk's record (compressed messages, CRC-checked), not a message
    # index or the summary, which a reader may legitimately not need.
    mid = chunk.chunk_start_offset + chunk.chunk_length // 2
    data[mid:mid + 64] = bytes((b ^ 0xFF) for b in data[mid:mid + 64])
    bad = tmp_path / "badchunk.mcap"
    bad.write_bytes(bytes(data))
    rc, out = _player_error(bad, "-p", "rate:=0.0")
    _assert_one_error_line(rc, out, str(bad))
    assert "playing" not in out  # detected before publishing anything


def test_player_wrong_schema(recorded):
    bag = recorded[0]
    rc, out = _player_error(bag, "-p", f"expect_types:=[{TEXT_T}=geometry_msgs/msg/PoseStamped]")
    _assert_one_error_line(rc, out, str(bag.name))
    assert TEXT_T in out and "std_msgs/msg/String" in out


def test_demo_bag_is_valid():
    bag = Path(__file__).resolve().parents[2] / "bags" / "soccer_expert_demo"
    if not bag.is_dir():
        pytest.skip("no demo bag")
    r = BagReader(bag).require({"/soccer/robot_pose": "geometry_msgs/msg/PoseStamped",
                                "/soccer/ball_pose": "geometry_msgs/msg/PoseStamped",
                                "/soccer/episode": "std_msgs/msg/UInt32"})
    t = r.topics()
    assert t["/soccer/robot_pose"][1] == t["/soccer/ball_pose"][1] == t["/soccer/terminal"][1]
    assert t["/soccer/episode"][1] >= 11
    # in bag order each reset's /soccer/episode comes before that episode's poses
    seen_episode, poses_before_first = False, 0
    for m in r.messages(["/soccer/episode", "/soccer/robot_pose"]):
        if m.topic == "/soccer/episode" and m.data[4:8] != b"\x00\x00\x00\x00":
            seen_episode = True
        elif m.topic == "/soccer/robot_pose" and not seen_episode:
            poses_before_first += 1
    assert poses_before_first == 0
    assert sum(os.path.getsize(p) for p in bag.iterdir()) < 2_000_000


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_signal_while_writing_leaves_readable_bag(tmp_path, rclpy_context, sig):
    """A signal arriving while callbacks write (and chunks flush) still closes a valid bag."""
    from rosbags.highlevel import AnyReader

    talker = Talker(rclpy_context)
    out_dir = tmp_path / "busy"
    rec = start("recorder", "-p", f"output:={out_dir}", "-p", f"topics:=[{POSE_T},{TEXT_T}]",
                "-p", "flush_interval_s:=0.01", "-p", "chunk_size:=2048")
    try:
        assert talker.wait_subscribed(), "recorder did not subscribe"
        msg = messages()[0][1]
        t_end = time.monotonic() + 1.5
        sent = False
        while time.monotonic() < t_end:
            for _ in range(20):
                talker.pubs[POSE_T].publish(msg)
            time.sleep(0.002)
            if not sent and time.monotonic() > t_end - 0.7:
                rec.send_signal(sig)  # mid-stream
                sent = True
        out = finish(rec)
    finally:
        talker.destroy()
        if rec.poll() is None:
            rec.kill()
            finish(rec)
    assert rec.returncode == 0, out
    assert (out_dir / "metadata.yaml").is_file()
    with AnyReader([out_dir]) as reader:
        n = sum(1 for _ in reader.messages())
    assert n > 100 and n == BagReader(out_dir).message_count

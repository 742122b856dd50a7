"""The recorder as a user runs it: QoS taken from the publishers whenever they appear, SIGKILL at any moment,
a disk that fills up or refuses writes. Every node is a real process (``fuzzy-irl <node> --ros-args ...``) in a
loopback domain of the test's own."""

from __future__ import annotations

import functools
import os
import random
import re
import resource
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

rclpy = pytest.importorskip("rclpy")

from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from geometry_msgs.msg import PoseStamped  # noqa: E402
from std_msgs.msg import Header, String, UInt32  # noqa: E402

from fuzzy_irl_ros.bagio import BagReader  # noqa: E402
from fuzzy_irl_ros.nodes import interfaces as ifc  # noqa: E402
from fuzzy_irl_ros.nodes.recorder import PARAMS as RECORDER_PARAMS  # noqa: E402

pytestmark = pytest.mark.ros  # starts ROS 2 nodes or processes (DDS on loopback)

FUZZY_IRL = os.path.join(os.path.dirname(sys.executable), "fuzzy-irl")
SOCCER_TOPICS = ["/soccer/robot_pose", "/soccer/ball_pose", "/soccer/episode", "/soccer/episode_start",
                 "/soccer/terminal", "/soccer/event", "/soccer/action"]


def start(env, node, *ros_args, **kw):
    assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    return subprocess.Popen([FUZZY_IRL, node, "--ros-args", *ros_args], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, **kw)


def finish(proc, sig=None, timeout=30.0) -> str:
    if proc.poll() is None and sig is not None:
        proc.send_signal(sig)
    try:
        out, _ = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, _ = proc.communicate(timeout=10)
        out += f"\n[test] killed after {timeout} s"
    return out


class LogWatcher:
    """Reads a process's output in a thread, so a test can wait for a line while the process runs."""

    def __init__(self, proc):
        import threading

        self.proc, self.lines = proc, []
        self.thread = threading.Thread(target=self._read, daemon=True)
        self.thread.start()

    def _read(self):
        for line in self.proc.stdout:
            self.lines.append(line)

    def wait_for(self, pattern: str, timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        rx = re.compile(pattern)
        while time.monotonic() < deadline:
            if any(rx.search(ln) for ln in self.lines):
                return True
            if self.proc.poll() is not None:
                time.sleep(0.2)
                return any(rx.search(ln) for ln in self.lines)
            time.sleep(0.05)
        return False

    def text(self, timeout=30.0) -> str:
        try:
            self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait(timeout=10)
        self.thread.join(5)
        return "".join(self.lines)


def offered(bag, topic) -> list:
    return yaml.safe_load(BagReader(bag).topic_metadata(topic)["offered_qos_profiles"])


# ------------------------------------------------------------------ QoS from the publishers
@pytest.mark.slow
def test_recorder_started_before_the_simulator_records_latched_topics_latched(tmp_path, fresh_ros_env):
    """bags/README.md's recipe with the recorder ahead of the simulator: the expert's subscriptions make the
    recorder subscribe to /soccer/episode_start before any publisher exists. The bag must still store the
    simulator's transient_local offer, and its replay with default parameters must reach a consumer that
    subscribes like the coordinator (transient_local episode markers): every marker arrives, the player exits 0."""
    env = fresh_ros_env
    bag = tmp_path / "early"
    rec = start(env, "recorder", "-p", f"output:={bag}", "-p", f"topics:=[{','.join(SOCCER_TOPICS)}]")
    rec_log = LogWatcher(rec)
    expert = start(env, "expert", "-p", "mode:=lockstep", "-p", "episodes:=2", "-p", "seed:=0",
                   "-p", "start_delay_s:=3.0")  # the recorder subscribes to the latched /soccer/episode first (depth 1)
    sim = None
    try:
        # the expert subscribes to /soccer/episode_start: the recorder learns its type and subscribes at once
        assert rec_log.wait_for(r"subscribed /soccer/episode_start", 60), "".join(rec_log.lines)
        sim = start(env, "simulator", "-p", "mode:=lockstep")
        out = finish(expert, timeout=120)
        assert expert.returncode == 0 and "expert: 2 episodes" in out, out
        time.sleep(1.0)  # the last messages reach the recorder
        rec.send_signal(signal.SIGINT)
        rec_out = rec_log.text()
        assert rec.returncode == 0, rec_out
    finally:
        for p in (expert, sim, rec):
            if p is not None and p.poll() is None:
                p.send_signal(signal.SIGINT)
        if sim is not None:
            finish(sim, timeout=20)
        rec_log.text(timeout=20)
    reader = BagReader(bag)
    counts = {t: n for t, (_ty, n) in reader.topics().items()}
    episodes = [m.data for m in reader.messages("/soccer/episode")]
    assert counts["/soccer/episode"] == counts["/soccer/episode_start"] == 3, counts  # start-up, 2 resets
    assert len(set(episodes)) == 3  # each recorded once, though two subscriptions saw them

    # replay with default parameters to a coordinator-like consumer
    ctx = rclpy.context.Context()
    rclpy.init(context=ctx, domain_id=int(env["ROS_DOMAIN_ID"]))
    node = rclpy.create_node("coordinator_like", context=ctx)
    got = {"episode": [], "episode_start": [], "poses": 0}
    for pose in ("/demo/soccer/robot_pose", "/demo/soccer/ball_pose"):
        node.create_subscription(PoseStamped, pose, lambda _m: got.__setitem__("poses", got["poses"] + 1),
                                 ifc.DEMONSTRATION_STREAM)
    node.create_subscription(UInt32, "/demo/soccer/episode", lambda m: got["episode"].append(m.data),
                             ifc.LATCHED_STREAM)
    node.create_subscription(Header, "/demo/soccer/episode_start", lambda m: got["episode_start"].append(m.stamp),
                             ifc.LATCHED_STREAM)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    player = start(env, "expert_player", "-p", f"bag:={bag}")
    try:
        deadline = time.monotonic() + 60
        while player.poll() is None and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.05)
        for _ in range(20):
            ex.spin_once(timeout_sec=0.05)
        out = finish(player, timeout=1)
    finally:
        ex.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=ctx)
    assert player.returncode == 0, out
    assert len(got["episode"]) == 3 and len(got["episode_start"]) == 3, (got, out)
    assert got["poses"] == counts["/soccer/robot_pose"] + counts["/soccer/ball_pose"]
    # what made it work: the simulator's offers, stored in the bag
    assert "its publishers offer reliable transient_local" in rec_out, rec_out
    for topic in ("/soccer/episode_start", "/soccer/episode"):
        assert [p["durability"] for p in offered(bag, topic)] == ["transient_local"], topic
    assert [p["durability"] for p in offered(bag, "/soccer/robot_pose")] == ["volatile"]


@pytest.mark.slow
def test_recorder_follows_a_best_effort_publisher_that_appears_later(tmp_path, fresh_ros_env):
    """Type given, no publisher yet: the first subscription is reliable, which a best-effort publisher never
    matches; once it appears the recorder subscribes best-effort and records it, storing its offer."""
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    env = fresh_ros_env
    bag = tmp_path / "late_be"
    rec = start(env, "recorder", "-p", f"output:={bag}", "-p", "topics:=[/late/be]",
                "-p", "types:=[std_msgs/msg/String]", "-p", "flush_interval_s:=0.1")
    log = LogWatcher(rec)
    ctx = rclpy.context.Context()
    rclpy.init(context=ctx, domain_id=int(env["ROS_DOMAIN_ID"]))
    try:
        assert log.wait_for(r"subscribed /late/be", 60), "".join(log.lines)
        node = rclpy.create_node("be_talker", context=ctx)
        pub = node.create_publisher(String, "/late/be", QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT))
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and pub.get_subscription_count() < 1:
            time.sleep(0.05)
        assert pub.get_subscription_count() == 1, "the recorder never matched the best-effort publisher"
        time.sleep(0.5)
        for i in range(50):
            pub.publish(String(data=f"m{i}"))
            time.sleep(0.005)
        time.sleep(1.0)
        rec.send_signal(signal.SIGINT)
        out = log.text()
        node.destroy_node()
    finally:
        if rec.poll() is None:
            rec.kill()
        rclpy.shutdown(context=ctx)
    assert rec.returncode == 0, out
    got = [m.msg.data for m in BagReader(bag).read_messages()]
    # best effort may drop a sample on a loaded machine; a reliable-only subscription gets none at all
    assert len(got) >= 40 and got == sorted(set(got), key=lambda s: int(s[1:])), got
    assert [p["reliability"] for p in offered(bag, "/late/be")] == ["best_effort"]


def test_recorder_yaml_lists_every_parameter():
    from fuzzy_irl_ros.nodes.params import check_value

    PARAMS = RECORDER_PARAMS
    repo = Path(__file__).resolve().parents[2]
    values = yaml.safe_load((repo / "config" / "recorder.yaml").read_text())["recorder"]["ros__parameters"]
    assert set(values) == {p.name for p in PARAMS}, "config/recorder.yaml: missing or unknown parameters"
    for p in PARAMS:
        assert check_value(p, values[p.name]) is None, p.name


# ------------------------------------------------------------------ nothing lost at any byte
class SeqTalker:
    """Publishes String messages "<i> <padding>" on a topic from a thread, about every ``period_s``, keeping the
    monotonic publish time of each."""

    def __init__(self, domain: int, topic: str, period_s: float = 0.001, pad: int = 16):
        import threading

        self.ctx = rclpy.context.Context()
        rclpy.init(context=self.ctx, domain_id=domain)
        self.node = rclpy.create_node("seq_talker", context=self.ctx)
        self.pub = self.node.create_publisher(String, topic, ifc.RELIABLE_STREAM)
        self.period, self.pad = period_s, "x" * pad
        self.times: list[float] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def wait_matched(self, timeout=60.0) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.pub.get_subscription_count() > 0:
                time.sleep(0.3)  # the recorder's reader matched the writer too
                return True
            time.sleep(0.02)
        return False

    def start(self):
        self._thread.start()

    def _run(self):
        i = 0
        while not self._stop.is_set():
            self.pub.publish(String(data=f"{i} {self.pad}"))
            self.times.append(time.monotonic())
            i += 1
            time.sleep(self.period)

    def stop(self):
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(5)

    def close(self):
        self.stop()
        self.node.destroy_node()
        rclpy.shutdown(context=self.ctx)


def complete_chunk_messages(mcap: Path) -> int:
    """Messages in the complete, CRC-valid chunks of a (possibly cut) .mcap file, counted with the mcap library
    alone: the number a reader can at best give back."""
    import io

    from mcap.records import Chunk, Message
    from mcap.stream_reader import StreamReader, breakup_chunk

    n = 0
    records = StreamReader(io.BytesIO(mcap.read_bytes()), emit_chunks=True).records
    while True:
        try:
            rec = next(records)
        except Exception:  # StopIteration at a footer, EndOfFile at the cut
            return n
        if isinstance(rec, Chunk):
            n += sum(isinstance(r, Message) for r in breakup_chunk(rec, validate_crc=True))
        elif isinstance(rec, Message):
            n += 1


def sequence_numbers(bag) -> list[int]:
    return [int(m.msg.data.split()[0]) for m in BagReader(bag).read_messages()]


def check_recover(bag: Path, out: Path, env=None) -> int:
    """``fuzzy-irl bag recover BAG OUT`` (the command with ``env``, else the same function in this process)
    writes a bag that rosbags and the mcap library read message for message as ours reads ``bag``."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    from rosbags.highlevel import AnyReader

    from fuzzy_irl_ros.bagio import recover

    if env is None:
        recover(bag, out)
    else:
        proc = subprocess.run([FUZZY_IRL, "bag", "recover", str(bag), str(out)], env=env, capture_output=True,
                              text=True, timeout=60)
        assert proc.returncode == 0 and proc.stderr == "", proc.stdout + proc.stderr
        assert proc.stdout.startswith("bag recover: ") and "the input was not closed" in proc.stdout
    ours = sequence_numbers(bag)
    with AnyReader([out]) as reader:
        by_rosbags = [int(reader.deserialize(raw, c.msgtype).data.split()[0]) for c, _t, raw in reader.messages()]
    with open(next(out.glob("*.mcap")), "rb") as f:
        by_mcap = [int(m.data.split()[0]) for *_, m in
                   make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages()]
    assert by_rosbags == by_mcap == ours
    return len(ours)


def _has_chunk(bag: Path) -> bool:
    """The recorder has written its first chunk (the file is more than header + schema/channel records)."""
    return any(p.stat().st_size > 1024 or BagReader(p).message_count for p in bag.glob("*.mcap"))


RECORDER_DEFAULTS = {p.name: p.default for p in RECORDER_PARAMS}
KILL_CONFIGS = ({}, {"chunk_size": 4096, "compression": "none", "flush_interval_s": 0.1},
                {"chunk_size": 512, "compression": "lz4", "flush_interval_s": 2.0})


@pytest.mark.slow
def test_recorder_killed_at_random_moments_leaves_bags_that_read_to_their_last_complete_message(
        tmp_path, fresh_ros_env):
    """SIGKILL at 12 seeded random moments (0-2.5 s after the first chunk reached the disk) while ~1 kHz of
    messages arrive, under three chunk settings (the defaults, small uncompressed chunks, tiny lz4 chunks):
    every bag opens, holds every message of its complete chunks (counted independently with the mcap library)
    as an unbroken run of what was published, and ``fuzzy-irl bag recover`` turns it into a bag rosbags and
    the mcap library read the same. Prints the loss (the time from the kill back to the last recovered
    message's publication, and the messages published in between)."""
    env = fresh_ros_env
    rng = random.Random(20261218)
    talker = SeqTalker(int(env["ROS_DOMAIN_ID"]), "/kill/seq")
    losses = []
    try:
        for k in range(12):
            config = KILL_CONFIGS[k % len(KILL_CONFIGS)]
            bag = tmp_path / f"killed_{k}"
            rec = start(env, "recorder", "-p", f"output:={bag}", "-p", "topics:=[/kill/seq]",
                        "-p", "types:=[std_msgs/msg/String]", *[a for key, v in config.items()
                                                                 for a in ("-p", f"{key}:={v}")])
            log = LogWatcher(rec)
            try:
                # a killed recorder's reader stays matched until its lease ends: watch this one's bag instead
                assert log.wait_for(r"subscribed /kill/seq", 60), "".join(log.lines)
                if k == 0:
                    assert talker.wait_matched()
                    talker.start()
                deadline = time.monotonic() + 30
                while not _has_chunk(bag) and time.monotonic() < deadline and rec.poll() is None:
                    time.sleep(0.01)
                assert _has_chunk(bag), "".join(log.lines)  # recording: kill it at a random moment from now
                delay = rng.uniform(0.0, 2.5)
                time.sleep(delay)
                rec.send_signal(signal.SIGKILL)
                t_kill = time.monotonic()
            finally:
                if rec.poll() is None:
                    rec.kill()
                log.text(timeout=10)
            assert not (bag / "metadata.yaml").exists()
            mcap = next(bag.glob("*.mcap"))
            seq = sequence_numbers(bag)
            assert BagReader(bag).recovered
            assert len(seq) == complete_chunk_messages(mcap), f"kill {k}: not every complete chunk read"
            assert seq == list(range(seq[0], seq[0] + len(seq))) if seq else True, f"kill {k}: a gap"
            if seq:
                assert check_recover(bag, tmp_path / f"recovered_{k}", env if k == 0 else None) == len(seq)
            last = talker.times[seq[-1]] if seq else t_kill - delay
            settings = {**RECORDER_DEFAULTS, **config}
            losses.append((settings["chunk_size"], settings["flush_interval_s"],
                           t_kill - last, sum(1 for t in talker.times if last < t <= t_kill)))
    finally:
        talker.close()
    for chunk, flush, lost_s, lost_n in losses:
        print(f"chunk_size {chunk:6d} flush_interval_s {flush:<4g}: lost the last {lost_s * 1e3:6.0f} ms "
              f"({lost_n} messages)")
        # the open chunk: at most flush_interval_s (plus the recorder's reception lag on a loaded machine)
        assert lost_s <= flush + 2.0


# ------------------------------------------------------------------ a disk that refuses
@functools.lru_cache(maxsize=None)
def _can_mount() -> bool:
    """A private mount namespace (root, util-linux unshare) for a disk of the test's own making."""
    if shutil.which("unshare") is None:
        return False
    return subprocess.run(["unshare", "--mount", "--propagation", "private", "sh", "-c",
                           "mount -t tmpfs -o size=64k tmpfs /mnt"], capture_output=True, timeout=30).returncode == 0


def _record_until_refused(env, bag: Path, argv_prefix=(), preexec_fn=None, copy_to: "Path | None" = None):
    """Run the recorder on /full/seq (2 KB uncompressed messages at ~1 kHz) until it stops by itself."""
    talker = SeqTalker(int(env["ROS_DOMAIN_ID"]), "/full/seq", pad=2000)
    args = [FUZZY_IRL, "recorder", "--ros-args", "-p", f"output:={bag}", "-p", "topics:=[/full/seq]",
            "-p", "types:=[std_msgs/msg/String]", "-p", "compression:=none", "-p", "chunk_size:=16384"]
    cmd = [*argv_prefix, *args] if not copy_to else [
        *argv_prefix, "sh", "-c", f'"$@"; rc=$?; cp -a {bag} {copy_to}; exit $rc', "sh", *args]
    rec = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                           preexec_fn=preexec_fn)
    log = LogWatcher(rec)
    try:
        assert log.wait_for(r"subscribed /full/seq", 60), "".join(log.lines)
        assert talker.wait_matched(), "".join(log.lines)
        talker.start()
        out = log.text(timeout=60)
    finally:
        talker.close()
        if rec.poll() is None:
            rec.kill()
    return rec.returncode, out, talker


def _check_stopped(rc, out, bag: Path, reason: str, env, tmp_path, limit: int):
    assert rc == 1, out
    assert "Traceback" not in out, out
    errors = [ln for ln in out.splitlines() if "[ERROR]" in ln]
    assert len(errors) == 1, out
    line = errors[0]
    assert "recording stopped" in line and str(bag) in line and reason in line, line
    kept = int(re.search(r"keeps the (\d+) messages", line).group(1))
    mcap = next(bag.glob("*.mcap"))
    assert mcap.stat().st_size <= limit
    assert not (bag / "metadata.yaml").exists()
    seq = sequence_numbers(bag)
    assert kept > 0 and len(seq) == kept == complete_chunk_messages(mcap)
    assert seq == list(range(seq[0], seq[0] + kept))
    assert check_recover(bag, tmp_path / "recovered", env) == kept


@pytest.mark.slow
def test_recorder_stops_cleanly_at_the_file_size_limit(tmp_path, fresh_ros_env):
    """``ulimit -f`` 1 MiB (RLIMIT_FSIZE in the recorder's process): one error line naming the bag and EFBIG,
    exit 1, the file cut back to its complete chunks, every one of them readable and recoverable."""
    limit = 1 << 20

    def limit_file_size():
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    bag = tmp_path / "limited"
    rc, out, _ = _record_until_refused(fresh_ros_env, bag, preexec_fn=limit_file_size)
    _check_stopped(rc, out, bag, "File too large (EFBIG)", fresh_ros_env, tmp_path, limit)


@pytest.mark.slow
@pytest.mark.skipif(not _can_mount(), reason="needs root and unshare for a private mount namespace")
def test_recorder_stops_cleanly_when_the_disk_is_full(tmp_path, fresh_ros_env):
    """A real full disk: a 1 MiB tmpfs mounted in a private mount namespace (nothing outside sees it); the bag is
    copied out of it after the recorder stopped."""
    disk = tmp_path / "disk"
    disk.mkdir()
    bag = disk / "full"
    rc, out, _ = _record_until_refused(
        fresh_ros_env, bag, copy_to=tmp_path / "full",
        argv_prefix=("unshare", "--mount", "--propagation", "private", "sh", "-c",
                     f'mount -t tmpfs -o size=1m tmpfs {disk} && exec "$@"', "sh"))
    out_bag = tmp_path / "full"
    _check_stopped(rc, out.replace(str(bag), str(out_bag)), out_bag, "No space left on device (ENOSPC)",
                   fresh_ros_env, tmp_path, 1 << 20)


@pytest.mark.skipif(not _can_mount(), reason="needs root and unshare for a private mount namespace")
def test_recorder_refuses_a_read_only_directory(tmp_path, fresh_ros_env):
    """Root ignores a chmod 0500 directory, so the directory is made read-only the way it really fails for root
    too: a read-only bind mount of it, in a private mount namespace. Also a file where a directory must be."""
    ro = tmp_path / "ro"
    ro.mkdir()
    (tmp_path / "file").write_text("not a directory\n")
    cases = {
        "Read-only file system (EROFS)": ["unshare", "--mount", "--propagation", "private", "sh", "-c",
                                          f'mount --bind {ro} {ro} && mount -o remount,bind,ro {ro} && exec "$@"',
                                          "sh", FUZZY_IRL, "recorder", "--ros-args", "-p", f"output:={ro}/bag"],
        "Not a directory (ENOTDIR)": [FUZZY_IRL, "recorder", "--ros-args", "-p", f"output:={tmp_path}/file/bag"],
    }
    for reason, cmd in cases.items():
        proc = subprocess.run([*cmd, "-p", "topics:=[/x]"], env=fresh_ros_env, capture_output=True, text=True,
                              timeout=60)
        out = proc.stdout + proc.stderr
        assert proc.returncode == 2, out
        errors = [ln for ln in out.splitlines() if "[ERROR]" in ln]
        assert len(errors) == 1 and "cannot create bag" in errors[0] and reason in errors[0], out
    assert list(ro.iterdir()) == []

"""The recorder as a user runs it: QoS taken from the publishers whenever they appear, SIGKILL at any moment,
a disk that fills up or refuses writes. Every node is a real process (``fuzzy-irl <node> --ros-args ...``) in a
loopback domain of the test's own."""

from __future__ import annotations

import os
import random
import re
import resource
import shutil
import signal
import subprocess
import sys
import textwrap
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
                   "-p", "start_delay_s:=1.0")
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
    from fuzzy_irl_ros.nodes.recorder import PARAMS

    repo = Path(__file__).resolve().parents[2]
    values = yaml.safe_load((repo / "config" / "recorder.yaml").read_text())["recorder"]["ros__parameters"]
    assert set(values) == {p.name for p in PARAMS}, "config/recorder.yaml: missing or unknown parameters"
    for p in PARAMS:
        assert check_value(p, values[p.name]) is None, p.name

"""live_view as a real process, watched and driven by a real Foxglove WebSocket client.

Each test has a ROS domain of its own (``fresh_ros_env``) and a free port of its own on 127.0.0.1. The small
graph: the simulator in real-time mode, ``live_view``, and this test's node publishing ω and the status as the
coordinator does; the slow test watches the default lockstep graph (simulator, learner, coordinator,
expert_player) run to its match.
"""

from __future__ import annotations

import math
import socket
import subprocess
import time

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")

from fuzzy_irl_ros_msgs.msg import IrlStatus  # noqa: E402
from geometry_msgs.msg import PoseStamped  # noqa: E402
from rclpy.context import Context  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from std_msgs.msg import Float64MultiArray, MultiArrayDimension, UInt32  # noqa: E402

from fuzzy_irl_ros.liveview import channels as ch  # noqa: E402
from fuzzy_irl_ros.liveview.wire import FoxgloveClient  # noqa: E402
from fuzzy_irl_ros.nodes import interfaces as ifc  # noqa: E402
from fuzzy_irl_ros.resources import data_path  # noqa: E402
from ros_support import FUZZY_IRL, Procs, spin_until  # noqa: E402

pytestmark = pytest.mark.ros



def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Observer:
    """This test's rclpy node: the simulator's poses and episodes; ω and status published like the coordinator."""

    def __init__(self, env: dict, namespace: str = ""):
        self.ctx = Context()
        rclpy.init(context=self.ctx, domain_id=int(env["ROS_DOMAIN_ID"]))
        self.node = rclpy.create_node("live_view_test", namespace=namespace or None, context=self.ctx)
        self.ex = SingleThreadedExecutor(context=self.ctx)
        self.ex.add_node(self.node)
        self.robot: list = []
        self.episodes: list = []
        self.node.create_subscription(PoseStamped, ifc.ROBOT_POSE, lambda m: self.robot.append(
            (time.monotonic(), ifc.pose_xy_yaw(m))), ifc.RELIABLE_STREAM)
        self.node.create_subscription(UInt32, ifc.EPISODE, lambda m: self.episodes.append(m.data), ifc.LATCHED)
        self.pub_omega = self.node.create_publisher(Float64MultiArray, ifc.REWARD_WEIGHTS, ifc.LATCHED)
        self.pub_status = self.node.create_publisher(IrlStatus, ifc.STATUS, ifc.LATCHED)

    def spin(self, seconds: float, until=None) -> bool:
        return spin_until(self.ex, seconds, until)

    def publish_iteration(self, it: int, run: str = "feedfacecafebeef") -> None:
        w = np.sin(np.arange(180) * 0.1 + it)
        self.pub_omega.publish(ifc.reward_weights_array(Float64MultiArray, MultiArrayDimension, w,
                                                        (("angle", 18), ("distance", 10))))
        self.pub_status.publish(IrlStatus(run_id=run, iteration=it, method="fuzzy", delta_mu_norm=1.0 / it,
                                          dissimilarity=0.5 / it, matched=False, phase="learning"))

    def x_moved(self, since: float) -> float:
        xs = [p[0] for t, p in self.robot if t >= since]
        return xs[-1] - xs[0] if len(xs) > 1 else 0.0

    def close(self) -> None:
        self.ex.shutdown()
        self.node.destroy_node()
        self.ctx.try_shutdown()


@pytest.fixture
def small_graph(fresh_ros_env, tmp_path):
    """simulator (real time) + live_view on a free port + the observer; yields (procs, observer, client, port)."""
    procs = Procs(fresh_ros_env, tmp_path)
    obs = client = None
    try:
        port = free_port()
        procs.start("simulator", "-p", "mode:=realtime")
        procs.start("live_view", "-p", f"port:={port}")
        procs.wait_log("simulator", "control period")
        procs.wait_log("live_view", f"serving ws://127.0.0.1:{port}")
        obs = Observer(fresh_ros_env)
        assert obs.spin(20.0, lambda: len(obs.robot) > 10), "no robot poses from the simulator"
        client = FoxgloveClient(f"ws://127.0.0.1:{port}")
        yield procs, obs, client, port
    finally:
        if client is not None:
            client.close()
        if obs is not None:
            obs.close()
        procs.close()


def scene_rate(client: FoxgloveClient, seconds: float, spin) -> float:
    """Scene messages with the robot in them per second, over ``seconds``."""
    def bodies():
        return sum(1 for _, _, m in client.messages[ch.SCENE] if any(e["id"] == "robot" for e in m.get("entities", [])))

    k, t0 = bodies(), time.monotonic()
    spin(seconds)
    return (bodies() - k) / (time.monotonic() - t0)


@pytest.mark.slow
def test_scene_and_omega_live_and_the_teleop_channel_drives_the_robot(small_graph):
    procs, obs, client, port = small_graph
    client.subscribe([ch.SCENE, ch.TF, ch.OMEGA_IMAGE, ch.ITERATIONS, ch.RUN, ch.SIMULATOR])
    rate = scene_rate(client, 3.0, obs.spin)
    print(f"scene messages with the robot: {rate:.1f} Hz")
    assert rate >= 10.0
    # ω after each iteration
    for it in range(1, 6):
        obs.publish_iteration(it)
        assert obs.spin(5.0, lambda: len(client.messages[ch.OMEGA_IMAGE]) >= it), f"no ω image for iteration {it}"
    assert obs.spin(5.0, lambda: len(client.messages[ch.ITERATIONS]) >= 5)
    assert [m["iteration"] for _, _, m in client.messages[ch.ITERATIONS]] == [1, 2, 3, 4, 5]
    img = client.messages[ch.OMEGA_IMAGE][-1][2]
    assert (img["width"], img["height"]) == (18 * 8, 10 * 8)
    assert client.messages[ch.RUN][-1][2]["phase"] == "learning"
    # the Teleop panel's channel drives the simulated robot
    cid = client.advertise(ch.TELEOP)
    t0 = time.monotonic()
    end = t0 + 2.0
    while time.monotonic() < end:
        client.publish_twist(cid, 0.3, 0.0)
        obs.spin(0.1)
    moved = obs.x_moved(t0)
    print(f"robot moved {moved:.3f} m in 2 s at 0.3 m/s")
    assert 0.35 <= moved <= 0.65
    tf = client.messages[ch.TF][-1][2]["transforms"][0]["translation"]["x"]
    assert tf == pytest.approx(obs.robot[-1][1][0], abs=0.05)  # the scene shows where the robot is
    assert "client 1 publishes velocity commands on /cmd_vel" in procs.text("live_view")


def _stopped_within(obs: Observer, since: float, seconds: float) -> bool:
    """The robot's x changed by less than 2 mm over the last 0.3 s, within ``seconds`` of ``since``."""
    def still():
        recent = [p[0] for t, p in obs.robot if t >= time.monotonic() - 0.3]
        return time.monotonic() - since > 0.35 and len(recent) > 5 and max(recent) - min(recent) < 0.002
    return obs.spin(seconds, still)


@pytest.mark.slow
@pytest.mark.parametrize("bad, warning", [
    ({"linear": {"x": math.nan}, "angular": {"z": 0.0}}, "rejected, robot stopped"),
    ({"linear": {"x": 0.3}, "angular": {"z": math.inf}}, "rejected, robot stopped"),
    ({"linear": {"x": 1e300}, "angular": {"z": 0.0}}, "clamped to (0.5, 0)"),
])
def test_bad_velocities_one_warning_and_the_episode_is_kept(small_graph, bad, warning):
    procs, obs, client, _ = small_graph
    cid = client.advertise(ch.TELEOP)
    obs.spin(0.5)
    episodes = list(obs.episodes)
    for _ in range(10):
        client.publish_twist(cid, 0.2, 0.0)
        obs.spin(0.05)
    t0 = time.monotonic()
    for _ in range(200):  # 200 bad messages in 2 s
        client.publish(cid, bad)
        obs.spin(0.01)
    log = procs.text("live_view")
    assert log.count(warning) == 1, log
    if "rejected" in warning:
        assert _stopped_within(obs, t0, 2.0), "the robot did not stop after non-finite commands"
    else:  # the robot's speed early in the stream, before it reaches the ball and the wall
        window = [(t, p[0]) for t, p in obs.robot if t0 + 0.3 <= t <= t0 + 0.9]
        speed = (window[-1][1] - window[0][1]) / (window[-1][0] - window[0][0])
        assert 0.4 <= speed <= 0.55, f"clamped to 0.5 m/s, the robot drove at {speed:.3f} m/s"
    assert obs.episodes == episodes  # no reset: the episode goes on
    assert procs.procs["simulator"].poll() is None and procs.procs["live_view"].poll() is None


@pytest.mark.slow
def test_a_client_disconnecting_mid_episode_stops_the_robot_and_keeps_the_episode(small_graph):
    procs, obs, client, port = small_graph
    cid = client.advertise(ch.TELEOP)
    for _ in range(15):
        client.publish_twist(cid, 0.3, 0.0)
        obs.spin(0.05)
    assert obs.x_moved(time.monotonic() - 0.5) > 0.05
    episodes = list(obs.episodes)
    t0 = time.monotonic()
    client.ws.close()  # the browser tab is closed mid-episode
    assert _stopped_within(obs, t0, 1.0), "the robot still moves after its driver disconnected"
    stop_s = next((t for t, p in obs.robot if t > t0 and
                   all(abs(q[0] - p[0]) < 0.002 for s, q in obs.robot if s >= t)), None)
    print(f"robot stopped {stop_s - t0:.2f} s after the disconnect" if stop_s else "")
    assert "stopped publishing (unadvertised or disconnected): robot stopped, the episode goes on" in \
        procs.text("live_view")
    assert obs.episodes == episodes
    # a new client can drive on in the same episode
    c2 = FoxgloveClient(f"ws://127.0.0.1:{port}")
    try:
        cid2 = c2.advertise(ch.TELEOP)
        t1 = time.monotonic()
        for _ in range(15):
            c2.publish_twist(cid2, 0.3, 0.0)
            obs.spin(0.05)
        assert obs.x_moved(t1) > 0.05 and obs.episodes == episodes
    finally:
        c2.close()


@pytest.mark.slow
def test_follows_a_namespaced_graph(fresh_ros_env, tmp_path):
    procs = Procs(fresh_ros_env, tmp_path)
    obs = client = None
    try:
        port = free_port()
        procs.start("simulator", "-p", "mode:=realtime", "-r", "__ns:=/robot1")
        procs.start("live_view", "-p", f"port:={port}", "-r", "__ns:=/robot1")
        procs.wait_log("live_view", "namespace /robot1")
        obs = Observer(fresh_ros_env, "/robot1")
        assert obs.spin(20.0, lambda: len(obs.robot) > 10)
        client = FoxgloveClient(f"ws://127.0.0.1:{port}")
        client.subscribe([ch.SIMULATOR])
        assert obs.spin(5.0, lambda: any(m["robot"] for _, _, m in client.messages[ch.SIMULATOR]))
        cid = client.advertise(ch.TELEOP)
        t0 = time.monotonic()
        for _ in range(20):
            client.publish_twist(cid, 0.3, 0.0)
            obs.spin(0.05)
        assert obs.x_moved(t0) > 0.1  # /robot1/cmd_vel
        assert "-> /robot1/cmd_vel" in procs.text("live_view")
        assert "fuzzy_irl_ros live_view /robot1" == client.server_info["name"]
    finally:
        if client is not None:
            client.close()
        if obs is not None:
            obs.close()
        procs.close()


def test_start_up_errors_are_one_line_and_exit_2(fresh_ros_env):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        taken = s.getsockname()[1]
        for args, needle in ((["-p", f"port:={taken}"], f"cannot serve on 127.0.0.1:{taken}"),
                             (["-p", "port:=70000"], "port out of range"),
                             (["-p", "scene_rate_hz:=0.0"], "scene_rate_hz out of range")):
            out = subprocess.run([FUZZY_IRL, "live_view", "--ros-args", *args], env=fresh_ros_env,
                                 capture_output=True, text=True, timeout=60)
            # one error line; the start-up line naming the ROS network settings is INFO, not part of the error
            lines = [ln for ln in (out.stdout + out.stderr).splitlines() if ln.strip() and "ROS network:" not in ln]
            assert out.returncode == 2 and len(lines) == 1 and needle in lines[0], (args, out)


BAG = data_path("bags", "soccer_expert_demo")


@pytest.mark.slow
def test_watching_the_lockstep_graph_run_to_its_match(fresh_ros_env, tmp_path):
    """The README's default graph (simulator, learner, coordinator, expert_player) with live_view: the client
    gets the scene at >= 10 Hz throughout, ω after each iteration, every iteration's record, the rollouts, and
    the run's end."""
    procs = Procs(fresh_ros_env, tmp_path)
    client = None
    try:
        port = free_port()
        procs.start("live_view", "-p", f"port:={port}")
        procs.wait_log("live_view", "serving ws://")
        client = FoxgloveClient(f"ws://127.0.0.1:{port}")
        client.subscribe([ch.SCENE, ch.TF, ch.OMEGA_IMAGE, ch.ITERATIONS, ch.RUN, ch.ROLLOUTS])
        for name in ("simulator", "learner", "coordinator"):
            procs.start(name)
        procs.start("expert_player", "-p", f"bag:={BAG}")
        t0 = time.monotonic()

        def phase():
            runs = client.messages[ch.RUN]
            return runs[-1][2]["phase"] if runs else None

        assert client.wait_for(lambda: phase() in ("matched", "failed"), 240.0), (
            phase(), procs.text("coordinator")[-2000:])
        wall = time.monotonic() - t0
        assert phase() == "matched"
        records = [m for _, _, m in client.messages[ch.ITERATIONS]]
        n = records[-1]["iteration"]
        assert [r["iteration"] for r in records] == list(range(1, n + 1))  # every iteration, once
        images = client.messages[ch.OMEGA_IMAGE]
        # ω₀ and one ω after each iteration but the last (the match ends the run): latest-wins never lost one
        assert len(images) >= n, (len(images), n)
        for k, (t_rec, _, rec) in enumerate(client.messages[ch.ITERATIONS][:-1]):
            t_next = client.messages[ch.ITERATIONS][k + 1][0]
            assert any(t_rec - 1.0 <= t <= t_next for t, _, _ in images), f"no ω around iteration {rec['iteration']}"
        rollouts = [m for _, _, m in client.messages[ch.ROLLOUTS]]
        assert {r["iteration"] for r in rollouts} >= set(range(1, n + 1)) - {1}
        bodies = [t for t, _, m in client.messages[ch.SCENE] if any(e["id"] == "caption" for e in m.get("entities", []))]
        rate = len([t for t in bodies if t >= t0]) / wall
        gaps = np.diff([t for t in bodies if t >= t0])
        print(f"matched at iteration {n} in {wall:.1f} s; scene frames {rate:.1f} Hz (max gap {gaps.max():.3f} s), "
              f"{len(images)} ω images, {len(rollouts)} rollout records")
        assert rate >= 10.0
        img = images[-1][2]
        assert (img["width"], img["height"]) == (144, 80)
    finally:
        if client is not None:
            client.close()
        procs.close()

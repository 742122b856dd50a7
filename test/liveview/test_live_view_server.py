"""The live view's server in process, with a real WebSocket client (no ROS): rates, late joiners, client
publish, bad input and disconnects. Each test binds 127.0.0.1 on a free port of its own."""

from __future__ import annotations

import re
import socket
import threading
import time

import numpy as np
import pytest

from fuzzy_irl_ros.envs.soccer import SoccerConfig
from fuzzy_irl_ros.liveview import channels as ch
from fuzzy_irl_ros.liveview.scene import Rollout
from fuzzy_irl_ros.liveview.server import LiveView, LiveViewError
from fuzzy_irl_ros.liveview.wire import SUBPROTOCOL, FoxgloveClient
from fuzzy_irl_ros.teleop.guard import CommandGuard, CommandLimits

ALL = [ch.SCENE, ch.TF, ch.OMEGA_IMAGE, ch.OMEGA, ch.ITERATIONS, ch.RUN, ch.ROLLOUTS, ch.SIMULATOR]
PAPER = [("angle", 18, 180), ("distance", 10, 10)]


class Recorder:
    def __init__(self):
        self.commands, self.logs = [], []
        self.lock = threading.Lock()

    def command(self, v, w):
        with self.lock:
            self.commands.append((v, w))

    def log(self, level, text):
        with self.lock:
            self.logs.append((level, text))

    def warnings(self, needle=""):
        return [t for lv, t in self.logs if lv == "warning" and needle in t]


@pytest.fixture
def view():
    rec = Recorder()
    v = LiveView(SoccerConfig(), host="127.0.0.1", port=0, scene_rate_hz=20.0, cmd_rate_hz=20.0,
                 guard=CommandGuard(CommandLimits(0.5, 4.0)), on_command=rec.command, log=rec.log)
    v.start()
    v.rec = rec
    clients = []
    v.connect = lambda: clients.append(FoxgloveClient(f"ws://127.0.0.1:{v.port}")) or clients[-1]
    try:
        yield v
    finally:
        for c in clients:
            c.close()
        v.stop()


def poll(cond, timeout: float) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end and not cond():
        time.sleep(0.02)
    return bool(cond())


def feed_poses(view, seconds, hz=50.0) -> float:
    """Robot poses moving along x at ``hz`` for ``seconds``; the last x."""
    end = time.monotonic() + seconds
    i, x = 0, -0.5
    while time.monotonic() < end:
        x = -0.5 + 0.001 * i
        view.set_robot((x, 0.0, 0.0), i * 20_000_000)
        view.set_ball((0.0, 0.0), i * 20_000_000)
        i += 1
        time.sleep(1.0 / hz)
    return x


def test_server_info_advertises_client_publish_and_the_channels(view):
    c = view.connect()
    assert c.wait_for(lambda: c.server_info is not None and all(t in c.channels for t in ALL))
    assert c.server_info["capabilities"] == ["clientPublish"] and c.server_info["supportedEncodings"] == ["json"]
    assert c.channels[ch.SCENE]["schemaName"] == "foxglove.SceneUpdate"
    assert c.channels[ch.SCENE]["encoding"] == "protobuf"
    assert c.channels[ch.ITERATIONS]["encoding"] == "json"


def test_only_the_foxglove_subprotocol_is_served(view):
    from websockets.exceptions import InvalidStatus
    from websockets.sync.client import connect

    with pytest.raises(InvalidStatus):
        connect(f"ws://127.0.0.1:{view.port}", subprotocols=["foxglove.websocket.v1"], open_timeout=5)
    assert SUBPROTOCOL == "foxglove.sdk.v1"


def test_nothing_is_built_without_a_subscriber(view):
    feed_poses(view, 0.5)
    assert view.frames_sent == 0


def test_scene_at_the_scene_rate_from_the_newest_poses(view):
    c = view.connect()
    c.subscribe([ch.SCENE, ch.TF, ch.SIMULATOR])
    feed_poses(view, 0.3)
    k = len(c.messages[ch.TF])
    t0 = time.monotonic()
    last = feed_poses(view, 2.0)  # poses at 50 Hz, frames at 20 Hz
    rate = (len(c.messages[ch.TF]) - k) / (time.monotonic() - t0)
    assert 15.0 <= rate <= 22.0, rate
    time.sleep(0.2)
    bodies = [m for _, _, m in c.messages[ch.SCENE] if any(e["id"] == "robot" for e in m.get("entities", []))]
    assert len(bodies) >= 30
    assert c.messages[ch.TF][-1][2]["transforms"][0]["translation"]["x"] == pytest.approx(last)  # the newest
    assert view.robot.dropped > 0  # poses between two frames were dropped, not queued
    assert any(e["id"] == "field" for _, _, m in c.messages[ch.SCENE] for e in m.get("entities", []))


def test_omega_status_iterations_and_rollouts(view):
    c = view.connect()
    c.subscribe(ALL)
    time.sleep(0.3)
    run = "0123456789abcdef"
    for it in range(1, 6):
        view.set_omega(PAPER, np.full(180, float(it)))
        view.set_status({"run_id": run, "iteration": it, "method": "fuzzy", "delta_mu_norm": 1.0 / it,
                         "dissimilarity": float("nan"), "matched": it == 5, "phase": "learning"})
        view.set_rollout(Rollout("/learner", it, np.linspace([-0.5, 0], [0, 0], 10), np.zeros((10, 2))), run,
                         {"steps": [9]})
        time.sleep(0.2)
    assert c.wait_for(lambda: len(c.messages[ch.OMEGA_IMAGE]) >= 5, 5.0)
    assert len(c.messages[ch.OMEGA_IMAGE]) == 5  # one per ω
    img = c.messages[ch.OMEGA_IMAGE][-1][2]
    assert (img["width"], img["height"], img["encoding"]) == (144, 80, "rgb8")
    assert [m["iteration"] for _, _, m in c.messages[ch.ITERATIONS]] == [1, 2, 3, 4, 5]
    assert c.messages[ch.ITERATIONS][0][2]["dissimilarity"] is None  # NaN goes out as null
    assert c.messages[ch.RUN][-1][2]["run_id"] == run
    assert c.messages[ch.OMEGA][-1][2]["max"] == 5.0
    assert [m["iteration"] for _, _, m in c.messages[ch.ROLLOUTS]] == [1, 2, 3, 4, 5]  # (latest wins; 0.2 s apart, none is overtaken)
    # an older iteration's answer (a late learner) does not replace the newest
    view.set_rollout(Rollout("/late", 2, np.zeros((3, 2)), np.zeros((3, 2))), run, {})
    time.sleep(0.3)
    assert [m["iteration"] for _, _, m in c.messages[ch.ROLLOUTS]][-1] == 5
    ghosts = [e for _, _, m in c.messages[ch.SCENE] for e in m.get("entities", []) if e["id"] == "rollout/0/ghost"]
    assert ghosts


def test_iterations_are_queued_not_dropped(view):
    c = view.connect()
    c.subscribe([ch.ITERATIONS])
    time.sleep(0.3)
    for it in range(1, 201):  # faster than any frame
        view.set_status({"run_id": "r", "iteration": it, "delta_mu_norm": 0.1, "dissimilarity": 0.2,
                         "matched": False, "phase": "learning"})
        view.set_status({"run_id": "r", "iteration": it, "phase": "learning"})  # a periodic repeat: not a new one
    assert c.wait_for(lambda: len(c.messages[ch.ITERATIONS]) >= 200, 5.0)
    assert [m["iteration"] for _, _, m in c.messages[ch.ITERATIONS]] == list(range(1, 201))


def test_a_late_joiner_gets_the_field_and_the_latest_omega_and_status(view):
    view.set_omega(PAPER, np.arange(180.0))
    view.set_status({"run_id": "r", "iteration": 3, "phase": "learning"})
    view.set_task({"run_id": "r", "control_period_s": 0.1, "robot_starts": [(-0.5, 0.0, 0.0)],
                   "ball_starts": [(0.0, 0.0)]})
    time.sleep(0.5)
    c = view.connect()
    c.subscribe([ch.SCENE, ch.OMEGA_IMAGE, ch.RUN])
    assert c.wait_for(lambda: c.messages[ch.OMEGA_IMAGE] and c.messages[ch.RUN], 5.0)
    ids = lambda: {e["id"] for _, _, m in c.messages[ch.SCENE] for e in m.get("entities", [])}  # noqa: E731
    assert c.wait_for(lambda: {"field", "goal", "starts"} <= ids(), 5.0), ids()


def drive(c, cid, v, w, seconds, hz=20.0):
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        c.publish_twist(cid, v, w)
        time.sleep(1.0 / hz)


def test_client_commands_are_forwarded_at_a_bounded_rate_newest_first(view):
    c = view.connect()
    cid = c.advertise(ch.TELEOP)
    assert c.wait_for(lambda: any("publishes velocity commands" in t for _, t in view.rec.logs))
    drive(c, cid, 0.3, 1.0, 0.5)
    assert c.wait_for(lambda: (0.3, 1.0) in view.rec.commands)
    n0, t0 = len(view.rec.commands), time.monotonic()
    for k in range(2000):  # a flood: far above cmd_rate_hz (20)
        c.publish_twist(cid, 0.001 * (k % 100), 0.0)
    c.publish_twist(cid, 0.25, -0.5)
    time.sleep(1.0)
    forwarded = len(view.rec.commands) - n0
    assert forwarded <= 20.0 * (time.monotonic() - t0) + 2, forwarded
    assert view.rec.commands[-1] == (0.25, -0.5)  # the newest command always goes out


@pytest.mark.parametrize("payload, kind", [
    (b'{"linear": {"x": NaN}, "angular": {"z": 0}}', "rejected, robot stopped"),
    (b'{"linear": {"x": 0.2}, "angular": {"z": Infinity}}', "rejected, robot stopped"),
    (b'{"linear": {"x": 1e300}, "angular": {"z": -1e9}}', "clamped to (0.5, -4)"),
    (b"not json at all", "not JSON"),
    (b'{"linear": {"x": "fast"}, "angular": {}}', "not a number"),
])
def test_bad_client_input_one_warning_and_a_safe_command(view, payload, kind):
    c = view.connect()
    cid = c.advertise(ch.TELEOP)
    drive(c, cid, 0.3, 0.0, 0.3)
    for _ in range(300):
        c.publish(cid, payload)
    time.sleep(0.5)
    assert len(view.rec.warnings(kind)) == 1  # (latest wins; 0.2 s apart, none is overtaken)
    expected = (0.5, -4.0) if "clamped" in kind else (0.0, 0.0)
    assert view.rec.commands[-1] == expected


def test_other_channels_are_ignored_with_one_warning(view):
    c = view.connect()
    for topic, schema in (("/other", "geometry_msgs/msg/Twist"), (ch.TELEOP, "std_msgs/msg/String"),
                          ("/other2", "geometry_msgs/msg/Twist")):
        cid = c.advertise(topic, schema)
        for _ in range(50):
            c.publish_twist(cid, 0.3, 0.0)
    time.sleep(0.5)
    assert view.rec.commands == []
    assert len(view.rec.warnings("channel ignored")) == 1


@pytest.mark.parametrize("how", ["unadvertise", "disconnect"])
def test_the_robot_stops_when_its_driver_goes_away(view, how):
    c = view.connect()
    cid = c.advertise(ch.TELEOP)
    drive(c, cid, 0.4, 0.0, 0.5)
    assert view.rec.commands and view.rec.commands[-1] == (0.4, 0.0)
    c.unadvertise(cid) if how == "unadvertise" else c.ws.close()
    assert poll(lambda: view.rec.commands[-1] == (0.0, 0.0), 5.0)
    assert any("robot stopped, the episode goes on" in t for _, t in view.rec.logs)


def test_a_second_client_going_away_does_not_stop_the_one_driving(view):
    a, b = view.connect(), view.connect()
    ca, cb = a.advertise(ch.TELEOP), b.advertise(ch.TELEOP)
    drive(b, cb, 0.1, 0.0, 0.2)
    drive(a, ca, 0.4, 0.0, 0.3)
    b.unadvertise(cb)
    time.sleep(0.3)
    assert view.rec.commands[-1] == (0.4, 0.0)


def test_view_only_server_has_no_client_publish():
    v = LiveView(SoccerConfig(), port=0)
    v.start()
    try:
        c = FoxgloveClient(f"ws://127.0.0.1:{v.port}")
        assert c.wait_for(lambda: c.server_info is not None)
        assert c.server_info["capabilities"] == []
        c.close()
    finally:
        v.stop()


def test_a_taken_port_is_one_clear_error():
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    s.listen()
    try:
        v = LiveView(SoccerConfig(), port=s.getsockname()[1])
        with pytest.raises(LiveViewError, match=f"cannot serve on 127.0.0.1:{s.getsockname()[1]}"):
            v.start()
    finally:
        s.close()


def test_the_probe_reports_what_is_served_and_drives(view, capsys):
    from fuzzy_irl_ros.liveview.wire import main

    stop = threading.Event()
    def feed():
        while not stop.is_set():
            feed_poses(view, 0.2)

    feeder = threading.Thread(target=feed, daemon=True)
    feeder.start()
    try:
        assert main([f"ws://127.0.0.1:{view.port}", "--seconds", "1.5", "--drive", "0.2,0.5"]) == 0
    finally:
        stop.set()
        feeder.join(2.0)
    out = capsys.readouterr().out
    assert "capabilities ['clientPublish']" in out and "foxglove.SceneUpdate" in out
    assert "fuzzy_irl_ros.Iteration" in out  # the JSON channels' schema names
    assert re.search(r"/scene\s+foxglove.SceneUpdate\s+\d+ messages", out)
    assert "drove 0.2 m/s, 0.5 rad/s" in out
    assert (0.2, 0.5) in view.rec.commands and view.rec.commands[-1] == (0.0, 0.0)


def test_the_probe_without_a_server_is_one_error_line(capsys):
    from fuzzy_irl_ros.liveview.wire import main

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    assert main([f"ws://127.0.0.1:{port}", "--wait", "0.5"]) == 1
    err = capsys.readouterr().err
    assert err.startswith("error: no Foxglove WebSocket server") and len(err.splitlines()) == 1

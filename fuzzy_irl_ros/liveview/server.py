"""The live view's Foxglove WebSocket server, its channels and its two threads.

:class:`LiveView` is fed plain values from any thread (the node's ROS callbacks) by its ``set_*`` methods,
each O(1): a reference put into a :class:`~.frames.Latest` slot, and a wake-up. Its **sender** thread
(``live_view_send``) does all the work at its own pace and only for channels a client subscribes to
(``has_sinks``): a scene frame (robot, ball, caption, the rollouts' replaying ghosts, the field → robot
transform) every ``1/scene_rate_hz`` from the latest poses; ω's image, the run's status, the per-iteration
records and the rollouts' paths as soon as they change; the field, the starts and the paths again every
``static_period_s`` and whenever a client subscribes (the WebSocket protocol keeps no latched messages). A
value replaced before the sender took it is dropped, never queued; only the per-iteration records are
queued (bounded), one per IRL iteration.

Client publish (``clientPublish`` capability, ``json``): a client channel on the Teleop topic with a Twist
schema is accepted (:mod:`.client_publish`); each message is parsed, judged by the
:class:`~fuzzy_irl_ros.teleop.guard.CommandGuard` (NaN/inf: rejected and the robot told to stop; too large:
clamped) and handed to the **forwarder** thread (``live_view_cmd``), which calls ``on_command(linear,
angular)`` at most ``cmd_rate_hz`` times a second, always with the newest command. When the channel that
sent the last command goes away (the client unadvertises it or disconnects), the robot is told to stop;
nothing else changes (the episode goes on). Every kind of bad input is reported through one
:class:`~fuzzy_irl_ros.ratelimit.WarningGate`: one warning per kind per period.

The server's SDK callbacks and the node's ROS callbacks never wait for the socket; the sender and the
forwarder never touch ROS (they call the ``log`` and ``on_command`` callbacks they were given).
"""

from __future__ import annotations

import json
import math
import threading
import time
from collections.abc import Callable, Sequence

import foxglove
from foxglove.channels import FrameTransformsChannel, RawImageChannel, SceneUpdateChannel
from foxglove.messages import RawImage

from ..envs.soccer import SoccerConfig
from ..teleop.guard import CLAMPED, REJECTED, CommandGuard, WarningGate
from . import channels as ch
from .client_publish import channel_problem, parse_twist
from .frames import BoundedQueue, Latest, Pacer
from .omega import grid_of_layout, image_key, omega_image
from .omega import lut as omega_lut
from .scene import Rollout, SceneBuilder, caption_text, timestamp

__all__ = ["LiveView", "LiveViewError", "ITERATION_SCHEMA", "RUN_SCHEMA"]

_NUM = {"type": ["number", "null"]}
ITERATION_SCHEMA = {"type": "object", "properties": {
    "run_id": {"type": "string"}, "iteration": {"type": "integer"}, "delta_mu_norm": _NUM, "dissimilarity": _NUM,
    "matched": {"type": "boolean"}}}
RUN_SCHEMA = {"type": "object", "properties": {
    "run_id": {"type": "string"}, "phase": {"type": "string"}, "iteration": {"type": "integer"},
    "method": {"type": "string"}, "delta_mu_norm": _NUM, "dissimilarity": _NUM, "matched": {"type": "boolean"}}}
Log = Callable[[str, str], None]  # (level "info" | "warning" | "error", text)


class LiveViewError(Exception):
    """The server cannot start (e.g. the port is taken). ``str()`` is one line."""


def _finite(v):
    """JSON has no NaN: non-finite numbers go out as null."""
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, dict):
        return {k: _finite(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_finite(x) for x in v]
    return v


def _json_channel(topic: str, name: str, schema: dict, ctx) -> foxglove.Channel:
    """A JSON channel with a named JSON schema (the name shows in the app's topic list)."""
    return foxglove.Channel(topic, message_encoding="json", context=ctx,
                            schema=foxglove.Schema(name=name, encoding="jsonschema", data=json.dumps(schema).encode()))


class _Listener:
    """The SDK's ServerListener: subscriptions and client publish, forwarded to the LiveView."""

    def __init__(self, view: LiveView):
        self.view = view

    def on_subscribe(self, client, channel) -> None:
        self.view._client_joined(+1)

    def on_unsubscribe(self, client, channel) -> None:
        self.view._client_joined(-1)

    def on_client_advertise(self, client, channel) -> None:
        self.view._client_advertise(client.id, channel)

    def on_client_unadvertise(self, client, client_channel_id: int) -> None:
        self.view._client_unadvertise(client.id, client_channel_id)

    def on_message_data(self, client, client_channel_id: int, data: bytes) -> None:
        self.view._client_message(client.id, client_channel_id, data)


class _Forwarder(threading.Thread):
    """Calls ``on_command`` with the newest submitted command, at most ``rate_hz`` times a second."""

    def __init__(self, on_command: Callable[[float, float], None], rate_hz: float, log: Log):
        super().__init__(name="live_view_cmd", daemon=True)
        self.on_command, self.log = on_command, log
        self.min_interval = 1.0 / float(rate_hz)
        self.slot = Latest()
        self.wake = threading.Event()
        self.stopping = threading.Event()
        self.sent = 0

    def submit(self, linear: float, angular: float) -> None:
        self.slot.put((float(linear), float(angular)))
        self.wake.set()

    def stop(self) -> None:
        self.stopping.set()
        self.wake.set()

    def run(self) -> None:
        while not self.stopping.is_set():
            self.wake.wait()
            self.wake.clear()
            cmd = self.slot.take()
            if cmd is None or self.stopping.is_set():
                continue
            try:
                self.on_command(*cmd)
                self.sent += 1
            except Exception as exc:  # the node's publisher is gone (shutting down)
                self.log("warning", f"cannot forward the command {cmd}: {' '.join(str(exc).split())}")
            self.stopping.wait(self.min_interval)


class LiveView:
    """See the module docstring. ``start()`` binds and starts the threads; ``stop()`` ends them."""

    def __init__(self, config: SoccerConfig, *, host: str = "127.0.0.1", port: int = 8765, name: str = "live_view",
                 scene_rate_hz: float = 20.0, static_period_s: float = 1.0, cell_px: int = 8,
                 guard: CommandGuard | None = None, on_command: Callable[[float, float], None] | None = None,
                 cmd_rate_hz: float = 50.0, teleop_topic: str = ch.TELEOP, warn_period_s: float = 10.0,
                 log: Log | None = None):
        self.config = config
        self.host, self.port, self.name = host, int(port), name
        self.scene_rate_hz, self.static_period_s, self.cell_px = float(scene_rate_hz), float(static_period_s), int(cell_px)
        self.guard = guard
        self.teleop_topic = teleop_topic
        self.log: Log = log or (lambda level, text: None)
        self.gate = WarningGate(warn_period_s)
        self._gate_lock = threading.Lock()
        self.builder = SceneBuilder(config)
        self.client_publish = guard is not None and on_command is not None
        self.forwarder = _Forwarder(on_command, cmd_rate_hz, self.log) if self.client_publish else None
        # inputs (latest values) and what changed
        self.robot, self.ball = Latest(), Latest()
        self.omega, self.status, self.task, self.expert = Latest(), Latest(), Latest(), Latest()
        self.iterations = BoundedQueue(10000)
        self._episode = None
        self._event = ""
        self._sim_ns = 0
        self._rollouts: dict[str, tuple[Rollout, dict]] = {}
        self._rollout_key = None  # (run_id, iteration) shown
        self._rollout_lock = threading.Lock()
        self._rollouts_changed = Latest()
        self._rollouts_t0 = time.monotonic()
        self._last_status_key = None
        self._shown_rollouts = 0  # rollout entities in the scene
        self._subscriptions = 0  # (client, channel) subscriptions: none, and the sender sleeps until one comes
        self._static_due = threading.Event()  # field, starts and paths to send again
        self._joined = threading.Event()  # a client subscribed: send it the latest of everything
        self._wake = threading.Event()
        self._stopping = threading.Event()
        # client publish
        self._accepted: set[tuple[int, int]] = set()
        self._last_commander = None
        self.command_in_force = (0.0, 0.0)
        self.server = None
        self._sender = None
        self.frames_sent = 0

    # ------------------------------------------------------------------ life cycle
    def start(self) -> int:
        """Bind and serve; returns the port (useful with port 0). LiveViewError if the server cannot start."""
        self.ctx = foxglove.Context()
        ctx = self.ctx
        self.ch_scene = SceneUpdateChannel(ch.SCENE, context=ctx)
        self.ch_tf = FrameTransformsChannel(ch.TF, context=ctx)
        self.ch_image = RawImageChannel(ch.OMEGA_IMAGE, context=ctx)
        self.ch_omega = _json_channel(ch.OMEGA, "fuzzy_irl_ros.OmegaImageKey", {"type": "object"}, ctx)
        self.ch_iterations = _json_channel(ch.ITERATIONS, "fuzzy_irl_ros.Iteration", ITERATION_SCHEMA, ctx)
        self.ch_run = _json_channel(ch.RUN, "fuzzy_irl_ros.RunStatus", RUN_SCHEMA, ctx)
        self.ch_rollouts = _json_channel(ch.ROLLOUTS, "fuzzy_irl_ros.Rollout", {"type": "object"}, ctx)
        self.ch_sim = _json_channel(ch.SIMULATOR, "fuzzy_irl_ros.SimulatorState", {"type": "object"}, ctx)
        caps = [foxglove.Capability.ClientPublish] if self.client_publish else []
        try:
            self.server = foxglove.start_server(name=self.name, host=self.host, port=self.port, capabilities=caps,
                                                supported_encodings=["json"] if self.client_publish else None,
                                                server_listener=_Listener(self), context=ctx)
        except Exception as exc:
            raise LiveViewError(f"cannot serve on {self.host}:{self.port}: {' '.join(str(exc).split())}") from None
        self.port = self.server.port
        omega_lut()  # matplotlib's colour map, loaded now rather than in the middle of the first frames
        if self.forwarder is not None:
            self.forwarder.start()
        self._sender = threading.Thread(target=self._send_loop, name="live_view_send", daemon=True)
        self._sender.start()
        return self.port

    def stop(self) -> None:
        self._stopping.set()
        self._wake.set()
        if self.forwarder is not None and self.forwarder.is_alive():
            self.forwarder.stop()
            self.forwarder.join(timeout=2.0)
        if self._sender is not None:
            self._sender.join(timeout=5.0)
        if self.server is not None:
            self.server.stop()
            self.server = None

    # ------------------------------------------------------------------ inputs (any thread, O(1))
    def set_robot(self, pose: tuple, stamp_ns: int) -> None:
        self.robot.put(tuple(float(v) for v in pose))
        self._sim_ns = int(stamp_ns)

    def set_ball(self, xy: tuple, stamp_ns: int) -> None:
        self.ball.put((float(xy[0]), float(xy[1])))

    def set_episode(self, episode: int) -> None:
        self._episode, self._event = int(episode), ""

    def set_event(self, event: str) -> None:
        self._event = str(event)

    def set_status(self, status: dict) -> None:
        """IrlStatus as a dict (run_id, iteration, method, delta_mu_norm, dissimilarity, matched, phase)."""
        self.status.put(status)
        key = (status.get("run_id"), int(status.get("iteration", 0)))
        if key[1] > 0 and key != self._last_status_key:
            self._last_status_key = key
            self.iterations.put({k: status.get(k) for k in ("run_id", "iteration", "delta_mu_norm", "dissimilarity",
                                                             "matched")})
        self._wake.set()

    def set_omega(self, dims: Sequence[tuple[str, int, int]], data) -> None:
        self.omega.put((tuple(dims), data))
        self._wake.set()

    def set_task(self, task: dict) -> None:
        """run_id, robot_starts [(x, y, θ)], ball_starts [(x, y)], control_period_s."""
        self.task.put(task)
        self._static_due.set()
        self._wake.set()

    def set_expert(self, rollout: Rollout) -> None:
        self.expert.put(rollout)
        self._static_due.set()
        self._wake.set()

    def set_rollout(self, rollout: Rollout, run_id: str, info: dict) -> None:
        """A learner's answer: its first greedy rollout. The rollouts of the newest (run, iteration) are shown:
        an answer of a newer iteration (or another run) replaces the set, an older one is ignored."""
        key = (run_id, int(rollout.iteration))
        with self._rollout_lock:
            cur = self._rollout_key
            if cur is not None and key[0] == cur[0] and key[1] < cur[1]:
                return
            if key != cur:
                self._rollouts = {}
                self._rollout_key = key
                self._rollouts_t0 = time.monotonic()
            self._rollouts[rollout.name] = (rollout, {**info, "run_id": run_id, "iteration": key[1],
                                                      "learner": rollout.name})
            self._rollouts_changed.put(True)
        self._wake.set()

    def _client_joined(self, change: int) -> None:
        with self._gate_lock:
            self._subscriptions = max(0, self._subscriptions + change)
        if change > 0:
            self._joined.set()
            self._static_due.set()
        self._wake.set()

    # ------------------------------------------------------------------ client publish (SDK threads)
    def _warn(self, kind: str, text: str) -> None:
        with self._gate_lock:
            line = self.gate(kind, text)
        if line is not None:
            self.log("warning", line)

    def _client_advertise(self, client_id: int, channel) -> None:
        if not self.client_publish:
            return
        problem = channel_problem(channel.topic, channel.encoding, channel.schema_name, self.teleop_topic)
        if problem is not None:
            self._warn("advertise", f"client {client_id}: channel ignored: {problem}")
            return
        self._accepted.add((client_id, channel.id))
        self.log("info", f"client {client_id} publishes velocity commands on {channel.topic} "
                         f"({channel.schema_name}, {channel.encoding})")

    def _client_unadvertise(self, client_id: int, channel_id: int) -> None:
        key = (client_id, channel_id)
        if key not in self._accepted:
            return
        self._accepted.discard(key)
        if self._last_commander == key:
            self._last_commander = None
            self._command(0.0, 0.0)
            self.log("info", f"client {client_id} stopped publishing (unadvertised or disconnected): robot stopped, "
                             "the episode goes on")

    def _client_message(self, client_id: int, channel_id: int, data: bytes) -> None:
        key = (client_id, channel_id)
        if key not in self._accepted:
            return
        self._last_commander = key
        try:
            lx, ly, lz, ax, ay, az = parse_twist(data)
        except ValueError as exc:
            self._warn("malformed", f"client {client_id}: bad message on {self.teleop_topic}: {exc}; robot stopped")
            self._command(0.0, 0.0)
            return
        verdict = self.guard.check(lx, az, (ly, lz, ax, ay))
        if verdict.problem == REJECTED:
            self._warn(REJECTED, f"client {client_id} on {self.teleop_topic}: {verdict.detail}")
        elif verdict.problem == CLAMPED:
            self._warn(CLAMPED, f"client {client_id} on {self.teleop_topic}: {verdict.detail}")
        self._command(verdict.linear, verdict.angular)

    def _command(self, linear: float, angular: float) -> None:
        self.command_in_force = (linear, angular)
        self.forwarder.submit(linear, angular)

    # ------------------------------------------------------------------ the sender thread
    def _send_loop(self) -> None:
        pacer = Pacer(self.scene_rate_hz)
        static_at = 0.0
        while not self._stopping.is_set():
            self._wake.wait(pacer.wait_s() if self._subscriptions else None)  # nobody watching: no pacing at all
            self._wake.clear()
            if self._stopping.is_set():
                break
            try:
                now = time.monotonic()
                if self._joined.is_set():
                    self._joined.clear()
                    self._send_latest()
                if self._static_due.is_set() or now - static_at >= self.static_period_s:
                    self._static_due.clear()
                    static_at = now
                    self._send_static()
                self._send_changes()
                if pacer.due():
                    self._send_frame()
            except Exception as exc:  # never let one bad value end the view
                self._warn("send", f"live view frame failed: {type(exc).__name__}: {' '.join(str(exc).split())}")

    def _send_static(self) -> None:
        ns = time.time_ns()
        if self.ch_scene.has_sinks():
            self.ch_scene.log(self.builder.field(ns), log_time=ns)
            task = self.task.peek()
            if task is not None:
                self.ch_scene.log(self.builder.starts(ns, task["robot_starts"], task["ball_starts"]), log_time=ns)
            self._send_paths(ns)

    def _send_latest(self) -> None:
        """The latest ω, status and rollouts again, for a client that just subscribed (no latching in the
        WebSocket protocol); the next _send_changes sends them."""
        self.omega.again()
        self.status.again()
        if self._rollout_key is not None:
            self._rollouts_changed.put(True)

    def _send_paths(self, ns: int, stale: Sequence[str] = ()) -> None:
        with self._rollout_lock:
            rollouts = [r for r, _ in self._rollouts.values()]
        self.ch_scene.log(self.builder.paths(ns, rollouts, self.expert.peek(), stale), log_time=ns)

    def _send_changes(self) -> None:
        ns = time.time_ns()
        omega = self.omega.take()
        if omega is not None and (self.ch_image.has_sinks() or self.ch_omega.has_sinks()):
            self._send_omega(ns, *omega)
        status = self.status.take()
        if status is not None and self.ch_run.has_sinks():
            self.ch_run.log(_finite(dict(status)), log_time=ns)
        for record in self.iterations.drain():
            if self.ch_iterations.has_sinks():
                self.ch_iterations.log(_finite(record), log_time=ns)
        if self._rollouts_changed.take() is not None:
            with self._rollout_lock:
                infos = [info for _, info in self._rollouts.values()]
                count = len(self._rollouts)
            if self.ch_rollouts.has_sinks():
                for info in infos:
                    self.ch_rollouts.log(_finite(info), log_time=ns)
            if self.ch_scene.has_sinks():
                stale = [f"rollout/{k}" for k in range(count, self._shown_rollouts)]
                stale += [f"{s}/ghost" for s in stale]
                self._send_paths(ns, stale)
                self._shown_rollouts = count

    def _send_omega(self, ns: int, dims, data) -> None:
        try:
            grid = grid_of_layout(dims, data)
        except ValueError as exc:
            self._warn("omega", f"ω not shown: {exc}")
            return
        img = omega_image(grid, self.cell_px)
        if self.ch_image.has_sinks():
            self.ch_image.log(RawImage(timestamp=timestamp(ns), frame_id="omega", width=img.width, height=img.height,
                                       encoding="rgb8", step=3 * img.width, data=img.rgb), log_time=ns)
        if self.ch_omega.has_sinks():
            self.ch_omega.log(_finite(image_key(grid, img, self.cell_px)), log_time=ns)

    def caption(self) -> str:
        return caption_text(self.status.peek(), self._episode, self._event)

    def _send_frame(self) -> None:
        scene, tf = self.ch_scene.has_sinks(), self.ch_tf.has_sinks()
        sim = self.ch_sim.has_sinks()
        if not (scene or tf or sim):
            return
        ns = time.time_ns()
        robot, ball = self._newest(self.robot), self._newest(self.ball)
        if tf and robot is not None:
            self.ch_tf.log(self.builder.transforms(ns, robot), log_time=ns)
        if scene:
            self.ch_scene.log(self.builder.bodies(ns, robot, ball, self.caption()), log_time=ns)
            with self._rollout_lock:
                rollouts = [r for r, _ in self._rollouts.values()]
                t0 = self._rollouts_t0
            if rollouts:
                task = self.task.peek()
                period = float(task.get("control_period_s") or 0.0) if task else 0.0
                period = period if period > 0 else self.config.control_period
                step = int((time.monotonic() - t0) / period)
                self.ch_scene.log(self.builder.ghosts(ns, rollouts, step), log_time=ns)
        if sim:
            v, w = self.command_in_force
            self.ch_sim.log(_finite({
                "episode": self._episode, "event": self._event, "sim_time_s": self._sim_ns * 1e-9,
                "robot": None if robot is None else dict(zip(("x", "y", "theta"), robot)),
                "ball": None if ball is None else dict(zip(("x", "y"), ball)),
                "client_command": {"linear": v, "angular": w}}), log_time=ns)
        self.frames_sent += 1

    @staticmethod
    def _newest(slot: Latest):
        """The slot's newest value, taken (so values put between two frames count as dropped)."""
        value = slot.take()
        return slot.peek() if value is None else value

    # ------------------------------------------------------------------ statistics
    def stats(self) -> dict:
        return {"frames_sent": self.frames_sent, "poses_dropped": self.robot.dropped + self.ball.dropped,
                "omega_dropped": self.omega.dropped, "status_dropped": self.status.dropped,
                "commands_forwarded": self.forwarder.sent if self.forwarder is not None else 0,
                "warnings": dict(self.gate.counts)}


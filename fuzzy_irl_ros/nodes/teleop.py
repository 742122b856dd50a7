"""teleop: drive the simulator's robot from a terminal, episode by episode, for demonstrations by a person.

Run it in a terminal (it reads keys in raw mode and restores the terminal on every way out: q, Ctrl-C,
SIGINT, SIGTERM, end of input), with the simulator in real-time mode::

    fuzzy-irl simulator --ros-args -p mode:=realtime
    fuzzy-irl teleop

Keys (:mod:`fuzzy_irl_ros.teleop.keys`): w / ↑ faster, s / ↓ slower or backward, a / ← left, d / → right
(one speed step each), space stop, n a new episode from a fresh random start, c one from the next chosen
start (parameter ``starts``), e end the episode, h help, q quit. What the keys do, the episodes and the
key-flood limit: :mod:`fuzzy_irl_ros.teleop.session`; the guard: :mod:`fuzzy_irl_ros.teleop.guard`.

Topics and services (relative names)
------------------------------------
published   ``cmd_vel``         geometry_msgs/Twist at ``publish_rate_hz`` while driving; one stop when not
client      ``soccer/reset``    fuzzy_irl_ros_msgs/srv/ResetWorld: each new episode (the simulator publishes
                                the episode markers the coordinator splits recordings by; its answer names the
                                episode). Nothing is subscribed: a subscriber of the episode markers started
                                before the recorder can make it record them without their transient-local QoS.

Record the episodes with the recorder (``soccer/robot_pose``, ``soccer/ball_pose``, ``soccer/episode``,
``soccer/episode_start``, ...), replay the bag with ``expert_player`` and the coordinator learns from it.

Parameters: ``PARAMS`` below; ``config/teleop.yaml`` lists the defaults.
"""

from __future__ import annotations

import os
import queue
import secrets
import sys

from fuzzy_irl_ros_msgs.srv import ResetWorld
from geometry_msgs.msg import Twist
from rclpy.node import Node

from ..envs.soccer import SoccerConfig
from ..teleop.guard import CommandGuard, CommandLimits, WarningGate
from ..teleop.keys import help_text
from ..teleop.session import Phase, Quit, Reset, Say, TeleopSession, Warn
from ..teleop.starts import START_FIELDS, parse_starts
from ..teleop.terminal import KeyReader, RawTerminal
from . import interfaces as ifc
from ._node_main import FinishMixin, NodeStartupError, run_node, wall_timer
from .params import Param, declare_params
from .services import RetryingCall, new_request_id

#: robot at (-0.5, 0) facing +x, the ball at the centre spot: the simulator's world at start-up
DEFAULT_START = (-0.5, 0.0, 0.0, 0.0, 0.0)
PARAMS = (
    Param("linear_step", 0.05, "linear speed change per key (m/s)", low=0.0, high=10.0, low_open=True, read_only=True),
    Param("angular_step", 0.5, "angular speed change per key (rad/s)", low=0.0, high=100.0, low_open=True,
          read_only=True),
    Param("max_linear", 0.5, "|linear.x| is clamped to this (m/s)", low=0.0, high=10.0, low_open=True, read_only=True),
    Param("max_angular", 4.0, "|angular.z| is clamped to this (rad/s)", low=0.0, high=100.0, low_open=True,
          read_only=True),
    Param("publish_rate_hz", 20.0, "cmd_vel messages per second while driving (keep it above 1/cmd_timeout_s of the "
          "simulator)", low=1.0, high=1000.0, read_only=True),
    Param("starts", list(DEFAULT_START), f"chosen starts for key c, {len(START_FIELDS)} numbers each: "
          f"{', '.join(START_FIELDS)} (field frame, m and rad), used in turn (default: the simulator's world at "
          "start-up, the ball straight ahead)", array_of=float, read_only=True),
    Param("seed", -1, "seed of the random starts of key n (-1: a fresh one, logged)", low=-1, high=2**31 - 1,
          read_only=True),
    Param("key_rate_hz", 30.0, "keys per second beyond which keys are dropped (stop, end and quit never are)",
          low=1.0, high=10000.0, read_only=True),
    Param("key_burst", 30, "keys accepted at once before key_rate_hz applies", low=1, high=100000, read_only=True),
    Param("reset_timeout_s", 5.0, "wait this long for the simulator's answer to a reset", low=0.1, high=600.0,
          read_only=True),
    Param("warn_period_s", 10.0, "one warning per kind of bad input per this period", low=0.1, high=3600.0,
          read_only=True),
    Param("config", "", "soccer world YAML (the field the starts must lie in); empty = the packaged "
          "config/soccer.yaml", read_only=True),
)


class TeleopNode(FinishMixin, Node):
    NODE_NAME = "teleop"

    def __init__(self):
        # no /rosout: the closing summary is logged after a signal has shut the context down
        super().__init__(self.NODE_NAME, enable_rosout=False)
        p = self.params = declare_params(self, PARAMS)
        fd = sys.stdin.fileno()
        if not os.isatty(fd):
            raise NodeStartupError("teleop: standard input is not a terminal (run it in a terminal: it reads keys)")
        try:
            config = SoccerConfig.from_yaml(p.config or None)
            starts = parse_starts(p.starts, config)
        except (OSError, ValueError, TypeError) as exc:
            raise NodeStartupError(f"teleop: {exc}") from None
        seed = int(p.seed) if p.seed >= 0 else secrets.randbits(31)
        self.session = TeleopSession(
            CommandGuard(CommandLimits(p.max_linear, p.max_angular)), p.linear_step, p.angular_step, starts, seed=seed,
            key_rate=p.key_rate_hz, key_burst=p.key_burst, gate=WarningGate(p.warn_period_s))
        self.pub_cmd = self.create_publisher(Twist, ifc.CMD_VEL, 10)
        self.reset_cli = self.create_client(ResetWorld, ifc.RESET_SERVICE)
        self._keys: queue.SimpleQueue = queue.SimpleQueue()
        self._key_gc = self.create_guard_condition(self._on_key_event)
        self._reset_call = None  # the ResetWorld call in progress (services.RetryingCall)
        self._was_driving = False
        wall_timer(self, 1.0 / p.publish_rate_hz, self._on_publish)
        wall_timer(self, 0.1, self._check_reset)
        self.terminal = RawTerminal(fd)
        self.terminal.enter()
        self.reader = KeyReader(fd, self._from_reader, on_eof=self._from_reader_eof)
        self.reader.start()
        self._say(f"teleop: drive the robot on {self.resolve_topic_name(ifc.CMD_VEL)} (random starts from seed "
                  f"{seed}, {len(starts)} chosen start(s)); keys:\n{help_text()}")

    # ------------------------------------------------------------------ keys (reader thread → executor)
    def _from_reader(self, names) -> None:
        self._keys.put(list(names))
        self._key_gc.trigger()

    def _from_reader_eof(self) -> None:
        self._keys.put(None)
        self._key_gc.trigger()

    def _on_key_event(self) -> None:
        while True:
            try:
                names = self._keys.get_nowait()
            except queue.Empty:
                return
            if names is None:
                self.get_logger().info("end of input: quitting")
                self._carry_out([Quit()])
                return
            self._carry_out(self.session.keys(names))

    def _carry_out(self, effects) -> None:
        for e in effects:
            if isinstance(e, Say):
                self._say(e.text)
            elif isinstance(e, Warn):
                self.get_logger().warning(e.text)
            elif isinstance(e, Reset):
                self._reset(e)
            elif isinstance(e, Quit):
                self._publish(0.0, 0.0)
                self.finish(0)
        self._on_publish()  # a changed command goes out at once

    def _say(self, text: str) -> None:
        sys.stdout.write(text.replace("\n", "\r\n") + "\r\n")
        sys.stdout.flush()

    # ------------------------------------------------------------------ episodes
    def _reset(self, e: Reset) -> None:
        """Ask for the reset once the service is there, again every second until it answers (a repeat carries the
        same request id, so the simulator answers it without a second reset), or give up after reset_timeout_s."""
        req = ResetWorld.Request(request_id=new_request_id())
        if e.start is None:
            req.randomize, req.seed = True, int(e.seed)
        else:
            (req.robot.x, req.robot.y, req.robot.theta), (req.ball.x, req.ball.y) = e.start
        self._reset_call = RetryingCall(self.reset_cli, req, retry_s=1.0, timeout_s=self.params.reset_timeout_s)
        self._check_reset()

    def _check_reset(self) -> None:
        call = self._reset_call
        if call is None:
            return
        first = call.attempts == 0
        if not call.poll():
            if first and call.attempts and self.pub_cmd.get_subscription_count() == 0:
                self.get_logger().warning(f"nobody subscribes to {self.resolve_topic_name(ifc.CMD_VEL)}: start the "
                                          "simulator with -p mode:=realtime to drive it")
            return
        self._reset_call = None
        if call.response is not None:
            self._carry_out(self.session.reset_done(bool(call.response.success), call.response.message))
            return
        service = self.resolve_service_name(ifc.RESET_SERVICE)
        why = (f"service {service} not found (is the simulator running?)" if call.attempts == 0
               else f"no answer from {service}")
        self._carry_out(self.session.reset_done(False, f"{why} within {self.params.reset_timeout_s:g} s"))

    # ------------------------------------------------------------------ commands
    def _publish(self, linear: float, angular: float) -> None:
        msg = Twist()
        msg.linear.x, msg.angular.z = float(linear), float(angular)
        self.pub_cmd.publish(msg)

    def _on_publish(self) -> None:
        """The held command while driving; one stop when driving ends (then nothing, so other drivers can drive)."""
        driving = self.session.phase is Phase.DRIVING
        if driving or self._was_driving:
            self._publish(*self.session.command())
        self._was_driving = driving

    def close(self) -> None:
        self.reader.stop()
        if self._was_driving and self.context.ok():
            self._publish(0.0, 0.0)
        self.reader.join(timeout=1.0)
        self.terminal.restore()
        s = self.session
        self.get_logger().info(f"teleop: {s.episodes_started} episode(s) started, {s.dropped_keys} key(s) dropped "
                               "in floods; terminal restored")


def main(args=None):
    return run_node(TeleopNode, args)


if __name__ == "__main__":
    sys.exit(main())

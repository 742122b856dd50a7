"""expert: the scripted soccer expert (fuzzy_irl_ros.envs.soccer.expert) driving the simulator.

``mode: lockstep`` -- the discrete :class:`SoccerExpert`: for every pose pair + terminal the
simulator publishes (see the lockstep protocol in :mod:`fuzzy_irl_ros.nodes.simulator`) it
publishes the next action on ``/soccer/action`` (std_msgs/UInt8).

``mode: realtime`` -- the continuous :class:`SoccerVelocityExpert`: for every pose pair
(robot and ball matched by stamp) it publishes a ``/cmd_vel`` Twist.

Runs ``episodes`` episodes; episode ``i`` (0-based) starts with ``/soccer/reset``
(randomize, seed ``seed + i``, i.e. ``SoccerWorld.sample_start`` with
``np.random.default_rng(seed + i)``) and ends when the simulator reports the episode
terminal (goal, ball out/lodged, robot out) or after ``max_steps`` control periods
(0 = the config's ``max_steps``). Then logs ``expert: N episodes, G goals`` and exits 0.

Parameters: see ``config/expert.yaml``.
"""

from __future__ import annotations

import time

from rclpy.node import Node

from ..envs.soccer import SoccerConfig
from ..envs.soccer.expert import SoccerExpert, SoccerVelocityExpert
from . import interfaces as ifc
from ._node_main import FinishMixin, NodeStartupError, run_node, wall_timer
from .params import Param, declare_params
from .services import RetryingCall, new_request_id

PARAMS = (
    Param("mode", "lockstep", "lockstep: discrete actions on /soccer/action; realtime: /cmd_vel Twist",
          choices=("lockstep", "realtime"), read_only=True),
    Param("episodes", 10, "number of episodes to run", low=1, high=1_000_000, read_only=True),
    Param("seed", 0, "episode i starts from reset seed seed+i", low=0, high=2**31 - 1, read_only=True),
    Param("max_steps", 0, "episode cap in control periods of the config (0 = config max_steps)", low=0,
          high=1_000_000, read_only=True),
    Param("config", "", "soccer world YAML (SoccerConfig); empty = packaged config/soccer.yaml", read_only=True),
    Param("start_delay_s", 1.0, "wait this long after the simulator is found (lets recorders subscribe)",
          low=0.0, high=600.0, read_only=True),
    Param("wait_timeout_s", 30.0, "give up (exit 1) if the simulator's reset service is not found, or does not "
          "answer a reset (sent again every second), within this time", low=0.1, high=3600.0, read_only=True),
)


class ExpertNode(FinishMixin, Node):
    NODE_NAME = "expert"

    def __init__(self):
        super().__init__(self.NODE_NAME)
        p = declare_params(self, PARAMS)
        self.mode = p["mode"]
        try:
            self.config = SoccerConfig.from_yaml(p["config"] or None)
        except (OSError, ValueError, TypeError) as exc:
            raise NodeStartupError(f"expert: bad soccer config: {exc}") from None
        self.episodes, self.seed = p["episodes"], p["seed"]
        self.max_steps = p["max_steps"] or self.config.max_steps
        self.start_delay_s, self.wait_timeout_s = p["start_delay_s"], p["wait_timeout_s"]
        self.policy = SoccerExpert(self.config) if self.mode == "lockstep" else SoccerVelocityExpert(self.config)

        from geometry_msgs.msg import PoseStamped, Twist
        from std_msgs.msg import Bool, Header, String, UInt8

        from fuzzy_irl_ros_msgs.srv import ResetWorld

        self._UInt8, self._Twist, self._ResetWorld = UInt8, Twist, ResetWorld
        self.reset_client = self.create_client(ResetWorld, ifc.RESET_SERVICE)
        if self.mode == "lockstep":
            self.pub_cmd = self.create_publisher(UInt8, ifc.ACTION, ifc.RELIABLE_STREAM)
        else:
            self.pub_cmd = self.create_publisher(Twist, ifc.CMD_VEL, 10)
        self.create_subscription(PoseStamped, ifc.ROBOT_POSE, self._on_robot, ifc.RELIABLE_STREAM)
        self.create_subscription(PoseStamped, ifc.BALL_POSE, self._on_ball, ifc.RELIABLE_STREAM)
        self.create_subscription(Bool, ifc.TERMINAL, self._on_terminal, ifc.RELIABLE_STREAM)
        self.create_subscription(String, ifc.EVENT, self._on_event, ifc.RELIABLE_STREAM)
        self.create_subscription(Header, ifc.EPISODE_START, self._on_episode_start, ifc.LATCHED)

        self.robots, self.balls, self.terminals = [], [], []  # lockstep queues (paired by count)
        self.rt_robot, self.rt_ball = {}, {}  # realtime: stamp -> pose
        self.state = "waiting"  # waiting -> delay -> resetting -> running -> ending -> ...
        self.t0 = time.monotonic()
        self.found_at = None
        self.index = -1  # current episode (0-based)
        self.steps = 0
        self.goals = 0
        self.events = []  # reasons of the current episode end
        self.episode_start_ns = None
        self.last_stamp_ns = 0
        self.reset_floor_ns = 0
        self.end_wait_since = None
        self.results = []
        wall_timer(self, 0.05, self._on_timer)
        self.get_logger().info(f"mode={self.mode} episodes={self.episodes} seed={self.seed} max_steps={self.max_steps}")

    # ------------------------------------------------------------ episode flow
    def _on_timer(self) -> None:
        now = time.monotonic()
        if self.state == "waiting":
            if self.reset_client.service_is_ready() and self.count_publishers(ifc.TERMINAL) > 0:
                self.found_at = now
                self.state = "delay"
            elif now - self.t0 > self.wait_timeout_s:
                self.get_logger().error(f"simulator not found: no {ifc.RESET_SERVICE} service within {self.wait_timeout_s} s")
                self.finish(1)
        elif self.state == "delay" and now - self.found_at >= self.start_delay_s:
            self._next_episode()
        elif self.state == "resetting" and self._reset_call.poll():
            self._on_reset_done(self._reset_call.response)
        elif self.state == "ending":
            # terminal seen: wait (briefly) for the /soccer/event reason, then next episode
            if self.events or now - self.end_wait_since > 1.0:
                self._end_episode()

    def _next_episode(self) -> None:
        self.index += 1
        if self.index >= self.episodes:
            self._done()
            return
        self.policy.reset()
        self.steps = 0
        self.events = []
        self.robots.clear(), self.balls.clear(), self.terminals.clear()
        self.reset_floor_ns = self.last_stamp_ns
        self.episode_start_ns = None
        req = self._ResetWorld.Request()
        req.randomize = True
        req.seed = int(self.seed + self.index)
        req.request_id = new_request_id()  # a repeat of this reset (its answer lost) is not a second reset
        self.state = "resetting"
        self._reset_call = RetryingCall(self.reset_client, req, retry_s=1.0, timeout_s=self.wait_timeout_s)
        self._reset_call.poll()

    def _on_reset_done(self, res) -> None:
        if res is None or not res.success:
            why = res.message if res is not None else (f"no answer from {self.resolve_service_name(ifc.RESET_SERVICE)}"
                                                       f" to {self._reset_call.attempts} requests within "
                                                       f"{self.wait_timeout_s:g} s")
            self.get_logger().error(f"reset failed: {why}")
            self.finish(1)
            return
        if self.state == "resetting":
            self.state = "running"
            self._pump()

    def _begin_end(self) -> None:
        self.state = "ending"
        self.end_wait_since = time.monotonic()
        if self.mode == "realtime":
            self.pub_cmd.publish(self._Twist())

    def _end_episode(self) -> None:
        reason = self.events[0] if self.events else ("truncated" if self.steps >= self.max_steps else "?")
        self.goals += reason == "goal"
        self.results.append(reason)
        self.get_logger().info(
            f"episode {self.index + 1}/{self.episodes} (seed {self.seed + self.index}): {reason} after {self.steps} steps")
        self._next_episode()

    def _done(self) -> None:
        self.get_logger().info(f"expert: {self.episodes} episodes, {self.goals} goals")
        self.finish(0)

    # ------------------------------------------------------------ messages
    def _on_robot(self, msg) -> None:
        if self.mode == "lockstep":
            self.robots.append(msg)
            self._pump()
        else:
            self.rt_robot[ifc.stamp_ns(msg.header.stamp)] = msg
            self._pump_rt(ifc.stamp_ns(msg.header.stamp))

    def _on_ball(self, msg) -> None:
        if self.mode == "lockstep":
            self.balls.append(msg)
            self._pump()
        else:
            self.rt_ball[ifc.stamp_ns(msg.header.stamp)] = msg
            self._pump_rt(ifc.stamp_ns(msg.header.stamp))

    def _on_terminal(self, msg) -> None:
        if self.mode == "lockstep":
            self.terminals.append(bool(msg.data))
            self._pump()

    def _on_event(self, msg) -> None:
        if self.state in ("running", "ending"):
            self.events.append(msg.data)

    def _on_episode_start(self, msg) -> None:
        ns = ifc.stamp_ns(msg.stamp)
        if ns > self.reset_floor_ns:
            self.episode_start_ns = ns

    def _pump(self) -> None:
        """Lockstep: one (robot, ball, terminal) triple per reset/action, paired by count."""
        # the start triple may arrive before the reset response: keep it queued until then
        while self.state == "running" and self.robots and self.balls and self.terminals:
            robot, ball, term = self.robots.pop(0), self.balls.pop(0), self.terminals.pop(0)
            if robot.header.stamp != ball.header.stamp:
                self.get_logger().error("lockstep pairing broken: robot and ball stamps differ")
                self.finish(1)
                return
            self.last_stamp_ns = ifc.stamp_ns(robot.header.stamp)
            if term or self.steps >= self.max_steps:
                self._begin_end()
                return
            x, y, yaw = ifc.pose_xy_yaw(robot)
            bx, by, _ = ifc.pose_xy_yaw(ball)
            action = self.policy.act((x, y, yaw % (2 * 3.141592653589793)), (bx, by))
            self.steps += 1
            self.pub_cmd.publish(self._UInt8(data=int(action)))

    def _pump_rt(self, ns: int) -> None:
        robot, ball = self.rt_robot.get(ns), self.rt_ball.get(ns)
        if robot is None or ball is None:
            return
        del self.rt_robot[ns], self.rt_ball[ns]
        for d in (self.rt_robot, self.rt_ball):  # drop unmatched stale halves
            for k in [k for k in d if k < ns]:
                del d[k]
        self.last_stamp_ns = max(self.last_stamp_ns, ns)
        if self.state != "running" or self.episode_start_ns is None or ns < self.episode_start_ns:
            return
        elapsed = (ns - self.episode_start_ns) * 1e-9
        self.steps = int(elapsed / self.config.control_period + 1e-9)
        if self.events or self.steps >= self.max_steps:
            self._begin_end()
            return
        x, y, yaw = ifc.pose_xy_yaw(robot)
        bx, by, _ = ifc.pose_xy_yaw(ball)
        v, w = self.policy.act((x, y, yaw), (bx, by))
        cmd = self._Twist()
        cmd.linear.x, cmd.angular.z = float(v), float(w)
        self.pub_cmd.publish(cmd)


def main(args=None):
    return run_node(ExpertNode, args)


if __name__ == "__main__":
    import sys

    sys.exit(main())

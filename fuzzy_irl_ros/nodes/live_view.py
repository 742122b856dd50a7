"""live_view: watch a run live in the Foxglove app, and drive the robot from its Teleop panel.

Serves the Foxglove WebSocket protocol (Foxglove SDK) on ``host``:``port``; open
``ws://localhost:8765`` in the Foxglove app (desktop or web) with ``config/foxglove_layout.json``.
What it serves, how it paces and drops frames, and how client commands are judged:
:mod:`fuzzy_irl_ros.liveview.server`; the Foxglove topics: :mod:`fuzzy_irl_ros.liveview.channels`.

Topics (relative names: ``--ros-args -r __ns:=/robot1`` follows that graph)
---------------------------------------------------------------------------
subscribed
  ``soccer/robot_pose``, ``soccer/ball_pose``  PoseStamped (best effort, depth 1: the newest is all it needs)
  ``soccer/episode`` (UInt32, latched), ``soccer/event`` (String)          the episode and its last event
  ``irl/status``   IrlStatus (latched)           phase, run id, iteration, ‖Δμ‖, dissimilarity
  ``irl/reward_weights``  Float64MultiArray (latched), ω with one layout dim per grid dimension
  ``irl/task``     IrlTask (latched)              the demonstration starts and the control period
  ``irl/learner_feature_expectations``  FeatureExpectation (latched): each learner's first greedy rollout
  ``irl/expert_feature_expectations``   FeatureExpectation (latched): the first demonstration's path
published
  ``cmd_vel``      geometry_msgs/Twist: the Teleop panel's commands (client publish), guarded and at most
                   ``cmd_rate_hz``; a stop when the commanding client goes away

The callbacks only hand the newest values over (constant time); the server's own threads do the rest,
so a slow or absent client never holds up the graph.

Parameters: ``PARAMS`` below; ``config/live_view.yaml`` lists the defaults.
"""

from __future__ import annotations

import math
import time

from fuzzy_irl_ros_msgs.msg import FeatureExpectation, IrlStatus, IrlTask
from geometry_msgs.msg import PoseStamped, Twist
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64MultiArray, String, UInt32

from ..envs.soccer import SoccerConfig
from ..liveview import channels as ch
from ..liveview.scene import Rollout
from ..liveview.server import LiveView, LiveViewError
from ..teleop.guard import CommandGuard, CommandLimits
from . import interfaces as ifc
from ._node_main import FinishMixin, NodeStartupError, run_node
from .params import Param, declare_params

PARAMS = (
    Param("host", "127.0.0.1", "address the WebSocket server binds (0.0.0.0: every interface)", read_only=True),
    Param("port", 8765, "WebSocket port (0: any free port, logged)", low=0, high=65535, read_only=True),
    Param("scene_rate_hz", 20.0, "scene frames per second, from the newest poses (frames in between are dropped)",
          low=1.0, high=60.0, read_only=True),
    Param("static_period_s", 1.0, "the field, starts and paths are sent again this often (and when a client "
          "subscribes)", low=0.1, high=60.0, read_only=True),
    Param("image_cell_px", 8, "pixels per ω cell in the ω image", low=1, high=64, read_only=True),
    Param("client_publish", True, "accept velocity commands from the Foxglove Teleop panel (clientPublish)",
          read_only=True),
    Param("teleop_topic", ch.TELEOP, "the Foxglove topic the Teleop panel publishes on (the shipped layout: "
          f"{ch.TELEOP}); its messages go out on the ROS topic cmd_vel", read_only=True),
    Param("max_linear", 0.5, "commands are clamped to |linear.x| <= this (m/s)", low=0.0, high=10.0, low_open=True,
          read_only=True),
    Param("max_angular", 4.0, "commands are clamped to |angular.z| <= this (rad/s)", low=0.0, high=100.0,
          low_open=True, read_only=True),
    Param("cmd_rate_hz", 50.0, "at most this many cmd_vel messages per second (the newest command wins)",
          low=1.0, high=1000.0, read_only=True),
    Param("warn_period_s", 10.0, "one warning per kind of bad client input per this period", low=0.1, high=3600.0,
          read_only=True),
    Param("config", "", "soccer world YAML (the field's geometry); empty = the packaged config/soccer.yaml",
          read_only=True),
)
#: the largest ω or path the view draws (a learner's path is a few hundred steps; ω a few thousand cells)
MAX_DRAWN_VALUES = 100_000
#: poses farther than this from the field's centre (m) are not drawn (finite, but no field is that large)
MAX_DRAWN_M = 1e4
MIN_PERIOD_S, MAX_PERIOD_S = 1e-4, 60.0  # a control period the rollouts' replay can step by


def drawable(values) -> bool:
    """Finite values within ±MAX_DRAWN_M (positions in m; an angle that large is no heading either)."""
    return all(math.isfinite(v) and abs(v) <= MAX_DRAWN_M for v in values)


def path_problem(m) -> str | None:
    """Why a FeatureExpectation's paths (trajectory_xy, ball_xy: flattened (x, y) pairs) cannot be drawn, or None."""
    for name in ("trajectory_xy", "ball_xy"):
        xy = getattr(m, name)
        if len(xy) % 2 or len(xy) > MAX_DRAWN_VALUES or not drawable(xy):
            return (f"{name} ({len(xy)} values) is not up to {MAX_DRAWN_VALUES // 2} (x, y) pairs, finite and on "
                    "scale")
    return None


#: the newest pose is all the view needs: best effort, so the simulator never repairs a sample for it
POSE_QOS = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.BEST_EFFORT)


class LiveViewNode(FinishMixin, Node):
    NODE_NAME = "live_view"

    def __init__(self):
        # no /rosout: the closing summary is logged after a signal has shut the context down
        super().__init__(self.NODE_NAME, enable_rosout=False)
        p = self.params = declare_params(self, PARAMS)
        try:
            config = SoccerConfig.from_yaml(p.config or None)
        except (OSError, ValueError, TypeError) as exc:
            raise NodeStartupError(f"live_view: bad soccer config: {exc}") from None
        self.pub_cmd = self.create_publisher(Twist, ifc.CMD_VEL, 10)
        ns = self.get_namespace()
        self.view = LiveView(
            config, host=p.host, port=p.port, name=f"fuzzy_irl_ros live_view {ns}",
            scene_rate_hz=p.scene_rate_hz, static_period_s=p.static_period_s, cell_px=p.image_cell_px,
            guard=CommandGuard(CommandLimits(p.max_linear, p.max_angular)) if p.client_publish else None,
            on_command=self._publish_cmd if p.client_publish else None, cmd_rate_hz=p.cmd_rate_hz,
            teleop_topic=p.teleop_topic, warn_period_s=p.warn_period_s, log=self._log)
        try:
            port = self.view.start()
        except LiveViewError as exc:
            raise NodeStartupError(f"live_view: {exc}") from None
        v = self.view
        self.create_subscription(PoseStamped, ifc.ROBOT_POSE, self._on_robot, POSE_QOS)
        self.create_subscription(PoseStamped, ifc.BALL_POSE, self._on_ball, POSE_QOS)
        self.create_subscription(UInt32, ifc.EPISODE, lambda m: v.set_episode(m.data), ifc.LATCHED)
        self.create_subscription(String, ifc.EVENT, lambda m: v.set_event(m.data), ifc.RELIABLE_STREAM)
        self.create_subscription(IrlStatus, ifc.STATUS, self._on_status, ifc.LATCHED)
        self.create_subscription(Float64MultiArray, ifc.REWARD_WEIGHTS, self._on_omega, ifc.LATCHED)
        self.create_subscription(IrlTask, ifc.IRL_TASK, self._on_task, ifc.LATCHED)
        self.create_subscription(FeatureExpectation, ifc.LEARNER_MU, self._on_learner, ifc.LATCHED_STREAM)
        self.create_subscription(FeatureExpectation, ifc.EXPERT_MU, self._on_expert, ifc.LATCHED)
        self._t0, self._cpu0 = time.monotonic(), time.process_time()  # (the running cost, start-up excluded)
        self.get_logger().info(
            f"serving ws://{p.host}:{port} (Foxglove WebSocket; open it in the Foxglove app with "
            f"config/foxglove_layout.json); following the graph in namespace {ns}; client publish "
            f"{'on ' + p.teleop_topic + ' -> ' + self.resolve_topic_name(ifc.CMD_VEL) if p.client_publish else 'off'}")

    # ------------------------------------------------------------------ callbacks (constant time)
    # A value the view cannot draw (NaN/inf or off-scale poses, a path that is not (x, y) pairs, a control period that
    # is no time, ω without values) is not handed over: it would fail every frame until the next good one. Each kind
    # is warned about once per warn_period_s (the view's gate).
    def _refuse(self, kind: str, topic: str, why: str) -> None:
        self.view._warn(kind, f"ignoring {self.resolve_topic_name(topic)}: {why}; the view keeps what it had")

    def _on_robot(self, msg) -> None:
        pose = ifc.pose_xy_yaw(msg)
        if not drawable(pose):
            return self._refuse("robot pose", ifc.ROBOT_POSE, f"pose {pose} is not finite and on scale")
        self.view.set_robot(pose, ifc.stamp_ns(msg.header.stamp))

    def _on_ball(self, msg) -> None:
        xy = (msg.pose.position.x, msg.pose.position.y)
        if not drawable(xy):
            return self._refuse("ball pose", ifc.BALL_POSE, f"position {xy} is not finite and on scale")
        self.view.set_ball(xy, ifc.stamp_ns(msg.header.stamp))

    def _on_status(self, m) -> None:
        self.view.set_status({"run_id": m.run_id, "iteration": int(m.iteration), "method": m.method,
                              "delta_mu_norm": float(m.delta_mu_norm), "dissimilarity": float(m.dissimilarity),
                              "matched": bool(m.matched), "phase": m.phase})

    def _on_omega(self, m) -> None:
        if not len(m.data) or len(m.data) > MAX_DRAWN_VALUES:
            return self._refuse("omega", ifc.REWARD_WEIGHTS, f"{len(m.data)} values (1..{MAX_DRAWN_VALUES} are shown)")
        self.view.set_omega([(d.label, int(d.size), int(d.stride)) for d in m.layout.dim], m.data)

    def _on_task(self, m) -> None:
        starts = [(p.x, p.y, p.theta) for p in m.robot_starts], [(b.x, b.y) for b in m.ball_starts]
        if not (math.isfinite(m.control_period_s) and MIN_PERIOD_S <= m.control_period_s <= MAX_PERIOD_S):
            return self._refuse("task", ifc.IRL_TASK, f"control_period_s {m.control_period_s!r} is not in "
                                f"[{MIN_PERIOD_S:g}, {MAX_PERIOD_S:g}] s")
        if len(starts[0]) != len(starts[1]) or not all(drawable(v) for v in (*starts[0], *starts[1])):
            return self._refuse("task", ifc.IRL_TASK, f"{len(starts[0])} robot and {len(starts[1])} ball starts, "
                                "each finite and on scale, are needed")
        self.view.set_task({"run_id": m.run_id, "control_period_s": float(m.control_period_s),
                            "robot_starts": starts[0], "ball_starts": starts[1]})

    def _on_learner(self, m) -> None:
        why = path_problem(m)
        if why is not None:
            return self._refuse("learner path", ifc.LEARNER_MU, why)
        self.view.set_rollout(
            Rollout(m.learner or "learner", int(m.iteration), m.trajectory_xy, m.ball_xy), m.run_id,
            {"matched": bool(m.matched), "steps": list(m.rollout_steps), "touched": list(m.rollout_touched),
             "goal_steps": list(m.rollout_goal_steps)})

    def _on_expert(self, m) -> None:
        why = path_problem(m)
        if why is not None:
            return self._refuse("expert path", ifc.EXPERT_MU, why)
        self.view.set_expert(Rollout("expert", 0, m.trajectory_xy, m.ball_xy))

    # ------------------------------------------------------------------ from the server's threads
    def _publish_cmd(self, linear: float, angular: float) -> None:
        msg = Twist()
        msg.linear.x, msg.angular.z = float(linear), float(angular)
        self.pub_cmd.publish(msg)

    def _log(self, level: str, text: str) -> None:
        logger = self.get_logger()  # (rclpy ties a severity to each call site: one call per level)
        if level == "warning":
            logger.warning(text)
        elif level == "error":
            logger.error(text)
        else:
            logger.info(text)

    def close(self) -> None:
        self.view.stop()
        s = self.view.stats()
        wall = time.monotonic() - self._t0
        cpu = time.process_time() - self._cpu0
        self.get_logger().info(
            f"stopped: {s['frames_sent']} scene frames sent, {s['poses_dropped']} pose updates dropped between "
            f"frames, {s['commands_forwarded']} commands forwarded; {cpu:.2f} s CPU in {wall:.1f} s since start-up "
            f"({100.0 * cpu / max(wall, 1e-9):.1f} % of a core), {self._cpu0:.2f} s CPU for the start-up")


def main(args=None):
    return run_node(LiveViewNode, args)


if __name__ == "__main__":
    import sys

    sys.exit(main())

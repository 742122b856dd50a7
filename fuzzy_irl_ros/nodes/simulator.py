"""simulator: the pymunk soccer world (fuzzy_irl_ros.envs.soccer.SoccerWorld) on ROS 2.

Topics (names in :mod:`fuzzy_irl_ros.nodes.interfaces`)
-------------------------------------------------------
published
  ``/soccer/robot_pose``    geometry_msgs/PoseStamped, frame ``field``       RELIABLE_STREAM
  ``/soccer/ball_pose``     geometry_msgs/PoseStamped, frame ``field``       RELIABLE_STREAM
  ``/soccer/terminal``      std_msgs/Bool                                    RELIABLE_STREAM
  ``/soccer/event``         std_msgs/String (goal|ball_out|ball_lodged|robot_out)  RELIABLE_STREAM
  ``/soccer/episode``       std_msgs/UInt32 id of the episode starting now   LATCHED
  ``/soccer/episode_start`` std_msgs/Header, stamp = sim time of its first pose pair  LATCHED
  ``/clock``                rosgraph_msgs/Clock (simulated time)             reliable, keep_last 10
  ``/soccer/markers``       visualization_msgs/MarkerArray at ``marker_rate_hz``  LATCHED
subscribed
  ``/soccer/action``        std_msgs/UInt8: 0 forward, 1 backward, 2 rotate cw, 3 rotate ccw  RELIABLE_STREAM
  ``/cmd_vel``              geometry_msgs/Twist (realtime mode only: linear.x m/s, angular.z rad/s)
service
  ``/soccer/reset``         fuzzy_irl_ros_msgs/srv/ResetWorld

A *pose pair* is one robot_pose and one ball_pose with the same ``header.stamp`` (the sim
time), always followed by one ``/soccer/terminal``, published in this order:
``/clock``, robot_pose, ball_pose, terminal. Sim time never goes back and every pose pair
has a larger stamp than the previous one (a reset advances it by one control period).

Lockstep protocol (``mode: lockstep``)
--------------------------------------
1. Client calls ``/soccer/reset`` (randomize + seed, or given poses). Before the response is
   sent the simulator publishes ``/soccer/episode`` (id, counting from 1; 0 is the world at
   start-up), ``/soccer/episode_start`` and then the start pose pair + terminal(False).
   (At start-up, lockstep publishes only episode 0 and its episode_start, no pose pair: in
   lockstep every pose pair answers exactly one reset or one action.)
2. Client publishes action k on ``/soccer/action``. The simulator advances exactly one
   control period (``dt * substeps`` of the physics preset) and publishes exactly one pose
   pair + terminal for it. The client waits for the three messages before sending action
   k+1 (pairing: the k-th pose pair/terminal received after the reset belong to action k;
   robot and ball of a pair share the stamp). An action outside 0..3 is logged and
   ignored (nothing is published for it).
3. ``terminal`` turns True on the step the episode ends (goal scored, ball out, ball lodged
   in a corner, robot out) and stays True until the next reset; ``/soccer/event`` carries the
   reason once. The world keeps stepping if more actions come. Truncation (step cap) is the
   client's business (``SoccerConfig.max_steps`` is the usual cap).

Realtime mode (``mode: realtime``)
----------------------------------
A wall timer at ``rate_hz`` advances 1/rate_hz of sim time per tick
(``round(1/(rate_hz*dt))`` physics steps of ``dt``), applying the latest command: a
``/cmd_vel`` Twist (``step_velocity``) or a ``/soccer/action`` (``step_discrete``), whichever
came last; a command older than ``cmd_timeout_s`` means stop. Every tick publishes one pose
pair + terminal. Reset works as in lockstep.


Batched lockstep (N independent worlds, parameter ``worlds``, both modes)
------------------------------------------------------------------------
Vectorised environments: the node also hosts ``worlds`` = N independent SoccerWorld
instances (world 0..N-1, separate from the single world above, which they never touch: no
/clock, pose, terminal or episode messages for them). One round trip advances all N.
Standard message types only; names and field constants in :mod:`~fuzzy_irl_ros.nodes.interfaces`.

``/soccer/batch/action``  std_msgs/UInt8MultiArray (subscribed, RELIABLE_STREAM)
  ``data`` = exactly N codes, ``data[i]`` for world i: 0..3 step world i one control period
  with that action (0 forward, 1 backward, 2 rotate cw, 3 rotate ccw); 254 (BATCH_HOLD) leave
  it as it is; 255 (BATCH_RESET_CODE) reset it to a random start drawn from world i's own RNG
  (``np.random.default_rng([batch_seed, i])``, a stream per world), not stepped. ``layout``
  is ignored.
``/soccer/batch/reset``   std_msgs/Float64MultiArray (subscribed, RELIABLE_STREAM)
  M rows of 7 values, row-major (layout ("world", M) x ("value", 7) recommended, not
  required: ``len(data)`` must be a multiple of 7): world, robot_x, robot_y, robot_theta,
  ball_x, ball_y, seed. seed >= 0 (an integer < 2**63): random start of
  ``np.random.default_rng(seed)`` (the same start as ResetWorld randomize with that seed;
  the poses are ignored and may be NaN); seed -1: exactly the given poses (finite). Each
  world at most once per message; worlds not listed are untouched.
``/soccer/batch/state``   std_msgs/Float64MultiArray (published, RELIABLE_STREAM)
  Exactly one message answering each accepted batch action or batch reset message, in
  order: layout dims ("world", N, stride N*11) x ("value", 11, stride 11), data row-major,
  row i = world i: robot_x, robot_y, robot_theta [0, 2π), ball_x, ball_y, terminal (0/1),
  event (0 none, else 1 + index into goal|ball_out|ball_lodged|robot_out), touched (0/1: the
  ball moved more than 1e-5 m from where it was at the world's reset), step (control steps
  since the world's reset), episode (resets of that world, 0 = start-up world), seq.
  terminal, event and touched are latched until the world's next reset; a terminal world
  keeps stepping if asked to (the client decides: hold it or reset it with code 255).
  ``seq`` (same in every row) numbers the accepted requests 1, 2, ... since the node started
  (batch actions and resets together); the k-th accepted request is answered by seq k.

A malformed request (wrong number of codes, a code other than 0..3/254/255, a bad reset row:
world index out of range or repeated, non-integer or out-of-range seed, non-finite pose with
seed -1) is logged as a warning and ignored: nothing changes, nothing is published, seq is
not used up. At start-up every world is reset once from its RNG (episode 0) and nothing is
published (send an all-254 batch to read the current state). One client at a time: a
client pairs its k-th request with the k-th answer (``fuzzy_irl_ros.nodes.batch_client``).

Parameters: see ``config/simulator.yaml``.
"""

from __future__ import annotations

import array
import dataclasses
import itertools
import math
import time

import numpy as np
import rclpy
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy

from ..envs.soccer import SoccerConfig, SoccerWorld
from . import interfaces as ifc
from ._node_main import FinishMixin, NodeStartupError, run_node

MODES = ("lockstep", "realtime")
#: physics presets: overrides of SoccerConfig (same 0.1 s control period).
#: ``fast`` halves the physics cost (bench/bench_soccer.py: same per-action motion, expert 100%).
PHYSICS_PRESETS = {
    "config": {},
    "fast": {"dt": 0.02, "substeps": 5},
    "accurate": {"dt": 0.005, "substeps": 20},
}
CLOCK_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)


def _descriptor(description, *, read_only=False, fmin=None, fmax=None, additional="", imin=None, imax=None):
    d = ParameterDescriptor(description=description, read_only=read_only, additional_constraints=additional)
    if fmin is not None:
        d.floating_point_range = [FloatingPointRange(from_value=float(fmin), to_value=float(fmax), step=0.0)]
    if imin is not None:
        d.integer_range = [IntegerRange(from_value=int(imin), to_value=int(imax), step=1)]
    return d


_N_FIELDS = len(ifc.BATCH_STATE_FIELDS)
_N_RESET = len(ifc.BATCH_RESET_FIELDS)
_EVENT_CODE = {r: i + 1 for i, r in enumerate(ifc.TERMINAL_REASONS)}
_VALID_CODES = frozenset((0, 1, 2, 3, ifc.BATCH_HOLD, ifc.BATCH_RESET_CODE))


def _terminal_reason(w: SoccerWorld):
    return ("goal" if w.goal_scored else "ball_out" if w.ball_out else
            "ball_lodged" if w.ball_lodged else "robot_out" if w.robot_out else None)


class _BatchWorlds:
    """N independent SoccerWorlds and their state rows (bookkeeping only; physics is SoccerWorld's).
    Rows are plain Python lists (cheaper than numpy scalar indexing at ~10 values per world step)."""

    def __init__(self, config: SoccerConfig, n: int, seed: int):
        self.n = n
        self.worlds = [SoccerWorld(config) for _ in range(n)]
        self.rngs = [np.random.default_rng([seed, i]) for i in range(n)]
        self.rows = [[0.0] * _N_FIELDS for _ in range(n)]
        self.ball0 = [(0.0, 0.0)] * n
        self.seq = 0
        for i in range(n):
            self.worlds[i].reset(rng=self.rngs[i])
            self._reset_row(i)
            self.rows[i][ifc.B_EPISODE] = 0.0

    def _reset_row(self, i: int) -> None:
        w, r = self.worlds[i], self.rows[i]
        r[ifc.B_ROBOT_X], r[ifc.B_ROBOT_Y], r[ifc.B_ROBOT_THETA] = w.robot_pose
        r[ifc.B_BALL_X], r[ifc.B_BALL_Y] = self.ball0[i] = w.ball_position
        r[ifc.B_TERMINAL] = r[ifc.B_EVENT] = r[ifc.B_TOUCHED] = r[ifc.B_STEP] = 0.0
        r[ifc.B_EPISODE] += 1.0

    def step(self, codes) -> None:
        """Apply one validated batch of codes."""
        hold, reset, eps = ifc.BATCH_HOLD, ifc.BATCH_RESET_CODE, ifc.BATCH_TOUCH_EPS
        worlds, rows, ball0 = self.worlds, self.rows, self.ball0
        for i, a in enumerate(codes):
            if a == hold:
                continue
            if a == reset:
                worlds[i].reset(rng=self.rngs[i])
                self._reset_row(i)
                continue
            w, r = worlds[i], rows[i]
            w.step_discrete(a)
            r[0], r[1], r[2] = w.robot_pose
            r[3], r[4] = bx, by = w.ball_position
            r[ifc.B_STEP] += 1.0
            if not r[ifc.B_TOUCHED]:
                b0 = ball0[i]
                if math.hypot(bx - b0[0], by - b0[1]) > eps:
                    r[ifc.B_TOUCHED] = 1.0
            if not r[ifc.B_TERMINAL]:
                reason = _terminal_reason(w)
                if reason is not None:
                    r[ifc.B_TERMINAL], r[ifc.B_EVENT] = 1.0, float(_EVENT_CODE[reason])

    def parse_resets(self, data) -> list:
        """[(world, robot_pose | None, ball_xy | None, seed | None)] of a reset message; ValueError if malformed."""
        vals = np.asarray(data, dtype=np.float64)
        if vals.size == 0 or vals.size % _N_RESET:
            raise ValueError(f"{vals.size} values is not a positive multiple of {_N_RESET} "
                             f"({', '.join(ifc.BATCH_RESET_FIELDS)})")
        out, seen = [], set()
        for row in vals.reshape(-1, _N_RESET):
            wi, rx, ry, rth, bx, by, seed = (float(v) for v in row)
            if not (wi.is_integer() and 0 <= wi < self.n):
                raise ValueError(f"world {wi!r} not an index in 0..{self.n - 1}")
            wi = int(wi)
            if wi in seen:
                raise ValueError(f"world {wi} listed twice")
            seen.add(wi)
            if seed == -1.0:
                if not all(math.isfinite(v) for v in (rx, ry, rth, bx, by)):
                    raise ValueError(f"world {wi}: non-finite pose with seed -1")
                out.append((wi, (rx, ry, rth), (bx, by), None))
            elif seed.is_integer() and 0 <= seed < 2.0 ** 63:
                out.append((wi, None, None, int(seed)))
            else:
                raise ValueError(f"world {wi}: seed {seed!r} is neither -1 nor an integer in 0..2**63-1")
        return out

    def reset(self, resets) -> None:
        for wi, rp, bp, seed in resets:
            if seed is None:
                self.worlds[wi].reset(rp, bp)
            else:
                self.worlds[wi].reset(rng=np.random.default_rng(seed))
            self._reset_row(wi)

    def next_rows(self) -> array.array:
        """The next answer: seq + 1 in every row, all rows flattened (row-major float64)."""
        self.seq += 1
        seq = float(self.seq)
        for r in self.rows:
            r[ifc.B_SEQ] = seq
        return array.array("d", itertools.chain.from_iterable(self.rows))

    def array(self) -> np.ndarray:
        """The current rows as an (N, K) numpy array (a copy)."""
        return np.array(self.rows, dtype=np.float64)


class SimulatorNode(FinishMixin, Node):
    NODE_NAME = "simulator"

    def __init__(self):
        super().__init__(self.NODE_NAME)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.declare_parameter("mode", "lockstep", _descriptor(
            "lockstep: one control period per /soccer/action; realtime: wall timer at rate_hz",
            read_only=True, additional="one of: lockstep, realtime"))
        self.declare_parameter("rate_hz", 50.0, _descriptor(
            "realtime mode: steps per second of wall time", fmin=1.0, fmax=1000.0))
        self.declare_parameter("marker_rate_hz", 2.0, _descriptor(
            "MarkerArray publication rate (0 = never)", fmin=0.0, fmax=60.0))
        self.declare_parameter("cmd_timeout_s", 0.5, _descriptor(
            "realtime mode: a command older than this means stop", fmin=0.0, fmax=60.0))
        self.declare_parameter("config", "", _descriptor(
            "soccer world YAML (SoccerConfig); empty = the packaged config/soccer.yaml", read_only=True))
        self.declare_parameter("physics_preset", "config", _descriptor(
            "physics step: config (dt/substeps of the YAML), fast (dt 0.02 x5), accurate (dt 0.005 x20)",
            read_only=True, additional="one of: " + ", ".join(PHYSICS_PRESETS)))
        self.declare_parameter("worlds", 1, _descriptor(
            "batched lockstep: number of independent worlds on /soccer/batch/*",
            read_only=True, imin=1, imax=ifc.BATCH_MAX_WORLDS))
        self.declare_parameter("batch_seed", 0, _descriptor(
            "batched lockstep: world i draws its random starts (code 255) from default_rng([batch_seed, i])",
            read_only=True, imin=0, imax=2**31 - 1))

        self.mode = self.get_parameter("mode").value
        path = self.get_parameter("config").value or None
        try:
            base = SoccerConfig.from_yaml(path)
        except (OSError, ValueError, TypeError) as exc:
            raise NodeStartupError(f"simulator: bad soccer config: {exc}") from None
        self.config = dataclasses.replace(base, **PHYSICS_PRESETS[self.get_parameter("physics_preset").value])
        self.world = SoccerWorld(self.config)
        self.sim_ns = 0
        self.episode = 0
        self.reason = None  # terminal reason of the current episode
        self.last_cmd = None  # ("vel", v, w, t) | ("act", a, t)
        self.batch = _BatchWorlds(self.config, int(self.get_parameter("worlds").value),
                                  int(self.get_parameter("batch_seed").value))

        from geometry_msgs.msg import PoseStamped, Twist
        from rosgraph_msgs.msg import Clock
        from std_msgs.msg import (Bool, Float64MultiArray, Header, MultiArrayDimension, String, UInt8,
                                  UInt8MultiArray, UInt32)
        from visualization_msgs.msg import MarkerArray

        from builtin_interfaces.msg import Time
        from fuzzy_irl_ros_msgs.srv import ResetWorld

        self._PoseStamped, self._Time, self._Clock = PoseStamped, Time, Clock
        self._Bool, self._String, self._UInt32, self._Header = Bool, String, UInt32, Header
        self.pub_robot = self.create_publisher(PoseStamped, ifc.ROBOT_POSE, ifc.RELIABLE_STREAM)
        self.pub_ball = self.create_publisher(PoseStamped, ifc.BALL_POSE, ifc.RELIABLE_STREAM)
        self.pub_terminal = self.create_publisher(Bool, ifc.TERMINAL, ifc.RELIABLE_STREAM)
        self.pub_event = self.create_publisher(String, ifc.EVENT, ifc.RELIABLE_STREAM)
        self.pub_episode = self.create_publisher(UInt32, ifc.EPISODE, ifc.LATCHED)
        self.pub_episode_start = self.create_publisher(Header, ifc.EPISODE_START, ifc.LATCHED)
        self.pub_clock = self.create_publisher(Clock, ifc.CLOCK, CLOCK_QOS)
        self.pub_markers = self.create_publisher(MarkerArray, ifc.MARKERS, ifc.LATCHED)
        self.create_subscription(UInt8, ifc.ACTION, self._on_action, ifc.RELIABLE_STREAM)
        self.create_service(ResetWorld, ifc.RESET_SERVICE, self._on_reset)
        n = self.batch.n
        self._batch_msg = Float64MultiArray()
        self._batch_msg.layout.dim = [
            MultiArrayDimension(label="world", size=n, stride=n * _N_FIELDS),
            MultiArrayDimension(label="value", size=_N_FIELDS, stride=_N_FIELDS)]
        self.pub_batch = self.create_publisher(Float64MultiArray, ifc.BATCH_STATE, ifc.RELIABLE_STREAM)
        self.create_subscription(UInt8MultiArray, ifc.BATCH_ACTION, self._on_batch_action, ifc.RELIABLE_STREAM)
        self.create_subscription(Float64MultiArray, ifc.BATCH_RESET, self._on_batch_reset, ifc.RELIABLE_STREAM)
        if self.mode == "realtime":
            self.create_subscription(Twist, ifc.CMD_VEL, self._on_cmd_vel, 10)
        self._tick_timer = None
        self._marker_timer = None
        self._apply_rate(self.get_parameter("rate_hz").value)
        self._apply_marker_rate(self.get_parameter("marker_rate_hz").value)
        # lockstep: pose pairs only ever answer a reset or an action (none at start-up)
        self._start_episode(publish_state=self.mode == "realtime")
        self.get_logger().info(
            f"mode={self.mode} control period {self._period_s():.3f} s "
            f"(dt={self.config.dt}, substeps={self.world.config.substeps}), batch worlds={self.batch.n}")

    # ------------------------------------------------------------ parameters
    def _on_set_parameters(self, params):
        for p in params:
            if p.name == "mode" and p.value not in MODES:
                return SetParametersResult(successful=False, reason=f"mode must be one of {MODES}, got {p.value!r}")
            if p.name == "physics_preset" and p.value not in PHYSICS_PRESETS:
                return SetParametersResult(
                    successful=False, reason=f"physics_preset must be one of {tuple(PHYSICS_PRESETS)}, got {p.value!r}")
            if p.name in ("worlds", "batch_seed"):
                lo, hi = (1, ifc.BATCH_MAX_WORLDS) if p.name == "worlds" else (0, 2**31 - 1)
                if isinstance(p.value, bool) or not isinstance(p.value, int) or not lo <= p.value <= hi:
                    return SetParametersResult(
                        successful=False, reason=f"{p.name} must be an integer in {lo}..{hi}, got {p.value!r}")
            if p.name in ("rate_hz", "marker_rate_hz", "cmd_timeout_s"):
                lo = 1.0 if p.name == "rate_hz" else 0.0
                v = p.value
                if not isinstance(v, (int, float)) or not math.isfinite(v) or v < lo:
                    return SetParametersResult(successful=False, reason=f"{p.name} must be a number >= {lo}, got {v!r}")
        # valid: apply the runtime-changeable ones (after construction)
        if hasattr(self, "world"):
            for p in params:
                if p.name == "rate_hz":
                    self._apply_rate(p.value)
                elif p.name == "marker_rate_hz":
                    self._apply_marker_rate(p.value)
        return SetParametersResult(successful=True)

    def _apply_rate(self, rate_hz: float) -> None:
        if self.mode != "realtime":
            return
        n = max(1, round(1.0 / (float(rate_hz) * self.config.dt)))
        self.world.config = dataclasses.replace(self.world.config, substeps=n)  # dt unchanged
        if self._tick_timer is not None:
            self.destroy_timer(self._tick_timer)
        self._tick_timer = self.create_timer(1.0 / float(rate_hz), self._on_tick)

    def _apply_marker_rate(self, hz: float) -> None:
        if self._marker_timer is not None:
            self.destroy_timer(self._marker_timer)
            self._marker_timer = None
        if hz > 0:
            self._marker_timer = self.create_timer(1.0 / float(hz), self._publish_markers)

    def _period_s(self) -> float:
        return self.world.config.dt * self.world.config.substeps

    # ------------------------------------------------------------ publishing
    def _stamp(self):
        return ifc.time_msg(self._Time, self.sim_ns)

    def _publish_state(self) -> None:
        stamp = self._stamp()
        clock = self._Clock()
        clock.clock = stamp
        self.pub_clock.publish(clock)
        w = self.world
        self.pub_robot.publish(ifc.pose_stamped(self._PoseStamped, stamp, *w.robot_pose))
        bx, by = w.ball_position
        self.pub_ball.publish(ifc.pose_stamped(self._PoseStamped, stamp, bx, by))
        self.pub_terminal.publish(self._Bool(data=self.reason is not None))

    def _advance(self) -> None:
        self.sim_ns += int(round(self._period_s() * 1e9))
        if self.reason is None:
            w = self.world
            reason = ("goal" if w.goal_scored else "ball_out" if w.ball_out else
                      "ball_lodged" if w.ball_lodged else "robot_out" if w.robot_out else None)
            if reason is not None:
                self.reason = reason
                self.pub_event.publish(self._String(data=reason))
        self._publish_state()

    def _start_episode(self, publish_state: bool = True) -> None:
        self.reason = None
        self.last_cmd = None
        self.pub_episode.publish(self._UInt32(data=self.episode))
        h = self._Header()
        h.stamp = self._stamp()
        h.frame_id = ifc.FRAME_ID
        self.pub_episode_start.publish(h)
        if publish_state:
            self._publish_state()

    # ------------------------------------------------------------ callbacks
    def _on_action(self, msg) -> None:
        a = int(msg.data)
        if not 0 <= a <= 3:
            self.get_logger().warning(f"ignoring invalid action {a} (expected 0..3)", throttle_duration_sec=5.0)
            return
        if self.mode == "lockstep":
            self.world.step_discrete(a)
            self._advance()
        else:
            self.last_cmd = ("act", a, time.monotonic())

    def _on_cmd_vel(self, msg) -> None:
        self.last_cmd = ("vel", float(msg.linear.x), float(msg.angular.z), time.monotonic())

    def _on_tick(self) -> None:
        cmd = self.last_cmd
        timeout = self.get_parameter("cmd_timeout_s").value
        if cmd is None or (timeout > 0 and time.monotonic() - cmd[-1] > timeout):
            self.world.step_velocity(0.0, 0.0)
        elif cmd[0] == "vel":
            self.world.step_velocity(cmd[1], cmd[2])
        else:
            self.world.step_discrete(cmd[1])
        self._advance()

    def _on_reset(self, request, response):
        try:
            if request.randomize:
                rng = np.random.default_rng(int(request.seed))
                self.world.reset(rng=rng)
            else:
                r, b = request.robot, request.ball
                vals = (r.x, r.y, r.theta, b.x, b.y)
                if not all(math.isfinite(v) for v in vals):
                    raise ValueError("non-finite pose")
                self.world.reset((r.x, r.y, r.theta), (b.x, b.y))
        except (ValueError, TypeError) as exc:
            response.success = False
            response.message = f"reset rejected: {exc}"
            return response
        self.sim_ns += int(round(self._period_s() * 1e9))  # stamps stay strictly increasing
        self.episode += 1
        self._start_episode()
        rp, bp = self.world.robot_pose, self.world.ball_position
        response.success = True
        response.message = (f"episode {self.episode}: robot ({rp[0]:.3f}, {rp[1]:.3f}, {rp[2]:.3f}) "
                            f"ball ({bp[0]:.3f}, {bp[1]:.3f})")
        return response

    # ------------------------------------------------------------ batched lockstep
    def _publish_batch(self) -> None:
        self._batch_msg.data = self.batch.next_rows()
        self.pub_batch.publish(self._batch_msg)

    def _on_batch_action(self, msg) -> None:
        codes = bytes(msg.data)
        if len(codes) != self.batch.n:
            self.get_logger().warning(
                f"ignoring batch action: {len(codes)} codes for {self.batch.n} worlds", throttle_duration_sec=1.0)
            return
        bad = set(codes) - _VALID_CODES
        if bad:
            self.get_logger().warning(
                f"ignoring batch action: invalid code(s) {sorted(bad)} (expected 0..3, "
                f"{ifc.BATCH_HOLD} hold, {ifc.BATCH_RESET_CODE} reset)", throttle_duration_sec=1.0)
            return
        self.batch.step(codes)
        self._publish_batch()

    def _on_batch_reset(self, msg) -> None:
        try:
            resets = self.batch.parse_resets(msg.data)
        except ValueError as exc:
            self.get_logger().warning(f"ignoring batch reset: {exc}", throttle_duration_sec=1.0)
            return
        self.batch.reset(resets)
        self._publish_batch()

    # ------------------------------------------------------------ markers
    def _publish_markers(self) -> None:
        from geometry_msgs.msg import Point
        from visualization_msgs.msg import Marker, MarkerArray

        c, w = self.config, self.world
        stamp = self._stamp()
        out = MarkerArray()

        def marker(mid, mtype, rgba, ns):
            m = Marker()
            m.header.stamp = stamp
            m.header.frame_id = ifc.FRAME_ID
            m.ns, m.id, m.type, m.action = ns, mid, mtype, Marker.ADD
            m.color.r, m.color.g, m.color.b, m.color.a = rgba
            m.pose.orientation.w = 1.0
            return m

        hl, hw, gw, gd = c.field_length / 2, c.field_width / 2, c.goal_width / 2, c.goal_depth
        walls = marker(0, Marker.LINE_LIST, (1.0, 1.0, 1.0, 1.0), "field")
        walls.scale.x = 0.02
        for (x0, y0), (x1, y1) in (
            ((-hl, -hw), (hl, -hw)), ((hl, -hw), (hl, -gw)), ((hl, gw), (hl, hw)), ((hl, hw), (-hl, hw)),
            ((-hl, hw), (-hl, -hw)), ((0.0, -hw), (0.0, hw)),
        ):
            walls.points += [Point(x=x0, y=y0), Point(x=x1, y=y1)]
        goal = marker(1, Marker.LINE_STRIP, (1.0, 0.85, 0.0, 1.0), "goal")
        goal.scale.x = 0.02
        goal.points = [Point(x=hl, y=-gw), Point(x=hl + gd, y=-gw), Point(x=hl + gd, y=gw), Point(x=hl, y=gw)]
        x, y, th = w.robot_pose
        robot = marker(2, Marker.CUBE, (0.1, 0.4, 1.0, 1.0), "robot")
        robot.pose.position.x, robot.pose.position.y, robot.pose.position.z = x, y, 0.04
        qx, qy, qz, qw = ifc.yaw_to_quaternion(th)
        robot.pose.orientation.x, robot.pose.orientation.y = qx, qy
        robot.pose.orientation.z, robot.pose.orientation.w = qz, qw
        robot.scale.x = robot.scale.y = c.robot_size
        robot.scale.z = 0.08
        heading = marker(3, Marker.ARROW, (1.0, 1.0, 1.0, 1.0), "robot")
        heading.points = [Point(x=x, y=y, z=0.09),
                          Point(x=x + 0.15 * math.cos(th), y=y + 0.15 * math.sin(th), z=0.09)]
        heading.scale.x, heading.scale.y, heading.scale.z = 0.02, 0.04, 0.04
        bx, by = w.ball_position
        ball = marker(4, Marker.SPHERE, (1.0, 0.5, 0.0, 1.0), "ball")
        ball.pose.position.x, ball.pose.position.y, ball.pose.position.z = bx, by, c.ball_radius
        ball.scale.x = ball.scale.y = ball.scale.z = 2 * c.ball_radius
        out.markers = [walls, goal, robot, heading, ball]
        self.pub_markers.publish(out)


def main(args=None):
    return run_node(SimulatorNode, args)


if __name__ == "__main__":
    import sys

    sys.exit(main())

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
  ``/soccer/batch/state``   fuzzy_irl_ros_msgs/BatchState (batched lockstep, below)   RELIABLE_STREAM
subscribed
  ``/soccer/action``        std_msgs/UInt8: 0 forward, 1 backward, 2 rotate cw, 3 rotate ccw  RELIABLE_STREAM
  ``/cmd_vel``              geometry_msgs/Twist (realtime mode only: linear.x m/s, angular.z rad/s)
  ``/soccer/batch/action``  fuzzy_irl_ros_msgs/BatchAction (batched lockstep)     RELIABLE_STREAM
  ``/soccer/batch/reset``   fuzzy_irl_ros_msgs/BatchReset (batched lockstep)      RELIABLE_STREAM
services
  ``/soccer/reset``         fuzzy_irl_ros_msgs/srv/ResetWorld
  ``/soccer/batch/configure``  fuzzy_irl_ros_msgs/srv/ConfigureBatch (batched lockstep)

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
   ignored (nothing is published for it). One client at a time: actions of any other
   publisher are stepped too (see "One publisher on /soccer/action" below).
3. ``terminal`` turns True on the step the episode ends (goal scored, ball out, ball lodged
   in a corner, robot out) and stays True until the next reset; ``/soccer/event`` carries the
   reason once. The world keeps stepping if more actions come. Truncation (step cap) is the
   client's business (``SoccerConfig.max_steps`` is the usual cap).

Realtime mode (``mode: realtime``)
----------------------------------
A wall-clock ticker at ``rate_hz`` advances 1/rate_hz of sim time per tick
(``round(1/(rate_hz*dt))`` physics steps of ``dt``), applying the latest command: a
``/cmd_vel`` Twist (``step_velocity``) or a ``/soccer/action`` (``step_discrete``), whichever
came last; a command older than ``cmd_timeout_s`` means stop. A Twist with a non-finite
component is rejected (below). Every tick publishes one pose pair + terminal. Reset works as
in lockstep.

The ticker is a thread of its own (``simulator_tick``), not an executor timer: it sleeps until
absolute deadlines on the monotonic clock (``k / rate_hz`` after the start or the last
``rate_hz`` change: no drift; missed ticks are skipped, not caught up, as with an rcl timer),
then steps and publishes. It also publishes ``/soccer/markers`` at their own deadlines
(``marker_rate_hz``; a marker deadline falling on a tick: after the tick's pose pair). The
executor's spin is thus off the tick's path and an idle executor does not wake at all: rclpy
rebuilds its wait set in Python on every spin (for the node's subscriptions, services and QoS-event
waitables), which would put that cost on every tick (docs/performance.md, the real-time row of
``bench/bench_ros_graph.py --only-realtime``); a marker timer on the executor would wake it
at the ticks' own instants (both grids start together) and hold the GIL the tick needs. A lock
serialises the ticker with the executor's callbacks that touch the world, the episode or the
deadlines (``/soccer/reset``, ``rate_hz`` / ``marker_rate_hz`` changes), so a reset's messages
never interleave with a tick's and stamps stay strictly increasing; a command is one reference
swap, read once per tick. On SIGINT/SIGTERM the context's shutdown stops the ticker (no tick
after it) and the thread is joined before the node is destroyed.


Batched lockstep (N independent worlds, one session at a time, both modes)
-------------------------------------------------------------------------
Vectorised environments: the node also hosts N independent SoccerWorld instances (world
0..N-1, separate from the single world above, which they never touch: no pose, terminal or
episode messages for them). One round trip advances all N. In lockstep mode sim time follows
them too: a batch action that steps any world advances it by one control period and ``/clock``
is published (at most every ``BATCH_CLOCK_S`` of wall time), so the nodes of a graph on
``use_sim_time`` stamp their messages with a time that moves while the learner trains (in
realtime mode the ticker keeps sim time). Types in
fuzzy_irl_ros_msgs, names and field constants in :mod:`~fuzzy_irl_ros.nodes.interfaces`,
client in :mod:`~fuzzy_irl_ros.nodes.batch_client`.

``/soccer/batch/configure``  fuzzy_irl_ros_msgs/srv/ConfigureBatch (service)
  Request ``worlds`` N in 1..256 (BATCH_MAX_WORLDS). The simulator discards its batch worlds,
  creates N new ones, resets each once from its RNG stream ``np.random.default_rng([batch_seed,
  i])`` (world i, episode 0: world i starts the same way at every configure with the same
  batch_seed), draws a new random nonzero 64-bit session id (never the previous one; from
  ``secrets``) and answers ``success`` true, ``worlds`` N, ``session``. From then on only
  requests carrying that session are served: the previous session, if any, is over. N outside
  1..256: ``success`` false with the reason in ``message``, and nothing changes (the current
  session, if any, stays). Nothing is published. A retry is safe: a request with a nonzero
  ``request_id`` equal to that of the configure that made the current session gets that
  session's answer again, and nothing is re-created (a client whose answer was lost resends
  its request unchanged).
``/soccer/batch/action``  fuzzy_irl_ros_msgs/msg/BatchAction (subscribed, RELIABLE_STREAM)
  ``session``, ``request`` (the client's number, echoed in the answer; see "Retries" below),
  ``codes`` = exactly N codes, ``codes[i]`` for world i: 0..3 step world i one control period
  with that action (0 forward, 1 backward, 2 rotate cw, 3 rotate ccw); 254 (BATCH_HOLD) leave
  it as it is; 255 (BATCH_RESET_CODE) reset it to a random start drawn from world i's own RNG
  stream (continuing it), not stepped.
``/soccer/batch/reset``   fuzzy_irl_ros_msgs/msg/BatchReset (subscribed, RELIABLE_STREAM)
  ``session``, ``request``, ``rows`` = M >= 1 rows of 7 values, row-major: world, robot_x,
  robot_y, robot_theta, ball_x, ball_y, seed. seed >= 0 (an integer < 2**63): random start of
  ``np.random.default_rng(seed)`` (the same start as ResetWorld randomize with that seed; the
  poses are ignored and may be NaN); seed -1: exactly the given poses (finite). Each world at
  most once per message; worlds not listed are untouched.
``/soccer/batch/state``   fuzzy_irl_ros_msgs/msg/BatchState (published, RELIABLE_STREAM)
  Exactly one message answering each accepted request, in the order the requests were
  accepted, with the request's ``session`` and ``request``, ``worlds`` = N and ``rows`` = N rows
  of 11 values (BATCH_STATE_FIELDS), row-major, row i = world i: robot_x, robot_y,
  robot_theta [0, 2π), ball_x, ball_y, terminal (0/1), event (0 none, else 1 + index into
  goal|ball_out|ball_lodged|robot_out), touched (0/1: the ball moved more than 1e-5 m from
  where it was at the world's reset), step (control steps since the world's reset), episode
  (resets of that world since configure), seq (accepted requests of the session, this one
  included: 1, 2, ...; the same in every row). terminal, event and touched are latched until
  the world's next reset; a terminal world keeps stepping if asked to (the client decides:
  hold it or reset it with code 255).

Rejection (no world changes, nothing is published, seq is not used up), each warned about once per kind
per ``REJECTION_WARNING_S`` (``ratelimit.WarningGate``: the next line of a kind says how many were held
back), however many messages and however many distinct values come:

* a request whose ``session`` is not the current one: a stale client whose session a later
  configure ended (a kind of its own), a foreign publisher, a request before any configure;
* a malformed request of the current session (wrong number of codes, a code other than
  0..3/254/255, a bad reset row: world index out of range or repeated, non-integer or
  out-of-range seed, with seed -1 a pose that is not finite or off the field).

Retries: a request of the current session numbered like the last one it answered is a retry (its
answer was lost): that answer is published again and nothing is stepped; one numbered lower is a
late copy of an old request and is dropped (a warning, rate-limited). So a client numbering its
requests upwards may resend a request it got no answer to.

Pairing (what :class:`~fuzzy_irl_ros.nodes.batch_client.BatchClient` does): configure, then
number the requests 1, 2, ... and take as the answer to request k the BatchState whose session
and request are (session, k); drop anything else (answers of an older session, or of a request
that timed out). Send request k+1 only after the answer to k (one request in flight).
Requests of one session sent from one publisher are served in the order sent; there is no
order between /soccer/batch/action and /soccer/batch/reset messages in flight together.

Parameter ``worlds`` only sets how many batch worlds exist at start-up (default 0: none);
they serve nobody until a client configures, which replaces them with the count it asks for.

Non-finite input is never applied: a /cmd_vel Twist with a NaN or infinite component is
rejected with a warning (rate-limited) and the previous command stays in force (with its
age for ``cmd_timeout_s``); reset poses (ResetWorld, batch reset rows with seed -1) must be
finite and on the field (the goal box included); parameters must be finite numbers.

One publisher on /soccer/action
-------------------------------
In single-world lockstep the simulator steps every valid action on ``/soccer/action``, from
whichever publisher: a second publisher's actions interleave with the client's and are
answered like them. It cannot tell publishers apart: rclpy here gives a subscription the
message info ``source_timestamp``, ``received_timestamp``, ``publication_sequence_number``
(filled by rmw_fastrtps: 1, 2, 3, ... per publisher) and ``reception_sequence_number``
(None), but no publisher GID, and every publisher's sequence numbers count 1, 2, 3, ...
independently, so a foreign action can carry exactly the number the client's next one will
(chain-following would accept it and disown the client). Clients that need protection use
the batched protocol, whose session ties every answer to its configure (N = 1 is fine).

``/soccer/reset`` (ResetWorld) is safe to retry the same way: a request with a nonzero
``request_id`` equal to the last reset's gets that reset's answer again, and the world is not
reset twice.

Parameters: ``PARAMS`` below (each with its range and when a run-time change takes effect;
``ros2 param describe /simulator <name>``); ``config/simulator.yaml`` lists the defaults.
"""

from __future__ import annotations

import array
import collections
import dataclasses
import itertools
import math
import secrets
import threading
import time

import numpy as np
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy

from ..envs.soccer import SoccerConfig, SoccerWorld, ball_touched
from ..ratelimit import WarningGate
from . import interfaces as ifc
from ._node_main import FinishMixin, NodeStartupError, run_node, wall_timer
from .params import Param, declare_params

MODES = ("lockstep", "realtime")
#: physics presets: overrides of SoccerConfig (same 0.1 s control period).
#: ``fast`` is the cheaper physics with the same per-action motion (bench/bench_soccer.py, "cheaper control periods").
PHYSICS_PRESETS = {
    "config": {},
    "fast": {"dt": 0.02, "substeps": 5},
    "accurate": {"dt": 0.005, "substeps": 20},
}
CLOCK_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)

#: the simulator's parameters (config/simulator.yaml lists the same defaults)
PARAMS = (
    Param("mode", "lockstep", "lockstep: one control period per /soccer/action; realtime: a ticker thread at "
          "rate_hz (absolute monotonic deadlines)",
          choices=MODES, read_only=True),
    Param("rate_hz", 50.0, "realtime mode: steps per second of wall time (each advances 1/rate_hz of sim time)",
          low=1.0, high=1000.0, applies="at once (the tick timer restarts; the next tick is 1/rate_hz later)"),
    Param("marker_rate_hz", 2.0, "MarkerArray publication rate (0 = never)", low=0.0, high=60.0,
          applies="at once (the marker timer restarts)"),
    Param("cmd_timeout_s", 0.5, "realtime mode: a command older than this means stop (0 = never)",
          low=0.0, high=60.0, applies="at the next tick"),
    Param("config", "", "soccer world YAML (SoccerConfig); empty = the packaged config/soccer.yaml", read_only=True),
    Param("physics_preset", "config",
          "physics step: config (dt/substeps of the YAML), fast (dt 0.02 x5), accurate (dt 0.005 x20)",
          choices=tuple(PHYSICS_PRESETS), read_only=True),
    Param("worlds", 0, "batched lockstep: batch worlds created at start-up (0 = none); they serve no one until a "
          "client calls /soccer/batch/configure, which replaces them with the number it asks for",
          low=0, high=ifc.BATCH_MAX_WORLDS, read_only=True),
    Param("batch_seed", 0, "batched lockstep: world i draws its random starts (at configure and for code 255) "
          "from default_rng([batch_seed, i])", low=0, high=2**31 - 1,
          applies="at the next /soccer/batch/configure (the current worlds keep their RNG streams)"),
)
#: a rejected message is warned about once per kind (foreign session, bad codes, bad reset row, ...) per this period
REJECTION_WARNING_S = 5.0
#: lockstep mode: /clock follows the batch worlds' steps, published at most this often (wall-clock seconds)
BATCH_CLOCK_S = 0.05


_N_FIELDS = len(ifc.BATCH_STATE_FIELDS)
_N_RESET = len(ifc.BATCH_RESET_FIELDS)
_EVENT_CODE = {r: i + 1 for i, r in enumerate(ifc.TERMINAL_REASONS)}
_VALID_CODES = frozenset((0, 1, 2, 3, ifc.BATCH_HOLD, ifc.BATCH_RESET_CODE))


def pose_problem(config: SoccerConfig, robot, ball) -> str | None:
    """None if a reset's robot pose (x, y, θ) and ball position (x, y) are finite and on the field (the goal box
    included), else what is wrong."""
    values = (*robot, *ball)
    if not all(math.isfinite(v) for v in values):
        return "non-finite pose"
    hx, hy = config.field_length / 2 + config.goal_depth, config.field_width / 2
    for what, (x, y) in (("robot", robot[:2]), ("ball", ball[:2])):
        if abs(x) > hx or abs(y) > hy:
            return f"{what} at ({x:.6g}, {y:.6g}) is off the field (|x| <= {hx:g}, |y| <= {hy:g})"
    return None


class _BatchWorlds:
    """N independent SoccerWorlds and their state rows (bookkeeping only; physics is SoccerWorld's).
    Rows are plain Python lists (cheaper than numpy scalar indexing at ~10 values per world step)."""

    def __init__(self, config: SoccerConfig, n: int, seed: int):
        self.n, self.config = n, config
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
        hold, reset = ifc.BATCH_HOLD, ifc.BATCH_RESET_CODE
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
                if ball_touched(b0, (bx, by)):
                    r[ifc.B_TOUCHED] = 1.0
            if not r[ifc.B_TERMINAL]:
                reason = w.terminal_reason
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
                problem = pose_problem(self.config, (rx, ry, rth), (bx, by))
                if problem is not None:
                    raise ValueError(f"world {wi}: {problem} with seed -1")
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
        """The next answer's rows: seq + 1 in every row, flattened (row-major float64)."""
        self.seq += 1
        seq = float(self.seq)
        for r in self.rows:
            r[ifc.B_SEQ] = seq
        return array.array("d", itertools.chain.from_iterable(self.rows))

    def array(self) -> np.ndarray:
        """The current rows as an (N, K) numpy array (a copy)."""
        return np.array(self.rows, dtype=np.float64)


def _next_deadline(deadline: int, period: int, now: int) -> int:
    """The deadline one period after ``deadline``; if that is already past (missed periods), the first period
    boundary at or after ``now`` (rcl_timer_call's rule: no burst of catch-up calls)."""
    nxt = deadline + period
    if nxt < now:
        nxt += (1 + (now - nxt - 1) // period) * period
    return nxt


class SimulatorNode(FinishMixin, Node):
    NODE_NAME = "simulator"

    def __init__(self, **node_options):  # node_options: rclpy Node keywords (e.g. context, in tests)
        super().__init__(self.NODE_NAME, **node_options)
        self.params = declare_params(self, PARAMS)
        self.mode = self.params.mode
        path = self.params.config or None
        try:
            base = SoccerConfig.from_yaml(path)
        except (OSError, ValueError, TypeError) as exc:
            raise NodeStartupError(f"simulator: bad soccer config: {exc}") from None
        self.config = dataclasses.replace(base, **PHYSICS_PRESETS[self.params.physics_preset])
        self.world = SoccerWorld(self.config)
        self.sim_ns = 0
        self.episode = 0
        self.reason = None  # terminal reason of the current episode
        self.last_cmd = None  # ("vel", v, w, t) | ("act", a, t)
        # realtime ticks (and markers) run on a thread of their own (_tick_loop); this lock serialises them with the
        # executor's callbacks that touch the single world, its episode state or the deadlines (reset, rate changes)
        self._lock = threading.Lock()
        self._tick_period_ns = 0
        self._tick_deadline_ns = 0  # time.monotonic_ns() of the next tick
        self._tick_wake = threading.Event()  # set: a deadline moved (rate change) or the ticker must stop
        self._tick_stop = False
        self._ticker = None
        self._marker_period_ns = 0  # realtime: the ticker publishes the markers (0: never)
        self._marker_deadline_ns = 0
        n0 = int(self.params.worlds)
        self.batch = _BatchWorlds(self.config, n0, int(self.params.batch_seed)) if n0 else None
        self.session = 0  # current batch session (0: none configured yet)
        self._configured = None  # (request_id, (worlds, session, message)) of the configure that made the session
        self._answered = None  # (request, rows) of the session's last answer (a retry of it is answered again)
        self._last_reset = None  # (request_id, (success, message)) of the last /soccer/reset
        self._batch_clock_at = 0.0  # when a batch step last published /clock
        self.gate = WarningGate(REJECTION_WARNING_S)  # rejections: one warning per kind and period
        self._ended_sessions: collections.deque = collections.deque(maxlen=64)  # sessions a configure replaced

        from geometry_msgs.msg import PoseStamped, Twist
        from rosgraph_msgs.msg import Clock
        from std_msgs.msg import Bool, Header, String, UInt8, UInt32
        from visualization_msgs.msg import MarkerArray

        from builtin_interfaces.msg import Time
        from fuzzy_irl_ros_msgs.msg import BatchAction, BatchReset, BatchState
        from fuzzy_irl_ros_msgs.srv import ConfigureBatch, ResetWorld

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
        self._batch_msg = BatchState()
        self.pub_batch = self.create_publisher(BatchState, ifc.BATCH_STATE, ifc.RELIABLE_STREAM)
        self.create_subscription(BatchAction, ifc.BATCH_ACTION, self._on_batch_action, ifc.RELIABLE_STREAM)
        self.create_subscription(BatchReset, ifc.BATCH_RESET, self._on_batch_reset, ifc.RELIABLE_STREAM)
        self.create_service(ConfigureBatch, ifc.BATCH_CONFIGURE, self._on_configure)
        if self.mode == "realtime":
            self.create_subscription(Twist, ifc.CMD_VEL, self._on_cmd_vel, 10)
        self._marker_timer = None
        self._apply_rate(self.params.rate_hz)
        self._apply_marker_rate(self.params.marker_rate_hz)
        self.add_post_set_parameters_callback(self._on_parameters_set)  # validated by declare_params
        # lockstep: pose pairs only ever answer a reset or an action (none at start-up)
        self._start_episode(publish_state=self.mode == "realtime")
        if self.mode == "realtime":  # after episode 0's start pose pair: ticks follow it
            self.context.on_shutdown(self._stop_ticker)  # SIGINT/SIGTERM: no tick after the context is down
            self._ticker = threading.Thread(target=self._tick_loop, name="simulator_tick", daemon=True)
            self._ticker.start()
        self.get_logger().info(
            f"mode={self.mode} control period {self._period_s():.3f} s "
            f"(dt={self.config.dt}, substeps={self.world.config.substeps}), "
            f"batch worlds={n0} (no batch session until {ifc.BATCH_CONFIGURE})")

    # ------------------------------------------------------------ parameters
    def _on_parameters_set(self, params) -> None:
        """Apply the run-time changeable parameters once set (declare_params validated them)."""
        for p in params:
            if p.name == "rate_hz":
                self._apply_rate(p.value)
            elif p.name == "marker_rate_hz":
                self._apply_marker_rate(p.value)
        # cmd_timeout_s is read at every tick, batch_seed at every configure

    def _apply_rate(self, rate_hz: float) -> None:
        if self.mode != "realtime":
            return
        n = max(1, round(1.0 / (float(rate_hz) * self.config.dt)))
        with self._lock:
            self.world.config = dataclasses.replace(self.world.config, substeps=n)  # dt unchanged
            self._tick_period_ns = max(1, round(1e9 / float(rate_hz)))
            self._tick_deadline_ns = time.monotonic_ns() + self._tick_period_ns  # restart: next tick 1 period on
        self._tick_wake.set()

    def _apply_marker_rate(self, hz: float) -> None:
        if self.mode == "realtime":  # published by the ticker thread (no executor timer to contend with the ticks)
            with self._lock:
                self._marker_period_ns = max(1, round(1e9 / float(hz))) if hz > 0 else 0
                self._marker_deadline_ns = time.monotonic_ns() + self._marker_period_ns
            self._tick_wake.set()
            return
        if self._marker_timer is not None:
            self.destroy_timer(self._marker_timer)
            self._marker_timer = None
        if hz > 0:
            self._marker_timer = wall_timer(self, 1.0 / float(hz), self._publish_markers)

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
            reason = w.terminal_reason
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
            self._reject("action", f"ignoring invalid action {a} on {ifc.ACTION} (expected 0..3)")
            return
        if self.mode == "lockstep":
            self.world.step_discrete(a)
            self._advance()
        else:
            self.last_cmd = ("act", a, time.monotonic())

    def _on_cmd_vel(self, msg) -> None:
        lin, ang = msg.linear, msg.angular
        vals = (lin.x, lin.y, lin.z, ang.x, ang.y, ang.z)
        if not all(math.isfinite(v) for v in vals):
            self._reject("cmd_vel", f"ignoring {ifc.CMD_VEL} with non-finite values (linear {lin.x}, {lin.y}, {lin.z}; "
                         f"angular {ang.x}, {ang.y}, {ang.z}): the previous command stays in force")
            return
        self.last_cmd = ("vel", float(lin.x), float(ang.z), time.monotonic())

    # ------------------------------------------------------------ realtime ticks
    def _tick_loop(self) -> None:
        """The realtime ticker thread: sleep until the next deadline (a tick's or the markers') on the monotonic
        clock, then, under the lock, tick if due (step and publish, see :func:`_next_deadline`) and take the
        markers' snapshot if due (published after the tick's pose pair, outside the lock)."""
        wake, lock = self._tick_wake, self._lock
        while not self._tick_stop:
            tick_at = self._tick_deadline_ns
            due = min(tick_at, self._marker_deadline_ns) if self._marker_period_ns else tick_at
            delay = due - time.monotonic_ns()
            if delay > 0 and wake.wait(delay * 1e-9):
                wake.clear()
                continue  # a deadline moved (rate change) or stop: look again
            snapshot = None
            with lock:
                if self._tick_stop:
                    return
                try:
                    now = time.monotonic_ns()
                    if self._tick_deadline_ns == tick_at and now >= tick_at:  # (not restarted meanwhile)
                        self._on_tick()
                        now = time.monotonic_ns()
                        self._tick_deadline_ns = _next_deadline(tick_at, self._tick_period_ns, now)
                    if self._marker_period_ns and now >= self._marker_deadline_ns:
                        snapshot = self._marker_snapshot()
                        self._marker_deadline_ns = _next_deadline(self._marker_deadline_ns, self._marker_period_ns, now)
                except Exception as exc:
                    return self._ticker_failed(exc)
            if snapshot is not None:
                try:
                    self._publish_markers(snapshot)
                except Exception as exc:
                    return self._ticker_failed(exc)

    def _ticker_failed(self, exc) -> None:
        """An exception on the ticker thread, which stops: quiet when shutting down (a publish on a context already
        down); otherwise logged (one line) and the node finishes with exit code 1."""
        if self._tick_stop or not self.context.ok():
            return
        self.get_logger().error(f"realtime tick failed, stopping: {type(exc).__name__}: {' '.join(str(exc).split())}")
        self.finish(1)

    def _stop_ticker(self, join: bool = False) -> None:
        self._tick_stop = True
        self._tick_wake.set()
        t = self._ticker
        if join and t is not None and t is not threading.current_thread():
            t.join(timeout=5.0)

    def close(self) -> None:
        self._stop_ticker(join=True)

    def destroy_node(self):
        self._stop_ticker(join=True)
        return super().destroy_node()

    def _on_tick(self) -> None:
        """One realtime tick (under the lock): step with the latest command, publish the pose pair."""
        cmd = self.last_cmd
        timeout = self.params.cmd_timeout_s
        if cmd is None or (timeout > 0 and time.monotonic() - cmd[-1] > timeout):
            self.world.step_velocity(0.0, 0.0)
        elif cmd[0] == "vel":
            self.world.step_velocity(cmd[1], cmd[2])
        else:
            self.world.step_discrete(cmd[1])
        self._advance()

    def _on_reset(self, request, response):
        with self._lock:  # never in the middle of a realtime tick
            return self._reset(request, response)

    def _reset(self, request, response):
        rid = int(request.request_id)
        if rid and self._last_reset is not None and self._last_reset[0] == rid:  # a retry: the same answer
            response.success, response.message = self._last_reset[1]
            return response
        response = self._reset_world(request, response)
        self._last_reset = (rid, (response.success, response.message)) if rid else None
        return response

    def _reset_world(self, request, response):
        try:
            if request.randomize:
                rng = np.random.default_rng(int(request.seed))
                self.world.reset(rng=rng)
            else:
                r, b = request.robot, request.ball
                problem = pose_problem(self.config, (r.x, r.y, r.theta), (b.x, b.y))
                if problem is not None:
                    raise ValueError(problem)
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
    def _on_configure(self, request, response):
        rid = int(request.request_id)
        done = self._configured
        if rid and done is not None and done[0] == rid and done[1][1] == self.session:  # a retry: the same session
            response.success = True
            response.worlds, response.session, response.message = done[1]
            return response
        n = int(request.worlds)
        if not 1 <= n <= ifc.BATCH_MAX_WORLDS:
            response.success = False
            response.message = f"worlds must be in 1..{ifc.BATCH_MAX_WORLDS}, got {n}"
            response.worlds = self.batch.n if self.batch is not None else 0
            response.session = 0
            return response
        self.batch = _BatchWorlds(self.config, n, int(self.params.batch_seed))
        session = self.session
        while session in (0, self.session):
            session = secrets.randbits(64)
        if self.session:
            self._ended_sessions.append(self.session)
        self.session, self._answered = session, None
        response.success, response.worlds, response.session = True, n, session
        response.message = f"session {session:#018x}: {n} batch worlds"
        self._configured = (rid, (n, session, response.message)) if rid else None
        self.get_logger().info(f"batch {response.message}")
        return response

    def _reject(self, kind: str, text: str) -> None:
        self.gate.warn(self.get_logger().warning, kind, text)

    def _is_current(self, session: int, kind: str) -> bool:
        """True if ``session`` is the current batch session; else warn (once per period) and return False."""
        if session == self.session and session != 0:
            return True
        why = ("no batch session configured yet" if self.session == 0
               else f"the current session is {self.session:#018x}")
        ended = session in self._ended_sessions  # a stale client, not a stranger: a kind of its own
        self._reject("ended session" if ended else "foreign session",
                     f"rejecting batch {kind} of session {session:#018x} ({'a later configure ended it; ' if ended else ''}"
                     f"{why}; call {ifc.BATCH_CONFIGURE})")
        return False

    def _publish_batch(self, request: int, rows=None) -> None:
        msg = self._batch_msg
        msg.session, msg.request, msg.worlds = self.session, request, self.batch.n
        msg.rows = self.batch.next_rows() if rows is None else rows
        self._answered = (request, msg.rows)
        self.pub_batch.publish(msg)

    def _answered_already(self, request: int, kind: str) -> bool:
        """A retry of the last answered request (answered again) or a late copy of an older one (dropped)."""
        last = self._answered
        if last is None or request > last[0]:
            return False
        if request == last[0]:
            self._publish_batch(request, last[1])
        else:
            self._reject("late request", f"dropping batch {kind} request {request} of session {self.session:#018x}: "
                         f"request {last[0]} was answered already")
        return True

    def _on_batch_action(self, msg) -> None:
        if not self._is_current(msg.session, "action"):
            return
        codes = bytes(msg.codes)
        if len(codes) != self.batch.n:
            self._reject("batch action length", f"ignoring batch action: {len(codes)} codes for {self.batch.n} worlds")
            return
        bad = set(codes) - _VALID_CODES
        if bad:
            self._reject("batch action code", f"ignoring batch action: invalid code(s) {sorted(bad)[:8]} (expected "
                         f"0..3, {ifc.BATCH_HOLD} hold, {ifc.BATCH_RESET_CODE} reset)")
            return
        if self._answered_already(msg.request, "action"):
            return
        self.batch.step(codes)
        self._publish_batch(msg.request)
        if self.mode == "lockstep" and any(c < 4 for c in codes):
            self._batch_clock()

    def _batch_clock(self) -> None:
        """A batch step in lockstep mode: sim time advances one control period; /clock is published, throttled."""
        self.sim_ns += int(round(self._period_s() * 1e9))
        now = time.monotonic()
        if now - self._batch_clock_at >= BATCH_CLOCK_S:
            self._batch_clock_at = now
            clock = self._Clock()
            clock.clock = self._stamp()
            self.pub_clock.publish(clock)

    def _on_batch_reset(self, msg) -> None:
        if not self._is_current(msg.session, "reset"):
            return
        try:
            resets = self.batch.parse_resets(msg.rows)
        except ValueError as exc:
            self._reject("batch reset", f"ignoring batch reset: {exc}")
            return
        if self._answered_already(msg.request, "reset"):
            return
        self.batch.reset(resets)
        self._publish_batch(msg.request)

    # ------------------------------------------------------------ markers
    def _marker_snapshot(self) -> tuple:
        return self._stamp(), self.world.robot_pose, self.world.ball_position

    def _publish_markers(self, snapshot=None) -> None:
        """The field, goal, robot and ball as a MarkerArray: from ``snapshot`` (realtime: taken by the ticker under
        the lock) or of the world as it is now (lockstep, on the executor's marker timer)."""
        from geometry_msgs.msg import Point
        from visualization_msgs.msg import Marker, MarkerArray

        c = self.config
        stamp, (x, y, th), (bx, by) = snapshot if snapshot is not None else self._marker_snapshot()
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

"""learner: Q-learning (engine.fuzzy_q.GridQAgent) against the lockstep simulator, one IRL
iteration per reward-weight vector ω, on the batch soccer experiment's task
(:mod:`fuzzy_irl_ros.experiments.soccer`: episodes from the demonstrations' starts until the
first touch of the ball, absorbing touch, frontal-touch match test).

Topics (names in :mod:`fuzzy_irl_ros.nodes.interfaces`)
-------------------------------------------------------
subscribed
  ``/irl/demo_starts``          std_msgs/Float64MultiArray (LATCHED, from the coordinator), layout
                                ("start", k) × ("value", 6): robot x, y, θ, ball x, y, and T_E = the
                                expert's steps to its first touch. Nothing is learned before it
                                arrives (the node logs that it waits); a malformed one is rejected
                                with a warning; a new valid one applies from the next iteration.
  ``/irl/reward_weights``       std_msgs/Float64MultiArray, 180 values (LATCHED). A vector of
                                the wrong length or with NaN/inf is rejected with a warning and
                                never applied.
  ``/irl/reward_weights_full``  fuzzy_irl_ros_msgs/RewardWeights (LATCHED), only to tag μ with
                                the coordinator's iteration number (matched by equal weights).
  ``/irl/status``               fuzzy_irl_ros_msgs/IrlStatus: phase matched/failed → stop.
  ``/soccer/robot_pose``, ``/soccer/ball_pose`` (PoseStamped), ``/soccer/terminal`` (Bool)
                                the simulator's pose pairs (RELIABLE_STREAM; ``worlds`` = 1 only)
  ``/soccer/batch/state``       std_msgs/Float64MultiArray, N rows (``worlds`` > 1; via BatchClient)
published
  ``/soccer/action``            std_msgs/UInt8, one per lockstep step (RELIABLE_STREAM; ``worlds`` = 1)
  ``/soccer/batch/action``, ``/soccer/batch/reset``  the batched lockstep (``worlds`` > 1; via
                                :class:`~fuzzy_irl_ros.nodes.batch_client.BatchClient`)
  ``/irl/learner_feature_expectations``  fuzzy_irl_ros_msgs/FeatureExpectation, source
                                ``learner``, LATCHED (a restarted coordinator still gets the
                                last one; it discards it by ``iteration`` if already counted)
client
  ``/soccer/reset``             fuzzy_irl_ros_msgs/srv/ResetWorld (``worlds`` = 1)

Lockstep worlds (read-only parameter ``worlds``, default 8)
-----------------------------------------------------------
``worlds`` = 1: the simulator's single world, one DDS round trip per step (reset service, then
``/soccer/action`` → pose pair + terminal); ~250–300 steps/s here. ``worlds`` = N > 1: the
simulator's batched lockstep (``/soccer/batch/*``, see nodes/simulator.py), which must run with the
same ``worlds``: one round trip steps every running world. Before its first batched request the
learner resets world 0 and checks that the answer has N rows; a simulator with another number of
worlds is reported as one error line ("the simulator runs M batch worlds but the learner has
worlds=N ...") and the iteration is skipped. After any batch timeout the client is re-created
(and re-checked) at the next request. Each iteration logs the lockstep rate
("lockstep … steps/s (N worlds, … round trips, …/s)"; steps = world steps, over training + evaluation).

One IRL iteration (for each new, valid ω, once the demo starts are known)
------------------------------------------------------------------------
x = relative_ball_from(robot pose, ball) = the ball's (angle, distance) seen from the robot;
"touch" = the ball moved more than ``TOUCH_EPS`` from where it was at the reset
(``experiments.soccer.touch_index_of``).

1. Unless ``warm_start``, Q is zeroed.
2. ``rounds_per_iteration`` ε-greedy training rounds (in total, whatever ``worlds``); round r
   starts (robot at rest) from demo start ``r mod k`` and runs until the first touch or
   ``max_steps`` lockstep steps (or a simulator terminal): action a, the resulting state, reward
   R(x') = ω·φ(x'), GridQAgent.update. The touch state is absorbing: the touching step's target
   is R(x')/(1−γ) (= R(x') + γR(x') + …, as the batch model learner); a round cut off at
   ``max_steps`` (or by a non-touch terminal) bootstraps from x'.
   ``worlds`` = 1: the rounds one after the other (reset service, publish a, wait for the pose
   pair + terminal). ``worlds`` = N > 1: up to N rounds at once, all updating the same Q. Worlds
   0..min(N, rounds)−1 are reset (batch reset, poses given) to rounds 0, 1, …; a world whose round
   ends is reset to the next round not yet begun, or held (BATCH_HOLD) once all have begun. Per
   round trip the running worlds' ε-greedy actions are drawn in world order, one batch step
   moves them all, then their updates are applied in world order. Deterministic given the seeds.
3. Greedy rollouts (no exploration, no learning) from every demo start, each until the first
   touch or ceil((1 + ``tolerance``)·T_E) steps (``match_caps``; a later touch cannot match).
   μ_i = ``absorbing_mu`` over them (eq. 3 with the absorbing-touch tail, discount ``gamma``,
   φ = ``soccer_phi``: fuzzy memberships if ``fuzzy`` else one-hot cells) and ``matched`` =
   ``frontal_touch_match`` (every rollout touched the ball within its cap, the ball within
   ± ``front_bins`` angle bins of straight ahead) — exactly the batch experiment's μ and
   matcher. Trajectory cells/xy of the first rollout. With ``worlds`` = N > 1 the k rollouts run
   batched (start j in world j, in chunks of N; finished worlds held): greedy and no learning, so
   each rollout is the same as run alone.
4. Publish μ_i (``iteration`` = the coordinator's iteration number of that ω, from
   RewardWeights; if that never arrived, the learner's own count of ω vectors).

The lockstep runs in a worker thread; the node's executor (single-threaded, spun by
run_node in the main thread) delivers subscriptions, batch states and the reset service
response, which the worker waits for with threading primitives — so nothing blocks the executor.
A newer ω arriving mid-iteration aborts the current one (checked between rounds).
Parameters: see ``config/learner.yaml``.
"""

from __future__ import annotations

import collections
import math
import threading
import time

import numpy as np
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    ParameterType,
    SetParametersResult,
)
from rclpy.node import Node

from ..engine.fuzzy_q import GridQAgent
from ..engine.qlearning import QLearningConfig
from ..envs.soccer import SoccerConfig, relative_ball_from, state_cell
from ..experiments.soccer import (
    TOUCH_EPS,
    SoccerSettings,
    absorbing_mu,
    frontal_touch_match,
    match_caps,
    soccer_phi,
    touch_index_of,
)
from ..graph.soccer_defs import N_FEATURES, parse_demo_starts, soccer_grid, valid_vector
from . import interfaces as ifc
from ._node_main import FinishMixin, NodeStartupError, run_node
from .batch_client import BatchClient, BatchTimeout

_TASK = SoccerSettings()  # the batch experiment's defaults (tolerance, front_bins)
INT_PARAMS = {  # name: (default, min, max, description)
    "rounds_per_iteration": (30, 1, 100000, "ε-greedy training rounds per IRL iteration (round r from demo start r mod k)"),
    "max_steps": (60, 1, 100000, "lockstep steps per training round (cap; a round ends earlier at the first touch)"),
    "front_bins": (_TASK.front_bins, 0, 1000,
                   "match: the touch happens with the ball within ± this many angle bins of straight ahead"),
    "seed": (0, 0, 2**31 - 1, "RNG seed of exploration and tie-breaking"),
    "worlds": (8, 1, ifc.BATCH_MAX_WORLDS,
               "lockstep worlds (read-only): 1 = the single world (/soccer/action + /soccer/reset), N > 1 = the "
               "simulator's batched lockstep (/soccer/batch/*, N rounds at once); must equal the simulator's worlds"),
}
READ_ONLY = ("worlds",)  # fixed at start-up
FLOAT_PARAMS = {  # name: (default, low, high, low_open, description)
    "alpha": (0.7, 0.0, 1.0, True, "Q-learning rate, in (0, 1]"),
    "gamma": (0.9, 0.0, 1.0, False, "discount of Q-learning and of μ (eq. 3), in [0, 1); = the coordinator's gamma"),
    "epsilon": (0.05, 0.0, 1.0, False, "exploration rate, in [0, 1]"),
    "tolerance": (_TASK.tolerance, 0.0, 1000.0, False,
                  "match: touch within ceil((1 + tolerance) × the expert's steps to touch); also the rollout cap"),
    "step_timeout_s": (5.0, 0.01, 3600.0, True, "wait for the simulator's reply to one action/reset"),
}
HIGH_OPEN = ("gamma",)  # parameters whose upper bound is excluded
BOOL_PARAMS = {
    "fuzzy": (True, "fuzzy (membership-weighted) Q-learning and μ; false = crisp one-hot cells"),
    "warm_start": (True, "keep Q across IRL iterations (false: re-learn from zero each iteration)"),
}


class SimulatorTimeout(RuntimeError):
    pass


class Aborted(RuntimeError):
    pass


class _LearnerBatchClient(BatchClient):
    """BatchClient that also remembers the world count of a batch state of the wrong size (simulator
    started with other ``worlds``), so the learner can say so instead of only timing out."""

    other_worlds = None

    def _on_state(self, msg) -> None:
        k = len(ifc.BATCH_STATE_FIELDS)
        if len(msg.data) != self.n * k:
            dims = msg.layout.dim
            self.other_worlds = int(dims[0].size) if dims else len(msg.data) / k
        super()._on_state(msg)


class LearnerNode(FinishMixin, Node):
    NODE_NAME = "learner"

    def __init__(self):
        super().__init__(self.NODE_NAME)
        self.agent = None
        self.add_on_set_parameters_callback(self._on_set_parameters)
        for name, (default, lo, hi, desc) in INT_PARAMS.items():
            self.declare_parameter(name, default, ParameterDescriptor(
                description=desc, type=ParameterType.PARAMETER_INTEGER, read_only=name in READ_ONLY,
                integer_range=[IntegerRange(from_value=lo, to_value=hi, step=1)]))
        for name, (default, lo, hi, _open, desc) in FLOAT_PARAMS.items():
            self.declare_parameter(name, default, ParameterDescriptor(
                description=desc, type=ParameterType.PARAMETER_DOUBLE,
                floating_point_range=[FloatingPointRange(from_value=lo, to_value=hi, step=0.0)]))
        for name, (default, desc) in BOOL_PARAMS.items():
            self.declare_parameter(name, default, ParameterDescriptor(description=desc, type=ParameterType.PARAMETER_BOOL))
        self.declare_parameter("config", "", ParameterDescriptor(
            description="soccer world YAML (grid size, distance_max, goal geometry); empty = packaged config/soccer.yaml",
            type=ParameterType.PARAMETER_STRING, read_only=True))
        path = self.get_parameter("config").value or None
        try:
            self.soccer = SoccerConfig.from_yaml(path)
        except (OSError, ValueError, TypeError) as exc:
            raise NodeStartupError(f"learner: bad soccer config: {exc}") from None
        self.grid = soccer_grid(self.soccer)
        if self.grid.n_features != N_FEATURES:
            raise NodeStartupError(f"learner: grid has {self.grid.n_features} cells, the IRL topics carry {N_FEATURES}")

        from fuzzy_irl_ros_msgs.msg import FeatureExpectation, IrlStatus, RewardWeights
        from fuzzy_irl_ros_msgs.srv import ResetWorld
        from geometry_msgs.msg import PoseStamped
        from std_msgs.msg import Bool, Float64MultiArray, UInt8

        self._FeatureExpectation, self._UInt8, self._ResetWorld = FeatureExpectation, UInt8, ResetWorld
        self.pub_action = self.create_publisher(UInt8, ifc.ACTION, ifc.RELIABLE_STREAM)
        self.pub_mu = self.create_publisher(FeatureExpectation, ifc.LEARNER_MU, ifc.LATCHED)
        self.reset_client = self.create_client(ResetWorld, ifc.RESET_SERVICE)
        self.create_subscription(PoseStamped, ifc.ROBOT_POSE, self._on_robot, ifc.RELIABLE_STREAM)
        self.create_subscription(PoseStamped, ifc.BALL_POSE, self._on_ball, ifc.RELIABLE_STREAM)
        self.create_subscription(Bool, ifc.TERMINAL, self._on_terminal, ifc.RELIABLE_STREAM)
        self.create_subscription(Float64MultiArray, ifc.REWARD_WEIGHTS, self._on_weights, ifc.LATCHED)
        self.create_subscription(RewardWeights, ifc.REWARD_WEIGHTS_FULL, self._on_weights_full, ifc.LATCHED)
        self.create_subscription(IrlStatus, ifc.STATUS, self._on_status, ifc.LATCHED)
        self.create_subscription(Float64MultiArray, ifc.DEMO_STARTS, self._on_demo_starts, ifc.LATCHED)

        # lockstep frames (filled by the executor thread, consumed by the worker)
        self._cv = threading.Condition()
        self._robots: collections.deque = collections.deque()
        self._balls: collections.deque = collections.deque()
        self._terms: collections.deque = collections.deque()
        self._frames: collections.deque = collections.deque()
        # jobs
        self._job_cv = threading.Condition()
        self._pending = None  # (omega, tag or None, seq)
        self._seq = 0
        self._count = 0  # accepted ω vectors
        self._tags: collections.deque = collections.deque(maxlen=8)  # (iteration, weights array)
        self._done_tags: set = set()
        self._current = None  # ω being learned
        self._stop_phase = None
        self._closing = False
        self._demo = None  # (starts, expert touch steps) from /irl/demo_starts
        self._waiting_logged = False
        self.rejected_starts = 0
        self.steps_total = 0
        self.last_steps_per_s = None
        self.rejected_weights = 0
        self.worlds = int(self._p("worlds"))
        self.round_trips = 0  # lockstep requests answered (single world: resets + actions; batch: batch messages)
        self._batch = None  # _LearnerBatchClient when worlds > 1 (created lazily, re-created after a timeout)
        self._batch_verified = False
        self._worker = threading.Thread(target=self._run_worker, name="learner-lockstep", daemon=True)
        self._worker.start()
        self.get_logger().info(
            f"learner ready: {self._p('rounds_per_iteration')} rounds x {self._p('max_steps')} steps per iteration, "
            f"worlds={self.worlds} ({'single-world lockstep' if self.worlds == 1 else 'batched lockstep'}), "
            f"fuzzy={self._p('fuzzy')} warm_start={self._p('warm_start')}; waiting for the demonstration starts "
            f"on {ifc.DEMO_STARTS} and ω on {ifc.REWARD_WEIGHTS}")

    # ------------------------------------------------------------------ parameters
    def _p(self, name):
        return self.get_parameter(name).value

    def _on_set_parameters(self, params):
        for p in params:
            v = p.value
            if p.name in INT_PARAMS:
                _, lo, hi, _ = INT_PARAMS[p.name]
                if not isinstance(v, int) or isinstance(v, bool) or not lo <= v <= hi:
                    return SetParametersResult(successful=False, reason=f"{p.name} must be an integer in [{lo}, {hi}], got {v!r}")
            elif p.name in FLOAT_PARAMS:
                _, lo, hi, low_open, _ = FLOAT_PARAMS[p.name]
                ok = isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                if ok:
                    high_open = p.name in HIGH_OPEN
                    ok = (v > lo if low_open else v >= lo) and (v < hi if high_open else v <= hi)
                if not ok:
                    lb, hb = "(" if low_open else "[", ")" if p.name in HIGH_OPEN else "]"
                    return SetParametersResult(successful=False, reason=f"{p.name} must be a number in {lb}{lo}, {hi}{hb}, got {v!r}")
            elif p.name in BOOL_PARAMS:
                if not isinstance(v, bool):
                    return SetParametersResult(successful=False, reason=f"{p.name} must be a bool, got {v!r}")
        for p in params:
            if p.name == "fuzzy" and self.agent is not None and bool(p.value) != self.agent.fuzzy:
                self.get_logger().info(f"fuzzy={p.value}: takes effect at the next IRL iteration (Q restarts from zero)")
        return SetParametersResult(successful=True)

    # ------------------------------------------------------------------ IRL topics
    def _on_weights(self, msg) -> None:
        values = list(msg.data)
        reason = valid_vector(values, N_FEATURES)
        if reason is not None:
            self.rejected_weights += 1
            self.get_logger().warning(f"rejected reward weights on {ifc.REWARD_WEIGHTS}: {reason}; not applied")
            return
        omega = np.asarray(values, dtype=np.float64)
        with self._job_cv:
            busy = self._pending[0] if self._pending is not None else self._current
            if busy is not None and np.array_equal(busy, omega):
                return  # a re-publication of the ω in hand (e.g. a restarted coordinator)
            self._seq += 1
            self._count += 1
            self._pending = (omega, self._seq)
            self._job_cv.notify_all()
        self.get_logger().info(f"new reward weights accepted (|ω|={np.linalg.norm(omega):.4g})")

    def _on_demo_starts(self, msg) -> None:
        try:
            starts, steps = parse_demo_starts(msg.data)
            dims = [(d.label, d.size) for d in msg.layout.dim]
            if dims and (len(dims) != 2 or dims[1][1] != 6 or dims[0][1] != len(starts)):
                raise ValueError(f"layout {dims}, expected ('start', {len(starts)}) x ('value', 6)")
        except (TypeError, ValueError) as exc:
            self.rejected_starts += 1
            self.get_logger().warning(f"rejected demonstration starts on {ifc.DEMO_STARTS}: {exc}; not applied")
            return
        with self._job_cv:
            changed = self._demo is not None and self._demo != (starts, steps)
            self._demo = (starts, steps)
            self._job_cv.notify_all()
        self.get_logger().info(
            f"{len(starts)} demonstration starts{' (changed: used from the next iteration)' if changed else ''}; "
            f"expert steps to first touch {steps}")

    def _on_weights_full(self, msg) -> None:
        w = np.asarray(msg.weights, dtype=np.float64)
        if w.size == N_FEATURES and np.all(np.isfinite(w)):
            with self._job_cv:
                self._tags.append((int(msg.iteration), w))
                self._job_cv.notify_all()

    def _on_status(self, msg) -> None:
        if msg.phase in ("matched", "failed"):
            with self._job_cv:
                if self._stop_phase is None:
                    self.get_logger().info(f"coordinator reports phase {msg.phase} at iteration {msg.iteration}; learner idles")
                self._stop_phase = msg.phase
                self._job_cv.notify_all()

    def _tag_for(self, omega, wait_s: float = 0.5):
        deadline = time.monotonic() + wait_s
        with self._job_cv:
            while True:
                for it, w in reversed(self._tags):
                    if np.array_equal(w, omega):
                        return it
                left = deadline - time.monotonic()
                if left <= 0:
                    return None
                self._job_cv.wait(left)

    # ------------------------------------------------------------------ lockstep frames
    def _on_robot(self, msg) -> None:
        with self._cv:
            self._robots.append(msg)
            self._assemble()

    def _on_ball(self, msg) -> None:
        with self._cv:
            self._balls.append(msg)
            self._assemble()

    def _on_terminal(self, msg) -> None:
        with self._cv:
            self._terms.append(bool(msg.data))
            self._assemble()

    def _assemble(self) -> None:
        while self._robots and self._balls and self._terms:
            r, b = self._robots[0], self._balls[0]
            sr, sb = ifc.stamp_ns(r.header.stamp), ifc.stamp_ns(b.header.stamp)
            if sr != sb:  # resynchronise: drop the older one
                (self._robots if sr < sb else self._balls).popleft()
                continue
            self._robots.popleft()
            self._balls.popleft()
            term = self._terms.popleft()
            x, y, th = ifc.pose_xy_yaw(r)
            self._frames.append(((x, y, th), (b.pose.position.x, b.pose.position.y), term))
            self._cv.notify_all()

    def _clear_frames(self) -> None:
        with self._cv:
            self._robots.clear()
            self._balls.clear()
            self._terms.clear()
            self._frames.clear()

    def _next_frame(self):
        timeout = float(self._p("step_timeout_s"))
        deadline = time.monotonic() + timeout
        with self._cv:
            while not self._frames:
                left = deadline - time.monotonic()
                if left <= 0 or self._closing:
                    raise SimulatorTimeout(f"no pose pair from the simulator within {timeout:.3g} s")
                self._cv.wait(min(left, 0.5))
            return self._frames.popleft()

    def _reset(self, start):
        (rx, ry, rth), (bx, by) = start
        if not self.reset_client.service_is_ready():
            deadline = time.monotonic() + 30.0
            while not self.reset_client.wait_for_service(timeout_sec=1.0):
                if self._closing or time.monotonic() > deadline:
                    raise SimulatorTimeout(f"reset service {ifc.RESET_SERVICE} not available")
        req = self._ResetWorld.Request()
        req.robot.x, req.robot.y, req.robot.theta = float(rx), float(ry), float(rth)
        req.ball.x, req.ball.y = float(bx), float(by)
        req.randomize = False
        self._clear_frames()
        done = threading.Event()
        future = self.reset_client.call_async(req)
        future.add_done_callback(lambda _f: done.set())
        if not done.wait(float(self._p("step_timeout_s"))):
            self.reset_client.remove_pending_request(future)
            raise SimulatorTimeout("reset service did not answer")
        res = future.result()
        if res is None or not res.success:
            raise SimulatorTimeout(f"reset failed: {getattr(res, 'message', 'no response')}")
        self.round_trips += 1
        return self._next_frame()

    def _step(self, action: int):
        self.pub_action.publish(self._UInt8(data=int(action)))
        self.steps_total += 1
        self.round_trips += 1
        return self._next_frame()

    @staticmethod
    def _touched(ball0, ball) -> bool:
        """The robot has touched the ball (it moved more than TOUCH_EPS since the reset)."""
        return touch_index_of((ball0, ball)) is not None

    # ------------------------------------------------------------------ batched lockstep (worlds > 1)
    def _batch_client(self) -> "_LearnerBatchClient":
        """The batch client, checked once against the simulator: a reset of world 0 (accepted by a simulator
        with any number of worlds) must be answered with exactly ``worlds`` rows."""
        timeout = float(self._p("step_timeout_s"))
        if self._batch is None:
            self._batch = _LearnerBatchClient(self, self.worlds, timeout=timeout)
            self._batch_verified = False
        client = self._batch
        client.timeout = timeout
        if not self._batch_verified:
            try:
                client.wait_for_simulator(timeout=30.0)
            except BatchTimeout as exc:
                raise SimulatorTimeout(str(exc)) from None
            self._batch_request(client.reset, {0: ((0.0, 0.0, 0.0), (0.5, 0.0))})
            self._batch_verified = True
        return client

    def _drop_batch_client(self) -> None:
        """After a timeout the client's request/answer pairing is lost: start over with a new one."""
        client, self._batch, self._batch_verified = self._batch, None, False
        if client is not None:
            for destroy, ent in ((self.destroy_publisher, client.pub_action), (self.destroy_publisher, client.pub_reset),
                                 (self.destroy_subscription, client.sub_state)):
                try:
                    destroy(ent)
                except Exception:  # pragma: no cover - best effort
                    pass

    def _batch_request(self, fn, arg) -> np.ndarray:
        client = self._batch
        try:
            rows = fn(arg)
        except BatchTimeout as exc:
            other = client.other_worlds
            self._drop_batch_client()
            if other is not None:
                raise SimulatorTimeout(
                    f"the simulator runs {other} batch worlds but the learner has worlds={self.worlds}: start "
                    f"both with the same worlds (simulator -p worlds:={self.worlds})") from None
            raise SimulatorTimeout(f"batched lockstep: {exc}") from None
        self.round_trips += 1
        return rows

    @staticmethod
    def _moved(ball0, ball) -> bool:
        """= _touched(ball0, ball) (the ball moved more than TOUCH_EPS since the reset), without numpy."""
        return math.hypot(ball[0] - ball0[0], ball[1] - ball0[1]) > TOUCH_EPS

    @staticmethod
    def _row_frame(row):
        """(robot pose, ball xy, terminal) of one batch state row, as a single-world frame."""
        return ((float(row[ifc.B_ROBOT_X]), float(row[ifc.B_ROBOT_Y]), float(row[ifc.B_ROBOT_THETA])),
                (float(row[ifc.B_BALL_X]), float(row[ifc.B_BALL_Y])), bool(row[ifc.B_TERMINAL]))

    def _train_batched(self, agent, reward, starts, rounds: int, max_steps: int, gamma: float, seq) -> int:
        """``rounds`` ε-greedy rounds on the N batch worlds, up to N at once: a world that finishes its round
        (touch, max_steps, terminal) is reset to the start of the next round not yet begun (round r from
        demo start r mod k) or held once all have begun. Per round trip: ε-greedy actions of the running
        worlds (in world order), one batch step, then their updates (in world order) — each transition
        exactly as in the single-world loop. Returns the number of touches."""
        client = self._batch_client()
        hold = ifc.BATCH_HOLD
        n = client.n
        x = [None] * n  # current state per running world (None = not running)
        ball0 = [None] * n
        steps = [0] * n
        next_round, touches = 0, 0
        to_reset = {}

        def assign(i: int) -> None:
            nonlocal next_round
            x[i] = None
            if next_round < rounds:
                to_reset[i] = starts[next_round % len(starts)]
                next_round += 1

        for i in range(min(n, rounds)):
            assign(i)
        while True:
            while to_reset:
                self._check_abort(seq)
                batch, to_reset = to_reset, {}
                rows = self._batch_request(client.reset, batch).tolist()
                for i in sorted(batch):
                    pose, b0, term = self._row_frame(rows[i])
                    if term:  # as the single-world loop: a round starting terminal takes no step
                        assign(i)
                        continue
                    x[i], ball0[i], steps[i] = relative_ball_from(pose, b0), b0, 0
            running = [i for i in range(n) if x[i] is not None]
            if not running:
                return touches
            codes = [hold] * n
            for i in running:
                codes[i] = agent.act(x[i])
            rows = self._batch_request(client.step, codes).tolist()
            self.steps_total += len(running)
            for i in running:
                pose, ball, term = self._row_frame(rows[i])
                a, xi = codes[i], x[i]
                x2 = relative_ball_from(pose, ball)
                steps[i] += 1
                if self._moved(ball0[i], ball):  # absorbing touch state: R(x') + γ R(x') + …
                    agent.update(xi, a, reward(x2) / (1.0 - gamma), x2, True)
                    touches += 1
                    assign(i)
                    continue
                agent.update(xi, a, reward(x2), x2, False)  # cut-off (max_steps / other terminal) bootstraps
                x[i] = x2
                if term or steps[i] >= max_steps:
                    assign(i)

    def _evaluate_batched(self, agent, starts, caps, seq):
        """Greedy rollouts from every demo start, up to N at once (world j of a chunk from start j): no
        exploration, no learning, so each rollout is exactly the sequential one. Same outputs as the
        single-world evaluation: (state lists, touched flags, robot xy lists)."""
        client = self._batch_client()
        n = client.n
        trajs, touched, xys = [], [], []
        for c0 in range(0, len(starts), n):
            self._check_abort(seq)
            chunk = list(zip(starts[c0:c0 + n], caps[c0:c0 + n]))
            rows = self._batch_request(client.reset, {j: start for j, (start, _) in enumerate(chunk)})
            states, xy, hit, ball0, live = [], [], [], [], []
            for j, (_, cap) in enumerate(chunk):
                pose, b0, term = self._row_frame(rows[j])
                states.append([relative_ball_from(pose, b0)])
                xy.append([pose[:2]])
                hit.append(False)
                ball0.append(b0)
                live.append(not term and cap > 0)
            while any(live):
                codes = [ifc.BATCH_HOLD] * n
                running = [j for j in range(len(chunk)) if live[j]]
                for j in running:
                    codes[j] = agent.greedy(states[j][-1])
                rows = self._batch_request(client.step, codes).tolist()
                self.steps_total += len(running)
                for j in running:
                    pose, ball, term = self._row_frame(rows[j])
                    states[j].append(relative_ball_from(pose, ball))
                    xy[j].append(pose[:2])
                    if self._moved(ball0[j], ball):
                        hit[j] = True
                        live[j] = False
                    elif term or len(states[j]) - 1 >= chunk[j][1]:
                        live[j] = False
            trajs += states
            touched += hit
            xys += xy
        return trajs, touched, xys

    # ------------------------------------------------------------------ worker
    def _run_worker(self) -> None:
        last_seq = 0
        while True:
            with self._job_cv:
                while not self._closing and (self._pending is None or self._pending[1] == last_seq
                                             or self._stop_phase is not None or self._demo is None):
                    if self._demo is None and self._pending is not None and not self._waiting_logged:
                        self._waiting_logged = True
                        self.get_logger().info(f"ω received; waiting for the demonstration starts on {ifc.DEMO_STARTS}")
                    self._job_cv.wait(0.5)
                if self._closing:
                    return
                omega, seq = self._pending
                self._pending = None
                self._current = omega
                last_seq = seq
            try:
                self._iteration(omega, seq)
            except Aborted:
                self.get_logger().info("IRL iteration aborted: newer reward weights arrived")
            except SimulatorTimeout as exc:
                if self._closing:
                    return
                self.get_logger().error(f"lockstep failed: {exc}; waiting for the next ω")
            except Exception as exc:  # keep the node alive, one line
                if self._closing:
                    return
                self.get_logger().error(f"learner iteration failed: {type(exc).__name__}: {exc}")
            finally:
                with self._job_cv:
                    self._current = None

    def _check_abort(self, seq) -> None:
        with self._job_cv:
            if self._closing or self._stop_phase is not None or (self._pending is not None and self._pending[1] != seq):
                raise Aborted()

    def _make_agent(self) -> None:
        cfg = QLearningConfig(alpha=float(self._p("alpha")), gamma=float(self._p("gamma")),
                              epsilon=float(self._p("epsilon")), warm_start=bool(self._p("warm_start")))
        fuzzy = bool(self._p("fuzzy"))
        if self.agent is None or self.agent.fuzzy != fuzzy or not cfg.warm_start:
            self.agent = GridQAgent(self.grid, 4, cfg, fuzzy=fuzzy, seed=int(self._p("seed")))
        else:
            self.agent.config = cfg

    def _iteration(self, omega: np.ndarray, seq: int) -> None:
        tag = self._tag_for(omega)
        t0 = time.monotonic()
        steps0, trips0 = self.steps_total, self.round_trips
        self._make_agent()
        agent = self.agent
        gamma = agent.config.gamma
        with self._job_cv:
            starts, expert_steps = self._demo
        caps = match_caps(expert_steps, float(self._p("tolerance")))
        rounds, max_steps = int(self._p("rounds_per_iteration")), int(self._p("max_steps"))

        def reward(x) -> float:
            cells, weights = agent.active(x)
            return float(weights @ omega[cells])

        batched = self.worlds > 1
        train = self._train_batched if batched else self._train_single
        touches = train(agent, reward, starts, rounds, max_steps, gamma, seq)
        train_steps = self.steps_total - steps0
        evaluate = self._evaluate_batched if batched else self._evaluate_single
        trajs, touched, xys = evaluate(agent, starts, caps, seq)
        lockstep_s = time.monotonic() - t0
        self._check_abort(seq)
        cfg, fuzzy = self.soccer, agent.fuzzy
        mu = absorbing_mu(lambda x: soccer_phi(x, self.grid, cfg, fuzzy), trajs, touched, gamma, True)
        touch_steps = [len(t) - 1 for t in trajs]
        touch_cells = [int(state_cell(t[-1][0], t[-1][1], cfg)) for t in trajs]
        matched = frontal_touch_match(touched, touch_steps, touch_cells, caps, cfg.n_angle_bins,
                                      cfg.n_distance_bins, int(self._p("front_bins")))
        iteration = tag if tag is not None else self._count
        msg = self._FeatureExpectation()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.header.frame_id = ifc.FRAME_ID
        msg.source = self._FeatureExpectation.SOURCE_LEARNER
        msg.iteration = int(iteration)
        msg.mu = [float(v) for v in mu]
        msg.episodes = len(trajs)
        msg.matched = bool(matched)
        msg.trajectory_xy = [float(v) for p in xys[0] for v in p]
        msg.trajectory_cells = [int(state_cell(a, d, cfg)) for a, d in trajs[0]]
        self.pub_mu.publish(msg)
        dt = time.monotonic() - t0
        steps = self.steps_total - steps0
        trips = self.round_trips - trips0
        self.last_steps_per_s = steps / max(lockstep_s, 1e-9)
        outcome = ", ".join(f"{s}/{c}{'' if h else ' no touch'}" for s, c, h in zip(touch_steps, caps, touched))
        self.get_logger().info(
            f"iteration {iteration}: {rounds} rounds ({touches} touched), {train_steps} training + "
            f"{steps - train_steps} eval steps in {dt:.1f} s; lockstep {self.last_steps_per_s:.0f} steps/s "
            f"({self.worlds} world{'s' if batched else ''}, {trips} round trips, {trips / max(lockstep_s, 1e-9):.0f}/s); "
            f"greedy steps/cap per start: {outcome}; matched={matched}")

    def _train_single(self, agent, reward, starts, rounds: int, max_steps: int, gamma: float, seq) -> int:
        """``rounds`` ε-greedy rounds one after the other on the single lockstep world. Returns the touches."""
        touches = 0
        for r in range(rounds):
            self._check_abort(seq)
            pose, ball0, term = self._reset(starts[r % len(starts)])
            x = relative_ball_from(pose, ball0)
            for _ in range(max_steps):
                if term:
                    break
                a = agent.act(x)
                pose, ball, term = self._step(a)
                x2 = relative_ball_from(pose, ball)
                if self._touched(ball0, ball):  # absorbing touch state: R(x') + γ R(x') + …
                    agent.update(x, a, reward(x2) / (1.0 - gamma), x2, True)
                    touches += 1
                    break
                agent.update(x, a, reward(x2), x2, False)  # cut-off (max_steps / other terminal) bootstraps
                x = x2
        return touches

    def _evaluate_single(self, agent, starts, caps, seq):
        """Greedy evaluation from every demo start, as experiments.soccer.greedy_rollout (single world)."""
        trajs, touched, xys = [], [], []
        for start, cap in zip(starts, caps):
            self._check_abort(seq)
            pose, ball0, term = self._reset(start)
            states, xy, hit = [relative_ball_from(pose, ball0)], [pose[:2]], False
            for _ in range(cap):
                if term:
                    break
                pose, ball, term = self._step(agent.greedy(states[-1]))
                states.append(relative_ball_from(pose, ball))
                xy.append(pose[:2])
                if self._touched(ball0, ball):
                    hit = True
                    break
            trajs.append(states)
            touched.append(hit)
            xys.append(xy)
        return trajs, touched, xys

    def close(self) -> None:
        with self._job_cv:
            self._closing = True
            self._job_cv.notify_all()
        with self._cv:
            self._cv.notify_all()
        self._worker.join(timeout=2.0)


def main(args=None):
    import sys

    # The lockstep worker thread and the executor thread hand over the GIL every step;
    # Python's default 5 ms switch interval would cap the lockstep at ~100 steps/s.
    sys.setswitchinterval(0.0002)
    return run_node(LearnerNode, args)


if __name__ == "__main__":
    import sys

    sys.exit(main())

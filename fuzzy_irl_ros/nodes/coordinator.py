"""coordinator: the IRL update (engine.loop.IrlLoop) between the demonstrations and the learner.

Topics (names in :mod:`fuzzy_irl_ros.nodes.interfaces`)
-------------------------------------------------------
subscribed
  ``/demo/soccer/robot_pose``, ``/demo/soccer/ball_pose``  PoseStamped (expert_player replay)
  ``/demo/soccer/episode``        std_msgs/UInt32: an episode starts (delimits episodes)
  ``/demo/soccer/episode_start``  std_msgs/Header (optional): the stamp of the episode's first
                                  pose pair; when present, episodes are split by pose stamps
                                  (robust to cross-topic delivery order), else by arrival order
  ``/irl/learner_feature_expectations``  FeatureExpectation from the learner (LATCHED)
published
  ``/irl/reward_weights``       std_msgs/Float64MultiArray, 180 values, layout dims
                                ``angle`` (18) and ``distance`` (10); LATCHED
  ``/irl/reward_weights_full``  fuzzy_irl_ros_msgs/RewardWeights (iteration = the IRL
                                iteration that will evaluate this ω); LATCHED
  ``/irl/status``               fuzzy_irl_ros_msgs/IrlStatus, every ``status_period_s`` and
                                on every iteration; LATCHED
  ``/irl/expert_feature_expectations``  FeatureExpectation (source expert) once μ_E is built
  ``/irl/demo_starts``          std_msgs/Float64MultiArray, LATCHED, layout ("start", k) ×
                                ("value", 6): robot x, y, θ, ball x, y, T_E (the expert's steps to
                                its first touch) of the k demonstrations μ_E is built from; the
                                learner trains and evaluates from exactly these starts
parameter ``reward_weights`` (double array): the current ω, set by the node each iteration
(so it appears on /parameter_events); setting it from outside is rejected.

Flow
----
1. Phase ``waiting_for_demonstrations``: demo episodes are collected; an episode is complete
   when the next one starts or no demo message came for ``demo_idle_s``. Episodes with fewer
   than ``min_episode_poses`` pose pairs are ignored (the simulator's start-up episode 0).
2. The task is the batch soccer experiment's (:mod:`fuzzy_irl_ros.experiments.soccer`):
   each episode is cut at the expert's first touch of the ball, T_E = ``touch_index_of``
   (ball moved > TOUCH_EPS; episodes without a touch are skipped). With ≥ ``demo_episodes``
   such episodes complete and the demo stream idle for ``demo_idle_s``, the first
   ``demo_episodes`` of them are used: μ_E = ``absorbing_mu`` over x_0 … x_{T_E} (eq. 3 with
   the absorbing-touch tail γ^{T+1}/(1−γ)·φ(x_T), discount ``gamma`` = the learner's γ,
   x_t = relative_ball_from(robot pose, ball), φ = ``soccer_phi``: fuzzy memberships if
   ``fuzzy_features`` else one-hot cells), and their start poses + T_E are published on
   ``/irl/demo_starts``. An IrlLoop(``method``) is created; ω₀ is published for iteration 1.
   Later demo episodes are ignored.
3. Each learner μ with ``iteration == loop.iteration + 1`` (or 0 = untagged) of the right
   length and finite: ``loop.observe(PolicyEvaluation(μ, cells, goal, steps), matched=msg.matched)``,
   checkpoint, then publish the new ω (and status). A μ of another iteration is stale and
   ignored (info); a malformed one is rejected with a warning.
4. ``matched`` from the learner (from every demo start its greedy policy touched the ball
   with its front within ceil((1 + tol)·T_E) steps: ``experiments.soccer.frontal_touch_match``)
   ends the run: phase ``matched``; ``max_iterations`` without a
   match: phase ``failed``.

Checkpoint (``checkpoint`` path, empty = none): JSON {IrlLoop.state_dict(), μ_E, demo
starts, demo episode count, last Δμ/dissimilarity}, written after every iteration to a temp file in the
same directory, fsynced, then renamed over the old one. On start an existing checkpoint is
resumed (the method and loop come from it); its demo starts and ω are republished, and the learner's latched
μ for that iteration — if it was published while the coordinator was down — is then
counted, so no iteration is lost.

Parameters: see ``config/coordinator.yaml``.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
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
from rclpy.parameter import Parameter

from ..engine.loop import METHODS, IrlLoop, PolicyEvaluation
from ..engine.readings import get_reading
from ..envs.soccer import SoccerConfig, relative_ball_from, state_cell
from ..experiments.soccer import absorbing_mu, soccer_phi, touch_index_of
from ..graph.soccer_defs import DIMS, N_FEATURES, demo_starts_array, parse_demo_starts, soccer_grid, valid_vector
from . import interfaces as ifc
from ._node_main import FinishMixin, NodeStartupError, run_node

IRL_METHODS = ("projection", "ensemble", "dissimilarity", "fuzzy")
CHECKPOINT_VERSION = 2  # 2: task = batch soccer experiment (demo starts, touch-truncated μ_E)


def _desc(description, ptype, **kw):
    return ParameterDescriptor(description=description, type=ptype, **kw)


class CoordinatorNode(FinishMixin, Node):
    NODE_NAME = "coordinator"

    def __init__(self):
        super().__init__(self.NODE_NAME)
        self._internal_set = True  # declarations pass
        self.add_on_set_parameters_callback(self._on_set_parameters)
        P = ParameterType
        self.declare_parameter("method", "fuzzy", _desc(
            "IRL update rule: projection, ensemble, dissimilarity or fuzzy", P.PARAMETER_STRING, read_only=True,
            additional_constraints="one of: " + ", ".join(IRL_METHODS)))
        self.declare_parameter("fuzzy_features", True, _desc(
            "μ_E over fuzzy memberships (true) or one-hot cells (false); must match the learner's fuzzy",
            P.PARAMETER_BOOL, read_only=True))
        self.declare_parameter("reading", "ours", _desc(
            "engine.readings reading for the rule options (ours, paper)", P.PARAMETER_STRING, read_only=True))
        self.declare_parameter("demo_episodes", 3, _desc(
            "demonstration episodes (each with a touch of the ball) that μ_E and the learner's starts come from; "
            "IRL starts once that many are complete", P.PARAMETER_INTEGER,
            integer_range=[IntegerRange(from_value=1, to_value=100000, step=1)]))
        self.declare_parameter("min_episode_poses", 2, _desc(
            "pose pairs an episode needs to count", P.PARAMETER_INTEGER,
            integer_range=[IntegerRange(from_value=1, to_value=100000, step=1)]))
        self.declare_parameter("gamma", 0.9, _desc(
            "discount of μ_E (eq. 3), in [0, 1); must equal the learner's gamma", P.PARAMETER_DOUBLE,
            floating_point_range=[FloatingPointRange(from_value=0.0, to_value=1.0, step=0.0)]))
        self.declare_parameter("max_iterations", 100, _desc(
            "IRL iterations without a match before phase failed", P.PARAMETER_INTEGER,
            integer_range=[IntegerRange(from_value=1, to_value=1000000, step=1)]))
        self.declare_parameter("epsilon", 1e-3, _desc(
            "‖Δμ‖ threshold recorded as epsilon_at (informative)", P.PARAMETER_DOUBLE,
            floating_point_range=[FloatingPointRange(from_value=0.0, to_value=1e9, step=0.0)]))
        self.declare_parameter("seed", 0, _desc("seed of ω₀ (random init readings)", P.PARAMETER_INTEGER))
        self.declare_parameter("demo_idle_s", 1.5, _desc(
            "no demo message for this long closes the open episode / lets IRL start", P.PARAMETER_DOUBLE,
            floating_point_range=[FloatingPointRange(from_value=0.01, to_value=3600.0, step=0.0)]))
        self.declare_parameter("status_period_s", 1.0, _desc(
            "IrlStatus publication period", P.PARAMETER_DOUBLE,
            floating_point_range=[FloatingPointRange(from_value=0.01, to_value=3600.0, step=0.0)]))
        self.declare_parameter("checkpoint", "", _desc(
            "checkpoint JSON path (empty: no checkpoint); resumed on start if it exists",
            P.PARAMETER_STRING, read_only=True))
        self.declare_parameter("config", "", _desc(
            "soccer world YAML (grid); empty = packaged config/soccer.yaml", P.PARAMETER_STRING, read_only=True))
        self.declare_parameter("reward_weights", [0.0] * N_FEATURES, _desc(
            "current ω (180 values, angle-major 18 x 10); written by the coordinator every iteration",
            P.PARAMETER_DOUBLE_ARRAY))
        self._internal_set = False

        try:
            self.soccer = SoccerConfig.from_yaml(self.get_parameter("config").value or None)
        except (OSError, ValueError, TypeError) as exc:
            raise NodeStartupError(f"coordinator: bad soccer config: {exc}") from None
        self.grid = soccer_grid(self.soccer)
        self.method = self.get_parameter("method").value
        self.checkpoint_path = self.get_parameter("checkpoint").value

        from fuzzy_irl_ros_msgs.msg import FeatureExpectation, IrlStatus, RewardWeights
        from geometry_msgs.msg import PoseStamped
        from std_msgs.msg import Float64MultiArray, Header, MultiArrayDimension, UInt32

        self._FE, self._Status, self._RW = FeatureExpectation, IrlStatus, RewardWeights
        self._F64, self._Dim = Float64MultiArray, MultiArrayDimension
        self.pub_omega = self.create_publisher(Float64MultiArray, ifc.REWARD_WEIGHTS, ifc.LATCHED)
        self.pub_omega_full = self.create_publisher(RewardWeights, ifc.REWARD_WEIGHTS_FULL, ifc.LATCHED)
        self.pub_status = self.create_publisher(IrlStatus, ifc.STATUS, ifc.LATCHED)
        self.pub_expert_mu = self.create_publisher(FeatureExpectation, ifc.EXPERT_MU, ifc.LATCHED)
        self.pub_demo_starts = self.create_publisher(Float64MultiArray, ifc.DEMO_STARTS, ifc.LATCHED)
        d = ifc.DEMO_PREFIX
        self.create_subscription(PoseStamped, d + ifc.ROBOT_POSE, self._on_demo_robot, ifc.RELIABLE_STREAM)
        self.create_subscription(PoseStamped, d + ifc.BALL_POSE, self._on_demo_ball, ifc.RELIABLE_STREAM)
        self.create_subscription(UInt32, d + ifc.EPISODE, self._on_demo_episode, ifc.LATCHED)
        self.create_subscription(Header, d + ifc.EPISODE_START, self._on_demo_episode_start, ifc.LATCHED)

        # demonstrations
        self._robot: dict[int, tuple] = {}
        self._ball: dict[int, tuple] = {}
        self._arrival: list[list[int]] = [[]]  # stamps per episode by arrival order
        self._starts: list[int] = []  # episode_start stamps
        self._last_demo = None
        self._demo_count = 0
        self._waiting_logged = 0.0
        # IRL
        self.loop: IrlLoop | None = None
        self.mu_expert = None
        self.demo_starts: list = []  # ((rx, ry, rθ), (bx, by)) per demo used
        self.demo_touch_steps: list[int] = []  # T_E per demo used
        self.last_delta = float("nan")
        self.last_dissimilarity = float("nan")
        self.last_matched = False
        self.rejected_mu = 0
        if self.checkpoint_path and os.path.exists(self.checkpoint_path):
            self._resume()
        self.create_subscription(FeatureExpectation, ifc.LEARNER_MU, self._on_learner_mu, ifc.LATCHED)
        self.create_timer(float(self.get_parameter("status_period_s").value), self._on_timer)
        if self.loop is None:
            self.get_logger().info(
                f"method={self.method}: waiting for {self.get_parameter('demo_episodes').value} demonstration "
                f"episodes on {d}{ifc.ROBOT_POSE}, {d}{ifc.BALL_POSE}, {d}{ifc.EPISODE}")
            self._publish_status()

    # ------------------------------------------------------------------ parameters
    def _on_set_parameters(self, params):
        for p in params:
            v = p.value
            if p.name == "reward_weights":
                if not self._internal_set:
                    return SetParametersResult(successful=False,
                                               reason="reward_weights is an output of the coordinator (ω); it cannot be set")
                continue
            if p.name == "method" and v not in IRL_METHODS:
                return SetParametersResult(successful=False, reason=f"method must be one of {', '.join(IRL_METHODS)}, got {v!r}")
            if p.name == "reading":
                try:
                    get_reading(v)
                except ValueError as exc:
                    return SetParametersResult(successful=False, reason=str(exc))
            if p.name == "gamma" and not (isinstance(v, float) and 0.0 <= v < 1.0):
                return SetParametersResult(successful=False, reason=f"gamma must be in [0, 1), got {v!r}")
            if p.name in ("demo_idle_s", "status_period_s") and not (isinstance(v, float) and math.isfinite(v) and v > 0):
                return SetParametersResult(successful=False, reason=f"{p.name} must be a positive number, got {v!r}")
            if p.name in ("demo_episodes", "min_episode_poses", "max_iterations") and not (
                    isinstance(v, int) and not isinstance(v, bool) and v >= 1):
                return SetParametersResult(successful=False, reason=f"{p.name} must be an integer >= 1, got {v!r}")
            if p.name in ("gamma", "demo_episodes") and getattr(self, "loop", None) is not None:
                return SetParametersResult(successful=False, reason=f"{p.name} cannot change once μ_E is built")
        return SetParametersResult(successful=True)

    def _p(self, name):
        return self.get_parameter(name).value

    # ------------------------------------------------------------------ demonstrations
    def _touch(self) -> None:
        self._last_demo = time.monotonic()

    def _on_demo_robot(self, msg) -> None:
        if self.loop is not None:
            return
        s = ifc.stamp_ns(msg.header.stamp)
        self._robot[s] = ifc.pose_xy_yaw(msg)
        self._arrival[-1].append(s)
        self._touch()

    def _on_demo_ball(self, msg) -> None:
        if self.loop is not None:
            return
        self._ball[ifc.stamp_ns(msg.header.stamp)] = (msg.pose.position.x, msg.pose.position.y)
        self._touch()

    def _on_demo_episode(self, msg) -> None:
        if self.loop is not None:
            return
        if self._arrival[-1]:
            self._arrival.append([])
        self._touch()

    def _on_demo_episode_start(self, msg) -> None:
        if self.loop is not None:
            return
        s = ifc.stamp_ns(msg.stamp)
        if s not in self._starts:
            self._starts.append(s)
            self._starts.sort()
        self._touch()

    def _episodes(self, idle: bool) -> list[list[tuple]]:
        """Complete episodes as lists of (robot pose, ball xy), in stamp order."""
        stamps = sorted(s for s in self._robot if s in self._ball)
        if self._starts:
            bounds = self._starts + [None]
            groups = []
            for k, lo in enumerate(self._starts):
                hi = bounds[k + 1]
                if hi is None and not idle:
                    break
                groups.append([s for s in stamps if s >= lo and (hi is None or s < hi)])
        else:
            groups = self._arrival if idle else self._arrival[:-1]
            have = set(stamps)
            groups = [sorted(s for s in g if s in have) for g in groups]
        need = int(self._p("min_episode_poses"))
        return [[(self._robot[s], self._ball[s]) for s in g] for g in groups if len(g) >= need]

    def _try_start(self) -> None:
        idle = self._last_demo is not None and time.monotonic() - self._last_demo >= float(self._p("demo_idle_s"))
        episodes = self._episodes(idle)
        usable = []  # (episode, T_E): episodes in which the expert touched the ball
        for ep in episodes:
            t = touch_index_of([b for _p, b in ep])
            if t is not None:
                usable.append((ep, t))
        self._demo_count = len(usable)
        need = int(self._p("demo_episodes"))
        if len(usable) < need or not idle:
            now = time.monotonic()
            if now - self._waiting_logged > 5.0:
                self._waiting_logged = now
                skipped = len(episodes) - len(usable)
                self.get_logger().info(f"waiting for demonstrations: {len(usable)}/{need} complete episodes with a "
                                       f"touch of the ball{f' ({skipped} without a touch skipped)' if skipped else ''}")
            return
        used = usable[:need]
        gamma, fuzzy = float(self._p("gamma")), bool(self._p("fuzzy_features"))
        trajs = [[relative_ball_from(p, b) for p, b in ep[: t + 1]] for ep, t in used]
        self.mu_expert = absorbing_mu(lambda x: soccer_phi(x, self.grid, self.soccer, fuzzy), trajs,
                                      [True] * len(trajs), gamma, True)
        self.demo_starts = [(tuple(ep[0][0]), tuple(ep[0][1])) for ep, _t in used]
        self.demo_touch_steps = [int(t) for _ep, t in used]
        reading = get_reading(self._p("reading"))
        self.loop = IrlLoop(self.method, self.mu_expert, lambda ev: bool(ev.goal_reached),
                            rule_options=reading.rule_options(self.method),
                            max_iterations=int(self._p("max_iterations")), epsilon=float(self._p("epsilon")),
                            seed=int(self._p("seed")))
        self.get_logger().info(
            f"μ_E from the first {len(used)} of {len(usable)} demonstration episodes, each up to the expert's first "
            f"touch (steps {self.demo_touch_steps}, absorbing touch, γ={gamma}, {'fuzzy' if fuzzy else 'crisp'} "
            f"features); demo starts on {ifc.DEMO_STARTS}; IRL starts, method {self.method}")
        msg = self._FE()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.header.frame_id = ifc.FRAME_ID
        msg.source = self._FE.SOURCE_EXPERT
        msg.mu = [float(v) for v in self.mu_expert]
        msg.episodes = len(used)
        first, t = used[0]
        msg.trajectory_xy = [float(v) for p, _b in first[: t + 1] for v in p[:2]]
        msg.trajectory_cells = [int(state_cell(a, d, self.soccer)) for a, d in trajs[0]]
        self._expert_msg = msg
        self.pub_expert_mu.publish(msg)
        self._publish_demo_starts()
        self._save()
        self._publish_omega()
        self._publish_status()

    def _publish_demo_starts(self) -> None:
        self.pub_demo_starts.publish(demo_starts_array(self._F64, self._Dim, self.demo_starts, self.demo_touch_steps))

    # ------------------------------------------------------------------ learner
    def _on_learner_mu(self, msg) -> None:
        reason = valid_vector(list(msg.mu), N_FEATURES)
        if reason is None and msg.source and msg.source != self._FE.SOURCE_LEARNER:
            reason = f"source {msg.source!r}, expected {self._FE.SOURCE_LEARNER!r}"
        if reason is not None:
            self.rejected_mu += 1
            self.get_logger().warning(f"rejected learner feature expectations (iteration {msg.iteration}): {reason}; not applied")
            return
        if self.loop is None:
            self.get_logger().info("learner μ before μ_E exists: ignored")
            return
        if self.loop.done:
            return
        expected = self.loop.iteration + 1
        if msg.iteration not in (0, expected):
            self.get_logger().info(f"stale learner μ for iteration {msg.iteration} (expecting {expected}): ignored")
            return
        cells = list(msg.trajectory_cells)
        ev = PolicyEvaluation(np.asarray(msg.mu, dtype=np.float64), cells, bool(msg.matched), len(cells))
        rec = self.loop.observe(ev, matched=bool(msg.matched))
        self.last_delta = rec.delta_mu_norm
        self.last_matched = rec.matched
        self.last_dissimilarity = self._dissimilarity(ev.mu, rec.stats)
        self.last_learner_xy = list(msg.trajectory_xy)
        self._save()
        self._set_omega_param()
        if not self.loop.done:
            self._publish_omega()
        self._publish_status()
        self.get_logger().info(
            f"iteration {rec.iteration}: ‖Δμ‖={rec.delta_mu_norm:.4f} dissimilarity={self.last_dissimilarity:.4f} "
            f"matched={rec.matched} phase={self._phase()}")

    def _dissimilarity(self, mu, stats) -> float:
        if "dissimilarity" in stats:
            return float(stats["dissimilarity"])
        rng = np.maximum(np.abs(self.mu_expert), np.abs(mu))
        safe = np.where(rng > 0, rng, 1.0)
        return float(np.sqrt(np.mean(np.where(rng > 0, (self.mu_expert - mu) / safe, 0.0) ** 2)))

    # ------------------------------------------------------------------ publishing
    def _phase(self) -> str:
        S = self._Status
        if self.loop is None:
            return S.PHASE_WAITING_FOR_DEMONSTRATIONS
        if self.loop.matched_at is not None:
            return S.PHASE_MATCHED
        if self.loop.done:
            return S.PHASE_FAILED
        return S.PHASE_LEARNING

    def _publish_status(self) -> None:
        msg = self._Status()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.iteration = int(self.loop.iteration) if self.loop is not None else 0
        msg.method = self.method
        msg.delta_mu_norm = float(self.last_delta)
        msg.dissimilarity = float(self.last_dissimilarity)
        msg.matched = bool(self.last_matched)
        msg.phase = self._phase()
        self.pub_status.publish(msg)

    def _publish_omega(self) -> None:
        omega = self.loop.omega
        self._set_omega_param()
        full = self._RW()
        full.header.stamp = self.get_clock().now().to_msg()
        full.iteration = int(self.loop.iteration + 1)
        full.method = self.method
        full.dimension_names = [n for n, _ in DIMS]
        full.grid_shape = [int(k) for _, k in DIMS]
        full.weights = [float(w) for w in omega]
        self.pub_omega_full.publish(full)  # first, so the learner can tag the plain ω
        self.pub_omega.publish(ifc.reward_weights_array(self._F64, self._Dim, omega, DIMS))

    def _set_omega_param(self) -> None:
        self._internal_set = True
        try:
            self.set_parameters([Parameter("reward_weights", Parameter.Type.DOUBLE_ARRAY,
                                           [float(w) for w in self.loop.omega])])
        finally:
            self._internal_set = False

    def _on_timer(self) -> None:
        if self.loop is None:
            self._try_start()
        self._publish_status()

    # ------------------------------------------------------------------ checkpoint
    def _save(self) -> None:
        if not self.checkpoint_path:
            return
        state = {
            "version": CHECKPOINT_VERSION,
            "loop": self.loop.state_dict(),
            "mu_expert": [float(v) for v in self.mu_expert],
            "demo_episodes": self._demo_count,
            "demo_starts": [float(v) for v in demo_starts_array(self._F64, self._Dim, self.demo_starts,
                                                                 self.demo_touch_steps).data],
            "fuzzy_features": bool(self._p("fuzzy_features")),
            "gamma": float(self._p("gamma")),
            "last_delta": self.last_delta,
            "last_dissimilarity": self.last_dissimilarity,
            "last_matched": self.last_matched,
        }
        directory = os.path.dirname(os.path.abspath(self.checkpoint_path))
        os.makedirs(directory, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=".coordinator-", suffix=".json.tmp", dir=directory)
        try:
            with os.fdopen(fd, "w") as f:
                json.dump(state, f, allow_nan=True)
                f.flush()
                os.fsync(f.fileno())
            os.replace(tmp, self.checkpoint_path)
        except BaseException:
            try:
                os.unlink(tmp)
            except OSError:
                pass
            raise

    def _resume(self) -> None:
        try:
            with open(self.checkpoint_path) as f:
                state = json.load(f)
            if state.get("version") != CHECKPOINT_VERSION:
                raise ValueError(f"version {state.get('version')!r}, this coordinator writes {CHECKPOINT_VERSION} "
                                 "(older checkpoints use another task definition: delete it to start over)")
            loop = IrlLoop.from_state_dict(state["loop"], lambda ev: bool(ev.goal_reached))
            mu_e = np.asarray(state["mu_expert"], dtype=np.float64)
            self.demo_starts, self.demo_touch_steps = parse_demo_starts(state["demo_starts"])
        except (OSError, ValueError, KeyError, TypeError) as exc:
            raise NodeStartupError(f"coordinator: cannot resume checkpoint {self.checkpoint_path}: {exc}") from None
        if loop.method != self.method:
            self.get_logger().warning(f"checkpoint method {loop.method!r} overrides parameter method {self.method!r}")
            self.method = loop.method
        self.loop, self.mu_expert = loop, mu_e
        self._demo_count = int(state.get("demo_episodes", 0))
        self.last_delta = float(state.get("last_delta", float("nan")))
        self.last_dissimilarity = float(state.get("last_dissimilarity", float("nan")))
        self.last_matched = bool(state.get("last_matched", False))
        self.get_logger().info(
            f"resumed from {self.checkpoint_path}: iteration {loop.iteration} done, phase {self._phase()}")
        msg = self._FE()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.source = self._FE.SOURCE_EXPERT
        msg.mu = [float(v) for v in mu_e]
        msg.episodes = len(self.demo_starts)
        self.pub_expert_mu.publish(msg)
        self._publish_demo_starts()
        self._set_omega_param()
        if not loop.done:
            self._publish_omega()
        self._publish_status()


def main(args=None):
    return run_node(CoordinatorNode, args)


if __name__ == "__main__":
    import sys

    sys.exit(main())

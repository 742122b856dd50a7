"""coordinator: owns the IRL run — μ_E from the demonstrations, the task, the ω updates (engine.loop.IrlLoop).

Topics (names in :mod:`fuzzy_irl_ros.nodes.interfaces`)
-------------------------------------------------------
subscribed
  ``/demo/soccer/robot_pose``, ``/demo/soccer/ball_pose``  PoseStamped (a replayed demonstration)
  ``/demo/soccer/episode`` (UInt32), ``/demo/soccer/episode_start`` (Header): episode boundaries
  ``/irl/learner_feature_expectations``  FeatureExpectation, the learner's answer (LATCHED)
  ``/irl/reward_weights``, ``/irl/reward_weights_full``, ``/irl/task``  watched for messages of other
                                publishers (warned about once; they change nothing)
published
  ``/irl/task``                 fuzzy_irl_ros_msgs/IrlTask (LATCHED): run_id (random per run), γ, feature
                                map, grid, match test, demonstration starts and T_E — everything a learner
                                must agree on; the learner has no parameters for any of it
  ``/irl/reward_weights_full``  fuzzy_irl_ros_msgs/RewardWeights (LATCHED): the iteration request (run_id,
                                iteration = the IRL iteration that evaluates this ω, ω); re-sent every
                                ``request_retry_s`` until answered
  ``/irl/reward_weights``       std_msgs/Float64MultiArray (LATCHED), ω for any tool, row-major with one layout
                                dim per grid dimension: ``angle`` 18 × ``distance`` 10 (180 values, state paper)
                                or ``angle`` 18 × ``distance`` 10 × ``bearing`` 12 (2160, state goal)
  ``/irl/status``               fuzzy_irl_ros_msgs/IrlStatus, every ``status_period_s`` and every iteration
  ``/irl/expert_feature_expectations``  FeatureExpectation (source expert): μ_E
parameter ``reward_weights`` (double array): the current ω, set by the node (so it shows on
/parameter_events); setting it from outside is refused.

Flow
----
1. Phase ``waiting_for_demonstrations``: demonstration episodes are collected
   (``tasks.soccer.recordings.EpisodeCollector``); the stream is complete when no demo message came for
   ``demo_idle_s``. The task is ``tasks.soccer.task.task_from_episodes`` of the first ``demo_episodes``
   episodes in which the expert touched the ball, μ_E = ``SoccerTask.expert_mu`` (eq. 3 up to the
   first touch, absorbing tail). A new run gets a random run_id; the task and the request for
   iteration 1 (ω₀) are published.
2. An answer counts when it carries the run's id and the expected iteration, has the right length and
   finite values; the coordinator applies the task's match test (``SoccerTask.matches``: the frontal
   touch, or with ``match:=score`` the steps to the goal per start) to the rollout outcomes in the answer (the learner's own verdict is only compared), then
   ``IrlLoop.observe``, checkpoint, and the next request. Anything else is rejected with one warning.
3. ``matched`` ends the run (phase matched); ``max_iterations`` without a match: phase failed.

Checkpoint (``checkpoint``; empty = ``$ROS_HOME/fuzzy_irl_ros/<node>/checkpoint.json``), written
atomically after every iteration: the run's id and settings, the task, μ_E and the whole
``IrlLoop.state_dict()`` (ω, the rule's state, history). On start, with ``resume`` (default true),
an unfinished run whose settings equal the parameters is resumed: its task and request are
re-published, and the learner's latched answer for that iteration, if any, is then counted, so no
iteration is lost or counted twice. A finished run, or one with other settings, is not resumed.

Parameters: see ``config/coordinator.yaml``; run-time changes of the run's settings take effect at
the next run.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import secrets
import time

import numpy as np
from rclpy.node import Node
from rclpy.parameter import Parameter

from ..engine.loop import IrlLoop, PolicyEvaluation
from ..engine.methods import GRAPH_METHODS
from ..engine.readings import READINGS, get_reading
from ..envs.soccer.config import SoccerConfig
from ..tasks.soccer.evaluation import expert_evaluation
from ..tasks.soccer.match import MATCH_TESTS
from ..tasks.soccer.recordings import EpisodeCollector, control_step_episodes
from ..tasks.soccer.settings import SoccerSettings, default_exploring_starts
from ..tasks.soccer.state_space import STATE_SPACES, StateSpace
from ..tasks.soccer.task import SoccerTask, task_from_episodes
from . import interfaces as ifc
from ._node_main import FinishMixin, NodeStartupError, run_node, wall_timer
from .params import Param, declare_params
from .state_files import atomic_write, node_state_path
from .task_msgs import RunTask, evaluation_from_message, evaluation_message, task_message

CHECKPOINT_VERSION = 4  # 4: goal-aware state, scoring match; 3: the coordinator owns the task (run_id, IrlTask)
_DEFAULTS = SoccerSettings()
RUN = "at the next run"
PARAMS = (
    Param("method", "fuzzy", "IRL update rule (engine.methods)", choices=GRAPH_METHODS, applies=RUN),
    Param("reading", "ours", "engine.readings decision set for the rule's options (docs/method.md)",
          choices=tuple(READINGS), applies=RUN),
    Param("fuzzy_features", True, "φ = fuzzy memberships (true) or one-hot cells (false), for μ_E and the learner's Q",
          applies=RUN),
    Param("gamma", 0.9, "discount of μ (eq. 3) and of the learner's Q-learning", low=0.0, high=1.0, high_open=True,
          applies=RUN),
    Param("tolerance", _DEFAULTS.tolerance, "match: the touch within ceil((1 + tolerance) × T_E) steps",
          low=0.0, high=1000.0, applies=RUN),
    Param("front_bins", _DEFAULTS.front_bins, "match: the ball within ± this many angle bins of straight ahead",
          low=0, high=1000, applies=RUN),
    Param("match", _DEFAULTS.match,
          "the match test: " + "; or ".join(f"{t.name} ({t.help})" for t in MATCH_TESTS.values()),
          choices=tuple(MATCH_TESTS), applies=RUN),
    Param("score_factor", _DEFAULTS.score_factor, "scoring match: steps allowed to score, as a multiple of the "
          "expert's", low=0.0, high=1000.0, low_open=True, applies=RUN),
    Param("state", _DEFAULTS.state,
          "the learner's state: " + "; or ".join(f"{k.name} ({k.help})" for k in STATE_SPACES.values()),
          choices=tuple(STATE_SPACES), applies=RUN),
    Param("bearing_bins", _DEFAULTS.bearing_bins, "goal-aware state: bins of the field goal's bearing", low=1, high=360,
          applies=RUN),
    Param("exploring_starts", -1, "Q-learning also starts every other round from this many seeded random starts "
          f"(-1: the state's default, {({k: v.exploring_starts for k, v in STATE_SPACES.items()})})", low=-1,
          high=1000000, applies=RUN),
    Param("demo_episodes", 3, "demonstration episodes (each with a touch of the ball) for μ_E and the starts",
          low=1, high=100000, applies=RUN),
    Param("min_episode_poses", 2, "pose pairs an episode needs to count (drops the simulator's start-up episode 0)",
          low=1, high=100000, applies=RUN),
    Param("episode_gap_s", 1.0, "without episode markers in the recording, a gap of more than this between pose "
          "stamps starts a new episode", low=0.0, high=1e6, low_open=True, applies=RUN),
    Param("max_iterations", 100, "IRL iterations without a match before phase failed", low=1, high=1000000,
          applies=RUN),
    Param("epsilon", 1e-3, "‖Δμ‖ threshold recorded as epsilon_at (informative)", low=0.0, high=1e9, applies=RUN),
    Param("seed", 0, "seed of ω₀ (random-init readings)", low=0, high=2**31 - 1, applies=RUN),
    Param("demo_idle_s", 1.5, "an episode is complete once the next one started this long ago, or no demonstration "
          "message came for this long", low=0.01, high=3600.0, applies="at the next check"),
    Param("status_period_s", 1.0, "IrlStatus period (wall clock)", low=0.01, high=3600.0, read_only=True),
    Param("request_retry_s", 2.0, "re-send the iteration request when no answer came for this long (wall clock)",
          low=0.1, high=3600.0, read_only=True),
    Param("checkpoint", "", "checkpoint JSON (empty: $ROS_HOME/fuzzy_irl_ros/<node>/checkpoint.json)",
          read_only=True),
    Param("resume", True, "resume the checkpoint's run if it is unfinished and has these settings", read_only=True),
    Param("learners", 1, "learner answers that complete iteration 1 (later iterations: the learners that answered "
          "the one before, plus any that joined); each learner has its own simulator (docs/method.md, \"Parallel "
          "learners\")", low=1, high=1000, applies="at the next iteration"),
    Param("learner_timeout_s", 30.0, "after an iteration's first answer, wait this long for the other learners' "
          "answers, then go on without the missing ones (wall clock)", low=0.01, high=3600.0,
          applies="at the next iteration"),
    Param("autostart", True, "start a run with these parameters once the demonstrations are complete (false: only "
          "an irl/run action goal starts one)", applies="at the next check"),
    Param("config", "", "soccer world YAML (the grid); empty = packaged config/soccer.yaml", read_only=True),
    Param("reward_weights", [0.0] * 180, "current ω (row-major over the task's grid, /irl/task dimension_names); "
          "written by the coordinator",
          array_of=float, applies="never: it is the coordinator's output", output=True),
)
#: the parameters that define a run (a checkpoint with other values is not resumed)
RUN_SETTINGS = ("method", "reading", "fuzzy_features", "gamma", "tolerance", "front_bins", "demo_episodes",
                "max_iterations", "epsilon", "seed", "match", "score_factor", "state", "bearing_bins",
                "exploring_starts")


def combined_evaluation(answers: dict, passes) -> PolicyEvaluation:
    """One iteration's evaluation from the answers of several learners (name → PolicyEvaluation), each of which
    trained its own Q on the same ω: μ_i is the mean of their μ — the feature expectation of the mixture that
    picks one of their policies at random, eq. (3) being linear in the policy's state distribution — and the
    rollout outcomes (what the match test reads) are those of the first learner, by name, whose policy passes
    ``passes``, else of the first learner: the run matches as soon as one learner's policy does. One answer:
    that answer."""
    names = sorted(answers)
    chosen = next((n for n in names if passes(answers[n])), names[0])
    mu = np.mean([answers[n].mu for n in names], axis=0) if len(names) > 1 else answers[chosen].mu
    return dataclasses.replace(answers[chosen], mu=mu)


def task_settings(settings: dict, n_demos: int) -> SoccerSettings:
    """The task settings of a run's settings (RUN_SETTINGS values) for ``n_demos`` demonstrations."""
    exploring = int(settings["exploring_starts"])
    return SoccerSettings(n_demos=int(n_demos), tolerance=float(settings["tolerance"]),
                          front_bins=int(settings["front_bins"]), match=str(settings["match"]),
                          score_factor=float(settings["score_factor"]), state=str(settings["state"]),
                          bearing_bins=int(settings["bearing_bins"]),
                          exploring_starts=default_exploring_starts(settings["state"]) if exploring < 0 else exploring)


class CoordinatorNode(FinishMixin, Node):
    NODE_NAME = "coordinator"

    def __init__(self):
        super().__init__(self.NODE_NAME)
        self._writing_omega = True  # the declaration of reward_weights itself
        self.params = declare_params(self, PARAMS, self._refuse_outside_writes)
        self._writing_omega = False
        try:
            self.soccer = SoccerConfig.from_yaml(self.params.config or None)
        except (OSError, ValueError, TypeError) as exc:
            raise NodeStartupError(f"coordinator: bad soccer config: {exc}") from None
        self.checkpoint_path = self.params.checkpoint or str(node_state_path(self, "checkpoint.json"))

        from fuzzy_irl_ros_msgs.msg import FeatureExpectation, IrlStatus, IrlTask, RewardWeights
        from geometry_msgs.msg import Point, Pose2D, PoseStamped
        from std_msgs.msg import Float64MultiArray, Header, MultiArrayDimension, UInt32

        self._FE, self._Status, self._RW, self._Task = FeatureExpectation, IrlStatus, RewardWeights, IrlTask
        self._F64, self._Dim, self._Pose2D, self._Point = Float64MultiArray, MultiArrayDimension, Pose2D, Point
        self.pub_task = self.create_publisher(IrlTask, ifc.IRL_TASK, ifc.LATCHED)
        self.pub_request = self.create_publisher(RewardWeights, ifc.REWARD_WEIGHTS_FULL, ifc.LATCHED)
        self.pub_omega = self.create_publisher(Float64MultiArray, ifc.REWARD_WEIGHTS, ifc.LATCHED)
        self.pub_status = self.create_publisher(IrlStatus, ifc.STATUS, ifc.LATCHED)
        self.pub_expert_mu = self.create_publisher(FeatureExpectation, ifc.EXPERT_MU, ifc.LATCHED)
        d = ifc.demo_topic
        self.create_subscription(PoseStamped, d(ifc.ROBOT_POSE), self._on_demo_robot, ifc.DEMONSTRATION_STREAM)
        self.create_subscription(PoseStamped, d(ifc.BALL_POSE), self._on_demo_ball, ifc.DEMONSTRATION_STREAM)
        self.create_subscription(UInt32, d(ifc.EPISODE), self._on_demo_episode, ifc.LATCHED_STREAM)
        self.create_subscription(Header, d(ifc.EPISODE_START), self._on_demo_episode_start, ifc.LATCHED_STREAM)
        self.create_subscription(Float64MultiArray, ifc.REWARD_WEIGHTS, self._watch_plain_omega, ifc.LATCHED_STREAM)
        self.create_subscription(RewardWeights, ifc.REWARD_WEIGHTS_FULL, self._watch_requests, ifc.LATCHED_STREAM)
        self.create_subscription(IrlTask, ifc.IRL_TASK, self._watch_tasks, ifc.LATCHED_STREAM)

        self.demos = EpisodeCollector()
        self._last_demo = None
        self._waiting_logged = 0.0
        self._warned: set = set()
        self.run: RunTask | None = None
        self.loop: IrlLoop | None = None
        self.mu_expert = None
        self.settings = None  # the run's RUN_SETTINGS values
        self.last = None  # the last IterationRecord
        self.rejected_mu = 0
        self._request_sent = 0.0
        self._retries_logged = 0
        self.canceled = False
        self.origin = "parameters"  # what started the run: the parameters (autostart) or an irl/run goal
        self.episodes = None  # the resampled demonstration episodes the task came from
        self._goal = None  # (ServerGoalHandle, Future resolved with the run's final phase) of the irl/run goal
        self.answers: dict = {}  # learner name -> PolicyEvaluation of its answer to the expected iteration
        self._joined: set = set()  # learners that first answered the expected iteration: members from the next
        self.members: set = set()  # the learners expected to answer the expected iteration (empty: any `learners`)
        self._first_answer_at = None
        self._goal_settings = None  # run settings of a goal that waits for the demonstrations
        self._resume()
        self.create_subscription(FeatureExpectation, ifc.LEARNER_MU, self._on_learner_mu, ifc.LATCHED_STREAM)
        from fuzzy_irl_ros_msgs.action import RunIrl
        from rclpy.action import ActionServer

        self._RunIrl = RunIrl
        self.action_server = ActionServer(self, RunIrl, ifc.RUN_ACTION, execute_callback=self._execute_goal,
                                          goal_callback=self._on_goal_request,
                                          handle_accepted_callback=self._on_goal_accepted,
                                          cancel_callback=self._on_cancel_request)
        wall_timer(self, float(self.params.status_period_s), self._on_timer)
        wall_timer(self, float(self.params.request_retry_s) / 2.0, self._on_retry_timer)
        if self.loop is None:
            self.get_logger().info(
                f"method={self.params.method}: waiting for {self.params.demo_episodes} demonstration episodes on "
                f"{', '.join(self._name(d(t)) for t in (ifc.ROBOT_POSE, ifc.BALL_POSE, ifc.EPISODE))}")
        self._publish_status()

    # ------------------------------------------------------------------ parameters
    def _refuse_outside_writes(self, name, value):
        if name == "reward_weights" and not self._writing_omega:
            return "reward_weights is the coordinator's output (ω); it cannot be set"
        return None

    def _name(self, topic: str) -> str:
        return self.resolve_topic_name(topic)

    def _warn_once(self, kind: str, value, text: str) -> None:
        if (kind, value) not in self._warned:
            if len(self._warned) > 1000:
                self._warned.clear()
            self._warned.add((kind, value))
            self.get_logger().warning(text)

    # ------------------------------------------------------------------ demonstrations
    def _heard_demo(self) -> None:
        self._last_demo = time.monotonic()

    def _on_demo_robot(self, msg) -> None:
        if self.loop is None:
            self.demos.add_robot(ifc.stamp_ns(msg.header.stamp), ifc.pose_xy_yaw(msg))
            self._heard_demo()

    def _on_demo_ball(self, msg) -> None:
        if self.loop is None:
            self.demos.add_ball(ifc.stamp_ns(msg.header.stamp), (msg.pose.position.x, msg.pose.position.y))
            self._heard_demo()

    def _on_demo_episode(self, _msg) -> None:
        if self.loop is None:
            self.demos.mark_episode(time.monotonic())
            self._heard_demo()

    def _on_demo_episode_start(self, msg) -> None:
        if self.loop is None:
            self.demos.mark_episode_start(ifc.stamp_ns(msg.stamp), time.monotonic())
            self._heard_demo()

    def _run_settings(self) -> dict:
        return {name: self.params[name] for name in RUN_SETTINGS}

    def _try_start(self) -> None:
        """A run starts once ``demo_episodes`` episodes with a touch are complete: followed by the next episode's
        start for ``demo_idle_s`` (a recording still playing), or the stream quiet for that long."""
        p = self.params
        if self._last_demo is None or (self._goal_settings is None and not p.autostart):
            return
        now, wait = time.monotonic(), float(p.demo_idle_s)
        idle = now - self._last_demo >= wait
        period_ns = int(round(self.soccer.control_period * 1e9))
        recorded, episodes = control_step_episodes(self.demos, period_ns, int(p.min_episode_poses),
                                                   int(float(p.episode_gap_s) * 1e9), complete_last=idle,
                                                   settled_at=None if idle else now - wait)
        run_settings = self._goal_settings or self._run_settings()
        try:
            task = self._task_of(episodes, run_settings)
        except ValueError as exc:
            if now - self._waiting_logged > 5.0:
                self._waiting_logged = now
                self.get_logger().info(f"waiting for demonstrations: {exc}")
            return
        self._log_recording_rate(recorded, period_ns)
        self.episodes = episodes
        origin = "parameters" if self._goal_settings is None else "goal"
        self._start_run(task, run_settings, origin)
        self._goal_settings = None

    def _task_of(self, episodes, settings: dict) -> SoccerTask:
        """The task of the demonstration episodes under a run's settings; ValueError if they cannot make one
        (too few episodes with a touch; for the scoring match, a demonstration without a goal)."""
        task = task_from_episodes(self.soccer, task_settings(settings, int(settings["demo_episodes"])),
                                  [(e.robots, e.balls) for e in episodes])
        if task.settings.match == "score":
            task.expert_goal_steps  # noqa: B018 -- raises ValueError naming the demonstrations without a goal
        return task

    def _log_recording_rate(self, recorded, period_ns: int) -> None:
        periods = [e.period_ns for e in recorded if e.period_ns]
        if not periods:
            return
        period = sorted(periods)[len(periods) // 2]
        hz, control_hz = 1e9 / period, 1e9 / period_ns
        if abs(period - period_ns) <= 1e-6 * period_ns:
            self.get_logger().info(f"demonstrations recorded at the control rate ({control_hz:g} Hz): used as recorded")
            return
        how = "every step interpolated between recorded poses" if period > period_ns else "resampled by stamp"
        log = self.get_logger().warning if period > period_ns else self.get_logger().info
        log(f"demonstrations recorded at {hz:.3g} Hz (median pose period over {len(periods)} episodes), the learner "
            f"steps at {control_hz:g} Hz: {how}; T_E and μ_E are counted in control steps")

    def _start_run(self, task: SoccerTask, settings: dict, origin: str = "parameters") -> None:
        """A new run: a new identity, μ_E, the loop; published, checkpointed."""
        st = self.settings = dict(settings)
        self.origin = origin
        self.canceled = False
        self.last = None
        self.answers, self.members, self._joined, self._first_answer_at = {}, set(), set(), None
        self.run = RunTask(secrets.token_hex(8), st["method"], float(st["gamma"]), bool(st["fuzzy_features"]), task)
        self.mu_expert = task.expert_mu(self.run.gamma, self.run.fuzzy)
        reading = get_reading(st["reading"])
        self.loop = IrlLoop(st["method"], self.mu_expert, task.matches,
                            rule_options=reading.rule_options(st["method"]), max_iterations=int(st["max_iterations"]),
                            epsilon=float(st["epsilon"]), seed=int(st["seed"]))
        self.get_logger().info(
            f"run {self.run.run_id}: μ_E from {len(task.starts)} demonstration episodes, each up to the expert's "
            f"first touch (steps {task.expert_touch_steps}, absorbing touch, γ={self.run.gamma}, "
            f"{'fuzzy' if self.run.fuzzy else 'one-hot'} features, state {task.settings.state} "
            f"{'×'.join(map(str, task.space.shape))}, match {task.settings.match}"
            f"{f' (steps to the goal {task.score_caps} at most)' if task.settings.match == 'score' else ''}); "
            f"method {st['method']}, reading {st['reading']}")
        self._save()
        self._publish_run()

    # ------------------------------------------------------------------ the learner's answers
    def _on_learner_mu(self, msg) -> None:
        run, loop = self.run, self.loop
        if msg.source != self._FE.SOURCE_LEARNER:
            return self._reject(msg, f"source {msg.source!r}, expected {self._FE.SOURCE_LEARNER!r}")
        if run is None or self.canceled:
            return  # no run (yet, or any more): a latched answer of an earlier run
        if msg.run_id != run.run_id:
            return self._reject(msg, f"it belongs to run {msg.run_id!r}, not this run {run.run_id}", ("run", msg.run_id))
        if msg.iteration == 0:
            return self._reject(msg, "iteration 0 (iterations count from 1)")
        if loop.done:
            return
        expected = loop.iteration + 1
        if msg.iteration < expected:
            return  # already counted (a re-sent answer)
        if msg.iteration > expected:
            return self._reject(msg, f"iteration {msg.iteration} was never requested (expecting {expected})")
        try:
            ev = evaluation_from_message(msg, run.task)
        except ValueError as exc:
            return self._reject(msg, str(exc))
        name = msg.learner or "learner"
        if name in self.answers:
            return  # its re-sent answer
        if self.members and name not in self.members:
            self.get_logger().info(f"learner {name} joined at iteration {expected}: its answers count from the next "
                                   "iteration")
            self._joined.add(name)
            return
        self.answers[name] = ev
        if self._first_answer_at is None:
            self._first_answer_at = time.monotonic()
        self._complete_iteration_if_answered()

    def _complete_iteration_if_answered(self, timed_out: bool = False) -> None:
        """The expected iteration is complete when every member answered (iteration 1 or after a restart: any
        ``learners`` learners), or ``learner_timeout_s`` after its first answer, without the missing ones."""
        if not self.answers:
            return
        missing = self.members - set(self.answers)
        enough = not missing if self.members else len(self.answers) >= int(self.params.learners)
        if not enough and not timed_out:
            return
        if missing or (not self.members and len(self.answers) < int(self.params.learners)):
            self.get_logger().warning(
                f"iteration {self.loop.iteration + 1}: no answer from {', '.join(sorted(missing)) or 'the other learners'}"
                f" within learner_timeout_s {float(self.params.learner_timeout_s):g} s; going on with "
                f"{', '.join(sorted(self.answers))}")
        answers, self.answers, self._first_answer_at = self.answers, {}, None
        self.members = set(answers) | self._joined
        self._joined = set()
        self._count_iteration(answers)

    def _count_iteration(self, answers: dict) -> None:
        """One IRL iteration from the learners' answers (``combined_evaluation``): observe, checkpoint, publish."""
        loop = self.loop
        ev = combined_evaluation(answers, self.run.task.matches)
        rec = loop.observe(ev)
        if len(answers) == 1 and rec.matched != ev.learner_matched:
            self.get_logger().warning(f"iteration {rec.iteration}: the learner says matched="
                                      f"{ev.learner_matched}, the task's match test says {rec.matched}; "
                                      f"counted as {rec.matched}")
        self.last = rec
        self._save()
        self.get_logger().info(
            f"iteration {rec.iteration}: ‖Δμ‖={rec.delta_mu_norm:.4f} dissimilarity={rec.dissimilarity:.4f} "
            f"matched={rec.matched} phase={self._phase()}"
            + (f" ({len(answers)} learners: {', '.join(sorted(answers))})" if len(answers) > 1 else ""))
        self._set_omega_param()
        if not loop.done:
            self._publish_request()
        self._publish_status()
        self._goal_feedback()
        if loop.done:
            self._end_goal(self._phase())

    def _reject(self, msg, reason: str, once_key=None) -> None:
        self.rejected_mu += 1
        text = (f"rejected learner feature expectations (run {msg.run_id!r}, iteration {msg.iteration}) on "
                f"{self._name(ifc.LEARNER_MU)}: {reason}; not counted")
        if once_key is None:
            self.get_logger().warning(text)
        else:
            self._warn_once(*once_key, text)

    # ------------------------------------------------------------------ foreign publishers
    def _watch_plain_omega(self, msg) -> None:
        if self.loop is not None and list(msg.data) != [float(w) for w in self.loop.omega]:
            self._warn_once("omega", tuple(msg.data[:4]),
                            f"a foreign ω on {self._name(ifc.REWARD_WEIGHTS)} (not this run's): ignored — learners train only "
                            f"on {self._name(ifc.REWARD_WEIGHTS_FULL)} requests of run {self.run.run_id}; re-publishing this run's ω")
            self.pub_omega.publish(ifc.reward_weights_array(self._F64, self._Dim, self.loop.omega, self._dims()))

    def _watch_requests(self, msg) -> None:
        if self.run is not None and msg.run_id != self.run.run_id:
            self._warn_once("request", msg.run_id, f"another publisher sends requests for run {msg.run_id!r} on "
                            f"{self._name(ifc.REWARD_WEIGHTS_FULL)}; this coordinator's run is {self.run.run_id}")

    def _watch_tasks(self, msg) -> None:
        if self.run is not None and msg.run_id != self.run.run_id:
            self._warn_once("task", msg.run_id, f"another publisher sends a task for run {msg.run_id!r} on "
                            f"{self._name(ifc.IRL_TASK)}; this coordinator's run is {self.run.run_id} (two coordinators?)")

    # ------------------------------------------------------------------ publishing
    def _dims(self):
        space = self.run.task.space
        return tuple(zip(space.dimension_names, space.shape))

    def _phase(self) -> str:
        S = self._Status
        if self.loop is None:
            return S.PHASE_WAITING_FOR_DEMONSTRATIONS
        if self.canceled:
            return S.PHASE_CANCELED
        if self.loop.matched_at is not None:
            return S.PHASE_MATCHED
        if self.loop.done:
            return S.PHASE_FAILED
        return S.PHASE_LEARNING

    def _publish_status(self) -> None:
        msg = self._Status()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.run_id = self.run.run_id if self.run is not None else ""
        msg.iteration = int(self.loop.iteration) if self.loop is not None else 0
        msg.method = self.loop.method if self.loop is not None else self.params.method
        msg.delta_mu_norm = float(self.last.delta_mu_norm) if self.last is not None else math.nan
        msg.dissimilarity = float(self.last.dissimilarity) if self.last is not None else math.nan
        msg.matched = bool(self.last.matched) if self.last is not None else False
        msg.phase = self._phase()
        self.pub_status.publish(msg)

    def _publish_run(self) -> None:
        """Everything a (re)joining learner or tool needs: μ_E, the task, the current request, the status."""
        self.pub_expert_mu.publish(self._expert_message())
        self.pub_task.publish(task_message(self._Task, self._Pose2D, self._Point, self.run,
                                           self.get_clock().now().to_msg()))
        self._set_omega_param()
        if not self.loop.done and not self.canceled:
            self._publish_request()
        self._publish_status()

    def _expert_message(self):
        return evaluation_message(self._FE, expert_evaluation(self.run.task, self.mu_expert),
                                  source=self._FE.SOURCE_EXPERT, run_id=self.run.run_id,
                                  stamp=self.get_clock().now().to_msg())

    def _publish_request(self) -> None:
        omega = self.loop.omega
        req = self._RW()
        req.header.stamp = self.get_clock().now().to_msg()
        req.run_id = self.run.run_id
        req.iteration = int(self.loop.iteration + 1)
        req.method = self.loop.method
        req.dimension_names = [name for name, _ in self._dims()]
        req.grid_shape = [int(k) for _, k in self._dims()]
        req.weights = [float(w) for w in omega]
        self.pub_request.publish(req)
        self.pub_omega.publish(ifc.reward_weights_array(self._F64, self._Dim, omega, self._dims()))
        self._request_sent = time.monotonic()
        self._retries_logged = 0

    def _set_omega_param(self) -> None:
        self._writing_omega = True
        try:
            self.set_parameters([Parameter("reward_weights", Parameter.Type.DOUBLE_ARRAY,
                                           [float(w) for w in self.loop.omega])])
        finally:
            self._writing_omega = False

    def _on_timer(self) -> None:
        if self.loop is None:
            self._try_start()
        self._publish_status()

    def _on_retry_timer(self) -> None:
        """One IRL iteration is a request that is re-sent until its answer comes (a learner may have restarted)."""
        if self.loop is None or self.loop.done or self.canceled:
            return
        if (self._first_answer_at is not None
                and time.monotonic() - self._first_answer_at >= float(self.params.learner_timeout_s)):
            self._complete_iteration_if_answered(timed_out=True)
            return
        waited = time.monotonic() - self._request_sent
        if waited < float(self.params.request_retry_s):
            return
        if self._retries_logged == 0:
            self.get_logger().info(f"no answer for iteration {self.loop.iteration + 1} within {waited:.1f} s; "
                                   "re-sending the task and the request until one comes")
        self._retries_logged += 1
        self.pub_task.publish(task_message(self._Task, self._Pose2D, self._Point, self.run,
                                           self.get_clock().now().to_msg()))
        retries = self._retries_logged
        self._publish_request()
        self._retries_logged = retries

    # ------------------------------------------------------------------ the irl/run action
    def _goal_settings_of(self, goal) -> dict:
        """The run settings of a goal: its fields where set, the parameters elsewhere; ValueError if invalid."""
        st = self._run_settings()
        if goal.method:
            st["method"] = goal.method
        if goal.reading:
            st["reading"] = goal.reading
        if goal.fuzzy_features >= 0:
            st["fuzzy_features"] = bool(goal.fuzzy_features)
        if goal.gamma >= 0:
            st["gamma"] = float(goal.gamma)
        if goal.max_iterations > 0:
            st["max_iterations"] = int(goal.max_iterations)
        if goal.seed >= 0:
            st["seed"] = int(goal.seed)
        for spec in PARAMS:
            if spec.name in st:
                from .params import check_value

                problem = check_value(spec, st[spec.name])
                if problem is not None:
                    raise ValueError(problem)
        return st

    def _on_goal_request(self, goal):
        from rclpy.action import GoalResponse

        try:
            self._goal_settings_of(goal)
        except ValueError as exc:
            self.get_logger().warning(f"rejected an {self._name(ifc.RUN_ACTION)} goal: {exc}")
            return GoalResponse.REJECT
        return GoalResponse.ACCEPT

    def _on_goal_accepted(self, goal_handle) -> None:
        if self._goal is not None:
            self._end_goal("preempted")  # the run in progress gives way to the new goal
        goal_handle.execute()

    async def _execute_goal(self, goal_handle):
        from rclpy.task import Future

        done = Future()
        self._goal = (goal_handle, done)
        settings = self._goal_settings_of(goal_handle.request)
        if self.run is not None:
            self._end_run("preempted")
            task = self._task_of(self.episodes, settings) if self.episodes is not None else self.run.task
            self._start_run(task, settings, "goal")
        else:
            self._goal_settings = settings  # starts when the demonstrations are complete
            self.get_logger().info(f"{self._name(ifc.RUN_ACTION)} goal accepted; it starts once the demonstrations "
                                   "are complete")
        self._goal_feedback()
        phase = await done
        result = self._RunIrl.Result(run_id=self.run.run_id if self.run else "",
                                     iterations=int(self.loop.iteration) if self.loop else 0,
                                     matched=phase == "matched", phase=phase)
        if phase == "canceled" and goal_handle.is_cancel_requested:
            goal_handle.canceled()
        elif phase == "matched":
            goal_handle.succeed()
        else:
            goal_handle.abort()
        return result

    def _on_cancel_request(self, goal_handle):
        from rclpy.action import CancelResponse

        if self._goal is not None and self._goal[0] is goal_handle:
            self._end_run("canceled")
            self._end_goal("canceled")
        return CancelResponse.ACCEPT

    def _end_run(self, why: str) -> None:
        """Stop the run in progress (canceled or preempted): its learners idle, it is not resumed."""
        if self.loop is None or self.loop.done or self.canceled:
            return
        self.canceled = True
        self.get_logger().info(f"run {self.run.run_id} {why} at iteration {self.loop.iteration}")
        self._save()
        self._publish_status()

    def _end_goal(self, phase: str) -> None:
        if self._goal is not None:
            _handle, done = self._goal
            self._goal = None
            if not done.done():
                done.set_result(phase)

    def _goal_feedback(self) -> None:
        if self._goal is None:
            return
        fb = self._RunIrl.Feedback(run_id=self.run.run_id if self.run else "", phase=self._phase(),
                                   iteration=int(self.loop.iteration) if self.loop else 0)
        if self.last is not None:
            fb.delta_mu_norm, fb.dissimilarity = float(self.last.delta_mu_norm), float(self.last.dissimilarity)
        self._goal[0].publish_feedback(fb)

    # ------------------------------------------------------------------ checkpoint
    def _save(self) -> None:
        task = self.run.task
        state = {
            "version": CHECKPOINT_VERSION,
            "run_id": self.run.run_id,
            "settings": self.settings,
            "task": {"starts": [[list(r), list(b)] for r, b in task.starts],
                     "expert_touch_steps": list(task.expert_touch_steps),
                     "expert_states": [np.asarray(s).tolist() for s in task.expert_states],
                     "expert_poses": [[list(p) for p in poses] for poses in task.expert_poses],
                     "goal_steps": list(task.goal_steps),
                     "expert_episodes": [[[list(p) for p in robots], [list(b) for b in balls]]
                                         for robots, balls in task.expert_episodes]},
            "mu_expert": [float(v) for v in self.mu_expert],
            "loop": self.loop.state_dict(),
            "finished": bool(self.loop.done or self.canceled),
            "origin": self.origin,
            "phase": self._phase(),
        }
        try:
            atomic_write(self.checkpoint_path, lambda f: json.dump(state, f, allow_nan=True))
        except OSError as exc:
            self.get_logger().error(f"cannot write the checkpoint {self.checkpoint_path}: {exc}",
                                    throttle_duration_sec=30.0)

    def _resume(self) -> None:
        path = self.checkpoint_path
        if not (self.params.resume and os.path.exists(path)):
            return
        try:
            with open(path) as f:
                state = json.load(f)
            if state.get("version") != CHECKPOINT_VERSION:
                raise ValueError(f"version {state.get('version')!r}, this coordinator writes {CHECKPOINT_VERSION} "
                                 "(delete the file to start over)")
            settings = state["settings"]
            origin = state.get("origin", "parameters")
            if state["finished"] or (origin == "parameters" and settings != self._run_settings()):
                why = "it finished" if state["finished"] else "its settings differ from the parameters"
                self.get_logger().info(f"not resuming run {state['run_id']} from {path}: {why}; a new run starts")
                return
            t = state["task"]
            run_task = task_settings(settings, len(t["starts"]))
            task = SoccerTask(self.soccer, run_task, [(tuple(r), tuple(b)) for r, b in t["starts"]],
                              [np.asarray(s, dtype=np.float64) for s in t["expert_states"]],
                              [int(v) for v in t["expert_touch_steps"]],
                              StateSpace.of_settings(self.soccer, run_task).grid(run_task.fuzzy_width),
                              [[tuple(pose) for pose in poses] for poses in t["expert_poses"]],
                              goal_steps=list(t["goal_steps"]),
                              expert_episodes=[([tuple(p) for p in robots], [tuple(b) for b in balls])
                                               for robots, balls in t["expert_episodes"]])
            loop = IrlLoop.from_state_dict(state["loop"], task.matches)
            mu_e = np.asarray(state["mu_expert"], dtype=np.float64)
        except (OSError, ValueError, KeyError, TypeError) as exc:
            raise NodeStartupError(f"coordinator: cannot resume checkpoint {path}: {exc}") from None
        self.settings, self.origin = settings, origin
        self.run = RunTask(str(state["run_id"]), loop.method, float(settings["gamma"]),
                           bool(settings["fuzzy_features"]), task)
        self.loop, self.mu_expert = loop, mu_e
        self.last = loop.history[-1] if loop.history else None
        self.get_logger().info(f"resumed run {self.run.run_id} from {path}: iteration {loop.iteration} done, "
                               f"phase {self._phase()}")
        self._publish_run()


def main(args=None):
    return run_node(CoordinatorNode, args)


if __name__ == "__main__":
    import sys

    sys.exit(main())

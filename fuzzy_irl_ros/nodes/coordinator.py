"""coordinator: owns the IRL run — μ_E from the demonstrations, the task, the ω updates (engine.loop.IrlLoop).

The node holds parameters, topics, the irl/run action, timers and logging; what it decides is
:mod:`fuzzy_irl_ros.coordination` (the run, which answer counts, the learners' membership, their mixture,
the checkpoint).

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
                                map, warm start (the reading's), grid, match test, demonstration starts and T_E —
                                everything a learner must agree on; the learner has no parameters for any of it
  ``/irl/reward_weights_full``  fuzzy_irl_ros_msgs/RewardWeights (LATCHED): the iteration request (run_id,
                                iteration = the IRL iteration that evaluates this ω, ω); re-sent every
                                ``request_retry_s`` until answered
  ``/irl/reward_weights``       std_msgs/Float64MultiArray (LATCHED), ω for any tool, row-major with one layout
                                dim per grid dimension: ``angle`` 18 × ``distance`` 10 (180 values, state paper)
                                or ``angle`` 18 × ``distance`` 10 × ``bearing`` 12 (2160, state goal)
  ``/irl/status``               fuzzy_irl_ros_msgs/IrlStatus, every ``status_period_s`` and every iteration
  ``/irl/expert_feature_expectations``  FeatureExpectation (source expert): μ_E
  When a new subscriber matches ``/irl/task`` or ``/irl/reward_weights_full`` (a learner that starts or
  restarts mid-run), the task and the current request are published again at once.
parameter ``reward_weights`` (double array): the current ω, set by the node (so it shows on
/parameter_events); setting it from outside is refused.
action ``irl/run`` (fuzzy_irl_ros_msgs/action/RunIrl): a goal starts a run with its options over the
parameters (a run in progress is preempted); every goal is accepted, and one with an invalid option is
aborted at once with phase ``rejected`` and the reason in the result's ``message`` (a goal response
carries no text). The result names the run the goal had and its iterations, also when it was preempted.

Flow
----
1. Phase ``waiting_for_demonstrations``: demonstration episodes are collected
   (``coordination.demonstrations``); the stream is complete when no demo message came for
   ``demo_idle_s``. The task is that of the first ``demo_episodes`` episodes in which the expert touched the
   ball; μ_E = ``SoccerTask.expert_mu`` (eq. 3 up to the first touch, absorbing
   tail). A new run gets a random run_id; the task and the request for iteration 1 (ω₀) are published.
   While it waits (for demonstrations, a goal, a learner's answer) the node says so every
   ``WAIT_NOTICE_S`` seconds.
2. An answer counts when ``coordination.answers.AnswerLedger`` says so (the run's id, the expected
   iteration, a learner the iteration waits for) and it fits the task (``task_msgs.evaluation_from_message``:
   μ of the task's length, finite and in [0, 1/(1 − γ)], an outcome per start, cells of the grid, finite paths);
   the coordinator applies the task's match test to the rollout outcomes in the answer (the learner's own
   verdict is only compared), then ``IrlLoop.observe``, checkpoint, and the next request. Anything else is
   rejected, with one warning per kind of rejection every ``REJECTION_WARNING_S`` (``ratelimit.WarningGate``);
   so are demonstration samples with NaN/inf values, a stamp that is no time or a stamp already taken.
3. ``matched`` ends the run (phase matched); ``max_iterations`` without a match: phase failed.

Checkpoint (``checkpoint``; empty = ``$ROS_HOME/fuzzy_irl_ros/<node>/checkpoint.json``), written
atomically after every iteration (``coordination.checkpoint``). On start, with ``resume`` (default true),
an unfinished run whose settings equal the parameters is resumed: its task and request are
re-published, and the learner's latched answer for that iteration, if any, is then counted, so no
iteration is lost or counted twice. A finished run, or one with other settings, is not resumed.

Parameters: see ``config/coordinator.yaml``; run-time changes of the run's settings take effect at
the next run.
"""

from __future__ import annotations

import math
import os
import time

from fuzzy_irl_ros_msgs.action import RunIrl
from fuzzy_irl_ros_msgs.msg import FeatureExpectation, IrlStatus, IrlTask, RewardWeights
from geometry_msgs.msg import Point, Pose2D, PoseStamped
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.event_handler import PublisherEventCallbacks
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.task import Future
from std_msgs.msg import Float64MultiArray, Header, MultiArrayDimension, UInt32

from ..coordination.answers import AnswerLedger, Verdict
from ..coordination.checkpoint import (CheckpointError, read_checkpoint, resume_refusal, run_of_checkpoint,
                                       write_checkpoint)
from ..coordination.demonstrations import Demonstrations, Waiting, sample_problem
from ..coordination.run import PHASE_WAITING, RUN_SETTINGS, Run, task_of
from ..coordination.waiting import WaitNotice
from ..engine.methods import GRAPH_METHODS
from ..ratelimit import WarningGate
from ..engine.readings import READINGS
from ..envs.soccer.config import SoccerConfig
from ..tasks.soccer.evaluation import expert_evaluation
from ..tasks.soccer.match import MATCH_TESTS
from ..tasks.soccer.settings import SoccerSettings
from ..tasks.soccer.state_space import STATE_SPACES
from . import interfaces as ifc
from ._node_main import FinishMixin, NodeStartupError, run_node, wall_timer
from .params import Param, check_value, declare_params
from .state_files import node_state_path
from .task_msgs import MAX_EXPLORING_STARTS, Malformed, evaluation_from_message, evaluation_message, goal_settings, task_message

#: while waiting (for demonstrations, a goal, an answer), say so at most this often (s)
WAIT_NOTICE_S = 10.0
#: a rejected message is warned about once per kind (foreign answer, bad content, foreign task, ...) per this period (s)
REJECTION_WARNING_S = 10.0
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
          f"(-1: the state's default, {({k: v.exploring_starts for k, v in STATE_SPACES.items()})}; drawing them takes "
          "about 0.1 ms each)", low=-1, high=MAX_EXPLORING_STARTS, applies=RUN),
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


class CoordinatorNode(FinishMixin, Node):
    NODE_NAME = "coordinator"

    def __init__(self, **node_options):  # node_options: rclpy Node keywords (e.g. context, in tests)
        super().__init__(self.NODE_NAME, **node_options)
        self._writing_omega = True  # the declaration of reward_weights itself
        self.params = declare_params(self, PARAMS, self._refuse_outside_writes)
        self._writing_omega = False
        try:
            self.soccer = SoccerConfig.from_yaml(self.params.config or None)
        except (OSError, ValueError, TypeError) as exc:
            raise NodeStartupError(f"coordinator: bad soccer config: {exc}") from None
        self.checkpoint_path = self.params.checkpoint or str(node_state_path(self, "checkpoint.json"))

        rejoin = PublisherEventCallbacks(matched=self._on_reader_matched)
        self.pub_task = self.create_publisher(IrlTask, ifc.IRL_TASK, ifc.LATCHED, event_callbacks=rejoin)
        self.pub_request = self.create_publisher(RewardWeights, ifc.REWARD_WEIGHTS_FULL, ifc.LATCHED,
                                                 event_callbacks=rejoin)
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

        self.demos = Demonstrations(self.soccer)
        self.waits = WaitNotice(WAIT_NOTICE_S)
        self.gate = WarningGate(REJECTION_WARNING_S)  # rejections: one warning per kind and period
        self.run: Run | None = None
        self.ledger = AnswerLedger()
        self.rejected_mu = 0
        self._request_sent = 0.0
        self._resends = 0  # re-sends of the current request
        self.episodes = None  # the resampled demonstration episodes the task came from
        self._goal = None  # (ServerGoalHandle, Future resolved with the goal's result) of the irl/run goal
        self._goal_starts: dict = {}  # goal id -> (run settings, task or None) of an accepted goal, or why it is refused
        self._goal_settings = None  # run settings of a goal that waits for the demonstrations
        self._resume()
        self.create_subscription(FeatureExpectation, ifc.LEARNER_MU, self._on_learner_mu, ifc.LATCHED_STREAM)
        self.action_server = ActionServer(self, RunIrl, ifc.RUN_ACTION, execute_callback=self._execute_goal,
                                          goal_callback=lambda _goal: GoalResponse.ACCEPT,
                                          handle_accepted_callback=self._on_goal_accepted,
                                          cancel_callback=self._on_cancel_request)
        wall_timer(self, float(self.params.status_period_s), self._on_timer)
        wall_timer(self, float(self.params.request_retry_s) / 2.0, self._on_retry_timer)
        if self.run is None:
            self.get_logger().info(
                f"method={self.params.method}: waiting for {self.params.demo_episodes} demonstration episodes on "
                f"{', '.join(self._name(d(t)) for t in (ifc.ROBOT_POSE, ifc.BALL_POSE, ifc.EPISODE))}")
        self._publish_status()

    # ------------------------------------------------------------------ parameters, names, warnings
    def _refuse_outside_writes(self, name, value):
        if name == "reward_weights" and not self._writing_omega:
            return "reward_weights is the coordinator's output (ω); it cannot be set"
        return None

    def _run_settings(self) -> dict:
        return {name: self.params[name] for name in RUN_SETTINGS}

    def _name(self, topic: str) -> str:
        return self.resolve_topic_name(topic)

    def _warn(self, kind: str, text: str) -> None:
        self.gate.warn(self.get_logger().warning, kind, text)

    def _stamp(self):
        return self.get_clock().now().to_msg()

    # ------------------------------------------------------------------ demonstrations
    def _on_demo_robot(self, msg) -> None:
        if self.run is None:
            o = msg.pose.orientation
            values = (msg.pose.position.x, msg.pose.position.y, o.x, o.y, o.z, o.w)
            problem = sample_problem(_stamp_ns(msg.header.stamp), values)
            if problem is None:
                problem = self.demos.add_robot(_stamp_ns(msg.header.stamp), ifc.pose_xy_yaw(msg), time.monotonic())
            if problem is not None:
                self._reject_demo(ifc.ROBOT_POSE, problem)

    def _on_demo_ball(self, msg) -> None:
        if self.run is None:
            problem = self.demos.add_ball(_stamp_ns(msg.header.stamp), (msg.pose.position.x, msg.pose.position.y),
                                          time.monotonic())
            if problem is not None:
                self._reject_demo(ifc.BALL_POSE, problem)

    def _on_demo_episode(self, _msg) -> None:
        if self.run is None:
            self.demos.mark_episode(time.monotonic())

    def _on_demo_episode_start(self, msg) -> None:
        if self.run is None:
            problem = self.demos.mark_episode_start(_stamp_ns(msg.stamp), time.monotonic())
            if problem is not None:
                self._reject_demo(ifc.EPISODE_START, problem)

    def _reject_demo(self, topic: str, problem) -> None:
        self._warn(f"demonstration {topic} {problem.kind}", f"rejected a demonstration message on "
                   f"{self._name(ifc.demo_topic(topic))}: {problem.text}; not taken")

    def _try_start(self) -> None:
        """A run starts once the demonstrations make a task (``coordination.demonstrations``) and the parameters
        (``autostart``) or a waiting goal say so."""
        p, now = self.params, time.monotonic()
        if self.demos.heard_at is not None and self._goal_settings is None and not p.autostart:
            got = Waiting("goal", f"{self.demos.poses} poses received; autostart is false: a run starts with an "
                          f"{self._name(ifc.RUN_ACTION)} goal")
        else:
            settings = self._goal_settings or self._run_settings()
            got = self.demos.task(settings, now, float(p.demo_idle_s), int(p.min_episode_poses),
                                  float(p.episode_gap_s))
        if isinstance(got, Waiting):
            if self.waits.due(("demonstrations", got.key), now):
                topics = ", ".join(self._name(ifc.demo_topic(t)) for t in (ifc.ROBOT_POSE, ifc.BALL_POSE))
                self.get_logger().info(f"waiting for demonstrations on {topics}: {got.what}")
            return
        self.waits.clear()
        if got.rate is not None:
            (self.get_logger().warning if got.rate[0] == "warning" else self.get_logger().info)(got.rate[1])
        self.episodes = got.episodes
        self._start_run(Run.start(got.task, settings, "parameters" if self._goal_settings is None else "goal"))
        self._goal_settings = None

    # ------------------------------------------------------------------ runs
    def _start_run(self, run: Run) -> None:
        """A new (or resumed) run: its ledger; checkpointed, published."""
        self.run, self.ledger = run, AnswerLedger(run)
        self.get_logger().info(run.describe())
        self._save()
        self._publish_run()
        self._goal_feedback()

    def _stop_run(self, why: str) -> None:
        """Stop the run in progress (canceled or preempted): its learners idle, it is not resumed."""
        run = self.run
        if run is None or not run.stop(why):
            return
        self.get_logger().info(f"run {run.run_id} {why} at iteration {run.iteration}")
        self._save()
        self._publish_status()

    def _resume(self) -> None:
        path = self.checkpoint_path
        if not (self.params.resume and os.path.exists(path)):
            return
        try:
            state = read_checkpoint(path)
            why = resume_refusal(state, self._run_settings())
            if why is not None:
                self.get_logger().info(f"not resuming run {state.get('run_id')} from {path}: {why}; a new run starts")
                return
            run = run_of_checkpoint(state, self.soccer)
        except (OSError, CheckpointError) as exc:
            raise NodeStartupError(f"coordinator: cannot resume checkpoint {path}: {exc}") from None
        self.run, self.ledger = run, AnswerLedger(run)
        self.get_logger().info(f"resumed run {run.run_id} from {path}: iteration {run.iteration} done, "
                               f"phase {run.phase}")
        self._publish_run()

    def _save(self) -> None:
        try:
            write_checkpoint(self.checkpoint_path, self.run)
        except OSError as exc:
            self.get_logger().error(f"cannot write the checkpoint {self.checkpoint_path}: {exc}",
                                    throttle_duration_sec=30.0)

    # ------------------------------------------------------------------ the learners' answers
    def _on_learner_mu(self, msg) -> None:
        check = self.ledger.check(source=msg.source, run_id=msg.run_id, iteration=msg.iteration,
                                  learner_source=FeatureExpectation.SOURCE_LEARNER)
        if check.verdict is Verdict.COUNT:
            try:
                ev = evaluation_from_message(msg, self.run.task, self.run.run_task.gamma)
            except Malformed as exc:
                return self._reject(msg, str(exc), exc.kind)
            name = msg.learner or "learner"
            check = self.ledger.admit(name, ev, time.monotonic())
            if check.verdict is Verdict.JOIN:
                self.get_logger().info(f"learner {name} joined at iteration {msg.iteration}: its answers count from "
                                       "the next iteration")
            elif check.verdict is Verdict.COUNT:
                self._complete_iteration()
        elif check.verdict is Verdict.REJECT:
            self._reject(msg, check.reason, check.kind)

    def _reject(self, msg, reason: str, kind: str) -> None:
        self.rejected_mu += 1
        self._warn(f"answer {kind}", f"rejected learner feature expectations (run {msg.run_id!r}, iteration "
                   f"{msg.iteration}) on {self._name(ifc.LEARNER_MU)}: {reason}; not counted")

    def _complete_iteration(self) -> None:
        """Count the expected iteration once it is complete (``AnswerLedger.complete``)."""
        p = self.params
        done = self.ledger.complete(int(p.learners), time.monotonic(), float(p.learner_timeout_s))
        if done is None:
            return
        if done.short:
            self.get_logger().warning(
                f"iteration {self.run.expected}: no answer from {', '.join(done.missing) or 'the other learners'}"
                f" within learner_timeout_s {float(p.learner_timeout_s):g} s; going on with "
                f"{', '.join(sorted(done.answers))}")
        self._count(done.answers)

    def _count(self, answers: dict) -> None:
        """One IRL iteration from the learners' answers: observe, checkpoint, publish."""
        run = self.run
        rec, ev = run.count(answers)
        if len(answers) == 1 and rec.matched != ev.learner_matched:
            self.get_logger().warning(f"iteration {rec.iteration}: the learner says matched={ev.learner_matched}, "
                                      f"the task's match test says {rec.matched}; counted as {rec.matched}")
        self._save()
        self.waits.clear()
        self.get_logger().info(
            f"iteration {rec.iteration}: ‖Δμ‖={rec.delta_mu_norm:.4f} dissimilarity={rec.dissimilarity:.4f} "
            f"matched={rec.matched} phase={run.phase}"
            + (f" ({len(answers)} learners: {', '.join(sorted(answers))})" if len(answers) > 1 else ""))
        self._set_omega_param()
        if not run.finished:
            self._publish_request()
        self._publish_status()
        self._goal_feedback()
        if run.finished:
            self._end_goal(run.outcome)

    # ------------------------------------------------------------------ foreign publishers
    def _watch_plain_omega(self, msg) -> None:
        run = self.run
        if run is not None and list(msg.data) != [float(w) for w in run.loop.omega]:
            self._warn("foreign omega",
                       f"a foreign ω on {self._name(ifc.REWARD_WEIGHTS)} (not this run's): ignored — learners "
                       f"train only on {self._name(ifc.REWARD_WEIGHTS_FULL)} requests of run {run.run_id}; "
                       "re-publishing this run's ω")
            self.pub_omega.publish(ifc.reward_weights_array(Float64MultiArray, MultiArrayDimension, run.loop.omega,
                                                            self._dims()))

    def _watch_requests(self, msg) -> None:
        if self.run is not None and msg.run_id != self.run.run_id:
            self._warn("foreign request", f"another publisher sends requests for run {msg.run_id!r} on "
                       f"{self._name(ifc.REWARD_WEIGHTS_FULL)}; this coordinator's run is {self.run.run_id}")

    def _watch_tasks(self, msg) -> None:
        if self.run is not None and msg.run_id != self.run.run_id:
            self._warn("foreign task", f"another publisher sends a task for run {msg.run_id!r} on "
                       f"{self._name(ifc.IRL_TASK)}; this coordinator's run is {self.run.run_id} (two "
                       "coordinators?)")

    # ------------------------------------------------------------------ publishing
    def _dims(self):
        space = self.run.task.space
        return tuple(zip(space.dimension_names, space.shape))

    def _phase(self) -> str:
        return self.run.phase if self.run is not None else PHASE_WAITING

    def _publish_status(self) -> None:
        run, last = self.run, self.run.last if self.run is not None else None
        msg = IrlStatus(run_id=run.run_id if run else "", iteration=run.iteration if run else 0,
                        method=run.loop.method if run else self.params.method,
                        delta_mu_norm=float(last.delta_mu_norm) if last else math.nan,
                        dissimilarity=float(last.dissimilarity) if last else math.nan,
                        matched=bool(last.matched) if last else False, phase=self._phase())
        msg.header.stamp = self._stamp()
        self.pub_status.publish(msg)

    def _publish_run(self) -> None:
        """Everything a (re)joining learner or tool needs: μ_E, the task, the current request, the status."""
        self.pub_expert_mu.publish(evaluation_message(
            FeatureExpectation, expert_evaluation(self.run.task, self.run.mu_expert),
            source=FeatureExpectation.SOURCE_EXPERT, run_id=self.run.run_id, stamp=self._stamp()))
        self._publish_task()
        self._set_omega_param()
        if not self.run.finished:
            self._publish_request()
        self._publish_status()

    def _publish_task(self) -> None:
        self.pub_task.publish(task_message(IrlTask, Pose2D, Point, self.run.run_task, self._stamp()))

    def _publish_request(self) -> None:
        iteration, omega = self.run.request()
        dims = self._dims()
        self.pub_request.publish(RewardWeights(
            header=Header(stamp=self._stamp()), run_id=self.run.run_id, iteration=int(iteration),
            method=self.run.loop.method, dimension_names=[n for n, _ in dims], grid_shape=[int(k) for _, k in dims],
            weights=[float(w) for w in omega]))
        self.pub_omega.publish(ifc.reward_weights_array(Float64MultiArray, MultiArrayDimension, omega, dims))
        self._request_sent = time.monotonic()
        self._resends = 0

    def _on_reader_matched(self, status) -> None:
        """A new subscriber of the task or the requests (a learner starting or restarting mid-run): publish both
        again now, rather than at the next re-send."""
        if status.current_count_change > 0 and self.run is not None and not self.run.finished:
            resends = self._resends
            self._publish_task()
            self._publish_request()
            self._resends = resends

    def _set_omega_param(self) -> None:
        self._writing_omega = True
        try:
            self.set_parameters([Parameter("reward_weights", Parameter.Type.DOUBLE_ARRAY,
                                           [float(w) for w in self.run.loop.omega])])
        finally:
            self._writing_omega = False

    # ------------------------------------------------------------------ timers
    def _on_timer(self) -> None:
        if self.run is None:
            self._try_start()
        self._publish_status()

    def _on_retry_timer(self) -> None:
        """One IRL iteration is a request that is re-sent until its answer comes (a learner may have restarted)."""
        run = self.run
        if run is None or run.finished:
            return
        now = time.monotonic()
        if self.ledger.timed_out(now, float(self.params.learner_timeout_s)):
            return self._complete_iteration()
        waited = now - self._request_sent
        if waited < float(self.params.request_retry_s):
            return
        if self._resends == 0:
            self.get_logger().info(f"no answer for iteration {run.expected} within {waited:.1f} s; re-sending the "
                                   "task and the request until one comes")
        elif self.waits.due(("answer", run.run_id, run.expected), now):
            heard = ", ".join(sorted(self.ledger.answers)) or "none"
            self.get_logger().info(
                f"still waiting for the answer to iteration {run.expected} of run {run.run_id} (re-sent "
                f"{self._resends} times; answers so far: {heard}; subscribers of {self._name(ifc.REWARD_WEIGHTS_FULL)} "
                f"besides this node: {self.pub_request.get_subscription_count() - 1})")
        resends = self._resends + 1
        self._publish_task()
        self._publish_request()
        self._resends = resends

    # ------------------------------------------------------------------ the irl/run action
    def _on_goal_accepted(self, goal_handle) -> None:
        """Every goal is accepted; one with an invalid option is aborted when it executes (the reason in its
        result). A valid one preempts the goal and the run in progress."""
        key = bytes(goal_handle.goal_id.uuid)
        try:
            settings = goal_settings(goal_handle.request, self._run_settings(), self._check_setting)
            task = None
            if self.run is not None:  # the new run's task, from the demonstrations already collected
                task = task_of(self.soccer, self.episodes, settings) if self.episodes is not None else self.run.task
        except ValueError as exc:
            self._goal_starts[key] = str(exc)
        else:
            self._goal_starts[key] = (settings, task)
            if self._goal is not None or (self.run is not None and not self.run.finished):
                self._stop_run("preempted")
                self._end_goal("preempted")
        goal_handle.execute()

    def _check_setting(self, name: str, value) -> str | None:
        return check_value(next(p for p in PARAMS if p.name == name), value)

    async def _execute_goal(self, goal_handle):
        start = self._goal_starts.pop(bytes(goal_handle.goal_id.uuid))
        if isinstance(start, str):  # (the reason is in the goal's result; the log says it once per field and period)
            self._warn(f"goal {start.split()[0]}", f"refused an {self._name(ifc.RUN_ACTION)} goal: {start}")
            goal_handle.abort()
            return RunIrl.Result(phase="rejected", message=start)
        settings, task = start
        done = Future()
        self._goal = (goal_handle, done)
        if task is not None:
            self._start_run(Run.start(task, settings, "goal"))  # (its first feedback)
        else:
            self._goal_settings = settings  # starts when the demonstrations are complete
            self.get_logger().info(f"{self._name(ifc.RUN_ACTION)} goal accepted; it starts once the demonstrations "
                                   "are complete")
            self._goal_feedback()
        result = await done
        if result.phase == "canceled" and goal_handle.is_cancel_requested:
            goal_handle.canceled()
        elif result.matched:
            goal_handle.succeed()
        else:
            goal_handle.abort()
        return result

    def _on_cancel_request(self, goal_handle):
        if self._goal is not None and self._goal[0] is goal_handle:
            self._stop_run("canceled")
            self._end_goal("canceled")
        return CancelResponse.ACCEPT

    def _end_goal(self, phase: str) -> None:
        """The goal in progress ends (``phase``: matched, failed, canceled, preempted): its result names the run it
        had, as it is now, and how that ended."""
        if self._goal is None:
            return
        _handle, done = self._goal
        self._goal, self._goal_settings = None, None
        run = self.run
        result = RunIrl.Result(run_id=run.run_id if run else "", iterations=run.iteration if run else 0,
                               matched=phase == "matched", phase=phase,
                               message=goal_message(phase, run.iteration if run else 0,
                                                    run.loop.max_iterations if run else 0))
        if not done.done():
            done.set_result(result)

    def _goal_feedback(self) -> None:
        if self._goal is None:
            return
        run = self.run
        last = run.last if run is not None else None
        self._goal[0].publish_feedback(RunIrl.Feedback(
            run_id=run.run_id if run else "", phase=self._phase(), iteration=run.iteration if run else 0,
            delta_mu_norm=float(last.delta_mu_norm) if last else math.nan,
            dissimilarity=float(last.dissimilarity) if last else math.nan))


def _stamp_ns(stamp) -> int | None:
    """A stamp in nanoseconds; None if its nanosec is not below 1e9 (no time)."""
    return ifc.stamp_ns(stamp) if stamp.nanosec < 1_000_000_000 else None


def goal_message(phase: str, iterations: int, max_iterations: int) -> str:
    """The irl/run result's ``message`` for a goal that ended in ``phase``."""
    return {"matched": f"matched the expert at iteration {iterations}",
            "failed": f"no match within {max_iterations} iterations",
            "canceled": f"canceled at iteration {iterations}",
            "preempted": f"preempted by a new goal at iteration {iterations}"}.get(phase, phase)


def main(args=None):
    return run_node(CoordinatorNode, args)


if __name__ == "__main__":
    import sys

    sys.exit(main())

"""learner: answers IRL iteration requests — Q-learning for ω against the simulator, then μ_i.

The learner holds ROS I/O, parameters and QoS; its bookkeeping of runs and requests is
:class:`~fuzzy_irl_ros.coordination.requests.RequestBook`, its iteration thread
:class:`~fuzzy_irl_ros.coordination.worker.IterationWorker`, and the iteration itself the task layer's
(``tasks.soccer.policy.learn_policy`` then ``evaluate_policy``, i.e. ``engine.episodes.train_rounds`` and
``greedy_rollouts``), run on the simulator's batched lockstep (``nodes.lockstep.LockstepWorlds``).
With ``q_learning_on:=model`` step 2 below runs instead on the transition model measured from the
world of ``config`` (``tasks.soccer.learner.learn_policy_on_model``, as the batch experiment does);
the rollouts of steps 3–4 always run on the simulator.

Topics and services (names in :mod:`fuzzy_irl_ros.nodes.interfaces`)
--------------------------------------------------------------------
subscribed
  ``/irl/task``                 fuzzy_irl_ros_msgs/IrlTask (LATCHED, from the coordinator): the run's
                                identity, γ, feature map, warm start, grid, match test and demonstration
                                starts. The learner takes all of these from here, never from its parameters.
                                A malformed task (``task_msgs.task_from_message``: unknown method or match, a grid
                                beyond MAX_TASK_CELLS, NaN or out-of-range numbers, T_E beyond MAX_TASK_STEPS, …) is
                                rejected with a warning. A task with a new run_id
                                starts a new run (Q from zero, or from ``state_file`` if it holds that run).
  ``/irl/reward_weights_full``  fuzzy_irl_ros_msgs/RewardWeights (LATCHED): the iteration request
                                (run_id, iteration, ω). Rejected (one warning per kind and period) and never learned from:
                                another run's id, iteration 0, a wrong length or NaN/inf. The coordinator
                                re-sends a request until it is answered; a re-sent request that is being
                                worked on changes nothing, one already answered is answered again.
  ``/irl/status``               fuzzy_irl_ros_msgs/IrlStatus: phase matched/failed/canceled of this run → idle.
  ``/soccer/batch/state``       the simulator's batched lockstep answers (via BatchClient)
published
  ``/irl/learner_feature_expectations``  fuzzy_irl_ros_msgs/FeatureExpectation (LATCHED): run_id, iteration,
                                μ_i, the learner's match verdict, per start the rollout's steps, touch flag
                                and last cell (the coordinator re-checks the match), the first rollout's path,
                                the iteration's lockstep steps per second.
  ``/soccer/batch/action``, ``/soccer/batch/reset``  (via BatchClient)
client
  ``/soccer/batch/configure``   asks the simulator for ``worlds`` batch worlds; it answers with the number
                                granted and a session id that every batched request carries (a configure
                                without an answer is sent again, with the same request id).

One iteration (per request of the current run)
---------------------------------------------
1. Q and the exploration RNG are snapshotted; unless the task says ``warm_start`` (the coordinator's
   reading: ``ours`` keeps Q, ``paper`` re-learns it from zero each iteration), Q starts from zero.
2. ``rounds_per_iteration`` ε-greedy rounds (the task's training starts: round r from demonstration start
   r mod k, or alternating with the task's exploring starts; each until the first touch — absorbing,
   target R/(1−γ) — or ``max_steps``), up to N at once on the N worlds.
3. Greedy rollouts from every start (to the touch or ceil((1 + tolerance)·T_E) steps) → μ_i (eq. 3 with
   the absorbing tail) and the frontal-touch match.
4. With the task's scoring match, the greedy policy also plays on from every start until the goal or the
   largest scoring cap (``tasks.soccer.policy.play_out``): the steps to the goal per start go into the answer.
5. Save Q, the RNG state and the answer to ``state_file`` (atomically), then publish μ_i.

Faults. If the simulator stops answering (``step_timeout_s``), Q and the RNG are restored to the
snapshot, the session is dropped, and the same iteration is retried every ``retry_s`` against a
newly configured session (a restarted simulator is picked up within seconds) — the iteration is
computed exactly as if nothing had happened. A restarted learner of the same run restores Q and the
RNG from ``state_file`` and answers the coordinator's re-sent request.

Parameters (``config/learner.yaml``): their run-time changes take effect at the next iteration
(``worlds``: at the next session; ``seed``: at the next run).
"""

from __future__ import annotations

import time

from fuzzy_irl_ros_msgs.msg import FeatureExpectation, IrlStatus, IrlTask, RewardWeights
from rclpy.node import Node
from rclpy.serialization import deserialize_message, serialize_message

from ..coordination.learner_state import LearnerStateFile
from ..coordination.requests import Offer, RequestBook
from ..coordination.run import DONE_PHASES, STATUS_PHASES, RunTask
from ..coordination.worker import IterationWorker, SimulatorUnavailable
from ..engine.qlearning import QLearningConfig
from ..envs.soccer.config import SoccerConfig
from ..envs.soccer.model import load_or_build_model
from ..ratelimit import WarningGate
from ..tasks.soccer.learner import learn_policy_on_model
from ..tasks.soccer.policy import evaluate_policy, learn_policy, soccer_agent
from . import interfaces as ifc
from ._node_main import FinishMixin, NodeStartupError, run_node
from .batch_client import BatchClient, BatchTimeout
from .lockstep import LockstepWorlds
from .params import Param, declare_params
from .state_files import node_state_path
from .task_msgs import evaluation_message, task_from_message

#: a rejected message is warned about once per kind (task, foreign run, iteration 0, bad ω, ...) per this period (s)
REJECTION_WARNING_S = 10.0

PARAMS = (
    Param("rounds_per_iteration", 30, "ε-greedy training rounds per IRL iteration (round r from demo start r mod k)",
          low=1, high=100000, applies="at the next iteration"),
    Param("max_steps", 60, "lockstep steps per training round (cap; a round ends earlier at the first touch)",
          low=1, high=100000, applies="at the next iteration"),
    Param("alpha", 0.7, "Q-learning rate", low=0.0, high=1.0, low_open=True, applies="at the next iteration"),
    Param("epsilon", 0.05, "exploration rate", low=0.0, high=1.0, applies="at the next iteration"),
    Param("seed", 0, "seed of exploration and tie-breaking", low=0, high=2**31 - 1, applies="at the next run"),
    Param("worlds", 8, "batched-lockstep worlds asked of the simulator (it grants at most its limit); "
          "N rounds run at once", low=1, high=ifc.BATCH_MAX_WORLDS, applies="at the next session"),
    Param("step_timeout_s", 5.0, "wait this long for the simulator's answer to one lockstep request",
          low=0.01, high=3600.0, applies="at the next request"),
    Param("retry_s", 1.0, "after the simulator stopped answering, retry the iteration this often",
          low=0.01, high=3600.0, applies="at the next retry"),
    Param("state_file", "", "Q and the RNG after every answered iteration; a restarted learner of the same run "
          "continues from it (empty: $ROS_HOME/fuzzy_irl_ros/<node>/learner_state.json)", read_only=True),
    Param("q_learning_on", "simulator", "where the training rounds run: the simulator (lockstep) or the transition "
          "model measured from the world of config (the rollouts always run on the simulator)",
          choices=("simulator", "model"), applies="at the next iteration"),
    Param("config", "", "soccer world YAML the transition model is measured from (q_learning_on:=model; the "
          "simulator's world); empty = packaged config/soccer.yaml", read_only=True),
)


class LearnerNode(FinishMixin, Node):
    NODE_NAME = "learner"

    def __init__(self, **node_options):  # node_options: rclpy Node keywords (e.g. context, in tests)
        super().__init__(self.NODE_NAME, **node_options)
        self.params = declare_params(self, PARAMS)
        try:
            self.world_config = SoccerConfig.from_yaml(self.params.config or None)
        except (OSError, ValueError, TypeError) as exc:
            raise NodeStartupError(f"learner: bad soccer config: {exc}") from None
        self._model = None  # the transition model, measured on first use (q_learning_on:=model)

        self.pub_mu = self.create_publisher(FeatureExpectation, ifc.LEARNER_MU, ifc.LATCHED)
        self.create_subscription(IrlTask, ifc.IRL_TASK, self._on_task, ifc.LATCHED_STREAM)
        self.create_subscription(RewardWeights, ifc.REWARD_WEIGHTS_FULL, self._on_request, ifc.LATCHED_STREAM)
        self.create_subscription(IrlStatus, ifc.STATUS, self._on_status, ifc.LATCHED_STREAM)

        self.book = RequestBook()
        self.gate = WarningGate(REJECTION_WARNING_S)  # rejections: one warning per kind and period
        self.rejected = 0
        self.agent = None
        self._agent_run = None
        self.client: BatchClient | None = None
        self._session_ok = False
        self.last_steps_per_s = None
        self.state_file = LearnerStateFile(self.params.state_file or node_state_path(self, "learner_state.json"))
        self._saved = self._load_state()
        self.worker = IterationWorker(
            self.book, agent_for=self._agent_for, compute=self._iteration, deliver=self._deliver,
            answer_again=self.pub_mu.publish, retry_s=lambda: float(self.params.retry_s),
            on_retry=self._on_retry, on_error=self._on_error, alive=self.context.ok)
        self.worker.start()
        p = self.params
        self.get_logger().info(
            f"learner ready: {p.rounds_per_iteration} rounds x {p.max_steps} steps per iteration on {p.worlds} "
            f"batched-lockstep worlds; waiting for the task on {self._name(ifc.IRL_TASK)} and requests on "
            f"{self._name(ifc.REWARD_WEIGHTS_FULL)}")

    def _name(self, topic: str) -> str:
        return self.resolve_topic_name(topic)

    def _reject(self, kind: str, text: str) -> None:
        self.rejected += 1
        self.gate.warn(self.get_logger().warning, kind, text)

    # ------------------------------------------------------------------ messages
    def _on_task(self, msg) -> None:
        try:
            run = task_from_message(msg)
        except ValueError as exc:
            self._reject("task", f"rejected the task on {self._name(ifc.IRL_TASK)} (run "
                         f"{msg.run_id!r}): {exc}")
            return
        if not self.book.set_task(run):
            return  # the coordinator re-publishes its task
        t = run.task
        self.get_logger().info(
            f"run {run.run_id}: method {run.method}, γ={run.gamma}, {'fuzzy' if run.fuzzy else 'one-hot'} features, "
            f"Q {'kept across' if run.warm_start else 're-learned in each of the'} iterations, {len(t.starts)} "
            f"demonstration starts, expert steps to first touch {t.expert_touch_steps}")

    def _on_request(self, msg) -> None:
        got = self.book.offer(msg.run_id, msg.iteration, msg.weights)
        where = self._name(ifc.REWARD_WEIGHTS_FULL)
        if got.offer is Offer.FOREIGN_RUN:
            self._reject("request run", f"rejected reward weights for run {msg.run_id!r} on {where}: this "
                         f"learner serves run {self.book.run.run_id}; not learned from")
        elif got.offer is Offer.ITERATION_0:
            self._reject("request iteration 0", f"rejected reward weights with iteration 0 on {where} "
                         "(iterations count from 1); not learned from")
        elif got.offer is Offer.BAD_WEIGHTS:
            self._reject(f"request weights {got.kind}", f"rejected reward weights (run {msg.run_id!r}, iteration {msg.iteration}) "
                         f"on {where}: {got.problem}; not learned from")

    def _on_status(self, msg) -> None:
        if msg.phase not in STATUS_PHASES:
            return self._reject("status phase", f"ignored a status on {self._name(ifc.STATUS)} with phase "
                                f"{msg.phase[:40]!r}, not one of {', '.join(STATUS_PHASES)}")
        if msg.phase in DONE_PHASES and self.book.end_run(msg.run_id):
            self.get_logger().info(f"run {msg.run_id} ended ({msg.phase} at iteration {msg.iteration}); idle")

    # ------------------------------------------------------------------ the worker's callbacks
    def _agent_for(self, run: RunTask):
        p = self.params
        cfg = QLearningConfig(alpha=float(p.alpha), gamma=run.gamma, epsilon=float(p.epsilon),
                              warm_start=run.warm_start)
        if self._agent_run != run.run_id:
            self.agent = soccer_agent(run.task, cfg, run.fuzzy, int(p.seed))
            self._agent_run = run.run_id
            self._restore_state(run)
        self.agent.config = cfg
        return self.agent

    def _on_retry(self, job, exc) -> None:
        self._session_ok = False
        self.get_logger().warning(f"iteration {job.request.iteration} of run {job.run.run_id} not done: {exc}; "
                                  f"retrying it from its start every {float(self.params.retry_s):g} s",
                                  throttle_duration_sec=10.0)

    def _on_error(self, exc) -> None:
        self.get_logger().error(f"iteration failed: {type(exc).__name__}: {exc}")

    def _deliver(self, job, msg) -> None:
        # the state first: an answer the coordinator may count has its Q on disk, so a learner killed right after
        # answering restarts from this iteration's Q, not the one before
        try:
            self.state_file.save(job.run.run_id, job.request.iteration, self.agent, serialize_message(msg))
        except OSError as exc:
            self.get_logger().warning(f"cannot save the learner state to {self.state_file.path}: {exc}",
                                      throttle_duration_sec=60.0)
        self.pub_mu.publish(msg)

    # ------------------------------------------------------------------ lockstep session
    def _worlds(self, space) -> LockstepWorlds:
        timeout = float(self.params.step_timeout_s)
        if self.client is None:
            self.client = BatchClient(self, int(self.params.worlds), timeout=timeout)
        self.client.timeout = timeout
        if not self._session_ok:
            try:
                self.client.wait_for_simulator(timeout=timeout)
                want = int(self.params.worlds)
                got = self.client.configure(worlds=want)
            except (BatchTimeout, RuntimeError, ValueError) as exc:
                raise SimulatorUnavailable(f"no batched-lockstep session: {exc}") from None
            self._session_ok = True
            self.get_logger().info(f"batched-lockstep session {self.client.session:#x}: {got} worlds"
                                   f"{'' if got == want else f' (asked for {want})'}")
        return LockstepWorlds(self.client, space)

    # ------------------------------------------------------------------ one iteration
    def _iteration(self, job, agent):
        run, iteration, omega = job.run, job.request.iteration, job.request.omega
        if not run.warm_start:
            agent.q[:] = 0.0
        p = self.params
        rounds, max_steps = int(p.rounds_per_iteration), int(p.max_steps)
        t0 = time.monotonic()
        check = lambda: self.book.check_current(job)  # noqa: E731
        try:
            worlds = self._worlds(run.task.space)
            if p.q_learning_on == "model":
                model_steps = learn_policy_on_model(agent, self._transition_model(), run.task, omega, rounds,
                                                    max_steps, iteration)
                trained = f"{rounds} rounds ({model_steps} model steps)"
            else:
                stats = learn_policy(agent, worlds, run.task, omega, rounds, max_steps, check, iteration)
                trained = f"{rounds} rounds ({stats.absorbed} touched), {worlds.steps} training"
            train_steps = worlds.steps
            ev = evaluate_policy(agent, worlds, run.task, check)  # played on past the touch for a scoring match
        except BatchTimeout as exc:
            raise SimulatorUnavailable(f"the simulator stopped answering ({exc})") from None
        lockstep_s = time.monotonic() - t0
        matched = run.task.matches(ev)
        self.last_steps_per_s = worlds.steps / max(lockstep_s, 1e-9)
        msg = evaluation_message(FeatureExpectation, ev, source=FeatureExpectation.SOURCE_LEARNER,
                                 run_id=run.run_id, iteration=iteration, matched=matched,
                                 learner=self.get_fully_qualified_name(), stamp=self.get_clock().now().to_msg(),
                                 steps_per_s=self.last_steps_per_s)
        outcome = ", ".join(f"{s}/{c}{'' if h else ' no touch'}"
                            for s, c, h in zip(ev.touch_steps, run.task.caps, ev.touched))
        if ev.goal_steps is not None:
            outcome += "; steps to the goal/cap per start: " + ", ".join(
                f"{'no goal' if g is None else g}/{c}" for g, c in zip(ev.goal_steps, run.task.score_caps))
        self.get_logger().info(
            f"iteration {iteration}: {trained} + {worlds.steps - train_steps} eval steps in {lockstep_s:.1f} s; "
            f"lockstep {self.last_steps_per_s:.0f} steps/s ({worlds.n_worlds} worlds, {worlds.round_trips} round "
            f"trips, {worlds.round_trips / max(lockstep_s, 1e-9):.0f}/s); greedy steps/cap per start: {outcome}; "
            f"matched={matched}")
        return msg

    def _transition_model(self):
        if self._model is None:
            t0 = time.monotonic()
            self._model = load_or_build_model(self.world_config)
            self.get_logger().info(f"transition model {self._model.key} of the world in "
                                   f"{self.params.config or 'config/soccer.yaml'} ready in {time.monotonic() - t0:.1f} s")
        return self._model

    # ------------------------------------------------------------------ state across restarts
    def _load_state(self):
        """The state saved after the last answered iteration; its answer is given again if asked."""
        try:
            saved = self.state_file.load()
            if saved is not None:
                answer = deserialize_message(saved.answer, FeatureExpectation)
        except Exception as exc:  # a corrupt file (deserialization raises various types): start without it
            self.get_logger().warning(f"ignoring the learner state in {self.state_file.path}: {exc}")
            return None
        if saved is not None:
            self.book.restore_answer(saved.run_id, saved.iteration, answer)
        return saved

    def _restore_state(self, run: RunTask) -> None:
        saved = self._saved
        if saved is None or saved.run_id != run.run_id:
            return
        why = saved.restore_into(self.agent, run.run_id)
        if why is not None:
            self.get_logger().warning(f"ignoring the learner state in {self.state_file.path}: {why}")
            return
        self.get_logger().info(f"run {run.run_id}: continuing from the state after iteration {saved.iteration} "
                               f"({self.state_file.path})")

    def close(self) -> None:
        self.book.close()
        self.worker.join(timeout=2.0)


def main(args=None):
    import sys

    # The worker thread and the executor thread hand over the GIL every lockstep round trip;
    # Python's default 5 ms switch interval would cap the lockstep at ~100 round trips/s.
    sys.setswitchinterval(0.0002)
    return run_node(LearnerNode, args)


if __name__ == "__main__":
    import sys

    sys.exit(main())

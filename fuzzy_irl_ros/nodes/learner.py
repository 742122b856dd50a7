"""learner: answers IRL iteration requests — Q-learning for ω against the simulator, then μ_i.

The learner holds ROS I/O, parameters and QoS only; the iteration itself is the task layer's
(``tasks.soccer.policy.learn_policy`` then ``evaluate_policy``, i.e. ``engine.episodes.train_rounds`` and
``greedy_rollouts``), run on the simulator's batched lockstep (``nodes.lockstep.LockstepWorlds``).
With ``q_learning_on:=model`` step 2 below runs instead on the transition model measured from the
world of ``config`` (``tasks.soccer.learner.learn_policy_on_model``, as the batch experiment does);
the rollouts of steps 3–4 always run on the simulator.

Topics and services (names in :mod:`fuzzy_irl_ros.nodes.interfaces`)
--------------------------------------------------------------------
subscribed
  ``/irl/task``                 fuzzy_irl_ros_msgs/IrlTask (LATCHED, from the coordinator): the run's
                                identity, γ, feature map, grid, match test and demonstration starts.
                                The learner takes all of these from here, never from its parameters.
                                A malformed task is rejected with a warning. A task with a new run_id
                                starts a new run (Q from zero, or from ``state_file`` if it holds that run).
  ``/irl/reward_weights_full``  fuzzy_irl_ros_msgs/RewardWeights (LATCHED): the iteration request
                                (run_id, iteration, ω). Rejected with one warning and never learned from:
                                another run's id, iteration 0, a wrong length or NaN/inf. The coordinator
                                re-sends a request until it is answered; a re-sent request that is being
                                worked on changes nothing, one already answered is answered again.
  ``/irl/status``               fuzzy_irl_ros_msgs/IrlStatus: phase matched/failed/canceled of this run → idle.
  ``/soccer/batch/state``       the simulator's batched lockstep answers (via BatchClient)
published
  ``/irl/learner_feature_expectations``  fuzzy_irl_ros_msgs/FeatureExpectation (LATCHED): run_id, iteration,
                                μ_i, the learner's match verdict, per start the rollout's steps, touch flag
                                and last cell (the coordinator re-checks the match), the first rollout's path.
  ``/soccer/batch/action``, ``/soccer/batch/reset``  (via BatchClient)
client
  ``/soccer/batch/configure``   asks the simulator for ``worlds`` batch worlds; it answers with the number
                                granted and a session id that every batched request carries.

One iteration (per request of the current run)
---------------------------------------------
1. Q and the exploration RNG are snapshotted; unless ``warm_start`` Q starts from zero.
2. ``rounds_per_iteration`` ε-greedy rounds (the task's training starts: round r from demonstration start
   r mod k, or alternating with the task's exploring starts; each until the first touch — absorbing,
   target R/(1−γ) — or ``max_steps``), up to N at once on the N worlds.
3. Greedy rollouts from every start (to the touch or ceil((1 + tolerance)·T_E) steps) → μ_i (eq. 3 with
   the absorbing tail) and the frontal-touch match.
4. With the task's scoring match, the greedy policy also plays on from every start until the goal or the
   largest scoring cap (``tasks.soccer.policy.play_out``): the steps to the goal per start go into the answer.
5. Publish μ_i; save Q and the RNG state to ``state_file``.

Faults. If the simulator stops answering (``step_timeout_s``), Q and the RNG are restored to the
snapshot, the session is dropped, and the same iteration is retried every ``retry_s`` against a
newly configured session (a restarted simulator is picked up within seconds) — the iteration is
computed exactly as if nothing had happened. A restarted learner of the same run restores Q and the
RNG from ``state_file`` and answers the coordinator's re-sent request.

Parameters (``config/learner.yaml``): their run-time changes take effect at the next iteration
(``worlds``: at the next session; ``seed``: at the next run).
"""

from __future__ import annotations

import base64
import json
import threading
import time

import numpy as np
from rclpy.node import Node

from ..engine.qlearning import QLearningConfig
from ..envs.soccer.config import SoccerConfig
from ..envs.soccer.model import load_or_build_model
from ..tasks.soccer.learner import learn_policy_on_model
from ..tasks.soccer.policy import evaluate_policy, learn_policy, soccer_agent
from . import interfaces as ifc
from ._node_main import FinishMixin, NodeStartupError, run_node
from .batch_client import BatchClient, BatchTimeout
from .lockstep import LockstepWorlds
from .params import Param, declare_params
from .state_files import atomic_write, node_state_path
from .task_msgs import RunTask, evaluation_message, task_from_message

PARAMS = (
    Param("rounds_per_iteration", 30, "ε-greedy training rounds per IRL iteration (round r from demo start r mod k)",
          low=1, high=100000, applies="at the next iteration"),
    Param("max_steps", 60, "lockstep steps per training round (cap; a round ends earlier at the first touch)",
          low=1, high=100000, applies="at the next iteration"),
    Param("alpha", 0.7, "Q-learning rate", low=0.0, high=1.0, low_open=True, applies="at the next iteration"),
    Param("epsilon", 0.05, "exploration rate", low=0.0, high=1.0, applies="at the next iteration"),
    Param("warm_start", True, "keep Q across IRL iterations (false: re-learn from zero each iteration)",
          applies="at the next iteration"),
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
DONE_PHASES = ("matched", "failed", "canceled")


class Superseded(Exception):
    """The request being worked on is no longer the current one (a new run, or the learner is closing)."""


class SimulatorUnavailable(Exception):
    pass


class LearnerNode(FinishMixin, Node):
    NODE_NAME = "learner"

    def __init__(self):
        super().__init__(self.NODE_NAME)
        self.params = declare_params(self, PARAMS)
        self.state_path = self.params.state_file or str(node_state_path(self, "learner_state.json"))
        try:
            self.world_config = SoccerConfig.from_yaml(self.params.config or None)
        except (OSError, ValueError, TypeError) as exc:
            raise NodeStartupError(f"learner: bad soccer config: {exc}") from None
        self._model = None  # the transition model, measured on first use (q_learning_on:=model)

        from fuzzy_irl_ros_msgs.msg import FeatureExpectation, IrlStatus, IrlTask, RewardWeights

        self._FeatureExpectation = FeatureExpectation
        self.pub_mu = self.create_publisher(FeatureExpectation, ifc.LEARNER_MU, ifc.LATCHED)
        self.create_subscription(IrlTask, ifc.IRL_TASK, self._on_task, ifc.LATCHED_STREAM)
        self.create_subscription(RewardWeights, ifc.REWARD_WEIGHTS_FULL, self._on_request, ifc.LATCHED_STREAM)
        self.create_subscription(IrlStatus, ifc.STATUS, self._on_status, ifc.LATCHED_STREAM)

        self._cv = threading.Condition()
        self._run: RunTask | None = None  # the current run (from /irl/task)
        self._request = None  # (run_id, iteration, ω) of the latest valid request
        self._done_runs: set = set()
        self._warned: set = set()  # (kind, value) already warned about
        self._answer = None  # (run_id, iteration, FeatureExpectation) of the last answered request
        self._resend = False
        self._closing = False
        self.agent = None
        self._agent_run = None
        self.client: BatchClient | None = None
        self._session_ok = False
        self.rejected = 0
        self.last_steps_per_s = None
        self._saved = self._load_state()
        self._worker = threading.Thread(target=self._run_worker, name="learner-iterations", daemon=True)
        self._worker.start()
        p = self.params
        self.get_logger().info(
            f"learner ready: {p.rounds_per_iteration} rounds x {p.max_steps} steps per iteration on {p.worlds} "
            f"batched-lockstep worlds; waiting for the task on {self.resolve_topic_name(ifc.IRL_TASK)} and requests on {self.resolve_topic_name(ifc.REWARD_WEIGHTS_FULL)}")

    # ------------------------------------------------------------------ messages
    def _warn_once(self, kind: str, value, text: str) -> None:
        self.rejected += 1
        if (kind, value) not in self._warned:
            if len(self._warned) > 1000:
                self._warned.clear()
            self._warned.add((kind, value))
            self.get_logger().warning(text)

    def _on_task(self, msg) -> None:
        try:
            run = task_from_message(msg)
        except ValueError as exc:
            self._warn_once("task", msg.run_id, f"rejected the task on {self.resolve_topic_name(ifc.IRL_TASK)} (run {msg.run_id!r}): {exc}")
            return
        with self._cv:
            if self._run is not None and self._run.run_id == run.run_id:
                return  # the coordinator re-publishes its task
            self._run = run
            self._cv.notify_all()
        t = run.task
        self.get_logger().info(
            f"run {run.run_id}: method {run.method}, γ={run.gamma}, {'fuzzy' if run.fuzzy else 'one-hot'} features, "
            f"{len(t.starts)} demonstration starts, expert steps to first touch {t.expert_touch_steps}")

    def _on_request(self, msg) -> None:
        with self._cv:
            run = self._run
        if run is not None and msg.run_id != run.run_id:
            self._warn_once("run", msg.run_id, f"rejected reward weights for run {msg.run_id!r} on "
                            f"{self.resolve_topic_name(ifc.REWARD_WEIGHTS_FULL)}: this learner serves run {run.run_id}; not learned from")
            return
        if msg.iteration == 0:
            self._warn_once("iteration0", msg.run_id, f"rejected reward weights with iteration 0 on "
                            f"{self.resolve_topic_name(ifc.REWARD_WEIGHTS_FULL)} (iterations count from 1); not learned from")
            return
        n = run.n_features if run is not None else len(msg.weights)
        problem = ifc.vector_problem(list(msg.weights), n)
        if problem is not None:
            self._warn_once("weights", (msg.run_id, msg.iteration, problem),
                            f"rejected reward weights (run {msg.run_id!r}, iteration {msg.iteration}) on "
                            f"{self.resolve_topic_name(ifc.REWARD_WEIGHTS_FULL)}: {problem}; not learned from")
            return
        key = (str(msg.run_id), int(msg.iteration))
        with self._cv:
            if self._answer is not None and self._answer[:2] == key:
                self._resend = True  # answered already (perhaps before a restart): answer again
            elif self._request is not None and self._request[:2] == key:
                return  # a re-sent request that is being worked on
            self._request = (*key, np.asarray(msg.weights, dtype=np.float64))
            self._cv.notify_all()

    def _on_status(self, msg) -> None:
        if msg.phase in DONE_PHASES and msg.run_id:
            with self._cv:
                if msg.run_id not in self._done_runs:
                    self._done_runs.add(msg.run_id)
                    self._cv.notify_all()
                    self.get_logger().info(f"run {msg.run_id} ended ({msg.phase} at iteration {msg.iteration}); idle")

    # ------------------------------------------------------------------ worker
    def _next_job(self):
        """The (run, request) to work on next, or None when closing."""
        with self._cv:
            while True:
                if self._closing:
                    return None
                if self._resend and self._answer is not None:
                    self._resend = False
                    self.pub_mu.publish(self._answer[2])
                run, req = self._run, self._request
                if (run is not None and req is not None and req[0] == run.run_id and run.run_id not in self._done_runs
                        and (self._answer is None or self._answer[:2] != req[:2])):
                    return run, req
                self._cv.wait(0.5)

    def _check_current(self, run: RunTask, req) -> None:
        with self._cv:
            if (self._closing or self._run is not run or self._request is None or self._request[:2] != req[:2]
                    or run.run_id in self._done_runs):
                raise Superseded()

    def _run_worker(self) -> None:
        while True:
            job = self._next_job()
            if job is None:
                return
            try:
                self._serve(*job)
            except Superseded:
                continue
            except Exception as exc:  # keep the node alive; one line
                if self._closing or not self.context.ok():
                    return  # shutting down (SIGINT/SIGTERM): the iteration is dropped, answered after a restart
                self.get_logger().error(f"iteration failed: {type(exc).__name__}: {exc}")
                time.sleep(1.0)

    def _agent_for(self, run: RunTask):
        p = self.params
        cfg = QLearningConfig(alpha=float(p.alpha), gamma=run.gamma, epsilon=float(p.epsilon),
                              warm_start=bool(p.warm_start))
        if self._agent_run != run.run_id:
            self.agent = soccer_agent(run.task, cfg, run.fuzzy, int(p.seed))
            self._agent_run = run.run_id
            self._restore_state(run)
        self.agent.config = cfg
        return self.agent

    def _serve(self, run: RunTask, req) -> None:
        agent = self._agent_for(run)
        q0, rng0 = agent.q.copy(), agent.rng.bit_generator.state
        while True:
            self._check_current(run, req)
            try:
                msg = self._iteration(agent, run, req)
                break
            except SimulatorUnavailable as exc:
                agent.q[:] = q0
                agent.rng.bit_generator.state = rng0
                self._session_ok = False
                self.get_logger().warning(f"iteration {req[1]} of run {run.run_id} not done: {exc}; retrying it from its "
                                          f"start every {float(self.params.retry_s):g} s", throttle_duration_sec=10.0)
                self._sleep(float(self.params.retry_s), run, req)
            except Superseded:
                agent.q[:] = q0
                agent.rng.bit_generator.state = rng0
                raise
        with self._cv:
            self._answer = (run.run_id, req[1], msg)
        self.pub_mu.publish(msg)
        self._save_state(run.run_id, req[1])

    def _sleep(self, seconds: float, run, req) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self._check_current(run, req)
            time.sleep(min(0.1, max(0.0, end - time.monotonic())))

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
    def _iteration(self, agent, run: RunTask, req):
        _run_id, iteration, omega = req
        if not agent.config.warm_start:
            agent.q[:] = 0.0
        p = self.params
        rounds, max_steps = int(p.rounds_per_iteration), int(p.max_steps)
        t0 = time.monotonic()
        check = lambda: self._check_current(run, req)  # noqa: E731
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
        msg = evaluation_message(self._FeatureExpectation, ev, source=self._FeatureExpectation.SOURCE_LEARNER,
                                 run_id=run.run_id, iteration=iteration, matched=matched,
                                 learner=self.get_fully_qualified_name(), stamp=self.get_clock().now().to_msg())
        self.last_steps_per_s = worlds.steps / max(lockstep_s, 1e-9)
        outcome = ", ".join(f"{s}/{c}{'' if h else ' no touch'}"
                            for s, c, h in zip(ev.touch_steps, run.task.caps, ev.touched))
        if ev.goal_steps is not None:
            outcome += "; steps to the goal/cap per start: " + ", ".join(
                f"{'no goal' if g is None else g}/{c}" for g, c in zip(ev.goal_steps, run.task.score_caps))
        self.get_logger().info(
            f"iteration {iteration}: {trained} + {worlds.steps - train_steps} eval steps in {lockstep_s:.1f} s; lockstep {self.last_steps_per_s:.0f} "
            f"steps/s ({worlds.n_worlds} worlds, {worlds.round_trips} round trips, "
            f"{worlds.round_trips / max(lockstep_s, 1e-9):.0f}/s); greedy steps/cap per start: {outcome}; "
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
    def _save_state(self, run_id: str, iteration: int) -> None:
        from rclpy.serialization import serialize_message

        state = {"run_id": run_id, "iteration": int(iteration), "q": self.agent.q.tolist(),
                 "rng": self.agent.rng.bit_generator.state,
                 "answer": base64.b64encode(serialize_message(self._answer[2])).decode()}
        try:
            atomic_write(self.state_path, lambda f: json.dump(state, f))
        except OSError as exc:
            self.get_logger().warning(f"cannot save the learner state to {self.state_path}: {exc}",
                                      throttle_duration_sec=60.0)

    def _load_state(self) -> dict | None:
        """The state saved after the last answered iteration (and that answer, to give it again if asked)."""
        from rclpy.serialization import deserialize_message

        try:
            with open(self.state_path) as f:
                state = json.load(f)
            answer = deserialize_message(base64.b64decode(state["answer"]), self._FeatureExpectation)
            state["q"] = np.asarray(state["q"], dtype=np.float64)
        except FileNotFoundError:
            return None
        except (OSError, ValueError, KeyError, TypeError) as exc:
            self.get_logger().warning(f"ignoring the learner state in {self.state_path}: {exc}")
            return None
        self._answer = (str(state["run_id"]), int(state["iteration"]), answer)
        return state

    def _restore_state(self, run: RunTask) -> None:
        state = self._saved
        if state is None or state["run_id"] != run.run_id:
            return
        if state["q"].shape != self.agent.q.shape or not np.all(np.isfinite(state["q"])):
            self.get_logger().warning(f"ignoring the learner state in {self.state_path}: Q of shape {state['q'].shape}")
            return
        self.agent.q[:] = state["q"]
        self.agent.rng.bit_generator.state = state["rng"]
        self.get_logger().info(f"run {run.run_id}: continuing from the state after iteration {state['iteration']} "
                               f"({self.state_path})")

    def close(self) -> None:
        with self._cv:
            self._closing = True
            self._cv.notify_all()
        self._worker.join(timeout=2.0)


def main(args=None):
    import sys

    # The worker thread and the executor thread hand over the GIL every lockstep round trip;
    # Python's default 5 ms switch interval would cap the lockstep at ~100 round trips/s.
    sys.setswitchinterval(0.0002)
    return run_node(LearnerNode, args)


if __name__ == "__main__":
    import sys

    sys.exit(main())

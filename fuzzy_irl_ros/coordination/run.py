"""One IRL run of the coordinator: its identity, settings, task, μ_E, ``IrlLoop``, phase and origin.

A run starts from the demonstrations' task and the run settings (:data:`RUN_SETTINGS`, the coordinator's
parameters or an irl/run goal's fields over them) with a new random id (:func:`new_run_id`); the reading
(``engine.readings``) decides the rule's options and whether the learners keep Q across iterations
(:attr:`RunTask.warm_start`). It ends by itself (matched, failed) or is stopped: canceled by its goal's
client, or preempted by a new goal (:meth:`Run.stop`).

The phase names are those of ``fuzzy_irl_ros_msgs/IrlStatus`` (checked in ``test/nodes/test_task_msgs.py``);
``preempted`` exists only in an irl/run result (the status of a preempted run says ``canceled``).
"""

from __future__ import annotations

import secrets
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ..engine.loop import IrlLoop, IterationRecord
from ..engine.readings import get_reading
from ..envs.soccer.config import SoccerConfig
from ..tasks.soccer.settings import SoccerSettings, default_exploring_starts
from ..tasks.soccer.task import SoccerTask, task_from_episodes
from .mixture import combined_evaluation

#: the settings that define a run (a checkpoint with other values is not resumed)
RUN_SETTINGS = ("method", "reading", "fuzzy_features", "gamma", "tolerance", "front_bins", "demo_episodes",
                "max_iterations", "epsilon", "seed", "match", "score_factor", "state", "bearing_bins",
                "exploring_starts")

PHASE_WAITING = "waiting_for_demonstrations"
PHASE_LEARNING = "learning"
PHASE_MATCHED = "matched"
PHASE_FAILED = "failed"
PHASE_CANCELED = "canceled"
#: the phases a run ends in (a learner idles once its run's status says one of them)
DONE_PHASES = (PHASE_MATCHED, PHASE_FAILED, PHASE_CANCELED)
#: every phase an IrlStatus can say (fuzzy_irl_ros_msgs/IrlStatus PHASE_*)
STATUS_PHASES = (PHASE_WAITING, PHASE_LEARNING, *DONE_PHASES)
#: how a run is stopped from outside (:meth:`Run.stop`): its goal canceled, or a new goal preempting it
STOPS = ("canceled", "preempted")
#: what started a run: the coordinator's parameters (autostart) or an irl/run goal
ORIGINS = ("parameters", "goal")


@dataclass(frozen=True)
class RunTask:
    """A run as its learners see it (all of ``fuzzy_irl_ros_msgs/IrlTask``): its identity, the update rule's name,
    γ, the feature map, the task, and whether Q-learning keeps Q across IRL iterations (the reading's
    ``warm_start``: ``paper`` re-learns from zero each iteration, ``ours`` keeps it)."""

    run_id: str
    method: str
    gamma: float
    fuzzy: bool
    task: SoccerTask
    warm_start: bool = True

    @property
    def n_features(self) -> int:
        return self.task.grid.n_features


def new_run_id() -> str:
    """A new run's identity: 16 random hex digits."""
    return secrets.token_hex(8)


def task_settings(settings: Mapping, n_demos: int) -> SoccerSettings:
    """The task settings of a run's settings (:data:`RUN_SETTINGS` values) for ``n_demos`` demonstrations."""
    exploring = int(settings["exploring_starts"])
    return SoccerSettings(n_demos=int(n_demos), tolerance=float(settings["tolerance"]),
                          front_bins=int(settings["front_bins"]), match=str(settings["match"]),
                          score_factor=float(settings["score_factor"]), state=str(settings["state"]),
                          bearing_bins=int(settings["bearing_bins"]),
                          exploring_starts=default_exploring_starts(settings["state"]) if exploring < 0 else exploring)


def task_of(config: SoccerConfig, episodes: Sequence, settings: Mapping) -> SoccerTask:
    """The task of demonstration episodes (each with ``robots`` and ``balls``, one per control step) under a run's
    settings; ValueError if they cannot make one (too few episodes with a touch; for the scoring match, a
    demonstration without a goal)."""
    task = task_from_episodes(config, task_settings(settings, int(settings["demo_episodes"])),
                              [(e.robots, e.balls) for e in episodes])
    if task.settings.match == "score":
        task.expert_goal_steps  # noqa: B018 -- raises ValueError naming the demonstrations without a goal
    return task


class Run:
    """One IRL run: ``run_task`` (what the learners get), ``settings`` (:data:`RUN_SETTINGS` values), μ_E, the
    ``loop`` (ω, the rule's state, the history), ``origin`` (:data:`ORIGINS`) and ``stopped`` (None, or how it was
    stopped: :data:`STOPS`)."""

    def __init__(self, run_task: RunTask, settings: Mapping, mu_expert: np.ndarray, loop: IrlLoop,
                 origin: str = "parameters", stopped: str | None = None):
        if origin not in ORIGINS:
            raise ValueError(f"origin {origin!r} is not one of {', '.join(ORIGINS)}")
        self.run_task = run_task
        self.settings = dict(settings)
        self.mu_expert = np.asarray(mu_expert, dtype=np.float64)
        self.loop = loop
        self.origin = origin
        self.stopped = stopped

    @classmethod
    def start(cls, task: SoccerTask, settings: Mapping, origin: str = "parameters",
              run_id: str | None = None) -> "Run":
        """A new run of ``task`` under ``settings``: a new identity, μ_E (eq. 3, absorbing touch), ω₀."""
        st = dict(settings)
        reading = get_reading(st["reading"])
        run_task = RunTask(run_id or new_run_id(), st["method"], float(st["gamma"]), bool(st["fuzzy_features"]),
                           task, warm_start=reading.warm_start)
        mu_expert = task.expert_mu(run_task.gamma, run_task.fuzzy)
        loop = IrlLoop(st["method"], mu_expert, task.matches, rule_options=reading.rule_options(st["method"]),
                       max_iterations=int(st["max_iterations"]), epsilon=float(st["epsilon"]), seed=int(st["seed"]))
        return cls(run_task, st, mu_expert, loop, origin)

    # ------------------------------------------------------------------ what it is
    @property
    def run_id(self) -> str:
        return self.run_task.run_id

    @property
    def task(self) -> SoccerTask:
        return self.run_task.task

    @property
    def iteration(self) -> int:
        """IRL iterations counted so far."""
        return int(self.loop.iteration)

    @property
    def expected(self) -> int:
        """The iteration whose answers the run waits for (its request's)."""
        return self.iteration + 1

    @property
    def last(self) -> IterationRecord | None:
        return self.loop.history[-1] if self.loop.history else None

    @property
    def finished(self) -> bool:
        """Matched, failed or stopped: no further iteration is requested or counted."""
        return self.loop.done or self.stopped is not None

    @property
    def phase(self) -> str:
        if self.stopped is not None:
            return PHASE_CANCELED
        if self.loop.matched_at is not None:
            return PHASE_MATCHED
        if self.loop.done:
            return PHASE_FAILED
        return PHASE_LEARNING

    @property
    def outcome(self) -> str:
        """How the run ended for an irl/run result: matched, failed, canceled or preempted (else its phase)."""
        return self.stopped or self.phase

    def describe(self) -> str:
        """One line on the run's task and settings (the coordinator logs it when the run starts)."""
        t, rt = self.task, self.run_task
        return (f"run {self.run_id}: μ_E from {len(t.starts)} demonstration episodes, each up to the expert's "
                f"first touch (steps {t.expert_touch_steps}, absorbing touch, γ={rt.gamma}, "
                f"{'fuzzy' if rt.fuzzy else 'one-hot'} features, state {t.settings.state} "
                f"{'×'.join(map(str, t.space.shape))}, match {t.settings.match}"
                f"{f' (steps to the goal {t.score_caps} at most)' if t.settings.match == 'score' else ''}); "
                f"method {self.settings['method']}, reading {self.settings['reading']} "
                f"(the learners {'keep' if rt.warm_start else 're-learn'} Q "
                f"{'across' if rt.warm_start else 'in each of the'} iterations)")

    # ------------------------------------------------------------------ what happens to it
    def request(self) -> tuple[int, np.ndarray]:
        """The iteration request: (the iteration that evaluates ω, ω)."""
        return self.expected, self.loop.omega

    def count(self, answers: Mapping) -> tuple[IterationRecord, object]:
        """Count the expected iteration from its learners' answers (name → evaluation; the mixture of
        :func:`~.mixture.combined_evaluation`): the loop observes it, ω is updated unless it matched. The
        iteration's record and the combined evaluation."""
        if self.finished:
            raise RuntimeError(f"run {self.run_id} is {self.outcome}: no further iterations")
        evaluation = combined_evaluation(answers, self.task.matches)
        return self.loop.observe(evaluation), evaluation

    def stop(self, why: str) -> bool:
        """Stop the run before it ends by itself (``why``: :data:`STOPS`); False if it had finished already."""
        if why not in STOPS:
            raise ValueError(f"a run is stopped as one of {', '.join(STOPS)}, not {why!r}")
        if self.finished:
            return False
        self.stopped = why
        return True

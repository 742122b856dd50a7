"""One IRL run's result, shared by every experiment, and the loop that produces it."""

from __future__ import annotations

import time
from dataclasses import dataclass, field

from ..engine.loop import IrlLoop, PolicyEvaluation, PolicyLearner


@dataclass
class RunResult:
    method: str
    seed: int
    iterations: int | None  # first matching iteration, None if the cap was hit
    matched: bool
    epsilon_iteration: int | None
    goal_reached: bool
    steps: int
    wall_s: float
    delta_mu_norms: list[float] = field(default_factory=list)
    omega: list[float] | None = None
    agent_path: list[int] | None = None
    reading: str = ""
    maze: str = ""  # the map of a run on generated mazes ("generated:<seed>"); "" for the --map run
    stalled_at: int | None = None  # the run ended as a failure because ω stopped moving from this iteration on
    maxent_learning_rate: float | None = None  # the maze CLI's MaxEnt step of a sweep over --maxent-learning-rate

    @classmethod
    def from_loop(cls, method: str, seed: int, loop: IrlLoop, last: PolicyEvaluation, started: float,
                  keep_detail: bool, agent_path=None, **extra) -> "RunResult":
        """The result of a finished ``loop`` whose last evaluation was ``last``.

        ``started`` is the run's ``time.perf_counter()`` at its start; with ``keep_detail`` the
        ‖Δμ‖ history, the final ω and ``agent_path`` (default: the last greedy trajectory) are kept.
        """
        record = loop.history[-1]
        return cls(
            method=method, seed=seed, iterations=loop.matched_at, matched=loop.matched_at is not None,
            epsilon_iteration=loop.epsilon_at, goal_reached=record.goal_reached, steps=record.steps,
            wall_s=time.perf_counter() - started, stalled_at=loop.stalled_at,
            delta_mu_norms=[r.delta_mu_norm for r in loop.history] if keep_detail else [],
            omega=loop.omega.tolist() if keep_detail else None,
            agent_path=(list(last.trajectory) if agent_path is None else list(agent_path)) if keep_detail else None,
            **extra,
        )


def detail_runs(runs, seed: int, methods) -> dict:
    """The run of ``seed`` of each of ``methods``, keyed by method: the runs the plots show. The sweep keeps their
    detail (its job runs that seed with ``keep_detail``), so no plot runs one again."""
    by_method = {r.method: r for r in runs if r.seed == seed}
    return {m: by_method[m] for m in methods}


def run_until_done(loop: IrlLoop, learner: PolicyLearner) -> PolicyEvaluation:
    """Drive ``loop`` with an in-process learner until it matches or hits its cap; the last evaluation."""
    evaluation = None
    while not loop.done:
        evaluation = learner.learn(loop.omega.copy())
        loop.observe(evaluation)
    return evaluation

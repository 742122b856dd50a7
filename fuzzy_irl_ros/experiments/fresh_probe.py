"""Why warm-starting Q changes the iteration count: the same ω sequence, learned from zero beside it.

:class:`FreshLearnerProbe` wraps the learner of an IRL run. In every iteration it first lets a fresh learner (Q
from zero, its own seed) learn under the very ω the run's own learner is about to learn under, and records
whether that fresh learner's greedy policy would match. The run itself is unchanged: its learner sees the same
ω in the same order and reseeds the kernels' RNG itself at the start of every ``learn``.

Read as: "the reward was already good enough at iteration k" (a fresh learner matches under ω_k) against
"the run's learner matched at iteration n". With warm-started Q, n − k is the lag of the Q-learner behind
the reward (docs/method.md, "Why warm starting slows the mountain car").
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ..engine.loop import PolicyEvaluation, PolicyLearner

#: Seed of the fresh learner of iteration i of run ``seed``: far from every run's own seeds.
FRESH_SEED_BASE = 3_000_000


def fresh_seed(seed: int, iteration: int) -> int:
    return FRESH_SEED_BASE + 1000 * int(seed) + int(iteration)


@dataclass
class FreshProbeRecord:
    """Per iteration: would a learner started from zero under this iteration's ω match, and its ‖μ − μ_E‖."""

    fresh_matched: list[bool] = field(default_factory=list)
    fresh_gap: list[float] = field(default_factory=list)
    own_gap: list[float] = field(default_factory=list)

    @property
    def first_fresh_match(self) -> int | None:
        """The first iteration (1-based) whose ω a fresh learner matches under, None if none did."""
        return next((i + 1 for i, m in enumerate(self.fresh_matched) if m), None)

    def summary(self) -> dict:
        n = len(self.fresh_matched)
        return {"fresh_first_match": self.first_fresh_match, "fresh_match_share": sum(self.fresh_matched) / max(n, 1),
                "fresh_gap_mean": float(np.mean(self.fresh_gap)) if n else None,
                "own_gap_mean": float(np.mean(self.own_gap)) if n else None}


class FreshLearnerProbe:
    """A :class:`~fuzzy_irl_ros.engine.loop.PolicyLearner` that is ``learner`` plus the fresh-learner probe.

    ``make_fresh(iteration)`` builds a learner whose Q starts from zero; ``matches(evaluation)`` is the run's match
    test; ``mu_expert`` only for the recorded gaps.
    """

    def __init__(self, learner: PolicyLearner, make_fresh: Callable[[int], PolicyLearner],
                 matches: Callable[[PolicyEvaluation], bool], mu_expert: np.ndarray):
        self.learner = learner
        self.make_fresh = make_fresh
        self.matches = matches
        self.mu_expert = np.asarray(mu_expert, dtype=np.float64)
        self.n_features = learner.n_features
        self.record = FreshProbeRecord()

    def learn(self, omega: np.ndarray) -> PolicyEvaluation:
        iteration = len(self.record.fresh_matched) + 1
        fresh = self.make_fresh(iteration).learn(omega.copy())
        own = self.learner.learn(omega)
        self.record.fresh_matched.append(bool(self.matches(fresh)))
        self.record.fresh_gap.append(float(np.linalg.norm(fresh.mu - self.mu_expert)))
        self.record.own_gap.append(float(np.linalg.norm(own.mu - self.mu_expert)))
        return own


def probe_table(runs, methods) -> str:
    """Markdown: per method, when the runs matched beside when a fresh learner would first have matched."""
    lines = ["| method | runs | run matched | run's iteration | fresh learner first matches at | runs where the fresh "
             "learner matched earlier | iterations a fresh learner matches | mean ‖μ_E − μ‖: run / fresh |",
             "|---|---:|---:|---:|---:|---:|---:|---:|"]
    for method in methods:
        rs = [r for r in runs if r.method == method and getattr(r, "probe", None)]
        if not rs:
            continue
        own = [r.iterations for r in rs if r.matched]
        first = [r.probe["fresh_first_match"] for r in rs if r.probe["fresh_first_match"] is not None]
        earlier = sum(1 for r in rs if r.probe["fresh_first_match"] is not None
                      and (not r.matched or r.probe["fresh_first_match"] < r.iterations))
        share = np.mean([r.probe["fresh_match_share"] for r in rs])
        gaps = (np.mean([r.probe["own_gap_mean"] for r in rs]), np.mean([r.probe["fresh_gap_mean"] for r in rs]))
        lines.append(f"| {method} | {len(rs)} | {len(own)} | {_mean_sd(own)} | {_mean_sd(first)} ({len(first)} runs) "
                     f"| {earlier} | {share:.0%} | {gaps[0]:.2f} / {gaps[1]:.2f} |")
    return "\n".join(lines)


def _mean_sd(values) -> str:
    if not values:
        return "—"
    return f"{np.mean(values):.1f} ± {np.std(values, ddof=1) if len(values) > 1 else 0.0:.1f}"

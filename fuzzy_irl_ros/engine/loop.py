"""The IRL loop: learn a policy for ω → μ_i → test for a match → update ω.

One :class:`IrlLoop` drives every method, in the batch experiment CLI (``iterate`` with an
in-process learner) and in the ROS coordinator (``observe`` with μ_i received from the
learner node). It does no I/O; ``state_dict``/``from_state_dict`` make it checkpointable.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from .methods import make_rule
from .updates import FeatureRange, dissimilarity_scalar, feature_expectation_difference


@dataclass
class PolicyEvaluation:
    """What a learner reports after one IRL iteration's policy learning."""

    mu: np.ndarray  # μ_i, eq. (3)
    trajectory: Sequence[int]  # the greedy policy's discrete state sequence
    goal_reached: bool
    steps: int
    info: dict = field(default_factory=dict)


class PolicyLearner(Protocol):
    n_features: int

    def learn(self, omega: np.ndarray) -> PolicyEvaluation: ...


def exact_path_match(expert_path: Sequence[int]) -> Callable[[PolicyEvaluation], bool]:
    """The maze's "matches the expert": the greedy state sequence equals the expert's, start to goal."""
    target = tuple(int(s) for s in expert_path)
    return lambda ev: ev.goal_reached and tuple(int(s) for s in ev.trajectory) == target


@dataclass
class IterationRecord:
    iteration: int
    delta_mu_norm: float
    matched: bool
    goal_reached: bool
    steps: int
    stats: dict
    dissimilarity: float = float("nan")  # eq. (11) as one scalar, over the observed feature ranges


class IrlLoop:
    """Iterates an update rule against a learner until the learner matches the expert.

    Iteration 1 evaluates the policy learned under ω₀; an iteration that matches ends the
    run without a further update (docs/method.md, "Counting iterations").

    A rule whose update leaves ω exactly as it was has stopped moving (projection when the greedy path
    repeats: μ̄ stays put). With ``stall_patience`` > 0 the run ends as a failure once that has
    happened in that many consecutive iterations; ``stalled_at`` is then the first of them
    (docs/method.md, "Projection can stop moving"). 0 never stops a run for it.
    """

    def __init__(
        self,
        method: str,
        mu_expert: np.ndarray,
        matcher: Callable[[PolicyEvaluation], bool],
        *,
        rule_options: dict | None = None,
        max_iterations: int = 300,
        epsilon: float = 1e-3,
        seed: int = 0,
        stall_patience: int = 0,
    ):
        self.method = method
        self.rule_options = dict(rule_options or {})
        self.rule = make_rule(method, self.rule_options)
        self.mu_expert = np.asarray(mu_expert, dtype=np.float64)
        if not np.all(np.isfinite(self.mu_expert)):
            raise ValueError("expert feature expectations contain NaN or inf")
        self.matcher = matcher
        self.max_iterations = int(max_iterations)
        self.epsilon = float(epsilon)
        self.omega = self.rule.initial_omega(self.mu_expert.size, np.random.default_rng(seed))
        self.iteration = 0
        self.matched_at: int | None = None
        self.epsilon_at: int | None = None
        self.history: list[IterationRecord] = []
        self.stall_patience = int(stall_patience)
        self.unchanged_since: int | None = None  # first iteration of the current run of updates that left ω as it was
        self.stalled_at: int | None = None
        self.feature_range = FeatureRange()  # for the reported eq.-11 dissimilarity, whatever the rule

    @property
    def n_features(self) -> int:
        return self.mu_expert.size

    @property
    def done(self) -> bool:
        return self.matched_at is not None or self.stalled_at is not None or self.iteration >= self.max_iterations

    def iterate(self, learner: PolicyLearner) -> IterationRecord:
        """One full iteration with an in-process learner."""
        return self.observe(learner.learn(self.omega.copy()))

    def observe(self, evaluation: PolicyEvaluation, matched: bool | None = None) -> IterationRecord:
        """Take the learner's μ_i for the current ω, test for a match, and update ω.

        ``matched`` overrides the matcher when the caller already knows (e.g. a remote learner).
        """
        if self.done:
            raise RuntimeError("the IRL run is finished; no further iterations")
        mu = np.asarray(evaluation.mu, dtype=np.float64)
        if mu.shape != self.mu_expert.shape:
            raise ValueError(f"μ_i has {mu.size} values, expected {self.mu_expert.size}")
        if not np.all(np.isfinite(mu)):
            raise ValueError("μ_i contains NaN or inf")
        self.iteration += 1
        delta_mu = feature_expectation_difference(self.mu_expert, mu)
        delta_norm = float(np.linalg.norm(delta_mu))
        dissim = dissimilarity_scalar(delta_mu, self.feature_range.observe(self.mu_expert, mu))
        is_match = bool(self.matcher(evaluation) if matched is None else matched)
        if self.epsilon_at is None and delta_norm <= self.epsilon:
            self.epsilon_at = self.iteration
        stats: dict = {}
        if is_match:
            self.matched_at = self.iteration
        else:
            previous = self.omega
            self.omega, stats = self.rule.update(self.omega, self.mu_expert, mu)
            self._track_stall(np.array_equal(previous, self.omega))
        record = IterationRecord(
            self.iteration, delta_norm, is_match, bool(evaluation.goal_reached), int(evaluation.steps), stats,
            dissim,
        )
        self.history.append(record)
        return record

    def _track_stall(self, unchanged: bool) -> None:
        if not unchanged:
            self.unchanged_since = None
            return
        if self.unchanged_since is None:
            self.unchanged_since = self.iteration
        if self.stall_patience > 0 and self.iteration - self.unchanged_since + 1 >= self.stall_patience:
            self.stalled_at = self.unchanged_since

    # ------------------------------------------------------------------ checkpointing
    def state_dict(self) -> dict:
        return {
            "method": self.method,
            "rule_options": self.rule_options,
            "rule_state": self.rule.state_dict(),
            "mu_expert": self.mu_expert.tolist(),
            "omega": self.omega.tolist(),
            "iteration": self.iteration,
            "matched_at": self.matched_at,
            "epsilon_at": self.epsilon_at,
            "max_iterations": self.max_iterations,
            "epsilon": self.epsilon,
            "history": [r.__dict__ for r in self.history],
            "feature_range": self.feature_range.state_dict(),
            "stall_patience": self.stall_patience,
            "unchanged_since": self.unchanged_since,
            "stalled_at": self.stalled_at,
        }

    @classmethod
    def from_state_dict(cls, state: dict, matcher: Callable[[PolicyEvaluation], bool]) -> "IrlLoop":
        loop = cls(
            state["method"],
            np.asarray(state["mu_expert"]),
            matcher,
            rule_options=state.get("rule_options"),
            max_iterations=state["max_iterations"],
            epsilon=state["epsilon"],
            stall_patience=state.get("stall_patience", 0),
        )
        loop.rule.load_state_dict(state.get("rule_state", {}))
        loop.omega = np.asarray(state["omega"], dtype=np.float64)
        loop.iteration = int(state["iteration"])
        loop.matched_at = state.get("matched_at")
        loop.epsilon_at = state.get("epsilon_at")
        loop.history = [IterationRecord(**r) for r in state.get("history", [])]
        loop.feature_range.load_state_dict(state.get("feature_range", {}))
        loop.unchanged_since = state.get("unchanged_since")
        loop.stalled_at = state.get("stalled_at")
        return loop

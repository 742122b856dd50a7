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

from .updates import (
    DissimilarityRule,
    EnsembleRule,
    MaxEntRule,
    ProjectionRule,
    FeatureRange,
    UpdateRule,
    dissimilarity_scalar,
    feature_expectation_difference,
)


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


def make_rule(method: str, options: dict | None = None) -> UpdateRule:
    """The update rule behind a method name; ``options`` are the rule's documented readings."""
    options = dict(options or {})
    if method == "projection":
        return ProjectionRule()
    if method == "ensemble":
        return EnsembleRule(**options)
    if method in ("dissimilarity", "fuzzy"):
        rule = DissimilarityRule(**options)
        rule.name = method
        return rule
    if method == "maxent":
        return MaxEntRule(**options)
    raise ValueError(f"unknown IRL method {method!r}; choose from {', '.join(METHODS)}")


METHODS = ("projection", "ensemble", "dissimilarity", "fuzzy", "maxent")

#: Which feature map Φ a run uses (in R = ω·φ and μ), independent of the update rule: ``auto`` is the paper's
#: pairing (fuzzy memberships for the ``fuzzy`` method only; one-hot cells for every other method); ``onehot`` /
#: ``fuzzy`` force one map for any method, so the feature map and the update rule can be measured separately.
#: The Q-learner is a third, separate choice (Q_LEARNERS), whose ``auto`` follows this one.
FEATURE_MAPS = ("auto", "onehot", "fuzzy")


def uses_fuzzy_features(method: str, features: str = "auto") -> bool:
    """Whether a run of ``method`` with feature-map choice ``features`` uses fuzzy features (see FEATURE_MAPS)."""
    if features not in FEATURE_MAPS:
        raise ValueError(f"unknown feature map {features!r}; choose from {', '.join(FEATURE_MAPS)}")
    if method not in METHODS:
        raise ValueError(f"unknown IRL method {method!r}; choose from {', '.join(METHODS)}")
    if features == "auto":
        return method == "fuzzy"
    return features == "fuzzy"


#: Which Q-learner a run uses where an experiment has a choice (mountain car, soccer; the maze's Q is tabular on
#: its cells), independent of the feature map and of the update rule: ``crisp`` is tabular Q over the grid's cells
#: (the one cell containing x, weight 1); ``fuzzy`` the membership-weighted Q-learner, Q(x,a) = Σ_c m_c(x) Q[c,a]
#: with the update Q[c,a] += α m_c(x) δ; ``auto`` follows the feature map (the pairing before the option existed:
#: the fuzzy Q-learner iff :func:`uses_fuzzy_features`), so every run without the option is unchanged.
Q_LEARNERS = ("auto", "crisp", "fuzzy")


def uses_fuzzy_q_learner(method: str, q_learner: str = "auto", features: str = "auto") -> bool:
    """Whether a run of ``method`` uses the membership-weighted Q-learner (see Q_LEARNERS); ``features`` is the
    run's feature-map choice, which ``auto`` follows."""
    if q_learner not in Q_LEARNERS:
        raise ValueError(f"unknown Q-learner {q_learner!r}; choose from {', '.join(Q_LEARNERS)}")
    fuzzy_features = uses_fuzzy_features(method, features)  # validates method and features
    if q_learner == "auto":
        return fuzzy_features
    return q_learner == "fuzzy"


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

"""IRL reward-weight update rules, one per paper concept.

Each rule maps (ω_i, μ_E, μ_i) to ω_{i+1}. Rules carry a small, serializable state
(the projection point μ̄, the ensemble's feature weights D, the observed feature ranges)
so the IRL loop can be checkpointed and resumed. Every ambiguity of the paper is decided
in ``docs/method.md``; the option names here match that document.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


# --------------------------------------------------------------------------- equations
def feature_expectation_difference(mu_expert: np.ndarray, mu_agent: np.ndarray) -> np.ndarray:
    """Eq. (10): Δμ_i = μ_E − μ_i."""
    return np.asarray(mu_expert, dtype=np.float64) - np.asarray(mu_agent, dtype=np.float64)


def mismatched_features(
    mu_expert: np.ndarray, mu_agent: np.ndarray, atol: float = 1e-6, rtol: float = 0.0
) -> np.ndarray:
    """Algorithm 1, step 4: which features k have μ_i^k ≠ μ_E^k (a "misclassified sample").

    For real numbers "≠" is read as |μ_i^k − μ_E^k| > atol + rtol·|μ_E^k| (docs/method.md).
    """
    return np.abs(mu_agent - mu_expert) > atol + rtol * np.abs(mu_expert)


def ensemble_error_rate(d: np.ndarray, mismatched: np.ndarray) -> float:
    """Eq. (6) / Algorithm 1 step 4: E_i = Σ_{k: μ_i^k ≠ μ_E^k} D_i(k)."""
    return float(np.sum(d[mismatched]))


def classifier_weight(error_rate: float, clip: float = 1e-10) -> float:
    """Eq. (7): α_i = ln((1 − E_i) / E_i), with E_i clipped to [clip, 1 − clip]."""
    e = min(max(error_rate, clip), 1.0 - clip)
    return float(np.log((1.0 - e) / e))


def adaboost_feature_weights(
    d: np.ndarray, mismatched: np.ndarray, alpha: float, literal_squared: bool = False
) -> np.ndarray:
    """Eq. (8) / Algorithm 1 steps 5–6: D_{i+1}(k) ∝ D_i(k)·(e^{−α_i} if matched else 1), normalised.

    ``literal_squared`` reads step 5 as printed, where D_i(k) appears twice for matched
    features (D_i(k)² e^{−α_i}); docs/method.md explains why that reading is not the default.
    """
    matched_factor = np.exp(-alpha) * (d if literal_squared else 1.0)
    unnormalised = d * np.where(mismatched, 1.0, matched_factor)
    z = unnormalised.sum()  # eq. (8): Z_i
    if not np.isfinite(z) or z <= 0.0:
        return np.full_like(d, 1.0 / d.size)
    return unnormalised / z


DISSIMILARITY_SCALES = ("rms", "per_feature", "normalized")


def dissimilarity(delta_mu: np.ndarray, feature_range: np.ndarray, scale: str = "per_feature") -> np.ndarray:
    """Eq. (11): the step size S of eq. (12) from the range-normalised differences Δμ_j / range_j.

    ``rms`` (literal): one scalar S = sqrt(mean_j (Δμ_j / range_j)²) for every feature.
    ``per_feature``: S_j = |Δμ_j| / range_j, each feature's own term of eq. (11).
    ``normalized`` (our extension): S_j = 1 / range_j, so that S_j Δμ_j is eq. (11)'s
    normalised difference itself and late-path features move as fast as early ones.
    Features with zero observed range (never visited by anyone) get S_j = 0.
    """
    visited = feature_range > 0.0
    safe = np.where(visited, feature_range, 1.0)
    scaled = np.where(visited, delta_mu / safe, 0.0)
    if scale == "per_feature":
        return np.abs(scaled)
    if scale == "normalized":
        return np.where(visited, 1.0 / safe, 0.0)
    if scale == "rms":
        return np.full_like(delta_mu, np.sqrt(np.mean(scaled**2)))
    raise ValueError(f"unknown dissimilarity scale {scale!r}; choose from {', '.join(DISSIMILARITY_SCALES)}")


def projection_point(mu_bar: np.ndarray, mu_agent: np.ndarray, mu_expert: np.ndarray) -> np.ndarray:
    """Abbeel & Ng (2004), projection method: orthogonal projection of μ_E onto the line μ̄_{i−1}→μ_i.

    μ̄_i = μ̄_{i−1} + [(μ_i − μ̄_{i−1})·(μ_E − μ̄_{i−1}) / ‖μ_i − μ̄_{i−1}‖²] (μ_i − μ̄_{i−1}).
    """
    step = mu_agent - mu_bar
    denom = float(step @ step)
    if denom == 0.0:
        return mu_bar.copy()
    return mu_bar + (float(step @ (mu_expert - mu_bar)) / denom) * step


# --------------------------------------------------------------------------- rules
class UpdateRule:
    """Interface: ``initial_omega``, ``update`` and a JSON-friendly state."""

    name = "base"

    def initial_omega(self, n_features: int, rng: np.random.Generator) -> np.ndarray:
        return np.zeros(n_features)

    def update(self, omega: np.ndarray, mu_expert: np.ndarray, mu_agent: np.ndarray) -> tuple[np.ndarray, dict]:
        raise NotImplementedError

    def state_dict(self) -> dict:
        return {}

    def load_state_dict(self, state: dict) -> None:
        pass


def _array_or_none(value):
    return None if value is None else np.asarray(value, dtype=np.float64)


def _list_or_none(value):
    return None if value is None else np.asarray(value).tolist()


class ProjectionRule(UpdateRule):
    """Abbeel & Ng (2004) projection method, the paper's counterpart: ω_{i+1} = μ_E − μ̄_i."""

    name = "projection"

    def __init__(self):
        self.mu_bar: np.ndarray | None = None

    def update(self, omega, mu_expert, mu_agent):
        if self.mu_bar is None:
            self.mu_bar = np.array(mu_agent, dtype=np.float64)  # μ̄_0 = μ_0
        else:
            self.mu_bar = projection_point(self.mu_bar, mu_agent, mu_expert)
        new_omega = mu_expert - self.mu_bar
        return new_omega, {"t": float(np.linalg.norm(new_omega))}

    def state_dict(self):
        return {"mu_bar": _list_or_none(self.mu_bar)}

    def load_state_dict(self, state):
        self.mu_bar = _array_or_none(state.get("mu_bar"))


@dataclass
class EnsembleRule(UpdateRule):
    """Algorithm 1: AdaBoost.M1-style feature weights D (eqs. 6–8), then ω ← ω + D ⊙ Δμ (eq. 9)."""

    atol: float = 1e-6
    rtol: float = 0.0
    literal_squared: bool = False
    name = "ensemble"

    def __post_init__(self):
        self.d: np.ndarray | None = None

    def update(self, omega, mu_expert, mu_agent):
        if self.d is None:
            self.d = np.full(omega.size, 1.0 / omega.size)  # D_0(k) = 1/m
        wrong = mismatched_features(mu_expert, mu_agent, self.atol, self.rtol)
        error = ensemble_error_rate(self.d, wrong)
        alpha = classifier_weight(error)
        self.d = adaboost_feature_weights(self.d, wrong, alpha, self.literal_squared)
        delta_mu = feature_expectation_difference(mu_expert, mu_agent)
        return omega + self.d * delta_mu, {"error_rate": error, "alpha": alpha}  # eq. (9)

    def state_dict(self):
        return {"d": _list_or_none(self.d)}

    def load_state_dict(self, state):
        self.d = _array_or_none(state.get("d"))


class FeatureRange:
    """D_{j,range} of eq. (11): the observed range of each feature over μ_E and every μ_i seen so far."""

    def __init__(self):
        self.low: np.ndarray | None = None
        self.high: np.ndarray | None = None

    def observe(self, mu_expert: np.ndarray, mu_agent: np.ndarray) -> np.ndarray:
        """Widen the range by μ_i (and μ_E the first time); returns range_j = max_j − min_j."""
        if self.low is None:
            self.low = np.minimum(mu_expert, mu_agent).astype(np.float64)
            self.high = np.maximum(mu_expert, mu_agent).astype(np.float64)
        else:
            self.low = np.minimum(self.low, mu_agent)
            self.high = np.maximum(self.high, mu_agent)
        return self.high - self.low

    def state_dict(self) -> dict:
        return {"low": _list_or_none(self.low), "high": _list_or_none(self.high)}

    def load_state_dict(self, state: dict) -> None:
        self.low = _array_or_none(state.get("low"))
        self.high = _array_or_none(state.get("high"))


def dissimilarity_scalar(delta_mu: np.ndarray, feature_range: np.ndarray) -> float:
    """Eq. (11) read as one number: sqrt(mean_j (Δμ_j / range_j)²) (what a status report shows)."""
    return float(dissimilarity(delta_mu, feature_range, "rms")[0]) if delta_mu.size else 0.0


@dataclass
class DissimilarityRule(UpdateRule):
    """§3.2: ω_{i+1} = ω_i + S ⊙ Δμ_i (eq. 12) with the dissimilarity S of eq. (11).

    range_j is the observed range of feature j over μ_E and every μ_i seen so far.
    With fuzzy features (§3.3) this same rule is the paper's "fuzzy" method: Δμ then
    already carries credit to the neighbouring states through the memberships.
    """

    scale: str = "per_feature"
    omega_init: str = "zero"  # "zero" (Algorithm 1) or "random" (§3.2)
    omega_init_scale: float = 0.01
    name = "dissimilarity"

    def __post_init__(self):
        if self.scale not in DISSIMILARITY_SCALES:
            raise ValueError(f"unknown dissimilarity scale {self.scale!r}; choose from {', '.join(DISSIMILARITY_SCALES)}")
        self.range = FeatureRange()
        self.last_s: float = 0.0

    def initial_omega(self, n_features, rng):
        if self.omega_init == "random":
            return rng.uniform(-self.omega_init_scale, self.omega_init_scale, n_features)
        return np.zeros(n_features)

    def update(self, omega, mu_expert, mu_agent):
        feature_range = self.range.observe(mu_expert, mu_agent)
        delta_mu = feature_expectation_difference(mu_expert, mu_agent)
        s = dissimilarity(delta_mu, feature_range, self.scale)
        self.last_s = float(np.sqrt(np.mean(s**2)))
        return omega + s * delta_mu, {"dissimilarity": self.last_s}

    def state_dict(self):
        return self.range.state_dict()

    def load_state_dict(self, state):
        self.range.load_state_dict(state)


@dataclass
class MaxEntRule(UpdateRule):
    """Maximum causal entropy IRL (Ziebart 2010): ascend the dual, whose gradient is μ_E − μ_soft.

    μ_soft comes from the soft-optimal policy of the known model (``engine.tabular``). As in
    the imitation library's ``mce_irl``, the step is Adam's (Kingma & Ba 2015): discounting
    makes late-path gradients γ^t times smaller, and Adam's per-feature scaling lets those
    features move at the same pace as the early ones.
    """

    learning_rate: float = 0.1
    beta1: float = 0.9
    beta2: float = 0.999
    eps: float = 1e-8
    name = "maxent"

    def __post_init__(self):
        self.m: np.ndarray | None = None
        self.v: np.ndarray | None = None
        self.t = 0

    def update(self, omega, mu_expert, mu_agent):
        grad = feature_expectation_difference(mu_expert, mu_agent)
        if self.m is None:
            self.m, self.v = np.zeros_like(grad), np.zeros_like(grad)
        self.t += 1
        self.m = self.beta1 * self.m + (1 - self.beta1) * grad
        self.v = self.beta2 * self.v + (1 - self.beta2) * grad**2
        m_hat = self.m / (1 - self.beta1**self.t)
        v_hat = self.v / (1 - self.beta2**self.t)
        step = self.learning_rate * m_hat / (np.sqrt(v_hat) + self.eps)
        return omega + step, {"gradient_norm": float(np.linalg.norm(grad))}

    def state_dict(self):
        return {"m": _list_or_none(self.m), "v": _list_or_none(self.v), "t": self.t}

    def load_state_dict(self, state):
        self.m = _array_or_none(state.get("m"))
        self.v = _array_or_none(state.get("v"))
        self.t = int(state.get("t", 0))

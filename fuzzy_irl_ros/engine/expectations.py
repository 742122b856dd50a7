"""Feature expectations μ(π) (eq. 3) and the expert's μ_E."""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np


def discounted_feature_sum(phis: np.ndarray, gamma: float) -> np.ndarray:
    """Σ_t γ^t φ(s_t) along one trajectory; ``phis`` is (T, K), row t = φ(s_t)."""
    phis = np.asarray(phis, dtype=np.float64)
    if phis.ndim != 2:
        raise ValueError(f"phis must be (T, K), got shape {phis.shape}")
    discounts = gamma ** np.arange(phis.shape[0])
    return discounts @ phis


def feature_expectations(trajectories: Iterable[np.ndarray], gamma: float) -> np.ndarray:
    """Eq. (3): μ(π) = E[Σ_t γ^t φ(s_t) | π], estimated as the mean over rollouts.

    Each trajectory is a (T, K) array of feature vectors φ(s_0) … φ(s_T); the expert's
    μ_E is this function applied to the demonstrations.
    """
    sums = [discounted_feature_sum(p, gamma) for p in trajectories]
    if not sums:
        raise ValueError("feature_expectations needs at least one trajectory")
    return np.mean(sums, axis=0)


def tabular_feature_expectations(
    state_paths: Sequence[Sequence[int]], feature_matrix: np.ndarray, gamma: float
) -> np.ndarray:
    """Eq. (3) for a tabular task: trajectories given as state indices into Φ (S, K)."""
    return feature_expectations((feature_matrix[np.asarray(p)] for p in state_paths), gamma)

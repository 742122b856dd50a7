"""Feature expectations μ(π) (eq. 3) and the expert's μ_E."""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np
from numba import njit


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


def absorbing_tail(phi_last, steps: int, gamma: float):
    """Eq. (3)'s terms after an absorbing state x_T entered at step T = ``steps`` (it repeats forever):
    Σ_{t>T} γ^t φ(x_T) = γ^{T+1}/(1−γ) · φ(x_T).

    Linear in ``phi_last``, so an occupancy-weighted sum of φ (a stochastic policy's arrivals) works too.
    """
    return gamma ** (steps + 1) / (1.0 - gamma) * phi_last


def absorbing_feature_expectations(phi, trajectories, absorbed, gamma: float, absorbing: bool = True) -> np.ndarray:
    """Eq. (3) for episodes that may end in an absorbing state (the soccer touch, the maze goal): the mean
    over trajectories of Σ_{t≤T} γ^t φ(x_t), plus :func:`absorbing_tail` for each trajectory that ended in
    one (``absorbed``) when ``absorbing`` is on. ``phi`` maps a state to its feature vector; the sums are
    :func:`sparse_absorbing_feature_expectations`' over its nonzero entries."""
    trajectories = [list(states) for states in trajectories]
    phis = [np.asarray(phi(x), dtype=np.float64) for states in trajectories for x in states]
    if not phis:
        raise ValueError("absorbing_feature_expectations needs at least one state")
    nonzero = [np.flatnonzero(f) for f in phis]
    slots = max(1, max(c.size for c in nonzero))
    cells, weights = np.zeros((len(phis), slots), dtype=np.int64), np.zeros((len(phis), slots))
    n_active = np.array([c.size for c in nonzero], dtype=np.int64)
    for i, (f, c) in enumerate(zip(phis, nonzero)):
        cells[i, :c.size], weights[i, :c.size] = c, f[c]
    return sparse_absorbing_feature_expectations((cells, weights, n_active), [len(s) for s in trajectories],
                                                 absorbed, gamma, absorbing, phis[0].size)


def sparse_absorbing_feature_expectations(active: tuple, lengths: Sequence[int], absorbed, gamma: float,
                                          absorbing: bool, n_features: int) -> np.ndarray:
    """Eq. (3) with the absorbing tail (:func:`absorbing_feature_expectations`) with φ given by its nonzero entries:
    per trajectory the terms γ^t·φ_c(x_t) (γ^t by Python's ``**``) in order of t, then the tail's, summed into μ
    one after another (the order of the dense sum Σ_t γ^t φ(x_t): a zero entry adds nothing), then the mean.

    ``active`` = (cells (N, S), weights (N, S), n_active (N,)): row i is φ(x_i) of the i-th state of the
    trajectories laid end to end, ``lengths`` states each; a row's cells are distinct.
    """
    lengths = [int(n) for n in lengths]
    if not lengths:
        raise ValueError("sparse_absorbing_feature_expectations needs at least one trajectory")
    discounts = np.array([gamma**t for n in lengths for t in range(n)], dtype=np.float64)
    tails = np.array([absorbing_tail(1.0, n - 1, gamma) if hit and absorbing else 0.0
                      for n, hit in zip(lengths, absorbed, strict=True)], dtype=np.float64)
    cells, weights, n_active = active
    total = np.zeros(n_features)
    _accumulate_discounted_features(total, cells, weights, n_active, discounts, np.array(lengths, dtype=np.int64),
                                    tails)
    return total / len(lengths)


@njit(cache=True)
def _accumulate_discounted_features(total, cells, weights, n_active, discounts, lengths, tails):
    """total += Σ_t γ^t φ(x_t) per trajectory, then its absorbing tail (coefficient ``tails[k]``, 0: none), in the
    order of :func:`absorbing_feature_expectations`."""
    i = 0
    for k in range(lengths.shape[0]):
        for _t in range(lengths[k]):
            for j in range(n_active[i]):
                total[cells[i, j]] += discounts[i] * weights[i, j]
            i += 1
        if tails[k] != 0.0:
            last = i - 1
            for j in range(n_active[last]):
                total[cells[last, j]] += tails[k] * weights[last, j]

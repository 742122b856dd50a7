"""φ(x) of the soccer task: the one-hot cell of the learner's state or its fuzzy memberships (§3.3, Fig. 4).

Python (:func:`soccer_phi`, :func:`active_features`) and compiled (:func:`learner_features`, for the kernels, and
:func:`state_features`, many states in one call); both read the task's :class:`StateSpace`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numba import njit

from ...engine.features import FuzzyGrid, memberships_into
from .state_space import StateGrid, StateSpace, learner_cell


def soccer_phi(state, grid: FuzzyGrid, space: StateSpace, fuzzy: bool) -> np.ndarray:
    """φ(x) of a learner state: fuzzy memberships over ``grid`` or the one-hot cell of ``space``."""
    if fuzzy:
        return grid.phi(state)
    out = np.zeros(grid.n_features)
    out[space.cell(state)] = 1.0
    return out


def active_features(x, grid: FuzzyGrid, space: StateSpace, fuzzy: bool) -> tuple[np.ndarray, np.ndarray]:
    """φ(x)'s nonzero entries as (cells, weights): the memberships over the grid, or the crisp cell with weight 1
    (what ``GridQAgent.active`` gives for the same choice)."""
    if fuzzy:
        return grid.memberships(tuple(float(v) for v in x))
    return np.array([space.cell(x)]), np.ones(1)


@njit(cache=True, inline="always")
def learner_features(a, d, b, g, fuzzy, grid, cells, weights, scratch_cells, scratch_weights):
    """Active cells of the learner state (α, d, β, g) into the buffers; returns their number (allocation-free).

    Crisp: the one cell of ``StateSpace.cell`` (``state_space.learner_cell``). Fuzzy: the engine's triangular
    memberships over the :class:`StateGrid`'s fuzzy grid, i.e. exactly ``FuzzyGrid.memberships``, of as many of the
    numbers as the grid has dimensions. Buffers: ``FuzzyGrid.buffers()``.
    """
    if not fuzzy:
        cells[0] = learner_cell(a, d, b, g, grid)
        weights[0] = 1.0
        return 1
    if len(grid.counts) == 4:
        return memberships_into((a, d, b, g), grid.lows, grid.highs, grid.counts, grid.wrap, grid.width, cells,
                                weights, scratch_cells, scratch_weights)
    if len(grid.counts) == 3:
        return memberships_into((a, d, b), grid.lows, grid.highs, grid.counts, grid.wrap, grid.width, cells, weights,
                                scratch_cells, scratch_weights)
    return memberships_into((a, d), grid.lows, grid.highs, grid.counts, grid.wrap, grid.width, cells, weights,
                            scratch_cells, scratch_weights)


@njit(cache=True)
def _state_features(xs, fuzzy, grid, crisp, cells, weights, n_active):
    """Per row of ``xs`` (α, d, β, g): its crisp cell into ``crisp`` and φ's nonzero entries
    (:func:`learner_features` under the feature map ``fuzzy``) into ``cells`` / ``weights`` / ``n_active``."""
    d = len(grid.counts)
    scratch_cells = np.zeros((d, 2 * int(np.ceil(grid.width))), dtype=np.int64)
    scratch_weights = np.zeros((d, 2 * int(np.ceil(grid.width))))
    for i in range(xs.shape[0]):
        a, dist, b, g = xs[i, 0], xs[i, 1], xs[i, 2], xs[i, 3]
        crisp[i] = learner_cell(a, dist, b, g, grid)
        n_active[i] = learner_features(a, dist, b, g, fuzzy, grid, cells[i], weights[i], scratch_cells,
                                       scratch_weights)


def state_features(states: Sequence, space: StateSpace, grid: StateGrid, slots: int, fuzzy: bool
                   ) -> tuple[np.ndarray, tuple]:
    """The crisp cell (``StateSpace.cell``) of each state and φ's nonzero entries (:func:`active_features`) under the
    feature map ``fuzzy``, for many states in one compiled call: (cells (N,), (cells (N, S), weights (N, S),
    n (N,))), ``slots`` S the grid's membership slots per state."""
    xs = space.padded(states)
    n = len(states)
    crisp = np.empty(n, dtype=np.int64)
    cells, weights = np.zeros((n, slots), dtype=np.int64), np.zeros((n, slots))
    n_active = np.empty(n, dtype=np.int64)
    _state_features(xs, fuzzy, grid, crisp, cells, weights, n_active)
    return crisp, (cells, weights, n_active)

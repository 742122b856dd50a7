"""tasks.soccer.features: φ(x), one-hot or fuzzy, in Python and compiled."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fuzzy_irl_ros.envs.soccer.config import SoccerConfig
from fuzzy_irl_ros.tasks.soccer.features import learner_features
from fuzzy_irl_ros.tasks.soccer.settings import SoccerSettings
from fuzzy_irl_ros.tasks.soccer.state_space import StateSpace, soccer_grid
from fuzzy_irl_ros.tasks.soccer.task import demonstrations_task

CONFIG = SoccerConfig()


def test_fuzzy_features_sum_to_one_and_wrap():
    grid = soccer_grid(CONFIG, 1.0)
    space = StateSpace(CONFIG)
    kernel = space.kernel_grid(grid=grid)
    rng = np.random.default_rng(0)
    cells, weights, scratch_cells, scratch_weights = grid.buffers()
    for _ in range(200):
        x = (rng.uniform(0, 2 * math.pi), rng.uniform(0, 2.0))
        phi = grid.phi(x)
        assert phi.sum() == pytest.approx(1.0)
        n = learner_features(x[0], x[1], 0.0, 0.0, True, kernel, cells, weights, scratch_cells, scratch_weights)
        dense = np.zeros(180)
        np.add.at(dense, cells[:n], weights[:n])
        assert np.allclose(dense, phi)  # the compiled kernel's memberships equal FuzzyGrid's
        assert grid.crisp_cell(x) == space.cell(x)
        assert learner_features(x[0], x[1], 0.0, 0.0, False, kernel, cells, weights, scratch_cells,
                                scratch_weights) == 1 and cells[0] == space.cell(x)
    phi = grid.phi((0.01, 0.5))  # just past 0°: shares membership with the last angle bin
    active = {c // 10 for c in np.flatnonzero(phi)}
    assert active == {0, 17}


def test_state_features_are_cell_and_active():
    """``SoccerTask.state_features`` gives :meth:`SoccerTask.cell` and :meth:`SoccerTask.active` of every state."""
    rng = np.random.default_rng(3)
    for state, width in (("paper", 1.0), ("goal", 1.0), ("paper", 1.5)):
        task = demonstrations_task(CONFIG, SoccerSettings(state=state, fuzzy_width=width))
        d = len(task.grid.counts)
        xs = np.column_stack([rng.uniform(-1, 7, 500), rng.uniform(-0.2, 1.8, 500), rng.uniform(-1, 7, 500)])[:, :d]
        states = [tuple(x) for x in xs.tolist()]
        for fuzzy in (False, True):
            crisp, (cells, weights, n) = task.state_features(states, fuzzy)
            for i, x in enumerate(states):
                assert crisp[i] == task.cell(x)
                want_cells, want_weights = task.active(x, fuzzy)
                assert cells[i, :n[i]].tolist() == want_cells.tolist()
                assert weights[i, :n[i]].tolist() == want_weights.tolist()

"""Q-learning on a continuous state seen through a grid: crisp (one-hot) or fuzzy (§3.3).

:class:`GridQAgent` holds Q over grid cells and takes one transition at a time, so the
same agent learns in-process and over ROS: the loops that drive it are
:func:`fuzzy_irl_ros.engine.episodes.train_rounds` and :func:`~fuzzy_irl_ros.engine.episodes.greedy_rollouts`. With ``fuzzy=True``
action values and updates are membership-weighted over the active cells; with
``fuzzy=False`` only the crisp cell is active (plain tabular Q-learning). ``fuzzy`` is the Q-learner's choice
(engine.loop.uses_fuzzy_q_learner); the feature map φ of the reward and of μ is a separate one, the caller's
(e.g. ``tasks.soccer.linear_reward_of`` and ``evaluate_policy`` with ``fuzzy_features``), and only in the
paper's pairing are they the agent's own cells (:meth:`GridQAgent.phi`).
"""

from __future__ import annotations

import numpy as np

from .features import FuzzyGrid
from .qlearning import QLearningConfig


class GridQAgent:
    """Q over the cells of ``grid``; ``cell_of(x)`` is the crisp cell of a state (default ``grid.crisp_cell``:
    a task whose cells are numbered by its own function, e.g. soccer's ``state_cell``, passes that)."""

    def __init__(self, grid: FuzzyGrid, n_actions: int, config: QLearningConfig, fuzzy: bool, seed: int,
                 cell_of=None):
        self.grid = grid
        self.cell_of = grid.crisp_cell if cell_of is None else cell_of
        self.n_actions = int(n_actions)
        self.config = config
        self.fuzzy = bool(fuzzy)
        self.rng = np.random.default_rng(seed)
        self.q = np.zeros((grid.n_features, self.n_actions))
        self._cache: dict = {}

    def active(self, x) -> tuple[np.ndarray, np.ndarray]:
        """Active cells and weights of state ``x`` (memberships, or the crisp cell with weight 1).

        The last few states are cached: one transition asks for the same x several times.
        """
        key = tuple(float(v) for v in x)
        hit = self._cache.get(key)
        if hit is None:
            if self.fuzzy:
                hit = self.grid.memberships(key)
            else:
                hit = (np.array([self.cell_of(key)]), np.ones(1))
            if len(self._cache) >= 4:
                self._cache.pop(next(iter(self._cache)))
            self._cache[key] = hit
        return hit

    def phi(self, x) -> np.ndarray:
        """Feature vector of ``x`` over this agent's Q cells (fuzzy memberships or one-hot): φ(x) when the feature map
        is the Q-learner's (the paper's pairing)."""
        out = np.zeros(self.grid.n_features)
        cells, weights = self.active(x)
        np.add.at(out, cells, weights)
        return out

    def values(self, x) -> np.ndarray:
        """Q(x, ·) = Σ_c m_c(x) Q[c, ·]."""
        cells, weights = self.active(x)
        return weights @ self.q[cells]

    def greedy(self, x) -> int:
        return int(np.argmax(self.values(x)))

    def act(self, x, explore: bool = True) -> int:
        """ε-greedy with uniform tie-breaking (ties are common while Q is still zero)."""
        if explore and self.rng.random() < self.config.epsilon:
            return int(self.rng.integers(self.n_actions))
        v = self.values(x)
        best = np.flatnonzero(v == v.max())
        return int(best[0] if best.size == 1 else self.rng.choice(best))

    def update(self, x, action: int, reward: float, x_next, terminal: bool) -> float:
        """Q[c, a] += α m_c(x) (r + γ max_a' Q(x', a') − Q(x, a)); returns the TD error."""
        c = self.config
        target = reward if terminal else reward + c.gamma * float(self.values(x_next).max())
        cells, weights = self.active(x)
        td = target - float(weights @ self.q[cells, action])
        np.add.at(self.q[:, action], cells, c.alpha * weights * td)
        return td

    def reset(self) -> None:
        self.q[:] = 0.0

"""Q-learning on a continuous state seen through a grid: crisp (one-hot) or fuzzy (§3.3).

:class:`GridQAgent` holds Q over grid cells and takes one transition at a time, so the
same agent learns in-process (batch experiments, :func:`run_rounds`) and from live ROS
topics (the learner node feeds it transitions as they arrive). With ``fuzzy=True``
action values and updates are membership-weighted over the active cells; with
``fuzzy=False`` only the crisp cell is active (plain tabular Q-learning).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Protocol

import numpy as np

from .features import FuzzyGrid
from .qlearning import QLearningConfig


class GridQAgent:
    def __init__(self, grid: FuzzyGrid, n_actions: int, config: QLearningConfig, fuzzy: bool, seed: int):
        self.grid = grid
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
                hit = (np.array([self.grid.crisp_cell(key)]), np.ones(1))
            if len(self._cache) >= 4:
                self._cache.pop(next(iter(self._cache)))
            self._cache[key] = hit
        return hit

    def phi(self, x) -> np.ndarray:
        """Feature vector of ``x`` under this agent's view (fuzzy memberships or one-hot)."""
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


class EpisodicWorld(Protocol):
    """What :func:`run_rounds` needs from an environment (a gymnasium env adapts trivially)."""

    def start(self, index: int):
        """Reset to the ``index``-th training start; returns the state x."""

    def step(self, action: int) -> tuple[object, bool]:
        """Apply an action; returns (next state x', terminal)."""


def run_rounds(
    agent: GridQAgent,
    world: EpisodicWorld,
    reward: Callable[[object], float],
    rounds: int,
    max_steps: int,
    n_starts: int = 1,
) -> int:
    """ε-greedy Q-learning rounds against ``world``; the reward is R(x') = ω·φ(x'). Returns steps."""
    steps = 0
    for r in range(rounds):
        x = world.start(r % n_starts)
        for _ in range(max_steps):
            a = agent.act(x)
            x2, terminal = world.step(a)
            agent.update(x, a, reward(x2), x2, terminal)
            steps += 1
            x = x2
            if terminal:
                break
    return steps


def discounted_phi_sum(agent: GridQAgent, states: Sequence, gamma: float) -> np.ndarray:
    """Σ_t γ^t φ(x_t) along a state sequence, under the agent's feature view (eq. 3)."""
    out = np.zeros(agent.grid.n_features)
    for t, x in enumerate(states):
        cells, weights = agent.active(x)
        np.add.at(out, cells, gamma**t * weights)
    return out

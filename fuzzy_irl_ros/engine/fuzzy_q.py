"""Q-learning on a continuous state seen through a grid: crisp (one-hot) or fuzzy (§3.3).

:class:`GridQAgent` holds Q over grid cells and takes one transition at a time, so the
same agent learns in-process and over ROS: the loops that drive it are
:func:`fuzzy_irl_ros.engine.episodes.train_rounds` and :func:`~fuzzy_irl_ros.engine.episodes.greedy_rollouts`. With ``fuzzy=True``
action values and updates are membership-weighted over the active cells; with
``fuzzy=False`` only the crisp cell is active (plain tabular Q-learning). ``fuzzy`` is the Q-learner's choice
(engine.methods.uses_fuzzy_q_learner); the feature map φ of the reward and of μ is a separate one, the caller's
(e.g. ``tasks.soccer.policy.linear_reward_of`` and ``evaluate_policy`` with ``fuzzy_features``), and only in the
paper's pairing are they the agent's own cells (:meth:`GridQAgent.phi`).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .features import FuzzyGrid, membership_buffers, memberships_into
from .qlearning import QLearningConfig, fuzzy_action_values_into

#: unit roundoff of float64, for :func:`fuzzy_greedy_decided`'s rounding bound
_U = 2.0**-53


@njit(cache=True)
def fuzzy_greedy_decided(q, x, grid_floats, grid_ints):
    """The greedy action of a fuzzy state ``x`` where rounding cannot change it, else −1 (compiled).

    The grid is packed as ``grid_floats`` = (lows, highs, width) and ``grid_ints`` = (counts, wrap)
    (:meth:`GridQAgent.__init__`: few arguments, few conversions per call). The memberships of ``x`` are
    ``engine.features.memberships_into``'s and Q(x, ·) is ``engine.qlearning.fuzzy_action_values_into``. NumPy's
    ``weights @ Q[cells]`` of :meth:`GridQAgent.values` (BLAS) sums the same n products in another order, so the two
    differ by rounding: each is within γ_n·S_b of the exact value (any summation order, with or without fused
    multiply-adds; γ_n = n·u / (1 − n·u), u = 2⁻⁵³, S_b = Σ_c |m_c Q[c, b]|; Higham, Accuracy and Stability of
    Numerical Algorithms, §3.1). So if the loop's first maximum ``best`` exceeds every other value b by more than
    2·γ_n·(S_best + S_b) (bounded here with n + 2 terms and doubled, plus an absolute margin for subnormal
    products), NumPy's values have their strict maximum at ``best`` too and ``np.argmax`` of them is ``best``.
    Otherwise (a near or exact tie, a non-finite value) −1: the caller asks NumPy.
    """
    d = grid_ints.shape[0] // 2
    lows, highs, width = grid_floats[:d], grid_floats[d:2 * d], grid_floats[2 * d]
    counts, wrap = grid_ints[:d], grid_ints[d:]
    cells, weights, scratch_cells, scratch_weights = membership_buffers(d, width)
    n = memberships_into(x, lows, highs, counts, wrap, width, cells, weights, scratch_cells, scratch_weights)
    n_actions = q.shape[1]
    values = np.empty(n_actions)
    fuzzy_action_values_into(q, cells, weights, n, values)
    best = 0
    for b in range(1, n_actions):
        if values[b] > values[best]:
            best = b
    size_best = 0.0
    for i in range(n):
        size_best += abs(weights[i] * q[cells[i], best])
    k = (n + 2) * _U
    gamma = 4.0 * k / (1.0 - k)  # 2·γ_(n+2), doubled
    for b in range(n_actions):
        if b == best:
            continue
        size = 0.0
        for i in range(n):
            size += abs(weights[i] * q[cells[i], b])
        if not values[best] - values[b] > gamma * (size_best + size) + 1e-300:
            return -1  # also NaN and infinite values
    return best


class GridQAgent:
    """Q over the cells of ``grid``; ``cell_of(x)`` is the crisp cell of a state (default ``grid.crisp_cell``:
    a task whose cells are numbered by its own function, e.g. soccer's ``StateSpace.cell``, passes that)."""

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
        lows, highs, counts, wrap, width = grid.kernel_args()  # packed for fuzzy_greedy_decided
        self._grid_floats = np.concatenate([lows, highs, [width]]).astype(np.float64)
        self._grid_ints = np.concatenate([counts, wrap]).astype(np.int64)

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
        """argmax_a Q(x, a), the first maximum on ties: exactly ``np.argmax(self.values(x))``, faster.

        Crisp: one cell of weight 1, whose values are Q[c] (up to the sign of a zero): the same argmax. Fuzzy: the
        compiled :func:`fuzzy_greedy_decided` where rounding cannot change the answer, else :meth:`values`.
        """
        if not self.fuzzy:
            return int(self.q[self.cell_of(x if type(x) is tuple else tuple(map(float, x)))].argmax())
        key = tuple(map(float, x))  # a tuple of floats: one compiled specialisation per dimension
        a = fuzzy_greedy_decided(self.q, key, self._grid_floats, self._grid_ints)
        return a if a >= 0 else int(np.argmax(self.values(key)))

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

"""Learners for tabular tasks with a deterministic transition table (the maze).

:class:`TabularQLearner` is the paper's model-free learner (Algorithm 1, step 2);
:class:`SoftValueIterationLearner` is the model-based learner of maximum causal entropy
IRL (Ziebart 2010), which uses the known transition table instead of sampling.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
from numba import njit

from .episodes import absorbing_target
from .expectations import absorbing_feature_expectations, absorbing_tail, tabular_feature_expectations
from .features import linear_reward
from .loop import PolicyEvaluation
from .qlearning import QLearningConfig, greedy_rollout_tabular, q_learning_tabular, seed_kernels


@dataclass
class TabularTask:
    """A deterministic tabular MDP with a feature matrix Φ (S, K) and one start state.

    With ``absorbing`` a terminal state is absorbing: entering it ends the round, and it repeats
    forever — in μ (:func:`~.expectations.absorbing_tail`) and in the Q target
    (:func:`~.episodes.absorbing_target`); off, it pays R once (docs/method.md, "The maze's absorbing goal").
    """

    next_state: np.ndarray  # (S, A) int64
    terminal: np.ndarray  # (S,) bool
    start: int
    features: np.ndarray  # (S, K) float64, row s = φ(s)
    absorbing: bool = False

    def __post_init__(self):
        self.next_state = np.ascontiguousarray(self.next_state, dtype=np.int64)
        self.terminal = np.ascontiguousarray(self.terminal, dtype=np.bool_)
        self.features = np.ascontiguousarray(self.features, dtype=np.float64)
        s, _ = self.next_state.shape
        if self.terminal.shape != (s,) or self.features.shape[0] != s:
            raise ValueError("next_state, terminal and features disagree on the number of states")

    @property
    def n_states(self) -> int:
        return self.next_state.shape[0]

    @property
    def n_actions(self) -> int:
        return self.next_state.shape[1]

    @property
    def n_features(self) -> int:
        return self.features.shape[1]

    def mu(self, path, gamma: float) -> np.ndarray:
        """Eq. (3) along one state path s_0 … s_T, with the absorbing tail if it ends in a terminal state."""
        if not self.absorbing:
            return tabular_feature_expectations([path], self.features, gamma)
        return absorbing_feature_expectations(lambda s: self.features[s], [path], [bool(self.terminal[path[-1]])],
                                              gamma)

    def entry_reward(self, reward: np.ndarray, gamma: float) -> np.ndarray:
        """What entering each state is worth in a Q target that has no successor value for terminal states:
        R(s'), or for an absorbing terminal R(s')/(1−γ)."""
        if not self.absorbing:
            return reward
        return np.where(self.terminal, absorbing_target(reward, gamma, True), reward)


class TabularQLearner:
    """ε-greedy Q-learning on a :class:`TabularTask`; μ_i from one greedy rollout.

    One greedy rollout gives μ of the greedy policy exactly, since the task is deterministic.
    """

    def __init__(self, task: TabularTask, config: QLearningConfig, seed: int):
        self.task = task
        self.config = config
        self.rng = np.random.default_rng(seed)
        self.q = np.zeros((task.n_states, task.n_actions))
        self.n_features = task.n_features
        self.total_steps = 0

    def learn(self, omega: np.ndarray) -> PolicyEvaluation:
        c, task = self.config, self.task
        if not c.warm_start:
            self.q[:] = 0.0
        reward = task.entry_reward(linear_reward(omega, task.features), c.gamma)
        seed_kernels(int(self.rng.integers(2**31 - 1)))
        self.total_steps += q_learning_tabular(
            self.q, task.next_state, task.terminal, reward, task.start,
            c.rounds, c.max_steps, c.alpha, c.gamma, c.epsilon,
        )
        path = greedy_rollout_tabular(self.q, task.next_state, task.terminal, task.start, c.max_steps)
        return PolicyEvaluation(
            mu=task.mu(path, c.gamma),
            trajectory=path.tolist(),
            goal_reached=bool(task.terminal[path[-1]]),
            steps=len(path) - 1,
        )


def soft_value_iteration(
    task: TabularTask, reward: np.ndarray, gamma: float, v0: np.ndarray | None = None,
    tol: float = 1e-8, max_sweeps: int = 10_000,
):
    """Soft Bellman backup Q(s,a) = R(s') + γ V(s'), V(s) = log Σ_a exp Q(s,a) (Ziebart 2010, eq. 6.8).

    Terminal states have V = 0 (the round ends there); with ``task.absorbing`` entering one is worth
    R(s')/(1−γ) (:meth:`TabularTask.entry_reward`). ``v0`` warm-starts the sweeps (the fixed point does
    not depend on it). Sweeps until V moves by less than ``tol``. Returns (Q, log-policy, V).
    """
    reward = np.ascontiguousarray(task.entry_reward(reward, gamma), dtype=np.float64)
    v = np.zeros(task.n_states) if v0 is None else np.array(v0, dtype=np.float64)
    q = np.empty(task.next_state.shape)
    _soft_bellman_sweeps(task.next_state, task.terminal, reward, gamma, v, q, tol, max_sweeps)
    return q, q - v[:, None], v


@njit(cache=True)
def _soft_backup(next_state, terminal, reward, gamma, v, q):
    """One soft Bellman backup of every Q(s, a) from V (terminal successors have no value)."""
    for s in range(next_state.shape[0]):
        for a in range(next_state.shape[1]):
            s2 = next_state[s, a]
            q[s, a] = reward[s2] + gamma * (0.0 if terminal[s2] else v[s2])


@njit(cache=True)
def _soft_bellman_sweeps(next_state, terminal, reward, gamma, v, q, tol, max_sweeps):
    """Sweeps of :func:`soft_value_iteration` in place on ``v``; leaves in ``q`` the backup of the final V.

    Compiled: in numpy form the array overhead of each sweep dominates, and MaxEnt needs many sweeps per IRL
    iteration.
    """
    n_states, n_actions = next_state.shape
    v_new = np.empty(n_states)
    terms = np.empty(n_actions)
    for _ in range(max_sweeps):
        _soft_backup(next_state, terminal, reward, gamma, v, q)
        change = 0.0
        for s in range(n_states):
            m = q[s, 0]
            for a in range(1, n_actions):
                if q[s, a] > m:
                    m = q[s, a]
            total = 0.0
            for a in range(n_actions):
                terms[a] = _exp_of_repeat(q, s, a, m, terms)
                total += terms[a]
            v_new[s] = m + np.log(total)
            change = max(change, abs(v_new[s] - v[s]))
        v[:] = v_new
        if change < tol:
            break
    _soft_backup(next_state, terminal, reward, gamma, v, q)


@njit(cache=True, inline='always')
def _exp_of_repeat(q, s, a, m, terms):
    """exp(q[s, a] − m) of the log-sum-exp, reusing ``terms[b]`` of an earlier action b with the same Q (actions into
    the same successor, e.g. both walls of a corridor, have equal Q) and exp(0) = 1 for the maximum: the same
    numbers with about half the exp calls, which were most of a sweep."""
    x = q[s, a]
    if x == m:
        return 1.0
    for b in range(a):
        if q[s, b] == x:
            return terms[b]
    return np.exp(x - m)


def soft_feature_expectations(task: TabularTask, log_policy: np.ndarray, gamma: float, horizon: int) -> np.ndarray:
    """μ of the stochastic soft-optimal policy: Σ_t γ^t Σ_s P(s_t = s) φ(s), t ≤ horizon (eq. 3).

    With ``task.absorbing`` the mass arriving in a terminal state at step t adds its absorbing tail.
    """
    discounts, tails = _step_factors(float(gamma), int(horizon), bool(task.absorbing))
    visitation = _soft_visitation(task.next_state, task.terminal, np.exp(log_policy), task.start, discounts, tails)
    return visitation @ task.features


@functools.lru_cache(maxsize=16)
def _step_factors(gamma: float, horizon: int, absorbing: bool) -> tuple[np.ndarray, np.ndarray]:
    """γ^t for t = 0 … ``horizon`` and, if ``absorbing``, the absorbing tail's factor γ^{t+1}/(1−γ) of each step
    (made by :func:`absorbing_tail`, which is linear in φ), else an empty array; read-only, cached."""
    discounts = np.array([gamma**t for t in range(horizon + 1)])
    tails = np.array([absorbing_tail(1.0, t, gamma) for t in range(horizon + 1)]) if absorbing else discounts[:0]
    discounts.flags.writeable = tails.flags.writeable = False
    return discounts, tails


@njit(cache=True)
def _soft_visitation(next_state, terminal, policy, start, discounts, tails):
    """Σ_t γ^t P(s_t = s) (``discounts[t]`` = γ^t) over the steps of ``discounts``, plus with ``tails`` (the
    absorbing tail's factor per step; empty: none) the tail of the mass that has arrived in a terminal state; each
    step's occupancy flows on from the states that are not terminal. Compiled: the NumPy form (a ``bincount`` per
    step) cost a third of a MaxEnt iteration. The same sums in the same order (``bincount`` adds the weights in
    index order)."""
    n_states, n_actions = next_state.shape
    occupancy = np.zeros(n_states)
    occupancy[start] = 1.0
    visitation = np.zeros(n_states)
    following = np.zeros(n_states)
    for t in range(discounts.shape[0]):
        for s in range(n_states):
            visitation[s] += discounts[t] * occupancy[s]
        if tails.shape[0]:
            for s in range(n_states):
                visitation[s] += tails[t] * (occupancy[s] if terminal[s] else 0.0)
        following[:] = 0.0
        for s in range(n_states):
            alive = 0.0 if terminal[s] else occupancy[s]
            for a in range(n_actions):
                following[next_state[s, a]] += alive * policy[s, a]
        occupancy, following = following, occupancy
    return visitation


class SoftValueIterationLearner:
    """The model-based learner of maximum causal entropy IRL, reported like a Q-learner."""

    def __init__(self, task: TabularTask, config: QLearningConfig):
        self.task = task
        self.config = config
        self.n_features = task.n_features
        self.v: np.ndarray | None = None

    def learn(self, omega: np.ndarray) -> PolicyEvaluation:
        c, task = self.config, self.task
        reward = linear_reward(omega, task.features)
        q, log_policy, self.v = soft_value_iteration(task, reward, c.gamma, self.v)
        path = greedy_rollout_tabular(q, task.next_state, task.terminal, task.start, c.max_steps)
        return PolicyEvaluation(
            mu=soft_feature_expectations(task, log_policy, c.gamma, c.max_steps),
            trajectory=path.tolist(),
            goal_reached=bool(task.terminal[path[-1]]),
            steps=len(path) - 1,
        )

"""In-process learners of the soccer task for the batch experiment (Tables 4–5).

:class:`SoccerLearner` learns a policy for ω with Q-learning on the measured transition model
(``--learner model``, default: the compiled :func:`q_learning_model`) or directly in pymunk
(``--learner pymunk``: ``engine.episodes.train_rounds`` on ``worlds.PymunkWorlds``), and evaluates it with greedy
rollouts in the real pymunk world (``policy.evaluate_policy``).
"""

from __future__ import annotations

import time

import numpy as np
from numba import njit

from ...engine.features import linear_reward_active, membership_buffers
from ...engine.kernels import QSchedule, flag_kernels
from ...engine.methods import uses_fuzzy_features, uses_fuzzy_q_learner
from ...engine.qlearning import (
    QLearningConfig,
    epsilon_greedy,
    fuzzy_action_values_into,
    fuzzy_q_update_active,
    max_value,
    seed_kernels,
)
from ...envs.soccer.model import REST, TransitionModel
from .evaluation import SoccerEvaluation
from .features import learner_features
from .policy import evaluate_policy, learn_policy, soccer_agent
from .state_space import model_state_step
from .task import SoccerTask, absorbing_mu
from .worlds import PymunkWorlds


# ------------------------------------------------------------------ Q-learning on the model (numba)
@njit(cache=True, inline='always')
def model_rounds(q, omega, starts, model, grid, schedule, fuzzy_q, fuzzy_features):
    """ε-greedy Q-learning rounds on the measured model (``engine.kernels`` shape; compiled per pair of flags by
    :data:`MODEL_KERNELS`): the compiled twin of ``engine.episodes.train_rounds`` on one ``worlds.ModelWorlds``
    world (the same schedule, targets and random draws; ``test_soccer_learner.py`` checks that both give the same Q).

    Round r starts at ``starts[r % len(starts)]`` (learner states (α, d, β), ``StateSpace.padded``) with the robot
    at rest; the state moves by ``state_space.model_state_step`` on ``model`` (``TransitionModel.tables``); the
    reward on entering x' is ω·φ(x'), φ the fuzzy memberships if ``fuzzy_features`` else the one-hot cell over
    ``grid`` (``StateSpace.kernel_grid``); the Q-learner is membership-weighted if ``fuzzy_q`` (the Q-learner's own
    cells give φ when the two flags agree, the paper's pairing); touching the ball ends the round (target R/(1−γ)
    if ``schedule.absorbing``). Returns the number of steps taken.
    """
    own_reward = fuzzy_features != fuzzy_q  # the feature map is not the Q-learner's cells
    delta, touch, bearing, fine = model  # the arrays out of the tuple once (numba counts a reference per take)
    dims = len(grid.counts)
    c0, w0, sc, sw = membership_buffers(dims, grid.width)
    c1, w1, _, _ = membership_buffers(dims, grid.width)
    c2, w2, _, _ = membership_buffers(dims, grid.width)
    v = np.zeros(q.shape[1])
    alpha, gamma, epsilon = schedule.alpha, schedule.gamma, schedule.epsilon
    steps = 0
    for r in range(schedule.rounds):
        a = starts[r % starts.shape[0], 0]
        d = starts[r % starts.shape[0], 1]
        b = starts[r % starts.shape[0], 2]
        prev = REST
        n0 = learner_features(a, d, b, fuzzy_q, grid, c0, w0, sc, sw)
        for _t in range(schedule.max_steps):
            fuzzy_action_values_into(q, c0, w0, n0, v)
            act = epsilon_greedy(v, epsilon)
            a2, d2, b2, done = model_state_step(a, d, b, prev, act, delta, touch, bearing, fine, grid)
            n1 = learner_features(a2, d2, b2, fuzzy_q, grid, c1, w1, sc, sw)
            if own_reward:
                n2 = learner_features(a2, d2, b2, fuzzy_features, grid, c2, w2, sc, sw)
                reward = linear_reward_active(omega, c2, w2, n2)
            else:
                reward = linear_reward_active(omega, c1, w1, n1)
            target = reward
            if done and schedule.absorbing:
                target = reward / (1.0 - gamma)  # R(x') + γ R(x') + … in the absorbing touch state
            if not done:
                fuzzy_action_values_into(q, c1, w1, n1, v)
                target += gamma * max_value(v)
            fuzzy_q_update_active(q, c0, w0, n0, act, target, alpha)
            steps += 1
            if done:
                break
            a, d, b, prev = a2, d2, b2, act
            for i in range(n1):  # x ← x' (copied: swapping array variables costs reference-count updates)
                c0[i] = c1[i]
                w0[i] = w1[i]
            n0 = n1
    return steps


#: (fuzzy Q-learner, fuzzy features) → the compiled :func:`model_rounds`
MODEL_KERNELS = flag_kernels(model_rounds)


def q_learning_model(q, omega, starts, model, grid, schedule: QSchedule, fuzzy_q: bool, fuzzy_features: bool) -> int:
    """:func:`model_rounds` on ``q`` in place by the kernel of the pair of flags; returns the number of steps."""
    return MODEL_KERNELS[bool(fuzzy_q), bool(fuzzy_features)](q, omega, starts, model, grid, schedule)


def learn_policy_on_model(agent, model: TransitionModel, task: SoccerTask, omega, rounds: int, max_steps: int,
                          iteration: int = 1, fuzzy_features: bool | None = None) -> int:
    """Algorithm 1 step 2 on the measured model: ``policy.learn_policy``'s rounds (the same training starts of IRL
    iteration ``iteration``, targets and schedule) run by the compiled :func:`q_learning_model` on the agent's Q,
    its ε-greedy draws seeded from the agent's RNG; R = ω·φ under the feature map ``fuzzy_features`` (None: the
    agent's own cells, the paper's pairing). Returns the number of steps taken."""
    space = task.space
    starts = space.padded([space.state(p, b) for p, b in task.training_starts(rounds, iteration)])
    seed_kernels(int(agent.rng.integers(2**31 - 1)))
    schedule = QSchedule.of(agent.config, task.settings.absorbing, rounds, max_steps)
    return int(q_learning_model(agent.q, np.ascontiguousarray(omega, dtype=np.float64), starts, model.tables(),
                                task.kernel_grid, schedule, agent.fuzzy,
                                agent.fuzzy if fuzzy_features is None else bool(fuzzy_features)))


class SoccerLearner:
    """Q-learning on the learner's state; μ_i from greedy pymunk rollouts (eq. 3).

    The feature map (φ in R = ω·φ and μ; :attr:`fuzzy`) is one-hot for projection/ensemble/dissimilarity and the
    memberships for fuzzy, ``features`` ("onehot" / "fuzzy", engine.methods.FEATURE_MAPS) forces one for any method;
    the Q-learner (:attr:`fuzzy_q`) is tabular or membership-weighted, by default (``q_learner="auto"``,
    engine.methods.Q_LEARNERS) the one that goes with the feature map, ``"crisp"`` / ``"fuzzy"`` forces one.
    The rollouts are deterministic given the greedy policy, so they are cached on the
    greedy action table (the policy often does not change between IRL iterations).
    """

    def __init__(self, task: SoccerTask, method: str, q_config: QLearningConfig, seed: int,
                 model: TransitionModel | None = None, features: str = "auto", q_learner: str = "auto"):
        self.task = task
        self.fuzzy = uses_fuzzy_features(method, features)  # the feature map
        self.fuzzy_q = uses_fuzzy_q_learner(method, q_learner, features)  # the Q-learner
        self.config = q_config
        self.grid = task.grid
        self.n_features = self.grid.n_features
        self.agent = soccer_agent(task, q_config, self.fuzzy_q, seed)
        self.q = self.agent.q
        self.model = model
        self.worlds = PymunkWorlds(task.config, space=task.space)
        self.iteration = 0  # training calls so far: the IRL iteration whose training starts the next call uses
        self._cache: dict = {}
        self.omega: np.ndarray | None = None  # the ω the current policy was learned under (the last train)
        self.timing = {"q_learning": 0.0, "rollouts": 0.0}
        self.total_steps = 0
        self.rollout_steps = 0
        if task.settings.learner == "model" and model is None:
            raise ValueError("the model learner needs a TransitionModel")

    def mu(self, trajectories, touched=None) -> np.ndarray:
        """μ of state sequences (eq. 3 with the absorbing touch) under this learner's feature view."""
        touched = [True] * len(trajectories) if touched is None else touched
        return absorbing_mu(lambda x: self.task.phi(x, self.fuzzy), trajectories, touched, self.config.gamma,
                            self.task.settings.absorbing)

    def _learn_q(self, omega: np.ndarray) -> None:
        c = self.config
        self.iteration += 1
        if self.task.settings.learner == "pymunk":
            self.total_steps += learn_policy(self.agent, self.worlds, self.task, omega, c.rounds, c.max_steps,
                                             iteration=self.iteration, fuzzy_features=self.fuzzy).steps
            return
        self.total_steps += learn_policy_on_model(self.agent, self.model, self.task, omega, c.rounds, c.max_steps,
                                                  self.iteration, fuzzy_features=self.fuzzy)

    def policy_key(self) -> bytes:
        if not self.fuzzy_q:
            return np.argmax(self.q, axis=1).astype(np.int8).tobytes()
        return self.q.tobytes()  # fuzzy Q: greedy depends on Q values between cell centres

    def evaluate(self) -> SoccerEvaluation:
        """μ_i and the match inputs of the current greedy policy (cached on the policy)."""
        key = self.policy_key()
        hit = self._cache.get(key)
        if hit is None:
            hit = evaluate_policy(self.agent, self.worlds, self.task, fuzzy_features=self.fuzzy)
            self.rollout_steps += hit.steps
            if len(self._cache) > 64:
                self._cache.clear()
            self._cache[key] = hit
        return hit

    def train(self, omega: np.ndarray) -> None:
        """Algorithm 1 step 2 alone: Q-learning under R = ω·φ from the task's starts (Q from zero unless warm-started).
        ``omega`` is the ω of the current policy (:attr:`omega`)."""
        if not self.config.warm_start:
            self.q[:] = 0.0
        self.omega = np.array(omega, dtype=np.float64)
        self._learn_q(self.omega)

    def learn(self, omega: np.ndarray) -> SoccerEvaluation:
        t0 = time.perf_counter()
        self.train(omega)
        t1 = time.perf_counter()
        ev = self.evaluate()
        self.timing["q_learning"] += t1 - t0
        self.timing["rollouts"] += time.perf_counter() - t1
        return ev

"""In-process learners of the soccer task for the batch experiment (Tables 4–5 and the whole kick).

:class:`SoccerLearner` learns a policy for ω with Q-learning on the measured transition model
(``--learner model``, the compiled :func:`q_learning_model`) or directly in pymunk (``--learner pymunk``: the
compiled :func:`q_learning_pymunk`, which steps chipmunk through its C API as ``rollouts`` does), and evaluates it
with greedy rollouts in the real pymunk world (``policy.evaluate_policy``). Each compiled loop is the twin of
``engine.episodes.train_rounds`` on its worlds (``worlds.ModelWorlds``, ``worlds.PymunkWorlds``): the same schedule,
targets and random draws (``test/tasks/soccer/test_soccer_learner.py``).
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
from ...envs.soccer.chipmunk import RawSpace, body_poses, observe_bodies, traction_control_step_observe
from ...envs.soccer.config import SoccerConfig
from ...envs.soccer.model import REST, TransitionModel
from ...envs.soccer.rules import GOAL_CODE
from ...envs.soccer.world import SoccerWorld
from .evaluation import SoccerEvaluation
from .features import learner_features
from .policy import evaluate_policy, soccer_agent
from .rollouts import ControlPhysics
from .state_space import model_state_step, observed_state
from .task import SoccerTask, absorbing_mu
from .worlds import PymunkWorlds


# ------------------------------------------------------------------ Q-learning on the model (numba)
@njit(cache=True, inline='always')
def model_rounds(q, omega, starts, model, grid, schedule, fuzzy_q, fuzzy_features):
    """ε-greedy Q-learning rounds on the measured model (``engine.kernels`` shape; compiled per pair of flags by
    :data:`MODEL_KERNELS`): the compiled twin of ``engine.episodes.train_rounds`` on one ``worlds.ModelWorlds``
    world (the same schedule, targets and random draws; ``test_soccer_learner.py`` checks that both give the same Q).

    Round r starts at ``starts[r % len(starts)]`` (learner states (α, d, β, g), ``StateSpace.padded``) with the robot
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
        g = starts[r % starts.shape[0], 3]
        prev = REST
        n0 = learner_features(a, d, b, g, fuzzy_q, grid, c0, w0, sc, sw)
        for _t in range(schedule.max_steps):
            fuzzy_action_values_into(q, c0, w0, n0, v)
            act = epsilon_greedy(v, epsilon)
            a2, d2, b2, g2, done = model_state_step(a, d, b, g, prev, act, delta, touch, bearing, fine, grid)
            n1 = learner_features(a2, d2, b2, g2, fuzzy_q, grid, c1, w1, sc, sw)
            if own_reward:
                n2 = learner_features(a2, d2, b2, g2, fuzzy_features, grid, c2, w2, sc, sw)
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
            a, d, b, g, prev = a2, d2, b2, g2, act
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


# ------------------------------------------------------------------ Q-learning in pymunk (numba)
@njit(cache=True, inline='always')
def pymunk_rounds(q, omega, starts, world, grid, schedule, fuzzy_q, fuzzy_features):
    """ε-greedy Q-learning rounds in chipmunk spaces built for them (``engine.kernels`` shape; compiled per pair of
    flags by :data:`PYMUNK_KERNELS`): the compiled twin of ``engine.episodes.train_rounds`` on one
    ``worlds.PymunkWorlds`` world (the same schedule, targets and random draws; ``test_soccer_learner.py`` checks
    that both give the same Q).

    ``world`` = (bodies, params, physics, to_goal): round r runs in the space of ``bodies[r]`` (cpSpace*, robot
    cpBody*, ball cpBody*: ``chipmunk.RawSpace.build`` of its start, which ``starts[r]``, ``StateSpace.padded``, is
    the state of), observed with ``params[r]`` (``SoccerWorld.observation_params``), stepped as ``physics`` says (a
    ``rollouts.ControlPhysics`` tuple); a round whose start has ended (``starts[r]`` NaN) takes no step. Each step
    is ``chipmunk.traction_control_step_observe`` and the state ``state_space.observed_state``; absorbed is the goal
    if ``to_goal`` (the whole kick), else the touch; ended is any terminal code. The reward on entering x' is
    ω·φ(x') as in :func:`model_rounds`; the absorbing step's target is R/(1−γ) if ``schedule.absorbing``, with no
    successor value; any other step bootstraps from x' (an end or the step cap too). Returns the steps taken.
    """
    bodies, params, physics, to_goal = world
    substeps, dt, limits, twists = physics
    own_reward = fuzzy_features != fuzzy_q
    dims = len(grid.counts)
    c0, w0, sc, sw = membership_buffers(dims, grid.width)
    c1, w1, _, _ = membership_buffers(dims, grid.width)
    c2, w2, _, _ = membership_buffers(dims, grid.width)
    v = np.zeros(q.shape[1])
    alpha, gamma, epsilon = schedule.alpha, schedule.gamma, schedule.epsilon
    steps = 0
    for r in range(starts.shape[0]):
        a, d, b, g = starts[r, 0], starts[r, 1], starts[r, 2], starts[r, 3]
        if np.isnan(a):
            continue
        space, robot, ball = bodies[r, 0], bodies[r, 1], bodies[r, 2]
        n0 = learner_features(a, d, b, g, fuzzy_q, grid, c0, w0, sc, sw)
        for _t in range(schedule.max_steps):
            fuzzy_action_values_into(q, c0, w0, n0, v)
            act = epsilon_greedy(v, epsilon)
            _x, _y, _th, _bx, _by, a2, d2, b2, to_goal_d, touched, code = traction_control_step_observe(
                space, robot, ball, substeps, dt, twists[act, 0], twists[act, 1], limits[0], limits[1], limits[2],
                limits[3], limits[4], params[r])
            a2, d2, b2, g2 = observed_state(a2, d2, b2, to_goal_d, code, grid)
            absorbed = code == GOAL_CODE if to_goal else touched
            n1 = learner_features(a2, d2, b2, g2, fuzzy_q, grid, c1, w1, sc, sw)
            if own_reward:
                n2 = learner_features(a2, d2, b2, g2, fuzzy_features, grid, c2, w2, sc, sw)
                reward = linear_reward_active(omega, c2, w2, n2)
            else:
                reward = linear_reward_active(omega, c1, w1, n1)
            target = reward
            if absorbed:
                if schedule.absorbing:
                    target = reward / (1.0 - gamma)  # R(x') + γ R(x') + … in the absorbing state
            else:
                fuzzy_action_values_into(q, c1, w1, n1, v)
                target += gamma * max_value(v)
            fuzzy_q_update_active(q, c0, w0, n0, act, target, alpha)
            steps += 1
            if absorbed or code != 0:
                break
            for i in range(n1):  # x ← x' (copied: swapping array variables costs reference-count updates)
                c0[i] = c1[i]
                w0[i] = w1[i]
            n0 = n1
    return steps


#: (fuzzy Q-learner, fuzzy features) → the compiled :func:`pymunk_rounds`
PYMUNK_KERNELS = flag_kernels(pymunk_rounds)


class PymunkRounds:
    """The spaces and constants of :func:`q_learning_pymunk` for one world config: a ``chipmunk.RawSpace`` per round
    (built afresh for every call: a fresh world per round, as ``PymunkWorlds.reset`` makes) and the control step's
    numbers (``SoccerWorld.traction_args``, ``traction_limits``, ``discrete_twists``)."""

    def __init__(self, config: SoccerConfig):
        world = SoccerWorld(config)
        self.config = config
        self.world = world
        self.physics = tuple(ControlPhysics(*world.traction_args(), np.array(world.traction_limits(), dtype=np.float64),
                                            world.discrete_twists()))
        self._spaces: list[RawSpace] = []

    def build(self, starts, space) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """A fresh chipmunk space per start ((robot pose, ball) pairs): (bodies (R, 3), observation params (R, P),
        start states (R, 4), NaN where the start has ended already), as ``PymunkWorlds.reset`` would observe them
        (``space``: the learner's ``StateSpace``)."""
        while len(self._spaces) < len(starts):
            self._spaces.append(RawSpace(self.config))
        bodies = np.empty((len(starts), 3), dtype=np.int64)
        params, states = [], np.empty((len(starts), 4))
        for r, (robot, ball) in enumerate(starts):
            bodies[r] = self._spaces[r].build(robot, ball)
            p = self.world.observation_params(body_poses(int(bodies[r, 1]), int(bodies[r, 2]))[3:])
            observation = observe_bodies(int(bodies[r, 1]), int(bodies[r, 2]), p)
            params.append(p)
            states[r] = np.nan if observation[-1] else space.kernel_state(space.of_observation(observation))
        return bodies, np.array(params), states

    def free(self) -> None:
        for raw in self._spaces:
            raw.free()


_PYMUNK_ROUNDS: dict = {}


def pymunk_rounds_of(config: SoccerConfig) -> PymunkRounds:
    """The :class:`PymunkRounds` of a world config (one per config object in a process)."""
    hit = _PYMUNK_ROUNDS.get(id(config))
    if hit is None or hit.config is not config:
        if len(_PYMUNK_ROUNDS) > 8:
            _PYMUNK_ROUNDS.clear()
        hit = _PYMUNK_ROUNDS[id(config)] = PymunkRounds(config)
    return hit


def q_learning_pymunk(q, omega, starts, config: SoccerConfig, space, grid, schedule: QSchedule, fuzzy_q: bool,
                      fuzzy_features: bool, to_goal: bool) -> int:
    """:func:`pymunk_rounds` on ``q`` in place, one round from each of ``starts`` ((robot pose, ball) pairs) in a
    space of its own, by the kernel of the pair of flags; returns the number of steps."""
    rounds = pymunk_rounds_of(config)
    bodies, params, states = rounds.build(starts, space)
    try:
        return int(PYMUNK_KERNELS[bool(fuzzy_q), bool(fuzzy_features)](
            q, omega, states, (bodies, params, rounds.physics, bool(to_goal)), grid, schedule))
    finally:
        rounds.free()


def learn_policy_on_pymunk(agent, task: SoccerTask, omega, rounds: int, max_steps: int, iteration: int = 1,
                           fuzzy_features: bool | None = None) -> int:
    """Algorithm 1 step 2 in pymunk: ``policy.learn_policy``'s rounds on ``worlds.PymunkWorlds`` of the task's
    episode (the same training starts of IRL iteration ``iteration``, targets and schedule) run by the compiled
    :func:`q_learning_pymunk` on the agent's Q, its ε-greedy draws seeded from the agent's RNG; R = ω·φ under the
    feature map ``fuzzy_features`` (None: the agent's own cells, the paper's pairing). Returns the number of steps
    taken."""
    seed_kernels(int(agent.rng.integers(2**31 - 1)))
    schedule = QSchedule.of(agent.config, task.settings.absorbing, rounds, max_steps)
    starts = task.training_starts(rounds, iteration)
    # one start per round, round r from start r mod N, as train_rounds takes them (no exploring starts: N < rounds)
    per_round = [starts[r % len(starts)] for r in range(rounds)]
    return q_learning_pymunk(agent.q, np.ascontiguousarray(omega, dtype=np.float64),
                             per_round, task.config, task.space, task.kernel_grid,
                             schedule, agent.fuzzy, agent.fuzzy if fuzzy_features is None else bool(fuzzy_features),
                             task.settings.episode == "goal")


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
        self.worlds = PymunkWorlds(task.config, space=task.space, episode=task.settings.episode)
        # the play-outs from held-out starts absorb at the touch whatever the episode (policy.play_out)
        self.play_worlds = (self.worlds if task.settings.episode == "touch"
                            else PymunkWorlds(task.config, space=task.space))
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
            self.total_steps += learn_policy_on_pymunk(self.agent, self.task, omega, c.rounds, c.max_steps,
                                                       self.iteration, fuzzy_features=self.fuzzy)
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

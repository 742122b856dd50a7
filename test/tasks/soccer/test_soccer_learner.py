"""tasks.soccer.learner: the compiled model and pymunk learners are the engine's loop; the Q-learner and the feature
map apart."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from fuzzy_irl_ros.engine.fuzzy_q import GridQAgent
from fuzzy_irl_ros.engine.kernels import QSchedule
from fuzzy_irl_ros.engine.qlearning import QLearningConfig, epsilon_greedy, seed_kernels
from fuzzy_irl_ros.envs.soccer.config import SoccerConfig
from fuzzy_irl_ros.envs.soccer.geometry import relative_ball_from
from fuzzy_irl_ros.envs.soccer.model import REST, load_or_build_model
from fuzzy_irl_ros.experiments.soccer import cached_task
from fuzzy_irl_ros.tasks.soccer.learner import (
    MODEL_KERNELS,
    PYMUNK_KERNELS,
    SoccerLearner,
    learn_policy_on_pymunk,
    q_learning_model,
)
from fuzzy_irl_ros.tasks.soccer.policy import learn_policy, soccer_agent
from fuzzy_irl_ros.tasks.soccer.settings import SoccerSettings
from fuzzy_irl_ros.tasks.soccer.worlds import ModelWorlds, PymunkWorlds

CONFIG = SoccerConfig()


@pytest.fixture(scope="module")
def model():
    return load_or_build_model(CONFIG, 2, 2, None)


@pytest.fixture(scope="module")
def task():
    return cached_task(CONFIG, SoccerSettings())


class NumbaRandomAgent(GridQAgent):
    """GridQAgent whose ε-greedy draws come from numba's RNG, as the compiled kernel's do."""

    def act(self, x):
        return int(epsilon_greedy(np.ascontiguousarray(self.values(x)), self.config.epsilon))


@pytest.mark.parametrize("state", ["paper", "goal"])
@pytest.mark.parametrize("fuzzy,fuzzy_features", [(False, False), (True, True), (False, True), (True, False)])
def test_compiled_model_learner_is_the_engine_loop(model, state, fuzzy, fuzzy_features):
    """q_learning_model (compiled) and engine.episodes.train_rounds on ModelWorlds give the same Q for a seed, in
    the paper's state and in the goal-aware one (whose bearing the model turns), for every pairing of Q-learner
    (``fuzzy``) and feature map in the reward (``fuzzy_features``)."""
    task = cached_task(CONFIG, SoccerSettings(state=state))
    grid = task.grid
    n = grid.n_features
    cfg = QLearningConfig(alpha=0.7, gamma=0.9, epsilon=0.2, rounds=40, max_steps=60)
    omega = np.random.default_rng(5).normal(size=n)
    starts_rel = [task.space.state(p, b) for p, b in task.starts]
    if state == "paper":
        assert np.array_equal(starts_rel, [relative_ball_from(p, b) for p, b in task.starts])
        assert n == 180
    else:
        assert n == 180 * task.settings.bearing_bins
    q_kernel = np.zeros((n, 4))
    seed_kernels(11)
    steps = q_learning_model(q_kernel, omega, task.space.padded(starts_rel), model.tables(), task.kernel_grid,
                             QSchedule.of(cfg, True), fuzzy, fuzzy_features)
    agent = NumbaRandomAgent(grid, 4, cfg, fuzzy, 0, cell_of=task.space.cell)
    seed_kernels(11)
    stats = learn_policy(agent, ModelWorlds(model, space=task.space), task, omega, cfg.rounds, cfg.max_steps,
                         fuzzy_features=fuzzy_features)
    assert stats.steps == steps
    assert np.count_nonzero(q_kernel) > 20
    assert np.allclose(agent.q, q_kernel, rtol=1e-12, atol=1e-12)


def test_one_kernel_per_pair_of_flags():
    for kernels, name in ((MODEL_KERNELS, "model_rounds"), (PYMUNK_KERNELS, "pymunk_rounds")):
        assert sorted(kernels) == [(False, False), (False, True), (True, False), (True, True)]
        assert kernels[False, True].__name__ == f"{name}_crisp_q_fuzzy"
        assert len({id(k) for k in kernels.values()}) == 4


def test_soccer_model_kernel_crisp_q_with_fuzzy_features(model, task):
    """One model step from a demonstration start with α = 1: crisp Q updates the one crisp cell of x, by the
    membership-weighted reward of x'; fuzzy Q with one-hot Φ spreads ω at x''s cell over x's memberships."""
    grid = task.grid
    x = task.space.state(*task.starts[0])
    omega = np.arange(grid.n_features, dtype=np.float64)
    one_step = QSchedule(rounds=1, max_steps=1, alpha=1.0, gamma=0.9, epsilon=0.0, absorbing=True)
    for fuzzy_q, fuzzy_features in ((False, True), (True, False)):
        q = np.zeros((grid.n_features, 4))
        seed_kernels(5)
        q_learning_model(q, omega, task.space.padded([x]), model.tables(), task.kernel_grid, one_step, fuzzy_q,
                         fuzzy_features)
        (a,) = np.flatnonzero(np.any(q != 0.0, axis=0))
        a2, d2, touched = model.step(x[0], x[1], REST, int(a))
        assert not touched
        x_next = (a2, d2)
        if not fuzzy_q:
            (row,) = np.flatnonzero(q[:, a])
            assert row == task.space.cell(x)
            assert q[row, a] == pytest.approx(float(omega @ grid.phi(x_next)), rel=1e-12)
        else:
            np.testing.assert_allclose(q[:, a], grid.phi(x) * omega[task.space.cell(x_next)], rtol=1e-12)


def test_soccer_learner_keeps_the_two_choices_apart(model, task):
    cfg = QLearningConfig(alpha=0.7, gamma=0.9, epsilon=0.05, rounds=20, max_steps=60)
    crisp_q = SoccerLearner(task, "projection", cfg, 0, model, features="fuzzy", q_learner="crisp")
    assert crisp_q.fuzzy and not crisp_q.fuzzy_q and not crisp_q.agent.fuzzy
    ev = crisp_q.learn(np.random.default_rng(0).normal(size=task.grid.n_features))
    # μ_i under the fuzzy feature map (memberships: more cells than states), Q only on crisp cells of visited states
    assert np.array_equal(ev.mu, crisp_q.mu([r.states for r in ev.rollouts], [r.absorbed for r in ev.rollouts]))
    onehot_mu = task.evaluation(ev.rollouts, cfg.gamma, False).mu
    assert np.count_nonzero(ev.mu) > np.count_nonzero(onehot_mu)
    auto = SoccerLearner(task, "fuzzy", cfg, 0, model)
    assert auto.fuzzy and auto.fuzzy_q
    assert not SoccerLearner(task, "fuzzy", cfg, 0, model, q_learner="crisp").fuzzy_q


def _pymunk_settings(state: str, **extra) -> SoccerSettings:
    kick = {"match": "score"} if state == "kick" else {}
    return SoccerSettings(state=state, learner="pymunk", **kick, **extra)


@pytest.mark.parametrize("state,exploring", [("paper", 20), ("goal", 20), ("kick", 20), ("paper", 0), ("kick", 0)])
@pytest.mark.parametrize("fuzzy,fuzzy_features", [(False, False), (True, True), (False, True), (True, False)])
def test_compiled_pymunk_learner_is_the_engine_loop(state, exploring, fuzzy, fuzzy_features):
    """q_learning_pymunk (compiled, chipmunk stepped through its C API) and engine.episodes.train_rounds on
    PymunkWorlds give the same Q and steps for a seed: the touch episode of the paper's and the goal-aware state, the
    whole kick to the goal of the kick state (its exploring starts too), every pairing of Q-learner and feature
    map. Without exploring starts there are fewer starts than rounds: round r from start r mod N in both. Q starts
    out preferring forward and two starts have the robot lined up behind the ball, so that rounds touch the ball,
    push it and some reach the goal."""
    task = cached_task(CONFIG, _pymunk_settings(state, exploring_starts=exploring))
    lined_up = [((0.6, 0.0, 0.0), (0.85, 0.0)), ((0.5, 0.1, -0.1), (0.8, 0.07))]
    task = dataclasses.replace(task, starts=[*task.starts, *lined_up])
    cfg = QLearningConfig(alpha=0.7, gamma=0.95, epsilon=0.2, rounds=30, max_steps=120)
    omega = task.expert_mu(cfg.gamma, True) * 10 + np.random.default_rng(5).normal(scale=0.01,
                                                                                     size=task.grid.n_features)
    compiled = soccer_agent(task, cfg, fuzzy, seed=3)
    compiled.q[:, 0] = 0.5
    steps = learn_policy_on_pymunk(compiled, task, omega, cfg.rounds, cfg.max_steps, iteration=2,
                                   fuzzy_features=fuzzy_features)
    generic = NumbaRandomAgent(task.grid, 4, cfg, fuzzy, 3, cell_of=task.space.cell)
    generic.q[:, 0] = 0.5
    seed_kernels(int(generic.rng.integers(2**31 - 1)))  # as learn_policy_on_pymunk seeds numba's RNG
    worlds = PymunkWorlds(CONFIG, space=task.space, episode=task.settings.episode)
    stats = learn_policy(generic, worlds, task, omega, cfg.rounds, cfg.max_steps, iteration=2,
                         fuzzy_features=fuzzy_features)
    assert stats.steps == steps and 0 < stats.absorbed < cfg.rounds
    assert np.count_nonzero(compiled.q) > 20
    assert np.allclose(compiled.q, generic.q, rtol=1e-12, atol=1e-12)


def test_the_pymunk_learner_trains_in_compiled_pymunk():
    """--learner pymunk trains with learn_policy_on_pymunk from the task's training starts of each iteration."""
    one = cached_task(CONFIG, SoccerSettings(n_demos=1, learner="pymunk"))
    cfg = QLearningConfig(alpha=0.7, gamma=0.9, epsilon=0.05, rounds=3, max_steps=40)
    omega = np.random.default_rng(2).normal(size=180)
    learner = SoccerLearner(one, "fuzzy", cfg, seed=4)
    learner._learn_q(omega)
    agent = soccer_agent(one, cfg, True, seed=4)
    steps = learn_policy_on_pymunk(agent, one, omega, cfg.rounds, cfg.max_steps, iteration=1)
    assert np.array_equal(learner.q, agent.q) and learner.total_steps == steps > 0


def test_a_start_that_has_ended_takes_no_step():
    """A round whose start is already over (the ball in the goal) takes no step, as train_rounds skips it."""
    task = cached_task(CONFIG, _pymunk_settings("kick"))
    cfg = QLearningConfig(rounds=2, max_steps=10)
    in_goal = ((0.9, 0.0, 0.0), (CONFIG.field_length / 2 + 0.05, 0.0))
    kicked = dataclasses.replace(task, starts=[in_goal, task.starts[0]])
    agent = soccer_agent(kicked, cfg, True, seed=0)
    assert learn_policy_on_pymunk(agent, kicked, np.zeros(task.grid.n_features), 2, 10) == 10

"""tasks.soccer_learner: the compiled model learner is the engine's loop; the touch target in every learner path."""

from __future__ import annotations

import numpy as np
import pytest

from fuzzy_irl_ros.engine.fuzzy_q import GridQAgent
from fuzzy_irl_ros.engine.qlearning import QLearningConfig, epsilon_greedy, seed_kernels
from fuzzy_irl_ros.envs.soccer import SoccerConfig, relative_ball_from, state_cell
from fuzzy_irl_ros.envs.soccer_model import load_or_build_model
from fuzzy_irl_ros.experiments.soccer import cached_task
from fuzzy_irl_ros.tasks.soccer import ModelWorlds, PymunkWorlds, SoccerSettings, learn_policy, soccer_grid
from fuzzy_irl_ros.tasks.soccer_learner import SoccerLearner, q_learning_model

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
    starts_rel = np.array([task.space.state(p, b) for p, b in task.starts])
    if state == "paper":
        assert np.array_equal(starts_rel, [relative_ball_from(p, b) for p, b in task.starts])
        assert n == 180
    else:
        assert n == 180 * task.settings.bearing_bins
    q_kernel = np.zeros((n, 4))
    seed_kernels(11)
    steps = q_learning_model(q_kernel, omega, starts_rel, model.delta, model.touch, model.bearing, model.n_angle,
                             model.n_distance, *grid.kernel_args(), fuzzy, fuzzy_features, cfg.rounds, cfg.max_steps,
                             cfg.alpha, cfg.gamma, cfg.epsilon, True)
    agent = NumbaRandomAgent(grid, 4, cfg, fuzzy, 0, cell_of=task.space.cell)
    seed_kernels(11)
    stats = learn_policy(agent, ModelWorlds(model, space=task.space), task, omega, cfg.rounds, cfg.max_steps,
                         fuzzy_features=fuzzy_features)
    assert stats.steps == steps
    assert np.count_nonzero(q_kernel) > 20
    assert np.allclose(agent.q, q_kernel, rtol=1e-12, atol=1e-12)


def test_pymunk_worlds_report_the_demonstrations_touch(task):
    """Replaying the expert's actions from its start, the world reports absorbed (the touch) first at step T_E."""
    worlds = PymunkWorlds(CONFIG)
    for demo, start, t_e in zip(task.demos, task.starts, task.expert_touch_steps):
        worlds.reset({0: start})
        flags = [worlds.step({0: int(a)})[0].absorbed for a in demo.actions[:t_e]]
        assert flags.index(True) == t_e - 1 and not any(flags[: t_e - 1])  # step t_e enters x_{T_E}


def test_pymunk_learner_is_the_engine_loop_on_pymunk_worlds():
    """--learner pymunk trains with tasks.soccer.learn_policy (engine.episodes.train_rounds) on PymunkWorlds."""
    from fuzzy_irl_ros.tasks.soccer import soccer_agent

    one = cached_task(CONFIG, SoccerSettings(n_demos=1, learner="pymunk"))
    cfg = QLearningConfig(alpha=0.7, gamma=0.9, epsilon=0.05, rounds=3, max_steps=40)
    omega = np.random.default_rng(2).normal(size=180)
    learner = SoccerLearner(one, "fuzzy", cfg, seed=4)
    learner._learn_q(omega)
    agent = soccer_agent(one, cfg, True, seed=4)
    stats = learn_policy(agent, PymunkWorlds(CONFIG), one, omega, cfg.rounds, cfg.max_steps)
    assert np.array_equal(learner.q, agent.q) and learner.total_steps == stats.steps > 0


def test_batched_worlds_are_deterministic_and_one_world_is_sequential(task):
    """The same seed and world count give the same Q; with one world the loop is the sequential one (round r from
    start r mod k, in order), whatever transport implements the worlds (see test_nodes_irl for the ROS one)."""
    cfg = QLearningConfig(alpha=0.7, gamma=0.9, epsilon=0.05)
    omega = np.random.default_rng(1).normal(size=180)

    def q_after(n_worlds):
        from fuzzy_irl_ros.tasks.soccer import soccer_agent

        agent = soccer_agent(task, cfg, True, seed=3)
        learn_policy(agent, PymunkWorlds(CONFIG, n_worlds), task, omega, rounds=6, max_steps=30)
        return agent.q.copy()

    one, again, four = q_after(1), q_after(1), q_after(4)
    assert np.array_equal(one, again) and np.count_nonzero(one) > 0
    assert np.array_equal(q_after(4), four)
    assert not np.array_equal(one, four)  # N rounds at once is another schedule (documented), not the same Q

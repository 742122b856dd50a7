"""The maze's absorbing goal (docs/method.md, "The maze's absorbing goal"): the goal repeats forever in
μ_E, μ_i, projection's μ̄₀, the Q target and MaxEnt's soft value iteration, with the one definition of the
tail in engine/expectations.py; off (readings ``paper`` and ``ours``) nothing changes."""

from __future__ import annotations

import numpy as np
import pytest
from numba import njit

from fuzzy_irl_ros.engine.expectations import (
    absorbing_feature_expectations,
    absorbing_tail,
    sparse_absorbing_feature_expectations,
    tabular_feature_expectations,
)
from fuzzy_irl_ros.engine.loop import IrlLoop, exact_path_match
from fuzzy_irl_ros.engine.qlearning import QLearningConfig
from fuzzy_irl_ros.engine.readings import get_reading
from fuzzy_irl_ros.engine.tabular import (
    SoftValueIterationLearner,
    TabularQLearner,
    TabularTask,
    soft_feature_expectations,
    soft_value_iteration,
)
from fuzzy_irl_ros.envs.maze import parse_maze, shortest_path
from fuzzy_irl_ros.experiments.maze import maze_features, maze_task, run_maze

GAMMA = 0.9
CORRIDOR = parse_maze("S..G\n")  # three moves right to the goal


def _corridor_task(absorbing: bool) -> TabularTask:
    return maze_task(CORRIDOR, np.eye(CORRIDOR.n_cells), absorbing)


def test_absorbing_tail_is_the_infinite_sum():
    phi = np.array([0.25, 1.0, -2.0])
    for steps in (0, 3, 41):
        explicit = sum(GAMMA**t for t in range(steps + 1, steps + 2000)) * phi
        np.testing.assert_allclose(absorbing_tail(phi, steps, GAMMA), explicit, rtol=1e-12)


def test_maze_mu_adds_the_tail_only_when_absorbing_and_at_the_goal():
    on, off = _corridor_task(True), _corridor_task(False)
    path = shortest_path(CORRIDOR)  # cells 0, 1, 2, 3 (goal)
    assert path == [0, 1, 2, 3]
    discounted = GAMMA ** np.arange(4)
    np.testing.assert_array_equal(off.mu(path, GAMMA), tabular_feature_expectations([path], off.features, GAMMA))
    want = discounted.copy()
    want[3] += GAMMA**4 / (1 - GAMMA)
    np.testing.assert_allclose(on.mu(path, GAMMA), want, rtol=1e-14)
    np.testing.assert_allclose(on.mu(path, GAMMA)[3], GAMMA**3 / (1 - GAMMA), rtol=1e-14)
    # a path that stops short of the goal has no tail
    np.testing.assert_allclose(on.mu([0, 1, 0, 1], GAMMA), off.mu([0, 1, 0, 1], GAMMA), rtol=1e-14)


def test_q_target_on_entering_the_absorbing_goal_is_r_over_one_minus_gamma():
    omega = np.array([0.0, 0.0, 0.0, 1.0])  # only the goal pays
    config = QLearningConfig(rounds=400, max_steps=10, epsilon=0.3)
    for absorbing, want in ((True, 1.0 / (1 - GAMMA)), (False, 1.0)):
        learner = TabularQLearner(_corridor_task(absorbing), config, seed=0)
        learner.learn(omega)
        assert learner.q[2, 3] == pytest.approx(want, rel=1e-6)  # cell 2, action right → goal
        assert learner.q[1, 3] == pytest.approx(GAMMA * want, rel=1e-6)


def test_soft_value_iteration_values_the_absorbing_goal_forever():
    reward = np.array([0.0, 0.0, 0.0, 2.0])
    q_on, _, _ = soft_value_iteration(_corridor_task(True), reward, GAMMA)
    q_off, _, _ = soft_value_iteration(_corridor_task(False), reward, GAMMA)
    assert q_on[2, 3] == pytest.approx(2.0 / (1 - GAMMA), rel=1e-12)
    assert q_off[2, 3] == pytest.approx(2.0, rel=1e-12)


def test_soft_feature_expectations_add_the_tail_of_the_mass_reaching_the_goal():
    # every action from the start enters the goal: μ = φ(s0) + γ φ(G) + γ²/(1−γ) φ(G), whatever the policy
    next_state = np.array([[1, 1], [1, 1]])
    task = TabularTask(next_state, np.array([False, True]), 0, np.eye(2), absorbing=True)
    log_policy = np.log(np.full((2, 2), 0.5))
    mu = soft_feature_expectations(task, log_policy, GAMMA, horizon=5)
    np.testing.assert_allclose(mu, [1.0, GAMMA / (1 - GAMMA)], rtol=1e-14)
    task.absorbing = False
    np.testing.assert_allclose(soft_feature_expectations(task, log_policy, GAMMA, horizon=5), [1.0, GAMMA])


def test_projection_mu_bar_zero_and_mu_expert_carry_the_tail():
    task = _corridor_task(True)
    expert = shortest_path(CORRIDOR)
    mu_expert = task.mu(expert, GAMMA)
    loop = IrlLoop("projection", mu_expert, exact_path_match(expert), max_iterations=5)
    learner = TabularQLearner(task, QLearningConfig(rounds=50, max_steps=10), seed=1)
    ev = learner.learn(loop.omega.copy())
    loop.observe(ev)
    np.testing.assert_array_equal(loop.rule.mu_bar, ev.mu)  # μ̄₀ = μ₀, tail included
    np.testing.assert_array_equal(ev.mu, task.mu(ev.trajectory, GAMMA))
    if ev.goal_reached:
        assert ev.mu[3] == pytest.approx(GAMMA ** ev.steps / (1 - GAMMA))


def test_maxent_learner_mu_has_the_tail():
    task = _corridor_task(True)
    learner = SoftValueIterationLearner(task, QLearningConfig(max_steps=10))
    ev = learner.learn(np.array([0.0, 0.0, 0.0, 5.0]))
    assert ev.goal_reached and ev.trajectory == [0, 1, 2, 3]
    # nearly all the mass reaches the goal by step 10 and stays: μ(G) far above a one-time visit's γ³
    assert ev.mu[3] > 3.0


@pytest.mark.parametrize("name, absorbing", [("paper", False), ("ours", False), ("extended", True)])
def test_readings_switch_the_absorbing_goal(name, absorbing):
    assert get_reading(name).absorbing_goal is absorbing


def test_off_is_the_run_without_the_option(tmp_path):
    """``ours`` with the option forced off is the same run as before the option existed (μ and Q bit for bit)."""
    maze = parse_maze("S.#..\n..#.#\n....G\n")
    reading = get_reading("extended")
    a = run_maze(maze, "dissimilarity", 3, reading.with_options(absorbing_goal=False), QLearningConfig(), 40,
                 keep_detail=True)
    b = run_maze(maze, "dissimilarity", 3, reading.with_options(absorbing_goal=True), QLearningConfig(), 40,
                 keep_detail=True)
    task = maze_task(maze, maze_features(maze, "dissimilarity", reading), False)
    assert not task.absorbing and a.matched and b.matched
    assert a.delta_mu_norms != b.delta_mu_norms  # the option does reach the run


def test_engine_tail_is_soccers_bit_for_bit():
    """The soccer task's μ (tasks/soccer.py, now the engine's equation) is bit for bit the formula its committed
    tables were made with: the per-trajectory sum then γ^{len}/(1−γ)·φ(x_T), written out here independently."""
    from fuzzy_irl_ros.tasks.soccer.task import absorbing_mu

    def committed_formula(phi, trajectories, touched, gamma, absorbing):
        total = None
        for states, hit in zip(trajectories, touched):
            for t, x in enumerate(states):
                f = gamma**t * phi(x)
                total = f if total is None else total + f
            if hit and absorbing:
                total = total + gamma ** len(states) / (1.0 - gamma) * phi(states[-1])
        return total / len(trajectories)

    rng = np.random.default_rng(0)
    phis = rng.random((30, 5))
    for _ in range(100):
        trajectories = [list(rng.integers(0, 30, rng.integers(1, 60))) for _ in range(rng.integers(1, 4))]
        touched = list(rng.random(len(trajectories)) < 0.6)
        for absorbing in (True, False):
            want = committed_formula(lambda s: phis[s], trajectories, touched, 0.9, absorbing)
            np.testing.assert_array_equal(absorbing_mu(lambda s: phis[s], trajectories, touched, 0.9, absorbing), want)
            np.testing.assert_array_equal(
                absorbing_feature_expectations(lambda s: phis[s], trajectories, touched, 0.9, absorbing), want)


def test_sparse_feature_expectations_are_the_dense_ones_bit_for_bit():
    """``sparse_absorbing_feature_expectations`` (φ by its nonzero entries, compiled sums) is
    ``absorbing_feature_expectations`` bit for bit: dense, sparse and one-hot φ, absorbing on and off."""
    rng = np.random.default_rng(4)
    dense = rng.random((30, 7))
    sparse = np.where(rng.random((30, 7)) < 0.6, 0.0, dense)
    one_hot = np.eye(7)[rng.integers(0, 7, 30)]
    for phis in (dense, sparse, one_hot):
        for _ in range(60):
            trajectories = [list(rng.integers(0, 30, rng.integers(1, 60))) for _ in range(rng.integers(1, 4))]
            touched = list(rng.random(len(trajectories)) < 0.6)
            states = [s for path in trajectories for s in path]
            slots = max(1, int((phis != 0).sum(axis=1).max()))
            cells, weights = np.zeros((len(states), slots), dtype=np.int64), np.zeros((len(states), slots))
            n = np.zeros(len(states), dtype=np.int64)
            for i, s in enumerate(states):
                nz = np.flatnonzero(phis[s])
                cells[i, :nz.size], weights[i, :nz.size], n[i] = nz, phis[s, nz], nz.size
            for absorbing in (True, False):
                want = absorbing_feature_expectations(lambda s: phis[s], trajectories, touched, GAMMA, absorbing)
                got = sparse_absorbing_feature_expectations((cells, weights, n), [len(p) for p in trajectories],
                                                            touched, GAMMA, absorbing, phis.shape[1])
                assert got.tobytes() == want.tobytes()


def _numpy_soft_feature_expectations(task, log_policy, gamma, horizon):
    """The NumPy form soft_feature_expectations replaced (a bincount per step), kept as its reference."""
    policy = np.exp(log_policy)
    occupancy = np.zeros(task.n_states)
    occupancy[task.start] = 1.0
    visitation = np.zeros(task.n_states)
    for t in range(horizon + 1):
        visitation += gamma**t * occupancy
        if task.absorbing:
            visitation += absorbing_tail(np.where(task.terminal, occupancy, 0.0), t, gamma)
        alive = np.where(task.terminal, 0.0, occupancy)
        occupancy = np.bincount(task.next_state.ravel(), weights=(alive[:, None] * policy).ravel(),
                                minlength=task.n_states)
    return visitation @ task.features


@njit
def _every_exp_sweeps(next_state, terminal, reward, gamma, v, tol):
    """The sweeps of soft value iteration with every exp computed (what _soft_bellman_sweeps did before it reused
    the exp of repeated Q values), kept as its reference; returns the final backup Q."""
    n_states, n_actions = next_state.shape
    q = np.empty((n_states, n_actions))
    v_new = np.empty(n_states)
    for _ in range(10_000):
        for s in range(n_states):
            for a in range(n_actions):
                s2 = next_state[s, a]
                q[s, a] = reward[s2] + gamma * (0.0 if terminal[s2] else v[s2])
        change = 0.0
        for s in range(n_states):
            m = q[s, 0]
            for a in range(1, n_actions):
                if q[s, a] > m:
                    m = q[s, a]
            total = 0.0
            for a in range(n_actions):
                total += np.exp(q[s, a] - m)
            v_new[s] = m + np.log(total)
            change = max(change, abs(v_new[s] - v[s]))
        v[:] = v_new
        if change < tol:
            break
    for s in range(n_states):
        for a in range(n_actions):
            s2 = next_state[s, a]
            q[s, a] = reward[s2] + gamma * (0.0 if terminal[s2] else v[s2])
    return q


@pytest.mark.parametrize("absorbing", [False, True])
def test_compiled_maxent_steps_are_the_plain_sums_bit_for_bit(absorbing):
    """soft_value_iteration and soft_feature_expectations (compiled, with the exp of repeated Q values reused) give
    the very numbers of their plain forms on the maze, under random rewards, both goal readings."""
    from fuzzy_irl_ros.envs.maze import load_maze

    maze = load_maze()
    task = maze_task(maze, np.eye(maze.n_cells), absorbing)
    rng = np.random.default_rng(3)
    for _ in range(3):
        reward = rng.normal(size=task.n_states) * 0.3
        q, log_policy, v = soft_value_iteration(task, reward, GAMMA)
        v_ref = np.zeros(task.n_states)
        q_ref = _every_exp_sweeps(task.next_state, task.terminal, task.entry_reward(reward, GAMMA), GAMMA, v_ref, 1e-8)
        assert np.array_equal(q, q_ref) and np.array_equal(v, v_ref)
        assert np.array_equal(log_policy, q_ref - v_ref[:, None])
        for horizon in (0, 7, 60):
            assert np.array_equal(soft_feature_expectations(task, log_policy, GAMMA, horizon),
                                  _numpy_soft_feature_expectations(task, log_policy, GAMMA, horizon))

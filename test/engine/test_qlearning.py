"""Tabular and fuzzy Q-learning kernels (engine/qlearning.py) and TabularQLearner (engine/tabular.py).

``test/data/qlearning_tabular_reference.npz`` freezes ``q_learning_tabular``: the Q table and the step
count of recorded runs (several numba seeds, ε from 0 to 1, the default maze and small random tables full
of ties), so a rewrite of the kernel must make the same numba RNG draws and the same arithmetic, bit for
bit. It was recorded with the kernel as of commit 51a7577 (whose helpers drew with ``np.random.random()``
and ``np.random.randint``, before ``numba_random`` / ``numba_randint``) by running this file as a script::

    PYTHONPATH=. .venv/bin/python test/engine/test_qlearning.py --write

The inputs (transition table, terminal flags, reward, initial Q, start) are stored with the results, so
the reference depends neither on the maze file nor on NumPy's RNG streams.
"""

import os
import sys

import numpy as np
import pytest
from numba import njit

from fuzzy_irl_ros.engine.features import OneHotFeatures
from fuzzy_irl_ros.engine.qlearning import (
    QLearningConfig,
    epsilon_greedy,
    fuzzy_action_values,
    fuzzy_q_update,
    greedy_rollout_tabular,
    numba_randint,
    numba_random,
    q_learning_tabular,
    seed_kernels,
)
from fuzzy_irl_ros.engine.tabular import TabularQLearner, TabularTask

LEFT, RIGHT, STAY = 0, 1, 2

REFERENCE = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "data", "qlearning_tabular_reference.npz")


def corridor(n=8):
    """1×n corridor, start at 0, goal (terminal) at n−1; actions left, right, stay."""
    nxt = np.empty((n, 3), dtype=np.int64)
    for s in range(n):
        nxt[s] = (max(s - 1, 0), min(s + 1, n - 1), s)
    terminal = np.zeros(n, dtype=bool)
    terminal[-1] = True
    return TabularTask(nxt, terminal, 0, OneHotFeatures(n).matrix())


def goal_reward(task):
    omega = np.zeros(task.n_features)
    omega[-1] = 1.0  # +1 on entering the goal, 0 elsewhere
    return omega


def test_q_learning_finds_the_straight_path_in_a_corridor():
    task = corridor(8)
    learner = TabularQLearner(task, QLearningConfig(), seed=0)
    ev = learner.learn(goal_reward(task))
    assert ev.trajectory == list(range(8))
    assert ev.goal_reached and ev.steps == 7
    # μ of the straight path: γ^t on cell t
    np.testing.assert_allclose(ev.mu, 0.9 ** np.arange(8))
    # Q of the optimal action approaches γ^(distance − 1) (reward on entering the goal)
    q = learner.q
    assert q[6, RIGHT] == pytest.approx(1.0, abs=1e-6)
    assert q[5, RIGHT] == pytest.approx(0.9, abs=1e-3)
    assert all(q[s, RIGHT] > q[s, LEFT] and q[s, RIGHT] > q[s, STAY] for s in range(7))
    assert learner.total_steps >= 200 * 7  # every round ran at least the 7 moves to the goal
    assert learner.total_steps <= 200 * 50


@pytest.mark.parametrize("seed", range(5))
def test_corridor_solved_for_several_seeds(seed):
    task = corridor(8)
    ev = TabularQLearner(task, QLearningConfig(), seed=seed).learn(goal_reward(task))
    assert ev.trajectory == list(range(8))


def test_q_learning_tabular_hand_update():
    """One round of one step: Q[s, a] += α (R(s') + γ max Q[s'] − Q[s, a])."""
    task = corridor(4)
    q = np.zeros((4, 3))
    q[1] = (0.0, 2.0, 1.0)
    q[0, RIGHT] = 1.0  # greedy from 0 is RIGHT (ε = 0)
    reward = np.array([0.0, 0.5, 0.0, 1.0])
    seed_kernels(0)
    steps = q_learning_tabular(q, task.next_state, task.terminal, reward, 0, 1, 1, 0.5, 0.9, 0.0)
    assert steps == 1
    assert q[0, RIGHT] == pytest.approx(1.0 + 0.5 * (0.5 + 0.9 * 2.0 - 1.0))
    # a terminal successor has no successor value: from 2 RIGHT enters the goal
    q = np.zeros((4, 3))
    q[2, RIGHT] = 0.2
    q[3] = 100.0  # must be ignored
    q_learning_tabular(q, task.next_state, task.terminal, reward, 2, 1, 5, 0.5, 0.9, 0.0)
    assert q[2, RIGHT] == pytest.approx(0.2 + 0.5 * (1.0 - 0.2))


def test_warm_start_false_resets_q():
    task = corridor(6)
    zero = np.zeros(task.n_features)
    cold = TabularQLearner(task, QLearningConfig(warm_start=False), seed=1)
    cold.learn(goal_reward(task))
    assert np.any(cold.q != 0.0)
    cold.learn(zero)  # learning from Q = 0 with a zero reward leaves Q at exactly 0
    assert np.all(cold.q == 0.0)

    warm = TabularQLearner(task, QLearningConfig(warm_start=True), seed=1)
    warm.learn(goal_reward(task))
    warm.learn(zero)
    assert np.any(warm.q != 0.0)  # carried over (and only partly forgotten)


def test_warm_start_false_equals_fresh_learning_each_iteration():
    task = corridor(6)
    omegas = [goal_reward(task), np.linspace(-1, 1, task.n_features)]
    cold = TabularQLearner(task, QLearningConfig(warm_start=False), seed=7)
    for omega in omegas:
        cold.learn(omega)
    # the same second iteration done by hand: Q from 0, the learner's second kernel seed
    seeds = np.random.default_rng(7)
    seeds.integers(2**31 - 1)
    q = np.zeros((task.n_states, task.n_actions))
    seed_kernels(int(seeds.integers(2**31 - 1)))
    c = QLearningConfig()
    q_learning_tabular(q, task.next_state, task.terminal, task.features @ omegas[1], task.start,
                       c.rounds, c.max_steps, c.alpha, c.gamma, c.epsilon)
    np.testing.assert_array_equal(cold.q, q)


def test_learner_is_deterministic_for_a_seed():
    task = corridor(8)
    rng = np.random.default_rng(0)
    omegas = [rng.normal(size=task.n_features) for _ in range(4)]

    def run(seed):
        learner = TabularQLearner(task, QLearningConfig(), seed=seed)
        paths = [learner.learn(w).trajectory for w in omegas]
        return learner.q.copy(), paths, learner.total_steps

    q_a, paths_a, steps_a = run(3)
    q_b, paths_b, steps_b = run(3)
    np.testing.assert_array_equal(q_a, q_b)
    assert paths_a == paths_b and steps_a == steps_b
    q_c, _, _ = run(4)
    assert not np.array_equal(q_a, q_c)


def test_numba_rng_is_separate_from_numpy_global_rng():
    task = corridor(8)
    a = TabularQLearner(task, QLearningConfig(), seed=2)
    a.learn(goal_reward(task))
    np.random.seed(123)  # touching NumPy's global RNG must not change the learner
    b = TabularQLearner(task, QLearningConfig(), seed=2)
    np.random.random(10)
    b.learn(goal_reward(task))
    np.testing.assert_array_equal(a.q, b.q)


def test_greedy_rollout_first_maximum_and_step_cap():
    task = corridor(5)
    q = np.zeros((5, 3))
    q[:, RIGHT] = 1.0
    q[:, STAY] = 1.0  # tie: first maximum (RIGHT) wins
    path = greedy_rollout_tabular(q, task.next_state, task.terminal, 0, 50)
    assert path.tolist() == [0, 1, 2, 3, 4]
    q = np.zeros((5, 3))  # all ties → LEFT at 0 → stays at 0 until the cap
    path = greedy_rollout_tabular(q, task.next_state, task.terminal, 0, 3)
    assert path.tolist() == [0, 0, 0, 0]


def test_fuzzy_action_values_and_update_by_hand():
    q = np.array([[1.0, 2.0], [3.0, 4.0], [5.0, 6.0]])
    cells = np.array([0, 2, 0], dtype=np.int64)  # the last slot is padding (weight 0)
    weights = np.array([0.25, 0.75, 0.0])
    # Q(x, ·) = 0.25 Q[0] + 0.75 Q[2] = [0.25 + 3.75, 0.5 + 4.5]
    np.testing.assert_allclose(fuzzy_action_values(q, cells, weights), [4.0, 5.0])
    # target 7 for action 1, α 0.5: td = 7 − 5 = 2; Q[0,1] += 0.5·0.25·2, Q[2,1] += 0.5·0.75·2
    fuzzy_q_update(q, cells, weights, 1, 7.0, 0.5)
    np.testing.assert_allclose(q, [[1.0, 2.25], [3.0, 4.0], [5.0, 6.75]])
    # repeated updates drive Q(x, a) to the target
    for _ in range(60):
        fuzzy_q_update(q, cells, weights, 0, -1.0, 0.5)
    assert fuzzy_action_values(q, cells, weights)[0] == pytest.approx(-1.0, abs=1e-9)
    np.testing.assert_allclose(q[1], [3.0, 4.0])  # an inactive cell is untouched


def test_epsilon_greedy_ties_are_uniform_and_epsilon_explores():
    seed_kernels(0)
    values = np.array([1.0, 3.0, 3.0, 0.0])
    picks = np.array([epsilon_greedy(values, 0.0) for _ in range(4000)])
    assert set(picks.tolist()) == {1, 2}
    assert 0.45 < np.mean(picks == 1) < 0.55
    picks = np.array([epsilon_greedy(values, 1.0) for _ in range(4000)])
    assert set(picks.tolist()) == {0, 1, 2, 3}
    assert 0.2 < np.mean(picks == 0) < 0.3


@njit
def _np_random_draws(seed, ns):
    np.random.seed(seed)
    out = np.empty((ns.shape[0], 2))
    for i in range(ns.shape[0]):
        out[i, 0] = np.random.random()
        out[i, 1] = np.random.randint(ns[i])
    return out


@njit
def _inlined_draws(seed, ns):
    np.random.seed(seed)
    out = np.empty((ns.shape[0], 2))
    for i in range(ns.shape[0]):
        out[i, 0] = numba_random()
        out[i, 1] = numba_randint(ns[i])
    return out


@njit
def _inlined_randint(n):
    return numba_randint(n)


def test_inlined_draws_are_numbas_np_random_draws():
    """numba_random / numba_randint continue numba's np.random stream exactly as np.random.random / randint do."""
    rng = np.random.default_rng(0)
    ns = np.concatenate([[1, 2, 3, 4, 5, 7, 8, 9, 1000, 2**31 - 1, 2**31, 2**31 + 1, 2**32, 2**32 + 3, 2**62],
                         rng.integers(1, 12, size=3000), rng.integers(1, 2**40, size=500)]).astype(np.int64)
    for seed in (0, 1, 12345):
        np.testing.assert_array_equal(_inlined_draws(seed, ns), _np_random_draws(seed, ns))
    with pytest.raises(ValueError):
        _inlined_randint(0)


def test_config_validation_and_table_1_defaults():
    c = QLearningConfig()
    assert (c.alpha, c.gamma, c.epsilon, c.rounds, c.max_steps) == (0.7, 0.9, 0.05, 200, 50)
    assert c.to_dict()["warm_start"] is True
    for bad in ({"alpha": 0.0}, {"gamma": 1.0}, {"epsilon": 1.5}, {"rounds": 0}, {"max_steps": 0}):
        with pytest.raises(ValueError, match=next(iter(bad))):
            QLearningConfig(**bad)


def test_tabular_task_checks_shapes():
    with pytest.raises(ValueError):
        TabularTask(np.zeros((3, 2), dtype=np.int64), np.zeros(4, dtype=bool), 0, np.eye(3))
    with pytest.raises(ValueError):
        TabularTask(np.zeros((3, 2), dtype=np.int64), np.zeros(3, dtype=bool), 0, np.eye(4))


# --------------------------------------------------------------------------- frozen reference of q_learning_tabular
def _reference_problems() -> dict:
    """name → (next_state, terminal, reward, q0, start): the inputs of the recorded runs."""
    from fuzzy_irl_ros.envs.maze import DEFAULT_MAP, load_maze, shortest_path
    from fuzzy_irl_ros.experiments.maze import maze_task

    maze = load_maze(DEFAULT_MAP)
    task = maze_task(maze, OneHotFeatures(maze.n_cells).matrix())
    rng = np.random.default_rng(20240601)
    goal = np.zeros(task.n_states)
    goal[np.flatnonzero(task.terminal)] = 1.0
    problems = {
        # the benchmark's reward (bench/bench_maze.py): rounds seldom end at the goal
        "maze_normal": (task.next_state, task.terminal, np.random.default_rng(0).normal(0.0, 0.1, task.n_states),
                        np.zeros((task.n_states, task.n_actions)), task.start),
        # +1 on entering the goal, from 8 moves before it: all ties until the goal's value spreads; rounds end
        # at the goal
        "maze_goal": (task.next_state, task.terminal, goal, np.zeros((task.n_states, task.n_actions)),
                      int(shortest_path(maze)[-9])),
    }
    for n_states, n_actions in ((25, 5), (12, 2), (9, 7), (6, 1)):
        nxt = rng.integers(0, n_states, size=(n_states, n_actions)).astype(np.int64)
        terminal = np.zeros(n_states, dtype=bool)
        terminal[rng.choice(n_states, size=max(1, n_states // 8), replace=False)] = True
        start = int(np.flatnonzero(~terminal)[0])
        # zero reward and Q: every choice is an all-way tie, forever
        problems[f"ties_zero_{n_states}x{n_actions}"] = (nxt, terminal, np.zeros(n_states),
                                                        np.zeros((n_states, n_actions)), start)
        # dyadic rewards and Q with α = γ = 0.5 (see _reference_runs): updates stay exact, ties recur
        problems[f"ties_dyadic_{n_states}x{n_actions}"] = (
            nxt, terminal, rng.integers(-1, 2, size=n_states).astype(np.float64),
            rng.integers(0, 3, size=(n_states, n_actions)).astype(np.float64), start)
    return problems


def _reference_runs() -> list:
    """(run name, problem, seed, epsilon, rounds, max_steps, alpha, gamma) of every recorded run."""
    runs = []
    for problem in ("maze_normal", "maze_goal"):  # the Table 1 settings
        for seed in (0, 1):
            for eps in (0.0, 0.05, 1.0):
                runs.append((problem, seed, eps, 200, 50, 0.7, 0.9))
    for problem in sorted(p for p in _reference_problems() if p.startswith("ties_")):
        alpha, gamma = (0.5, 0.5) if "dyadic" in problem else (0.7, 0.9)
        for seed in (0, 3, 11):
            for eps in (0.0, 0.05, 0.5, 1.0):
                runs.append((problem, seed, eps, 40, 30, alpha, gamma))
    return [(f"{p}_seed{seed}_eps{eps}", p, seed, eps, *rest) for p, seed, eps, *rest in runs]


def _run_reference(problem, seed, eps, rounds, max_steps, alpha, gamma, problems):
    nxt, terminal, reward, q0, start = problems[problem]
    q = np.array(q0, dtype=np.float64)
    seed_kernels(seed)
    steps = q_learning_tabular(q, nxt, terminal, reward, start, rounds, max_steps, alpha, gamma, eps)
    return q, steps


def write_reference(path: str = REFERENCE) -> None:
    """Per problem: its inputs, and its runs stacked (ints: seed, rounds, max_steps, steps; floats: ε, α, γ; q)."""
    problems = _reference_problems()
    runs = _reference_runs()
    out = {"problems": np.array(sorted(problems))}
    for name, (nxt, terminal, reward, q0, start) in problems.items():
        mine = [r for r in runs if r[1] == name]
        results = [_run_reference(*r[1:], problems) for r in mine]
        out.update({
            f"{name}.next_state": nxt, f"{name}.terminal": terminal, f"{name}.reward": reward, f"{name}.q0": q0,
            f"{name}.start": np.int64(start),
            f"{name}.ints": np.array([(seed, rounds, max_steps, steps) for (_, _, seed, _, rounds, max_steps, _, _),
                                      (_, steps) in zip(mine, results)], dtype=np.int64),
            f"{name}.floats": np.array([(eps, alpha, gamma) for _, _, _, eps, _, _, alpha, gamma in mine]),
            f"{name}.q": np.array([q for q, _ in results]),
        })
    np.savez_compressed(path, **out)


def load_reference(path: str = REFERENCE):
    """(problems as in :func:`_reference_problems`, runs as (name, problem, seed, ε, rounds, max_steps, α, γ,
    q, steps))."""
    problems, runs = {}, []
    with np.load(path) as z:
        for name in (str(n) for n in z["problems"]):
            problems[name] = (z[f"{name}.next_state"], z[f"{name}.terminal"], z[f"{name}.reward"], z[f"{name}.q0"],
                              int(z[f"{name}.start"]))
            for (seed, rounds, max_steps, steps), (eps, alpha, gamma), q in zip(
                    z[f"{name}.ints"].tolist(), z[f"{name}.floats"].tolist(), z[f"{name}.q"]):
                runs.append((f"{name}_seed{seed}_eps{eps}", name, seed, eps, rounds, max_steps, alpha, gamma, q, steps))
    return problems, runs


def test_q_learning_tabular_matches_the_recorded_reference_bit_for_bit():
    problems, runs = load_reference()
    assert len(runs) == 12 + 8 * 12
    for name, problem, seed, eps, rounds, max_steps, alpha, gamma, q_ref, steps_ref in runs:
        q, steps = _run_reference(problem, seed, eps, rounds, max_steps, alpha, gamma, problems)
        assert steps == steps_ref, name
        assert np.array_equal(q, q_ref), name  # exact: no tolerance


def test_reference_runs_exercise_ties_exploration_and_terminals():
    """The recorded runs are not trivial: Q moved, rounds ended early at terminals, and ties mattered."""
    problems, runs = load_reference()
    by_name = {r[0]: r for r in runs}
    for eps in (0.0, 0.05, 1.0):
        assert by_name[f"maze_goal_seed0_eps{eps}"][-1] < 200 * 50  # rounds reached the goal
        assert np.any(by_name[f"maze_goal_seed0_eps{eps}"][-2] > 0.0)
        assert not np.array_equal(by_name[f"maze_goal_seed0_eps{eps}"][-2], by_name[f"maze_goal_seed1_eps{eps}"][-2])
    assert by_name["maze_normal_seed0_eps0.05"][-1] == 200 * 50  # the benchmark's case: rounds run to the cap
    assert not np.array_equal(by_name["maze_normal_seed0_eps0.05"][-2], by_name["maze_normal_seed1_eps0.05"][-2])
    # the tie-breaking draws matter (with zero reward and ε = 0 they alone move the agent): the seeds' runs differ
    for problem in problems:
        if problem.startswith("ties_") and not problem.endswith("x1"):
            eps = 0.0 if problem.startswith("ties_zero") else 0.05
            steps = {by_name[f"{problem}_seed{seed}_eps{eps}"][-1] for seed in (0, 3, 11)}
            assert len(steps) > 1, problem


if __name__ == "__main__":
    if sys.argv[1:] == ["--write"]:
        write_reference()
        print(f"wrote {REFERENCE}")
    else:
        print(__doc__)

"""Mountain car (§4.2): gymnasium's dynamics, features, expert, learner, IRL runs, CLI."""

from __future__ import annotations

import json

import gymnasium
import numpy as np
import pytest

from fuzzy_irl_ros.cli import main as cli_main
from fuzzy_irl_ros.engine.kernels import QSchedule
from fuzzy_irl_ros.engine.qlearning import QLearningConfig, seed_kernels
from fuzzy_irl_ros.engine.readings import get_reading
from fuzzy_irl_ros.envs.mountain_car import (
    MountainCarDynamics,
    MountainCarGrid,
    expert_rollout,
    feature_scratch,
    gym_step,
    start_states,
    state_features,
    verify_against_gymnasium,
)
from fuzzy_irl_ros.experiments.mountain_car import (
    MOUNTAIN_CAR_Q,
    MountainCarQLearner,
    MountainCarSetup,
    MountainCarTask,
    collapse_repeats,
    mc_q_learning,
    python_q_learning,
    run_mountain_car,
)

DYN = MountainCarDynamics.from_gymnasium()


def test_constants_are_gymnasiums():
    env = gymnasium.make("MountainCar-v0").unwrapped
    assert DYN.as_tuple() == (env.force, env.gravity, env.min_position, env.max_position, env.max_speed,
                              env.goal_position, env.goal_velocity)
    assert DYN.goal_position == 0.5 and DYN.max_position == 0.6


def test_step_equals_gymnasium_step():
    env = gymnasium.make("MountainCar-v0").unwrapped
    env.reset(seed=3)
    rng = np.random.default_rng(0)
    states = [(-1.2, -0.07), (-1.19, -0.06), (0.599, 0.07), (0.49, 0.02), (0.5, -0.001)]
    states += list(zip(rng.uniform(-1.2, 0.6, 200), rng.uniform(-0.07, 0.07, 200)))
    for p, v in states:
        for a in range(3):
            env.state = np.array([p, v])
            obs, _, terminated, _, _ = env.step(a)
            ours = gym_step(float(p), float(v), a, *DYN.as_tuple())
            assert ours == (float(env.state[0]), float(env.state[1]), terminated)
            assert np.array_equal(np.array(ours[:2], dtype=np.float32), obs)
    verify_against_gymnasium(DYN, n=200)


@pytest.mark.parametrize("absorbing", [False, True])
@pytest.mark.parametrize("fuzzy_q", [False, True])
@pytest.mark.parametrize("fuzzy", [False, True])
def test_compiled_learner_equals_gymnasium_step_learner(fuzzy, fuzzy_q, absorbing):
    """Same seed → the kernel path and the env.unwrapped.step path learn the identical Q, for every pairing of
    feature map (reward) and Q-learner, with the goal absorbing or not."""
    task = MountainCarTask(MountainCarSetup(n_starts=2, position_cells=6, velocity_cells=6), fuzzy, 200, 0.99)
    grid = task.grid.kernel_args(fuzzy_q)
    schedule = QSchedule(rounds=4, max_steps=200, alpha=0.1, gamma=0.99, epsilon=0.05, absorbing=absorbing)
    omega = np.random.default_rng(1).normal(size=task.n_features)
    q1, q2 = np.zeros((task.n_features, 3)), np.zeros((task.n_features, 3))
    seed_kernels(7)
    n1 = mc_q_learning(q1, omega, task.starts, DYN.as_tuple(), grid, schedule, fuzzy_q, fuzzy)
    seed_kernels(7)
    n2 = python_q_learning(q2, omega, task.starts, DYN.gymnasium_env(), grid, schedule, fuzzy_q, fuzzy)
    assert n1 == n2 and np.array_equal(q1, q2)


def test_start_states_are_gymnasium_reset_distribution():
    s = start_states(20, seed=5)
    assert np.all((s[:, 0] >= -0.6) & (s[:, 0] <= -0.4)) and np.all(s[:, 1] == 0.0)
    env = gymnasium.make("MountainCar-v0")
    obs, _ = env.reset(seed=5)
    assert np.float32(s[0, 0]) == obs[0]
    assert np.array_equal(s, start_states(20, seed=5))


def test_expert_reaches_goal_from_start_states():
    for p, v in start_states(30, seed=11):
        states, done = expert_rollout(float(p), float(v), 200, *DYN.as_tuple())
        assert done and states[-1, 0] >= 0.5 and len(states) - 1 < 130


def test_memberships_sum_to_one_and_match_fuzzy_grid():
    for width in (1.0, 2.0):
        grid = MountainCarGrid(12, 10, width=width)
        fg = grid.fuzzy_grid()
        slots = grid.slots(True)
        cells, weights, sc, sw = feature_scratch(slots)
        rng = np.random.default_rng(2)
        points = np.column_stack([rng.uniform(-1.2, 0.6, 300), rng.uniform(-0.07, 0.07, 300)])
        points = np.vstack([points, [[-1.2, -0.07], [0.6, 0.07], [-0.3, 0.0]]])
        for p, v in points:
            state_features(p, v, *grid.kernel_args(True), cells, weights, sc, sw)
            assert weights.sum() == pytest.approx(1.0)
            dense = np.zeros(grid.n_features)
            np.add.at(dense, cells, weights)
            assert np.allclose(dense, fg.phi((p, v)))
            state_features(p, v, *grid.kernel_args(False), cells[:1], weights[:1], sc, sw)
            assert cells[0] == fg.crisp_cell((p, v)) and weights[0] == 1.0


def test_learner_reaches_goal_with_a_known_good_reward():
    """Reward −1 off the expert's cells, 0 on them: a few hundred rounds find a goal-reaching greedy policy."""
    for fuzzy, seed in ((True, 0), (False, 2)):
        task = MountainCarTask(MountainCarSetup(n_starts=1), fuzzy, 200, 0.99)
        omega = -np.ones(task.n_features)
        omega[np.unique(np.concatenate(task.expert_cells))] = 0.0
        learner = MountainCarQLearner(task, MOUNTAIN_CAR_Q, seed=seed)
        evaluations = [learner.learn(omega) for _ in range(6)]
        assert any(ev.goal_reached for ev in evaluations)
        assert learner.total_steps > 0


@pytest.mark.parametrize("method", ["projection", "fuzzy"])
def test_irl_matches_the_expert(method):
    setup = MountainCarSetup(n_starts=1)
    for seed in (0, 2):
        r = run_mountain_car(method, seed, get_reading("ours"), MOUNTAIN_CAR_Q, setup, max_iterations=60,
                             keep_detail=True)
        assert r.matched and r.goal_reached, (method, seed)
        task = MountainCarTask(setup, method == "fuzzy", 200, 0.99)
        assert abs(r.steps - task.expert_steps[0]) <= setup.step_tolerance
        assert len(r.delta_mu_norms) == r.iterations and len(r.agent_states) == 1


def test_cells_matcher_and_collapse():
    assert collapse_repeats([3, 3, 4, 4, 4, 3]) == (3, 4, 3)
    task = MountainCarTask(MountainCarSetup(n_starts=1, match="cells"), False, 200, 0.99)
    matched = task.matcher()
    from fuzzy_irl_ros.engine.loop import PolicyEvaluation
    ev = PolicyEvaluation(task.mu_expert, [], True, 0, {"cells": [task.expert_cells[0]], "steps": [0]})
    assert matched(ev)
    with pytest.raises(ValueError):
        MountainCarSetup(match="nope")


def test_cli_smoke(tmp_path):
    out = tmp_path / "tmp"
    rc = cli_main(["experiment", "mountain-car", "--seeds", "2", "--jobs", "1", "--out", str(out),
                   "--json", str(out / "r.json"), "--no-progress", "--readings", "ours", "--starts", "1",
                   "--max-iterations", "25"])
    assert rc == 0
    doc = json.loads((out / "r.json").read_text())
    assert doc["env"] == "mountain-car" and len(doc["runs"]) == 4
    assert {r["method"] for r in doc["runs"]} == {"projection", "fuzzy"}
    for name in ("runs.csv", "ours/iterations.png", "ours/delta_mu.png", "ours/reward_map.png"):
        assert (out / name).stat().st_size > 0


def test_cli_rounds_list_prints_table5(tmp_path, capsys):
    rc = cli_main(["experiment", "mountain-car", "--seeds", "1", "--jobs", "1", "--no-progress", "--readings", "ours",
                   "--starts", "1", "--rounds", "20,40", "--max-iterations", "3"])
    assert rc == 0
    text = capsys.readouterr().out
    assert "Table-5-style" in text and "20 rounds" in text and "40 rounds" in text


def test_bad_options_exit_2():
    assert cli_main(["experiment", "mountain-car", "--seeds", "1", "--jobs", "1", "--no-progress",
                     "--max-steps", "50"]) == 2  # the expert needs ~120 steps
    with pytest.raises(SystemExit):
        cli_main(["experiment", "mountain-car", "--rounds", "0"])


# ------------------------------------------------------------------ the absorbing goal (reading extended)
@pytest.mark.parametrize("fuzzy", [False, True])
def test_absorbing_mu_adds_exactly_the_tail(fuzzy):
    """With the absorbing goal, μ of a trajectory that reaches the goal at step T is the plain μ plus
    γ^{T+1}/(1−γ)·φ(s_T); a trajectory that did not reach it gets no tail; μ_E is the mean of both terms."""
    setup = MountainCarSetup(n_starts=2)
    plain = MountainCarTask(setup, fuzzy, 200, 0.99)
    absorbing = MountainCarTask(setup, fuzzy, 200, 0.99, absorbing=True)
    fg = plain.grid.fuzzy_grid()

    def phi(x):
        if fuzzy:
            return fg.phi(tuple(x))
        out = np.zeros(plain.n_features)
        out[fg.crisp_cell(tuple(x))] = 1.0
        return out

    tails = []
    for states in plain.expert_states:
        t = len(states) - 1
        tail = 0.99 ** (t + 1) / (1 - 0.99) * phi(states[-1])
        tails.append(tail)
        np.testing.assert_allclose(absorbing.mu_of(states) - plain.mu_of(states), tail, rtol=1e-12, atol=1e-12)
        assert np.array_equal(absorbing.mu_of(states, reached_goal=False), plain.mu_of(states))
        assert tail.sum() == pytest.approx(0.99 ** (t + 1) * 100)  # φ(s_T) weighed by up to 100
    np.testing.assert_allclose(absorbing.mu_expert - plain.mu_expert, np.mean(tails, axis=0), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("dynamics", ["compiled", "gymnasium"])
def test_absorbing_goal_q_target(dynamics):
    """Entering the goal: the Q target is R(x')/(1−γ) with the absorbing goal, R(x') without (α = 1, one step)."""
    task = MountainCarTask(MountainCarSetup(n_starts=1), False, 200, 0.99)
    start = np.array([[0.49, 0.02]])  # every action reaches the goal in one step
    omega = np.arange(task.n_features, dtype=np.float64) + 1.0
    g = task.grid
    out = {}
    for absorbing in (False, True):
        q = np.zeros((task.n_features, 3))
        seed_kernels(0)
        schedule = QSchedule(rounds=1, max_steps=5, alpha=1.0, gamma=0.99, epsilon=0.0, absorbing=absorbing)
        if dynamics == "compiled":
            steps = mc_q_learning(q, omega, start, DYN.as_tuple(), g.kernel_args(False), schedule, False, False)
        else:
            steps = python_q_learning(q, omega, start, DYN.gymnasium_env(), g.kernel_args(False), schedule, False,
                                      False)
        assert steps == 1
        (a,) = np.flatnonzero(q.any(axis=0))
        p, v, done = gym_step(0.49, 0.02, int(a), *DYN.as_tuple())
        assert done
        out[absorbing] = q[g.fuzzy_grid().crisp_cell((0.49, 0.02)), a], omega[g.fuzzy_grid().crisp_cell((p, v))]
    assert out[False][0] == out[False][1]
    assert out[True][0] == pytest.approx(out[True][1] / (1 - 0.99), rel=1e-12)


#: ‖Δμ‖ of the first three iterations of one run per (reading, method), seed 1, one start, measured before the
#: absorbing goal and the Q-learner option existed: paper and ours must not move
PINNED = {
    ("paper", "projection"): (37.13389876938502, 6.997948994858447, 21.62836531438098),
    ("paper", "fuzzy"): (29.425866460674744, 35.999041188744464, 5.8327700343027145),
    ("ours", "projection"): (37.13389876938502, 6.997948994858447, 63.47289066300122),
    ("ours", "fuzzy"): (29.425866460674744, 35.999041188744464, 21.842043053944952),
}


def test_paper_and_ours_are_unaffected_by_the_absorbing_goal():
    setup = MountainCarSetup(n_starts=1)
    for (reading, method), pinned in PINNED.items():
        assert not get_reading(reading).absorbing_goal
        r = run_mountain_car(method, 1, get_reading(reading), MOUNTAIN_CAR_Q, setup, max_iterations=3, keep_detail=True)
        assert r.delta_mu_norms == pytest.approx(list(pinned), rel=1e-12), (reading, method)


def test_extended_makes_the_goal_absorbing():
    """Under extended the expert's μ_E carries the tail (so iteration 1's ‖Δμ‖ differs from the same reading
    without it); the run goes through."""
    setup = MountainCarSetup(n_starts=1)
    ext = get_reading("extended")
    assert ext.absorbing_goal
    a = run_mountain_car("projection", 1, ext, MOUNTAIN_CAR_Q, setup, max_iterations=3, keep_detail=True)
    b = run_mountain_car("projection", 1, ext.with_options(absorbing_goal=False), MOUNTAIN_CAR_Q, setup,
                         max_iterations=3, keep_detail=True)
    assert a.delta_mu_norms[0] != b.delta_mu_norms[0]
    plain = MountainCarTask(setup, False, 200, 0.99)
    tail = MountainCarTask(setup, False, 200, 0.99, absorbing=True).mu_expert - plain.mu_expert
    assert tail.sum() == pytest.approx(0.99 ** (plain.expert_steps[0] + 1) * 100)


def test_fresh_probe_leaves_the_run_unchanged_and_finds_the_lag():
    """Seed 0, fuzzy, `ours`: a learner from zero under the run's own ω matches long before the warm-started run
    (measured: run 36, fresh first at 13), and the probe does not change the run."""
    setup, reading = MountainCarSetup(), get_reading("ours")
    plain = run_mountain_car("fuzzy", 0, reading, MOUNTAIN_CAR_Q, setup, keep_detail=True)
    probed = run_mountain_car("fuzzy", 0, reading, MOUNTAIN_CAR_Q, setup, keep_detail=True, probe_fresh=True)
    assert probed.iterations == plain.iterations and probed.delta_mu_norms == plain.delta_mu_norms
    assert probed.omega == plain.omega
    first = probed.probe["fresh_first_match"]
    assert first is not None and first < probed.iterations
    assert 0.0 < probed.probe["fresh_match_share"] < 1.0
    assert not hasattr(plain, "probe")


def test_fresh_probe_record():
    from fuzzy_irl_ros.experiments.fresh_probe import FreshProbeRecord, fresh_seed

    rec = FreshProbeRecord([False, False, True, True], [3.0, 2.0, 1.0, 1.0], [4.0, 4.0, 2.0, 2.0])
    assert rec.first_fresh_match == 3
    assert rec.summary() == {"fresh_first_match": 3, "fresh_match_share": 0.5, "fresh_gap_mean": 1.75,
                             "own_gap_mean": 3.0}
    assert FreshProbeRecord([False]).first_fresh_match is None
    assert len({fresh_seed(s, i) for s in range(5) for i in range(1, 301)}) == 1500


def test_cli_probe_fresh_prints_the_table_and_writes_json(tmp_path, capsys):
    rc = cli_main(["experiment", "mountain-car", "--seeds", "1", "--jobs", "1", "--no-progress", "--readings", "ours",
                   "--methods", "fuzzy", "--max-iterations", "3", "--probe-fresh", "--json", str(tmp_path / "r.json")])
    assert rc == 0
    assert "Fresh-learner probe" in capsys.readouterr().out
    run = json.loads((tmp_path / "r.json").read_text())["runs"][0]
    assert set(run["probe"]) == {"fresh_first_match", "fresh_match_share", "fresh_gap_mean", "own_gap_mean"}

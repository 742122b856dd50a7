"""--features: the feature map (one-hot / fuzzy) chosen apart from the update rule (the method)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from fuzzy_irl_ros.cli import main as cli_main
from fuzzy_irl_ros.engine.methods import FEATURE_MAPS, METHODS, uses_fuzzy_features
from fuzzy_irl_ros.engine.qlearning import QLearningConfig
from fuzzy_irl_ros.engine.readings import get_reading
from fuzzy_irl_ros.envs.maze import load_maze, shortest_path
from fuzzy_irl_ros.experiments import maze as maze_mod
from fuzzy_irl_ros.experiments.maze import maze_features, maze_task, run_maze

SMALL_MAP = "S...#.\n.##.#.\n.#....\n.#.##.\n...#..\n##...G\n"  # 6×6, expert path 10 moves (as test_maze_experiment)
CAP = 60


@pytest.fixture
def small_map(tmp_path):
    path = tmp_path / "small.txt"
    path.write_text(SMALL_MAP)
    return path


def test_uses_fuzzy_features_truth_table():
    assert FEATURE_MAPS == ("auto", "onehot", "fuzzy")
    for method in METHODS:
        assert uses_fuzzy_features(method) is (method == "fuzzy")  # the paper's pairing
        assert uses_fuzzy_features(method, "auto") is (method == "fuzzy")
        assert uses_fuzzy_features(method, "onehot") is False
        assert uses_fuzzy_features(method, "fuzzy") is True


def test_uses_fuzzy_features_rejects_bad_values():
    with pytest.raises(ValueError, match="'crisp'"):
        uses_fuzzy_features("projection", "crisp")
    with pytest.raises(ValueError, match="'nope'"):
        uses_fuzzy_features("nope", "auto")


def _same(a, b):
    return (a.iterations, a.matched, a.epsilon_iteration, a.delta_mu_norms, a.omega, a.agent_path) == \
        (b.iterations, b.matched, b.epsilon_iteration, b.delta_mu_norms, b.omega, b.agent_path)


def test_maze_projection_with_fuzzy_features(small_map, monkeypatch):
    maze = load_maze(small_map)
    reading, q = get_reading("ours"), QLearningConfig()
    seen = []

    class Recording(maze_mod.IrlLoop):
        def __init__(self, method, mu_expert, *a, **k):
            seen.append((method, np.array(mu_expert)))
            super().__init__(method, mu_expert, *a, **k)

    monkeypatch.setattr(maze_mod, "IrlLoop", Recording)
    fuzzy_run = run_maze(maze, "projection", 0, reading, q, CAP, keep_detail=True, features="fuzzy")
    onehot_run = run_maze(maze, "projection", 0, reading, q, CAP, keep_detail=True, features="onehot")
    (m1, mu_fuzzy), (m2, mu_onehot) = seen
    assert m1 == m2 == "projection"  # the update rule is the method's; only Φ changed

    phi = maze_features(maze, "projection", reading, features="fuzzy")
    assert not np.array_equal(phi, np.eye(maze.n_cells))  # really the fuzzy matrix
    assert np.array_equal(phi, maze_features(maze, "fuzzy", reading))  # … the fuzzy method's own Φ
    gamma, path = q.gamma, shortest_path(maze)
    expected = sum(gamma**t * phi[s] for t, s in enumerate(path))
    np.testing.assert_allclose(mu_fuzzy, expected, rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(mu_fuzzy, maze_task(maze, phi).mu(path, gamma))
    assert not np.allclose(mu_fuzzy, mu_onehot)
    np.testing.assert_allclose(mu_onehot, sum(gamma**t * np.eye(maze.n_cells)[s] for t, s in enumerate(path)))
    assert fuzzy_run.method == "projection" and fuzzy_run.omega != onehot_run.omega


def test_maze_defaults_unchanged_and_onehot_fuzzy_is_dissimilarity(small_map):
    maze = load_maze(small_map)
    q = QLearningConfig()
    for reading in (get_reading("ours"), get_reading("paper")):
        for seed in (0, 1):
            # fuzzy features off: the fuzzy method is exactly the dissimilarity rule
            a = run_maze(maze, "fuzzy", seed, reading, q, CAP, keep_detail=True, features="onehot")
            b = run_maze(maze, "dissimilarity", seed, reading, q, CAP, keep_detail=True)
            assert a.method == "fuzzy" and _same(a, b), (reading.name, seed)
            # and fuzzy features on: dissimilarity is exactly the fuzzy method
            c = run_maze(maze, "dissimilarity", seed, reading, q, CAP, keep_detail=True, features="fuzzy")
            d = run_maze(maze, "fuzzy", seed, reading, q, CAP, keep_detail=True)
            assert c.method == "dissimilarity" and _same(c, d), (reading.name, seed)
            # forcing the map a method already has changes nothing
            for method, forced in (("projection", "onehot"), ("fuzzy", "fuzzy")):
                assert _same(run_maze(maze, method, seed, reading, q, CAP, keep_detail=True, features=forced),
                             run_maze(maze, method, seed, reading, q, CAP, keep_detail=True))


def test_maze_maxent_with_fuzzy_features(small_map):
    maze = load_maze(small_map)
    r = run_maze(maze, "maxent", 0, get_reading("ours"), QLearningConfig(), CAP, keep_detail=True, features="fuzzy")
    assert r.matched and r.agent_path == shortest_path(maze)
    assert len(r.omega) == maze.n_cells


def test_maze_cli_features_fuzzy(small_map, tmp_path, capsys):
    json_path = tmp_path / "r.json"
    rc = cli_main(["experiment", "maze", "--map", str(small_map), "--seeds", "2", "--jobs", "1",
                   "--methods", "projection", "--features", "fuzzy", "--readings", "ours", "--no-progress",
                   "--max-iterations", str(CAP), "--json", str(json_path)])
    assert rc == 0
    text = capsys.readouterr().out
    assert "fuzzy features for every method" in text and "| projection |" in text
    doc = json.loads(json_path.read_text())
    assert doc["env"] == "maze" and doc["features"] == "fuzzy"
    assert [r["method"] for r in doc["runs"]] == ["projection", "projection"]


def test_maze_cli_default_features_auto(small_map, tmp_path, capsys):
    json_path = tmp_path / "r.json"
    assert cli_main(["experiment", "maze", "--map", str(small_map), "--seeds", "1", "--jobs", "1",
                     "--methods", "projection", "--readings", "ours", "--no-progress", "--max-iterations", "5",
                     "--json", str(json_path)]) == 0
    assert "features for every method" not in capsys.readouterr().out
    assert json.loads(json_path.read_text())["features"] == "auto"
    with pytest.raises(SystemExit):
        cli_main(["experiment", "maze", "--features", "crisp"])


def test_mountain_car_onehot_fuzzy_is_dissimilarity():
    from fuzzy_irl_ros.experiments.mountain_car import MOUNTAIN_CAR_Q, MountainCarSetup, run_mountain_car

    setup, reading = MountainCarSetup(n_starts=1), get_reading("ours")
    a = run_mountain_car("fuzzy", 0, reading, MOUNTAIN_CAR_Q, setup, max_iterations=8, keep_detail=True,
                         features="onehot")
    b = run_mountain_car("dissimilarity", 0, reading, MOUNTAIN_CAR_Q, setup, max_iterations=8, keep_detail=True)
    assert a.method == "fuzzy" and _same(a, b) and a.q_steps == b.q_steps
    c = run_mountain_car("projection", 0, reading, MOUNTAIN_CAR_Q, setup, max_iterations=3, keep_detail=True,
                         features="fuzzy")
    d = run_mountain_car("projection", 0, reading, MOUNTAIN_CAR_Q, setup, max_iterations=3, keep_detail=True)
    assert c.omega != d.omega  # the membership-weighted learner and fuzzy μ really were used


def test_mountain_car_cli_features(tmp_path, capsys):
    json_path = tmp_path / "r.json"
    rc = cli_main(["experiment", "mountain-car", "--seeds", "1", "--jobs", "1", "--methods", "projection",
                   "--features", "fuzzy", "--readings", "ours", "--starts", "1", "--max-iterations", "3",
                   "--no-progress", "--json", str(json_path)])
    assert rc == 0
    assert "fuzzy features for every method" in capsys.readouterr().out
    doc = json.loads(json_path.read_text())
    assert doc["features"] == "fuzzy" and [r["method"] for r in doc["runs"]] == ["projection"]


def test_soccer_onehot_fuzzy_is_dissimilarity_and_cli(tmp_path, capsys):
    from fuzzy_irl_ros.envs.soccer import SoccerConfig
    from fuzzy_irl_ros.experiments.soccer import run_soccer
    from fuzzy_irl_ros.tasks.soccer import SoccerSettings

    config, settings = SoccerConfig(), SoccerSettings(n_demos=1, demo_seed=1)
    q, reading = QLearningConfig(rounds=100, max_steps=100), get_reading("ours")
    a = run_soccer(config, settings, "fuzzy", 0, reading, q, 6, keep_detail=True, outcome=False, features="onehot")
    b = run_soccer(config, settings, "dissimilarity", 0, reading, q, 6, keep_detail=True, outcome=False)
    assert a.method == "fuzzy" and _same(a, b) and a.q == b.q

    json_path = tmp_path / "r.json"
    rc = cli_main(["experiment", "soccer", "--seeds", "1", "--jobs", "1", "--methods", "projection",
                   "--features", "fuzzy", "--readings", "ours", "--demos", "1", "--demo-seed", "1",
                   "--max-iterations", "3", "--no-progress", "--json", str(json_path)])
    assert rc == 0
    assert "fuzzy features for every method" in capsys.readouterr().out
    doc = json.loads(json_path.read_text())
    assert doc["env"] == "soccer" and doc["features"] == "fuzzy"
    assert [r["method"] for r in doc["runs"]] == ["projection"]

"""End to end: every IRL method learns a small maze's expert path; the experiment CLI's outputs."""

import csv
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from fuzzy_irl_ros.engine.loop import METHODS
from fuzzy_irl_ros.engine.qlearning import QLearningConfig
from fuzzy_irl_ros.engine.readings import get_reading
from fuzzy_irl_ros.envs.maze import load_maze, shortest_path
from fuzzy_irl_ros.experiments.maze import run_maze

ROOT = Path(__file__).resolve().parent.parent
SMALL_MAP = "S...#.\n.##.#.\n.#....\n.#.##.\n...#..\n##...G\n"  # 6×6, expert path 10 moves
CAP = 150
PAPER_METHODS = ("projection", "ensemble", "dissimilarity", "fuzzy")  # the CLI's default --methods


@pytest.fixture
def small_map(tmp_path):
    path = tmp_path / "small.txt"
    path.write_text(SMALL_MAP)
    return path


@pytest.mark.parametrize("method", METHODS)
def test_every_method_matches_the_expert_on_a_small_maze(small_map, method):
    maze = load_maze(small_map)
    expert = shortest_path(maze)
    assert len(expert) - 1 == 10
    reading = get_reading("ours")
    for seed in range(3):
        r = run_maze(maze, method, seed, reading, QLearningConfig(), max_iterations=CAP, keep_detail=True)
        assert r.matched, f"{method} seed {seed}: no match within {CAP} iterations"
        assert 1 <= r.iterations <= CAP
        assert r.agent_path == expert  # "matched" means the greedy path is the expert's, exactly
        assert r.goal_reached and r.steps == 10
        assert len(r.delta_mu_norms) == r.iterations
        assert r.delta_mu_norms[-1] == pytest.approx(0.0, abs=1e-9) or method in ("fuzzy", "maxent")
        assert r.wall_s > 0.0


def test_run_is_deterministic_for_a_seed(small_map):
    maze = load_maze(small_map)
    reading = get_reading("ours")
    a = run_maze(maze, "ensemble", 4, reading, QLearningConfig(), CAP, keep_detail=True)
    b = run_maze(maze, "ensemble", 4, reading, QLearningConfig(), CAP, keep_detail=True)
    assert (a.iterations, a.delta_mu_norms, a.omega) == (b.iterations, b.delta_mu_norms, b.omega)


def test_cli_experiment_outputs(small_map, tmp_path):
    out = tmp_path / "out"
    json_path = tmp_path / "r.json"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.run(
        [sys.executable, "-m", "fuzzy_irl_ros.cli", "experiment", "maze", "--map", str(small_map),
         "--seeds", "3", "--jobs", "2", "--out", str(out), "--json", str(json_path), "--readings", "ours",
         "--no-progress"],
        capture_output=True, text=True, cwd=tmp_path, env=env, timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr

    # the markdown table: header, separator, one row per default method
    lines = proc.stdout.splitlines()
    header = next(i for i, line in enumerate(lines) if line.startswith("| method |"))
    assert lines[header + 1].startswith("|---|")
    rows = [line.split("|")[1:-1] for line in lines[header + 2: header + 2 + len(PAPER_METHODS)]]
    assert [r[0].strip() for r in rows] == list(PAPER_METHODS)
    for r in rows:
        assert int(r[1]) == 3 and int(r[2]) == 0  # 3 runs, no failures
        assert float(r[3]) >= 1.0

    # runs.csv: one row per (method, seed)
    with open(out / "runs.csv", newline="") as fh:
        csv_rows = list(csv.DictReader(fh))
    assert len(csv_rows) == 3 * len(PAPER_METHODS)
    assert {(r["method"], int(r["seed"])) for r in csv_rows} == {(m, s) for m in PAPER_METHODS for s in range(3)}
    assert all(r["reading"] == "ours" and r["matched"] == "True" for r in csv_rows)

    # JSON: {"env": "maze", "map": PATH, "runs": [{"method", "seed", "iterations", "matched", "wall_s", ...}]}
    doc = json.loads(json_path.read_text())
    assert doc["env"] == "maze"
    assert doc["map"] == str(small_map)
    assert len(doc["runs"]) == 3 * len(PAPER_METHODS)
    for run in doc["runs"]:
        assert {"method", "seed", "iterations", "matched", "wall_s"} <= set(run)
        assert run["method"] in PAPER_METHODS and run["seed"] in (0, 1, 2)
        assert run["matched"] is True and isinstance(run["iterations"], int) and run["iterations"] >= 1
        assert isinstance(run["wall_s"], float) and run["wall_s"] > 0
    # the JSON and the CSV tell the same story
    by_key = {(r["method"], int(r["seed"])): int(r["iterations"]) for r in csv_rows}
    assert {(r["method"], r["seed"]): r["iterations"] for r in doc["runs"]} == by_key

    # the plots
    for name in ("iterations.png", "delta_mu.png", "reward_map.png"):
        png = out / "ours" / name
        assert png.is_file(), png
        data = png.read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 1000

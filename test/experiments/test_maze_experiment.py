"""End to end: every IRL method learns a small maze's expert path; the experiment CLI's outputs."""

import csv
import dataclasses
import functools
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from fuzzy_irl_ros.engine.methods import METHODS
from fuzzy_irl_ros.engine.qlearning import QLearningConfig
from fuzzy_irl_ros.engine.readings import get_reading
from fuzzy_irl_ros.envs.maze import load_maze, random_maze, shortest_path
from fuzzy_irl_ros.experiments.maze import maze_features, run_maze, seed_free
from fuzzy_irl_ros.experiments.runner import run_many

ROOT = Path(__file__).resolve().parents[2]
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


@pytest.mark.parametrize("reading", ["paper", "extended"])
def test_seed_free_methods_give_every_seed_the_same_run(small_map, reading):
    """``seed_free``: a MaxEnt run is the same for every seed (each iteration's ‖Δμ‖ and the final ω), while a
    Q-learning method's is not; so run_many runs it once and copies it to the other seeds."""
    maze = load_maze(small_map)
    for method in METHODS:
        a, b = (run_maze(maze, method, seed, get_reading(reading), QLearningConfig(), 60, keep_detail=True)
                for seed in (0, 7))
        same = (a.iterations, a.delta_mu_norms, list(a.omega)) == (b.iterations, b.delta_mu_norms, list(b.omega))
        assert same == seed_free(method), method


def _count_calls(calls, method, seed):
    calls.append((method, seed))
    return _Run(method, seed)


@dataclasses.dataclass
class _Run:
    method: str
    seed: int


def test_run_many_runs_a_seed_free_method_once():
    calls = []
    job = functools.partial(_count_calls, calls)
    out = run_many(job, ["projection", "maxent"], [3, 4, 5], jobs=1, progress=False, seed_free=seed_free)
    assert calls == [("projection", 3), ("projection", 4), ("projection", 5), ("maxent", 3)]
    assert [(r.method, r.seed) for r in out] == [("projection", 3), ("projection", 4), ("projection", 5),
                                                 ("maxent", 3), ("maxent", 4), ("maxent", 5)]


def test_run_many_does_not_run_the_pairs_done():
    calls = []
    job = functools.partial(_count_calls, calls)
    earlier = _Run("projection", 4)
    out = run_many(job, ["projection", "fuzzy"], [3, 4], jobs=1, progress=False, done={("projection", 4): earlier})
    assert calls == [("projection", 3), ("fuzzy", 3), ("fuzzy", 4)]
    assert [(r.method, r.seed) for r in out] == [("projection", 3), ("projection", 4), ("fuzzy", 3), ("fuzzy", 4)]
    assert out[1] is earlier
    out = run_many(job, ["projection"], [4], jobs=1, progress=False, done={("projection", 4): earlier}, backend="ray")
    assert out == [earlier]  # nothing to run: no backend is started
    with pytest.raises(ValueError):
        run_many(job, ["maxent"], [1], jobs=1, progress=False, seed_free=seed_free, done={("maxent", 1): earlier})


def test_run_many_freezes_what_exists_before_the_runs():
    """The objects alive when the runs start are out of the garbage collector's reach while they go
    (runner._setup_objects_frozen), a container made just before among them, and the collector's again after."""
    import gc

    gc.unfreeze()
    made_before = [[] for _ in range(1000)]
    seen = []

    def job(method, seed):
        seen.append(gc.get_freeze_count())
        return _Run(method, seed)

    try:
        run_many(job, ["projection"], [0, 1], jobs=1, progress=False)
        assert seen[0] >= len(made_before) and seen[0] == seen[1]
        assert gc.get_freeze_count() == 0  # the collector's again after the runs
        gc.freeze()
        frozen = gc.get_freeze_count()
        run_many(job, ["projection"], [0], jobs=1, progress=False)
        assert gc.get_freeze_count() >= frozen  # a caller's own freeze stays
    finally:
        gc.unfreeze()


def test_the_plots_show_the_sweeps_own_runs(small_map, tmp_path, monkeypatch):
    """The plots draw the first seed's runs of the sweep itself (kept with their detail), so every (method, seed)
    runs once, plus the one-iteration warm-up of the kernels; the plotted ω is that run's."""
    from fuzzy_irl_ros import cli
    from fuzzy_irl_ros.experiments import maze_cli

    calls, plotted = [], {}
    real_run_maze, real_maps = maze_cli.run_maze, maze_cli.plots.maze_reward_maps

    def counting_run_maze(maze, method, seed, *args, **kwargs):
        calls.append((method, seed, kwargs.get("keep_detail", False)))
        return real_run_maze(maze, method, seed, *args, **kwargs)

    def recording_maps(free, rewards, *args, **kwargs):
        plotted.update(rewards)
        return real_maps(free, rewards, *args, **kwargs)

    monkeypatch.setattr(maze_cli, "run_maze", counting_run_maze)
    monkeypatch.setattr(maze_cli.plots, "maze_reward_maps", recording_maps)
    out = tmp_path / "out"
    assert cli.main(["experiment", "maze", "--map", str(small_map), "--seeds", "2", "--first-seed", "5", "--jobs", "1",
                     "--readings", "ours", "--methods", "projection,fuzzy", "--out", str(out), "--no-progress"]) == 0
    assert calls == [("projection", 0, False), ("projection", 5, True), ("projection", 6, False),
                     ("fuzzy", 5, True), ("fuzzy", 6, False)]
    maze = load_maze(small_map)
    reading = get_reading("ours")
    again = run_maze(maze, "fuzzy", 5, reading, QLearningConfig(), 300, keep_detail=True)
    assert np.array_equal(plotted["fuzzy"], maze_features(maze, "fuzzy", reading) @ np.asarray(again.omega))
    assert (out / "ours" / "reward_map.png").stat().st_size > 0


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


def _cli(args, cwd, timeout=300):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-m", "fuzzy_irl_ros.cli", "experiment", "maze", *args, "--no-progress"],
                          capture_output=True, text=True, cwd=cwd, env=env, timeout=timeout)


def _table_rows(stdout, title):
    lines = stdout.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith(title))
    header = next(i for i in range(start, len(lines)) if lines[i].startswith("| method |"))
    rows = []
    for line in lines[header + 2:]:
        if not line.startswith("|"):
            break
        rows.append([c.strip() for c in line.split("|")[1:-1]])
    return {r[0]: r for r in rows}


def test_cli_generated_mazes_absorbing_goal_and_comparison(tmp_path):
    json_path = tmp_path / "g.json"
    proc = _cli(["--generated", "2", "--maze-seed", "5", "--seeds", "2", "--readings", "ours,extended",
                 "--methods", "projection,fuzzy", "--max-iterations", "60", "--compare-with", "ours",
                 "--jobs", "2", "--json", str(json_path)], tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "2 generated mazes (envs.maze.random_maze seeds 5–6" in proc.stdout
    assert "### reading `extended` (Q warm-started each iteration, absorbing goal)" in proc.stdout
    assert "### reading `ours` (Q warm-started each iteration)" in proc.stdout
    doc = json.loads(json_path.read_text())
    assert doc["generated"]["count"] == 2 and doc["generated"]["first_seed"] == 5
    assert doc["generated"]["expert_moves"] == [len(shortest_path(random_maze(s))) - 1 for s in (5, 6)]
    assert (doc["absorbing_goal"], doc["stall_patience"]) == ("reading", 50)
    assert sorted({(r["reading"], r["method"], r["maze"], r["seed"]) for r in doc["runs"]}) == sorted(
        (rd, m, f"generated:{g}", s) for rd in ("ours", "extended") for m in ("projection", "fuzzy")
        for g in (5, 6) for s in (0, 1))
    # each run is run_maze on its generated maze with the reading's absorbing goal
    r = next(x for x in doc["runs"] if (x["reading"], x["method"], x["maze"], x["seed"]) == ("extended", "fuzzy", "generated:6", 1))
    again = run_maze(random_maze(6), "fuzzy", 1, get_reading("extended"), QLearningConfig(), 60)
    assert (again.iterations, again.matched) == (r["iterations"], r["matched"])
    # the comparison table: the baseline row is `ours` projection, every `extended` method is against it
    rows = _table_rows(proc.stdout, "### reading `extended` against projection of `ours` of this run")
    assert list(rows) == ["projection (baseline)", "projection", "fuzzy"]
    ours = _table_rows(proc.stdout, "### reading `ours` (")
    assert rows["projection (baseline)"][3] == ours["projection"][3]
    if rows["fuzzy"][3] != "—" and ours["projection"][3] != "—":
        assert float(rows["fuzzy"][5]) == pytest.approx(float(rows["fuzzy"][3]) / float(ours["projection"][3]), abs=2e-3)


def test_cli_absorbing_goal_flag_overrides_the_reading_and_compare_with_a_file(small_map, tmp_path):
    base = tmp_path / "base.json"
    assert _cli(["--map", str(small_map), "--seeds", "2", "--readings", "ours", "--methods", "projection",
                 "--jobs", "1", "--json", str(base)], tmp_path).returncode == 0
    out = tmp_path / "on.json"
    proc = _cli(["--map", str(small_map), "--seeds", "2", "--readings", "ours", "--methods", "projection,fuzzy",
                 "--absorbing-goal", "on", "--compare-with", f"{base}:ours", "--jobs", "1", "--json", str(out)],
                tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "### reading `ours` (Q warm-started each iteration, absorbing goal)" in proc.stdout
    assert f"against projection of `ours` of {base}" in proc.stdout
    doc = json.loads(out.read_text())
    assert doc["absorbing_goal"] == "on"
    maze = load_maze(small_map)
    on = get_reading("ours").with_options(absorbing_goal=True)
    for r in doc["runs"]:
        again = run_maze(maze, r["method"], r["seed"], on, QLearningConfig())
        assert (again.iterations, again.matched) == (r["iterations"], r["matched"])
    bad = _cli(["--map", str(small_map), "--seeds", "1", "--methods", "projection", "--readings", "ours",
                "--compare-with", f"{base}:paper", "--jobs", "1"], tmp_path)
    assert bad.returncode == 2 and "no projection runs of reading 'paper'" in bad.stderr


def test_stalled_runs_are_reported_in_the_result_json_and_table(tmp_path):
    from fuzzy_irl_ros.experiments.report import markdown_table, summarize, write_json

    maze = load_maze(ROOT / "config" / "mazes" / "default_20x20.txt")
    # `ours` projection seed 86 on the default map: ω still at iterations 92–100, then from 106 on
    # (docs/method.md); a patience of 5 stops it at the first still stretch, the default at the second
    r = run_maze(maze, "projection", 86, get_reading("ours"), QLearningConfig())
    assert not r.matched and r.iterations is None and r.stalled_at == 106
    assert run_maze(maze, "projection", 86, get_reading("ours"), QLearningConfig(), stall_patience=5).stalled_at == 92
    ok = run_maze(maze, "projection", 0, get_reading("ours"), QLearningConfig(), 150, stall_patience=5)
    assert ok.matched and ok.stalled_at is None
    r.reading = ok.reading = "ours"
    write_json([r, ok], tmp_path / "s.json", "maze", {})
    runs = json.loads((tmp_path / "s.json").read_text())["runs"]
    assert runs[0]["stalled_at"] == 106 and "stalled_at" not in runs[1]
    row = markdown_table(summarize([r, ok], ["projection"]), 300).splitlines()[2]
    assert row.startswith("| projection | 2 | 1 (1 stalled) |")


def test_cli_maxent_learning_rate_list_runs_each_step(small_map, tmp_path, capsys):
    """``--maxent-learning-rate A,B``: every reading with each step, each run marked with its step in the JSON
    and the same as the run of that step alone; plots per step. With --compare-with: exit 2, one line."""
    from fuzzy_irl_ros import cli

    common = ["experiment", "maze", "--map", str(small_map), "--seeds", "1", "--jobs", "1", "--methods", "maxent",
              "--readings", "ours,extended", "--no-progress"]
    both = tmp_path / "both.json"
    assert cli.main([*common, "--maxent-learning-rate", "1,3,1", "--json", str(both), "--out", str(tmp_path / "o")]) == 0
    assert "MaxEnt's Adam step 3" in capsys.readouterr().out
    runs = json.loads(both.read_text())["runs"]
    assert [(r["reading"], r["maxent_learning_rate"]) for r in runs] == [
        ("ours", 1.0), ("ours", 3.0), ("extended", 1.0), ("extended", 3.0)]
    for rate in ("1", "3"):
        alone = tmp_path / f"alone{rate}.json"
        assert cli.main([*common, "--maxent-learning-rate", rate, "--json", str(alone)]) == 0
        for r in json.loads(alone.read_text())["runs"]:
            [same] = [x for x in runs if x["reading"] == r["reading"] and x["maxent_learning_rate"] == float(rate)]
            assert (same["iterations"], same["matched"]) == (r["iterations"], r["matched"])
    assert (tmp_path / "o" / "ours" / "step-3" / "delta_mu.png").exists()
    capsys.readouterr()
    assert cli.main([*common, "--maxent-learning-rate", "1,3", "--compare-with", "ours"]) == 2
    assert capsys.readouterr().err.count("\n") == 1
    with pytest.raises(SystemExit):
        cli.main([*common, "--maxent-learning-rate", "1,-3"])

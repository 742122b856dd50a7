"""Soccer IRL: end-to-end runs, CLI smoke (the world's and the task's pieces: test/envs/soccer/, test/tasks/soccer/)."""

import pytest
from PIL import Image

from fuzzy_irl_ros.cli import main as cli_main
from fuzzy_irl_ros.engine.qlearning import QLearningConfig
from fuzzy_irl_ros.engine.readings import get_reading
from fuzzy_irl_ros.envs.soccer.config import SoccerConfig
from fuzzy_irl_ros.experiments.soccer import run_soccer
from fuzzy_irl_ros.tasks.soccer.settings import SoccerSettings


@pytest.fixture(scope="module")
def cache():
    return None  # the default cache (~/.cache/fuzzy_irl_ros): the model is measured once per machine


@pytest.fixture(scope="module")
def config():
    return SoccerConfig()


@pytest.mark.parametrize("method", ["projection", "fuzzy"])
def test_end_to_end_matches(config, cache, method):
    # one start, small budget; projection (crisp) needs an easy start, found for seeds below
    settings = SoccerSettings(n_demos=1, demo_seed=1)
    q = QLearningConfig(rounds=100, max_steps=100)
    runs = [run_soccer(config, settings, method, s, get_reading("ours"), q, max_iterations=60, cache_dir=cache)
            for s in range(2)]
    assert any(r.matched for r in runs), [r.iterations for r in runs]
    for r in runs:
        if r.matched:
            assert r.touched == 1


def test_cli_experiment_soccer(tmp_path, cache, capsys):
    out = tmp_path / "out"
    rc = cli_main(["experiment", "soccer", "--seeds", "2", "--jobs", "1", "--readings", "ours", "--demos", "1",
                   "--demo-seed", "1", "--max-iterations", "15", "--out", str(out), "--json", str(out / "r.json"),
                   "--no-progress"])
    assert rc == 0
    text = capsys.readouterr().out
    assert "| fuzzy |" in text and "| projection |" in text
    import json

    doc = json.loads((out / "r.json").read_text())
    assert doc["env"] == "soccer" and len(doc["runs"]) == 4
    for name in ("runs.csv", "ours/iterations.png", "ours/delta_mu.png", "ours/reward_map.png"):
        assert (out / name).exists()


@pytest.mark.slow
def test_cli_render_soccer(tmp_path, cache):
    rc = cli_main(["render", "soccer", "--method", "fuzzy", "--seed", "0", "--demos", "1", "--demo-seed", "1",
                   "--max-iterations", "30", "--out", str(tmp_path)])
    assert rc == 0
    gif, png = tmp_path / "soccer_fuzzy_seed0.gif", tmp_path / "soccer_fuzzy_seed0.png"
    with Image.open(gif) as im:
        assert im.n_frames > 2
    with Image.open(png) as im:
        assert im.size[0] > 100
    rc = cli_main(["render", "soccer", "--policy", str(tmp_path / "policy.json"), "--demos", "1", "--demo-seed", "1",
                   "--out", str(tmp_path / "again")])
    assert rc == 0 and (tmp_path / "again" / "soccer_fuzzy_seed0.gif").exists()


def test_maxent_is_refused_without_a_tabular_model(capsys):
    from fuzzy_irl_ros.cli import main

    assert main(["experiment", "soccer", "--methods", "maxent", "--seeds", "1", "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["error: maxent needs a known tabular model; not available for soccer (use the maze)"]


def test_cli_reuse_takes_the_runs_an_earlier_sweep_made(tmp_path, cache, capsys, monkeypatch):
    """``--reuse FILE``: a Table 5 sweep whose first rounds column is a Table 4 sweep's takes those runs from its
    runs.json as they are (the first seed aside, whose detail the plots draw) and runs only the others; the
    same per-run results as running them all. Other settings, or a file that is no runs.json: exit 2, one line."""
    from fuzzy_irl_ros.experiments import soccer_cli

    base = ["experiment", "soccer", "--jobs", "1", "--readings", "ours", "--demos", "1", "--demo-seed", "1",
            "--eval-starts", "0", "--no-progress", "--methods", "dissimilarity,fuzzy", "--max-iterations", "20"]
    table4 = tmp_path / "t4.json"
    assert cli_main([*base, "--seeds", "3", "--json", str(table4)]) == 0
    everything = tmp_path / "all.json"
    assert cli_main([*base, "--seeds", "2", "--rounds", "100,150", "--json", str(everything)]) == 0
    capsys.readouterr()

    calls = []
    real_job = soccer_cli._job
    monkeypatch.setattr(soccer_cli, "_job", lambda m, s, **kw: calls.append((m, s, kw["q_config"].rounds))
                        or real_job(m, s, **kw))
    reused = tmp_path / "reused.json"
    assert cli_main([*base, "--seeds", "2", "--rounds", "100,150", "--reuse", str(table4), "--json", str(reused),
                     "--out", str(tmp_path / "out")]) == 0
    assert "soccer/ours/100: 2 of 4 runs reused from" in capsys.readouterr().out  # seed 0 runs for its plots
    assert sorted(calls) == [("dissimilarity", 0, 100), ("dissimilarity", 0, 150), ("dissimilarity", 1, 150),
                             ("fuzzy", 0, 100), ("fuzzy", 0, 150), ("fuzzy", 1, 150)]

    def per_run(path):
        import json

        doc = json.loads(path.read_text())
        return [{k: v for k, v in r.items() if not k.endswith("_s")} for r in doc["runs"]], \
            {k: v for k, v in doc.items() if k != "runs"}
    assert per_run(reused) == per_run(everything)

    other = cli_main([*base, "--seeds", "2", "--rounds", "100,150", "--alpha", "0.5", "--reuse", str(table4)])
    err = capsys.readouterr().err
    assert other == 2 and err.count("\n") == 1 and "q_learning" in err and str(table4) in err
    (tmp_path / "bad.json").write_text("[1, 2]")
    assert cli_main([*base, "--seeds", "2", "--reuse", str(tmp_path / "bad.json")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "bad.json" in err and "Traceback" not in err

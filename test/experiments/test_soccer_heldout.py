"""The soccer experiment beyond the demonstration starts: the expert and random baselines and the reward transfer on
held-out starts, the scoring match and behaviour cloning from the CLI, and the default tables left as they were (the
task's pieces themselves: test/tasks/soccer/)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from fuzzy_irl_ros.cli import main as cli_main
from fuzzy_irl_ros.engine.qlearning import QLearningConfig
from fuzzy_irl_ros.envs.soccer.config import SoccerConfig
from fuzzy_irl_ros.experiments import soccer as soccer_experiment
from fuzzy_irl_ros.experiments.soccer import cached_task, heldout_baselines, heldout_shares
from fuzzy_irl_ros.tasks.soccer.baselines import ExpertPolicy, RandomPolicy
from fuzzy_irl_ros.tasks.soccer.evaluation import outcome_shares
from fuzzy_irl_ros.tasks.soccer.policy import play_out
from fuzzy_irl_ros.tasks.soccer.settings import SoccerSettings
from fuzzy_irl_ros.tasks.soccer.starts import HELDOUT_SEED, heldout_starts, same_start
from fuzzy_irl_ros.tasks.soccer.worlds import PymunkWorlds

ROOT = Path(__file__).resolve().parents[2]
CONFIG = SoccerConfig()


@pytest.fixture(scope="module")
def task():
    return cached_task(CONFIG, SoccerSettings())


# ------------------------------------------------------------------ baselines on the same starts
def test_expert_and_random_shares_on_the_same_starts(task, monkeypatch):
    seen = []
    real = soccer_experiment.play_out

    def spy(agent, worlds, task_, starts, steps):
        seen.append((type(agent).__name__, list(starts), steps))
        return real(agent, worlds, task_, starts, steps)

    monkeypatch.setattr(soccer_experiment, "play_out", spy)
    monkeypatch.setattr(soccer_experiment, "_BASELINES", {})
    settings = SoccerSettings()
    base = heldout_baselines(CONFIG, settings, 6, seed=HELDOUT_SEED + 7)
    expected = heldout_starts(CONFIG, 6, task.starts, seed=HELDOUT_SEED + 7)
    assert base.starts == expected and base.seed == HELDOUT_SEED + 7
    assert [(name, starts, steps) for name, starts, steps in seen] == [
        ("ExpertPolicy", expected.starts, CONFIG.max_steps), ("RandomPolicy", expected.starts, CONFIG.max_steps)]
    for shares in (base.expert, base.random):
        assert 0.0 <= shares.touched <= 1.0 and 0.0 <= shares.scored <= shares.touched
    assert base.expert.scored == 1.0  # the expert scores from these starts (99.4 % from random starts)
    # the same numbers again, directly: the random policy is seeded with the held-out seed
    worlds = PymunkWorlds(CONFIG)
    assert heldout_shares(RandomPolicy(HELDOUT_SEED + 7), worlds, task, expected.starts) == base.random
    assert outcome_shares(play_out(ExpertPolicy(worlds), worlds, task, expected.starts, CONFIG.max_steps)) == \
        base.expert
    # a run's own policy and its transfer learner are played out on those starts too
    seen.clear()
    q = QLearningConfig(rounds=20, max_steps=60)
    from fuzzy_irl_ros.engine.readings import get_reading

    r = soccer_experiment.run_soccer(CONFIG, settings, "fuzzy", 0, get_reading("ours"), q, max_iterations=2,
                                     eval_starts=6, eval_seed=HELDOUT_SEED + 7)
    held = [s for name, s, steps in seen if len(s) == 6]
    assert len(held) == 2 and all(s == expected.starts for s in held)  # the final policy, then the transfer learner
    assert r.expert_heldout_scored == base.expert.scored and r.random_heldout_scored == base.random.scored


# ------------------------------------------------------------------ the CLI
HELDOUT_FIELDS = ("heldout_touched", "heldout_scored", "transfer_scored", "expert_heldout_scored",
                  "expert_heldout_touched", "random_heldout_touched", "random_heldout_scored", "transfer_touched")


def test_cli_heldout_fields(tmp_path, capsys):
    out = tmp_path / "r.json"
    rc = cli_main(["experiment", "soccer", "--seeds", "1", "--jobs", "1", "--readings", "ours", "--methods",
                   "projection,fuzzy,cloning", "--max-iterations", "4", "--eval-starts", "5", "--json", str(out),
                   "--no-progress"])
    assert rc == 0
    text = capsys.readouterr().out
    assert "held-out evaluation: 5 random starts" in text and "| expert (scripted) |" in text
    assert "| random (seed 1000000) |" in text and "| cloning | 1 |" in text
    doc = json.loads(out.read_text())
    assert doc["heldout"]["starts"] == 5 and doc["heldout"]["start_seeds"] == list(range(1000000, 1000005))
    assert doc["score_caps"] == [69, 80, 113] and doc["settings"]["match"] == "touch"
    assert [r["method"] for r in doc["runs"]] == ["projection", "fuzzy", "cloning"]
    for r in doc["runs"]:
        for k in HELDOUT_FIELDS:
            if r["method"] == "cloning" and k.startswith("transfer"):
                assert r[k] is None  # no reward to transfer: absent, not 0
                continue
            assert 0.0 <= r[k] <= 1.0, (r["method"], k, r[k])
        assert isinstance(r["match_touch"], bool) and isinstance(r["match_score"], bool)
        assert r["expert_heldout_scored"] == doc["heldout"]["expert"]["scored"]
    cloning = doc["runs"][2]
    assert cloning["iterations"] in (1, None) and cloning["matched"] == (cloning["iterations"] == 1)
    assert cloning["matched"] == cloning["match_touch"]


def test_cli_match_score_stops_on_the_scoring_match(tmp_path):
    out = tmp_path / "r.json"
    rc = cli_main(["experiment", "soccer", "--seeds", "1", "--jobs", "1", "--readings", "ours", "--methods",
                   "fuzzy,cloning", "--max-iterations", "3", "--match", "score", "--eval-starts", "0", "--json",
                   str(out), "--no-progress"])
    assert rc == 0
    doc = json.loads(out.read_text())
    assert doc["settings"]["match"] == "score" and doc["heldout"] is None
    for r in doc["runs"]:
        assert r["matched"] == r["match_score"]  # the scoring match decided
        assert r["heldout_scored"] is None  # no held-out starts asked for


# ------------------------------------------------------------------ defaults unchanged
def test_held_out_evaluation_leaves_the_committed_table_4_runs_as_they_were(tmp_path):
    """Seed 0 of projection and fuzzy (both readings) with the held-out evaluation switched on gives the
    iterations, matches and task outcome of the committed Table 4 (``runs/soccer-table4/runs.json``, made with
    ``--eval-starts 0``): the held-out evaluation, the cloning baseline and the match options run after the IRL
    run and leave it as it was."""
    committed = json.loads((ROOT / "runs" / "soccer-table4" / "runs.json").read_text())
    after = tmp_path / "after.json"
    assert cli_main(["experiment", "soccer", "--seeds", "1", "--jobs", "1", "--readings", "paper,ours",
                     "--methods", "projection,fuzzy", "--no-progress", "--eval-starts", "5",
                     "--json", str(after)]) == 0
    keys = ("reading", "method", "seed", "iterations", "matched", "epsilon_iteration", "touched", "goals", "steps")
    got = json.loads(after.read_text())
    runs_after = [{k: r[k] for k in keys} for r in got["runs"]]
    runs_before = [{k: r[k] for k in keys} for r in committed["runs"]
                   if r["seed"] == 0 and r["reading"] in ("paper", "ours") and r["method"] in ("projection", "fuzzy")]
    assert len(runs_before) == 4 and sorted(runs_after, key=str) == sorted(runs_before, key=str)
    assert all(r["heldout_touched"] is not None for r in got["runs"])  # the evaluation did run
    assert got["settings"] == committed["settings"] and got["q_learning"] == committed["q_learning"]


# ------------------------------------------------------------------ demonstrations vs performance (--demos list)
DEMOS_ARGS = ["experiment", "soccer", "--seeds", "1", "--jobs", "1", "--readings", "ours", "--methods", "fuzzy,cloning",
              "--max-iterations", "2", "--eval-starts", "3", "--no-progress"]
RUN_KEYS = ("reading", "demos", "method", "seed", "iterations", "matched", "touched", "goals", "steps", "match_touch",
            "match_score", "heldout_touched", "heldout_scored", "transfer_touched", "transfer_scored",
            "expert_heldout_scored", "random_heldout_scored", "transfer_rounds")


def test_demos_list_table_json_and_plot(tmp_path, capsys):
    out, js = tmp_path / "out", tmp_path / "r.json"
    assert cli_main([*DEMOS_ARGS, "--demos", "1,3", "--out", str(out), "--json", str(js)]) == 0
    text = capsys.readouterr().out
    rows = [line for line in text.splitlines() if line.startswith("| fuzzy |") or line.startswith("| cloning |")]
    assert [tuple(c.strip() for c in row.split("|")[1:3]) for row in rows] == [
        ("fuzzy", "1"), ("fuzzy", "3"), ("cloning", "1"), ("cloning", "3")]  # a row per (method, count)
    assert all(len(row.split("|")) == 11 for row in rows)  # 9 columns
    assert "| expert (scripted) | all |" in text  # both counts share the held-out stream from seed 1000000
    assert "paper Table 4" not in text
    doc = json.loads(js.read_text())
    assert [(r["method"], r["demos"]) for r in doc["runs"]] == [("fuzzy", 1), ("cloning", 1), ("fuzzy", 3),
                                                                 ("cloning", 3)]
    assert doc["settings"]["n_demos"] == [1, 3]
    assert doc["score_caps"] == {"1": [69], "3": [69, 80, 113]}
    assert set(doc["heldout"]) == {"1", "3"} and doc["heldout"]["3"]["start_seeds"] == [1000000, 1000001, 1000002]
    # each row's shares are those of its own runs
    by = {(r["method"], r["demos"]): r for r in doc["runs"]}
    for row in rows:
        cells = [c.strip() for c in row.split("|")[1:-1]]
        r = by[(cells[0], int(cells[1]))]
        assert cells[3] == f"{r['heldout_scored']:.3f}" and cells[4] == f"{r['heldout_touched']:.3f}"
        assert cells[6] == str(int(r["match_score"])) and cells[7] == str(int(not r["matched"]))
    assert (out / "demos_vs_scoring.png").stat().st_size > 10_000
    assert (out / "ours" / "demos-1" / "iterations.png").exists()
    header = (out / "runs.csv").read_text().splitlines()[0].split(",")
    assert "demos" in header


def test_single_demos_count_gives_the_runs_of_the_default(tmp_path, capsys):
    """``--demos 3`` is the default count: the same runs, tables and JSON as without the option, every run with
    ``demos`` 3 (timings aside)."""
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    assert cli_main([*DEMOS_ARGS, "--json", str(a)]) == 0
    text_a = capsys.readouterr().out
    assert cli_main([*DEMOS_ARGS, "--demos", "3", "--json", str(b)]) == 0
    text_b = capsys.readouterr().out
    doc_a, doc_b = json.loads(a.read_text()), json.loads(b.read_text())
    assert [{k: r[k] for k in RUN_KEYS} for r in doc_a["runs"]] == [{k: r[k] for k in RUN_KEYS} for r in doc_b["runs"]]
    assert all(r["demos"] == 3 for r in doc_a["runs"])
    assert {k: v for k, v in doc_a.items() if k != "runs"} == {k: v for k, v in doc_b.items() if k != "runs"}
    assert doc_a["settings"]["n_demos"] == 3 and doc_a["score_caps"] == [69, 80, 113]

    def untimed(text):  # the iterations table's last column is the wall time
        return [line.rsplit("|", 2)[0] if line.startswith("| ") else line for line in text.splitlines()
                if not line.startswith("wrote")]

    assert untimed(text_a) == untimed(text_b)
    assert "paper Table 4" in text_a and "demonstrations vs performance" not in text_a


def test_demos_and_rounds_lists_together_are_refused(capsys):
    assert cli_main([*DEMOS_ARGS, "--demos", "1,3", "--rounds", "10,20"]) == 2
    assert "not both" in capsys.readouterr().err


def test_heldout_starts_exclude_each_counts_demonstrations(monkeypatch):
    """Each demonstration count has its own held-out starts (heldout_baselines is keyed by the settings), drawn
    without any of that count's demonstration starts: a held-out stream started at seed 0 skips exactly the start
    seeds the count's demonstrations came from."""
    monkeypatch.setattr(soccer_experiment, "_BASELINES", {})
    for n in (1, 3, 10):
        settings = SoccerSettings(n_demos=n)
        task = cached_task(CONFIG, settings)
        base = heldout_baselines(CONFIG, settings, 2, seed=0)
        demo_seeds = [d.seed for d in task.demos]
        assert len(demo_seeds) == n and not set(base.starts.seeds) & set(demo_seeds)
        assert base.starts.seeds == [s for s in range(max(demo_seeds) + 3) if s not in demo_seeds][:2]
        assert not any(same_start(h, t) for h in base.starts.starts for t in task.starts)

"""Soccer evaluation beyond the demonstration starts: held-out starts, the scoring match, behaviour cloning,
the expert and random baselines, the reward transfer, and the default tables left as they were."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from fuzzy_irl_ros.cli import main as cli_main
from fuzzy_irl_ros.engine.episodes import Rollout
from fuzzy_irl_ros.engine.qlearning import QLearningConfig
from fuzzy_irl_ros.envs.soccer import SoccerConfig, state_cell
from fuzzy_irl_ros.experiments import soccer as soccer_experiment
from fuzzy_irl_ros.experiments.soccer import cached_task, heldout_baselines, heldout_shares
from fuzzy_irl_ros.tasks.soccer import (
    HELDOUT_SEED,
    Frame,
    PymunkWorlds,
    SoccerSettings,
    StateSpace,
    goal_caps,
    heldout_starts,
    outcome_shares,
    play_out,
    same_start,
    scoring_match,
    steps_to_goal,
)
from fuzzy_irl_ros.tasks.soccer_baselines import (
    CLONING_DEFAULT_ACTION,
    CloningPolicy,
    ExpertPolicy,
    RandomPolicy,
    cloning_from_task,
    cloning_table,
)

ROOT = Path(__file__).resolve().parents[2]
CONFIG = SoccerConfig()


@pytest.fixture(scope="module")
def task():
    return cached_task(CONFIG, SoccerSettings())


# ------------------------------------------------------------------ held-out starts
def test_heldout_starts_are_deterministic_and_disjoint_from_the_demonstrations(task):
    a = heldout_starts(CONFIG, 30, task.starts)
    b = heldout_starts(CONFIG, 30, task.starts)
    assert a == b  # the same seeds and starts every time
    assert a.seeds == list(range(HELDOUT_SEED, HELDOUT_SEED + 30))  # nothing skipped on the default stream
    demo = {tuple(r) + tuple(ball) for r, ball in task.starts}
    assert not demo & {tuple(r) + tuple(ball) for r, ball in a.starts}
    assert len({tuple(r) + tuple(ball) for r, ball in a.starts}) == 30  # no start twice
    assert heldout_starts(CONFIG, 30, task.starts, seed=HELDOUT_SEED + 1).starts[:29] == a.starts[1:]
    # the demonstrations are start seeds 0, 1, 2 (all three successful): a held-out stream from seed 0 skips them
    assert [d.seed for d in task.demos] == [0, 1, 2]
    assert heldout_starts(CONFIG, 2, task.starts, seed=0).seeds == [3, 4]
    assert heldout_starts(CONFIG, 2, (), seed=0).starts[0] == task.starts[0]  # seed 0 is demonstration 0's start


# ------------------------------------------------------------------ the scoring match
def _rollout(touch_step: int, after_steps: int, end: str | None) -> Rollout:
    """A hand-made play_out rollout: touch at ``touch_step``, then ``after_steps`` more, the last ending ``end``."""
    frame = Frame((0.0, 0.0, 0.0), (0.0, 0.0))
    r = Rollout(states=[(0.0, 1.0)] * (touch_step + 1), absorbed=True, infos=[frame] * (touch_step + 1),
                actions=[0] * (touch_step + after_steps))
    r.after = [frame] * (after_steps - 1) + [Frame((0.0, 0.0, 0.0), (1.2, 0.0), end)]
    return r


def test_goal_caps_hand_worked(task):
    assert goal_caps([46, 53, 75], 1.5) == [69, 80, 113]  # ceil(69.0), ceil(79.5), ceil(112.5)
    assert goal_caps([10], 1.0) == [10]
    assert task.expert_goal_steps == [46, 53, 75]  # the demonstrations end at the goal
    assert task.score_caps == [69, 80, 113]


def test_steps_to_goal_hand_worked():
    assert steps_to_goal(_rollout(30, 16, "goal")) == 46  # 30 steps to the touch + 16 played on
    assert steps_to_goal(_rollout(30, 16, "ball_out")) is None  # a touch, then the ball left the field
    assert steps_to_goal(_rollout(30, 400, None)) is None  # a touch, no goal by the end of the play-on
    untouched = Rollout(states=[(0.0, 1.0)] * 401, infos=[Frame((0.0, 0.0, 0.0), (0.0, 0.0))] * 401,
                        actions=[0] * 400)
    assert steps_to_goal(untouched) is None


@pytest.mark.parametrize("goal_steps, ok", [
    ([69, 80, 113], True),  # every goal exactly at its cap: passes
    ([10, 20, 30], True),
    ([70, 80, 113], False),  # one step over the first cap
    ([69, 80, 114], False),  # one step over the last cap
    ([69, None, 113], False),  # start 2 touched the ball but did not score
])
def test_scoring_match_cap_boundary(goal_steps, ok):
    assert scoring_match(goal_steps, [69, 80, 113]) is ok


def test_scoring_match_on_rollouts(task):
    on_time = [_rollout(30, 39, "goal"), _rollout(20, 60, "goal"), _rollout(45, 68, "goal")]  # 69, 80, 113 steps
    assert task.scores(on_time)
    late = [_rollout(30, 40, "goal")] + on_time[1:]  # a goal at step 70 > 69
    assert not task.scores(late)
    no_goal = [_rollout(30, 39, "ball_lodged")] + on_time[1:]  # touched within the cap, never scored
    assert not task.scores(no_goal)
    assert not scoring_match([], [])
    with pytest.raises(ValueError):  # one outcome per start
        scoring_match([69, 80], [69, 80, 113])


# ------------------------------------------------------------------ behaviour cloning
def test_cloning_table_hand_made():
    """Cell 5: forward twice, clockwise twice (a tie → the lower action, forward); cell 7: backward once,
    anticlockwise once (tie → backward); cell 2: clockwise twice, forward once → clockwise; the rest unseen →
    the default (forward). The last state of each demonstration (no action after it) is ignored."""
    cells = [[5, 5, 5, 7, 2, 9], [5, 7, 2, 2]]
    actions = [[0, 2, 2, 1, 2], [0, 3, 0, 2]]
    table = cloning_table(cells, actions, 12)
    assert table.tolist() == [0, 0, 2, 0, 0, 0, 0, 1, 0, 0, 0, 0]
    assert CLONING_DEFAULT_ACTION == 0
    assert cloning_table(cells, actions, 12, default=3).tolist() == [3, 3, 2, 3, 3, 0, 3, 1, 3, 3, 3, 3]
    policy = CloningPolicy(table, StateSpace(CONFIG))
    angle, distance = 0.01, 0.2  # angle bin 0, distance bin 1: cell 1 (unseen) → forward
    assert state_cell(angle, distance, CONFIG) == 1 and policy.greedy((angle, distance)) == 0
    assert policy.greedy((0.01, 2 * 0.15 + 0.01)) == 2  # cell 2


def test_cloning_from_task_uses_the_demonstrations_up_to_the_touch(task):
    policy = cloning_from_task(task)
    counts = np.zeros((180, 4), dtype=int)
    for demo, t in zip(task.demos, task.expert_touch_steps):
        for c, a in zip(demo.cells[:t], demo.actions[:t]):
            counts[c, a] += 1
    assert counts.sum() == sum(task.expert_touch_steps) == 28 + 20 + 45
    seen = counts.sum(axis=1) > 0
    assert np.array_equal(policy.table[seen], np.argmax(counts[seen], axis=1))
    assert (policy.table[~seen] == CLONING_DEFAULT_ACTION).all()


# ------------------------------------------------------------------ baselines on the same starts
def test_expert_policy_is_the_demonstrating_expert(task):
    worlds = PymunkWorlds(CONFIG)
    rolls = play_out(ExpertPolicy(worlds), worlds, task, task.starts, CONFIG.max_steps)
    for roll, demo in zip(rolls, task.demos):
        assert steps_to_goal(roll) == len(demo.actions)
        assert roll.actions == demo.actions.tolist()
        poses = [f.robot for f in roll.infos + roll.after]
        assert np.allclose(poses, demo.robot_pose, rtol=0, atol=0)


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


def test_outcome_shares_hand_worked():
    rolls = [_rollout(3, 2, "goal"), _rollout(3, 2, "ball_out"),
             Rollout(states=[(0.0, 1.0)] * 3, infos=[None] * 3, actions=[0, 0])]
    rolls[2].infos = [Frame((0.0, 0.0, 0.0), (0.0, 0.0))] * 3
    assert outcome_shares(rolls) == (2 / 3, 1 / 3)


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
@pytest.mark.slow
def test_default_iterations_are_those_of_the_committed_code(tmp_path):
    """One seed of projection and fuzzy (both readings) gives the same iterations, matches and task outcome as
    the committed code (HEAD, extracted with ``git archive``) run with the same command: the held-out
    evaluation, the cloning baseline and the match options leave the default tables as they were."""
    if shutil.which("git") is None or not (ROOT / ".git").exists():
        pytest.skip("not a git checkout")
    head = tmp_path / "head"
    head.mkdir()
    archive = subprocess.run(["git", "archive", "HEAD", "fuzzy_irl_ros", "config"], cwd=ROOT, capture_output=True,
                             check=True).stdout
    subprocess.run(["tar", "-x", "-C", str(head)], input=archive, check=True)
    args = ["experiment", "soccer", "--seeds", "1", "--jobs", "1", "--readings", "paper,ours", "--no-progress"]
    head_args = list(args)
    if "--eval-starts" in (head / "fuzzy_irl_ros" / "experiments" / "soccer_cli.py").read_text():
        head_args += ["--eval-starts", "0"]  # the committed code already has it: keep the reference run short
    code = ("import sys; sys.path.insert(0, sys.argv[1]); import fuzzy_irl_ros; "
            "assert fuzzy_irl_ros.__file__.startswith(sys.argv[1]), fuzzy_irl_ros.__file__; "
            "from fuzzy_irl_ros.cli import main; sys.exit(main(sys.argv[2:]))")
    before = tmp_path / "before.json"
    subprocess.run([sys.executable, "-c", code, str(head), *head_args, "--json", str(before)], cwd=head, check=True,
                   capture_output=True)
    after = tmp_path / "after.json"
    assert cli_main([*args, "--eval-starts", "5", "--json", str(after)]) == 0
    keys = ("reading", "method", "seed", "iterations", "matched", "epsilon_iteration", "touched", "goals", "steps")
    runs_before = [{k: r[k] for k in keys} for r in json.loads(before.read_text())["runs"]]
    runs_after = [{k: r[k] for k in keys} for r in json.loads(after.read_text())["runs"]]
    assert len(runs_before) == 4 and runs_after == runs_before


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

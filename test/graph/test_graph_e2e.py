"""The whole node graph (simulator, expert_player on the bundled bag, learner, coordinator,
recorder) as separate processes on an isolated loopback domain: ω converges and the
learner matches within a bound — for the paper's task and for the goal-aware scoring task of
``make demo``.

Paper task (``--task paper``): tasks/soccer.py, owned by the coordinator: μ_E and the learner's starts from the first 3
bag episodes, each up to the expert's first touch of the ball; matched = from every demo start
the greedy policy touches the ball with its front within ceil(1.25 × the expert's steps).
Config: the demo defaults (fuzzy, warm start, 30 rounds x ≤ 60 steps per iteration, physics
preset fast, 8 batched lockstep worlds). Measured here: matched at iteration 15 after ~20 s
(~2,800 learner steps/s). The lockstep is deterministic given the seeds (the iteration count
repeats; only wall time varies with load), so the bound is what the baseline needs: 18
iterations (15 + 20 %), 150 s of wall time. A change that slows learning (e.g. the touch target
R instead of R/(1−γ) matched at 37) fails it.

Goal task (``--task goal``, the default of ``fuzzy-irl demo`` and ``make demo``): state (angle,
distance, goal bearing), the scoring match (a goal from every demonstration start within 1.5× the
expert's steps to the goal), the learner Q-learning on the transition model and rolling out on the
simulator. Measured here: matched at iteration 49 after 86 s (a loaded machine); the bound is 59
iterations (49 + 20 %), 400 s.
"""

from __future__ import annotations

import argparse
import json
import os

import pytest

from fuzzy_irl_ros.resources import data_path

pytestmark = pytest.mark.ros  # starts ROS 2 nodes or processes (DDS on loopback)

BAG = data_path("bags", "soccer_expert_demo")


def run_demo(fresh_ros_env, tmp_path, monkeypatch, *argv):
    from fuzzy_irl_ros.graph import demo

    for k, v in fresh_ros_env.items():
        monkeypatch.setenv(k, v)
    p = argparse.ArgumentParser()
    demo.add_arguments(p)
    code = demo.run(p.parse_args(["--out", str(tmp_path / "run"), *argv]))
    return code, tmp_path / "run", json.loads((tmp_path / "run" / "summary.json").read_text())


@pytest.mark.skipif(not BAG.exists(), reason="bundled demo bag missing (bags/soccer_expert_demo)")
def test_graph_matches_expert(fresh_ros_env, tmp_path, monkeypatch):
    code, out, summary = run_demo(fresh_ros_env, tmp_path, monkeypatch, "--task", "paper", "--max-iterations", "18",
                                  "--timeout", "150")
    assert (out / "delta_mu.png").exists() and (out / "paths.png").exists() and (out / "omega.png").exists()
    assert (out / "run_bag" / "metadata.yaml").exists()
    hist = summary["history"]
    assert hist and [h["iteration"] for h in hist] == list(range(1, len(hist) + 1))
    assert len(summary["omega"]) == 180
    assert summary["expert_steps"] == [28, 20, 45] and len(summary["run_id"]) == 16  # the bag's first 3 episodes
    assert summary["worlds"] == 8 and summary["learner_steps_per_s"], "learner logged no lockstep steps/s"
    assert code == 0 and summary["matched"], f"no match within the bound: {summary['iterations']} iterations, " \
        f"‖Δμ‖ {[round(h['delta_mu_norm'], 3) for h in hist]}"


@pytest.mark.slow
@pytest.mark.skipif(not BAG.exists(), reason="bundled demo bag missing (bags/soccer_expert_demo)")
def test_graph_scores_like_the_expert(fresh_ros_env, tmp_path, monkeypatch, capsys):
    code, out, summary = run_demo(fresh_ros_env, tmp_path, monkeypatch, "--max-iterations", "59", "--timeout", "400")
    printed = capsys.readouterr().out
    hist = summary["history"]
    assert summary["task"] == "goal" and summary["dimension_names"] == ["angle", "distance", "bearing"]
    assert summary["grid_shape"] == [18, 10, 12] and len(summary["omega"]) == 2160
    assert hist and [h["iteration"] for h in hist] == list(range(1, len(hist) + 1))
    assert code == 0 and summary["matched"], f"no scoring match within the bound: {summary['iterations']} iterations"
    # the matched policy's answer: a goal from every start, each within ceil(1.5 × the expert's 46, 53, 75 steps)
    assert all(0 <= g <= cap for g, cap in zip(summary["learner_goal_steps"], (69, 80, 113), strict=True))
    ball = summary["learner_ball_xy"]
    assert len(ball) >= 4 and ball[-2] > summary["goal"][0]  # the drawn ball path ends in the goal
    assert summary["expert_ball_xy"] and (out / "paths.png").exists()
    # its end: the final policy against the expert on 20 test starts, played in-process from the learner's Q
    from fuzzy_irl_ros.graph.demo import share_on_test_starts

    assert summary["test_starts"] == 20 and summary["expert_scored"] == 1.0 and 0.0 <= summary["policy_scored"] <= 1.0
    line, numbers = share_on_test_starts(out)
    assert line in printed.splitlines() and numbers["policy_scored"] == summary["policy_scored"]


def test_the_readme_goal_task_commands_are_the_demos():
    """README's hand-assembled goal task ("The goal-aware scoring task by hand") starts the nodes with the
    parameters the goal demo gives them, so test_graph_scores_like_the_expert runs what the README prints."""
    import re
    import shlex
    from pathlib import Path

    from fuzzy_irl_ros.graph import demo

    readme = (Path(__file__).resolve().parents[2] / "README.md").read_text()
    block = re.search(r"The goal-aware scoring task by hand.*?```text\n(.*?)```", readme, re.S).group(1)
    p = argparse.ArgumentParser()
    demo.add_arguments(p)
    args = p.parse_args([])
    demo.apply_task_defaults(args)
    cmds = demo.node_commands(args, Path("/tmp/x"), Path("bags/soccer_expert_demo"))
    nodes = set()
    for line in block.strip().splitlines():
        words = shlex.split(line)
        node = Path(words[0]).name
        nodes.add(node)
        given = dict(w.split(":=", 1) for w in words[1:] if ":=" in w)
        demo_params = dict(w.split(":=", 1) for w in cmds[node] if ":=" in w)
        for name, value in given.items():
            assert demo_params.get(name) == value or (name == "bag" and demo_params["bag"].endswith(value)), \
                (node, name, value, demo_params.get(name))
    assert nodes == {"simulator", "learner", "coordinator", "expert_player"}

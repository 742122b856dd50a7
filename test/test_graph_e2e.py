"""The whole node graph (simulator, expert_player on the bundled bag, learner, coordinator,
recorder) as separate processes on an isolated loopback domain: ω converges and the
learner matches within a bound.

Task: tasks/soccer.py, owned by the coordinator: μ_E and the learner's starts from the first 3
bag episodes, each up to the expert's first touch of the ball; matched = from every demo start
the greedy policy touches the ball with its front within ceil(1.25 × the expert's steps).
Config: the demo defaults (fuzzy, warm start, 30 rounds x ≤ 60 steps per iteration, physics
preset fast, 8 batched lockstep worlds). Measured here: matched at iteration 15 after ~20 s
(~2,800 learner steps/s). The lockstep is deterministic given the seeds (the iteration count
repeats; only wall time varies with load), so the bound is what the baseline needs: 18
iterations (15 + 20 %), 150 s of wall time. A change that slows learning (e.g. the touch target
R instead of R/(1−γ) matched at 37) fails it.
"""

from __future__ import annotations

import argparse
import json
import os

import pytest

from fuzzy_irl_ros.resources import data_path

BAG = data_path("bags", "soccer_expert_demo")


@pytest.mark.skipif(not BAG.exists(), reason="bundled demo bag missing (bags/soccer_expert_demo)")
def test_graph_matches_expert(fresh_ros_env, tmp_path, monkeypatch):
    from fuzzy_irl_ros.graph import demo

    for k, v in fresh_ros_env.items():
        monkeypatch.setenv(k, v)
    p = argparse.ArgumentParser()
    demo.add_arguments(p)
    args = p.parse_args(["--out", str(tmp_path / "run"), "--max-iterations", "18", "--timeout", "150"])
    code = demo.run(args)
    out = tmp_path / "run"
    summary = json.loads((out / "summary.json").read_text())
    assert (out / "delta_mu.png").exists() and (out / "paths.png").exists() and (out / "omega.png").exists()
    assert (out / "run_bag" / "metadata.yaml").exists()
    hist = summary["history"]
    assert hist and [h["iteration"] for h in hist] == list(range(1, len(hist) + 1))
    assert len(summary["omega"]) == 180
    assert summary["expert_steps"] == [28, 20, 45] and len(summary["run_id"]) == 16  # the bag's first 3 episodes
    assert summary["worlds"] == 8 and summary["learner_steps_per_s"], "learner logged no lockstep steps/s"
    assert code == 0 and summary["matched"], f"no match within the bound: {summary['iterations']} iterations, " \
        f"‖Δμ‖ {[round(h['delta_mu_norm'], 3) for h in hist]}"

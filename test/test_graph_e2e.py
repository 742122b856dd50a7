"""The whole node graph (simulator, expert_player on the bundled bag, learner, coordinator,
recorder) as separate processes on an isolated loopback domain: ω converges and the
learner matches within a bound.

Task: the batch soccer experiment's (experiments/soccer.py), as the demo runs it: μ_E and the
learner's starts from the first 3 bag episodes, each up to the expert's first touch of the
ball; matched = from every demo start the greedy policy touches the ball with its front
within ceil(1.25 × the expert's steps).
Config: the demo defaults (fuzzy, warm start, 30 rounds x ≤ 60 steps per iteration, physics
preset fast, 8 batched lockstep worlds). Measured here: matched at iteration 15 after ~22 s
(~2,000–2,400 learner steps/s; the single-world lockstep, --worlds 1, took 18 iterations /
~145 s at ~270 steps/s); the bound is 210 s of wall time / 40 iterations. The
lockstep is deterministic given the seeds (the iteration count repeats; only wall time
varies with load), so a run that does not match within the bound fails the test rather
than retrying.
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
    args = p.parse_args(["--out", str(tmp_path / "run"), "--max-iterations", "40", "--timeout", "210"])
    code = demo.run(args)
    out = tmp_path / "run"
    summary = json.loads((out / "summary.json").read_text())
    assert (out / "delta_mu.png").exists() and (out / "paths.png").exists() and (out / "omega.png").exists()
    assert (out / "run_bag" / "metadata.yaml").exists()
    hist = summary["history"]
    assert hist and [h["iteration"] for h in hist] == list(range(1, len(hist) + 1))
    assert len(summary["omega"]) == 180
    assert summary["demo_starts"] and len(summary["demo_starts"]) == 3 * 6  # 3 starts x (pose, ball, T_E)
    assert summary["worlds"] == 8 and summary["learner_steps_per_s"], "learner logged no lockstep steps/s"
    assert code == 0 and summary["matched"], f"no match within the bound: {summary['iterations']} iterations, " \
        f"‖Δμ‖ {[round(h['delta_mu_norm'], 3) for h in hist]}"

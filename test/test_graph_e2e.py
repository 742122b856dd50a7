"""The whole node graph (simulator, expert_player on the bundled bag, learner, coordinator,
recorder) as separate processes on an isolated loopback domain: ω converges and the
learner matches within a bound.

Config: the demo defaults (fuzzy, 30 rounds x 50 steps per iteration, physics preset fast);
the bound is 160 s of wall time / 40 iterations so the test stays under ~3 minutes. The run
is stochastic only through the node processes' message timing (all RNGs are seeded), so a
run that does not match within the bound fails the test rather than retrying.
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
    args = p.parse_args(["--out", str(tmp_path / "run"), "--max-iterations", "40", "--timeout", "160"])
    code = demo.run(args)
    out = tmp_path / "run"
    summary = json.loads((out / "summary.json").read_text())
    assert (out / "delta_mu.png").exists() and (out / "paths.png").exists() and (out / "omega.png").exists()
    assert (out / "run_bag" / "metadata.yaml").exists()
    hist = summary["history"]
    assert hist and [h["iteration"] for h in hist] == list(range(1, len(hist) + 1))
    assert len(summary["omega"]) == 180
    assert code == 0 and summary["matched"], f"no match within the bound: {summary['iterations']} iterations, " \
        f"‖Δμ‖ {[round(h['delta_mu_norm'], 3) for h in hist]}"

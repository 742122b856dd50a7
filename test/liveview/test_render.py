"""The picture of the live view: drawn from the decoded messages, and the committed PNG is the command's output."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from fuzzy_irl_ros.envs.soccer import SoccerConfig
from fuzzy_irl_ros.liveview.render import scene_messages

ROOT = Path(__file__).resolve().parents[2]
SUMMARY = ROOT / "runs" / "live_view" / "summary.json"
PNG = ROOT / "docs" / "live_view.png"


def test_the_messages_hold_the_run():
    summary = json.loads(SUMMARY.read_text())
    m = scene_messages(summary, SoccerConfig())
    ids = {e["id"] for u in m["scene"] for e in u.get("entities", [])}
    assert {"field", "goal", "expert", "rollout/0", "rollout/0/ghost", "robot", "ball", "caption"} <= ids
    caption = next(e for u in m["scene"] for e in u.get("entities", []) if e["id"] == "caption")
    assert caption["texts"][0]["text"].startswith(f"matched · run {summary['run_id'][:8]} · iteration "
                                                  f"{summary['iterations']}")
    tf = m["tf"]["transforms"][0]["translation"]
    assert (tf["x"], tf["y"]) == pytest.approx(tuple(summary["expert_xy"][:2]))  # the robot at the first start
    img = m["omega_image"]
    assert (img["width"], img["height"]) == (3 * 144 + 2 * 2, 4 * 80 + 3 * 2)  # 12 bearing tiles, 3 per row


def test_the_committed_picture_is_the_commands_output(tmp_path):
    from matplotlib.image import imread

    out = tmp_path / "live_view.png"
    subprocess.run([sys.executable, "-m", "fuzzy_irl_ros.liveview.render", "--summary", str(SUMMARY), "--out",
                    str(out)], check=True, cwd=ROOT)
    new, old = imread(out), imread(PNG)
    assert new.shape == old.shape
    assert np.abs(new - old).mean() < 0.01, (
        "docs/live_view.png is stale: python -m fuzzy_irl_ros.liveview.render --summary runs/live_view/summary.json "
        "--out docs/live_view.png")


def test_a_bad_summary_is_one_error_line(tmp_path):
    bad = tmp_path / "s.json"
    bad.write_text("{not json")
    out = subprocess.run([sys.executable, "-m", "fuzzy_irl_ros.liveview.render", "--summary", str(bad), "--out",
                          str(tmp_path / "x.png")], capture_output=True, text=True)
    assert out.returncode == 2 and out.stderr.startswith("error: ") and len(out.stderr.splitlines()) == 1

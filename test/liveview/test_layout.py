"""The shipped Foxglove layout: this module's output, naming only topics the live view serves or accepts."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from fuzzy_irl_ros.liveview import channels as ch
from fuzzy_irl_ros.liveview.layout import TELEOP_BUTTONS, layout, topics_of

ROOT = Path(__file__).resolve().parents[2]
FILE = ROOT / "config" / "foxglove_layout.json"
SERVED = {ch.SCENE, ch.TF, ch.OMEGA_IMAGE, ch.OMEGA, ch.ITERATIONS, ch.RUN, ch.ROLLOUTS, ch.SIMULATOR}


def test_the_committed_layout_is_the_generated_one():
    assert json.loads(FILE.read_text()) == layout(), (
        "config/foxglove_layout.json is stale: python -m fuzzy_irl_ros.liveview.layout --out config/foxglove_layout.json")


def test_the_layout_names_only_served_topics_and_the_teleop_topic():
    doc = layout()
    assert topics_of(doc) <= SERVED | {ch.TELEOP}
    assert {ch.SCENE, ch.OMEGA_IMAGE, ch.ITERATIONS, ch.RUN, ch.TELEOP} <= topics_of(doc)
    panels = {pid.split("!")[0] for pid in doc["configById"]}
    assert {"3D", "Image", "Plot", "Indicator", "RawMessages", "Teleop"} <= panels
    ids = set()

    def leaves(node):
        if isinstance(node, str):
            ids.add(node)
        else:
            leaves(node["first"])
            leaves(node["second"])

    leaves(doc["layout"])
    assert ids == set(doc["configById"])  # every panel placed once, none missing


def test_teleop_buttons_stay_within_the_live_views_default_limits():
    from fuzzy_irl_ros.nodes.live_view import PARAMS

    limits = {p.name: p.default for p in PARAMS}
    for field, value in TELEOP_BUTTONS.values():
        limit = limits["max_linear"] if field.startswith("linear") else limits["max_angular"]
        assert field in ("linear-x", "angular-z") and abs(value) <= limit
    teleop = layout()["configById"]["Teleop!drive"]
    assert teleop["topic"] == ch.TELEOP and teleop["publishRate"] >= 4.0  # several per simulator command timeout


def test_the_module_writes_the_file(tmp_path):
    out = tmp_path / "layout.json"
    subprocess.run([sys.executable, "-m", "fuzzy_irl_ros.liveview.layout", "--out", str(out)], check=True)
    assert json.loads(out.read_text()) == layout()

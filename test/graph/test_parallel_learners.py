"""Several learners over DDS, each with its own simulator (namespaced), answer one coordinator's iterations:
the coordinator combines their answers (``coordination.mixture.combined_evaluation``, unit-tested in
test/coordination/test_mixture.py), drops a learner that stops
answering after ``learner_timeout_s`` and goes on, and counts one that joins late from the next iteration."""

from __future__ import annotations

import json
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from fuzzy_irl_ros.resources import data_path
from ros_support import interrupt

pytestmark = pytest.mark.ros  # starts ROS 2 nodes or processes (DDS on loopback)

ROOT = Path(__file__).resolve().parents[2]
BAG = data_path("bags", "soccer_expert_demo")
BIN = Path(sys.prefix) / "bin"
#: a learner in namespace /x talks to its own /x simulator and to the one coordinator's /irl topics
SHARED_IRL = [arg for topic in ("irl/task", "irl/reward_weights_full", "irl/status", "irl/learner_feature_expectations")
              for arg in ("-r", f"{topic}:=/{topic}")]


class Procs:
    def __init__(self, env, folder: Path):
        self.env, self.folder, self.procs = env, folder, {}

    def start(self, name: str, exe: str, *ros_args: str) -> None:
        log = open(self.folder / f"{name}.log", "w")
        self.procs[name] = subprocess.Popen([str(BIN / exe), "--ros-args", *ros_args], env=self.env, cwd=ROOT,
                                            stdout=log, stderr=subprocess.STDOUT)

    def text(self, name: str) -> str:
        return (self.folder / f"{name}.log").read_text(errors="replace")

    def wait_for(self, name: str, pattern: str, timeout: float) -> re.Match | None:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            m = re.search(pattern, self.text(name))
            if m:
                return m
            time.sleep(0.2)
        return None

    def close(self) -> None:
        interrupt(self.procs.values())


@pytest.mark.slow
@pytest.mark.skipif(not BAG.exists(), reason="bundled demo bag missing")
def test_two_learners_share_iterations_one_drops_out_and_one_joins(fresh_ros_env, tmp_path):
    g = Procs(fresh_ros_env, tmp_path)
    try:
        for ns, seed in (("a", 0), ("b", 1)):
            g.start(f"sim_{ns}", "simulator", "-r", f"__ns:=/{ns}")
            g.start(f"learner_{ns}", "learner", "-r", f"__ns:=/{ns}", "-p", f"seed:={seed}", *SHARED_IRL)
        # tolerance 0 (touch within T_E steps exactly): the run keeps going for the whole test instead of matching
        g.start("coordinator", "coordinator", "-p", "learners:=2", "-p", "learner_timeout_s:=3.0",
                "-p", "max_iterations:=1000", "-p", "tolerance:=0.0")
        g.start("player", "expert_player", "-p", f"bag:={BAG}")
        assert g.wait_for("coordinator", r"iteration 2: .*\(2 learners: /a/learner, /b/learner\)", 120), \
            g.text("coordinator")[-3000:]
        g.procs["learner_b"].send_signal(signal.SIGKILL)  # b disappears mid-run
        dropped = g.wait_for("coordinator", r"iteration (\d+): no answer from /b/learner within learner_timeout_s", 60)
        assert dropped, g.text("coordinator")[-3000:]
        k = int(dropped.group(1))
        assert g.wait_for("coordinator", rf"iteration {k + 1}: ‖", 60)  # the run goes on with /a/learner alone
        g.start("sim_c", "simulator", "-r", "__ns:=/c")
        g.start("learner_c", "learner", "-r", "__ns:=/c", "-p", "seed:=2", *SHARED_IRL)
        joined = g.wait_for("coordinator", r"learner /c/learner joined at iteration (\d+)", 90)
        assert joined, g.text("coordinator")[-3000:]
        j = int(joined.group(1))
        assert g.wait_for("coordinator", rf"iteration {j + 1}: .*\(2 learners: /a/learner, /c/learner\)", 90), \
            g.text("coordinator")[-3000:]
        home = Path(fresh_ros_env["ROS_HOME"]) / "fuzzy_irl_ros" / "coordinator"
        history = json.loads((home / "checkpoint.json").read_text())["loop"]["history"]
        counted = [int(r["iteration"]) for r in history]
        assert counted == list(range(1, len(counted) + 1))  # every iteration counted once through it all
    finally:
        g.close()

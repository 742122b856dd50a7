"""``fuzzy-irl chaos``: the node graph under faults at random moments and inside an iteration.

The plan and the verdict are unit-tested without ROS in test_faults.py; here the command runs the real graph
(separate processes, its own loopback domain) for a short while, as a user runs it.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

EXE = str(Path(sys.prefix) / "bin" / "fuzzy-irl")

pytestmark = pytest.mark.ros


def _chaos(env, *argv, timeout=600):
    return subprocess.run([EXE, "chaos", *argv], env=env, capture_output=True, text=True, timeout=timeout)


@pytest.mark.slow
def test_a_short_chaos_run_holds_with_a_kill_inside_iteration_4(fresh_ros_env, tmp_path):
    """A few random faults (kill, freeze, late restart on any node) and the simulator killed 0.2 s after the request
    of iteration 4 was sent — inside the iteration, not on its boundary (a learner that did not restore its Q
    after a lockstep timeout diverged there: ‖Δμ‖ 1.3254 vs 1.5914, matched at 14 instead of 12). Every run
    must match at the undisturbed run's iteration with its ‖Δμ‖ in every iteration."""
    out = tmp_path / "chaos"
    got = _chaos(fresh_ros_env, "--seed", "1", "--duration-s", "40", "--task", "paper", "--fault-rate", "3",
                 "--fault", "simulator:kill@4+0.2", "--out", str(out))
    lines = got.stdout.strip().splitlines()
    assert got.returncode == 0, got.stdout[-3000:] + got.stderr[-3000:]
    assert lines[-1] == "chaos: every invariant held" and not got.stderr.strip(), got.stderr
    assert (out / "chaos_summary.txt").read_text().splitlines()[-1] == lines[-1]
    scripted = [s for s in lines if s.strip().startswith("scripted: kill simulator 0.2 s into iteration 4")]
    assert scripted and "inside it" in scripted[0], lines
    assert "  iterations lost: 0" in lines
    reference = json.loads((out / "reference.json").read_text())
    assert reference["settings"] == {"task": "paper", "seed": 1} and len(reference["history"]) >= 5
    runs = [s for s in lines if s.startswith("  run ") and ": matched at iteration" in s]
    assert runs and all(s.endswith(f"matched at iteration {len(reference['history'])}") for s in runs)
    faults = int(lines[[s.startswith("chaos: ") and " faults, " in s for s in lines].index(True)].split()[3])
    assert faults >= 2


@pytest.mark.parametrize("argv, message", [
    (["--duration-s", "0"], "--duration-s must be a positive number of seconds"),
    (["--fault-rate", "-1"], "--fault-rate must be >= 0"),
    (["--nodes", "simulator,navigator"], "--nodes: navigator; choose from"),
    (["--kinds", "reboot"], "--kinds: reboot; choose from"),
    (["--fault", "simulator:kill"], "--fault 'simulator:kill': expected NODE:KIND@ITERATION+SECONDS"),
])
def test_bad_options_are_refused_in_one_line(argv, message, ros_env, tmp_path):
    got = _chaos(ros_env, *argv, "--out", str(tmp_path / "c"), timeout=60)
    assert got.returncode == 2 and not got.stdout
    assert got.stderr.strip().splitlines() == [got.stderr.strip()] and message in got.stderr, got.stderr


def test_a_reference_of_other_settings_is_refused(ros_env, tmp_path):
    ref = tmp_path / "reference.json"
    ref.write_text(json.dumps({"settings": {"task": "goal", "seed": 9}, "history": [[1, 0.5]]}))
    got = _chaos(ros_env, "--task", "paper", "--seed", "1", "--reference", str(ref), "--out", str(tmp_path / "c"),
                 timeout=60)
    assert got.returncode == 2 and "--reference" in got.stderr and "made with" in got.stderr, got.stderr
    ref.write_text("{not json")
    got = _chaos(ros_env, "--reference", str(ref), "--out", str(tmp_path / "c"), timeout=60)
    assert got.returncode == 2 and got.stderr.startswith(f"error: --reference {ref}:"), got.stderr

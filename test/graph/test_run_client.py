"""``fuzzy-irl run`` as a user meets it: bad options are refused by the client with one line naming the option
(exit 2, nothing sent; before, ``--max-iterations -5`` and ``--gamma nan`` ran with the coordinator's parameters).
Ctrl-C against a coordinator: test/nodes/test_nodes_irl.py::test_ctrl_c_in_fuzzy_irl_run_cancels_the_run."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

EXE = str(Path(sys.prefix) / "bin" / "fuzzy-irl")


@pytest.mark.parametrize("argv, option", [
    (["--gamma", "1.5"], "--gamma: must be in [0.0, 1.0), got 1.5"),
    (["--gamma", "nan"], "--gamma: must be a finite number, got nan"),
    (["--gamma", "-0.5"], "--gamma: must be in [0.0, 1.0), got -0.5"),
    (["--max-iterations", "-5"], "--max-iterations: must be in [1, 1000000], got -5"),
    (["--max-iterations", "0"], "--max-iterations: must be in [1, 1000000], got 0"),
    (["--seed", "-3"], "--seed: must be in [0, 2147483647], got -3"),
    (["--timeout", "0"], "--timeout: must be a positive number of seconds, got 0.0"),
])
def test_a_bad_option_is_refused_in_one_line(argv, option, ros_env):
    out = subprocess.run([EXE, "run", *argv, "--wait", "1"], env=ros_env, capture_output=True, text=True, timeout=60)
    assert out.returncode == 2, out
    assert out.stderr.strip().splitlines() == [f"fuzzy-irl run: error: {option}"] and not out.stdout

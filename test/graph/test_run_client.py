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


class _Future:
    def __init__(self, result=None):
        self._result = result

    def done(self):
        return self._result is not None

    def result(self):
        return self._result


class _Handle:
    def __init__(self, accepted):
        self.accepted, self.stamp = accepted, None


def _client(answers):
    """A RunClient over a made-up action client whose send_goal answers come from ``answers`` (None: lost)."""
    import argparse

    from fuzzy_irl_ros_msgs.action import RunIrl
    from unique_identifier_msgs.msg import UUID

    from fuzzy_irl_ros.graph import run_client

    class Fake:
        sent = []

        def send_goal_async(self, goal, feedback_callback=None, goal_uuid=None):
            self.sent.append(bytes(goal_uuid.uuid))
            return _Future(answers[len(self.sent) - 1] if len(self.sent) <= len(answers) else None)

    class Spin:
        def spin_once(self, timeout_sec):
            pass

    c = object.__new__(run_client.RunClient)
    p = argparse.ArgumentParser()
    run_client.add_arguments(p)
    c.args, c.RunIrl, c.client, c.executor = p.parse_args([]), RunIrl, Fake(), Spin()
    c.goal_id, c.sent = UUID(uuid=list(range(16))), False
    return c


def test_a_goal_whose_answer_is_lost_is_sent_again_with_its_id(monkeypatch):
    pytest.importorskip("rclpy")
    from fuzzy_irl_ros.graph import run_client

    monkeypatch.setattr(run_client, "RETRY_S", 0.01)
    c = _client([None, _Handle(accepted=False)])  # the first answer lost; the repeat: "that goal id exists"
    handle = c.send_goal(timeout=5.0)
    assert handle is not None and handle.accepted and bytes(handle.goal_id.uuid) == bytes(range(16))
    assert c.client.sent == [bytes(range(16))] * 2 and c.sent  # the same goal id both times
    c = _client([_Handle(accepted=True)])
    assert c.send_goal(timeout=5.0).accepted and len(c.client.sent) == 1
    c = _client([])
    assert c.send_goal(timeout=0.1) is None  # no answer at all

"""Generated corruptions of a node's parameter file: the node either starts or exits 2 with one error line — never
a traceback, never a hang. ``params_file_problem`` (what run_node checks before rcl sees the file) returns a reason
or None for any bytes, without raising."""

from __future__ import annotations

import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from fuzz_support import Seen, corruptions, fuzz, odd_values
from fuzzy_irl_ros.nodes.params import params_file_problem

ROOT = Path(__file__).resolve().parents[2]
ORIGINAL = (ROOT / "config" / "coordinator.yaml").read_bytes()
SEEN = Seen()


@fuzz(500)
@given(data=corruptions(ORIGINAL))
def test_the_params_file_check_never_raises(tmp_path_factory, data):
    SEEN("check")
    path = tmp_path_factory.mktemp("p") / "coordinator.yaml"
    path.write_bytes(data)
    problem = params_file_problem(str(path))
    assert problem is None or (str(path) in problem and "\n" not in problem)


COORDINATOR = str(Path(sys.prefix) / "bin" / "coordinator")


@pytest.mark.ros
@pytest.mark.slow
@fuzz(12, deadline_s=60)
@given(data=st.data())
def test_a_node_starts_or_refuses_a_damaged_params_file_in_one_line(tmp_path_factory, fresh_ros_env, data):
    SEEN("node")
    path = tmp_path_factory.mktemp("p") / "coordinator.yaml"
    if data.draw(st.booleans()):
        path.write_bytes(data.draw(corruptions(ORIGINAL)))
    else:
        import yaml

        doc = yaml.safe_load(ORIGINAL)
        params = doc["coordinator"]["ros__parameters"]
        params[data.draw(st.sampled_from(sorted(params)))] = data.draw(odd_values)
        path.write_text(yaml.safe_dump(doc))
    # a node that starts is stopped with SIGINT once it is built (its first line after construction says what it
    # waits for; a fixed delay could land in its imports or construction on a loaded machine): the property is
    # about start-up, not about a signal during it
    proc = subprocess.Popen([COORDINATOR, "--ros-args", "--params-file", str(path)], env=fresh_ros_env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            cwd=tmp_path_factory.getbasetemp())
    lines = []
    reader = threading.Thread(target=lambda: lines.extend(proc.stdout), daemon=True)
    reader.start()
    end = time.monotonic() + 60
    while proc.poll() is None and time.monotonic() < end and not any("[coordinator]: method=" in ln for ln in lines):
        time.sleep(0.05)
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        proc.wait(30)
        reader.join(10)
        assert proc.returncode == 0, "".join(lines)[-2000:]
    reader.join(10)
    out = "".join(lines)
    assert "Traceback" not in out, out[-2000:]
    if proc.returncode != 0:
        errors = [ln for ln in out.splitlines() if "[ERROR]" in ln or ln.startswith("error:")]
        assert proc.returncode == 2 and len(errors) == 1, (proc.returncode, out[-2000:])


def test_counts():
    print(SEEN.report("check"), "|", SEEN.report("node"))

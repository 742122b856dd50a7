"""scripts/record_demo.sh records in the user's ROS domain when ROS_DOMAIN_ID is set (and draws a free one only
when it is not), and prints nothing but its own lines."""

from __future__ import annotations

import re
import subprocess
import threading
import time
from pathlib import Path

import pytest

pytestmark = [pytest.mark.ros, pytest.mark.slow]  # starts the simulator, recorder and expert (~15 s)

REPO = Path(__file__).resolve().parents[2]
SCRIPT = REPO / "scripts" / "record_demo.sh"
OWN_LINE = re.compile(r"^(record_demo\.sh: |  |bag )")


def _record(env, out: Path):
    return subprocess.Popen(["bash", str(SCRIPT), "lockstep", str(out), "1"], env=env, cwd=REPO,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _own_lines_only(stdout: str, stderr: str) -> None:
    assert stderr == "", stderr
    stray = [ln for ln in stdout.splitlines() if not OWN_LINE.match(ln)]
    assert not stray, stdout


def test_record_demo_uses_the_users_ros_domain(tmp_path, fresh_ros_env):
    """The nodes it starts are seen in the domain the user set: a listener there finds the simulator's poses."""
    import rclpy
    from rclpy.context import Context

    domain = int(fresh_ros_env["ROS_DOMAIN_ID"])
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain)
    node = rclpy.create_node("record_demo_watcher", context=ctx)
    seen, stop = threading.Event(), threading.Event()

    def watch():
        while not (seen.is_set() or stop.is_set()):
            if any(name == "/soccer/robot_pose" for name, _ in node.get_topic_names_and_types()):
                seen.set()
            time.sleep(0.1)

    watcher = threading.Thread(target=watch, daemon=True)
    watcher.start()
    proc = _record(fresh_ros_env, tmp_path / "bag")
    try:
        stdout, stderr = proc.communicate(timeout=180)
    finally:
        if proc.poll() is None:
            proc.kill()
        stop.set()
        watcher.join(5)
        node.destroy_node()
        rclpy.shutdown(context=ctx)
    assert proc.returncode == 0, stdout + stderr
    assert f"ROS_DOMAIN_ID={domain} from the environment" in stdout, stdout
    assert seen.is_set(), f"no /soccer/robot_pose in ROS domain {domain} while the script recorded"
    _own_lines_only(stdout, stderr)
    assert (tmp_path / "bag" / "metadata.yaml").is_file()


def test_record_demo_draws_a_domain_when_none_is_set(tmp_path, fresh_ros_env):
    env = {k: v for k, v in fresh_ros_env.items() if k != "ROS_DOMAIN_ID"}
    proc = _record(env, tmp_path / "bag")
    stdout, stderr = proc.communicate(timeout=180)
    assert proc.returncode == 0, stdout + stderr
    drawn = re.search(r"ROS_DOMAIN_ID=(\d+) drawn, reserved", stdout)
    assert drawn, stdout
    _own_lines_only(stdout, stderr)


def test_record_demo_refuses_a_bad_domain(tmp_path, fresh_ros_env):
    proc = subprocess.run(["bash", str(SCRIPT), "lockstep", str(tmp_path / "bag"), "1"],
                          env={**fresh_ros_env, "ROS_DOMAIN_ID": "fortytwo"}, cwd=REPO, capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == 1
    assert proc.stderr.strip().splitlines() == [
        "record_demo.sh: error: ROS_DOMAIN_ID must be an integer in 0..232, got 'fortytwo'"]
    assert not (tmp_path / "bag").exists()

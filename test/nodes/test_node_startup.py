"""What a user meets when a node starts (``nodes._node_main.run_node``): the network settings it uses, said in one
line and never changed; a misspelled parameter warned about, naming the closest declared one; a parameters file
that cannot be read, or ROS arguments rcl refuses, as one error line and exit 2.

Traffic stays on loopback: the nodes that talk run with LOCALHOST discovery (and static peers 127.0.0.1); the
one node started with SUBNET discovery only logs its settings, alone on a domain of its own, and is stopped.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.ros  # starts ROS 2 nodes or processes

ROOT = Path(__file__).resolve().parents[2]


def _exe(name: str) -> str:
    return str(Path(sys.prefix) / "bin" / name)


class _Node:
    """A node process with its output in a file (read while it runs)."""

    def __init__(self, args, env, log: Path):
        self.log = log
        self.fh = open(log, "w")
        self.p = subprocess.Popen([_exe("fuzzy-irl"), *args], env=env, stdout=self.fh, stderr=subprocess.STDOUT,
                                  cwd=log.parent)

    def text(self) -> str:
        return self.log.read_text()

    def wait_for(self, needle: str, timeout: float = 30.0) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if needle in self.text():
                return True
            if self.p.poll() is not None:
                return needle in self.text()
            time.sleep(0.1)
        return False

    def stop(self) -> int:
        if self.p.poll() is None:
            self.p.send_signal(signal.SIGINT)
            try:
                self.p.wait(15)
            except subprocess.TimeoutExpired:
                self.p.kill()
                self.p.wait(5)
        self.fh.close()
        return self.p.returncode


@pytest.fixture
def node(tmp_path):
    started = []

    def start(env, *args):
        n = _Node(list(args), env, tmp_path / f"node_{len(started)}.log")
        started.append(n)
        return n

    yield start
    for n in started:
        n.stop()


# ------------------------------------------------------------------ network settings
def test_a_node_keeps_subnet_discovery_and_static_peers_and_says_so(node, fresh_ros_env):
    """SUBNET and ROS_STATIC_PEERS reach rcl as the user set them (they used to become LOCALHOST and nothing).
    Alone on its own domain and stopped once it has said which settings it uses."""
    env = {**fresh_ros_env, "ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET", "ROS_STATIC_PEERS": "127.0.0.1"}
    n = node(env, "coordinator", "--ros-args", "-p", "autostart:=false")
    expected = (f"ROS network: discovery range SUBNET, static peers 127.0.0.1, domain id "
                f"{fresh_ros_env['ROS_DOMAIN_ID']}")
    assert n.wait_for(expected), n.text()
    assert n.wait_for("waiting for 3 demonstration episodes"), n.text()  # up: the settings were taken
    assert n.stop() == 0, n.text()
    assert sum("ROS network:" in line for line in n.text().splitlines()) == 1, n.text()


def test_nodes_with_static_peers_on_loopback_still_talk(node, fresh_ros_env, monkeypatch):
    """Two nodes of one domain, both with LOCALHOST discovery and static peers 127.0.0.1 (the multi-host layout
    as far as loopback allows): the coordinator's status reaches a node of this test."""
    import rclpy
    from fuzzy_irl_ros_msgs.msg import IrlStatus
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor

    from fuzzy_irl_ros.nodes import interfaces as ifc

    env = {**fresh_ros_env, "ROS_STATIC_PEERS": "127.0.0.1"}
    assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    for key, value in env.items():  # rcl reads them when this test's context starts
        monkeypatch.setenv(key, value)
    n = node(env, "coordinator", "--ros-args", "-p", "status_period_s:=0.2", "-p", "autostart:=false")
    assert n.wait_for("static peers 127.0.0.1, domain id"), n.text()
    ctx = Context()
    rclpy.init(context=ctx, domain_id=int(env["ROS_DOMAIN_ID"]))
    try:
        listener = rclpy.create_node("static_peer_listener", context=ctx)
        got = []
        listener.create_subscription(IrlStatus, ifc.STATUS, got.append, 10)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(listener)
        end = time.monotonic() + 30
        while time.monotonic() < end and not got:
            ex.spin_once(timeout_sec=0.1)
        ex.shutdown()
        listener.destroy_node()
    finally:
        rclpy.shutdown(context=ctx)
    assert got, "no /irl/status from the coordinator: " + n.text()


def test_the_run_client_keeps_the_network_settings_and_names_them_when_no_one_answers(fresh_ros_env, tmp_path):
    env = {**fresh_ros_env, "ROS_STATIC_PEERS": "127.0.0.1"}
    proc = subprocess.run([_exe("fuzzy-irl"), "run", "--wait", "1"], env=env, capture_output=True, text=True,
                          timeout=60, cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "no coordinator's /irl/run action server within 1 s" in lines[0], proc.stderr
    assert (f"discovery range LOCALHOST, static peers 127.0.0.1, domain id {env['ROS_DOMAIN_ID']}") in lines[0]


# ------------------------------------------------------------------ parameters at start-up
def test_a_misspelled_parameter_is_warned_about_and_the_node_runs_on(node, fresh_ros_env, tmp_path):
    params = tmp_path / "extra.yaml"
    params.write_text("coordinator:\n  ros__parameters:\n    max_iteratons: 5\n    demo_episodes: 2\n")
    n = node(fresh_ros_env, "coordinator", "--ros-args", "-p", "mehtod:=projection", "-p", "autostart:=false",
             "--params-file", str(params))
    assert n.wait_for("'max_iteratons'"), n.text()
    warnings = [ln for ln in n.text().splitlines() if "[WARN]" in ln]
    assert any("parameter 'mehtod' is not a parameter of node /coordinator" in ln and "'method'" in ln
               for ln in warnings), warnings
    assert any("parameter 'max_iteratons' is not a parameter of node /coordinator" in ln and "'max_iterations'" in ln
               for ln in warnings), warnings
    assert len(warnings) == 2, warnings  # declared ones (autostart, demo_episodes) are not warned about
    time.sleep(0.5)
    assert n.p.poll() is None, n.text()
    assert n.stop() == 0, n.text()


def _start_fails(env, tmp_path, *ros_args) -> tuple[int, list[str]]:
    proc = subprocess.run([_exe("fuzzy-irl"), "coordinator", "--ros-args", *ros_args], env=env, capture_output=True,
                          text=True, timeout=60, cwd=tmp_path)
    return proc.returncode, [ln for ln in (proc.stdout + proc.stderr).splitlines() if ln.strip()]


def test_a_missing_params_file_is_one_error_line_and_exit_2(fresh_ros_env, tmp_path):
    missing = tmp_path / "no_such.yaml"
    code, lines = _start_fails(fresh_ros_env, tmp_path, "--params-file", str(missing))
    assert code == 2, lines
    assert len(lines) == 1 and "[ERROR]" in lines[0] and str(missing) in lines[0], lines
    assert "No such file" in lines[0]


@pytest.mark.parametrize("text, says", [
    ("coordinator: [\n", "is not valid YAML (line 2)"),  # YAML syntax
    ("coordinator:\n  method: fuzzy\n", "Cannot have a value before ros__parameters"),  # rcl's structure rule
])
def test_a_params_file_rcl_cannot_read_is_one_error_line_and_exit_2(fresh_ros_env, tmp_path, text, says):
    bad = tmp_path / "bad.yaml"
    bad.write_text(text)
    code, lines = _start_fails(fresh_ros_env, tmp_path, "--params-file", str(bad))
    assert code == 2, lines
    assert len(lines) == 1 and str(bad) in lines[0] and says in lines[0], lines
    assert "/project/src" not in lines[0]  # rcl's source locations are dropped


def test_ros_arguments_rcl_refuses_are_one_error_line_and_exit_2(fresh_ros_env, tmp_path):
    code, lines = _start_fails(fresh_ros_env, tmp_path, "-p", "method")
    assert code == 2, lines
    assert len(lines) == 1 and "invalid ROS arguments" in lines[0] and "'-p method'" in lines[0], lines


# ------------------------------------------------------------------ in-process helpers
def test_network_summary_reports_the_environment_and_rcl_defaults():
    from fuzzy_irl_ros.rosenv import network_summary

    assert network_summary(7, {"ROS_AUTOMATIC_DISCOVERY_RANGE": "subnet", "ROS_STATIC_PEERS": "10.0.0.2; host.lan"}) \
        == "ROS network: discovery range SUBNET, static peers 10.0.0.2;host.lan, domain id 7"
    assert network_summary(None, {}) == ("ROS network: discovery range SUBNET (unset: the default), static peers "
                                         "none, domain id 0 (unset: the default)")
    assert network_summary(None, {"ROS_LOCALHOST_ONLY": "1", "ROS_DOMAIN_ID": "12"}) == (
        "ROS network: discovery range LOCALHOST (unset; ROS_LOCALHOST_ONLY=1, deprecated), static peers none, "
        "domain id 12")


def test_prepare_node_env_changes_only_the_ament_prefix(monkeypatch):
    from fuzzy_irl_ros import rosenv

    for key, value in {"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET", "ROS_STATIC_PEERS": "192.168.0.7",
                       "ROS_DOMAIN_ID": "42", "ROS_LOCALHOST_ONLY": "0", "AMENT_PREFIX_PATH": "/opt/ros/jazzy"}.items():
        monkeypatch.setenv(key, value)
    before = dict(os.environ)
    rosenv.prepare_node_env()
    changed = {k for k in set(before) | set(os.environ) if before.get(k) != os.environ.get(k)}
    assert changed == {"AMENT_PREFIX_PATH"}
    assert os.environ["AMENT_PREFIX_PATH"].split(os.pathsep) == [sys.prefix, "/opt/ros/jazzy"]
    assert not hasattr(rosenv, "ensure_loopback")


def test_params_files_are_read_from_the_ros_arguments_only():
    from fuzzy_irl_ros.nodes.params import params_files

    argv = ["node", "--params-file", "user.yaml", "--ros-args", "--params-file", "a.yaml", "-p", "x:=1",
            "--params-file", "b.yaml", "--", "--params-file", "c.yaml"]
    assert params_files(argv) == ["a.yaml", "b.yaml"]

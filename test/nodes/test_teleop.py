"""teleop driven through a pseudo-terminal: scripted episodes recorded with the recorder, μ_E computed by the
coordinator from that bag (and, slow, a run learning from it); key floods; the terminal restored on every exit.

Each test has a ROS domain of its own (``fresh_ros_env``). The simulator runs in real-time mode; the keys are
written to the pty's master side as a person's terminal would send them.
"""

from __future__ import annotations

import os
import pty
import re
import select
import signal
import subprocess
import termios
import time
from pathlib import Path

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")

from fuzzy_irl_ros_msgs.msg import FeatureExpectation, IrlStatus  # noqa: E402
from geometry_msgs.msg import PoseStamped  # noqa: E402
from rclpy.context import Context  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from std_msgs.msg import UInt32  # noqa: E402

from fuzzy_irl_ros.bagio import BagReader  # noqa: E402
from fuzzy_irl_ros.nodes import interfaces as ifc  # noqa: E402
from ros_support import FUZZY_IRL, ROOT, Procs, spin_until  # noqa: E402

pytestmark = pytest.mark.ros

#: three chosen starts, each with the ball straight ahead of the robot
STARTS = [-0.5, 0.0, 0.0, 0.0, 0.0,
          -0.4, 0.35, 0.0, 0.05, 0.35,
          -0.2, -0.4, 0.0, 0.25, -0.4]
RECORDED = ["/soccer/robot_pose", "/soccer/ball_pose", "/soccer/episode", "/soccer/episode_start",
            "/soccer/terminal", "/soccer/event", "/cmd_vel"]


class Teleop:
    """The teleop node on a pseudo-terminal: ``keys()`` types, ``output`` is what it printed."""

    def __init__(self, env: dict, *ros_args: str):
        self.master, self.slave = pty.openpty()
        self.attrs_before = termios.tcgetattr(self.slave)
        self.proc = subprocess.Popen([FUZZY_IRL, "teleop", "--ros-args", *ros_args], env=env, cwd=ROOT,
                                     stdin=self.slave, stdout=self.slave, stderr=self.slave, start_new_session=True)
        self.output = ""

    def pump(self, seconds: float = 0.0) -> str:
        end = time.monotonic() + seconds
        while True:
            r, _, _ = select.select([self.master], [], [], max(0.0, min(0.05, end - time.monotonic())))
            if r:
                try:
                    self.output += os.read(self.master, 65536).decode(errors="replace")
                except OSError:
                    break
            elif time.monotonic() >= end:
                break
        return self.output

    def wait_for(self, needle: str, timeout: float = 20.0, count: int = 1) -> None:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if self.pump(0.05).count(needle) >= count:
                return
            assert self.proc.poll() is None, f"teleop exited {self.proc.returncode}: {self.output[-3000:]}"
        raise AssertionError(f"teleop: no {needle!r} (x{count}) within {timeout} s:\n{self.output[-3000:]}")

    def keys(self, data: bytes, then: float = 0.0) -> None:
        os.write(self.master, data)
        self.pump(then)

    def raw_mode_now(self) -> bool:
        return not termios.tcgetattr(self.slave)[3] & termios.ICANON

    def close(self, sig=signal.SIGINT) -> int:
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
        try:
            self.proc.wait(15)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait(5)
        self.pump(0.2)
        return self.proc.returncode

    def restored(self) -> bool:
        return termios.tcgetattr(self.slave) == self.attrs_before

    def release(self) -> None:
        for fd in (self.master, self.slave):
            try:
                os.close(fd)
            except OSError:
                pass


class Listener:
    """This test's node: robot poses, the episode, and (later) the coordinator's μ_E and status."""

    def __init__(self, env: dict):
        self.ctx = Context()
        rclpy.init(context=self.ctx, domain_id=int(env["ROS_DOMAIN_ID"]))
        self.node = rclpy.create_node("teleop_test", context=self.ctx)
        self.ex = SingleThreadedExecutor(context=self.ctx)
        self.ex.add_node(self.node)
        self.robot, self.episodes, self.expert_mu, self.status = [], [], [], []
        n = self.node
        n.create_subscription(PoseStamped, ifc.ROBOT_POSE, lambda m: self.robot.append(
            (time.monotonic(), ifc.pose_xy_yaw(m), ifc.stamp_ns(m.header.stamp))), ifc.RELIABLE_STREAM)
        n.create_subscription(UInt32, ifc.EPISODE, lambda m: self.episodes.append(m.data), ifc.LATCHED)
        n.create_subscription(FeatureExpectation, ifc.EXPERT_MU, self.expert_mu.append, ifc.LATCHED)
        n.create_subscription(IrlStatus, ifc.STATUS, self.status.append, ifc.LATCHED)

    def spin(self, seconds: float, until=None) -> bool:
        return spin_until(self.ex, seconds, until)

    def close(self) -> None:
        self.ex.shutdown()
        self.node.destroy_node()
        self.ctx.try_shutdown()


def drive_episode(t: Teleop, key: bytes, episode_no: int, forward_keys: int = 6, seconds: float = 2.5) -> None:
    """Start an episode (``c``: next chosen start, ``n``: random), speed up, drive, end it."""
    t.keys(key)
    t.wait_for("; drive (h: help)", count=episode_no)
    t.keys(b"w" * forward_keys if forward_keys else b"", then=seconds)
    t.keys(b"e")
    t.wait_for("ended, kept", count=episode_no)


def record_demonstrations(env: dict, folder: Path, bag: Path) -> str:
    """Simulator (real time), teleop on a pty and the recorder: three chosen-start episodes driven at the ball and
    one random-start episode ended at once; the bag closed. Returns teleop's output."""
    procs = Procs(env, folder)
    t = None
    try:
        procs.start("simulator", "-p", "mode:=realtime")
        procs.wait_log("simulator", "control period")
        # the recorder before the drivers (README): it takes a topic's QoS from the publishers it sees
        procs.start("recorder", "-p", f"output:={bag}", "-p", "topics:=[" + ",".join(RECORDED) + "]")
        procs.wait_log("recorder", "subscribed /", count=len(RECORDED))  # (cmd_vel: the simulator subscribes)
        assert "subscribed /soccer/episode [std_msgs/msg/UInt32] reliable transient_local" in procs.text("recorder")
        t = Teleop(env, "-p", "starts:=[" + ",".join(map(str, STARTS)) + "]", "-p", "seed:=5")
        t.wait_for("keys:")
        assert t.raw_mode_now()
        for k in range(3):
            drive_episode(t, b"c", k + 1)
        drive_episode(t, b"n", 4, forward_keys=0, seconds=0.5)  # a look at a random start, no touch
        t.keys(b"q")
        assert t.proc.wait(15) == 0, t.output[-2000:]
        t.pump(0.2)
        assert t.restored(), "teleop left the terminal in raw mode"
        time.sleep(0.5)
        assert procs.stop("recorder") == 0
        return t.output
    finally:
        if t is not None:
            t.close()
            t.release()
        procs.close()


@pytest.mark.slow
def test_driven_episodes_recorded_and_the_coordinator_computes_mu_e(fresh_ros_env, tmp_path):
    bag = tmp_path / "teleop_demo"
    out = record_demonstrations(fresh_ros_env, tmp_path, bag)
    assert "4 episode(s) started" in out and "terminal restored" in out
    reader = BagReader(str(bag))
    topics = reader.topics()
    assert all(topics[t][1] > 0 for t in RECORDED if t != "/soccer/event"), topics
    ids = [m.msg.data for m in reader.read_messages("/soccer/episode")]
    assert ids == [0, 1, 2, 3, 4], ids  # the start-up episode 0 (latched), then the four driven ones
    cmds = [m.msg for m in reader.read_messages("/cmd_vel")]
    assert max(c.linear.x for c in cmds) == pytest.approx(0.3)

    # the coordinator learns the demonstrations from the bag like from any other
    procs = Procs(fresh_ros_env, tmp_path)
    lis = Listener(fresh_ros_env)
    try:
        procs.start("coordinator")
        procs.start("expert_player", "-p", f"bag:={bag}", "-p", "rate:=0.0")
        assert lis.spin(120.0, lambda: bool(lis.expert_mu)), procs.text("coordinator")[-3000:]
        mu_e = lis.expert_mu[-1]
        crd = procs.text("coordinator")
        print(re.findall(r"\]: (run \w+: μ_E .*)", crd)[0])
        print(re.findall(r"\]: (demonstrations recorded .*)", crd)[0])
        assert mu_e.episodes == 3 and len(mu_e.mu) == 180 and sum(mu_e.mu) > 0
        assert "μ_E from 3 demonstration episodes" in crd
        assert "demonstrations recorded at 50 Hz" in crd
        # T_E in control steps: the ball 0.25-0.41 m ahead of the robot's front at 0.3 m/s: about 1-2 s
        assert all(5 <= s <= 25 for s in mu_e.rollout_steps), list(mu_e.rollout_steps)
    finally:
        lis.close()
        procs.close()


@pytest.mark.slow
def test_a_run_learns_from_the_hand_driven_demonstrations(fresh_ros_env, tmp_path):
    bag = tmp_path / "teleop_demo"
    record_demonstrations(fresh_ros_env, tmp_path, bag)
    procs = Procs(fresh_ros_env, tmp_path)
    lis = Listener(fresh_ros_env)
    try:
        for name in ("simulator", "learner", "coordinator"):
            procs.start(name)
        procs.start("expert_player", "-p", f"bag:={bag}")
        t0 = time.monotonic()
        assert lis.spin(180.0, lambda: any(s.iteration >= 3 for s in lis.status) or
                        any(s.phase in ("matched", "failed") for s in lis.status)), procs.text("coordinator")[-3000:]
        lis.spin(60.0, lambda: any(s.phase in ("matched", "failed") for s in lis.status))
        last = lis.status[-1]
        seen = sorted({s.iteration for s in lis.status if s.iteration})
        print(f"run {last.run_id}: phase {last.phase} at iteration {last.iteration} after "
              f"{time.monotonic() - t0:.0f} s; ‖Δμ‖ per iteration: "
              + ", ".join(f"{s.delta_mu_norm:.3f}" for s in {s.iteration: s for s in lis.status if s.iteration}.values()))
        assert seen and seen[0] == 1  # at least one iteration answered and counted
        assert re.search(r"iteration 1: ‖Δμ‖", procs.text("coordinator"))
    finally:
        lis.close()
        procs.close()


@pytest.mark.slow
def test_a_key_flood_is_cut_with_one_warning_and_the_episode_goes_on(fresh_ros_env, tmp_path):
    procs = Procs(fresh_ros_env, tmp_path)
    lis = Listener(fresh_ros_env)
    t = None
    try:
        procs.start("simulator", "-p", "mode:=realtime")
        procs.wait_log("simulator", "control period")
        t = Teleop(fresh_ros_env, "-p", "starts:=[0.0,0.0,0.0,0.6,0.6]")
        t.wait_for("keys:")
        t.keys(b"c")
        t.wait_for("; drive (h: help)")
        assert lis.spin(10.0, lambda: lis.episodes and lis.episodes[-1] == 1)
        t0 = time.monotonic()
        t.keys(b"a" * 5000, then=1.5)  # a stuck key / a paste: turn left, 5000 times at once
        lis.spin(1.0)
        # the turn rate over the last second of sim time (the test's node spun only after the keys: arrival times
        # say nothing, the poses' stamps do)
        end_s = lis.robot[-1][2] * 1e-9
        turn = [(ns * 1e-9, p[2]) for _, p, ns in lis.robot if ns * 1e-9 >= end_s - 1.0]
        yaw = np.unwrap([y for _, y in turn])
        rate = (yaw[-1] - yaw[0]) / (turn[-1][0] - turn[0][0])
        print(f"turning at {rate:.2f} rad/s (sim time) after the flood (limit 4.0)")
        assert 3.0 <= rate <= 4.2
        assert t.output.count("key flood:") == 1 and t.output.count("speed limit reached") == 1
        t.keys(b" ")  # stop is never dropped
        t0 = time.monotonic()
        lis.spin(1.0)
        recent = [p[2] for tt, p, _ in lis.robot if tt > t0 + 0.5]
        assert max(recent) - min(recent) < 0.01, "the robot still turns after stop"
        assert lis.episodes[-1] == 1  # the episode goes on
        t.keys(b"e")
        t.wait_for("episode 1 ended, kept")
        assert t.close(signal.SIGTERM) == 0
        assert t.restored(), "SIGTERM left the terminal in raw mode"
    finally:
        if t is not None:
            t.close()
            t.release()
        lis.close()
        procs.close()


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_the_terminal_is_restored_on_signals_and_stdin_must_be_a_terminal(fresh_ros_env, sig):
    t = Teleop(fresh_ros_env)
    try:
        t.wait_for("keys:")
        assert t.raw_mode_now() and not t.restored()
        assert t.close(sig) == 0
        assert t.restored()
        assert "terminal restored" in t.output
    finally:
        t.release()
    out = subprocess.run([FUZZY_IRL, "teleop"], env=fresh_ros_env, stdin=subprocess.DEVNULL, capture_output=True,
                         text=True, timeout=60)
    # one error line; the start-up line naming the ROS network settings is INFO, not part of the error
    lines = [ln for ln in (out.stdout + out.stderr).splitlines() if ln.strip() and "ROS network:" not in ln]
    assert out.returncode == 2 and len(lines) == 1 and "standard input is not a terminal" in lines[0], out

"""simulator and expert nodes, run as real subprocesses (``.venv/bin/fuzzy-irl <node>``).

Loopback only: conftest sets ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST and a reserved
ROS_DOMAIN_ID in os.environ; every child gets that environment.
"""
from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")

from geometry_msgs.msg import PoseStamped  # noqa: E402
from rcl_interfaces.msg import Parameter as ParameterMsg  # noqa: E402
from rcl_interfaces.msg import ParameterType, ParameterValue  # noqa: E402
from rcl_interfaces.srv import SetParameters  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from std_msgs.msg import Bool, UInt8, UInt32  # noqa: E402
from visualization_msgs.msg import MarkerArray  # noqa: E402

from fuzzy_irl_ros.nodes import interfaces as ifc  # noqa: E402
from fuzzy_irl_ros.nodes.services import call_service, new_request_id  # noqa: E402
from fuzzy_irl_ros_msgs.srv import ResetWorld  # noqa: E402

pytestmark = pytest.mark.ros  # starts ROS 2 nodes or processes (DDS on loopback)

FUZZY_IRL = os.path.join(os.path.dirname(sys.executable), "fuzzy-irl")



def steady_period(wait, received: list, nominal: float, window_s: float = 1.0, tries: int = 4) -> float:
    """The median gap between arrivals (``received``: (monotonic time, message), appended while ``wait(seconds)``
    spins) in
    the first window of ``window_s`` free of a delivery stall. Delivery can hold messages back and hand them over
    in a burst (a descheduled test process on a loaded machine, a reliable repair); such a window says nothing
    about the publisher's period, so it is measured again. A stall: a gap over 2.5 nominal periods."""
    for _ in range(tries):
        k = len(received)
        wait(window_s)
        gaps = np.diff([t for t, _ in received[k + 1:]])  # (the first may have been in flight at the window's start)
        if len(gaps) >= 0.5 * window_s / nominal and gaps.max() < 2.5 * nominal:
            return float(np.median(gaps))
    raise AssertionError(f"every {window_s} s window had a delivery stall or too few messages; last gaps {gaps}")


def start(node: str, *ros_args: str, env=None) -> subprocess.Popen:
    env = dict(os.environ if env is None else env)
    assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    return subprocess.Popen([FUZZY_IRL, node, "--ros-args", *ros_args], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def stop(proc: subprocess.Popen, sig=signal.SIGINT, timeout=10.0) -> str:
    if proc.poll() is None:
        proc.send_signal(sig)
        try:
            proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=5)
    try:
        return proc.stdout.read() if proc.stdout else ""
    except ValueError:  # already read by communicate()
        return ""


class Client:
    """In-test rclpy node on a fresh context: lockstep client of the simulator."""

    def __init__(self, ctx, name="test_client"):
        self.node = rclpy.create_node(name, context=ctx)
        self.ex = SingleThreadedExecutor(context=ctx)
        self.ex.add_node(self.node)
        self.robot, self.ball, self.term, self.episode = [], [], [], []
        n = self.node
        n.create_subscription(PoseStamped, ifc.ROBOT_POSE, self.robot.append, ifc.RELIABLE_STREAM)
        n.create_subscription(PoseStamped, ifc.BALL_POSE, self.ball.append, ifc.RELIABLE_STREAM)
        n.create_subscription(Bool, ifc.TERMINAL, lambda m: self.term.append(m.data), ifc.RELIABLE_STREAM)
        n.create_subscription(UInt32, ifc.EPISODE, lambda m: self.episode.append(m.data), ifc.LATCHED)
        self.action = n.create_publisher(UInt8, ifc.ACTION, ifc.RELIABLE_STREAM)
        self.reset_cli = n.create_client(ResetWorld, ifc.RESET_SERVICE)

    def spin_until(self, pred, timeout=10.0):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline and not pred():
            self.ex.spin_once(timeout_sec=0.02)
        return pred()

    def wait_ready(self, timeout=20.0):
        assert self.spin_until(lambda: self.reset_cli.service_is_ready()
                               and self.action.get_subscription_count() > 0
                               and self.node.count_publishers(ifc.TERMINAL) > 0, timeout), "simulator not found"
        self.spin_until(lambda: False, 0.5)  # let both sides finish matching

    def reset(self, robot=None, ball=None, seed=None):
        req = ResetWorld.Request(request_id=new_request_id())  # a repeat (its answer lost) is not a second reset
        if seed is not None:
            req.randomize, req.seed = True, seed
        else:
            req.robot.x, req.robot.y, req.robot.theta = robot
            req.ball.x, req.ball.y = ball
        return call_service(self.reset_cli, req, timeout_s=20.0, spin=lambda t: self.spin_until(lambda: False, t))

    def counts(self):
        return len(self.robot), len(self.ball), len(self.term)

    def destroy(self):
        self.ex.shutdown()
        self.node.destroy_node()


@pytest.fixture(scope="module")
def lockstep_sim():
    proc = start("simulator", "-p", "mode:=lockstep", "-p", "marker_rate_hz:=5.0")
    try:
        yield proc
    finally:
        stop(proc)


def test_lockstep_actions_give_exactly_one_pose_pair_each(lockstep_sim, rclpy_context):
    c = Client(rclpy_context)
    try:
        c.wait_ready()
        assert lockstep_sim.poll() is None
        res = c.reset(robot=(-0.5, 0.0, 0.0), ball=(0.6, 0.6))
        assert res.success, res.message
        assert c.spin_until(lambda: c.counts() == (1, 1, 1))
        x0 = c.robot[0].pose.position.x
        # one at a time (the lockstep protocol): each action -> exactly one pair + terminal
        for k in range(1, 11):
            c.action.publish(UInt8(data=0))  # forward
            assert c.spin_until(lambda: c.counts() == (k + 1,) * 3), c.counts()
        # a burst of N actions -> exactly N more pairs, no more: the pair answering one more action (sent
        # after the burst) has the stamp of step 11 + N and arrives as the (12 + N)-th of each topic
        n = 25
        for _ in range(n):
            c.action.publish(UInt8(data=0))
        t0 = ifc.stamp_ns(c.robot[0].header.stamp)

        def sync(k):
            """Publish one more action; its pose pair must be the k-th of each topic, k - 1 periods after t0."""
            c.action.publish(UInt8(data=0))
            assert c.spin_until(lambda: min(c.counts()) >= k, 15.0), c.counts()
            assert c.counts() == (k,) * 3
            assert ifc.stamp_ns(c.robot[-1].header.stamp) == t0 + (k - 1) * 100_000_000

        sync(12 + n)
        for r, b in zip(c.robot, c.ball):
            assert r.header.stamp == b.header.stamp and r.header.frame_id == "field"
        stamps = [ifc.stamp_ns(r.header.stamp) for r in c.robot]
        assert all(b - a == 100_000_000 for a, b in zip(stamps, stamps[1:]))  # one control period each
        # forward along heading 0: x grows, y and yaw stay ~0
        x, y, yaw = ifc.pose_xy_yaw(c.robot[10])
        assert x - x0 > 0.3 and abs(y) < 0.01 and abs(math.sin(yaw)) < 0.02
        assert not any(c.term)
        # invalid action: ignored, nothing published (the next valid action's pair is the next one)
        c.action.publish(UInt8(data=9))
        sync(13 + n)
    finally:
        c.destroy()


def test_reset_service_randomized_and_goal_terminal(lockstep_sim, rclpy_context):
    c = Client(rclpy_context, "test_client_reset")
    try:
        c.wait_ready()
        a = c.reset(seed=7)
        assert a.success and "episode" in a.message
        assert c.spin_until(lambda: c.counts() == (1, 1, 1))
        b = c.reset(seed=7)
        assert c.spin_until(lambda: c.counts() == (2, 2, 2))
        assert a.message.split(":")[1] == b.message.split(":")[1]  # same seed, same start
        p0, p1 = c.robot
        assert ifc.pose_xy_yaw(p0) == pytest.approx(ifc.pose_xy_yaw(p1))
        assert ifc.stamp_ns(p1.header.stamp) > ifc.stamp_ns(p0.header.stamp)
        assert c.spin_until(lambda: len(c.episode) >= 1) and c.episode[-1] >= 2
        # robot right behind the ball in front of the goal: a few forward steps score
        c.reset(robot=(0.75, 0.0, 0.0), ball=(0.92, 0.0))
        k0 = c.counts()[2]
        for i in range(30):
            c.action.publish(UInt8(data=0))
            assert c.spin_until(lambda: c.counts()[2] == k0 + i + 1)
            if c.term[-1]:
                break
        assert c.term[-1], "no terminal after pushing the ball into the goal"
    finally:
        c.destroy()


def test_markers_published(lockstep_sim, rclpy_context):
    node = rclpy.create_node("test_markers", context=rclpy_context)
    ex = SingleThreadedExecutor(context=rclpy_context)
    ex.add_node(node)
    got = []
    node.create_subscription(MarkerArray, ifc.MARKERS, got.append, ifc.LATCHED)
    try:
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline and not got:
            ex.spin_once(timeout_sec=0.05)
        assert got
        types = {m.ns for m in got[0].markers}
        assert {"field", "goal", "robot", "ball"} <= types
        assert all(m.header.frame_id == "field" for m in got[0].markers)
    finally:
        ex.shutdown()
        node.destroy_node()


def test_runtime_invalid_parameter_rejected(lockstep_sim, rclpy_context):
    node = rclpy.create_node("test_params", context=rclpy_context)
    ex = SingleThreadedExecutor(context=rclpy_context)
    ex.add_node(node)
    cli = node.create_client(SetParameters, "/simulator/set_parameters")
    spin = lambda t: ex.spin_once(timeout_sec=t)  # noqa: E731
    try:
        def set_(name, ptype, **value):
            req = SetParameters.Request()
            req.parameters = [ParameterMsg(name=name, value=ParameterValue(type=ptype, **value))]
            return call_service(cli, req, timeout_s=20.0, spin=spin).results[0]

        bad = set_("rate_hz", ParameterType.PARAMETER_DOUBLE, double_value=-5.0)
        assert not bad.successful and "rate_hz" in bad.reason
        ro = set_("mode", ParameterType.PARAMETER_STRING, string_value="realtime")
        assert not ro.successful and ro.reason
        ok = set_("marker_rate_hz", ParameterType.PARAMETER_DOUBLE, double_value=4.0)
        assert ok.successful
        ro = set_("worlds", ParameterType.PARAMETER_INTEGER, integer_value=5)
        assert not ro.successful and ro.reason
        bad = set_("cmd_timeout_s", ParameterType.PARAMETER_DOUBLE, double_value=math.nan)
        assert not bad.successful and "cmd_timeout_s" in bad.reason
        # the specs are visible to ros2 param describe: range, read-only, when a change applies
        from rcl_interfaces.srv import DescribeParameters

        dcli = node.create_client(DescribeParameters, "/simulator/describe_parameters")
        described = call_service(dcli, DescribeParameters.Request(names=["rate_hz", "worlds", "batch_seed"]),
                                 timeout_s=20.0, spin=spin)
        rate, worlds, seed = described.descriptors
        assert rate.floating_point_range[0].from_value == 1.0 and not rate.read_only
        assert "take effect at once" in rate.additional_constraints
        assert worlds.read_only and worlds.integer_range[0].to_value == ifc.BATCH_MAX_WORLDS
        assert "configure" in seed.additional_constraints and not seed.read_only
    finally:
        ex.shutdown()
        node.destroy_node()


@pytest.mark.parametrize("args,needle", [
    (["-p", "rate_hz:=-5.0"], "rate_hz"),
    (["-p", "mode:=warp"], "mode"),
    (["-p", "physics_preset:=turbo"], "physics_preset"),
    (["-p", "worlds:=-1"], "worlds"),
    (["-p", "worlds:=257"], "worlds"),
    (["-p", "worlds:=two"], "worlds"),
])
def test_invalid_parameter_at_startup(args, needle):
    proc = start("simulator", *args)
    try:
        out, _ = proc.communicate(timeout=30)
    finally:
        stop(proc)
    assert proc.returncode != 0
    errors = [ln for ln in out.splitlines() if "[ERROR]" in ln]
    assert len(errors) == 1 and needle in errors[0], out
    assert "Traceback" not in out


@pytest.fixture
def own_domain(fresh_ros_env):
    """A domain of its own (the module's lockstep simulator lives in the session domain):
    (env for subprocesses, an rclpy Context in that domain)."""
    from rclpy.context import Context

    ctx = Context()
    rclpy.init(context=ctx, domain_id=int(fresh_ros_env["ROS_DOMAIN_ID"]))
    try:
        yield fresh_ros_env, ctx
    finally:
        rclpy.shutdown(context=ctx)


def test_realtime_rate_clock_and_cmd_vel(own_domain):
    from geometry_msgs.msg import Twist

    env, ctx = own_domain
    proc = start("simulator", "-p", "mode:=realtime", "-p", "rate_hz:=50.0", "-p", "marker_rate_hz:=0.0", env=env)
    node = rclpy.create_node("test_rt", context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    poses, clocks = [], []
    node.create_subscription(PoseStamped, ifc.ROBOT_POSE, lambda m: poses.append((time.monotonic(), m)),
                             ifc.RELIABLE_STREAM)
    node.create_subscription(Clock, ifc.CLOCK, clocks.append, 10)
    cmd = node.create_publisher(Twist, ifc.CMD_VEL, 10)
    try:
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline and len(poses) < 5:
            ex.spin_once(timeout_sec=0.05)
        assert poses, "no poses in realtime mode"
        poses.clear()
        t0 = time.monotonic()
        while time.monotonic() - t0 < 2.0:
            tw = Twist()
            tw.angular.z = 1.0
            cmd.publish(tw)
            ex.spin_once(timeout_sec=0.01)
        rate = len(poses) / (poses[-1][0] - poses[0][0]) if len(poses) > 1 else 0
        assert 35 <= rate <= 65, rate
        stamps = [ifc.stamp_ns(m.header.stamp) for _, m in poses]
        assert all(b - a == 20_000_000 for a, b in zip(stamps, stamps[1:]))  # 1/50 s of sim time per tick
        assert clocks and ifc.stamp_ns(clocks[-1].clock) >= stamps[0]
        yaws = [ifc.pose_xy_yaw(m)[2] for _, m in poses]
        assert abs(math.remainder(yaws[-1] - yaws[0], 2 * math.pi)) > 0.3  # turned under cmd_vel
    finally:
        ex.shutdown()
        node.destroy_node()
        out = stop(proc, signal.SIGTERM)
    assert proc.returncode == 0, out


def test_realtime_non_finite_cmd_vel_rejected(own_domain):
    """inf / NaN in /cmd_vel: one (throttled) warning, poses stay finite, the previous command stays in force."""
    from geometry_msgs.msg import Twist

    env, ctx = own_domain
    proc = start("simulator", "-p", "mode:=realtime", "-p", "rate_hz:=50.0", "-p", "marker_rate_hz:=0.0",
                 "-p", "cmd_timeout_s:=0.0", env=env)  # no timeout: the last accepted command stays in force
    node = rclpy.create_node("test_rt_nonfinite", context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    poses = []
    node.create_subscription(PoseStamped, ifc.ROBOT_POSE, poses.append, ifc.RELIABLE_STREAM)
    cmd = node.create_publisher(Twist, ifc.CMD_VEL, 10)

    def spin_for(seconds):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            ex.spin_once(timeout_sec=0.01)

    def yaw_rate(ps):  # rad per sim second over a stretch of poses
        yaws = [ifc.pose_xy_yaw(m)[2] for m in ps]
        turned = sum(math.remainder(b - a, 2 * math.pi) for a, b in zip(yaws, yaws[1:]))
        return turned / ((ifc.stamp_ns(ps[-1].header.stamp) - ifc.stamp_ns(ps[0].header.stamp)) * 1e-9)

    def twist(v, w):
        tw = Twist()
        tw.linear.x, tw.angular.z = v, w
        return tw

    try:
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline and (not poses or cmd.get_subscription_count() == 0):
            ex.spin_once(timeout_sec=0.05)
        assert poses, "no poses in realtime mode"
        spin_for(0.3)
        cmd.publish(twist(0.0, 1.0))  # anticlockwise
        spin_for(0.5)
        k = len(poses)
        for _ in range(10):
            cmd.publish(twist(math.inf, 0.0))
            cmd.publish(twist(0.0, math.nan))
            cmd.publish(twist(-math.inf, -math.inf))
            spin_for(0.05)
        spin_for(0.5)
        bad_stretch = poses[k:]
        cmd.publish(twist(0.0, -1.0))  # clockwise: once it shows, every bad message before it was processed
        assert poses and all(math.isfinite(v) for m in poses for v in ifc.pose_xy_yaw(m))
        assert len(bad_stretch) > 20 and yaw_rate(bad_stretch) > 0.5  # still turning anticlockwise
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline and not (len(poses) > k + 10 and yaw_rate(poses[-5:]) < -0.5):
            ex.spin_once(timeout_sec=0.02)
        assert yaw_rate(poses[-5:]) < -0.5
        assert all(math.isfinite(v) for m in poses for v in ifc.pose_xy_yaw(m))
    finally:
        ex.shutdown()
        node.destroy_node()
        out = stop(proc, signal.SIGTERM)
    assert proc.returncode == 0, out
    warnings = [ln for ln in out.splitlines() if "non-finite" in ln]
    assert len(warnings) == 1 and "[WARN]" in warnings[0] and ifc.CMD_VEL in warnings[0], out


def test_ticker_next_deadline_keeps_the_grid_and_skips_missed_ticks():
    from fuzzy_irl_ros.nodes.simulator import _next_deadline

    assert _next_deadline(1000, 20, 1005) == 1020  # on time: one period on (absolute deadlines, no drift)
    assert _next_deadline(1000, 20, 1019) == 1020
    assert _next_deadline(1000, 20, 1020) == 1020  # due right now
    assert _next_deadline(1000, 20, 1067) == 1080  # a stall over 2 periods: missed ticks skipped (rcl's rule),
    assert _next_deadline(1000, 20, 1060) == 1060  # the next boundary of the same grid


def test_realtime_ticker_period_resets_rate_change_and_sigint(own_domain):
    """The realtime ticker thread: ticks keep the period; resets during ticking (with markers at 10 Hz, which the
    ticker publishes too) are consistent (pose pairs share stamps, every stamp one period after the previous, the reset's pose
    pair has the requested poses and the episode_start stamp); a rate_hz change applies at once; SIGINT: exit 0
    quickly, no traceback."""
    from geometry_msgs.msg import Twist
    from std_msgs.msg import Header

    env, ctx = own_domain
    proc = start("simulator", "-p", "mode:=realtime", "-p", "rate_hz:=50.0", "-p", "marker_rate_hz:=10.0",
                 "-p", "cmd_timeout_s:=0.0", env=env)
    node = rclpy.create_node("test_rt_ticker", context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    robot, ball, starts, episodes, markers = [], [], [], [], []
    node.create_subscription(PoseStamped, ifc.ROBOT_POSE, lambda m: robot.append((time.monotonic(), m)),
                             ifc.RELIABLE_STREAM)
    node.create_subscription(PoseStamped, ifc.BALL_POSE, ball.append, ifc.RELIABLE_STREAM)
    node.create_subscription(Header, ifc.EPISODE_START, starts.append, ifc.LATCHED)
    node.create_subscription(UInt32, ifc.EPISODE, lambda m: episodes.append(m.data), ifc.LATCHED)
    node.create_subscription(MarkerArray, ifc.MARKERS, markers.append, ifc.LATCHED)
    cmd = node.create_publisher(Twist, ifc.CMD_VEL, 10)
    reset_cli = node.create_client(ResetWorld, ifc.RESET_SERVICE)
    param_cli = node.create_client(SetParameters, "/simulator/set_parameters")

    def spin_until(pred, timeout=10.0):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline and not pred():
            ex.spin_once(timeout_sec=0.01)
        return pred()

    def call(cli, req):
        if hasattr(req, "request_id"):
            req.request_id = new_request_id()
        return call_service(cli, req, timeout_s=20.0, spin=lambda t: ex.spin_once(timeout_sec=t))

    def wait(seconds):
        spin_until(lambda: False, seconds)

    def stamps(ms):
        return [ifc.stamp_ns(m.header.stamp) for m in ms]

    try:
        assert spin_until(lambda: len(robot) >= 5 and reset_cli.service_is_ready() and param_cli.service_is_ready()
                          and cmd.get_subscription_count() > 0, 20.0), "simulator not ready"
        tw = Twist()
        tw.linear.x, tw.angular.z = 0.2, 1.0
        cmd.publish(tw)  # moving between resets (cmd_timeout 0: in force until a reset clears it)
        k0 = len(robot)
        assert abs(steady_period(wait, robot, 0.020) - 0.020) < 0.003  # keeps the 20 ms period
        requested = []
        for k in range(5):
            req = ResetWorld.Request()
            req.robot.x, req.robot.y, req.robot.theta = -0.5, 0.1 * k, 0.5
            req.ball.x, req.ball.y = 0.3, -0.1 * k
            res = call(reset_cli, req)
            assert res.success, res.message
            requested.append(((-0.5, 0.1 * k, 0.5), (0.3, -0.1 * k)))
            cmd.publish(tw)
            spin_until(lambda: False, 0.1 + 0.03 * k)  # resets land at various phases of the ticks
        assert spin_until(lambda: episodes and episodes[-1] == 5 and len(starts) >= 6)
        spin_until(lambda: False, 0.3)
        assert len(markers) >= 5
        poses = [m for _, m in robot[k0:]]
        rs = stamps(poses)
        assert all(b - a == 20_000_000 for a, b in zip(rs, rs[1:]))  # a tick or a reset: one period each
        robot_at, ball_at = dict(zip(rs, poses)), {ifc.stamp_ns(m.header.stamp): m for m in ball}
        assert set(rs[:-3]) <= set(ball_at)  # pose pairs share their stamp (the last few may be in flight)
        for (rp, bp), h in zip(requested, starts[-5:]):
            s = ifc.stamp_ns(h.stamp)
            r, b = robot_at[s], ball_at[s]  # the reset's own pose pair: exactly the requested poses
            assert ifc.pose_xy_yaw(r) == pytest.approx(rp, abs=1e-9)
            assert (b.pose.position.x, b.pose.position.y) == pytest.approx(bp, abs=1e-9)
        # rate_hz at run time: 25 Hz, 40 ms of sim time per tick, at once
        req = SetParameters.Request()
        req.parameters = [ParameterMsg(name="rate_hz", value=ParameterValue(
            type=ParameterType.PARAMETER_DOUBLE, double_value=25.0))]
        assert call(param_cli, req).results[0].successful
        k1 = len(robot)
        assert abs(steady_period(wait, robot, 0.040) - 0.040) < 0.005
        late = robot[k1 + 2:]  # (skipping any 20 ms tick still in flight)
        ls = stamps([m for _, m in late])
        assert len(ls) > 10 and all(b - a == 40_000_000 for a, b in zip(ls, ls[1:]))
    finally:
        ex.shutdown()
        node.destroy_node()
        t0 = time.monotonic()
        out = stop(proc, signal.SIGINT)
        took = time.monotonic() - t0
    assert proc.returncode == 0, out
    assert "Traceback" not in out and "[ERROR]" not in out, out
    assert took < 5.0, took


def test_expert_lockstep_scores_and_exits(lockstep_sim):
    proc = start("expert", "-p", "episodes:=3", "-p", "seed:=100", "-p", "start_delay_s:=0.5")
    try:
        out, _ = proc.communicate(timeout=90)
    finally:
        stop(proc)
    assert proc.returncode == 0, out
    assert "3 episodes" in out
    goals = int(out.split("3 episodes,")[1].split("goals")[0])
    assert goals >= 2, out


@pytest.mark.slow
def test_expert_realtime_drives_episode(fresh_ros_env):
    env = fresh_ros_env  # not the session domain, where the lockstep simulator runs
    sim = start("simulator", "-p", "mode:=realtime", "-p", "marker_rate_hz:=0.0", env=env)
    try:
        proc = start("expert", "-p", "mode:=realtime", "-p", "episodes:=1", "-p", "seed:=3",
                     "-p", "start_delay_s:=0.5", "-p", "max_steps:=200", env=env)
        try:
            out, _ = proc.communicate(timeout=90)
        finally:
            stop(proc)
    finally:
        stop(sim)
    assert proc.returncode == 0, out
    assert "expert: 1 episodes" in out and "episode 1/1" in out, out


# ---------------------------------------------------------------- batched lockstep (/soccer/batch/*)
N_BATCH = 4


@pytest.fixture(scope="module")
def batch_sim(tmp_path_factory):
    """A simulator with the default worlds (0: no batch worlds until a client configures) in a domain of its own
    (its /soccer/* names would collide with lockstep_sim's), output to a file the tests read; a node spinning in
    a thread, a BatchClient of N_BATCH worlds on it and every batch state message as received."""
    import threading

    from rclpy.context import Context

    from fuzzy_irl_ros import rosenv
    from fuzzy_irl_ros.nodes.batch_client import BatchClient
    from fuzzy_irl_ros_msgs.msg import BatchState

    domain = rosenv.unique_domain_id(salt=4)
    env = rosenv.loopback_env(domain)
    log_path = tmp_path_factory.mktemp("batch_sim") / "simulator.log"
    log = open(log_path, "w")
    proc = subprocess.Popen([FUZZY_IRL, "simulator", "--ros-args", "-p", "marker_rate_hz:=0.0"],
                            env=env, stdout=log, stderr=subprocess.STDOUT, text=True)
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain)
    node = rclpy.create_node("test_batch", context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    spinner = threading.Thread(target=ex.spin, daemon=True)
    spinner.start()
    client = BatchClient(node, N_BATCH, timeout=10.0)
    seen = []  # every batch state message, as received
    node.create_subscription(BatchState, ifc.BATCH_STATE, seen.append, ifc.RELIABLE_STREAM)
    try:
        client.wait_for_simulator(timeout=30.0)
        yield client, proc, log_path, seen
    finally:
        ex.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=ctx)
        stop(proc)
        log.close()
        rosenv.release_domain_id(domain)


@pytest.fixture
def batch(batch_sim):
    """batch_sim with the client in a new session of N_BATCH worlds (fresh worlds, seq from 1)."""
    client, _, _, seen = batch_sim
    _settle(seen, client)  # the previous test's last answer is in (so tests can count from len(seen))
    assert client.configure() == N_BATCH
    return batch_sim


def _wait(pred, timeout=5.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and not pred():
        time.sleep(0.01)
    return pred()


def _settle(seen, client, timeout=5.0) -> int:
    """len(seen) once the answer to the client's last request has reached ``seen`` too (``seen`` is another
    subscription: it may lag the client's by a message or two)."""
    if client.session is not None and client.last_request is not None:
        last = (client.session, client.last_request)
        assert _wait(lambda: any((m.session, m.request) == last for m in reversed(seen)), timeout), "answer not seen"
    return len(seen)


def _answers_since(seen, n0, client, timeout=5.0):
    """(session, request) of the batch states of the client's session received since ``seen[n0]``, once the
    answer to the client's last request is among them (all come from the simulator's one writer, in order:
    anything published before that answer has arrived too). The simulator stamps every answer with its current
    session, so an answer to a rejected request would show here too; other sessions' answers are a previous
    test's, late."""
    last = (client.session, client.last_request)
    assert _wait(lambda: any((m.session, m.request) == last for m in seen[n0:]), timeout), "answer not seen"
    return [(m.session, m.request) for m in seen[n0:] if m.session == client.session]


def _foreign_session(*taken):
    import secrets

    s = 0
    while s == 0 or s in taken:
        s = secrets.randbits(64)
    return s


def _rejections(log_path, session, at_least=1):
    """The simulator's warnings rejecting requests of ``session``."""
    return _log_lines(log_path, "rejecting batch", at_least, also=f"of session {session:#018x} (")


def _log_lines(log_path, needle, at_least=1, timeout=5.0, also=""):
    """The simulator log's lines containing ``needle``, once there are ``at_least`` of them."""
    def lines():
        return [ln for ln in log_path.read_text().splitlines() if needle in ln and also in ln]
    _wait(lambda: len(lines()) >= at_least, timeout)
    return lines()


def test_batch_n_actions_one_state_message_n_rows(batch):
    client, proc, _, seen = batch
    assert proc.poll() is None
    n0 = len(seen)
    rows = client.hold()
    assert rows.shape == (N_BATCH, len(ifc.BATCH_STATE_FIELDS))
    assert (rows[:, ifc.B_SEQ] == 1).all() and (rows[:, ifc.B_EPISODE] == 0).all()  # new session, fresh worlds
    assert _answers_since(seen, n0, client) == [(client.session, 1)]
    msg = seen[n0]
    assert msg.worlds == N_BATCH and len(msg.rows) == N_BATCH * len(ifc.BATCH_STATE_FIELDS)
    # one message per batch, seq counting up with the request number, every row with the same seq
    for k in range(2, 7):
        rows = client.step([0, 1, 2, 3])
        assert client.last_request == k and (rows[:, ifc.B_SEQ] == k).all()
    # exactly one answer per request, nothing else
    assert _answers_since(seen, n0, client) == [(client.session, k) for k in range(1, 7)]


def test_batch_forward_moves_each_robot_along_its_heading(batch):
    client, _, _, _ = batch
    headings = [0.0, math.pi / 2, 2.5, 4.0]
    ball = (0.9, 0.7)  # far from every robot
    rows = client.reset({i: ((-0.2 + 0.1 * i, -0.1, th), ball) for i, th in enumerate(headings)})
    assert (rows[:, ifc.B_STEP] == 0).all() and (rows[:, ifc.B_TERMINAL] == 0).all()
    start = rows.copy()
    for _ in range(5):
        rows = client.step([0] * N_BATCH)
    assert (rows[:, ifc.B_STEP] == 5).all()
    for i, th in enumerate(headings):
        dx = rows[i, ifc.B_ROBOT_X] - start[i, ifc.B_ROBOT_X]
        dy = rows[i, ifc.B_ROBOT_Y] - start[i, ifc.B_ROBOT_Y]
        dist = math.hypot(dx, dy)
        assert dist > 0.1, (i, dist)
        assert dx * math.cos(th) + dy * math.sin(th) > 0.99 * dist  # along the heading, forwards
        assert abs(math.remainder(rows[i, ifc.B_ROBOT_THETA] - th, 2 * math.pi)) < 0.02
        assert rows[i, ifc.B_TOUCHED] == 0
    # backward on world 1 only, the others held: only world 1 moves (back towards its start)
    import numpy as np

    before = rows.copy()
    for _ in range(3):
        rows = client.step([ifc.BATCH_HOLD, 1, ifc.BATCH_HOLD, ifc.BATCH_HOLD])
    keep = [0, 2, 3]
    np.testing.assert_array_equal(rows[keep, :ifc.B_SEQ], before[keep, :ifc.B_SEQ])
    assert rows[1, ifc.B_ROBOT_Y] < before[1, ifc.B_ROBOT_Y] and rows[1, ifc.B_STEP] == 8


def test_batch_worlds_independent_resets(batch):
    import numpy as np

    from fuzzy_irl_ros.envs.soccer import SoccerConfig, SoccerWorld

    client, _, _, _ = batch
    for _ in range(3):
        client.step([0, 2, 3, 1])
    before = client.hold()
    # seeded reset of world 2: exactly SoccerWorld.reset(rng=default_rng(7)); others untouched
    rows = client.reset({2: 7})
    others = [0, 1, 3]
    np.testing.assert_array_equal(rows[others, :ifc.B_SEQ], before[others, :ifc.B_SEQ])
    ref = SoccerWorld(SoccerConfig.from_yaml())
    ref.reset(rng=np.random.default_rng(7))
    assert tuple(rows[2, ifc.B_ROBOT_X:ifc.B_BALL_Y + 1]) == pytest.approx(ref.robot_pose + ref.ball_position)
    assert rows[2, ifc.B_STEP] == 0 and rows[2, ifc.B_EPISODE] == before[2, ifc.B_EPISODE] + 1
    again = client.reset({2: 7})
    np.testing.assert_array_equal(again[2, :ifc.B_STEP], rows[2, :ifc.B_STEP])
    # code 255 in the batch: world 1 reset from its own RNG, not stepped; 0 and 3 step; 2 held
    before = again
    rows = client.step([0, ifc.BATCH_RESET_CODE, ifc.BATCH_HOLD, 0])
    assert rows[1, ifc.B_STEP] == 0 and rows[1, ifc.B_EPISODE] == before[1, ifc.B_EPISODE] + 1
    assert tuple(rows[1, :5]) != tuple(before[1, :5])
    np.testing.assert_array_equal(rows[2, :ifc.B_SEQ], before[2, :ifc.B_SEQ])
    assert (rows[[0, 3], ifc.B_STEP] == before[[0, 3], ifc.B_STEP] + 1).all()
    assert (rows[[0, 3], ifc.B_EPISODE] == before[[0, 3], ifc.B_EPISODE]).all()


def test_batch_goal_terminal_event_and_touch(batch):
    client, _, _, _ = batch
    rows = client.reset({0: ((0.75, 0.0, 0.0), (0.92, 0.0)), 3: ((-0.5, 0.0, math.pi), (0.5, 0.0))})
    assert rows[0, ifc.B_TERMINAL] == 0 and rows[0, ifc.B_TOUCHED] == 0
    for _ in range(30):
        rows = client.step([0, ifc.BATCH_HOLD, ifc.BATCH_HOLD, 0])
        if rows[0, ifc.B_TERMINAL]:
            break
    assert rows[0, ifc.B_TERMINAL] == 1 and rows[0, ifc.B_TOUCHED] == 1
    assert ifc.TERMINAL_REASONS[int(rows[0, ifc.B_EVENT]) - 1] == "goal"
    assert rows[3, ifc.B_TOUCHED] == 0 and rows[3, ifc.B_TERMINAL] == 0  # drove away from its ball
    rows = client.step([0, ifc.BATCH_HOLD, ifc.BATCH_HOLD, ifc.BATCH_HOLD])  # latched while it keeps stepping
    assert rows[0, ifc.B_TERMINAL] == 1 and ifc.TERMINAL_REASONS[int(rows[0, ifc.B_EVENT]) - 1] == "goal"
    rows = client.step([ifc.BATCH_RESET_CODE, ifc.BATCH_HOLD, ifc.BATCH_HOLD, ifc.BATCH_HOLD])
    assert rows[0, ifc.B_TERMINAL] == 0 and rows[0, ifc.B_EVENT] == 0 and rows[0, ifc.B_TOUCHED] == 0


def test_batch_invalid_requests_logged_and_ignored(batch):
    import array

    import numpy as np

    from fuzzy_irl_ros_msgs.msg import BatchAction, BatchReset

    client, proc, log_path, seen = batch
    before = client.hold()
    n0 = _settle(seen, client)
    s = client.session
    # malformed requests of the current session, sent from the client's own publishers (so they reach the
    # simulator before the legitimate requests that follow them on the same topic)
    client.pub_action.publish(BatchAction(session=s, request=0, codes=bytes([0, 0, 0])))  # wrong length
    client.pub_action.publish(BatchAction(session=s, request=0, codes=bytes([0, 7, 0, 0])))  # bad code
    client.pub_reset.publish(BatchReset(session=s, request=0, rows=array.array("d", [9, 0, 0, 0, 0, 0, -1])))
    rows = client.hold()  # after both bad actions
    # nothing changed, no seq used up: the next request is answered by seq + 1
    np.testing.assert_array_equal(rows[:, :ifc.B_SEQ], before[:, :ifc.B_SEQ])
    assert (rows[:, ifc.B_SEQ] == before[0, ifc.B_SEQ] + 1).all()
    rows = client.reset({3: 11})  # after the bad reset
    np.testing.assert_array_equal(rows[:3, :ifc.B_SEQ], before[:3, :ifc.B_SEQ])
    assert (rows[:, ifc.B_SEQ] == before[0, ifc.B_SEQ] + 2).all()
    # no answer to any of the bad ones: only the two legitimate answers arrived
    assert _answers_since(seen, n0, client) == [(s, client.last_request - 1), (s, client.last_request)]
    assert proc.poll() is None
    # the client helper refuses them before they reach the wire
    with pytest.raises(ValueError):
        client.step([0, 0, 0])
    with pytest.raises(ValueError):
        client.step([0, 7, 0, 0])
    with pytest.raises(ValueError):
        client.reset({9: 1})
    assert _log_lines(log_path, "ignoring batch action: 3 codes for 4 worlds")
    assert _log_lines(log_path, "ignoring batch action: invalid code(s) [7]")
    assert _log_lines(log_path, "ignoring batch reset: world 9.0 not an index in 0..3")
    assert "Traceback" not in log_path.read_text()


def test_batch_foreign_session_rejected_once(batch):
    """Requests of another session (here from the client's own publishers, so the legitimate requests that follow
    them on the same topic prove they were processed) change nothing, get no answer and one warning."""
    import array

    import numpy as np

    from fuzzy_irl_ros_msgs.msg import BatchAction, BatchReset

    client, proc, log_path, seen = batch
    before = client.hold()
    n0 = _settle(seen, client)
    foreign = _foreign_session(client.session)
    for codes in ([0, 0, 0, 0], [1, 2, 3, 0], [ifc.BATCH_RESET_CODE] * N_BATCH):  # all valid for 4 worlds
        client.pub_action.publish(BatchAction(session=foreign, request=client.last_request + 1, codes=bytes(codes)))
    client.pub_reset.publish(BatchReset(session=foreign, request=1, rows=array.array("d", [1, 0, 0, 0, 0, 0, 5])))
    rows = client.hold()
    np.testing.assert_array_equal(rows[:, :ifc.B_SEQ], before[:, :ifc.B_SEQ])  # no world moved
    assert (rows[:, ifc.B_SEQ] == before[0, ifc.B_SEQ] + 1).all()
    rows = client.reset({0: ((-0.5, 0.0, 0.0), (0.0, 0.0))})  # after the foreign reset of world 1
    np.testing.assert_array_equal(rows[1:, :ifc.B_SEQ], before[1:, :ifc.B_SEQ])
    assert rows[0, ifc.B_EPISODE] == before[0, ifc.B_EPISODE] + 1
    s = client.session
    assert _answers_since(seen, n0, client) == [(s, client.last_request - 1), (s, client.last_request)]
    warned = _rejections(log_path, foreign)
    assert len(warned) == 1 and "[WARN]" in warned[0], warned  # (action or reset: whichever came first)
    assert proc.poll() is None


def test_batch_configure_negotiates_worlds_and_ends_old_session(batch):
    import numpy as np

    from fuzzy_irl_ros.envs.soccer import SoccerConfig, SoccerWorld
    from fuzzy_irl_ros.nodes.batch_client import BatchClient, BatchNotConfigured, BatchTimeout
    from fuzzy_irl_ros_msgs.msg import BatchAction

    client4, proc, log_path, seen = batch
    node = client4.node
    made = []

    def new_client(n, timeout=10.0):
        c = BatchClient(node, n, timeout=timeout)
        made.append(c)
        c.wait_for_simulator(timeout=20.0)
        return c

    try:
        c8 = new_client(8, timeout=1.0)
        assert c8.session is None
        with pytest.raises(BatchNotConfigured):
            c8.hold()
        assert c8.configure(timeout=10.0) == 8 and c8.n == 8 and c8.session not in (None, 0, client4.session)
        rows = c8.hold()
        assert rows.shape == (8, len(ifc.BATCH_STATE_FIELDS)) and (rows[:, ifc.B_SEQ] == 1).all()
        # every world freshly reset once from its own stream default_rng([batch_seed, i])
        ref = SoccerWorld(SoccerConfig.from_yaml())
        for i in range(8):
            ref.reset(rng=np.random.default_rng([0, i]))
            assert tuple(rows[i, :ifc.B_BALL_Y + 1]) == pytest.approx(ref.robot_pose + ref.ball_position)
        assert (rows[:, ifc.B_EPISODE] == 0).all() and (rows[:, ifc.B_STEP] == 0).all()
        # a later client asks for 3: granted 3, a new session; c8's session is over
        c3 = new_client(3)
        assert c3.configure() == 3 and c3.session != c8.session
        before = c3.hold()
        assert before.shape == (3, len(ifc.BATCH_STATE_FIELDS))
        np.testing.assert_array_equal(before[:, :ifc.B_SEQ], rows[:3, :ifc.B_SEQ])  # same streams, same starts
        n0 = _settle(seen, c3)
        old = c8.session
        for _ in range(2):  # valid for 3 worlds, but of the old session (sent before c3's next request)
            c3.pub_action.publish(BatchAction(session=old, request=2, codes=bytes([0, 0, 0])))
        after = c3.hold()
        np.testing.assert_array_equal(after[:, :ifc.B_SEQ], before[:, :ifc.B_SEQ])
        assert _answers_since(seen, n0, c3) == [(c3.session, c3.last_request)]
        warned = _rejections(log_path, old)
        assert len(warned) == 1 and "[WARN]" in warned[0], warned
        # the stale client gets no answer; it is reusable: configure starts a new session (here of 5 worlds)
        with pytest.raises(BatchTimeout):
            c8.step([0] * 8)
        assert c8.configure(timeout=10.0, worlds=5) == 5 and c8.n == 5 and c8.session != old
        rows = c8.step([0] * 5)
        assert rows.shape == (5, len(ifc.BATCH_STATE_FIELDS)) and (rows[:, ifc.B_STEP] == 1).all()
        assert c8.configure(timeout=10.0) == 5  # the last count asked for
        assert len(_rejections(log_path, old)) == 1  # still only the one warning for that session
    finally:
        for c in made:
            node.destroy_publisher(c.pub_action)
            node.destroy_publisher(c.pub_reset)
            node.destroy_subscription(c.sub_state)
            node.destroy_client(c.cli_configure)
    assert proc.poll() is None


def test_batch_configure_refuses_bad_world_counts(batch):
    from fuzzy_irl_ros_msgs.srv import ConfigureBatch

    client, _, _, _ = batch
    node = client.node
    before = client.hold()
    cli = node.create_client(ConfigureBatch, ifc.BATCH_CONFIGURE)
    try:
        for n in (0, ifc.BATCH_MAX_WORLDS + 1):
            res = call_service(cli, ConfigureBatch.Request(worlds=n), timeout_s=20.0)
            assert not res.success and res.session == 0 and "worlds must be in 1..256" in res.message, res
    finally:
        node.destroy_client(cli)
    rows = client.hold()  # the session goes on, nothing changed
    assert (rows[:, :ifc.B_SEQ] == before[:, :ifc.B_SEQ]).all()
    with pytest.raises(ValueError):
        type(client)(node, 0)
    with pytest.raises(ValueError):
        client.configure(worlds=ifc.BATCH_MAX_WORLDS + 1)  # refused before the call: the session goes on
    assert client.hold().shape == (N_BATCH, len(ifc.BATCH_STATE_FIELDS))


@pytest.mark.parametrize("n_worlds", [1, N_BATCH])
def test_lockstep_training_is_the_in_process_training(batch_sim, n_worlds):
    """Q-learning over DDS (nodes.lockstep.LockstepWorlds on the batched lockstep) gives exactly the Q of the same
    loop on in-process pymunk worlds (tasks.soccer.PymunkWorlds) for a seed and world count: the transport changes
    nothing. With one world that is the plain sequential loop; the greedy rollouts agree too."""
    client, _, _, _ = batch_sim
    assert client.configure(worlds=n_worlds) == n_worlds
    try:
        (q_dds, s_dds, e_dds), (q_local, s_local, e_local) = _train_over_dds_and_in_process(client, n_worlds)
    finally:
        client.configure(worlds=N_BATCH)  # the module's other tests expect N_BATCH worlds
    assert s_dds.steps == s_local.steps > 0 and s_dds.absorbed == s_local.absorbed
    assert np.array_equal(q_dds, q_local)
    assert np.array_equal(e_dds.mu, e_local.mu) and e_dds.touch_steps == e_local.touch_steps


def _train_over_dds_and_in_process(client, n_worlds):
    from fuzzy_irl_ros.engine.qlearning import QLearningConfig
    from fuzzy_irl_ros.envs.soccer import SoccerConfig
    from fuzzy_irl_ros.nodes.lockstep import LockstepWorlds
    from fuzzy_irl_ros.tasks.soccer import (PymunkWorlds, SoccerSettings, SoccerTask, evaluate_policy, learn_policy,
                                            soccer_agent, soccer_grid)

    config = SoccerConfig()
    starts = [((-0.5, 0.1, 0.3), (0.1, 0.0)), ((0.4, -0.3, 2.0), (0.0, 0.2)), ((-0.2, 0.5, 4.0), (0.3, 0.4))]
    task = SoccerTask(config, SoccerSettings(), starts, [], [20, 20, 20], soccer_grid(config))
    omega = np.random.default_rng(7).normal(size=180)
    cfg = QLearningConfig(alpha=0.7, gamma=0.9, epsilon=0.1)
    results = []
    for worlds in (LockstepWorlds(client), PymunkWorlds(config, n_worlds)):
        agent = soccer_agent(task, cfg, fuzzy=True, seed=5)
        stats = learn_policy(agent, worlds, task, omega, rounds=6, max_steps=25)
        results.append((agent.q.copy(), stats, evaluate_policy(agent, worlds, task)))
    return results

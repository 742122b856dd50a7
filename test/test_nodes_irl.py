"""learner / coordinator nodes as subprocesses of the real entry points (.venv/bin/fuzzy-irl)."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

EXE = str(Path(sys.prefix) / "bin" / "fuzzy-irl")


class Proc:
    def __init__(self, name, args, env, log):
        self.log = log
        self.f = open(log, "w")
        self.p = subprocess.Popen([EXE, name, "--ros-args", *args], env=env, stdout=self.f, stderr=subprocess.STDOUT)

    def text(self):
        self.f.flush()
        return Path(self.log).read_text()

    def stop(self, sig=signal.SIGINT):
        if self.p.poll() is None:
            self.p.send_signal(sig)
            try:
                self.p.wait(10)
            except subprocess.TimeoutExpired:
                self.p.kill()
                self.p.wait(5)
        self.f.close()


@pytest.fixture
def graph(fresh_ros_env, tmp_path, monkeypatch):
    import rclpy
    from rclpy.context import Context

    for key, value in fresh_ros_env.items():  # the in-test node joins the same domain (restored after)
        monkeypatch.setenv(key, value)
    ctx = Context()
    rclpy.init(context=ctx, domain_id=int(fresh_ros_env["ROS_DOMAIN_ID"]))
    procs = []

    def start(name, *args):
        p = Proc(name, list(args), fresh_ros_env, tmp_path / f"{name}_{len(procs)}.log")
        procs.append(p)
        return p

    node = rclpy.create_node("irl_test", context=ctx)
    from rclpy.executors import SingleThreadedExecutor

    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)

    def spin_until(cond, timeout):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            ex.spin_once(timeout_sec=0.1)
            if cond():
                return True
        return False

    try:
        yield start, node, spin_until, tmp_path
    finally:
        for p in procs:
            p.stop()
        ex.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=ctx)


FAKE_TOUCH = 10  # _feed_demos: the ball starts moving at step 10 (the expert's first touch)


def _feed_demos(node, spin_until, episodes=2, steps=15):
    """Publish fake demonstration episodes on /demo/... (robot drives at a ball, pushes it from step 10)."""
    from geometry_msgs.msg import PoseStamped
    from std_msgs.msg import Header, UInt32

    from fuzzy_irl_ros.nodes import interfaces as ifc
    from builtin_interfaces.msg import Time

    q = ifc.RELIABLE_STREAM
    pr = node.create_publisher(PoseStamped, "/demo/soccer/robot_pose", q)
    pb = node.create_publisher(PoseStamped, "/demo/soccer/ball_pose", q)
    pe = node.create_publisher(UInt32, "/demo/soccer/episode", ifc.LATCHED)
    ps = node.create_publisher(Header, "/demo/soccer/episode_start", ifc.LATCHED)
    assert spin_until(lambda: pr.get_subscription_count() > 0 and pb.get_subscription_count() > 0, 20)
    ns = 0
    for e in range(episodes):
        ns += 100_000_000
        h = Header()
        h.stamp = ifc.time_msg(Time, ns)
        ps.publish(h)
        pe.publish(UInt32(data=e + 1))
        spin_until(lambda: False, 0.05)
        for t in range(steps):
            if t:
                ns += 100_000_000
            stamp = ifc.time_msg(Time, ns)
            pr.publish(ifc.pose_stamped(PoseStamped, stamp, -0.6 + 0.03 * t, 0.1 * e, 0.0))
            pb.publish(ifc.pose_stamped(PoseStamped, stamp, 0.02 * max(0, t - FAKE_TOUCH + 1), 0.0))
        spin_until(lambda: False, 0.05)


def _status_sub(node):
    from fuzzy_irl_ros_msgs.msg import IrlStatus

    from fuzzy_irl_ros.nodes import interfaces as ifc

    got = []
    node.create_subscription(IrlStatus, ifc.STATUS, got.append, ifc.LATCHED)
    return got


def _mu_pub(node):
    from fuzzy_irl_ros_msgs.msg import FeatureExpectation

    from fuzzy_irl_ros.nodes import interfaces as ifc

    return node.create_publisher(FeatureExpectation, ifc.LEARNER_MU, ifc.LATCHED)


def _mu(iteration, values, matched=False):
    from fuzzy_irl_ros_msgs.msg import FeatureExpectation

    m = FeatureExpectation()
    m.source = "learner"
    m.iteration = iteration
    m.mu = [float(v) for v in values]
    m.matched = matched
    return m


def test_coordinator_waits_for_demonstrations(graph):
    start, node, spin_until, _ = graph
    c = start("coordinator", "-p", "demo_episodes:=3", "-p", "status_period_s:=0.2")
    got = _status_sub(node)
    assert spin_until(lambda: len(got) >= 3, 30), c.text()
    assert all(m.phase == "waiting_for_demonstrations" for m in got)
    assert c.p.poll() is None
    assert "waiting for" in c.text()


def test_invalid_parameters_rejected_with_reason(graph):
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter

    start, node, spin_until, _ = graph
    c = start("coordinator")
    lrn = start("learner")
    results = {}
    for target, params in (("coordinator", [Parameter("demo_episodes", value=0)]),
                           ("coordinator", [Parameter("reward_weights", value=[1.0] * 180)]),
                           ("learner", [Parameter("alpha", value=1.5)]),
                           ("learner", [Parameter("gamma", value=1.0)]),
                           ("learner", [Parameter("tolerance", value=-0.5)]),
                           ("learner", [Parameter("front_bins", value=-1)]),
                           ("learner", [Parameter("epsilon", value=0.2)])):
        cli = node.create_client(SetParameters, f"/{target}/set_parameters")
        assert spin_until(lambda: cli.service_is_ready(), 20)
        fut = cli.call_async(SetParameters.Request(parameters=[p.to_parameter_msg() for p in params]))
        assert spin_until(fut.done, 10)
        results[(target, params[0].name)] = fut.result().results[0]
    for key, r in results.items():
        if key == ("learner", "epsilon"):
            assert r.successful, r.reason
        else:
            assert not r.successful and r.reason, key
    assert "cannot be set" in results[("coordinator", "reward_weights")].reason
    assert c.p.poll() is None and lrn.p.poll() is None


def test_bad_omega_rejected_by_learner(graph):
    from std_msgs.msg import Float64MultiArray

    from fuzzy_irl_ros.nodes import interfaces as ifc

    start, node, spin_until, _ = graph
    lrn = start("learner")
    pub = node.create_publisher(Float64MultiArray, ifc.REWARD_WEIGHTS, ifc.LATCHED)
    assert spin_until(lambda: pub.get_subscription_count() > 0, 20)
    pub.publish(Float64MultiArray(data=[0.0] * 179))
    assert spin_until(lambda: "rejected reward weights" in lrn.text(), 10)
    bad = [0.0] * 180
    bad[3] = math.nan
    pub.publish(Float64MultiArray(data=bad))
    assert spin_until(lambda: lrn.text().count("rejected reward weights") >= 2, 10)
    bad[3] = math.inf
    pub.publish(Float64MultiArray(data=bad))
    assert spin_until(lambda: lrn.text().count("rejected reward weights") >= 3, 10)
    assert "accepted" not in lrn.text()
    # malformed demo starts are rejected; a valid ω without demo starts waits for them
    starts = node.create_publisher(Float64MultiArray, ifc.DEMO_STARTS, ifc.LATCHED)
    assert spin_until(lambda: starts.get_subscription_count() > 0, 20)
    starts.publish(Float64MultiArray(data=[0.0] * 5))
    assert spin_until(lambda: "rejected demonstration starts" in lrn.text(), 10), lrn.text()
    starts.publish(Float64MultiArray(data=[-0.5, 0.0, 0.0, 0.0, 0.0, 0.5]))  # T_E not a positive integer
    assert spin_until(lambda: lrn.text().count("rejected demonstration starts") >= 2, 10), lrn.text()
    pub.publish(Float64MultiArray(data=[0.0] * 180))
    assert spin_until(lambda: "ω received; waiting for the demonstration starts" in lrn.text(), 10), lrn.text()
    assert "iteration 1" not in lrn.text()
    assert lrn.p.poll() is None


def test_omega_plain_subscribers_parameter_events_bad_mu_and_resume(graph):
    """IRL starts from fed demos; ω reaches plain subscribers (also late ones) and
    /parameter_events; bad μ is rejected; SIGKILL + restart resumes at iteration k."""
    from rcl_interfaces.msg import ParameterEvent
    from std_msgs.msg import Float64MultiArray

    from fuzzy_irl_ros.nodes import interfaces as ifc

    start, node, spin_until, tmp = graph
    ckpt = tmp / "ckpt.json"
    args = ("-p", "demo_episodes:=2", "-p", "demo_idle_s:=0.5", "-p", "status_period_s:=0.3",
            "-p", f"checkpoint:={ckpt}", "-p", "method:=fuzzy")
    c = start("coordinator", *args)
    status = _status_sub(node)
    omegas, events = [], []
    node.create_subscription(Float64MultiArray, ifc.REWARD_WEIGHTS, omegas.append, ifc.LATCHED)
    node.create_subscription(ParameterEvent, "/parameter_events",
                             lambda m: events.append(m) if m.node == "/coordinator" else None, 100)
    _feed_demos(node, spin_until)
    assert spin_until(lambda: status and status[-1].phase == "learning", 30), c.text()
    assert spin_until(lambda: omegas, 10)
    demo_starts = []
    node.create_subscription(Float64MultiArray, ifc.DEMO_STARTS, demo_starts.append, ifc.LATCHED)
    assert spin_until(lambda: demo_starts, 10), c.text()
    ds = demo_starts[-1]
    assert [(d.label, d.size) for d in ds.layout.dim] == [("start", 2), ("value", 6)]
    assert list(ds.data) == pytest.approx([-0.6, 0.0, 0.0, 0.0, 0.0, FAKE_TOUCH, -0.6, 0.1, 0.0, 0.0, 0.0, FAKE_TOUCH])
    assert "first touch (steps [10, 10]" in c.text()
    w = omegas[-1]
    assert len(w.data) == 180 and [d.label for d in w.layout.dim] == ["angle", "distance"]
    assert [d.size for d in w.layout.dim] == [18, 10]

    pub = _mu_pub(node)
    assert spin_until(lambda: pub.get_subscription_count() > 0, 10)
    pub.publish(_mu(1, [0.0] * 10))
    assert spin_until(lambda: "rejected learner feature expectations" in c.text(), 10), c.text()
    nan = [0.1] * 180
    nan[0] = math.nan
    pub.publish(_mu(1, nan))
    assert spin_until(lambda: c.text().count("rejected learner feature expectations") >= 2, 10), c.text()
    spin_until(lambda: False, 0.7)
    assert status[-1].iteration == 0

    mus = [[0.05 * ((k + i) % 7) for k in range(180)] for i in range(4)]
    for it in (1, 2):
        n0 = len(omegas)
        pub.publish(_mu(it, mus[it]))
        assert spin_until(lambda: status[-1].iteration == it and len(omegas) > n0, 15), c.text()
    omega_2 = list(omegas[-1].data)
    assert spin_until(lambda: any(any(p.name == "reward_weights" for p in e.changed_parameters) for e in events), 10)
    changed = [p for e in events for p in e.changed_parameters if p.name == "reward_weights"]
    assert list(changed[-1].value.double_array_value) == pytest.approx(omega_2)

    # a plain subscriber created late (separate process, imports only rclpy + std_msgs)
    code = (
        "import rclpy,sys,time\n"
        "from std_msgs.msg import Float64MultiArray\n"
        "from rclpy.qos import QoSProfile, DurabilityPolicy, ReliabilityPolicy\n"
        "rclpy.init(); n=rclpy.create_node('plain')\n"
        "q=QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)\n"
        "got=[]; n.create_subscription(Float64MultiArray,'/irl/reward_weights',got.append,q)\n"
        "t=time.time()\n"
        "while not got and time.time()-t<20: rclpy.spin_once(n,timeout_sec=0.1)\n"
        "print(len(got[0].data) if got else -1, repr(list(got[0].data)) if got else '')\n"
    )
    out = subprocess.run([sys.executable, "-c", code], env=dict(os.environ), capture_output=True, text=True, timeout=60)
    n_values, values = out.stdout.strip().split(" ", 1)
    assert int(n_values) == 180, out.stderr
    assert eval(values) == pytest.approx(omega_2)

    # checkpoint → SIGKILL → restart resumes at iteration 2
    assert json.loads(ckpt.read_text())["loop"]["iteration"] == 2
    c.p.send_signal(signal.SIGKILL)
    c.p.wait(10)
    status.clear()
    # the learner's μ for iteration 3 is published while the coordinator is down (latched)
    pub.publish(_mu(3, mus[3]))
    c2 = start("coordinator", *args)
    assert spin_until(lambda: "resumed from" in c2.text(), 30), c2.text()
    assert spin_until(lambda: len(demo_starts) >= 2, 10), c2.text()  # republished on resume
    assert list(demo_starts[-1].data) == pytest.approx(list(ds.data))
    assert spin_until(lambda: status and status[-1].iteration == 3, 20), c2.text()
    assert json.loads(ckpt.read_text())["loop"]["iteration"] == 3
    # a matched μ ends the run
    pub.publish(_mu(4, mus[0], matched=True))
    assert spin_until(lambda: status[-1].phase == "matched" and status[-1].iteration == 4, 15), c2.text()

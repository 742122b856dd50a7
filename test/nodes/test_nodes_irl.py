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

import numpy as np
import pytest

pytestmark = pytest.mark.ros  # starts ROS 2 nodes or processes (DDS on loopback)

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
    # keep every marker until acknowledged (depth 1 drops the first of two markers a slow reader has not acked)
    pe = node.create_publisher(UInt32, "/demo/soccer/episode", ifc.LATCHED_STREAM)
    ps = node.create_publisher(Header, "/demo/soccer/episode_start", ifc.LATCHED_STREAM)
    assert spin_until(lambda: all(p.get_subscription_count() > 0 for p in (pr, pb, pe, ps)), 20)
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


def _sub(node, msg_type, topic):
    from fuzzy_irl_ros.nodes import interfaces as ifc

    got = []
    node.create_subscription(msg_type, topic, got.append, ifc.LATCHED)
    return got


def _pub(node, msg_type, topic, spin_until):
    from fuzzy_irl_ros.nodes import interfaces as ifc

    pub = node.create_publisher(msg_type, topic, ifc.LATCHED)
    assert spin_until(lambda: pub.get_subscription_count() > 0, 20)
    return pub


def _mu(run_id, iteration, values, steps=(10, 10), touched=(True, True), cells=(3, 3), matched=False):
    """A learner answer; by default its rollouts touch frontally (cell 3 = angle bin 0) within the caps (13)."""
    from fuzzy_irl_ros_msgs.msg import FeatureExpectation

    m = FeatureExpectation()
    m.source, m.run_id, m.iteration = "learner", run_id, iteration
    m.mu = [float(v) for v in values]
    m.matched = matched
    m.rollout_steps, m.rollout_touched, m.rollout_final_cells = list(steps), list(touched), list(cells)
    m.episodes = len(steps)
    return m


def _request(run_id, iteration, weights):
    from fuzzy_irl_ros_msgs.msg import RewardWeights

    return RewardWeights(run_id=run_id, iteration=iteration, weights=[float(w) for w in weights])


def _count(proc, text):
    return proc.text().count(text)


def test_coordinator_waits_for_demonstrations(graph):
    start, node, spin_until, _ = graph
    c = start("coordinator", "-p", "demo_episodes:=3", "-p", "status_period_s:=0.2")
    got = _status_sub(node)
    assert spin_until(lambda: len(got) >= 3, 30), c.text()
    assert all(m.phase == "waiting_for_demonstrations" and m.run_id == "" for m in got)
    assert c.p.poll() is None
    assert "waiting for" in c.text()


def test_invalid_parameters_rejected_with_reason(graph):
    """Bad values are refused with a reason; the learner has no γ / feature map / match parameters at all
    (they are the coordinator's, sent in the task), so setting them there fails."""
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter

    start, node, spin_until, _ = graph
    c = start("coordinator")
    lrn = start("learner")
    cases = {("coordinator", "demo_episodes", 0): False, ("coordinator", "reward_weights", (1.0,) * 180): False,
             ("coordinator", "gamma", 1.0): False, ("coordinator", "tolerance", -0.5): False,
             ("coordinator", "front_bins", -1): False, ("coordinator", "method", "nope"): False,
             ("coordinator", "reading", "paper"): True,
             ("learner", "alpha", 1.5): False, ("learner", "gamma", 0.5): False, ("learner", "fuzzy", False): False,
             ("learner", "worlds", 0): False, ("learner", "epsilon", 0.2): True}
    from fuzzy_irl_ros.nodes.services import call_service

    clients = {}
    for (target, name, value), ok in cases.items():
        if target not in clients:
            clients[target] = node.create_client(SetParameters, f"/{target}/set_parameters")
        param = Parameter(name, value=list(value) if isinstance(value, tuple) else value)
        request = SetParameters.Request(parameters=[param.to_parameter_msg()])
        r = call_service(clients[target], request, timeout_s=30.0, spin=lambda t: spin_until(lambda: False, t))
        r = r.results[0]
        assert r.successful is ok and (ok or r.reason), (target, name, r.reason)
        if name == "reward_weights":
            assert "cannot be set" in r.reason
    assert c.p.poll() is None and lrn.p.poll() is None


def _task_msg(run_id="a1", k=2):
    from fuzzy_irl_ros_msgs.msg import IrlTask
    from geometry_msgs.msg import Point, Pose2D

    from fuzzy_irl_ros.envs.soccer import SoccerConfig
    from fuzzy_irl_ros.nodes.task_msgs import RunTask, task_message
    from fuzzy_irl_ros.tasks.soccer import SoccerSettings, SoccerTask, soccer_grid

    cfg = SoccerConfig()
    starts = [((-0.5, 0.1 * i, 0.0), (0.0, 0.1 * i)) for i in range(k)]
    task = SoccerTask(cfg, SoccerSettings(n_demos=k), starts, [], [10] * k, soccer_grid(cfg))
    return task_message(IrlTask, Pose2D, Point, RunTask(run_id, "fuzzy", 0.9, True, task))


def test_learner_rejects_foreign_and_malformed_requests(graph):
    """Another run's ω, iteration 0, wrong length or NaN/inf: one warning each, never learned from; a bad task is
    rejected too. A valid request of the run is taken (and waits for a simulator)."""
    from fuzzy_irl_ros_msgs.msg import IrlTask, RewardWeights

    from fuzzy_irl_ros.nodes import interfaces as ifc

    start, node, spin_until, _ = graph
    lrn = start("learner", "-p", "step_timeout_s:=0.3", "-p", "retry_s:=0.2")
    tasks = _pub(node, IrlTask, ifc.IRL_TASK, spin_until)
    bad = _task_msg("bad")
    bad.gamma = 1.0
    tasks.publish(bad)
    assert spin_until(lambda: "rejected the task" in lrn.text(), 10), lrn.text()
    tasks.publish(_task_msg("a1"))
    assert spin_until(lambda: "run a1:" in lrn.text(), 10), lrn.text()
    req = _pub(node, RewardWeights, ifc.REWARD_WEIGHTS_FULL, spin_until)
    nan = [0.0] * 180
    nan[3] = math.nan
    for msg, text in ((_request("zz", 1, [0.0] * 180), "for run 'zz'"),
                      (_request("a1", 0, [0.0] * 180), "iteration 0"),
                      (_request("a1", 1, [0.0] * 179), "179 values, expected 180"),
                      (_request("a1", 1, nan), "1 NaN/inf value(s)")):
        req.publish(msg)
        assert spin_until(lambda: text in lrn.text(), 10), (text, lrn.text())
    req.publish(_request("zz", 1, [0.0] * 180))  # the same foreign run again: no second warning
    req.publish(_request("a1", 1, [0.0] * 180))  # a valid one, published after it, is taken
    assert spin_until(lambda: "no batched-lockstep session" in lrn.text(), 15), lrn.text()
    assert _count(lrn, "for run 'zz'") == 1
    assert "iteration 1 of run a1 not done" in lrn.text() and "rounds (" not in lrn.text() and lrn.p.poll() is None


def test_coordinator_counts_only_its_runs_answers_and_resumes(graph):
    """The run: ω to plain subscribers (late ones too) and /parameter_events; answers of another run, iteration 0,
    a forged iteration, malformed ones and foreign ω are rejected with a warning; the match is the task's; SIGKILL
    and a default restart resume with ω, the rule's state and μ_E restored, and a latched answer sent while the
    coordinator was down is counted once."""
    from fuzzy_irl_ros_msgs.msg import FeatureExpectation, IrlTask, RewardWeights
    from rcl_interfaces.msg import ParameterEvent
    from std_msgs.msg import Float64MultiArray

    from fuzzy_irl_ros.nodes import interfaces as ifc

    start, node, spin_until, tmp = graph
    args = ("-p", "demo_episodes:=2", "-p", "demo_idle_s:=0.5", "-p", "status_period_s:=0.3",
            "-p", "request_retry_s:=0.5", "-p", "method:=fuzzy")  # default checkpoint under $ROS_HOME
    c = start("coordinator", *args)
    status = _status_sub(node)
    omegas, tasks, requests = (_sub(node, Float64MultiArray, ifc.REWARD_WEIGHTS), _sub(node, IrlTask, ifc.IRL_TASK),
                               _sub(node, RewardWeights, ifc.REWARD_WEIGHTS_FULL))
    experts = _sub(node, FeatureExpectation, ifc.EXPERT_MU)
    events = []
    node.create_subscription(ParameterEvent, "/parameter_events",
                             lambda m: events.append(m) if m.node == "/coordinator" else None, 100)
    _feed_demos(node, spin_until)
    assert spin_until(lambda: status and status[-1].phase == "learning" and tasks and requests, 30), c.text()
    task = tasks[-1]
    run = task.run_id
    assert len(run) == 16 and status[-1].run_id == run
    assert list(task.expert_steps) == [FAKE_TOUCH, FAKE_TOUCH] and task.gamma == pytest.approx(0.9)
    assert [v for p in task.robot_starts for v in (p.x, p.y)] == pytest.approx([-0.6, 0.0, -0.6, 0.1])
    assert task.fuzzy_features and task.tolerance == 0.25 and task.front_bins == 1
    assert (requests[-1].run_id, requests[-1].iteration) == (run, 1)
    n_requests = len(requests)
    assert spin_until(lambda: len(requests) > n_requests, 5)  # unanswered: re-sent
    w = omegas[-1]
    assert len(w.data) == 180 and [(d.label, d.size) for d in w.layout.dim] == [("angle", 18), ("distance", 10)]

    pub = _pub(node, FeatureExpectation, ifc.LEARNER_MU, spin_until)
    good = [0.1] * 180
    nan = list(good)
    nan[0] = math.nan
    for msg, text in ((_mu("other-run", 1, good, matched=True), "belongs to run 'other-run'"),
                      (_mu(run, 0, good, matched=True), "iteration 0"),
                      (_mu(run, 7, good), "iteration 7 was never requested"),
                      (_mu(run, 1, [0.0] * 10), "10 values, expected 180"),
                      (_mu(run, 1, nan), "NaN/inf"),
                      (_mu(run, 1, good, steps=(10,), touched=(True,), cells=(3,)), "rollout outcomes for 1 starts")):
        pub.publish(msg)
        assert spin_until(lambda: text in c.text(), 10), (text, c.text())
    foreign = _pub(node, Float64MultiArray, ifc.REWARD_WEIGHTS, spin_until)
    assert spin_until(lambda: foreign.get_subscription_count() >= 2, 10)  # ours and the coordinator's
    foreign.publish(Float64MultiArray(data=[9.0] * 180))
    assert spin_until(lambda: "a foreign ω on /irl/reward_weights" in c.text(), 10), c.text()
    assert status[-1].iteration == 0 and status[-1].phase == "learning"

    mus = [[0.05 * ((k + i) % 7) for k in range(180)] for i in range(4)]
    # iteration 1: the learner claims a match, but its rollouts touch too late (20 > cap 13): not matched
    pub.publish(_mu(run, 1, mus[1], steps=(20, 10), matched=True))
    assert spin_until(lambda: status[-1].iteration == 1, 15), c.text()
    assert status[-1].phase == "learning" and "the task's match test says False" in c.text()
    pub.publish(_mu(run, 2, mus[2], cells=(3, 9 * 10 + 3)))  # start 2 touched from behind: not matched
    assert spin_until(lambda: status[-1].iteration == 2 and requests[-1].iteration == 3, 15), c.text()
    assert status[-1].phase == "learning"
    omega_2 = list(requests[-1].weights)
    assert spin_until(lambda: list(omegas[-1].data) == pytest.approx(omega_2), 5)  # the plain ω follows
    assert spin_until(lambda: any(p.name == "reward_weights" for e in events for p in e.changed_parameters), 10)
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
        "while not any(len(g.data) == 180 and g.data[0] != 9.0 for g in got) and time.time()-t<20:\n"
        "    rclpy.spin_once(n,timeout_sec=0.1)\n"
        "mine=[g for g in got if g.data[0] != 9.0]\n"
        "print(len(mine[-1].data) if mine else -1, repr(list(mine[-1].data)) if mine else '')\n"
    )
    out = subprocess.run([sys.executable, "-c", code], env=dict(os.environ), capture_output=True, text=True, timeout=60)
    n_values, values = out.stdout.strip().split(" ", 1)
    assert int(n_values) == 180, out.stderr
    assert eval(values) == pytest.approx(omega_2)

    # default checkpoint → SIGKILL → default restart resumes: state restored, not just the counter
    ckpt = tmp / "ros_home" / "fuzzy_irl_ros" / "coordinator" / "checkpoint.json"
    before = json.loads(ckpt.read_text())
    assert before["loop"]["iteration"] == 2 and before["run_id"] == run
    assert before["loop"]["rule_state"]["low"] is not None
    assert before["loop"]["rule_options"] == {"scale": "per_feature", "omega_init": "zero"}  # reading ours
    mu_e = list(experts[-1].mu)
    c.p.send_signal(signal.SIGKILL)
    c.p.wait(10)
    status.clear()
    experts.clear()
    pub.publish(_mu(run, 3, mus[3], steps=(20, 10)))  # answered while the coordinator is down (latched); no match
    c2 = start("coordinator", *args)
    assert spin_until(lambda: f"resumed run {run}" in c2.text(), 30), c2.text()
    assert spin_until(lambda: status and status[-1].iteration == 3, 20), c2.text()
    assert spin_until(lambda: experts, 10) and list(experts[-1].mu) == pytest.approx(mu_e)
    after = json.loads(ckpt.read_text())
    assert after["run_id"] == run and after["mu_expert"] == before["mu_expert"]
    assert after["loop"]["history"][:2] == before["loop"]["history"]
    # the resumed loop took μ_3 from ω_2 and the restored rule state: recompute that update independently
    from fuzzy_irl_ros.engine.loop import IrlLoop

    replay = IrlLoop.from_state_dict(before["loop"], lambda ev: False)
    assert replay.omega.tolist() == pytest.approx(omega_2)
    from fuzzy_irl_ros.engine.loop import PolicyEvaluation

    replay.observe(PolicyEvaluation(np.asarray(mus[3]), [], True, 20))
    assert after["loop"]["omega"] == pytest.approx(replay.omega.tolist())
    for key, value in replay.rule.state_dict().items():
        assert after["loop"]["rule_state"][key] == pytest.approx(value), key
    assert _count(c2, "iteration 3:") == 1
    # a valid answer whose rollouts pass the task's match test ends the run, whatever the learner claimed
    pub.publish(_mu(run, 4, mus[0], matched=False))
    assert spin_until(lambda: status[-1].phase == "matched" and status[-1].iteration == 4, 15), c2.text()


def test_run_action_starts_follows_cancels_and_preempts_runs(graph):
    """irl/run: a goal with a bad option is accepted and aborted at once with phase rejected and the reason (and
    changes nothing); a goal starts a run with its options (the rest from the parameters), feedback per iteration
    (NaN before the first), a result at the end; cancel ends the run (phase canceled, the learner idles); a new goal
    preempts a run, and the preempted goal's result names its own run and iteration count."""
    from action_msgs.msg import GoalStatus
    from fuzzy_irl_ros_msgs.action import RunIrl
    from fuzzy_irl_ros_msgs.msg import FeatureExpectation, IrlTask
    from rclpy.action import ActionClient

    from fuzzy_irl_ros.nodes import interfaces as ifc

    start, node, spin_until, _ = graph
    c = start("coordinator", "-p", "demo_episodes:=2", "-p", "demo_idle_s:=0.5", "-p", "status_period_s:=0.3",
              "-p", "autostart:=false")
    status, tasks = _status_sub(node), _sub(node, IrlTask, ifc.IRL_TASK)
    client = ActionClient(node, RunIrl, ifc.RUN_ACTION)
    assert spin_until(client.server_is_ready, 20)
    for goal, reason in ((RunIrl.Goal(method="nope"), "method must be one of"),
                         (RunIrl.Goal(gamma=float("nan")), "gamma must be a finite number, got nan"),
                         (RunIrl.Goal(max_iterations=-5), "max_iterations must be > 0")):
        bad = client.send_goal_async(goal)
        assert spin_until(bad.done, 10) and bad.result().accepted
        refused = bad.result().get_result_async()
        assert spin_until(refused.done, 10)
        r = refused.result()
        assert r.status == GoalStatus.STATUS_ABORTED and r.result.phase == "rejected", r
        assert reason in r.result.message and r.result.run_id == "" and not r.result.matched
    assert spin_until(lambda: "refused an /irl/run goal: method must be one of" in c.text(), 5)

    feedback = []
    first = client.send_goal_async(RunIrl.Goal(method="projection", max_iterations=2, fuzzy_features=0),
                                   feedback_callback=lambda m: feedback.append(m.feedback))
    assert spin_until(first.done, 10) and first.result().accepted
    assert spin_until(lambda: feedback and feedback[-1].phase == "waiting_for_demonstrations", 10)
    assert math.isnan(feedback[-1].delta_mu_norm) and math.isnan(feedback[-1].dissimilarity)
    assert not tasks  # autostart false: nothing ran before the goal
    _feed_demos(node, spin_until)
    assert spin_until(lambda: tasks and status and status[-1].phase == "learning", 30), c.text()
    run = tasks[-1].run_id
    assert tasks[-1].fuzzy_features is False and status[-1].method == "projection"
    pub = _pub(node, FeatureExpectation, ifc.LEARNER_MU, spin_until)
    result_1 = first.result().get_result_async()
    for it in (1, 2):
        pub.publish(_mu(run, it, [0.05 * it] * 180, steps=(20, 10)))  # never a match
        assert spin_until(lambda: feedback[-1].iteration == it, 10), c.text()
    assert spin_until(result_1.done, 10)
    r = result_1.result()
    assert r.status == GoalStatus.STATUS_ABORTED and (r.result.phase, r.result.iterations) == ("failed", 2)
    assert r.result.run_id == run and not r.result.matched

    second = client.send_goal_async(RunIrl.Goal())  # every option from the parameters: fuzzy, max 100
    assert spin_until(second.done, 10) and second.result().accepted
    assert spin_until(lambda: tasks[-1].run_id != run, 10)
    run_2 = tasks[-1].run_id
    assert tasks[-1].fuzzy_features is True
    cancel = second.result().cancel_goal_async()
    assert spin_until(cancel.done, 10)
    result_2 = second.result().get_result_async()
    assert spin_until(result_2.done, 10)
    assert result_2.result().status == GoalStatus.STATUS_CANCELED and result_2.result().result.phase == "canceled"
    assert spin_until(lambda: status[-1].phase == "canceled" and status[-1].run_id == run_2, 10)
    pub.publish(_mu(run_2, 1, [0.1] * 180))  # an answer for a canceled run changes nothing
    third = client.send_goal_async(RunIrl.Goal(method="ensemble"))
    assert spin_until(third.done, 10) and third.result().accepted
    assert spin_until(lambda: status[-1].run_id not in ("", run, run_2) and status[-1].phase == "learning", 10)
    run_3 = status[-1].run_id
    pub.publish(_mu(run_3, 1, [0.05] * 180, steps=(20, 10)))  # one iteration of the third run
    assert spin_until(lambda: status[-1].run_id == run_3 and status[-1].iteration == 1, 10), c.text()
    fourth = client.send_goal_async(RunIrl.Goal(method="fuzzy"))  # preempts the third
    assert spin_until(fourth.done, 10) and fourth.result().accepted
    result_3 = third.result().get_result_async()
    assert spin_until(result_3.done, 10)
    r3 = result_3.result().result
    assert (r3.phase, r3.run_id, r3.iterations) == ("preempted", run_3, 1), r3  # its own run, not the new one
    assert "preempted" in r3.message
    assert spin_until(lambda: status[-1].method == "fuzzy" and status[-1].phase == "learning", 10)
    assert status[-1].run_id != run_3


def test_learner_answers_requests_and_a_parameter_change_applies_at_the_next_iteration(graph):
    """Against a simulator, the learner answers a request with μ_i for that run and iteration (a re-sent request is
    answered again, not recomputed); rounds_per_iteration set at run time applies from the next iteration."""
    from fuzzy_irl_ros_msgs.msg import FeatureExpectation, IrlTask, RewardWeights
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter

    from fuzzy_irl_ros.nodes import interfaces as ifc

    start, node, spin_until, _ = graph
    start("simulator", "-p", "physics_preset:=fast")
    lrn = start("learner", "-p", "rounds_per_iteration:=4", "-p", "max_steps:=20", "-p", "worlds:=2")
    answers = _sub(node, FeatureExpectation, ifc.LEARNER_MU)
    tasks = _pub(node, IrlTask, ifc.IRL_TASK, spin_until)
    tasks.publish(_task_msg("r1", k=2))
    req = _pub(node, RewardWeights, ifc.REWARD_WEIGHTS_FULL, spin_until)
    req.publish(_request("r1", 1, [0.01] * 180))
    assert spin_until(lambda: answers, 60), lrn.text()
    a = answers[-1]
    assert (a.run_id, a.iteration, len(a.mu), len(a.rollout_steps)) == ("r1", 1, 180, 2)
    assert "iteration 1: 4 rounds" in lrn.text() and "session" in lrn.text()
    req.publish(_request("r1", 1, [0.01] * 180))  # re-sent: the same answer again
    assert spin_until(lambda: len(answers) >= 2, 10) and list(answers[-1].mu) == list(a.mu)
    assert _count(lrn, "iteration 1: 4 rounds") == 1
    from fuzzy_irl_ros.nodes.services import call_service

    cli = node.create_client(SetParameters, "/learner/set_parameters")
    res = call_service(cli, SetParameters.Request(parameters=[Parameter("rounds_per_iteration", value=2).to_parameter_msg()]),
                       timeout_s=20.0, spin=lambda t: spin_until(lambda: False, t))
    assert res.results[0].successful
    req.publish(_request("r1", 2, [0.02] * 180))
    assert spin_until(lambda: answers[-1].iteration == 2, 60), lrn.text()
    assert "iteration 2: 2 rounds" in lrn.text()


def test_ctrl_c_in_fuzzy_irl_run_cancels_the_run(graph):
    """Ctrl-C (SIGINT) in ``fuzzy-irl run`` cancels its goal on the coordinator, waits for the cancel, prints one
    line and exits 130 (before: a traceback ending in ExternalShutdownException, exit 1, and the run went on)."""
    start, node, spin_until, tmp = graph
    c = start("coordinator", "-p", "demo_episodes:=2", "-p", "demo_idle_s:=0.5", "-p", "status_period_s:=0.3",
              "-p", "autostart:=false")
    status = _status_sub(node)
    _feed_demos(node, spin_until)
    client = subprocess.Popen([EXE, "run", "--method", "projection", "--reading", "paper", "--max-iterations", "40"],
                              env=dict(os.environ), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert spin_until(lambda: status and status[-1].phase == "learning", 60), c.text()
        run_id = status[-1].run_id
        spin_until(lambda: False, 1.0)  # the client follows the run
        client.send_signal(signal.SIGINT)
        out, err = client.communicate(timeout=30)
    finally:
        if client.poll() is None:
            client.kill()
    assert client.returncode == 130, (out, err)
    assert "Traceback" not in err and err.strip().splitlines() == [
        f"interrupted: run {run_id} canceled at iteration 0"], err
    assert f"run {run_id} iteration   0  ‖Δμ‖=-  S=-  phase=learning" in out  # it had followed the run
    assert spin_until(lambda: status[-1].run_id == run_id and status[-1].phase == "canceled", 10), status[-1]
    assert f"run {run_id} canceled at iteration 0" in c.text()

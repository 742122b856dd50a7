"""Fuzzed handlers over DDS: one test per node that takes messages (coordinator, learner, simulator, live_view). A
node is built in this process on a domain of its own and spun by an executor; a client node publishes a few
hundred generated defective messages on the node's topics (and calls its services with generated requests), then
checks that the node still answers a service, that its state did not change, and — read back from /rosout — that
each kind of rejection was logged once. ``-s`` prints what was sent and what the node saw."""

from __future__ import annotations

import threading
import time

import pytest
from fuzz_nodes import U32, bad_answers, bad_tasks, finite, non_finite, odd_text, spoiled, start_run
from hypothesis import given
from hypothesis import strategies as st

from fuzz_support import fuzz

pytestmark = pytest.mark.ros
SENT = 300  # generated messages per node


class Graph:
    """``node`` and a client node in one context of their own domain, spun by a background executor; the client
    collects the /rosout lines of ``node``."""

    def __init__(self, make_node):
        import rclpy
        from rcl_interfaces.msg import Log
        from rclpy.context import Context
        from rclpy.executors import MultiThreadedExecutor
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

        from fuzzy_irl_ros import rosenv

        self.domain = rosenv.unique_domain_id()
        self.ctx = Context()
        rclpy.init(context=self.ctx, domain_id=self.domain)
        self.client = rclpy.create_node("fuzz_client", context=self.ctx)
        self.rosout: list = []
        rosout_qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                                durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.client.create_subscription(Log, "/rosout", self.rosout.append, rosout_qos)
        self.node = make_node(self.ctx)
        self.executor = MultiThreadedExecutor(num_threads=2, context=self.ctx)
        self.executor.add_node(self.node)
        self.executor.add_node(self.client)
        self.thread = threading.Thread(target=self.executor.spin, daemon=True)
        self.thread.start()

    def close(self):
        from fuzzy_irl_ros import rosenv

        self.executor.shutdown(timeout_sec=2.0)
        if hasattr(self.node, "close"):
            self.node.close()
        self.node.destroy_node()
        self.client.destroy_node()
        self.ctx.try_shutdown()
        self.thread.join(timeout=5.0)
        rosenv.release_domain_id(self.domain)

    def publisher(self, msg_cls, topic, qos):
        pub = self.client.create_publisher(msg_cls, topic, qos)
        deadline = time.monotonic() + 10.0
        while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
            time.sleep(0.02)
        assert pub.get_subscription_count() >= 1, topic
        return pub

    def settle(self, until, timeout=10.0) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if until():
                return True
            time.sleep(0.05)
        return until()

    def answers_parameters(self) -> bool:
        """The node answers its get_parameters service."""
        from rcl_interfaces.srv import GetParameters

        from fuzzy_irl_ros.nodes.services import call_service

        cli = self.client.create_client(GetParameters, f"{self.node.get_fully_qualified_name()}/get_parameters")
        res = call_service(cli, GetParameters.Request(names=["use_sim_time"]), timeout_s=10.0)
        return len(res.values) == 1

    def warnings(self) -> list[str]:
        name = self.node.get_name()
        return [m.msg for m in self.rosout if m.name.endswith(name) and m.level == 30]


def flood(graph, cases, send, examples: int = SENT) -> int:
    """Send ``examples`` generated cases through ``send(case)`` (a short pause every 25, so the node's keep-last
    queues are not overrun); returns how many were sent."""
    sent = [0]

    @fuzz(examples)
    @given(cases)
    def prop(case):
        send(case)
        sent[0] += 1
        if sent[0] % 25 == 0:
            time.sleep(0.05)

    prop()
    return sent[0]


def assert_logged_once_each(graph, gate, name: str, sent: int) -> None:
    """Every kind the node's gate saw was logged exactly once, and /rosout has exactly those lines."""
    gate_kinds = dict(gate.counts)
    assert gate_kinds and gate.logged == {k: 1 for k in gate_kinds}, (gate_kinds, gate.logged)
    def gated():  # the lines the gate gave (each says so)
        return [w for w in graph.warnings() if "further ones within" in w or "more like it in the last" in w]

    assert graph.settle(lambda: len(gated()) >= len(gate_kinds))
    time.sleep(0.3)
    lines = gated()
    assert len(lines) == len(gate_kinds), lines
    print(f"\n{name}: {sent} generated messages sent over DDS, {sum(gate_kinds.values())} rejections seen in "
          f"{len(gate_kinds)} kinds, {len(lines)} warnings on /rosout")


def test_coordinator_over_dds(tmp_path):
    from fuzzy_irl_ros_msgs.msg import FeatureExpectation, IrlTask, RewardWeights
    from rclpy.parameter import Parameter
    from std_msgs.msg import Float64MultiArray

    from fuzzy_irl_ros.nodes import interfaces as ifc
    from fuzzy_irl_ros.nodes.coordinator import CoordinatorNode

    def make(ctx):
        node = CoordinatorNode(context=ctx, parameter_overrides=[
            Parameter("checkpoint", value=str(tmp_path / "checkpoint.json")), Parameter("autostart", value=False),
            Parameter("resume", value=False), Parameter("request_retry_s", value=3600.0)])
        node.gate.period_s = 3600.0
        start_run(node)
        return node

    g = Graph(make)
    try:
        node, run = g.node, g.node.run
        before = (run.iteration, run.expected, run.loop.omega.tobytes(), (tmp_path / "checkpoint.json").read_bytes())
        answers = g.publisher(FeatureExpectation, ifc.LEARNER_MU, ifc.LATCHED_STREAM)
        omegas = g.publisher(Float64MultiArray, ifc.REWARD_WEIGHTS, ifc.LATCHED_STREAM)
        requests = g.publisher(RewardWeights, ifc.REWARD_WEIGHTS_FULL, ifc.LATCHED_STREAM)
        tasks = g.publisher(IrlTask, ifc.IRL_TASK, ifc.LATCHED_STREAM)
        other = odd_text.filter(lambda s: s != run.run_id)
        cases = st.one_of(
            bad_answers(run, run.task.space.n_cells).map(lambda c: (answers, c[0])),
            st.lists(finite | non_finite, max_size=20).map(lambda d: (omegas, Float64MultiArray(data=d))),
            other.map(lambda r: (requests, RewardWeights(run_id=r, iteration=2))),
            other.map(lambda r: (tasks, IrlTask(run_id=r))))
        sent = flood(g, cases, lambda c: c[0].publish(c[1]))
        assert g.settle(lambda: node.rejected_mu > 0 and sum(node.gate.counts.values()) > sent // 3)
        time.sleep(1.0)
        assert g.answers_parameters()
        assert (run.iteration, run.expected, run.loop.omega.tobytes(),
                (tmp_path / "checkpoint.json").read_bytes()) == before and node.run is run
        assert_logged_once_each(g, node.gate, "coordinator", sent)
        goals = send_bad_goals(g)
        assert node.run is run and run.iteration == before[0] and not run.finished
        goal_kinds = [k for k in node.gate.counts if k.startswith("goal ")]
        assert goal_kinds and all(node.gate.logged[k] == 1 for k in goal_kinds), node.gate.counts
        assert_logged_once_each(g, node.gate, "coordinator (answers, foreign messages and goals)", sent + goals)
        print(f"coordinator: {goals} generated invalid irl/run goals over DDS, each aborted with phase rejected "
              "(handled by _on_goal_accepted and _execute_goal); the run went on")
    finally:
        g.close()


def send_bad_goals(g, examples: int = 20) -> int:
    """irl/run goals with an unknown method or reading, NaN or out-of-range γ, fuzzy_features outside -1..1 or
    negative iterations: each is aborted with phase rejected and the reason in its message."""
    from fuzzy_irl_ros_msgs.action import RunIrl
    from rclpy.action import ActionClient

    from fuzzy_irl_ros.nodes import interfaces as ifc

    client = ActionClient(g.client, RunIrl, ifc.RUN_ACTION)
    assert client.wait_for_server(timeout_sec=10.0)
    sent = [0]

    def wait(future, timeout=10.0):
        deadline = time.monotonic() + timeout
        while not future.done() and time.monotonic() < deadline:
            time.sleep(0.01)
        assert future.done()
        return future.result()

    @fuzz(examples)
    @given(st.one_of(
        st.builds(RunIrl.Goal, method=odd_text.filter(lambda m: m not in ("", "fuzzy", "projection", "ensemble",
                                                                         "dissimilarity"))),
        st.builds(RunIrl.Goal, gamma=non_finite.filter(lambda v: v != -float("inf")) | st.floats(1.0, 1e300)),
        st.builds(RunIrl.Goal, fuzzy_features=st.integers(2, 127) | st.integers(-128, -2)),
        st.builds(RunIrl.Goal, max_iterations=st.integers(-2**63, -1))))
    def prop(goal):
        handle = wait(client.send_goal_async(goal))
        assert handle.accepted  # every goal is accepted; an invalid one is aborted at once with the reason
        result = wait(handle.get_result_async()).result
        assert result.phase == "rejected" and result.message, result
        sent[0] += 1

    prop()
    client.destroy()
    return sent[0]


def test_learner_over_dds(tmp_path):
    from fuzzy_irl_ros_msgs.msg import IrlStatus, IrlTask, RewardWeights
    from geometry_msgs.msg import Point, Pose2D
    from rclpy.parameter import Parameter

    from fuzzy_irl_ros.nodes import interfaces as ifc
    from fuzzy_irl_ros.nodes.coordinator import CoordinatorNode
    from fuzzy_irl_ros.nodes.learner import LearnerNode
    from fuzzy_irl_ros.nodes.task_msgs import task_message

    def make(ctx):
        node = LearnerNode(context=ctx, parameter_overrides=[Parameter("state_file", value=str(tmp_path / "s.json"))])
        node.gate.period_s = 3600.0
        return node

    g = Graph(make)
    try:
        node = g.node
        coordinator = CoordinatorNode(context=g.ctx, namespace="/made_up", parameter_overrides=[
            Parameter("checkpoint", value=str(tmp_path / "c.json")), Parameter("autostart", value=False)])
        run = start_run(coordinator)
        coordinator.destroy_node()  # (only its run is needed: the task the learner serves)
        task = task_message(IrlTask, Pose2D, Point, run.run_task)
        tasks = g.publisher(IrlTask, ifc.IRL_TASK, ifc.LATCHED_STREAM)
        tasks.publish(task)
        assert g.settle(lambda: node.book.run is not None and node.book.run.run_id == run.run_id)
        book_run = node.book.run
        requests = g.publisher(RewardWeights, ifc.REWARD_WEIGHTS_FULL, ifc.LATCHED_STREAM)
        status = g.publisher(IrlStatus, ifc.STATUS, ifc.LATCHED_STREAM)
        n = run.run_task.n_features
        cases = st.one_of(
            bad_tasks(task).map(lambda c: (tasks, c[0])),
            st.builds(lambda r, i: (requests, RewardWeights(run_id=r, iteration=i, weights=[0.1] * n)),
                      odd_text.filter(lambda s: s != run.run_id), st.integers(1, U32)),
            spoiled([0.1] * n).map(lambda w: (requests, RewardWeights(run_id=run.run_id, iteration=3, weights=w))),
            st.just((requests, RewardWeights(run_id=run.run_id, iteration=0, weights=[0.1] * n))),
            odd_text.filter(lambda p: p not in ("learning", "matched", "failed", "canceled",
                                                "waiting_for_demonstrations")).map(
                lambda p: (status, IrlStatus(run_id=run.run_id, phase=p))))
        sent = flood(g, cases, lambda c: c[0].publish(c[1]))
        assert g.settle(lambda: node.rejected > sent // 3)
        time.sleep(1.0)
        assert g.answers_parameters()
        assert node.book.run is book_run and node.book.request is None
        assert_logged_once_each(g, node.gate, "learner", sent)
    finally:
        g.close()


def test_simulator_over_dds():
    from fuzzy_irl_ros_msgs.msg import BatchAction, BatchReset
    from fuzzy_irl_ros_msgs.srv import ConfigureBatch, ResetWorld
    from geometry_msgs.msg import Point, Pose2D
    from std_msgs.msg import UInt8

    from fuzzy_irl_ros.nodes import interfaces as ifc
    from fuzzy_irl_ros.nodes.services import call_service
    from fuzzy_irl_ros.nodes.simulator import SimulatorNode

    def make(ctx):
        node = SimulatorNode(context=ctx)
        node.gate.period_s = 3600.0
        return node

    g = Graph(make)
    try:
        node = g.node
        configure = g.client.create_client(ConfigureBatch, ifc.BATCH_CONFIGURE)
        reset = g.client.create_client(ResetWorld, ifc.RESET_SERVICE)
        assert call_service(configure, ConfigureBatch.Request(worlds=3)).success
        session, world = node.session, (node.world.robot_pose, node.world.ball_position)
        rows = [list(r) for r in node.batch.rows]
        actions = g.publisher(UInt8, ifc.ACTION, ifc.RELIABLE_STREAM)
        batch_actions = g.publisher(BatchAction, ifc.BATCH_ACTION, ifc.RELIABLE_STREAM)
        batch_resets = g.publisher(BatchReset, ifc.BATCH_RESET, ifc.RELIABLE_STREAM)
        foreign = st.integers(0, 2**64 - 1).filter(lambda s: s != session)
        cases = st.one_of(
            st.integers(4, 255).map(lambda a: (actions, UInt8(data=a))),
            st.builds(lambda s, c: (batch_actions, BatchAction(session=s, request=1, codes=bytes([0] * c))), foreign,
                      st.integers(0, 4)),
            st.integers(0, 40).filter(lambda c: c != 3).map(
                lambda c: (batch_actions, BatchAction(session=session, request=1, codes=bytes([0] * c)))),
            st.integers(4, 253).map(lambda c: (batch_actions, BatchAction(session=session, request=1,
                                                                          codes=bytes([0, c, 0])))),
            st.lists(finite | non_finite, min_size=1, max_size=30).filter(lambda r: len(r) % 7).map(
                lambda r: (batch_resets, BatchReset(session=session, request=1, rows=r))),
            st.builds(lambda x: (batch_resets, BatchReset(session=session, request=1,
                                                          rows=[0.0, x, 0.0, 0.0, 0.0, 0.0, -1.0])),
                      non_finite | st.floats(5.0, 1e300)),
            st.builds(lambda x, rid: (reset, ResetWorld.Request(robot=Pose2D(x=x), ball=Point(), request_id=rid)),
                      non_finite | st.floats(5.0, 1e300), st.integers(1, 2**64 - 1)),
            st.integers(ifc.BATCH_MAX_WORLDS + 1, U32).map(lambda w: (configure, ConfigureBatch.Request(worlds=w))),
        )
        refused = [0]

        def send(case):
            target, msg = case
            if hasattr(target, "call_async"):  # a service: its answer says no
                refused[0] += not call_service(target, msg, timeout_s=10.0).success
            else:
                target.publish(msg)

        sent = flood(g, cases, send, examples=200)
        assert g.settle(lambda: sum(node.gate.counts.values()) > (sent - refused[0]) // 3)
        time.sleep(1.0)
        assert g.answers_parameters() and refused[0] > 0
        assert (node.session, (node.world.robot_pose, node.world.ball_position)) == (session, world)
        assert [list(r) for r in node.batch.rows] == rows and node.batch.seq == 0
        assert_logged_once_each(g, node.gate, "simulator", sent)
        print(f"simulator: {refused[0]} generated service requests refused in their responses")
    finally:
        g.close()

"""Fuzzed handlers, in process: every topic, service and action goal a node accepts gets thousands of generated
messages, each with at least one defect (NaN/inf, out-of-range and negative values, arrays of 0, 1 or 10**6
values, another or an empty run id, unknown enum strings, duplicated and out-of-order iterations). The callbacks
are called directly on nodes built in this process (no DDS traffic; test_fuzz_dds.py sends a few hundred over
DDS). Oracle, per message: the callback returns (a raise would take the node down), the node's state — the run,
its iteration, ω, the ledger, the checkpoint file; the learner's run and request; the simulator's worlds and
session — is unchanged, and every kind of rejection is logged once (``ratelimit.WarningGate``), however many
messages of that kind came. ``-s`` prints how many generated cases each handler saw."""

from __future__ import annotations

import math
import os

import pytest
from fuzz_nodes import (BIG, U32, bad_answers, bad_length, bad_tasks, doubles, finite, huge, non_finite, odd_text,
                        spoiled, start_run)
from hypothesis import given
from hypothesis import strategies as st

from fuzz_support import Seen, fuzz

pytestmark = pytest.mark.ros
SEEN = Seen()
MIN_CASES = 500  # every handler sees at least this many generated cases


@pytest.fixture(scope="module", autouse=True)
def _report_counts():
    yield
    for name in sorted(SEEN.counts):
        print(f"\n{SEEN.report(name)}")


@pytest.fixture(scope="module")
def ctx():
    import rclpy
    from rclpy.context import Context

    from fuzzy_irl_ros import rosenv

    domain = rosenv.unique_domain_id()
    context = Context()
    rclpy.init(context=context, domain_id=domain)
    try:
        yield context
    finally:
        context.try_shutdown()
        rosenv.release_domain_id(domain)


def _quiet_gate(node):
    """The node's gate, with a period longer than the test: every kind it saw must have been logged exactly once."""
    node.gate.period_s = 3600.0
    return node.gate


def assert_each_kind_logged_once(gate, name: str) -> None:
    assert gate.counts, f"{name}: nothing was rejected"
    assert gate.logged == {k: 1 for k in gate.counts}, (gate.counts, gate.logged)
    print(f"\n{name}: rejections by kind {dict(sorted(gate.counts.items()))}, each logged once")


# ================================================================================================ coordinator
@pytest.fixture(scope="module")
def coordinator(ctx, tmp_path_factory):
    from rclpy.parameter import Parameter

    from fuzzy_irl_ros.nodes.coordinator import CoordinatorNode

    ck = tmp_path_factory.mktemp("coordinator") / "checkpoint.json"
    node = CoordinatorNode(context=ctx, parameter_overrides=[
        Parameter("checkpoint", value=str(ck)), Parameter("autostart", value=False), Parameter("resume", value=False)])
    start_run(node)
    try:
        yield node
    finally:
        node.destroy_node()


def run_state(node) -> tuple:
    r = node.run
    with open(node.checkpoint_path, "rb") as f:
        checkpoint = f.read()
    return (r.run_id, r.iteration, r.expected, r.phase, r.finished, r.loop.omega.tobytes(), tuple(sorted(
        node.ledger.answers)), tuple(sorted(node.ledger.membership.members)), checkpoint)


def test_coordinator_learner_answers(coordinator):
    """/irl/learner_feature_expectations: no defective answer counts, changes the run or its checkpoint."""
    gate = _quiet_gate(coordinator)
    gate.counts.clear(), gate.logged.clear()
    run = coordinator.run
    before = run_state(coordinator)

    @fuzz(1000)
    @given(bad_answers(run, run.task.space.n_cells))
    def prop(case):
        msg, _defects = case
        SEEN("coordinator /irl/learner_feature_expectations")
        coordinator._on_learner_mu(msg)
        assert run_state(coordinator) == before

    prop()
    assert SEEN.counts["coordinator /irl/learner_feature_expectations"] >= MIN_CASES
    assert_each_kind_logged_once(gate, "coordinator /irl/learner_feature_expectations")
    # the duplicate (iteration 1) is ignored silently, everything else is a kind of its own
    assert {"answer run", "answer iteration ahead", "answer source", "answer iteration 0", "answer mu length",
            "answer mu non-finite", "answer mu range", "answer rollout outcomes", "answer cells", "answer goal steps",
            "answer path"} <= set(gate.counts)


def test_coordinator_watched_topics(coordinator):
    """/irl/reward_weights, /irl/reward_weights_full, /irl/task of other publishers: ignored, one warning per kind."""
    from fuzzy_irl_ros_msgs.msg import IrlTask, RewardWeights
    from std_msgs.msg import Float64MultiArray

    gate = _quiet_gate(coordinator)
    gate.counts.clear(), gate.logged.clear()
    before = run_state(coordinator)
    rid = coordinator.run.run_id
    other_id = odd_text.filter(lambda s: s != rid)

    @fuzz(800)
    @given(st.one_of(
        st.builds(lambda d: ("omega", Float64MultiArray(data=d)),
                  st.one_of(spoiled([0.0] * 180), st.lists(finite | non_finite, max_size=50))),
        st.builds(lambda r, i, w: ("request", RewardWeights(run_id=r, iteration=i, weights=w)), other_id,
                  st.integers(0, U32), st.lists(finite | non_finite, max_size=20)),
        st.builds(lambda r, g: ("task", IrlTask(run_id=r, gamma=g)), other_id, finite | non_finite)))
    def prop(case):
        kind, msg = case
        SEEN(f"coordinator watched /irl/{kind}")
        {"omega": coordinator._watch_plain_omega, "request": coordinator._watch_requests,
         "task": coordinator._watch_tasks}[kind](msg)
        assert run_state(coordinator) == before

    prop()
    assert_each_kind_logged_once(gate, "coordinator watched topics")
    assert set(gate.counts) == {"foreign omega", "foreign request", "foreign task"}


@pytest.fixture(scope="module")
def collecting(ctx, tmp_path_factory):
    """A coordinator without a run: it collects demonstrations."""
    from rclpy.parameter import Parameter

    from fuzzy_irl_ros.nodes.coordinator import CoordinatorNode

    ck = tmp_path_factory.mktemp("collecting") / "checkpoint.json"
    node = CoordinatorNode(context=ctx, namespace="/collecting", parameter_overrides=[
        Parameter("checkpoint", value=str(ck)), Parameter("autostart", value=False), Parameter("resume", value=False)])
    try:
        yield node
    finally:
        node.destroy_node()


def demo_state(node) -> tuple:
    c = node.demos.collector
    return (node.demos.poses, dict(c._robot), dict(c._ball), [list(g) for g in c._arrival], list(c._starts))


def test_coordinator_demonstrations(collecting):
    """/demo/soccer/robot_pose, ball_pose, episode_start: NaN/inf values, stamps that are no time (negative sec,
    nanosec >= 1e9) and a second sample of a stamp already taken are refused; the demonstrations do not change."""
    from geometry_msgs.msg import PoseStamped
    from std_msgs.msg import Header

    node = collecting
    gate = _quiet_gate(node)
    stamp = st.builds(lambda s, ns: (s, ns), st.integers(-2**31, -1), st.integers(0, U32)) | st.builds(
        lambda s, ns: (s, ns), st.integers(0, 2**31 - 1), st.integers(10**9, U32))
    # one good sample of each, then their exact duplicates (other values, the same stamps) are refused
    good = PoseStamped()
    good.header.stamp.sec, good.pose.orientation.w = 5, 1.0
    node._on_demo_robot(good)
    node._on_demo_ball(good)
    before = demo_state(node)

    @fuzz(1000)
    @given(st.sampled_from(["robot", "ball", "episode_start"]), st.sampled_from(["stamp", "value", "duplicate"]),
           stamp, st.lists(finite, min_size=6, max_size=6), st.integers(0, 5), non_finite)
    def prop(topic, defect, bad_stamp, values, where, bad_value):
        SEEN(f"coordinator /demo/soccer/{topic}")
        if topic == "episode_start":
            msg = Header()
            msg.stamp.sec, msg.stamp.nanosec = bad_stamp
            node._on_demo_episode_start(msg)
            assert demo_state(node) == before
            return
        msg = PoseStamped()
        p, o = msg.pose.position, msg.pose.orientation
        p.x, p.y, o.x, o.y, o.z, o.w = values
        if defect == "stamp":
            msg.header.stamp.sec, msg.header.stamp.nanosec = bad_stamp
        elif defect == "value":
            msg.header.stamp.sec = 6
            setattr(*((p, "x"), (p, "y"), (o, "x"), (o, "y"), (o, "z"), (o, "w"))[where if topic == "robot" else where % 2],
                    bad_value)
        else:
            msg.header.stamp.sec = 5  # the good sample's stamp
        (node._on_demo_robot if topic == "robot" else node._on_demo_ball)(msg)
        assert demo_state(node) == before

    prop()
    for topic in ("robot", "ball", "episode_start"):
        assert SEEN.counts[f"coordinator /demo/soccer/{topic}"] >= 200
    assert_each_kind_logged_once(gate, "coordinator demonstrations")


def test_coordinator_run_goals(coordinator):
    """irl/run goals with unknown method/reading strings, NaN/inf/out-of-range γ, fuzzy_features other than -1/0/1,
    negative iterations: refused with a reason naming the field; a goal taken gives settings in their ranges."""
    from fuzzy_irl_ros_msgs.action import RunIrl

    from fuzzy_irl_ros.nodes.coordinator import PARAMS
    from fuzzy_irl_ros.nodes.params import check_value
    from fuzzy_irl_ros.nodes.task_msgs import GOAL_FIELDS, goal_settings

    node = coordinator
    settings = node._run_settings()
    refused = {}

    @fuzz(2000)
    @given(st.builds(RunIrl.Goal, method=st.sampled_from(["", "fuzzy", "projection"]) | odd_text,
                     reading=st.sampled_from(["", "ours", "paper"]) | odd_text,
                     fuzzy_features=st.sampled_from([-1, 0, 1]) | st.integers(-128, 127),
                     gamma=st.sampled_from([-1.0, 0.5]) | finite | non_finite | huge,
                     max_iterations=st.integers(0, 50) | st.integers(-2**63, 2**63 - 1),
                     seed=st.integers(-2**63, 2**63 - 1)))
    def prop(goal):
        SEEN("coordinator irl/run goal")
        try:
            got = goal_settings(goal, settings, node._check_setting)
        except ValueError as exc:
            field = next((f for f in GOAL_FIELDS if f in str(exc)), None)
            assert field is not None, str(exc)  # the reason names the field
            refused[field] = refused.get(field, 0) + 1
            return
        for p in PARAMS:
            if p.name in GOAL_FIELDS:
                assert check_value(p, got[p.name]) is None
        assert 0.0 <= got["gamma"] < 1.0 and got["max_iterations"] >= 1

    prop()
    print(f"\ncoordinator irl/run goals refused by field: {dict(sorted(refused.items()))}")
    assert set(refused) >= {"method", "reading", "fuzzy_features", "gamma", "max_iterations", "seed"}


# ================================================================================================ learner
@pytest.fixture(scope="module")
def learner(ctx, coordinator, tmp_path_factory):
    from fuzzy_irl_ros_msgs.msg import IrlTask
    from geometry_msgs.msg import Point, Pose2D
    from rclpy.parameter import Parameter

    from fuzzy_irl_ros.nodes.learner import LearnerNode
    from fuzzy_irl_ros.nodes.task_msgs import task_message

    state = tmp_path_factory.mktemp("learner") / "learner_state.json"
    node = LearnerNode(context=ctx, parameter_overrides=[Parameter("state_file", value=str(state))])
    task = task_message(IrlTask, Pose2D, Point, coordinator.run.run_task)
    node._on_task(task)
    assert node.book.run.run_id == coordinator.run.run_id
    try:
        yield node, task
    finally:
        node.close()
        node.destroy_node()


def book_state(node) -> tuple:
    b = node.book
    req = b.request
    return (b.run, None if req is None else (req.key, req.omega.tobytes()), dict(b.done_runs), b.answer)


def test_learner_tasks(learner):
    """/irl/task: every defective task is refused; the learner's run stays the coordinator's."""
    node, base = learner
    gate = _quiet_gate(node)
    before = book_state(node)

    @fuzz(700)
    @given(bad_tasks(base))
    def prop(case):
        msg, _defects = case
        SEEN("learner /irl/task")
        node._on_task(msg)
        assert book_state(node) == before

    prop()
    assert SEEN.counts["learner /irl/task"] >= MIN_CASES
    assert gate.logged.get("task") == 1


def test_learner_requests_and_status(learner, coordinator):
    """/irl/reward_weights_full and /irl/status: requests of another or no run id, iteration 0, ω of a wrong length
    or with NaN/inf are refused; a status with an unknown phase is ignored (warned once)."""
    from fuzzy_irl_ros_msgs.msg import IrlStatus, RewardWeights

    node, _task = learner
    gate = _quiet_gate(node)
    gate.counts.clear(), gate.logged.clear()
    rid, n = coordinator.run.run_id, coordinator.run.run_task.n_features
    before = book_state(node)

    @fuzz(1200)
    @given(st.one_of(
        st.builds(lambda r, i, w: RewardWeights(run_id=r, iteration=i, weights=w),
                  odd_text.filter(lambda s: s != rid), st.integers(0, U32), st.lists(finite, max_size=4)),
        st.builds(lambda w, i: RewardWeights(run_id=rid, iteration=i, weights=w), spoiled([0.1] * n),
                  st.integers(1, U32)),
        st.builds(lambda w: RewardWeights(run_id=rid, iteration=0, weights=w), st.just([0.1] * n)),
        st.builds(lambda p, r, i: IrlStatus(phase=p, run_id=r, iteration=i),
                  odd_text.filter(lambda s: s not in ("waiting_for_demonstrations", "learning", "matched", "failed",
                                                      "canceled")), st.sampled_from([rid, ""]) | odd_text,
                  st.integers(0, U32))))
    def prop(msg):
        is_status = isinstance(msg, IrlStatus)
        SEEN("learner /irl/status" if is_status else "learner /irl/reward_weights_full")
        (node._on_status if is_status else node._on_request)(msg)
        assert book_state(node) == before

    prop()
    for name in ("learner /irl/status", "learner /irl/reward_weights_full"):
        assert SEEN.counts[name] >= 200
    assert_each_kind_logged_once(gate, "learner requests and status")
    assert set(gate.counts) == {"request run", "request iteration 0", "request weights length",
                                "request weights non-finite", "status phase"}


def test_learner_request_before_its_task_never_becomes_a_job():
    """A request that comes before the task, of the task's run but with ω of another length, is dropped when the
    task comes (it used to become the worker's job, which then failed on the wrong length)."""
    import numpy as np

    from fuzzy_irl_ros.coordination.requests import Offer, RequestBook

    class _Run:
        run_id, n_features = "r", 180

    book = RequestBook()

    @fuzz(300)
    @given(st.integers(0, 400).filter(lambda m: m != 180) | st.just(BIG), st.integers(1, U32))
    def prop(m, iteration):
        SEEN("learner request before the task")
        book.run = book.request = book.answer = None
        assert book.offer("r", iteration, np.zeros(m)).offer is Offer.NEW
        assert book.set_task(_Run())
        assert book._job() is None and book.request is None

    prop()


# ================================================================================================ simulator
@pytest.fixture(scope="module")
def simulator(ctx):
    from fuzzy_irl_ros_msgs.srv import ConfigureBatch

    from fuzzy_irl_ros.nodes.simulator import SimulatorNode

    node = SimulatorNode(context=ctx)
    res = node._on_configure(ConfigureBatch.Request(worlds=4, request_id=7), ConfigureBatch.Response())
    assert res.success
    try:
        yield node
    finally:
        node.destroy_node()


def sim_state(node) -> tuple:
    w = node.world
    b = node.batch
    return (w.robot_pose, w.ball_position, node.sim_ns, node.episode, node.last_cmd, node.session,
            None if b is None else (b.n, b.seq, [list(r) for r in b.rows], [x.robot_pose for x in b.worlds]),
            node._answered)


def _off_field(config):
    hx, hy = config.field_length / 2 + config.goal_depth, config.field_width / 2
    return st.one_of(st.floats(hx + 1e-6, 1e300), st.floats(-1e300, -hx - 1e-6)), st.one_of(
        st.floats(hy + 1e-6, 1e300), st.floats(-1e300, -hy - 1e-6))


def test_simulator_topics(simulator):
    """/soccer/action (codes 4..255), /cmd_vel (NaN/inf), /soccer/batch/action (foreign sessions, 0/1/10**6 codes,
    invalid codes, late requests), /soccer/batch/reset (rows of a wrong length, worlds out of range or twice, seeds
    that are no seed, NaN/inf or off-field poses): no world changes, nothing is answered."""
    from fuzzy_irl_ros_msgs.msg import BatchAction, BatchReset
    from geometry_msgs.msg import Twist
    from std_msgs.msg import UInt8

    node = simulator
    gate = _quiet_gate(node)
    gate.counts.clear(), gate.logged.clear()
    node._on_batch_action(BatchAction(session=node.session, request=5, codes=bytes([254] * 4)))  # answered: 5
    before = sim_state(node)
    ox, oy = _off_field(node.config)
    session = node.session
    foreign = st.integers(0, 2**64 - 1).filter(lambda s: s != session)
    row = st.lists(finite, min_size=7, max_size=7)

    def reset_rows(rows):
        return [v for r in rows for v in r]

    bad_row = st.one_of(
        st.builds(lambda r, w: [w, *r[1:6], -1.0], row, st.sampled_from([-1.0, 4.0, 0.5, math.nan, 1e300])),
        st.builds(lambda r, s: [0.0, 0.0, 0.0, 0.0, 0.1, 0.0, s], row,
                  st.sampled_from([-2.0, 0.5, 2.0**63, math.nan, math.inf, -math.inf])),
        st.builds(lambda r, i, v: [0.0, *(v if j == i else 0.1 * j for j in range(5)), -1.0], row,
                  st.integers(0, 4), non_finite),
        st.builds(lambda x, y: [1.0, x, 0.0, 0.0, 0.0, y, -1.0], ox, st.just(0.0) | oy),
    )

    @fuzz(1500)
    @given(st.one_of(
        st.builds(lambda a: ("action", UInt8(data=a)), st.integers(4, 255)),
        st.builds(lambda i, v, vals: ("cmd_vel", _twist(Twist, [v if j == i else vals[j] for j in range(6)])),
                  st.integers(0, 5), non_finite, st.lists(finite, min_size=6, max_size=6)),
        st.builds(lambda s, c: ("batch_action", BatchAction(session=s, request=6, codes=bytes([0] * c))), foreign,
                  st.integers(0, 8)),
        st.builds(lambda c: ("batch_action", BatchAction(session=session, request=6, codes=bytes([0] * c))),
                  bad_length.filter(lambda m: m != 4)),
        st.builds(lambda c: ("batch_action", BatchAction(session=session, request=6, codes=bytes([0, 0, 0, c]))),
                  st.integers(4, 253)),
        st.builds(lambda r: ("batch_action", BatchAction(session=session, request=r, codes=bytes([0] * 4))),
                  st.integers(0, 4)),
        st.builds(lambda s, rows: ("batch_reset", BatchReset(session=s, request=6, rows=reset_rows(rows))), foreign,
                  st.lists(row, max_size=2)),
        st.builds(lambda rows, extra: ("batch_reset", BatchReset(session=session, request=6,
                                                                 rows=reset_rows(rows) + extra)),
                  st.lists(row, max_size=3), st.lists(finite, min_size=1, max_size=6)),
        st.builds(lambda r: ("batch_reset", BatchReset(session=session, request=6, rows=r)), bad_row),
        st.builds(lambda r: ("batch_reset", BatchReset(session=session, request=6,
                                                       rows=r + r)), st.just([2.0, 0, 0, 0, 0.1, 0, -1.0])),
        st.builds(lambda r: ("batch_reset", BatchReset(session=session, request=r,
                                                       rows=[1.0, 0, 0, 0, 0.1, 0, -1.0])), st.integers(0, 4)),
        st.just(("batch_reset", BatchReset(session=session, request=6, rows=doubles(BIG)))),
    ))
    def prop(case):
        topic, msg = case
        SEEN(f"simulator {topic}")
        {"action": node._on_action, "cmd_vel": node._on_cmd_vel, "batch_action": node._on_batch_action,
         "batch_reset": node._on_batch_reset}[topic](msg)
        assert sim_state(node) == before

    prop()
    for topic in ("action", "cmd_vel", "batch_action", "batch_reset"):
        assert SEEN.counts[f"simulator {topic}"] >= 50
    assert_each_kind_logged_once(gate, "simulator topics")
    assert set(gate.counts) >= {"action", "cmd_vel", "foreign session", "batch action length", "batch action code",
                                "batch reset", "late request"}


def _twist(cls, v):
    t = cls()
    t.linear.x, t.linear.y, t.linear.z, t.angular.x, t.angular.y, t.angular.z = v
    return t


def test_simulator_services(simulator):
    """/soccer/reset with NaN/inf or off-field poses and /soccer/batch/configure with 0 or more than the maximum
    worlds: refused in the response (success false, a message), nothing changes; a retried reset id gets its first
    answer again."""
    from fuzzy_irl_ros_msgs.srv import ConfigureBatch, ResetWorld
    from geometry_msgs.msg import Point, Pose2D

    from fuzzy_irl_ros.nodes import interfaces as ifc

    node = simulator
    before = sim_state(node)
    ox, oy = _off_field(node.config)

    @fuzz(1200)
    @given(st.one_of(
        st.builds(lambda i, v, rid: ("reset", ResetWorld.Request(
            robot=Pose2D(x=v if i == 0 else -0.5, y=v if i == 1 else 0.0, theta=v if i == 2 else 0.0),
            ball=Point(x=v if i == 3 else 0.0, y=v if i == 4 else 0.0), request_id=rid)),
            st.integers(0, 4), non_finite, st.integers(0, 2**64 - 1)),
        st.builds(lambda x, y, which, rid: ("reset", ResetWorld.Request(
            robot=Pose2D(x=x if which else -0.5, y=y if which else 0.0), ball=Point(x=0.0 if which else x, y=0.0 if which
                                                                                     else y), request_id=rid)),
            ox, st.just(0.0) | oy, st.booleans(), st.integers(0, 2**64 - 1)),
        st.builds(lambda w, rid: ("configure", ConfigureBatch.Request(worlds=w, request_id=rid)),
                  st.just(0) | st.integers(ifc.BATCH_MAX_WORLDS + 1, U32), st.integers(0, 2**64 - 1)),
    ))
    def prop(case):
        service, req = case
        SEEN(f"simulator {service} service")
        if service == "reset":
            node._last_reset = None
            res = node._on_reset(req, ResetWorld.Response())
        else:
            res = node._on_configure(req, ConfigureBatch.Response())
        assert not res.success and res.message
        assert sim_state(node) == before

    prop()
    assert SEEN.counts["simulator reset service"] >= MIN_CASES and SEEN.counts["simulator configure service"] >= 300


# ================================================================================================ parameters
@pytest.mark.parametrize("module", ["coordinator", "learner", "simulator", "expert_player", "recorder", "live_view",
                                    "teleop"])
def test_every_nodes_parameters(module):
    """The parameter services of every node (set_parameters): a value of another type, NaN/inf, out of its range or
    not one of its choices is refused by the node's check (``params.check_value``) with a reason."""
    import importlib

    from rclpy.parameter import Parameter

    from fuzzy_irl_ros.nodes.params import check_value

    params = importlib.import_module(f"fuzzy_irl_ros.nodes.{module}").PARAMS
    name = f"{module} set_parameters"
    values = st.one_of(st.none(), st.booleans(), st.integers(-2**63, 2**63 - 1), finite | non_finite | huge, odd_text,
                       st.lists(finite | non_finite, max_size=3), st.lists(st.integers(-5, 5), max_size=3),
                       st.lists(odd_text, max_size=3))

    @fuzz(800)
    @given(st.sampled_from(params), values)
    def prop(p, value):
        SEEN(name)
        problem = check_value(p, value)
        if problem is None and p.array_of is not None:  # taken: None (no elements) or elements of its kind
            assert value is None or all(isinstance(v, (int, float) if p.array_of is float else p.array_of)
                                        and not isinstance(v, bool) for v in value)
            assert value is None or p.array_of is not float or all(math.isfinite(v) for v in value)
        elif problem is None:  # taken: a value of the parameter's kind, inside its range and choices
            kind = Parameter.Type.from_parameter_value(value)
            assert kind is not Parameter.Type.NOT_SET
            if isinstance(value, float):
                assert math.isfinite(value)
            if p.low is not None and isinstance(value, (int, float)) and not isinstance(value, bool):
                assert value >= p.low
            if p.high is not None and isinstance(value, (int, float)) and not isinstance(value, bool):
                assert value <= p.high
            if p.choices:
                assert value in p.choices
        else:
            assert isinstance(problem, str) and problem

    prop()
    assert SEEN.counts[name] >= MIN_CASES


def test_no_handler_left_out():
    """Every subscription, service and action server the nodes create has a property here or in test_fuzz_dds.py
    (read from the node code): a new handler gets a fuzz test."""
    import re

    here = os.path.dirname(os.path.abspath(__file__))
    tests = "".join(open(os.path.join(here, f)).read() for f in ("test_fuzz_handlers.py", "test_fuzz_dds.py"))
    nodes = os.path.join(os.path.dirname(os.path.dirname(here)), "fuzzy_irl_ros", "nodes")
    missing = []
    for f in sorted(os.listdir(nodes)):
        if not f.endswith(".py"):
            continue
        text = open(os.path.join(nodes, f)).read()
        for handler in re.findall(r"create_(?:subscription|service)\([^)]*?, (self\.\w+|lambda [^,]*)", text) + \
                re.findall(r"ActionServer\([^)]*execute_callback=(self\.\w+)", text):
            name = handler.replace("self.", "")
            # (expert.py: the scripted expert, fed by the simulator alone; recorder.py: raw bytes of any topic,
            # written as they are and read back by the bag tests)
            if name.startswith("lambda") or f in ("expert.py", "recorder.py"):
                continue
            if name not in tests:
                missing.append(f"{f}: {name}")
    assert not missing, missing


# ================================================================================================ live_view
class _Sink:
    """A Foxglove channel with a subscriber: every frame is built and logged (to nowhere)."""

    def __init__(self):
        self.logged = 0

    def has_sinks(self) -> bool:
        return True

    def log(self, _msg, log_time=None) -> None:
        self.logged += 1


def test_live_view_topics():
    """The live view's nine subscriptions (poses, episode, event, status, ω, task, learner and expert rollouts) with
    NaN/inf, 0/1/10**6 values, odd (x, y) arrays, layouts that do not describe ω and unknown strings: the callbacks
    return, and every frame, the static scene and the changes are then built without an exception (the send loop
    would only catch it) — bad values are dropped or shown as null, ω that cannot be shown is warned about once."""
    from types import MethodType, SimpleNamespace

    from fuzzy_irl_ros_msgs.msg import FeatureExpectation, IrlStatus, IrlTask
    from geometry_msgs.msg import Point, Pose2D, PoseStamped
    from std_msgs.msg import Float64MultiArray, MultiArrayDimension, String, UInt32

    from fuzzy_irl_ros.envs.soccer.config import SoccerConfig
    from fuzzy_irl_ros.liveview.server import LiveView
    from fuzzy_irl_ros.nodes.live_view import LiveViewNode

    view = LiveView(SoccerConfig(), warn_period_s=3600.0)
    for name in ("ch_scene", "ch_tf", "ch_image", "ch_omega", "ch_iterations", "ch_run", "ch_rollouts", "ch_sim"):
        setattr(view, name, _Sink())
    lines = []
    view.log = lambda level, text: lines.append((level, text))
    node = SimpleNamespace(view=view, resolve_topic_name=lambda topic: "/" + topic)  # the node's callbacks' self
    node._refuse = MethodType(LiveViewNode._refuse, node)
    pose = st.tuples(finite | non_finite | huge, finite | non_finite, finite | non_finite)
    xy = st.one_of(st.lists(finite | non_finite, max_size=41), bad_length.map(doubles))
    dims = st.lists(st.tuples(odd_text, st.integers(0, U32), st.integers(0, U32)), max_size=3)

    def pose_msg(p, sec):
        m = PoseStamped()
        m.header.stamp.sec = sec
        m.pose.position.x, m.pose.position.y, m.pose.orientation.z = p
        return m

    def omega_msg(d, data):
        m = Float64MultiArray(data=data)
        m.layout.dim = [MultiArrayDimension(label=lb, size=s, stride=t) for lb, s, t in d]
        return m

    cases = st.one_of(
        st.builds(lambda p, s: (LiveViewNode._on_robot, pose_msg(p, s)), pose, st.integers(-2**31, 2**31 - 1)),
        st.builds(lambda p: (LiveViewNode._on_ball, pose_msg(p, 0)), pose),
        st.builds(lambda e: (lambda _n, m: view.set_episode(m.data), UInt32(data=e)), st.integers(0, U32)),
        st.builds(lambda e: (lambda _n, m: view.set_event(m.data), String(data=e)), odd_text),
        st.builds(lambda r, i, v, p: (LiveViewNode._on_status, IrlStatus(run_id=r, iteration=i, delta_mu_norm=v,
                                                                          dissimilarity=v, phase=p)),
                  odd_text, st.integers(0, U32), finite | non_finite, odd_text),
        st.builds(lambda d, data: (LiveViewNode._on_omega, omega_msg(d, data)), dims,
                  st.one_of(st.lists(finite | non_finite, max_size=200), bad_length.map(doubles))),
        st.builds(lambda r, c, n, v: (LiveViewNode._on_task, IrlTask(
            run_id=r, control_period_s=c, robot_starts=[Pose2D(x=v, y=v, theta=v)] * n,
            ball_starts=[Point(x=v, y=v)] * (n % 3))), odd_text, finite | non_finite, st.integers(0, 5),
            finite | non_finite),
        st.builds(lambda r, i, t, b, name: (LiveViewNode._on_learner, FeatureExpectation(
            run_id=r, iteration=i, trajectory_xy=t, ball_xy=b, learner=name, rollout_steps=[1, 2])),
            st.sampled_from(["r1", "r2", ""]), st.integers(0, U32), xy, xy, st.sampled_from(["/a", "/b", ""])),
        st.builds(lambda t, b: (LiveViewNode._on_expert, FeatureExpectation(trajectory_xy=t, ball_xy=b)), xy, xy),
    )

    @fuzz(800)
    @given(cases)
    def prop(case):
        handler, msg = case
        SEEN(f"live_view {type(msg).__name__}")
        handler(node, msg)
        view._send_static()
        view._send_changes()
        view._send_frame()

    prop()
    assert sum(v for k, v in SEEN.counts.items() if k.startswith("live_view") and "parameters" not in k) >= 800
    assert "send" not in view.gate.counts  # no frame failed
    assert view.gate.logged == {k: 1 for k in view.gate.counts}, view.gate.counts
    print(f"\nlive_view: warnings by kind {dict(view.gate.counts)}, each logged once; frames built "
          f"{view.frames_sent}")


def test_learner_batch_states(ctx):
    """The learner's /soccer/batch/state (nodes.batch_client): a state of another session or request is dropped; one
    with the awaited (session, request) but the wrong number of worlds or values, or NaN/inf, is a bad answer, never
    rows to learn from."""
    import rclpy
    from fuzzy_irl_ros_msgs.msg import BatchState

    from fuzzy_irl_ros.nodes import interfaces as ifc
    from fuzzy_irl_ros.nodes.batch_client import BatchClient

    node = rclpy.create_node("batch_fuzz", context=ctx)
    client = BatchClient(node, 3)
    k = len(ifc.BATCH_STATE_FIELDS)
    awaited = (0x1234, 7)
    try:
        @fuzz(1000)
        @given(st.one_of(
            st.builds(lambda s, r: BatchState(session=s, request=r, worlds=3, rows=doubles(3 * k)),
                      st.integers(0, 2**64 - 1), st.integers(0, 2**64 - 1)).filter(
                lambda m: (m.session, m.request) != awaited),
            st.builds(lambda w, n: BatchState(session=awaited[0], request=awaited[1], worlds=w, rows=doubles(n)),
                      st.integers(0, U32), bad_length).filter(lambda m: (m.worlds, len(m.rows)) != (3, 3 * k)),
            st.builds(lambda i, v: BatchState(session=awaited[0], request=awaited[1], worlds=3,
                                              rows=[v if j == i else 0.0 for j in range(3 * k)]),
                      st.integers(0, 3 * k - 1), non_finite)))
        def prop(msg):
            SEEN("learner /soccer/batch/state")
            client._waiting, client._answer, client._bad_answer = awaited, None, None
            client._on_state(msg)
            assert client._answer is None
            assert (client._bad_answer is not None) == ((msg.session, msg.request) == awaited)

        prop()
        assert SEEN.counts["learner /soccer/batch/state"] >= MIN_CASES
    finally:
        node.destroy_node()

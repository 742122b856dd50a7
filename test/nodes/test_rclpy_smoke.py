"""rclpy works in this venv, on loopback, with our custom interfaces."""
from __future__ import annotations

import os
import subprocess
import sys
import textwrap
import time

import pytest

rclpy = pytest.importorskip("rclpy")

from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.qos import QoSDurabilityPolicy, QoSProfile, QoSReliabilityPolicy  # noqa: E402
from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402
from std_msgs.msg import String  # noqa: E402

pytestmark = pytest.mark.ros  # starts ROS 2 nodes or processes (DDS on loopback)

RELIABLE = QoSProfile(
    depth=50,
    reliability=QoSReliabilityPolicy.RELIABLE,
    durability=QoSDurabilityPolicy.VOLATILE,
)


def _spin_until(executor, predicate, timeout=15.0, on_tick=None):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and not predicate():
        if on_tick is not None:
            on_tick()
        executor.spin_once(timeout_sec=0.05)
    return predicate()


def test_env_is_loopback(ros_env, ros_domain_id):
    assert os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    assert int(os.environ["ROS_DOMAIN_ID"]) == ros_domain_id
    assert 1 <= ros_domain_id <= 101
    assert ros_env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    assert ros_env["ROS_DOMAIN_ID"] == str(ros_domain_id)
    assert sys.prefix in ros_env["AMENT_PREFIX_PATH"].split(os.pathsep)


def test_rosenv_helpers_do_not_import_rclpy():
    code = textwrap.dedent(
        """
        import os, sys
        os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "SUBNET"
        os.environ["ROS_STATIC_PEERS"] = "127.0.0.1"
        from fuzzy_irl_ros import rosenv
        rosenv.prepare_node_env()  # a node keeps the user's network settings
        assert os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SUBNET"
        assert os.environ["ROS_STATIC_PEERS"] == "127.0.0.1"
        assert os.environ["AMENT_PREFIX_PATH"].split(os.pathsep)[0] == sys.prefix
        assert "SUBNET" in rosenv.network_summary()
        env = rosenv.loopback_env(5)  # a private graph's child: loopback only, no static peers
        assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST" and "ROS_STATIC_PEERS" not in env
        ids = [rosenv.unique_domain_id(salt=i) for i in range(5)]
        assert len(set(ids)) == 5 and all(1 <= i <= 101 for i in ids), ids
        env = rosenv.loopback_env(7, base={"ROS_LOCALHOST_ONLY": "1", "PATH": "/bin"})
        assert env["ROS_DOMAIN_ID"] == "7" and "ROS_LOCALHOST_ONLY" not in env
        assert env["AMENT_PREFIX_PATH"].split(os.pathsep)[0] == sys.prefix
        try:
            rosenv.loopback_env(0)
        except ValueError:
            pass
        else:
            raise AssertionError("domain 0 accepted")
        assert "rclpy" not in sys.modules
        print("ok")
        """
    )
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=root, capture_output=True, text=True, timeout=60
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().endswith("ok")


def test_two_nodes_pub_sub_string(rclpy_context):
    ctx = rclpy_context
    talker = rclpy.create_node("smoke_talker", context=ctx)
    listener = rclpy.create_node("smoke_listener", context=ctx)
    executor = SingleThreadedExecutor(context=ctx)
    try:
        received = []
        listener.create_subscription(String, "smoke_chatter", lambda m: received.append(m.data), RELIABLE)
        pub = talker.create_publisher(String, "smoke_chatter", RELIABLE)
        executor.add_node(talker)
        executor.add_node(listener)
        count = [0]

        def tick():
            count[0] += 1
            pub.publish(String(data=f"hello {count[0]}"))

        assert _spin_until(executor, lambda: len(received) >= 3, on_tick=tick), "no messages received"
        assert all(r.startswith("hello ") for r in received)
    finally:
        executor.shutdown()
        talker.destroy_node()
        listener.destroy_node()


def test_reward_weights_serialization_round_trip():
    from fuzzy_irl_ros_msgs.msg import FeatureExpectation, IrlStatus, RewardWeights

    msg = RewardWeights()
    msg.header.frame_id = "map"
    msg.header.stamp.sec = 12
    msg.header.stamp.nanosec = 345
    msg.iteration = 7
    msg.method = "ensemble_fuzzy"
    msg.dimension_names = ["angle", "distance"]
    msg.grid_shape = [3, 4]
    msg.weights = [0.5 * i - 1.0 for i in range(12)]
    data = serialize_message(msg)
    assert isinstance(data, bytes) and len(data) > 0
    back = deserialize_message(data, RewardWeights)
    assert back == msg
    assert list(back.grid_shape) == [3, 4]
    assert list(back.weights) == pytest.approx(msg.weights)

    st = IrlStatus(iteration=2, method="m", delta_mu_norm=0.25, matched=True, phase=IrlStatus.PHASE_MATCHED)
    assert deserialize_message(serialize_message(st), IrlStatus) == st
    assert IrlStatus.PHASE_WAITING_FOR_DEMONSTRATIONS == "waiting_for_demonstrations"
    assert IrlStatus.PHASE_LEARNING == "learning"
    assert IrlStatus.PHASE_FAILED == "failed"

    fe = FeatureExpectation(
        source=FeatureExpectation.SOURCE_LEARNER,
        iteration=3,
        mu=[0.1, 0.2],
        episodes=5,
        matched=False,
        trajectory_xy=[0.0, 0.0, 1.0, 0.5],
        trajectory_cells=[0, 1],
    )
    assert deserialize_message(serialize_message(fe), FeatureExpectation) == fe
    assert FeatureExpectation.SOURCE_EXPERT == "expert"


def test_reset_world_service_types():
    from fuzzy_irl_ros_msgs.srv import ResetWorld

    req = ResetWorld.Request(randomize=True, seed=42)
    req.robot.x, req.robot.y, req.robot.theta = 1.0, 2.0, 0.5
    req.ball.x = 3.0
    assert deserialize_message(serialize_message(req), ResetWorld.Request) == req
    resp = ResetWorld.Response(success=True, message="ok")
    assert deserialize_message(serialize_message(resp), ResetWorld.Response) == resp


def test_custom_msg_from_subprocess_publisher(rclpy_context, ros_env):
    """A subprocess (inheriting the loopback env) publishes RewardWeights; we receive it."""
    from fuzzy_irl_ros_msgs.msg import RewardWeights

    topic = f"smoke_weights_{os.getpid()}"
    code = textwrap.dedent(
        f"""
        import time, rclpy
        from rclpy.qos import QoSProfile, QoSReliabilityPolicy
        from fuzzy_irl_ros_msgs.msg import RewardWeights
        rclpy.init()
        node = rclpy.create_node("smoke_sub_talker")
        pub = node.create_publisher(RewardWeights, "{topic}",
                                    QoSProfile(depth=10, reliability=QoSReliabilityPolicy.RELIABLE))
        deadline = time.monotonic() + 20
        i = 0
        while time.monotonic() < deadline:
            i += 1
            pub.publish(RewardWeights(iteration=i, method="sub", grid_shape=[2], weights=[1.0, -1.0]))
            rclpy.spin_once(node, timeout_sec=0.05)
        """
    )
    proc = subprocess.Popen(
        [sys.executable, "-c", code], env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    node = rclpy.create_node("smoke_weights_listener", context=rclpy_context)
    executor = SingleThreadedExecutor(context=rclpy_context)
    try:
        got = []
        node.create_subscription(RewardWeights, topic, got.append, RELIABLE)
        executor.add_node(node)
        ok = _spin_until(executor, lambda: len(got) >= 2 or proc.poll() is not None, timeout=25.0)
        assert ok and got, f"nothing received; subprocess rc={proc.poll()} stderr={proc.stderr.read() if proc.poll() is not None else ''}"
        assert got[0].method == "sub" and list(got[0].weights) == [1.0, -1.0]
    finally:
        executor.shutdown()
        node.destroy_node()
        proc.kill()
        proc.wait(timeout=10)

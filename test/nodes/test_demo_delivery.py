"""A replayed recording reaches a subscriber whose callbacks fall behind, every message of it.

Measured before the fix: with the player at rate 0 on a loaded machine, the coordinator's keep-last-100
reader queue was overwritten and episodes lost their last poses — the goals of the scoring match (and,
as easily, poses before the first touch). The coordinator now reads demonstrations with
``interfaces.DEMONSTRATION_STREAM`` (a queue as deep as a recording), and the player keeps every message
until every subscriber acknowledged it.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time

import pytest

rclpy = pytest.importorskip("rclpy")

from geometry_msgs.msg import PoseStamped  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402

from fuzzy_irl_ros.bagio import BagReader  # noqa: E402
from fuzzy_irl_ros.nodes import interfaces as ifc  # noqa: E402
from fuzzy_irl_ros.resources import data_path  # noqa: E402

pytestmark = pytest.mark.ros  # starts ROS 2 nodes or processes (DDS on loopback)

FUZZY_IRL = os.path.join(os.path.dirname(sys.executable), "fuzzy-irl")
BAG = data_path("bags", "soccer_expert_demo")
SLOW_CALLBACK_S = 0.005  # a callback 5 ms long: the player publishes far faster than this reader takes


@pytest.mark.slow
def test_a_lagging_reader_gets_every_pose_of_a_rate_0_replay(rclpy_context):
    expected = {t: c for t, (_type, c) in BagReader(BAG).topics().items() if t.endswith("_pose")}
    assert expected and all(c > 300 for c in expected.values())  # more than the old queue depth, many times
    node = rclpy.create_node("lagging_reader", context=rclpy_context)
    got = {t: 0 for t in expected}

    def slow(topic):
        def callback(_msg):
            time.sleep(SLOW_CALLBACK_S)
            got[topic] += 1
        return callback

    for topic in expected:
        node.create_subscription(PoseStamped, "/demo" + topic, slow(topic), ifc.DEMONSTRATION_STREAM)
    executor = SingleThreadedExecutor(context=rclpy_context)
    executor.add_node(node)
    env = dict(os.environ)
    assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    player = subprocess.Popen([FUZZY_IRL, "expert_player", "--ros-args", "-p", f"bag:={BAG}", "-p", "rate:=0.0",
                               "-p", "wait_for_subscribers:=1", "-p", "wait_topics:=[/soccer/robot_pose]"],
                              env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        deadline = time.monotonic() + 120.0
        while got != expected and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        out, _ = player.communicate(timeout=90)
    finally:
        if player.poll() is None:
            player.kill()
        executor.shutdown()
        node.destroy_node()
    assert got == expected, out
    assert player.returncode == 0 and "every subscriber acknowledged them" in out, out

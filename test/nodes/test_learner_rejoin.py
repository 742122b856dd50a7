"""A learner that appears or restarts mid-run gets the current task and request at once, not at the next re-send.

The race behind "a restarted learner logged ready and then received no task or request": the task and the request
are latched (transient local), but a reader that joins late gets the latched sample only through the reliable
protocol's repair (measured here: 0–4.5 s after the reader starts, whether or not the writer publishes again on
its own match), and if that sample is lost the reader waits for the coordinator's next re-send
(``request_retry_s``). The coordinator now publishes the task and the request again whenever a new reader matches
them. Made deterministic here: a reader that never gets the latched sample (volatile durability, as a lost first
message leaves it) joins a run whose coordinator re-sends only every 60 s; it must have both within 10 s.
"""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.ros  # starts ROS 2 nodes or processes (DDS on loopback)

EXE = str(Path(sys.prefix) / "bin" / "fuzzy-irl")


def test_a_late_reader_without_the_latched_sample_gets_the_task_and_request_at_once(fresh_ros_env, tmp_path):
    import rclpy
    from fuzzy_irl_ros_msgs.msg import IrlStatus, IrlTask, RewardWeights
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    from fuzzy_irl_ros.nodes import interfaces as ifc

    from test_nodes_irl import _feed_demos

    log = open(tmp_path / "coordinator.log", "w")
    coordinator = subprocess.Popen([EXE, "coordinator", "--ros-args", "-p", "demo_episodes:=2", "-p", "demo_idle_s:=0.5",
                                    "-p", "status_period_s:=0.3", "-p", "request_retry_s:=60.0"],
                                   env=fresh_ros_env, stdout=log, stderr=subprocess.STDOUT)
    ctx = Context()
    rclpy.init(context=ctx, domain_id=int(fresh_ros_env["ROS_DOMAIN_ID"]))
    node = rclpy.create_node("rejoin_test", context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)

    def spin_until(cond, timeout):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            ex.spin_once(timeout_sec=0.05)
            if cond():
                return True
        return False

    try:
        status = []
        node.create_subscription(IrlStatus, ifc.STATUS, status.append, ifc.LATCHED)
        _feed_demos(node, spin_until)
        assert spin_until(lambda: status and status[-1].phase == "learning", 60), (tmp_path / "coordinator.log").read_text()
        run_id = status[-1].run_id
        time.sleep(2.0)  # the run's own publications are long done; the next re-send is ~60 s away
        volatile = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
        tasks, requests = [], []
        joined = time.monotonic()
        node.create_subscription(IrlTask, ifc.IRL_TASK, tasks.append, volatile)
        node.create_subscription(RewardWeights, ifc.REWARD_WEIGHTS_FULL, requests.append, volatile)
        assert spin_until(lambda: tasks and requests, 10.0), (
            f"a late reader got {len(tasks)} tasks and {len(requests)} requests in 10 s")
        print(f"task and request {time.monotonic() - joined:.2f} s after the reader joined")
        assert tasks[-1].run_id == run_id and (requests[-1].run_id, requests[-1].iteration) == (run_id, 1)
    finally:
        coordinator.send_signal(signal.SIGINT)
        try:
            coordinator.wait(10)
        except subprocess.TimeoutExpired:
            coordinator.kill()
        log.close()
        ex.shutdown()
        node.destroy_node()
        ctx.try_shutdown()

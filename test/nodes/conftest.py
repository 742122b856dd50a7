"""Fixtures of the node tests that build nodes in this process."""

from __future__ import annotations

import threading

import pytest


@pytest.fixture
def sim(fresh_ros_env):
    """(simulator node, client node) in one context of the test's own domain, spun by a background executor."""
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import MultiThreadedExecutor

    from fuzzy_irl_ros.nodes.simulator import SimulatorNode

    ctx = Context()
    rclpy.init(context=ctx, domain_id=int(fresh_ros_env["ROS_DOMAIN_ID"]))
    simulator = SimulatorNode(context=ctx)
    client = rclpy.create_node("retry_client", context=ctx)
    ex = MultiThreadedExecutor(num_threads=2, context=ctx)
    ex.add_node(simulator)
    ex.add_node(client)
    spinner = threading.Thread(target=ex.spin, daemon=True)
    spinner.start()
    try:
        yield simulator, client
    finally:
        ex.shutdown(timeout_sec=2.0)
        simulator.destroy_node()
        client.destroy_node()
        ctx.try_shutdown()
        spinner.join(timeout=5.0)

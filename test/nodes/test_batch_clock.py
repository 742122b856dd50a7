"""Sim time moves while the learner trains: in lockstep mode every batch step advances the simulator's clock one
control period and /clock is published (throttled), so nodes on ``use_sim_time`` stamp their messages with a time
that moves (before, the clock stood at 0 in batched mode: every stamp of a run on sim time was 0)."""

from __future__ import annotations

import time

import pytest

pytestmark = pytest.mark.ros  # builds ROS 2 nodes (DDS on loopback, a domain of its own)


def test_batch_steps_advance_sim_time_and_clock_followers_see_it(sim):
    import rclpy
    from rclpy.parameter import Parameter
    from rosgraph_msgs.msg import Clock

    from fuzzy_irl_ros.nodes import interfaces as ifc
    from fuzzy_irl_ros.nodes.batch_client import BatchClient

    simulator, node = sim
    clocks = []
    node.create_subscription(Clock, ifc.CLOCK, lambda m: clocks.append(ifc.stamp_ns(m.clock)), 10)
    follower = rclpy.create_node("clock_follower", context=node.context,
                                 parameter_overrides=[Parameter("use_sim_time", value=True)])
    simulator.executor.add_node(follower)
    client = BatchClient(node, worlds=2, timeout=6.0)
    client.wait_for_simulator(timeout=20.0)
    client.configure()
    period_ns = int(round(simulator.config.dt * simulator.config.substeps * 1e9))
    t0 = time.monotonic()
    steps = 0
    while time.monotonic() - t0 < 0.5:
        client.step([0, ifc.BATCH_HOLD])
        steps += 1
    client.hold()  # a batch that steps no world leaves the time
    assert simulator.sim_ns == steps * period_ns
    deadline = time.monotonic() + 5
    while time.monotonic() < deadline and (not clocks or follower.get_clock().now().nanoseconds == 0):
        time.sleep(0.05)
    assert clocks and clocks == sorted(clocks) and 0 < clocks[-1] <= steps * period_ns
    assert len(clocks) < steps  # throttled: not one /clock per batch step
    assert follower.get_clock().now().nanoseconds > 0  # a node on sim time stamps with a moving time

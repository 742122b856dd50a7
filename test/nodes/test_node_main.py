"""``nodes._node_main.run_node``: a context shut down without waking the executor still ends the spin.

rclpy's SIGINT handler wakes the executor and shuts the context down from its own thread; an executor that woke
before the shutdown and waited again with no timeout waited forever (the realtime simulator did, about one SIGINT
in ten). Here the shutdown comes with no wake-up at all, from a thread, the worst case of that race.
"""

from __future__ import annotations

import subprocess
import sys
import textwrap
import time

import pytest

pytestmark = pytest.mark.ros  # starts ROS 2 nodes or processes (DDS on loopback)

SCRIPT = textwrap.dedent("""
    import threading
    import rclpy
    from rclpy.node import Node
    from fuzzy_irl_ros.nodes._node_main import FinishMixin, run_node

    class Quiet(FinishMixin, Node):  # no timers, no subscriptions: nothing but the shutdown could wake the wait
        NODE_NAME = "quiet"

        def __init__(self):
            super().__init__(self.NODE_NAME)
            # rcl's shutdown alone (the C++ call under rclpy's Context.shutdown): no guard condition is triggered
            handle = self.context.handle
            threading.Timer(1.0, handle.shutdown).start()

    raise SystemExit(run_node(Quiet, ["quiet"]))
""")


def test_spin_ends_when_the_context_goes_down_without_a_wake_up(ros_env):
    t0 = time.monotonic()
    proc = subprocess.run([sys.executable, "-c", SCRIPT], env=ros_env, capture_output=True, text=True, timeout=60)
    took = time.monotonic() - t0
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "Traceback" not in proc.stderr, proc.stderr
    assert took < 15.0, took

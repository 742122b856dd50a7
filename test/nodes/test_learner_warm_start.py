"""The run's reading reaches the learner: whether Q is kept across IRL iterations is the task's ``warm_start``
(the coordinator's reading: ``paper`` re-learns Q from zero in every iteration, ``ours`` keeps it), not a
parameter of the learner (before, ``fuzzy-irl run --reading paper`` trained exactly as ``--reading ours``)."""

from __future__ import annotations

import numpy as np
import pytest

pytestmark = pytest.mark.ros  # builds a ROS 2 node (no traffic)


@pytest.fixture
def learner(fresh_ros_env, tmp_path):
    import rclpy
    from rclpy.context import Context
    from rclpy.parameter import Parameter

    from fuzzy_irl_ros.nodes.learner import LearnerNode

    ctx = Context()
    rclpy.init(context=ctx, domain_id=int(fresh_ros_env["ROS_DOMAIN_ID"]))
    node = LearnerNode(context=ctx, parameter_overrides=[
        Parameter("state_file", value=str(tmp_path / "learner_state.json"))])
    try:
        yield node
    finally:
        node.close()
        node.destroy_node()
        ctx.try_shutdown()


@pytest.mark.parametrize("reading", ["paper", "ours"])
def test_the_tasks_warm_start_decides_whether_q_starts_from_zero(learner, reading):
    from fuzzy_irl_ros_msgs.msg import IrlTask
    from geometry_msgs.msg import Point, Pose2D

    from fuzzy_irl_ros.coordination.requests import Job, Request
    from fuzzy_irl_ros.coordination.worker import SimulatorUnavailable
    from fuzzy_irl_ros.engine.readings import get_reading
    from fuzzy_irl_ros.envs.soccer import SoccerConfig
    from fuzzy_irl_ros.nodes.task_msgs import RunTask, task_from_message, task_message
    from fuzzy_irl_ros.tasks.soccer import SoccerSettings, SoccerTask, soccer_grid

    assert "warm_start" not in learner.list_parameters([], 0).names  # the coordinator's, not the learner's
    cfg = SoccerConfig()
    starts = [((-0.5, 0.0, 0.0), (0.0, 0.0)), ((-0.5, 0.2, 0.0), (0.0, 0.2))]
    task = SoccerTask(cfg, SoccerSettings(n_demos=2), starts, [], [10, 10], soccer_grid(cfg))
    warm = get_reading(reading).warm_start
    run = task_from_message(task_message(IrlTask, Pose2D, Point, RunTask("r1", "fuzzy", 0.9, True, task,
                                                                         warm_start=warm)))
    agent = learner._agent_for(run)
    agent.q[:] = 1.0  # what the iterations before learned

    def no_simulator(space):
        raise SimulatorUnavailable("no simulator in this test")

    learner._worlds = no_simulator  # the iteration stops right after its start
    with pytest.raises(SimulatorUnavailable):
        learner._iteration(Job(run, Request("r1", 2, np.zeros(180))), agent)
    assert np.all(agent.q == (1.0 if warm else 0.0))

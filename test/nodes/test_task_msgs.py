"""IrlTask ⇄ SoccerTask (nodes/task_msgs.py): everything a learner must agree on survives the wire, for the
paper's task and the goal-aware scoring task, and a malformed task names its bad field."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

pytest.importorskip("rclpy")

from fuzzy_irl_ros_msgs.msg import IrlTask  # noqa: E402
from geometry_msgs.msg import Point, Pose2D  # noqa: E402

from fuzzy_irl_ros.envs.soccer import SoccerConfig  # noqa: E402
from fuzzy_irl_ros.nodes.task_msgs import RunTask, task_from_message, task_message  # noqa: E402
from fuzzy_irl_ros.tasks.soccer import SoccerSettings, demonstrations_task, task_from_episodes  # noqa: E402

CONFIG = SoccerConfig.from_yaml()


def recorded_task(**settings):
    """A task as the coordinator makes it: from episodes (robot poses, ball positions), not from demos."""
    demos = demonstrations_task(CONFIG, SoccerSettings()).demos
    return task_from_episodes(CONFIG, SoccerSettings(**settings), [(d.robot_pose, d.ball) for d in demos])


def round_trip(task):
    return task_from_message(task_message(IrlTask, Pose2D, Point, RunTask("abc", "fuzzy", 0.9, True, task))).task


def test_the_paper_task_round_trips():
    task = recorded_task()
    back = round_trip(task)
    assert back.space.name == "paper" and back.grid.n_features == 180
    assert back.starts == task.starts and back.expert_touch_steps == task.expert_touch_steps
    assert back.goal_steps == task.goal_steps == [46, 53, 75]  # T_G from the recorded balls
    assert back.settings.match == "touch" and back.settings.exploring_starts == 0


def test_the_goal_task_round_trips_with_its_state_match_and_exploring_starts():
    task = recorded_task(state="goal", match="score", bearing_bins=12, exploring_starts=50, score_factor=1.4)
    msg = task_message(IrlTask, Pose2D, Point, RunTask("abc", "fuzzy", 0.9, True, task))
    assert list(msg.dimension_names) == ["angle", "distance", "bearing"] and list(msg.grid_shape) == [18, 10, 12]
    back = task_from_message(msg).task
    assert back.space.goal_aware and back.grid.n_features == 2160
    assert back.settings.match == "score" and back.settings.score_factor == 1.4
    assert back.score_caps == task.score_caps == [65, 75, 105]
    assert back.exploring == task.exploring and len(back.exploring) == 50  # the same seeded exploring starts
    assert back.training_starts(6, 2) == task.training_starts(6, 2)
    # the learner's state of a pose pair is the coordinator's (the goal centre travels in the message)
    pose, ball = task.starts[0]
    assert back.space.state(pose, ball) == task.space.state(pose, ball)
    x = task.expert_states[0][-1]
    assert back.cell(x) == task.cell(x) and np.array_equal(back.grid.phi(x), task.grid.phi(x))


@pytest.mark.parametrize("field, value, words", [
    ("dimension_names", ["angle", "bearing"], "grid"),
    ("grid_shape", [18, 10, 0], "bearing bins"),
    ("match", "nearly", "match"),
    ("score_factor", 0.0, "score_factor"),
    ("expert_goal_steps", [46, -1, 75], "scoring match needs"),
])
def test_a_malformed_goal_task_names_its_field(field, value, words):
    task = recorded_task(state="goal", match="score")
    msg = task_message(IrlTask, Pose2D, Point, RunTask("abc", "fuzzy", 0.9, True, task))
    setattr(msg, field, value)
    with pytest.raises(ValueError, match=words):
        task_from_message(msg)


def test_scoring_needs_every_demonstration_to_score():
    task = recorded_task(match="score")
    broken = dataclasses.replace(task, goal_steps=[46, None, 75])
    with pytest.raises(ValueError, match="every demonstration to score"):
        broken.expert_goal_steps  # noqa: B018

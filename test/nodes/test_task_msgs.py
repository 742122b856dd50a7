"""IrlTask ⇄ SoccerTask and FeatureExpectation ⇄ SoccerEvaluation (nodes/task_msgs.py): everything a learner must
agree on survives the wire, for the paper's task and the goal-aware scoring task; a learner's answer reaches the
coordinator's match test as it was; a malformed task or answer names its bad field."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

pytest.importorskip("rclpy")

from fuzzy_irl_ros_msgs.msg import FeatureExpectation, IrlTask  # noqa: E402
from geometry_msgs.msg import Point, Pose2D  # noqa: E402

from fuzzy_irl_ros.engine.episodes import Rollout  # noqa: E402
from fuzzy_irl_ros.envs.soccer.config import SoccerConfig  # noqa: E402
from fuzzy_irl_ros.nodes.task_msgs import (  # noqa: E402
    RunTask,
    evaluation_from_message,
    evaluation_message,
    task_from_message,
    task_message,
)
from fuzzy_irl_ros.tasks.soccer.evaluation import expert_evaluation, with_play_outs  # noqa: E402
from fuzzy_irl_ros.tasks.soccer.settings import SoccerSettings  # noqa: E402
from fuzzy_irl_ros.tasks.soccer.task import demonstrations_task, task_from_episodes  # noqa: E402
from fuzzy_irl_ros.tasks.soccer.worlds import Frame  # noqa: E402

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


# ------------------------------------------------------------------ evaluations on the wire
def _rollouts(task, reach=(0, 0, 0)):
    """The expert's own states as greedy rollouts (touching), each ``reach`` steps longer (a later touch)."""
    out = []
    for states, (robots, balls), extra in zip(task.expert_states, task.expert_episodes, reach):
        n = len(states)
        frames = [Frame(tuple(r), tuple(b)) for r, b in zip(robots[:n], balls[:n])]
        out.append(Rollout(list(states) + [states[-1]] * extra, absorbed=True, infos=frames + frames[-1:] * extra))
    return out


def _fields(ev):
    return (ev.mu.tolist(), ev.touched, ev.touch_steps, ev.touch_cells, ev.goal_steps, ev.cell_paths[:1],
            ev.shown_paths())


def test_a_learners_evaluation_round_trips_through_its_message():
    task = recorded_task()
    ev = task.evaluation(_rollouts(task, (0, 2, 0)), 0.9, fuzzy=True)
    msg = evaluation_message(FeatureExpectation, ev, source=FeatureExpectation.SOURCE_LEARNER, run_id="r1",
                             iteration=4, matched=task.matches(ev), learner="/x/learner")
    assert (msg.source, msg.run_id, msg.iteration, msg.learner, msg.episodes) == ("learner", "r1", 4, "/x/learner", 3)
    assert list(msg.rollout_goal_steps) == []  # a touch task: not played on
    back = evaluation_from_message(msg, task)
    assert _fields(back) == _fields(ev) and back.cell_paths == ev.cell_paths[:1]
    assert back.learner == "/x/learner" and back.learner_matched is task.matches(ev) is True
    assert back.goal_reached == ev.goal_reached and back.steps == ev.steps
    assert task.matches(back) == task.matches(ev)  # the coordinator's test sees what the learner's saw
    late = task.evaluation(_rollouts(task, (0, 30, 0)), 0.9, fuzzy=True)
    assert not task.matches(evaluation_from_message(
        evaluation_message(FeatureExpectation, late, source="learner", run_id="r1", iteration=5), task))


def test_a_scoring_learners_steps_to_the_goal_round_trip_none_as_minus_one():
    task = recorded_task(match="score")
    ev = task.evaluation(_rollouts(task), 0.9, fuzzy=False)
    played = _rollouts(task)
    played[1].after = [Frame((0.0, 0.0, 0.0), (1.2, 0.0), "goal")] * 10  # start 1 scores 10 steps after its touch
    played[1].actions = [0] * (len(played[1].states) - 1 + 10)
    ev = with_play_outs(ev, played)
    assert ev.goal_steps == [None, task.expert_touch_steps[1] + 10, None]
    msg = evaluation_message(FeatureExpectation, ev, source="learner", run_id="r1", iteration=1)
    assert list(msg.rollout_goal_steps) == [-1, task.expert_touch_steps[1] + 10, -1]
    back = evaluation_from_message(msg, task)
    assert _fields(back) == _fields(ev) and not task.matches(back)
    assert task.matches(dataclasses.replace(back, goal_steps=list(task.score_caps)))


def test_the_experts_message_is_its_evaluations():
    task = recorded_task(match="score")
    mu = task.expert_mu(0.9, True)
    msg = evaluation_message(FeatureExpectation, expert_evaluation(task, mu), source="expert", run_id="r1")
    assert msg.iteration == 0 and list(msg.mu) == mu.tolist() and list(msg.rollout_touched) == [True] * 3
    assert list(msg.rollout_steps) == task.expert_touch_steps and list(msg.rollout_goal_steps) == [46, 53, 75]
    assert list(msg.rollout_final_cells) == [c[-1] for c in task.expert_cells]
    assert list(msg.trajectory_cells) == task.expert_cells[0]
    robots, balls = task.expert_episodes[0]
    assert list(msg.trajectory_xy) == [v for r in robots for v in r[:2]] and len(msg.ball_xy) == 2 * len(balls)


@pytest.mark.parametrize("field, value, words", [
    ("mu", [0.0] * 179, "180"),
    ("mu", [float("nan")] * 180, "finite|nan|NaN"),
    ("rollout_touched", [True, True], "rollout outcomes for 3 starts|expected 3"),
    ("rollout_goal_steps", [], "steps to the goal for 0 starts"),
])
def test_a_malformed_answer_names_its_field(field, value, words):
    task = recorded_task(match="score")
    ev = with_play_outs(task.evaluation(_rollouts(task), 0.9, fuzzy=False), _rollouts(task))
    msg = evaluation_message(FeatureExpectation, ev, source="learner", run_id="r1", iteration=1)
    evaluation_from_message(msg, task)  # as sent: fine
    setattr(msg, field, value)
    with pytest.raises(ValueError, match=words):
        evaluation_from_message(msg, task)


@pytest.mark.parametrize("warm", [True, False])
def test_the_runs_warm_start_reaches_the_learner(warm):
    task = recorded_task()
    msg = task_message(IrlTask, Pose2D, Point, RunTask("abc", "fuzzy", 0.9, True, task, warm_start=warm))
    assert msg.warm_start is warm and task_from_message(msg).warm_start is warm


def test_the_learners_lockstep_speed_travels_in_its_answer():
    task = recorded_task()
    ev = expert_evaluation(task, task.expert_mu(0.9, True))
    msg = evaluation_message(FeatureExpectation, ev, source="learner", run_id="abc", iteration=3, steps_per_s=1234.5)
    assert msg.lockstep_steps_per_s == 1234.5


def test_the_run_logics_phases_are_the_status_messages():
    from fuzzy_irl_ros_msgs.msg import IrlStatus

    from fuzzy_irl_ros.coordination import run

    assert {run.PHASE_WAITING, run.PHASE_LEARNING, run.PHASE_MATCHED, run.PHASE_FAILED, run.PHASE_CANCELED} == {
        getattr(IrlStatus, name) for name in dir(IrlStatus) if name.startswith("PHASE_")}


GOAL_CASES = {  # goal fields -> the settings they give, or the reason they are refused
    (): {},
    (("method", "projection"), ("gamma", 0.5), ("max_iterations", 7), ("seed", 3), ("fuzzy_features", 0)):
        {"method": "projection", "gamma": 0.5, "max_iterations": 7, "seed": 3, "fuzzy_features": False},
    (("gamma", -1.0), ("seed", -1), ("max_iterations", 0), ("fuzzy_features", -1)): {},  # the defaults: parameters
    (("gamma", 1.5),): "gamma must be in [0.0, 1.0), got 1.5",
    (("gamma", float("nan")),): "gamma must be a finite number, got nan",
    (("gamma", float("inf")),): "gamma must be a finite number, got inf",
    (("max_iterations", -5),): "max_iterations must be > 0 (0: the parameter), got -5",
    (("fuzzy_features", 5),): "fuzzy_features must be 1 (fuzzy), 0 (one-hot) or -1 (the parameter), got 5",
    (("method", "maxent"),): "method must be one of projection, ensemble, dissimilarity, fuzzy, got 'maxent'",
    (("reading", "nope"),): "reading must be one of paper, ours, extended, got 'nope'",
    (("seed", 2**40),): "seed must be in [0, 2147483647], got 1099511627776",
}


@pytest.mark.parametrize("fields", list(GOAL_CASES), ids=lambda f: ",".join(f"{k}={v}" for k, v in f) or "none")
def test_a_goals_fields_over_the_parameters(fields):
    from fuzzy_irl_ros_msgs.action import RunIrl

    from fuzzy_irl_ros.coordination.run import RUN_SETTINGS
    from fuzzy_irl_ros.nodes.coordinator import PARAMS
    from fuzzy_irl_ros.nodes.params import check_value
    from fuzzy_irl_ros.nodes.task_msgs import goal_settings

    specs = {p.name: p for p in PARAMS}
    params = {name: specs[name].default for name in RUN_SETTINGS}
    expected = GOAL_CASES[fields]
    goal = RunIrl.Goal(**dict(fields))
    check = lambda name, value: check_value(specs[name], value)  # noqa: E731
    if isinstance(expected, str):
        with pytest.raises(ValueError) as exc:
            goal_settings(goal, params, check)
        assert str(exc.value) == expected
    else:
        assert goal_settings(goal, params, check) == {**params, **expected}

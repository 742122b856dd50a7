"""tasks.soccer.match: the frontal-touch and scoring matches with hand-worked numbers, and ``matches`` picking the
task's."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from fuzzy_irl_ros.engine.episodes import Rollout
from fuzzy_irl_ros.envs.soccer.config import SoccerConfig
from fuzzy_irl_ros.tasks.soccer.evaluation import SoccerEvaluation, with_play_outs
from fuzzy_irl_ros.tasks.soccer.match import (
    MATCH_TESTS,
    front_angle_bins,
    frontal_touch_match,
    goal_caps,
    match_caps,
    matches,
    scoring_match,
    steps_to_goal,
)
from fuzzy_irl_ros.tasks.soccer.settings import SoccerSettings
from fuzzy_irl_ros.tasks.soccer.task import demonstrations_task
from fuzzy_irl_ros.tasks.soccer.worlds import Frame

CONFIG = SoccerConfig()


def _evaluation(**fields) -> SoccerEvaluation:
    """An evaluation with the given rollout outcomes (μ and the trajectory do not matter here)."""
    return SoccerEvaluation(np.zeros(0), [], True, 0, **fields)


@pytest.fixture(scope="module")
def task():
    return demonstrations_task(CONFIG, SoccerSettings())


def test_match_caps_hand_worked():
    assert match_caps([28, 20, 45], 0.25) == [35, 25, 57]  # ceil(35.0), ceil(25.0), ceil(56.25)
    assert match_caps([10], 0.0) == [10]


def cell(angle_bin, distance_bin=3):
    return angle_bin * CONFIG.n_distance_bins + distance_bin


@pytest.mark.parametrize("steps, angle_bin, ok", [
    (35, 0, True), (35, 1, True), (35, 17, True),  # within ± 1 bin of straight ahead (bin 0, wrapping)
    (35, 2, False), (35, 16, False), (35, 9, False),  # a touch from the side or from behind
    (36, 0, False),  # one step over the cap
])
def test_frontal_touch_match_step_cap_and_front_angle(steps, angle_bin, ok):
    args = (CONFIG.n_angle_bins, CONFIG.n_distance_bins, 1)
    assert frontal_touch_match([True, True], [10, steps], [cell(0), cell(angle_bin)], [20, 35], *args) is ok


def test_frontal_touch_match_needs_every_start_touched():
    args = (CONFIG.n_angle_bins, CONFIG.n_distance_bins, 1)
    assert not frontal_touch_match([True, False], [10, 10], [cell(0), cell(0)], [20, 20], *args)
    assert not frontal_touch_match([], [], [], [], *args)
    assert front_angle_bins(18, 1) == {17, 0, 1} and front_angle_bins(18, 0) == {0}
    assert front_angle_bins(18, -1) == set(range(18))
    with pytest.raises(ValueError):  # outcomes for another number of starts than caps
        frontal_touch_match([True], [10], [cell(0)], [20, 20], *args)


# ------------------------------------------------------------------ the scoring match
def _rollout(touch_step: int, after_steps: int, end: str | None) -> Rollout:
    """A hand-made play_out rollout: touch at ``touch_step``, then ``after_steps`` more, the last ending ``end``."""
    frame = Frame((0.0, 0.0, 0.0), (0.0, 0.0))
    r = Rollout(states=[(0.0, 1.0)] * (touch_step + 1), absorbed=True, infos=[frame] * (touch_step + 1),
                actions=[0] * (touch_step + after_steps))
    r.after = [frame] * (after_steps - 1) + [Frame((0.0, 0.0, 0.0), (1.2, 0.0), end)]
    return r


def test_goal_caps_hand_worked(task):
    assert goal_caps([46, 53, 75], 1.5) == [69, 80, 113]  # ceil(69.0), ceil(79.5), ceil(112.5)
    assert goal_caps([10], 1.0) == [10]
    assert task.expert_goal_steps == [46, 53, 75]  # the demonstrations end at the goal
    assert task.score_caps == [69, 80, 113]


def test_steps_to_goal_hand_worked():
    assert steps_to_goal(_rollout(30, 16, "goal")) == 46  # 30 steps to the touch + 16 played on
    assert steps_to_goal(_rollout(30, 16, "ball_out")) is None  # a touch, then the ball left the field
    assert steps_to_goal(_rollout(30, 400, None)) is None  # a touch, no goal by the end of the play-on
    untouched = Rollout(states=[(0.0, 1.0)] * 401, infos=[Frame((0.0, 0.0, 0.0), (0.0, 0.0))] * 401,
                        actions=[0] * 400)
    assert steps_to_goal(untouched) is None


@pytest.mark.parametrize("goal_steps, ok", [
    ([69, 80, 113], True),  # every goal exactly at its cap: passes
    ([10, 20, 30], True),
    ([70, 80, 113], False),  # one step over the first cap
    ([69, 80, 114], False),  # one step over the last cap
    ([69, None, 113], False),  # start 2 touched the ball but did not score
])
def test_scoring_match_cap_boundary(goal_steps, ok):
    assert scoring_match(goal_steps, [69, 80, 113]) is ok


def _scoring(task):
    return dataclasses.replace(task, settings=dataclasses.replace(task.settings, match="score"))


def test_scoring_match_on_rollouts(task):
    scoring = _scoring(task)
    on_time = [_rollout(30, 39, "goal"), _rollout(20, 60, "goal"), _rollout(45, 68, "goal")]  # 69, 80, 113 steps
    assert scoring.matches(with_play_outs(_evaluation(), on_time))
    late = [_rollout(30, 40, "goal")] + on_time[1:]  # a goal at step 70 > 69
    assert not scoring.matches(with_play_outs(_evaluation(), late))
    no_goal = [_rollout(30, 39, "ball_lodged")] + on_time[1:]  # touched within the cap, never scored
    assert not scoring.matches(with_play_outs(_evaluation(), no_goal))
    assert not scoring_match([], [])
    with pytest.raises(ValueError):  # one outcome per start
        scoring_match([69, 80], [69, 80, 113])


def test_matches_picks_the_test_the_settings_name(task):
    """The same evaluation: a frontal touch within every cap but no goal. The touch task matches it, the scoring
    task does not; with goals on time the scoring task matches it too. A scoring task's evaluation must have been
    played on past the touch."""
    ahead = [cell(0)] * 3
    touched = _evaluation(touched=[True] * 3, touch_steps=list(task.caps), touch_cells=ahead)
    assert MATCH_TESTS["touch"].passes(task, touched) and matches(task, touched) and task.matches(touched)
    scoring = _scoring(task)
    with pytest.raises(ValueError, match="steps to the goal"):
        matches(scoring, touched)
    no_goal = dataclasses.replace(touched, goal_steps=[None, None, None])
    assert matches(task, no_goal) and not matches(scoring, no_goal)
    on_time = dataclasses.replace(touched, goal_steps=list(scoring.score_caps))
    assert matches(scoring, on_time)
    late_touch = dataclasses.replace(on_time, touch_steps=[c + 1 for c in task.caps])
    assert not matches(task, late_touch) and matches(scoring, late_touch)
    assert [t.plays_out for t in MATCH_TESTS.values()] == [False, True]

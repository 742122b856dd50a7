"""The soccer task's "matches the expert" tests, and :func:`matches`, the one that picks the task's.

Each test is an entry of :data:`MATCH_TESTS` (``SoccerSettings.match`` names one):

* ``touch`` (:func:`frontal_touch_match`): from every demonstration start the greedy policy touches the ball within
  ceil((1 + tol)·T_E) steps (:func:`match_caps`), with the ball within ± ``front_bins`` angle bins of straight
  ahead;
* ``score`` (:func:`scoring_match`): from every demonstration start the greedy policy, played on past the touch,
  puts the ball into the goal within ceil(score_factor · T_G) steps, T_G the expert's steps to the goal in that
  demonstration (:func:`goal_caps`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

from ...engine.episodes import Rollout

if TYPE_CHECKING:
    from .evaluation import SoccerEvaluation
    from .task import SoccerTask


def match_caps(expert_touch_steps, tolerance: float) -> list[int]:
    """Greedy rollout length per start, ceil((1 + tol) × T_E): a later touch cannot match."""
    return [int(math.ceil((1.0 + tolerance) * t)) for t in expert_touch_steps]


def front_angle_bins(n_angle: int, front_bins: int) -> set:
    """Angle bins within ± front_bins of straight ahead (bin 0 and its wrapped neighbours); all if negative."""
    return {i % n_angle for i in range(-front_bins, front_bins + 1)} if front_bins >= 0 else set(range(n_angle))


def frontal_touch_match(touched, touch_steps, touch_cells, caps, n_angle: int, cells_per_angle: int,
                        front_bins: int) -> bool:
    """The frontal-touch match: from every start the greedy rollout touched the ball within its cap, with the
    touch state's cell (angle-major numbering, ``cells_per_angle`` cells per angle bin: n_distance for the
    paper's state, n_distance × bearing_bins for the goal-aware one) within ± front_bins angle bins of ahead."""
    front = front_angle_bins(n_angle, front_bins)
    if not len(touched):
        return False
    for hit, steps, cell, cap in zip(touched, touch_steps, touch_cells, caps, strict=True):
        if not hit or steps > cap or (cell // cells_per_angle) not in front:
            return False
    return True


def goal_caps(expert_goal_steps, factor: float) -> list[int]:
    """Steps allowed to score per start for the scoring match, ceil(factor × T_G), T_G the expert's steps from
    the start to the goal (e.g. 46 steps, factor 1.5 → 69)."""
    return [int(math.ceil(factor * t)) for t in expert_goal_steps]


def scored(rollout: Rollout) -> bool:
    """The rollout put the ball into the goal (during or after the touch)."""
    last = rollout.after[-1] if rollout.after else rollout.infos[-1]
    return last is not None and last.reason == "goal"


def steps_to_goal(rollout: Rollout) -> int | None:
    """Control steps from the start until the ball went into the goal (touch phase and play-on together), or
    None if the rollout did not score (:func:`scored`). The goal ends the episode, so it is the last step."""
    return len(rollout.actions) if scored(rollout) else None


def scoring_match(goal_steps, caps) -> bool:
    """The scoring match: from every start the greedy policy scored (``goal_steps[j]`` not None, from
    :func:`steps_to_goal`) within ``caps[j]`` steps (:func:`goal_caps`); a start without a goal, or with a goal
    after its cap, fails. No starts: False."""
    if not len(goal_steps):
        return False
    return all(g is not None and g <= cap for g, cap in zip(goal_steps, caps, strict=True))


# ------------------------------------------------------------------ the tests on a task's evaluation
def touch_matches(task: SoccerTask, evaluation: SoccerEvaluation) -> bool:
    """:func:`frontal_touch_match` of an evaluation's rollout outcomes, with the task's caps and state space."""
    space = task.space
    return frontal_touch_match(evaluation.touched, evaluation.touch_steps, evaluation.touch_cells, task.caps,
                               space.angle_bins, space.cells_per_angle, task.settings.front_bins)


def score_matches(task: SoccerTask, evaluation: SoccerEvaluation) -> bool:
    """:func:`scoring_match` of an evaluation's steps to the goal (its play-outs), with the task's goal caps."""
    if evaluation.goal_steps is None:
        raise ValueError("the scoring match needs the steps to the goal of rollouts played on past the touch "
                         "(an evaluation of a task whose match test is 'score' has them)")
    return scoring_match(evaluation.goal_steps, task.score_caps)


@dataclass(frozen=True)
class MatchTest:
    """A "matches the expert" test (``SoccerSettings.match``)."""

    name: str
    help: str  # one line, for the CLI's and the coordinator's help
    passes: Callable  # (task, evaluation) -> bool
    plays_out: bool  # it reads the steps to the goal of rollouts played on past the touch


#: the match tests a run can stop on, by name
MATCH_TESTS = {t.name: t for t in (
    MatchTest("touch", "a frontal touch within the touch caps from every demonstration start", touch_matches,
              plays_out=False),
    MatchTest("score", "a goal from every demonstration start within ceil(score_factor × the expert's steps to the "
              "goal)", score_matches, plays_out=True),
)}


def matches(task: SoccerTask, evaluation: SoccerEvaluation) -> bool:
    """"Matches the expert": the test the task's settings name (``settings.match``) on an evaluation."""
    return bool(MATCH_TESTS[task.settings.match].passes(task, evaluation))

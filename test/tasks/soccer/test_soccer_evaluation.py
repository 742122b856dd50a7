"""tasks.soccer.evaluation: the typed evaluation of a policy, of the expert, and outcome shares."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from fuzzy_irl_ros.engine.episodes import Rollout
from fuzzy_irl_ros.engine.loop import PolicyEvaluation
from fuzzy_irl_ros.envs.soccer.config import SoccerConfig
from fuzzy_irl_ros.tasks.soccer.evaluation import (
    SoccerEvaluation,
    expert_evaluation,
    outcome_shares,
    prefix_agreement,
    with_play_outs,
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


def _rollout(touch_step: int, after_steps: int, end: str | None) -> Rollout:
    frame = Frame((0.0, 0.0, 0.0), (0.0, 0.0))
    r = Rollout(states=[(0.0, 1.0)] * (touch_step + 1), absorbed=True, infos=[frame] * (touch_step + 1),
                actions=[0] * (touch_step + after_steps))
    r.after = [frame] * (after_steps - 1) + [Frame((0.0, 0.0, 0.0), (1.2, 0.0), end)]
    return r


def test_the_evaluation_of_the_expert_rollouts_is_the_experts(task):
    """The expert's own states as rollouts: μ is μ_E, every start touched at T_E in the expert's touch cell, every
    cell of the expert reproduced; the fields are typed (no info dict)."""
    rolls = [Rollout(list(states), absorbed=True, infos=[Frame(tuple(p), (0.0, 0.0)) for p in poses])
             for states, poses in zip(task.expert_states, task.expert_poses)]
    ev = task.evaluation(rolls, 0.9, fuzzy=True)
    assert isinstance(ev, PolicyEvaluation) and ev.info == {}
    assert np.allclose(ev.mu, task.expert_mu(0.9, True), rtol=0, atol=1e-12)
    assert ev.touched == [True] * 3 and ev.touch_steps == task.expert_touch_steps
    assert ev.touch_cells == [c[-1] for c in task.expert_cells] and ev.cell_paths == task.expert_cells
    assert ev.cell_agreement == [1.0] * 3 and ev.goal_reached and ev.steps == sum(task.expert_touch_steps)
    assert ev.trajectory == [c for path in task.expert_cells for c in path] and ev.rollouts == rolls
    assert ev.goal_steps is None and ev.played == []  # not played on: the touch task
    assert ev.shown_paths()[0] == [tuple(p[:2]) for p in task.expert_poses[0]]
    assert task.matches(ev)


def test_play_outs_add_the_steps_to_the_goal_and_show_the_first():
    ev = _evaluation(touched=[True, True], touch_steps=[3, 3])
    played = [_rollout(3, 2, "goal"), _rollout(3, 4, "ball_out")]
    out = with_play_outs(ev, played)
    assert out.goal_steps == [5, None] and out.played == played and ev.goal_steps is None
    robots, balls = out.shown_paths()
    assert balls[-1] == (1.2, 0.0) and len(robots) == 4 + 2 and ev.shown_paths() == ([], [])


def test_the_experts_evaluation_is_what_the_coordinator_publishes(task):
    mu = task.expert_mu(0.9, False)
    ev = expert_evaluation(task, mu)
    assert np.array_equal(ev.mu, mu) and ev.touched == [True] * 3 and ev.touch_steps == [28, 20, 45]
    assert ev.touch_cells == [c[-1] for c in task.expert_cells] and ev.cell_paths[0] == task.expert_cells[0]
    assert ev.goal_steps == [46, 53, 75]  # recorded whole (task_from_episodes)
    robots, balls = task.expert_episodes[0]
    assert ev.shown_paths() == ([tuple(p[:2]) for p in robots], [tuple(b) for b in balls])
    touch_only = dataclasses.replace(task, goal_steps=[], expert_episodes=[])
    assert expert_evaluation(touch_only, mu).goal_steps is None


def test_prefix_agreement_hand_worked():
    assert prefix_agreement([1, 2, 3], [1, 2, 4, 5]) == 0.5
    assert prefix_agreement([], [1]) == 0.0 and prefix_agreement([1, 2], [1, 2]) == 1.0


def test_outcome_shares_hand_worked():
    rolls = [_rollout(3, 2, "goal"), _rollout(3, 2, "ball_out"),
             Rollout(states=[(0.0, 1.0)] * 3, infos=[None] * 3, actions=[0, 0])]
    rolls[2].infos = [Frame((0.0, 0.0, 0.0), (0.0, 0.0))] * 3
    assert outcome_shares(rolls) == (2 / 3, 1 / 3)

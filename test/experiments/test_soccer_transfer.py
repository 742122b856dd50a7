"""The reward-transfer learner's training starts, checked directly: from the training starts it trains on the
demonstration and exploring starts only (never a held-out start); from the held-out starts (the goal-aware tables
before the split) on exactly those, with no exploring start."""

from __future__ import annotations

import numpy as np
import pytest

from fuzzy_irl_ros.engine.qlearning import QLearningConfig
from fuzzy_irl_ros.envs.soccer.config import SoccerConfig
from fuzzy_irl_ros.experiments.soccer import cached_model, cached_task, transfer_shares
from fuzzy_irl_ros.tasks.soccer.settings import SoccerSettings, default_learner
from fuzzy_irl_ros.tasks.soccer.starts import (eval_set_seed, exploring_starts_of, heldout_starts, range_of_seed,
                                               same_start)
from fuzzy_irl_ros.tasks.soccer.task import SoccerTask

CONFIG = SoccerConfig()
EXPLORING = 12  # few, so that the rounds below go through every one of them
ROUNDS = 2 * EXPLORING  # odd rounds through the exploring starts, even ones through the demonstrations


def _settings(state: str) -> SoccerSettings:
    return SoccerSettings(state=state, match="score", learner=default_learner(state), exploring_starts=EXPLORING)


def _trained_from(state: str, transfer_from: str, held, monkeypatch) -> tuple[SoccerTask, list]:
    """The task and every start the transfer learner's Q-learning rounds started from (spied on the task)."""
    task = cached_task(CONFIG, _settings(state))
    used = []
    real = SoccerTask.training_starts

    def spy(self, rounds, iteration):
        starts = real(self, rounds, iteration)
        used.extend(starts)
        return starts

    monkeypatch.setattr(SoccerTask, "training_starts", spy)
    model = cached_model(CONFIG, task.settings) if task.settings.learner == "model" else None
    omega = np.random.default_rng(1).normal(size=task.grid.n_features)
    q = QLearningConfig(rounds=ROUNDS, max_steps=15)
    transfer_shares(task, "fuzzy", q, 0, model, "auto", omega, held, transfer_from=transfer_from)
    return task, used


def _held(task) -> list:
    return heldout_starts(CONFIG, 5, task.starts, eval_set_seed("test")).starts


@pytest.mark.parametrize("state", ["goal", "kick"])
def test_transfer_from_the_training_starts_never_trains_on_a_held_out_start(state, monkeypatch):
    """A copy drawing the exploring starts from the held-out seeds, or training the transfer learner on the held-out
    starts, fails here: every start is a demonstration or an exploring start (from the exploring seed range), every
    exploring start is used, and none is a validation or test start."""
    task = cached_task(CONFIG, _settings(state))
    held = _held(task)
    task, used = _trained_from(state, "training", held, monkeypatch)
    exploring = exploring_starts_of(CONFIG, EXPLORING, task.starts)
    assert len(used) == ROUNDS
    assert used[0::2] == [task.starts[r % len(task.starts)] for r in range(EXPLORING)]
    assert used[1::2] == exploring == list(task.exploring)
    validation = heldout_starts(CONFIG, 200, task.starts, eval_set_seed("validation")).starts
    test = heldout_starts(CONFIG, 200, task.starts, eval_set_seed("test")).starts
    assert not any(same_start(s, h) for s in used for h in validation + test + held)
    assert all(range_of_seed(d.seed).start_set == "training" for d in task.demos)


@pytest.mark.parametrize("state", ["goal", "kick"])
def test_transfer_from_the_held_out_starts_uses_them_alone(state, monkeypatch):
    """A copy whose transfer learner kept its exploring starts here fails: round r starts from held-out start r mod N,
    and no other start is used."""
    task = cached_task(CONFIG, _settings(state))
    held = _held(task)
    _, used = _trained_from(state, "heldout", held, monkeypatch)
    assert used == list(held)  # without exploring starts every round's start list is the N held-out starts
    exploring = exploring_starts_of(CONFIG, EXPLORING, task.starts)
    assert not any(same_start(s, e) for s in used for e in exploring)


def test_unknown_transfer_starts_are_named():
    task = cached_task(CONFIG, _settings("goal"))
    with pytest.raises(ValueError, match="unknown transfer starts 'test'"):
        transfer_shares(task, "fuzzy", QLearningConfig(rounds=2, max_steps=5), 0, None, "auto",
                        np.zeros(task.grid.n_features), _held(task), transfer_from="test")

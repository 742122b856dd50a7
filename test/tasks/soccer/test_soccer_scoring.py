"""tasks.soccer.scoring: a fresh Q-learner trained on ω alone in pymunk from the training starts, and a policy scored
against the expert on an evaluation set — the same numbers as the batch experiment's held-out evaluation."""

from __future__ import annotations

import numpy as np
import pytest

from fuzzy_irl_ros.engine.qlearning import QLearningConfig
from fuzzy_irl_ros.envs.soccer.config import SoccerConfig
from fuzzy_irl_ros.experiments.soccer import cached_task, heldout_baselines, heldout_shares
from fuzzy_irl_ros.tasks.soccer.learner import learn_policy_on_pymunk
from fuzzy_irl_ros.tasks.soccer.policy import soccer_agent
from fuzzy_irl_ros.tasks.soccer.scoring import evaluation_starts, score_against_expert, train_q_on_pymunk
from fuzzy_irl_ros.tasks.soccer.settings import SoccerSettings
from fuzzy_irl_ros.tasks.soccer.starts import TEST_SEED, heldout_starts, same_start
from fuzzy_irl_ros.tasks.soccer.task import SoccerTask
from fuzzy_irl_ros.tasks.soccer.worlds import PymunkWorlds

CONFIG = SoccerConfig()
SETTINGS = SoccerSettings(state="kick", match="score", learner="pymunk", exploring_starts=30)
Q = QLearningConfig(alpha=0.7, gamma=0.9, epsilon=0.1, rounds=40, max_steps=60)


@pytest.fixture(scope="module")
def task():
    return cached_task(CONFIG, SETTINGS)


def _omega(task):
    return task.expert_mu(Q.gamma, True) + np.random.default_rng(0).normal(scale=0.01, size=task.grid.n_features)


def test_train_q_on_pymunk_is_the_irl_learners_rounds_from_the_training_starts(task, monkeypatch):
    """Q from zero, then iteration 1, 2, … of learn_policy_on_pymunk, each from that iteration's training starts (no
    held-out start among them)."""
    seen = []
    real = SoccerTask.training_starts

    def spy(self, rounds, iteration):
        seen.append(iteration)
        starts = real(self, rounds, iteration)
        assert all(any(same_start(s, t) for t in [*self.starts, *self.exploring]) for s in starts)
        return starts

    monkeypatch.setattr(SoccerTask, "training_starts", spy)
    agent = train_q_on_pymunk(task, _omega(task), Q, seed=7, iterations=2)
    assert seen == [1, 2]
    seen.clear()
    twin = soccer_agent(task, Q, True, 7)
    for it in (1, 2):
        learn_policy_on_pymunk(twin, task, _omega(task), Q.rounds, Q.max_steps, it)
    assert np.count_nonzero(agent.q) > 0 and np.array_equal(agent.q, twin.q)


def test_train_q_on_pymunk_rejects_a_wrong_omega(task):
    with pytest.raises(ValueError, match=f"the task's grid has {task.grid.n_features} features"):
        train_q_on_pymunk(task, np.zeros(3), Q, seed=0)
    with pytest.raises(ValueError, match="iterations must be at least 1"):
        train_q_on_pymunk(task, np.zeros(task.grid.n_features), Q, seed=0, iterations=0)


def test_score_against_expert_is_the_experiments_held_out_evaluation(task):
    agent = train_q_on_pymunk(task, _omega(task), Q, seed=1)
    report = score_against_expert(agent, task, 6, "test")
    assert report.starts == heldout_starts(CONFIG, 6, task.starts, TEST_SEED) == evaluation_starts(task, 6)
    base = heldout_baselines(CONFIG, SETTINGS, 6, TEST_SEED)
    assert report.expert == base.expert and report.expert.scored > 0
    assert report.policy == heldout_shares(agent, PymunkWorlds(CONFIG, space=task.space), task, report.starts.starts)
    assert report.of_expert == pytest.approx(report.policy.scored / report.expert.scored)
    own = score_against_expert(agent, task, 3, seed=123_456_789)  # a range of one's own
    assert own.starts.seeds[0] == 123_456_789
    with pytest.raises(ValueError, match="unknown evaluation set 'training'"):
        score_against_expert(agent, task, 3, "training")
    with pytest.raises(ValueError, match="n must be at least 1"):
        score_against_expert(agent, task, 0)

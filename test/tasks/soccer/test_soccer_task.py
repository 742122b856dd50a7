"""tasks.soccer.task: μ_E from demonstration episodes cut at the expert's first touch, with hand-worked numbers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fuzzy_irl_ros.engine.episodes import Rollout
from fuzzy_irl_ros.envs.soccer.config import SoccerConfig
from fuzzy_irl_ros.tasks.soccer.settings import SoccerSettings
from fuzzy_irl_ros.tasks.soccer.task import absorbing_mu, demonstrations_task, task_from_episodes, touch_index_of

CONFIG = SoccerConfig()


def onehot(n):
    return lambda x: np.eye(3)[x]


def test_the_touch_index_is_the_first_position_moved_more_than_eps():
    assert touch_index_of([(0, 0), (0, 0), (0, 2e-5), (0, 1)]) == 2
    assert touch_index_of([(0, 0), (0, 1e-5)]) is None


def test_absorbing_mu_hand_worked():
    """γ = 0.5, one-hot over 3 states. Trajectory A = [0, 1] touched: φ0 + 0.5 φ1 + (0.25/0.5) φ1 = [1, 1, 0].
    Trajectory B = [2] not touched: φ2. μ = mean = [0.5, 0.5, 0.5]; without the tail: [0.5, 0.25, 0.5]."""
    phi = onehot(3)
    mu = absorbing_mu(phi, [[0, 1], [2]], [True, False], 0.5, absorbing=True)
    assert mu.tolist() == [0.5, 0.5, 0.5]
    mu = absorbing_mu(phi, [[0, 1], [2]], [True, False], 0.5, absorbing=False)
    assert mu.tolist() == [0.5, 0.25, 0.5]
    # a touch at step T = 2 with γ = 0.9: the tail weight γ³/(1−γ) = 7.29
    mu = absorbing_mu(phi, [[0, 0, 1]], [True], 0.9)
    assert mu[0] == pytest.approx(1.9) and mu[1] == pytest.approx(0.81 + 7.29)


def _episode(touch_at, n=6, y=0.0):
    """Robot driving along x at a ball that starts to move at step ``touch_at`` (None: never)."""
    robots = [(-0.6 + 0.05 * t, y, 0.0) for t in range(n)]
    balls = [(0.0 if touch_at is None or t < touch_at else 0.01 * (t - touch_at + 1), y) for t in range(n)]
    return robots, balls


def test_task_from_episodes_cuts_at_touch_and_skips_episodes_without_one():
    settings = SoccerSettings(n_demos=2, tolerance=0.5)
    task = task_from_episodes(CONFIG, settings, [_episode(None), _episode(3, y=0.1), _episode(4, y=-0.1)])
    assert task.expert_touch_steps == [3, 4]
    assert [len(s) for s in task.expert_states] == [4, 5]
    assert task.starts[0] == ((-0.6, 0.1, 0.0), (0.0, 0.1))
    a, d = task.expert_states[0][0]
    assert d == pytest.approx(0.6) and min(a, 2 * math.pi - a) == pytest.approx(0.0)  # the ball dead ahead
    assert task.caps == [5, 6]  # ceil(1.5 × 3), ceil(1.5 × 4)
    with pytest.raises(ValueError, match="1 of 2 demonstration episodes touch the ball, 2 needed"):
        task_from_episodes(CONFIG, settings, [_episode(None), _episode(2)])


def test_task_matches_and_expert_mu():
    settings = SoccerSettings(n_demos=1, tolerance=0.0)
    task = task_from_episodes(CONFIG, settings, [_episode(3)])
    gamma = 0.5
    mu = task.expert_mu(gamma, fuzzy=False)
    cells = [task.space.cell(x) for x in task.expert_states[0]]
    assert cells == [int(a * 18 / (2 * math.pi)) * 10 + min(int(d * 10 / 1.5), 9) for a, d in task.expert_states[0]]
    expected = np.zeros(180)
    for t, c in enumerate(cells):
        expected[c] += gamma**t
    expected[cells[-1]] += gamma**4 / (1 - gamma)
    assert np.allclose(mu, expected, rtol=0, atol=1e-15)
    good = Rollout(list(task.expert_states[0]), absorbed=True)
    assert task.matches(task.evaluation([good], gamma, fuzzy=False))
    late = Rollout(list(task.expert_states[0]) + [task.expert_states[0][-1]], absorbed=True)  # 4 steps > cap 3
    assert not task.matches(task.evaluation([late], gamma, fuzzy=False))


def test_expert_demos_touch():
    task = demonstrations_task(CONFIG, SoccerSettings())
    assert len(task.starts) == 3
    for demo, t, states in zip(task.demos, task.expert_touch_steps, task.expert_states):
        assert demo.success  # the expert went on to score
        moved = np.hypot(*(np.asarray(demo.ball) - demo.ball[0]).T)  # the ball's displacement from its start
        assert np.all(moved[:t] <= 1e-5) and moved[t] > 1e-5  # T_E is the first step after which it moved
        assert len(states) == t + 1 and tuple(task.starts[0][1]) == tuple(task.demos[0].ball[0])
        assert np.allclose(states, demo.states[: t + 1], rtol=0, atol=0)  # the demonstration's own states

"""tasks.soccer: each concept of the soccer task with hand-worked numbers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fuzzy_irl_ros.engine.episodes import Rollout
from fuzzy_irl_ros.engine.qlearning import QLearningConfig
from fuzzy_irl_ros.envs.soccer import TOUCH_EPS, SoccerConfig, ball_touched, state_cell
from fuzzy_irl_ros.tasks.recordings import EpisodeCollector
from fuzzy_irl_ros.tasks.soccer import (
    PymunkWorlds,
    SoccerSettings,
    SoccerTask,
    absorbing_mu,
    front_angle_bins,
    frontal_touch_match,
    match_caps,
    soccer_agent,
    soccer_grid,
    task_from_episodes,
    touch_index_of,
)

CONFIG = SoccerConfig()


def onehot(n):
    return lambda x: np.eye(3)[x]


def test_touch_is_strictly_more_than_eps():
    assert not ball_touched((0.0, 0.0), (TOUCH_EPS, 0.0))
    assert ball_touched((0.0, 0.0), (TOUCH_EPS * 1.01, 0.0))
    assert ball_touched((1.0, 1.0), (1.0, 1.0 - 2e-5))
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
    cells = [state_cell(a, d, CONFIG) for a, d in task.expert_states[0]]
    expected = np.zeros(180)
    for t, c in enumerate(cells):
        expected[c] += gamma**t
    expected[cells[-1]] += gamma**4 / (1 - gamma)
    assert np.allclose(mu, expected, rtol=0, atol=1e-15)
    good = Rollout(list(task.expert_states[0]), absorbed=True)
    assert task.matches(task.evaluation([good], gamma, fuzzy=False))
    late = Rollout(list(task.expert_states[0]) + [task.expert_states[0][-1]], absorbed=True)  # 4 steps > cap 3
    assert not task.matches(task.evaluation([late], gamma, fuzzy=False))


def test_soccer_agent_crisp_cells_are_state_cells():
    task = SoccerTask(CONFIG, SoccerSettings(), [], [], [], soccer_grid(CONFIG))
    agent = soccer_agent(task, QLearningConfig(), fuzzy=False, seed=0)
    rng = np.random.default_rng(3)
    for _ in range(200):
        x = (rng.uniform(0, 2 * math.pi), rng.uniform(0, 2.0))
        cells, weights = agent.active(x)
        assert cells.tolist() == [state_cell(x[0], x[1], CONFIG)] and weights.tolist() == [1.0]


def test_pymunk_worlds_touch_and_end():
    worlds = PymunkWorlds(CONFIG, n_worlds=2)
    first = worlds.reset({0: ((-0.3, 0.0, 0.0), (0.0, 0.0)), 1: ((-0.3, 0.5, math.pi), (0.0, 0.5))})
    assert first[0].state[1] == pytest.approx(0.3) and not first[0].absorbed and first[0].info.reason is None
    touched = None
    for t in range(30):
        out = worlds.step({0: 0, 1: 0})  # both forward: world 0 drives into its ball, world 1 away from it
        assert not out[1].absorbed
        if out[0].absorbed:
            touched = t
            break
    assert touched is not None and touched < 30
    assert worlds.steps == 2 * (touched + 1)


def test_episode_collector_by_stamp_and_by_arrival():
    c = EpisodeCollector()
    c.mark_episode_start(100)
    for s in (100, 200, 300):
        c.add_robot(s, (s, 0, 0))
        c.add_ball(s, (0, 0))
    c.mark_episode_start(400)
    c.add_ball(400, (0, 0))  # ball before robot: stamps pair them anyway
    c.add_robot(400, (400, 0, 0))
    assert [len(e.robots) for e in c.episodes(complete_last=False)] == [3]
    assert [len(e.robots) for e in c.episodes(complete_last=True)] == [3, 1]
    assert len(c.episodes(complete_last=True, min_poses=2)) == 1
    c2 = EpisodeCollector()
    for s in (1, 2):
        c2.add_robot(s, (s, 0, 0))
        c2.add_ball(s, (0, 0))
    c2.mark_episode()
    c2.add_robot(3, (3, 0, 0))
    c2.add_ball(3, (0, 0))
    assert [e.robots[0][0] for e in c2.episodes(complete_last=True)] == [1.0, 3.0]


def _stream(period_ns, n, t0=1_000_000_000):
    """A robot turning on the spot while driving, the ball still: pose k at t0 + k·period."""
    from fuzzy_irl_ros.tasks.recordings import Episode

    stamps = [t0 + k * period_ns for k in range(n)]
    robots = [(0.01 * k, -0.002 * k, (0.3 * k) % (2 * math.pi)) for k in range(n)]
    return Episode(stamps, robots, [(0.5, 0.0)] * n)


def test_resample_at_the_control_period_is_the_identity():
    from fuzzy_irl_ros.tasks.recordings import resample

    ep = _stream(100_000_000, 30)
    assert resample(ep, 100_000_000) == ep


def test_resample_50_hz_to_10_hz_is_every_fifth_pose():
    from fuzzy_irl_ros.tasks.recordings import resample

    ep = _stream(20_000_000, 136)
    out = resample(ep, 100_000_000)
    assert out.stamps == ep.stamps[::5] and out.robots == ep.robots[::5] and out.balls == ep.balls[::5]
    assert ep.period_ns == 20_000_000


def test_resample_interpolates_between_poses_and_the_heading_along_the_short_arc():
    from fuzzy_irl_ros.tasks.recordings import Episode, resample

    ep = Episode([0, 300_000_000], [(0.0, 0.0, 6.2), (0.3, -0.3, 0.1)], [(1.0, 0.0), (1.0, 0.3)])
    out = resample(ep, 100_000_000)
    assert out.stamps == [0, 100_000_000, 200_000_000, 300_000_000]
    assert out.robots[1][:2] == pytest.approx((0.1, -0.1)) and out.balls[2] == pytest.approx((1.0, 0.2))
    step = ((0.1 - 6.2 + math.pi) % (2 * math.pi) - math.pi) / 3  # +0.061: across 0, not back round 2π
    assert out.robots[1][2] == pytest.approx(6.2 + step) and step > 0


def test_episodes_split_by_stamp_gaps_without_markers():
    c = EpisodeCollector()
    for s in (0, 100, 200, 5_000, 5_100):
        c.add_robot(s, (s, 0, 0))
        c.add_ball(s, (0, 0))
    assert [e.stamps for e in c.episodes(complete_last=True, gap_ns=1_000)] == [[0, 100, 200], [5_000, 5_100]]
    assert [e.stamps for e in c.episodes(complete_last=False, gap_ns=1_000)] == [[0, 100, 200]]

"""coordination.demonstrations: a run waits until enough episodes with a touch are complete, and says for what."""

from __future__ import annotations

from conftest import TOUCH, episodes

from fuzzy_irl_ros.coordination.demonstrations import Demonstrations, Ready, Waiting, recording_rate

PERIOD = 100_000_000


def _feed(demos, n, now, steps=15, period_ns=PERIOD, t0=0):
    """``n`` made-up episodes, each marked by its start stamp, poses ``period_ns`` apart."""
    ns = t0
    for e in episodes(n, steps):
        ns += period_ns
        demos.mark_episode_start(ns, now)
        demos.mark_episode(now)
        for t, (r, b) in enumerate(zip(e.robots, e.balls)):
            if t:
                ns += period_ns
            demos.add_robot(ns, r, now)
            demos.add_ball(ns, b, now)
    return ns


def _task(demos, settings, now):
    return demos.task(settings, now, idle_s=1.0, min_poses=2, gap_s=1.0)


def test_waits_says_why_and_starts_when_the_recording_went_quiet(config, settings):
    demos = Demonstrations(config)
    assert _task(demos, settings, 0.0) == Waiting("none", "nothing received yet")
    ns = _feed(demos, 1, now=1.0)
    got = _task(demos, settings, 1.5)  # still playing: the last episode may go on
    assert got == Waiting("receiving", "15 poses received, no episode complete yet")
    got = _task(demos, settings, 2.5)  # quiet for idle_s: the episode is complete, but one is not enough
    assert isinstance(got, Waiting) and got.what == "1 of 1 demonstration episodes touch the ball, 2 needed"
    _feed(demos, 1, now=3.0, t0=ns)
    got = _task(demos, settings, 4.5)
    assert isinstance(got, Ready) and got.task.expert_touch_steps == [TOUCH, TOUCH] and len(got.episodes) == 2
    assert got.rate == ("info", "demonstrations recorded at the control rate (10 Hz): used as recorded")


def test_the_scoring_match_waits_for_demonstrations_that_score(config, settings):
    demos = Demonstrations(config)
    _feed(demos, 2, now=0.0)
    got = _task(demos, {**settings, "match": "score", "state": "goal"}, 5.0)
    assert isinstance(got, Waiting) and "scoring match needs every demonstration to score" in got.what


def test_the_recording_rate_is_named():
    class Rec:
        def __init__(self, p):
            self.period_ns = p

    assert recording_rate([], PERIOD) is None
    level, line = recording_rate([Rec(20_000_000)] * 3, PERIOD)
    assert level == "info" and line.startswith("demonstrations recorded at 50 Hz") and "resampled by stamp" in line
    level, line = recording_rate([Rec(200_000_000)], PERIOD)
    assert level == "warning" and "interpolated" in line


def _feed_partial(demos, n_poses, now, steps=15, period_ns=PERIOD):
    """The first ``n_poses`` poses of what ``_feed(demos, 2, …)`` sends: a player killed mid-replay."""
    ns, sent = 0, 0
    for e in episodes(2, steps):
        ns += period_ns
        demos.mark_episode_start(ns, now)
        demos.mark_episode(now)
        for t, (r, b) in enumerate(zip(e.robots, e.balls)):
            if sent == n_poses:
                return
            if t:
                ns += period_ns
            demos.add_robot(ns, r, now)
            demos.add_ball(ns, b, now)
            sent += 1


def test_a_replay_restarted_after_a_kill_counts_each_episode_once(config, settings):
    """The player killed partway through the bag and started again replays it from the start with the same stamps:
    the task is the one a single replay gives (episodes are keyed by stamp, not by arrival)."""
    once = Demonstrations(config)
    _feed(once, 2, now=0.0)
    want = _task(once, settings, 5.0)
    for cut in (1, 7, 15, 16, 22):
        demos = Demonstrations(config)
        _feed_partial(demos, cut, now=0.0)
        _feed(demos, 2, now=0.5)
        got = _task(demos, settings, 5.0)
        assert isinstance(got, Ready) and len(got.episodes) == 2, (cut, got)
        assert got.task.expert_touch_steps == want.task.expert_touch_steps
        assert [list(map(tuple, s)) for s in got.task.expert_states] == [list(map(tuple, s)) for s in want.task.expert_states]

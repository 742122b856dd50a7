"""The terminal driver's state machine: episodes, speed steps, the limits and key floods."""

from __future__ import annotations

import pytest

from fuzzy_irl_ros.envs.soccer import SoccerConfig
from fuzzy_irl_ros.teleop.guard import CommandGuard, CommandLimits, WarningGate
from fuzzy_irl_ros.teleop.session import (
    KeyRateLimiter, Phase, Quit, Reset, Say, TeleopSession, Warn, episode_of_reset)
from fuzzy_irl_ros.teleop.starts import Start, parse_starts


class Clock:
    def __init__(self):
        self.t = 100.0

    def __call__(self):
        return self.t


def make(clock=None, starts=(Start((-0.5, 0.0, 0.0), (0.0, 0.0)),), **kw):
    clock = clock or Clock()
    return TeleopSession(CommandGuard(CommandLimits(0.5, 4.0)), 0.1, 0.5, starts, seed=7,
                         gate=WarningGate(10.0, clock=clock), clock=clock, **kw)


def kinds(effects, cls):
    return [e for e in effects if isinstance(e, cls)]


def test_driving_keys_do_nothing_before_an_episode():
    s = make()
    out = s.keys(["w", "w"])
    assert s.command() == (0.0, 0.0) and s.phase is Phase.IDLE
    assert len(kinds(out, Warn)) == 1  # one hint, not one per key


def test_an_episode_from_a_chosen_start_then_driving():
    s = make()
    out = s.keys(["c"])
    (reset,) = kinds(out, Reset)
    assert reset.start == Start((-0.5, 0.0, 0.0), (0.0, 0.0)) and reset.seed is None
    assert s.phase is Phase.RESETTING
    assert kinds(s.keys(["c"]), Warn)  # one reset at a time
    s.reset_done(True, "episode 1: robot (-0.500, 0.000, 0.000) ball (0.000, 0.000)")
    assert s.episode == 1
    assert s.phase is Phase.DRIVING and s.command() == (0.0, 0.0)
    out = s.keys(["w", "w", "up", "a", "d", "left"])
    assert s.command() == pytest.approx((0.3, 0.5))
    assert len(kinds(out, Say)) == 1 and "episode 1 | driving | linear +0.30" in out[0].text
    s.keys([" "])
    assert s.command() == (0.0, 0.0)


def test_random_starts_are_reproducible_from_the_seed_and_fresh_each_time():
    def seeds(session):
        got = []
        for _ in range(3):
            (r,) = kinds(session.keys(["n"]), Reset)
            got.append(r.seed)
            session.reset_done(True, "ok")
        return got

    a, b = seeds(make()), seeds(make())
    assert a == b and len(set(a)) == 3


def test_speed_is_clamped_at_the_limit_with_one_warning():
    clock = Clock()
    s = make(clock)
    s.keys(["c"])
    s.reset_done(True, "ok")
    out = s.keys(["w"] * 20)
    assert s.command() == (0.5, 0.0)
    assert len(kinds(out, Warn)) == 1 and "clamped" in kinds(out, Warn)[0].text
    clock.t += 2.0  # (keys within the rate)
    s.keys(["s"] * 30)
    assert s.command() == (-0.5, 0.0)


def test_end_stops_and_keeps_the_episode_until_the_next_start():
    s = make()
    s.keys(["c"])
    s.reset_done(True, "episode 4: robot (...)")
    s.keys(["w", "w"])
    out = s.keys(["e"])
    assert s.phase is Phase.ENDED and s.command() == (0.0, 0.0)
    assert "episode 4 ended, kept" in out[0].text
    s.keys(["w"])
    assert s.command() == (0.0, 0.0)
    (r,) = kinds(s.keys(["n"]), Reset)
    assert r.seed is not None


def test_a_refused_reset_leaves_no_episode_running():
    s = make()
    s.keys(["n"])
    out = s.reset_done(False, "reset rejected: non-finite pose")
    assert s.phase is Phase.IDLE and "refused" in out[0].text


def test_no_chosen_starts():
    s = make(starts=())
    out = s.keys(["c"])
    assert s.phase is Phase.IDLE and not kinds(out, Reset) and "parameter starts is empty" in out[0].text


def test_a_key_flood_is_cut_to_the_rate_with_one_warning_but_stop_and_quit_pass():
    clock = Clock()
    s = make(clock, key_rate=30.0, key_burst=30)
    s.keys(["c"])
    s.reset_done(True, "ok")
    out = s.keys(["a"] * 5000 + [" "])
    assert s.dropped_keys == 5000 - 29  # the bucket held 30 tokens, one went to "c"
    assert s.command() == (0.0, 0.0)  # the stop after the flood was not dropped
    warns = [w.text for w in kinds(out, Warn)]
    assert len(warns) == 2 and "speed limit reached" in warns[0]  # 29 steps of 0.5 rad/s pass the limit
    assert "key flood: 4971 key(s) dropped" in warns[1]
    out = s.keys(["d"] * 5000 + ["q"])
    assert kinds(out, Quit) and not kinds(out, Warn)  # quit passes; the flood warning waits for its period
    clock.t += 1.0  # a second later 30 more keys are admitted
    s.phase = Phase.DRIVING
    s.keys(["w"] * 40)
    assert s.command()[0] == 0.5


def test_unknown_keys_warn_once():
    s = make()
    out = s.keys(["z", "z", "unknown"])
    assert len(kinds(out, Warn)) == 1


def test_episode_of_the_reset_answer():
    assert episode_of_reset("episode 12: robot (0.1, 0.2, 0.3) ball (0.0, 0.0)") == 12
    assert episode_of_reset("reset rejected: non-finite pose") is None


def test_key_rate_limiter_refills():
    clock = Clock()
    lim = KeyRateLimiter(10.0, 2, clock)
    assert [lim.admit() for _ in range(3)] == [True, True, False]
    clock.t += 0.15  # 1.5 tokens
    assert lim.admit() and not lim.admit()


def test_parse_starts():
    cfg = SoccerConfig()
    assert parse_starts([-0.5, 0, 0, 0, 0, 0.2, 0.3, 1.0, 0.5, -0.4], cfg) == [
        Start((-0.5, 0.0, 0.0), (0.0, 0.0)), Start((0.2, 0.3, 1.0), (0.5, -0.4))]
    with pytest.raises(ValueError, match="not a multiple of 5"):
        parse_starts([1.0, 2.0], cfg)
    with pytest.raises(ValueError, match="start 2: ball .* outside the field"):
        parse_starts([0, 0, 0, 0.1, 0.1, 0, 0, 0, 5.0, 0], cfg)
    with pytest.raises(ValueError, match="non-finite"):
        parse_starts([0, 0, float("nan"), 0.1, 0.1], cfg)

"""The terminal driver's state: the command it holds, the episode it is in, and the key-rate limit.

:class:`TeleopSession` takes key names (:mod:`.keys`) and returns effects for the node to carry out:
:class:`Reset` (call the simulator's reset service), :class:`Say` (a line for the person), :class:`Warn`
(a rate-limited warning), :class:`Quit`. The node publishes :meth:`TeleopSession.command` at a steady
rate, so the simulator's command timeout never stops a robot the person is driving.

Episodes. Driving keys act only inside an episode this driver started: ``n`` (a fresh random start) or
``c`` (the next chosen start) asks the simulator for a reset, which publishes the episode markers the
coordinator splits recordings by (``soccer/episode``, ``soccer/episode_start``). Each new episode starts
from standstill. ``e`` ends the episode: the robot stops and driving keys do nothing until the next
``n``/``c``; what was driven is kept (the recording holds it; the next reset starts the next episode).

Commands. Each driving key moves the linear or angular speed one step; the :class:`~.guard.CommandGuard`
clamps the result to the limits (reported once per period, not per key). Space stops.

Key floods. Keys beyond ``key_rate`` per second (a token bucket of ``key_burst``) are dropped, with one
warning per period saying how many; stop, end and quit are never dropped.
"""

from __future__ import annotations

import enum
import re
import time
from collections.abc import Callable, Iterable, Sequence
from typing import NamedTuple

import numpy as np

from .guard import CLAMPED, CommandGuard, WarningGate
from .keys import Action, action_of
from .starts import Start

__all__ = ["Phase", "Reset", "Say", "Warn", "Quit", "KeyRateLimiter", "TeleopSession", "episode_of_reset"]


def episode_of_reset(message: str) -> int | None:
    """The episode id in the simulator's answer to a reset ("episode 3: robot (...) ball (...)"), if there."""
    m = re.match(r"episode (\d+):", message)
    return int(m.group(1)) if m else None


class Phase(enum.Enum):
    IDLE = "no episode yet"  # before the first n / c
    RESETTING = "starting an episode"  # a reset request is in flight
    DRIVING = "driving"
    ENDED = "episode ended"


class Reset(NamedTuple):
    """Reset the world: randomly from ``seed``, or to ``start``."""

    seed: int | None
    start: Start | None
    label: str


class Say(NamedTuple):
    text: str


class Warn(NamedTuple):
    text: str


class Quit(NamedTuple):
    pass


#: actions a key flood never drops (they make the robot safer, not faster)
NEVER_DROPPED = frozenset((Action.STOP, Action.END, Action.QUIT))
DRIVING_ACTIONS = frozenset((Action.FASTER, Action.SLOWER, Action.LEFT, Action.RIGHT))


class KeyRateLimiter:
    """Token bucket: ``rate`` tokens per second, at most ``burst`` saved up; each admitted key takes one."""

    def __init__(self, rate: float, burst: int, clock: Callable[[], float] = time.monotonic):
        if not (rate > 0 and burst >= 1):
            raise ValueError(f"key rate must be > 0 and burst >= 1, got {rate!r}, {burst!r}")
        self.rate, self.burst, self.clock = float(rate), float(burst), clock
        self._tokens = float(burst)
        self._t = clock()

    def admit(self) -> bool:
        now = self.clock()
        self._tokens = min(self.burst, self._tokens + (now - self._t) * self.rate)
        self._t = now
        if self._tokens >= 1.0:
            self._tokens -= 1.0
            return True
        return False


class TeleopSession:
    def __init__(self, guard: CommandGuard, linear_step: float, angular_step: float, starts: Sequence[Start] = (),
                 seed: int = 0, key_rate: float = 30.0, key_burst: int = 30, gate: WarningGate | None = None,
                 clock: Callable[[], float] = time.monotonic):
        if not (linear_step > 0 and angular_step > 0):
            raise ValueError(f"speed steps must be > 0, got {linear_step!r}, {angular_step!r}")
        self.guard = guard
        self.linear_step, self.angular_step = float(linear_step), float(angular_step)
        self.starts = list(starts)
        self._next_start = 0
        self.seed = int(seed)
        self._rng = np.random.default_rng(self.seed)
        self.limiter = KeyRateLimiter(key_rate, key_burst, clock)
        self.gate = gate if gate is not None else WarningGate(clock=clock)
        self.phase = Phase.IDLE
        self.linear = self.angular = 0.0
        self.episode: int | None = None  # the simulator's episode id (from its answer to the reset)
        self.episodes_started = 0  # by this driver
        self.dropped_keys = 0

    # ------------------------------------------------------------------ what to publish
    def command(self) -> tuple[float, float]:
        """(linear m/s, angular rad/s) to publish now: the held command while driving, else standstill."""
        return (self.linear, self.angular) if self.phase is Phase.DRIVING else (0.0, 0.0)

    def status_line(self) -> str:
        ep = "-" if self.episode is None else str(self.episode)
        return (f"episode {ep} | {self.phase.value} | linear {self.linear:+.2f} m/s | "
                f"angular {self.angular:+.2f} rad/s")

    # ------------------------------------------------------------------ input
    def keys(self, names: Iterable[str]) -> list:
        out: list = []
        dropped = 0
        before = self.command()
        for name in names:
            action = action_of(name)
            if action is None:
                self._warn(out, "unknown_key", f"key {name!r} does nothing (h: help)")
                continue
            if action not in NEVER_DROPPED and not self.limiter.admit():
                dropped += 1
                continue
            out += self._apply(action)
        if self.phase is Phase.DRIVING and self.command() != before:
            out.append(Say(self.status_line()))  # one status line per batch of keys, however many keys
        if dropped:
            self.dropped_keys += dropped
            self._warn(out, "key_flood", f"key flood: {dropped} key(s) dropped (more than "
                       f"{self.limiter.rate:g} keys/s; stop, end and quit always pass), "
                       f"{self.dropped_keys} in all")
        return out

    def _warn(self, out: list, kind: str, text: str) -> None:
        line = self.gate(kind, text)
        if line is not None:
            out.append(Warn(line))

    def _apply(self, action: Action) -> list:
        if action is Action.QUIT:
            self.linear = self.angular = 0.0
            return [Quit()]
        if action is Action.HELP:
            from .keys import help_text

            return [Say(help_text())]
        if action is Action.STOP:
            self.linear = self.angular = 0.0
            return []
        if action is Action.END:
            if self.phase is not Phase.DRIVING:
                return [Say(f"no episode to end ({self.phase.value})")]
            self.phase = Phase.ENDED
            self.linear = self.angular = 0.0
            return [Say(f"episode {self.episode} ended, kept (n: next random start, c: next chosen start)")]
        if action in (Action.NEW_RANDOM, Action.NEW_CHOSEN):
            return self._new_episode(action)
        # driving
        if self.phase is not Phase.DRIVING:
            out: list = []
            self._warn(out, "not_driving", f"{self.phase.value}: driving keys do nothing (n: new episode from a "
                       "random start, c: from a chosen start)")
            return out
        v, w = self.linear, self.angular
        if action is Action.FASTER:
            v += self.linear_step
        elif action is Action.SLOWER:
            v -= self.linear_step
        elif action is Action.LEFT:
            w += self.angular_step
        else:
            w -= self.angular_step
        verdict = self.guard.check(round(v, 9), round(w, 9))
        self.linear, self.angular = verdict.linear, verdict.angular
        out = []
        if verdict.problem == CLAMPED:
            self._warn(out, "limit", f"speed limit reached: {verdict.detail}")
        return out

    def _new_episode(self, action: Action) -> list:
        if self.phase is Phase.RESETTING:
            out: list = []
            self._warn(out, "resetting", "a new episode is being started already; key ignored")
            return out
        if action is Action.NEW_CHOSEN:
            if not self.starts:
                return [Say("no chosen starts (parameter starts is empty): use n for a random start")]
            start = self.starts[self._next_start % len(self.starts)]
            label = f"chosen start {self._next_start % len(self.starts) + 1}/{len(self.starts)}"
            self._next_start += 1
            reset = Reset(None, start, label)
        else:
            seed = int(self._rng.integers(0, 2**32))
            reset = Reset(seed, None, f"random start, seed {seed}")
        self.phase = Phase.RESETTING
        self.linear = self.angular = 0.0
        return [Say(f"starting an episode ({reset.label})"), reset]

    # ------------------------------------------------------------------ the simulator's answers
    def reset_done(self, ok: bool, message: str) -> list:
        if self.phase is not Phase.RESETTING:
            return []
        if not ok:
            self.phase = Phase.IDLE if self.episodes_started == 0 else Phase.ENDED
            return [Warn(f"the simulator refused the reset: {message}")]
        self.phase = Phase.DRIVING
        self.episodes_started += 1
        self.episode = episode_of_reset(message)
        self.linear = self.angular = 0.0
        return [Say(f"{message}; drive (h: help)")]

"""The demonstrations a coordinator collects before a run: stamped poses in, a task out once enough are complete.

Poses and episode boundaries come in as they are replayed (:class:`Demonstrations`, over
``tasks.soccer.recordings.EpisodeCollector``). :meth:`Demonstrations.task` says, whenever asked, whether the
first ``demo_episodes`` episodes with a touch are complete — each followed by the next episode's start for
``idle_s`` (a recording still playing), or the stream quiet for that long — and gives the task, or what is still
missing (:class:`Waiting`, one line and a key that changes only when the wait does).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

from ..envs.soccer.config import SoccerConfig
from ..tasks.soccer.recordings import EpisodeCollector, control_step_episodes
from ..tasks.soccer.task import SoccerTask
from .run import task_of
from .vectors import Problem


@dataclass(frozen=True)
class Waiting:
    key: object  # what is waited for (a notice is due when it changes)
    what: str  # one line


@dataclass(frozen=True)
class Ready:
    task: SoccerTask
    episodes: list  # the episodes resampled to the control period (what the task was made of)
    rate: tuple[str, str] | None  # ("info" | "warning", the line on the recording's rate), or None


def sample_problem(stamp_ns: int, values) -> Problem | None:
    """None if a demonstration sample can be taken: a stamp that is a time (sec >= 0, nanosec < 1e9, given as
    ``stamp_ns`` or None for a stamp whose nanosec is out of range) and finite values; else what is wrong."""
    if stamp_ns is None or stamp_ns < 0:
        return Problem("stamp", "its stamp is not a time (negative sec or nanosec >= 1e9)")
    if not all(math.isfinite(v) for v in values):
        return Problem("non-finite", f"non-finite values {tuple(values)}")
    return None


class Demonstrations:
    """The samples taken so far. ``add_robot``/``add_ball`` return None when a sample is taken, else why not (a
    stamp that is no time, a NaN/inf value, a second sample with a stamp already taken: the first one counts, so a
    re-sent message changes nothing)."""

    def __init__(self, config: SoccerConfig):
        self.config = config
        self.collector = EpisodeCollector()
        self.poses = 0  # robot poses received
        self.heard_at: float | None = None  # when the last demonstration message came
        self._stamps: tuple[set, set] = (set(), set())  # robot, ball stamps taken

    @property
    def period_ns(self) -> int:
        return int(round(self.config.control_period * 1e9))

    def _take(self, which: int, stamp_ns, values) -> Problem | None:
        problem = sample_problem(stamp_ns, values)
        if problem is None and stamp_ns in self._stamps[which]:
            problem = Problem("duplicate", f"a second sample stamped {stamp_ns} ns (the first one counts)")
        if problem is None:
            self._stamps[which].add(stamp_ns)
        return problem

    def add_robot(self, stamp_ns: int | None, pose, now: float) -> Problem | None:
        problem = self._take(0, stamp_ns, pose)
        if problem is None:
            self.collector.add_robot(stamp_ns, pose)
            self.poses += 1
            self.heard_at = now
        return problem

    def add_ball(self, stamp_ns: int | None, xy, now: float) -> Problem | None:
        problem = self._take(1, stamp_ns, xy)
        if problem is None:
            self.collector.add_ball(stamp_ns, xy)
            self.heard_at = now
        return problem

    def mark_episode(self, now: float) -> None:
        self.collector.mark_episode(now)
        self.heard_at = now

    def mark_episode_start(self, stamp_ns: int | None, now: float) -> Problem | None:
        problem = sample_problem(stamp_ns, ())
        if problem is None:
            self.collector.mark_episode_start(stamp_ns, now)
            self.heard_at = now
        return problem

    def task(self, settings: Mapping, now: float, idle_s: float, min_poses: int, gap_s: float) -> Ready | Waiting:
        """The task of the demonstrations so far under the run ``settings``, or what a run still waits for."""
        if self.heard_at is None:
            return Waiting("none", "nothing received yet")
        idle = now - self.heard_at >= idle_s
        recorded, episodes = control_step_episodes(self.collector, self.period_ns, int(min_poses),
                                                   int(float(gap_s) * 1e9), complete_last=idle,
                                                   settled_at=None if idle else now - idle_s)
        if not episodes:
            return Waiting("receiving", f"{self.poses} poses received, no episode complete yet")
        try:
            task = task_of(self.config, episodes, settings)
        except ValueError as exc:  # too few episodes with a touch, or without a goal for the scoring match
            return Waiting(str(exc), str(exc))
        return Ready(task, episodes, recording_rate(recorded, self.period_ns))


def recording_rate(recorded, period_ns: int) -> tuple[str, str] | None:
    """The line on the rate the demonstrations were recorded at (median pose period over the episodes), and its
    level: a warning for a recording slower than the control rate (every control step is then interpolated)."""
    periods = [e.period_ns for e in recorded if e.period_ns]
    if not periods:
        return None
    period = sorted(periods)[len(periods) // 2]
    hz, control_hz = 1e9 / period, 1e9 / period_ns
    if abs(period - period_ns) <= 1e-6 * period_ns:
        return "info", f"demonstrations recorded at the control rate ({control_hz:g} Hz): used as recorded"
    how = "every step interpolated between recorded poses" if period > period_ns else "resampled by stamp"
    return ("warning" if period > period_ns else "info",
            f"demonstrations recorded at {hz:.3g} Hz (median pose period over {len(periods)} episodes), the learner "
            f"steps at {control_hz:g} Hz: {how}; T_E and μ_E are counted in control steps")

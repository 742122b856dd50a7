"""Demonstration episodes from a stream of stamped poses (a replayed recording, or a live robot).

:class:`EpisodeCollector` takes robot poses and ball positions, each with its stamp, as they
arrive, plus episode boundaries, and returns the complete episodes as :class:`Episode` (stamps,
robot poses, ball positions) in stamp order. A pose pair is a robot pose and a ball position with
the same stamp.

Boundaries: an episode-start stamp (``/soccer/episode_start``) splits by stamp, which is robust to
the order in which messages of different topics are delivered; without any, an episode marker
(``/soccer/episode``) splits by arrival order; without either, a gap of more than ``gap_ns``
between consecutive stamps starts a new episode.

:func:`resample` turns an episode recorded at any rate into one pose pair per control period
(the learner's step), by stamp: sample k is at t_0 + k·period, linearly interpolated between the
two recorded pairs around it (the heading along the shorter arc). A recording whose stamps fall
on the sample times (the lockstep demo: one pair per period) comes out unchanged, bit for bit;
one at 50 Hz comes out as every 5th pair. T_E and μ_E are then counted in control steps, as the
learner counts them.
"""

from __future__ import annotations

import math
import statistics
from typing import NamedTuple


class Episode(NamedTuple):
    stamps: list  # ns
    robots: list  # (x, y, θ)
    balls: list  # (x, y)

    @property
    def period_ns(self) -> float | None:
        """The recording's median stamp difference (None for a single pair)."""
        gaps = [b - a for a, b in zip(self.stamps, self.stamps[1:])]
        return statistics.median(gaps) if gaps else None


def _lerp(a: float, b: float, f: float) -> float:
    return a if f == 0.0 else a + (b - a) * f


def _lerp_angle(a: float, b: float, f: float) -> float:
    if f == 0.0:
        return a
    d = (b - a + math.pi) % (2.0 * math.pi) - math.pi
    return a + d * f


def resample(episode: Episode, period_ns: int) -> Episode:
    """One pose pair per ``period_ns`` from the episode's first stamp to its last (see the module docstring)."""
    st, robots, balls = episode
    if not st:
        return episode
    out_t, out_r, out_b = [], [], []
    i = 0
    t = st[0]
    while t <= st[-1]:
        while i + 1 < len(st) and st[i + 1] <= t:
            i += 1
        if st[i] == t or i + 1 >= len(st):
            r, b = robots[i], balls[i]
        else:
            f = (t - st[i]) / (st[i + 1] - st[i])
            r0, r1, b0, b1 = robots[i], robots[i + 1], balls[i], balls[i + 1]
            r = (_lerp(r0[0], r1[0], f), _lerp(r0[1], r1[1], f), _lerp_angle(r0[2], r1[2], f))
            b = (_lerp(b0[0], b1[0], f), _lerp(b0[1], b1[1], f))
        out_t.append(t)
        out_r.append(tuple(r))
        out_b.append(tuple(b))
        t += period_ns
    return Episode(out_t, out_r, out_b)


class EpisodeCollector:
    def __init__(self):
        self._robot: dict[int, tuple] = {}
        self._ball: dict[int, tuple] = {}
        self._arrival: list[list[int]] = [[]]  # robot stamps per episode, by arrival order
        self._marked_at: list[float] = []  # when each arrival-order marker after the first group came
        self._starts: list[int] = []  # episode-start stamps, sorted
        self._start_seen: dict[int, float] = {}  # episode-start stamp -> when it came

    def add_robot(self, stamp_ns: int, pose) -> None:
        self._robot[int(stamp_ns)] = tuple(float(v) for v in pose)
        self._arrival[-1].append(int(stamp_ns))

    def add_ball(self, stamp_ns: int, xy) -> None:
        self._ball[int(stamp_ns)] = (float(xy[0]), float(xy[1]))

    def mark_episode(self, received_at: float = 0.0) -> None:
        """An episode starts now (in arrival order); ``received_at``: when (any clock, for ``settled_at``)."""
        if self._arrival[-1]:
            self._arrival.append([])
            self._marked_at.append(float(received_at))

    def mark_episode_start(self, stamp_ns: int, received_at: float = 0.0) -> None:
        """An episode starts at this stamp."""
        s = int(stamp_ns)
        if s not in self._starts:
            self._starts.append(s)
            self._starts.sort()
            self._start_seen[s] = float(received_at)

    def episodes(self, complete_last: bool, min_poses: int = 1, gap_ns: int | None = None,
                 settled_at: float | None = None) -> list[Episode]:
        """Complete episodes with at least ``min_poses`` pose pairs, in stamp order. The last episode counts as
        complete only with ``complete_last`` (the stream went quiet); with ``settled_at``, an earlier one only once
        the boundary after it was received at or before that time (its last poses may arrive just after the next
        episode's marker)."""
        stamps = sorted(s for s in self._robot if s in self._ball)
        if not self._starts and len(self._arrival) == 1 and gap_ns is not None:
            groups = [[]]
            for s in stamps:
                if groups[-1] and s - groups[-1][-1] > gap_ns:
                    groups.append([])
                groups[-1].append(s)
            if not complete_last:
                groups = groups[:-1]
        elif self._starts:
            bounds = self._starts + [None]
            groups = []
            for k, lo in enumerate(self._starts):
                hi = bounds[k + 1]
                if hi is None and not complete_last:
                    break
                if hi is not None and settled_at is not None and self._start_seen[hi] > settled_at:
                    break
                groups.append([s for s in stamps if s >= lo and (hi is None or s < hi)])
        else:
            have = set(stamps)
            groups = self._arrival if complete_last else self._arrival[:-1]
            if settled_at is not None and not complete_last:
                groups = [g for g, at in zip(groups, self._marked_at) if at <= settled_at]
            groups = [sorted(s for s in g if s in have) for g in groups]
        return [Episode(g, [self._robot[s] for s in g], [self._ball[s] for s in g]) for g in groups
                if len(g) >= min_poses]


def control_step_episodes(collector: EpisodeCollector, period_ns: int, min_poses: int = 1,
                          gap_ns: int | None = None, complete_last: bool = True,
                          settled_at: float | None = None) -> tuple[list[Episode], list[Episode]]:
    """The collected episodes as recorded, and resampled to one pose pair per control period (``resample``)."""
    recorded = collector.episodes(complete_last=complete_last, min_poses=min_poses, gap_ns=gap_ns,
                                  settled_at=settled_at)
    return recorded, [resample(e, period_ns) for e in recorded]

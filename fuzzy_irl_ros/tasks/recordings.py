"""Demonstration episodes from a stream of stamped poses (a replayed recording, or a live robot).

:class:`EpisodeCollector` takes robot poses and ball positions, each with its stamp, as they
arrive, plus episode boundaries, and returns the complete episodes as (robot poses, ball
positions) pairs in stamp order — the input of ``tasks.soccer.task_from_episodes``. A pose pair
is a robot pose and a ball position with the same stamp.

Boundaries: an episode-start stamp (``/soccer/episode_start``) splits by stamp, which is robust to
the order in which messages of different topics are delivered; without any, an episode marker
(``/soccer/episode``) splits by arrival order.
"""

from __future__ import annotations


class EpisodeCollector:
    def __init__(self):
        self._robot: dict[int, tuple] = {}
        self._ball: dict[int, tuple] = {}
        self._arrival: list[list[int]] = [[]]  # robot stamps per episode, by arrival order
        self._starts: list[int] = []  # episode-start stamps, sorted

    def add_robot(self, stamp_ns: int, pose) -> None:
        self._robot[int(stamp_ns)] = tuple(float(v) for v in pose)
        self._arrival[-1].append(int(stamp_ns))

    def add_ball(self, stamp_ns: int, xy) -> None:
        self._ball[int(stamp_ns)] = (float(xy[0]), float(xy[1]))

    def mark_episode(self) -> None:
        """An episode starts now (in arrival order)."""
        if self._arrival[-1]:
            self._arrival.append([])

    def mark_episode_start(self, stamp_ns: int) -> None:
        """An episode starts at this stamp."""
        s = int(stamp_ns)
        if s not in self._starts:
            self._starts.append(s)
            self._starts.sort()

    def episodes(self, complete_last: bool, min_poses: int = 1) -> list[tuple[list, list]]:
        """Complete episodes with at least ``min_poses`` pose pairs, as (robot poses, ball positions) in stamp
        order. The last episode counts as complete only with ``complete_last`` (the stream went quiet)."""
        stamps = sorted(s for s in self._robot if s in self._ball)
        if self._starts:
            bounds = self._starts + [None]
            groups = []
            for k, lo in enumerate(self._starts):
                hi = bounds[k + 1]
                if hi is None and not complete_last:
                    break
                groups.append([s for s in stamps if s >= lo and (hi is None or s < hi)])
        else:
            have = set(stamps)
            groups = self._arrival if complete_last else self._arrival[:-1]
            groups = [sorted(s for s in g if s in have) for g in groups]
        return [([self._robot[s] for s in g], [self._ball[s] for s in g]) for g in groups if len(g) >= min_poses]

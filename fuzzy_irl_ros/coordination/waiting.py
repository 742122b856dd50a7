"""Rate-limited "still waiting" notices: a node that waits (for demonstrations, for a learner) says so now and
then, and says what it waits for, instead of going quiet."""

from __future__ import annotations

from collections.abc import Hashable


class WaitNotice:
    """:meth:`due` is True the first time it is asked about a wait (``key``: what is waited for, e.g. the iteration
    awaited) and then at most every ``period_s`` while the same wait goes on; a new key (the wait changed) is due
    at once. :meth:`clear` when the wait ends."""

    def __init__(self, period_s: float):
        self.period_s = float(period_s)
        self._key: Hashable = None
        self._said_at: float | None = None

    def due(self, key: Hashable, now: float) -> bool:
        if key != self._key or self._said_at is None or now - self._said_at >= self.period_s:
            self._key, self._said_at = key, now
            return True
        return False

    def clear(self) -> None:
        self._key = self._said_at = None

"""Drop frames rather than queue them: latest-value slots and a bounded-rate pacer.

The live view must never slow the run it watches. Its ROS callbacks only put the newest value into a
:class:`Latest` slot (constant time, no I/O, a lock held for a reference swap) and wake the sender thread;
the sender takes what is new at its own pace (:class:`Pacer`: absolute deadlines on the monotonic clock,
missed ones skipped, not caught up) and never asks for what it missed. A value overwritten before it was
taken is counted as dropped, not kept. Only per-iteration records, one small message per IRL iteration,
go through a bounded queue (:class:`BoundedQueue`: oldest dropped when full), so a plot of ‖Δμ‖ misses no
iteration while the sender keeps up.
"""

from __future__ import annotations

import collections
import threading
import time
from collections.abc import Callable

__all__ = ["Latest", "BoundedQueue", "Pacer", "next_deadline"]


class Latest:
    """The newest value put; :meth:`take` returns it once (None if nothing new since the last take)."""

    __slots__ = ("_lock", "_value", "_fresh", "puts", "dropped")

    def __init__(self):
        self._lock = threading.Lock()
        self._value = None
        self._fresh = False
        self.puts = 0
        self.dropped = 0  # values replaced before anyone took them

    def put(self, value) -> None:
        with self._lock:
            if self._fresh:
                self.dropped += 1
            self._value, self._fresh = value, True
            self.puts += 1

    def take(self):
        with self._lock:
            if not self._fresh:
                return None
            self._fresh = False
            return self._value

    def again(self) -> None:
        """Offer the newest value once more (for a reader that joined late); nothing if there is none."""
        with self._lock:
            if self.puts:
                self._fresh = True

    def peek(self):
        """The newest value, new or not (None before the first put)."""
        return self._value


class BoundedQueue:
    """FIFO of at most ``maxlen`` items; a put on a full queue drops the oldest (counted)."""

    def __init__(self, maxlen: int = 1000):
        self._q: collections.deque = collections.deque(maxlen=int(maxlen))
        self._lock = threading.Lock()
        self.dropped = 0

    def put(self, item) -> None:
        with self._lock:
            if len(self._q) == self._q.maxlen:
                self.dropped += 1
            self._q.append(item)

    def drain(self) -> list:
        with self._lock:
            items = list(self._q)
            self._q.clear()
        return items


def next_deadline(deadline: int, period: int, now: int) -> int:
    """The deadline one period after ``deadline``; if that is past already, the first period boundary at or after
    ``now`` (missed periods are skipped: no burst of catch-up frames)."""
    nxt = deadline + period
    if nxt < now:
        nxt += (1 + (now - nxt - 1) // period) * period
    return nxt


class Pacer:
    """Deadlines every ``1/rate_hz`` s on the monotonic clock (ns); :meth:`due` says whether one has come and moves
    to the next. ``skipped`` counts the deadlines passed over because the sender was late."""

    def __init__(self, rate_hz: float, clock: Callable[[], int] = time.monotonic_ns):
        if not rate_hz > 0:
            raise ValueError(f"rate must be > 0, got {rate_hz!r}")
        self.clock = clock
        self.period = max(1, round(1e9 / float(rate_hz)))
        self.deadline = clock()
        self.skipped = 0

    def wait_s(self) -> float:
        """Seconds until the next deadline (0 if it has come)."""
        return max(0.0, (self.deadline - self.clock()) * 1e-9)

    def due(self) -> bool:
        now = self.clock()
        if now < self.deadline:
            return False
        nxt = next_deadline(self.deadline, self.period, now)
        self.skipped += max(0, (nxt - self.deadline) // self.period - 1)
        self.deadline = nxt
        return True

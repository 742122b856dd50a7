"""Warnings that come once per kind, not once per message: the project's one rate limiter of log lines.

Every node that rejects input (a foreign run's answer, NaN in a request, a bad batch row, a key flood, a
browser's bad command) reports it through a :class:`WarningGate`: the first rejection of a kind is logged at
once, further ones of that kind within ``period_s`` are counted and held back, and the next line of that kind
says how many were. A stream of bad messages, however fast and however varied its values, gives one line per
kind per period.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

__all__ = ["WarningGate"]


class WarningGate:
    """One warning per kind per ``period_s``; the next one of that kind says how many were held back.

    ``gate(kind, text)`` returns the line to log, or None while the kind is quiet; ``gate.warn(log, kind, text)``
    logs it through ``log``. Kinds are free strings ("rejected", "clamped", "key_flood", ...); their number is
    bounded (``max_kinds``: beyond it, every new kind shares one bucket) so a stream of distinct bad values cannot
    grow memory. ``counts``: every event per kind, logged or not; ``logged``: the lines given per kind.
    Thread-safe (a node's executor and its worker threads may share one).
    """

    def __init__(self, period_s: float = 10.0, clock: Callable[[], float] = time.monotonic, max_kinds: int = 64):
        if not period_s > 0:
            raise ValueError(f"period_s must be > 0, got {period_s!r}")
        self.period_s = float(period_s)
        self.clock = clock
        self.max_kinds = int(max_kinds)
        self._last: dict[str, float] = {}
        self._held: dict[str, int] = {}
        self._lock = threading.Lock()
        self.counts: dict[str, int] = {}  # every event per kind, logged or not
        self.logged: dict[str, int] = {}  # lines given per kind

    def __call__(self, kind: str, text: str) -> str | None:
        with self._lock:
            if kind not in self._last and len(self._last) >= self.max_kinds:
                kind = "other"
            self.counts[kind] = self.counts.get(kind, 0) + 1
            now = self.clock()
            last = self._last.get(kind)
            if last is not None and now - last < self.period_s:
                self._held[kind] = self._held.get(kind, 0) + 1
                return None
            self._last[kind] = now
            self.logged[kind] = self.logged.get(kind, 0) + 1
            held = self._held.pop(kind, 0)
        if held:
            text += f" ({held} more like it in the last {now - last:.0f} s)"
        elif last is None:
            text += f" (further ones within {self.period_s:g} s are not logged)"
        return text

    def warn(self, log: Callable[[str], object], kind: str, text: str) -> bool:
        """Log ``text`` through ``log`` unless its kind is quiet; True if it was logged."""
        line = self(kind, text)
        if line is None:
            return False
        log(line)
        return True

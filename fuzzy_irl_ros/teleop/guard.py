"""The command guard both drivers share, and warnings that come once per kind, not once per message.

A person's driver can send anything: a NaN from a broken joystick mapping, 1e300 from a typo in a panel
setting, a flood of keys from a stuck key or a paste. The guard decides, per command:

* any component not finite (NaN, ±inf) → **rejected**: the robot is told to stop (a driver that sends
  garbage must not leave the robot on its previous command);
* |linear| or |angular| beyond the limits → **clamped** to them, sign kept;
* otherwise passed as is.

Only the differential drive's components matter (``linear.x`` m/s, ``angular.z`` rad/s); the other four
Twist components are checked for finiteness and otherwise ignored, as the simulator does.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import NamedTuple

__all__ = ["CommandLimits", "Verdict", "CommandGuard", "WarningGate", "REJECTED", "CLAMPED"]

REJECTED = "rejected"  # a non-finite component: the robot is told to stop
CLAMPED = "clamped"  # beyond the limits: clamped to them


@dataclass(frozen=True)
class CommandLimits:
    """The largest |linear| (m/s) and |angular| (rad/s) a driver may command."""

    max_linear: float
    max_angular: float

    def __post_init__(self):
        for name in ("max_linear", "max_angular"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be a finite number > 0, got {v!r}")


class Verdict(NamedTuple):
    """What to command: (linear, angular), and ``problem`` (None, REJECTED or CLAMPED) with a description."""

    linear: float
    angular: float
    problem: str | None = None
    detail: str = ""


def _fmt(v: float) -> str:
    return f"{v:.6g}"


class CommandGuard:
    """Check a driver's command against :class:`CommandLimits` (see the module docstring)."""

    def __init__(self, limits: CommandLimits):
        self.limits = limits

    def check(self, linear: float, angular: float, others: Sequence[float] = ()) -> Verdict:
        """The verdict on (``linear`` m/s, ``angular`` rad/s); ``others``: the Twist's remaining components."""
        values = (linear, angular, *others)
        try:
            finite = all(math.isfinite(float(v)) for v in values)
        except (TypeError, ValueError):
            finite = False
        if not finite:
            shown = ", ".join(str(v) for v in values)
            return Verdict(0.0, 0.0, REJECTED, f"non-finite command ({shown}): rejected, robot stopped")
        v, w = float(linear), float(angular)
        lim = self.limits
        cv = max(-lim.max_linear, min(lim.max_linear, v))
        cw = max(-lim.max_angular, min(lim.max_angular, w))
        if cv != v or cw != w:
            return Verdict(cv, cw, CLAMPED,
                           f"command (linear {_fmt(v)} m/s, angular {_fmt(w)} rad/s) beyond the limits "
                           f"(|linear| <= {_fmt(lim.max_linear)}, |angular| <= {_fmt(lim.max_angular)}): "
                           f"clamped to ({_fmt(cv)}, {_fmt(cw)})")
        return Verdict(v, w)


class WarningGate:
    """One warning per kind per ``period_s``; the next one of that kind says how many were held back.

    ``gate(kind, text)`` returns the line to log, or None while the kind is quiet. Kinds are free strings
    ("rejected", "clamped", "key_flood", ...); their number is bounded (``max_kinds``: beyond it, every new
    kind shares one bucket) so a stream of distinct bad values cannot grow memory.
    """

    def __init__(self, period_s: float = 10.0, clock: Callable[[], float] = time.monotonic, max_kinds: int = 64):
        if not period_s > 0:
            raise ValueError(f"period_s must be > 0, got {period_s!r}")
        self.period_s = float(period_s)
        self.clock = clock
        self.max_kinds = int(max_kinds)
        self._last: dict[str, float] = {}
        self._held: dict[str, int] = {}
        self.counts: dict[str, int] = {}  # every event per kind, logged or not

    def __call__(self, kind: str, text: str) -> str | None:
        if kind not in self._last and len(self._last) >= self.max_kinds:
            kind = "other"
        self.counts[kind] = self.counts.get(kind, 0) + 1
        now = self.clock()
        last = self._last.get(kind)
        if last is not None and now - last < self.period_s:
            self._held[kind] = self._held.get(kind, 0) + 1
            return None
        self._last[kind] = now
        held = self._held.pop(kind, 0)
        if held:
            text += f" ({held} more like it in the last {now - last:.0f} s)"
        elif last is None:
            text += f" (further ones within {self.period_s:g} s are not logged)"
        return text

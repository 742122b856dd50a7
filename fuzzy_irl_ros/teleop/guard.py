"""The command guard both drivers share; their warnings come once per kind (:class:`~fuzzy_irl_ros.ratelimit.WarningGate`).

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
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

from ..ratelimit import WarningGate  # (re-exported: the drivers' warnings go through the project's one gate)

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

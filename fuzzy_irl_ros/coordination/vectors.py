"""The check every vector that crosses the wire gets (ω in a request, μ in an answer)."""

from __future__ import annotations

import math


def vector_problem(values, n: int) -> str | None:
    """None if ``values`` is n finite numbers, else the reason (for a rejection warning)."""
    if len(values) != n:
        return f"{len(values)} values, expected {n}"
    bad = sum(1 for v in values if not math.isfinite(v))
    return f"{bad} NaN/inf value(s)" if bad else None

"""The check every vector that crosses the wire gets (ω in a request, μ in an answer)."""

from __future__ import annotations

import math
from typing import NamedTuple


class Problem(NamedTuple):
    """What is wrong with a message: its ``kind`` (rejection warnings are rate-limited per kind) and one line."""

    kind: str
    text: str


def vector_check(values, n: int) -> Problem | None:
    """None if ``values`` is n finite numbers, else the problem: kind ``length`` or ``non-finite``."""
    if len(values) != n:
        return Problem("length", f"{len(values)} values, expected {n}")
    bad = sum(1 for v in values if not math.isfinite(v))
    return Problem("non-finite", f"{bad} NaN/inf value(s)") if bad else None


def vector_problem(values, n: int) -> str | None:
    """None if ``values`` is n finite numbers, else the reason (for a rejection warning)."""
    problem = vector_check(values, n)
    return None if problem is None else problem.text

"""The command guard both drivers share, and warnings that come once per kind and period."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from fuzzy_irl_ros.teleop.guard import CLAMPED, REJECTED, CommandGuard, CommandLimits, WarningGate

GUARD = CommandGuard(CommandLimits(0.5, 4.0))


def test_within_limits_passes_unchanged():
    assert GUARD.check(0.3, -1.5) == (0.3, -1.5, None, "")


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_anywhere_is_rejected_and_stops(bad):
    for args in ((bad, 0.0), (0.1, bad), (0.1, 0.2, (0.0, bad, 0.0, 0.0))):
        v = GUARD.check(*args)
        assert (v.linear, v.angular, v.problem) == (0.0, 0.0, REJECTED)
        assert "robot stopped" in v.detail


def test_not_a_number_is_rejected():
    assert GUARD.check("fast", 0.0).problem == REJECTED


def test_huge_values_are_clamped_with_their_sign():
    v = GUARD.check(1e300, -1e9)
    assert (v.linear, v.angular, v.problem) == (0.5, -4.0, CLAMPED)
    assert "1e+300" in v.detail and "clamped to (0.5, -4)" in v.detail


@given(st.floats(allow_nan=True, allow_infinity=True), st.floats(allow_nan=True, allow_infinity=True))
def test_the_verdict_is_always_finite_and_within_the_limits(v, w):
    out = GUARD.check(v, w)
    assert math.isfinite(out.linear) and math.isfinite(out.angular)
    assert abs(out.linear) <= 0.5 and abs(out.angular) <= 4.0
    if math.isfinite(v) and math.isfinite(w) and abs(v) <= 0.5 and abs(w) <= 4.0:
        assert (out.linear, out.angular, out.problem) == (v, w, None)


@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan, math.inf])
def test_limits_must_be_positive_and_finite(bad):
    with pytest.raises(ValueError, match="max_linear"):
        CommandLimits(bad, 1.0)


def test_warning_gate_one_per_kind_and_period_then_the_count():
    now = [0.0]
    gate = WarningGate(10.0, clock=lambda: now[0])
    first = gate("rejected", "bad")
    assert first.startswith("bad") and "not logged" in first
    assert all(gate("rejected", "bad") is None for _ in range(500))
    assert gate("clamped", "big") is not None  # another kind has its own period
    now[0] = 10.5
    again = gate("rejected", "bad")
    assert again == "bad (500 more like it in the last 10 s)"
    assert gate.counts == {"rejected": 502, "clamped": 1}


def test_warning_gate_bounds_its_kinds():
    gate = WarningGate(10.0, clock=lambda: 0.0, max_kinds=3)
    lines = [gate(f"kind{i}", "x") for i in range(100)]
    assert sum(line is not None for line in lines) == 4  # 3 kinds, then one shared bucket
    assert len(gate.counts) == 4

"""Chosen start poses for hand-driven episodes: a flat list of 5 numbers per start.

``[robot_x, robot_y, robot_theta, ball_x, ball_y, ...]`` (field frame, m and rad), the form a ROS double-array
parameter can hold. Each start must be finite and inside the field (robot and ball centres within the walls).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

from ..envs.soccer import SoccerConfig

__all__ = ["Start", "parse_starts", "START_FIELDS"]

START_FIELDS = ("robot_x", "robot_y", "robot_theta", "ball_x", "ball_y")


class Start(NamedTuple):
    robot: tuple[float, float, float]
    ball: tuple[float, float]


def parse_starts(values: Sequence[float], config: SoccerConfig, name: str = "starts") -> list[Start]:
    """The starts of a flat list; ValueError naming ``name`` and the bad start otherwise."""
    vals = [float(v) for v in values]
    k = len(START_FIELDS)
    if len(vals) % k:
        raise ValueError(f"{name} has {len(vals)} values, not a multiple of {k} ({', '.join(START_FIELDS)} per start)")
    hl, hw = config.field_length / 2, config.field_width / 2
    out = []
    for i in range(0, len(vals), k):
        rx, ry, rth, bx, by = vals[i:i + k]
        which = f"{name} start {i // k + 1}"
        if not all(math.isfinite(v) for v in (rx, ry, rth, bx, by)):
            raise ValueError(f"{which}: non-finite value in {vals[i:i + k]}")
        for label, x, y in (("robot", rx, ry), ("ball", bx, by)):
            if not (abs(x) < hl and abs(y) < hw):
                raise ValueError(f"{which}: {label} ({x:g}, {y:g}) outside the field "
                                 f"(|x| < {hl:g}, |y| < {hw:g})")
        out.append(Start((rx, ry, rth), (bx, by)))
    return out

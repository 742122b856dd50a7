"""Soccer IRL glue shared by the learner and coordinator nodes (and the demo graph).

The task definition itself is the batch experiment's, imported from
:mod:`fuzzy_irl_ros.experiments.soccer` (one implementation of each rule, see its module
docstring and ``SoccerSettings``):

* feature grid (paper Fig 8, ``soccer_grid``): the robot-relative ball (angle ∈ [0, 2π),
  distance) over 18 angle ranges (wrapping) × 10 distance ranges, cell = angle_bin * 10 +
  distance_bin (``envs.soccer.state_cell``); fuzzy view = triangular memberships of
  half-width one cell (Fig 4), crisp view = the one-hot cell (``soccer_phi``);
* an episode runs from a DEMONSTRATION's start pose until the robot first touches the ball
  (ball moved more than ``TOUCH_EPS``; ``touch_index_of``);
* μ (eq. 3, ``absorbing_mu``): Σ_t γ^t φ(x_t) up to the first touch, the touch state
  absorbing (tail γ^{T+1}/(1−γ)·φ(x_T)), averaged over the starts;
* "matched" (``frontal_touch_match``): from every demonstration start the greedy policy
  touches the ball within ceil((1 + tol)·T_E) steps (``match_caps``) with the ball within
  ± ``front_bins`` angle bins of straight ahead.

This module only adds what the ROS graph needs on top: the topic layout of ω, the
``/irl/demo_starts`` encoding, and vector validation.
"""

from __future__ import annotations

import math

import numpy as np

from ..envs.soccer import SoccerConfig
from ..experiments.soccer import SoccerSettings
from ..experiments.soccer import soccer_grid as _experiment_grid

DIMS = (("angle", 18), ("distance", 10))
N_FEATURES = 180
DEMO_START_WIDTH = 6  # rx, ry, rθ, bx, by, T_E (interfaces.DEMO_START_FIELDS)


def soccer_grid(config: SoccerConfig | None = None):
    """The batch experiment's learner grid (default fuzzy width, SoccerSettings.fuzzy_width)."""
    return _experiment_grid(config if config is not None else SoccerConfig(), SoccerSettings().fuzzy_width)


def demo_starts_array(msg_cls, dim_cls, starts, touch_steps):
    """std_msgs/Float64MultiArray, layout ("start", k) × ("value", 6): rx, ry, rθ, bx, by, T_E per row."""
    msg = msg_cls()
    k = len(starts)
    for label, size, stride in (("start", k, k * DEMO_START_WIDTH), ("value", DEMO_START_WIDTH, DEMO_START_WIDTH)):
        d = dim_cls()
        d.label, d.size, d.stride = label, int(size), int(stride)
        msg.layout.dim.append(d)
    msg.data = [float(v) for ((rx, ry, rt), (bx, by)), t in zip(starts, touch_steps)
                for v in (rx, ry, rt, bx, by, t)]
    return msg


def parse_demo_starts(values) -> tuple[list, list[int]]:
    """Flat [rx, ry, rθ, bx, by, T_E, ...] → (starts [((rx, ry, rθ), (bx, by)), ...], [T_E, ...]);
    raises ValueError (empty, not a multiple of 6, NaN/inf, T_E not a positive integer)."""
    vals = [float(v) for v in values]
    w = DEMO_START_WIDTH
    if not vals or len(vals) % w:
        raise ValueError(f"demo starts need {w} numbers each (rx, ry, rtheta, bx, by, T_E), got {len(vals)} numbers")
    if not all(math.isfinite(v) for v in vals):
        raise ValueError("demo starts contain NaN or inf")
    starts, steps = [], []
    for i in range(0, len(vals), w):
        rx, ry, rt, bx, by, t = vals[i: i + w]
        if t < 1 or t != int(t):
            raise ValueError(f"expert steps to first touch must be a positive integer, got {t!r}")
        starts.append(((rx, ry, rt), (bx, by)))
        steps.append(int(t))
    return starts, steps


def valid_vector(values, n: int) -> str | None:
    """None if ``values`` is n finite numbers, else the reason."""
    if len(values) != n:
        return f"{len(values)} values, expected {n}"
    arr = np.asarray(values, dtype=np.float64)
    if not np.all(np.isfinite(arr)):
        bad = int(np.sum(~np.isfinite(arr)))
        return f"{bad} NaN/inf value(s)"
    return None

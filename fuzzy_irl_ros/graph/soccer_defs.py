"""Soccer IRL definitions shared by the learner and coordinator nodes (and the demo graph).

* Feature grid (paper Fig 8): the robot-relative ball (angle ∈ [0, 2π), distance) over
  18 angle ranges (wrapping) × 10 distance ranges over [0, distance_max] (SoccerConfig),
  cell = angle_bin * 10 + distance_bin — the same numbering as ``envs.soccer.state_cell``.
  The fuzzy view uses triangular memberships of half-width one cell (Fig 4); the crisp
  view is the one-hot cell.
* μ (eq. 3): Σ_t γ^t φ(s_t) along an episode, starting with the episode's first state,
  averaged over episodes.
* Documented start poses (``[robot_x, robot_y, robot_theta, ball_x, ball_y]`` per start):
  the robot 0.45 m behind the ball on the ball-goal line, facing sideways (±90°), so it
  has to turn to the ball and push it into the goal. With ω = 0 the greedy policy (ties →
  action 0, forward) drives along the wall and never scores, so iteration 1 cannot match
  by accident.
* "The learner matches the expert" (reported by the learner in
  FeatureExpectation.matched): the greedy policy's rollout from EVERY evaluation start
  scores a goal within ``eval_max_steps``, i.e. it does what every demonstration does.
  (The continuous soccer task has no exact path equality like the maze; docs in the
  coordinator module.)

Defined here because ``fuzzy_irl_ros/experiments/soccer.py`` did not exist when the
nodes were written.
"""

from __future__ import annotations

import math

import numpy as np

from ..engine.features import FuzzyGrid
from ..envs.soccer import SoccerConfig

DIMS = (("angle", 18), ("distance", 10))
N_FEATURES = 180

# [rx, ry, rtheta, bx, by] per start
DEFAULT_START_POSES = (
    -0.45, 0.0, math.pi / 2, 0.0, 0.0,
    -0.45, 0.0, -math.pi / 2, 0.0, 0.0,
)


def soccer_grid(config: SoccerConfig | None = None) -> FuzzyGrid:
    c = config if config is not None else SoccerConfig()
    return FuzzyGrid(
        lows=(0.0, 0.0),
        highs=(2.0 * math.pi, float(c.distance_upper)),
        counts=(int(c.n_angle_bins), int(c.n_distance_bins)),
        wrap=(True, False),
        width=1.0,
    )


def parse_starts(values) -> list[tuple[tuple[float, float, float], tuple[float, float]]]:
    """Flat [rx, ry, rθ, bx, by, ...] → list of ((rx, ry, rθ), (bx, by)); raises ValueError."""
    vals = [float(v) for v in values]
    if not vals or len(vals) % 5:
        raise ValueError(f"start poses need 5 numbers each (rx, ry, rtheta, bx, by), got {len(vals)} numbers")
    if not all(math.isfinite(v) for v in vals):
        raise ValueError("start poses contain NaN or inf")
    return [((vals[i], vals[i + 1], vals[i + 2]), (vals[i + 3], vals[i + 4])) for i in range(0, len(vals), 5)]


def phi_sum(grid: FuzzyGrid, states, gamma: float, fuzzy: bool) -> np.ndarray:
    """Σ_t γ^t φ(s_t) over (angle, distance) states (eq. 3 for one episode)."""
    out = np.zeros(grid.n_features)
    for t, x in enumerate(states):
        if fuzzy:
            cells, weights = grid.memberships(x)
            np.add.at(out, cells, (gamma**t) * weights)
        else:
            out[grid.crisp_cell(x)] += gamma**t
    return out


def valid_vector(values, n: int) -> str | None:
    """None if ``values`` is n finite numbers, else the reason."""
    if len(values) != n:
        return f"{len(values)} values, expected {n}"
    arr = np.asarray(values, dtype=np.float64)
    if not np.all(np.isfinite(arr)):
        bad = int(np.sum(~np.isfinite(arr)))
        return f"{bad} NaN/inf value(s)"
    return None

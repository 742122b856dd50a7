"""What the world reports after a reset or a step, computed where the world is read (compiled).

An observation is (x, y, θ wrapped, ball x, ball y, α, d, β, D, touched, terminal code): the robot pose and ball
position, the geometry a learner's state is made of (:func:`~fuzzy_irl_ros.envs.soccer.geometry.ball_geometry`:
the ball's angle and distance from the robot and the field goal's bearing from the robot–ball line; and
:func:`~fuzzy_irl_ros.envs.soccer.geometry.goal_distance`, the ball's distance to the field goal), whether the
ball moved since the episode's start (:func:`~fuzzy_irl_ros.envs.soccer.rules.ball_moved`) and
:func:`~fuzzy_irl_ros.envs.soccer.rules.terminal_code`. Which of α, d, β, D a learner uses, and how it cuts them into
cells, is its state space's business (``tasks.soccer.state_space``).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numba import njit

from .geometry import ball_geometry, goal_distance, wrap_angle
from .rules import ball_moved, terminal_code

#: the fields of an observation, in order (also the columns of the compiled rollouts' rows)
OBSERVATION_FIELDS = ("x", "y", "theta", "ball_x", "ball_y", "angle", "distance", "bearing", "goal_distance", "touched",
                      "terminal")
OBSERVATION_COLUMNS = len(OBSERVATION_FIELDS)
#: the columns of the touch flag and of the terminal code
TOUCHED_COLUMN = OBSERVATION_FIELDS.index("touched")
TERMINAL_COLUMN = OBSERVATION_FIELDS.index("terminal")


def observation_params(ball_start: Sequence[float], field_goal: Sequence[float], lines: tuple) -> np.ndarray:
    """The ``params`` of :func:`observe`: the ball's position at the episode's start (for the touch), the field
    goal's centre (x, y) (for β) and the six numbers of ``rules.field_lines`` (for the terminal test)."""
    return np.array((float(ball_start[0]), float(ball_start[1]), float(field_goal[0]), float(field_goal[1]))
                    + tuple(lines), dtype=np.float64)


@njit(cache=True)
def observe(x, y, th, bx, by, params):
    """The observation of a robot pose (θ not wrapped) and a ball position; ``params`` from
    :func:`observation_params`."""
    th = wrap_angle(th)
    a, d, b = ball_geometry(x, y, th, bx, by, params[2], params[3])
    moved = ball_moved(params[0], params[1], bx, by)
    code = terminal_code(x, y, bx, by, (params[4], params[5], params[6], params[7], params[8], params[9]))
    return x, y, th, bx, by, a, d, b, goal_distance(bx, by, params[2], params[3]), moved, code

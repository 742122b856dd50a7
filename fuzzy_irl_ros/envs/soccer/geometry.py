"""The field's geometry as the world observes it: angles, the ball seen from the robot, the field goal's bearing.

All compiled (numba) and callable from Python and from other compiled code. ``math.atan2`` is libm's atan2 (what
CPython calls), ``np.fmod`` is C's fmod (exact, as CPython's ``math.fmod``) and ``math.hypot`` is CPython's own
(:func:`~fuzzy_irl_ros.envs.soccer.hypot.py_hypot`), so the compiled functions give the bits of the same
expressions in Python (``test/tasks/soccer/test_soccer_worlds.py`` checks them against Python versions).
numba's cache does not see edits to a called compiled function in another file: after changing one, clear the
callers' ``__pycache__/*.nb[ic]`` (envs/soccer/, tasks/soccer/).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numba import njit

from .hypot import py_hypot

TWO_PI = 2.0 * math.pi

#: Radius (m) of the wall segments: thick, so that a robot driven into a wall can never tunnel through it.
WALL_RADIUS = 0.05


@njit(cache=True, inline='always')
def mod_two_pi(a):
    """``a % TWO_PI`` with Python's semantics, bit for bit (inlined into the per-step kernels).

    Within one turn of [0, 2π) it needs no float modulo: for a in [2π, 4π) the result ``a - 2π`` is exact
    (Sterbenz), as fmod is; for a in (−2π, 0) it is the ``a + 2π`` the modulo adds after fmod returns a (which may
    round to 2π, as with ``%``). Zeros of either sign, NaN and anything further out take ``%`` itself (−0.0 gives
    +0.0 there). ``test_soccer_geometry.py`` compares it with ``%``.
    """
    if 0.0 < a < TWO_PI:
        return a
    if TWO_PI <= a < 2.0 * TWO_PI:
        return a - TWO_PI
    if -TWO_PI < a < 0.0:
        return a + TWO_PI
    return a % TWO_PI


@njit(cache=True)
def wrap_angle(a):
    """Wrap an angle into [0, 2π)."""
    a = np.fmod(a, TWO_PI)
    if a < 0.0:
        a += TWO_PI
    if a >= TWO_PI:  # fmod of tiny negatives can round up to 2π
        a = 0.0
    return a


@njit(cache=True)
def relative_ball(x, y, th, bx, by):
    """(α ∈ [0, 2π), d) of the ball at (bx, by) seen from the robot pose (x, y, θ): the angle from the heading to the
    robot→ball direction (anticlockwise positive) and the centre-to-centre distance (m)."""
    dx, dy = bx - x, by - y
    return wrap_angle(math.atan2(dy, dx) - th), py_hypot(dx, dy)


def relative_ball_from(robot_pose: Sequence[float], ball_xy: Sequence[float]) -> tuple:
    """(α ∈ [0, 2π), d) of the ball as seen from a robot pose (:func:`relative_ball`)."""
    x, y, th = robot_pose
    return relative_ball(float(x), float(y), float(th), float(ball_xy[0]), float(ball_xy[1]))


@njit(cache=True)
def field_goal_bearing(x, y, bx, by, gx, gy):
    """β ∈ [0, 2π), the bearing of the field goal at (gx, gy) from the robot–ball line: the direction ball → goal
    minus the direction robot (x, y) → ball (bx, by), anticlockwise positive, wrapped.

    β = 0 when robot, ball and goal are lined up with the robot behind the ball, so that driving at the ball pushes
    it at the goal; β = π when the robot is between the ball and the goal. With the ball at rest, β changes by −Δψ
    when the robot→ball direction ψ turns by Δψ (``TransitionModel.bearing``)."""
    return wrap_angle(math.atan2(gy - by, gx - bx) - math.atan2(by - y, bx - x))


@njit(cache=True)
def ball_geometry(x, y, th, bx, by, gx, gy):
    """(α, d, β) of a robot pose (x, y, θ), a ball position and the field goal (gx, gy): :func:`relative_ball` and
    :func:`field_goal_bearing` in one call (what the world observes each step; a learner's state is made of it)."""
    a, d = relative_ball(x, y, th, bx, by)
    return a, d, field_goal_bearing(x, y, bx, by, gx, gy)


@njit(cache=True)
def goal_distance(bx, by, gx, gy):
    """D, the distance (m) from the ball at (bx, by) to the field goal's centre (gx, gy): how far the ball still has
    to go (part of the whole-kick learner state of ``tasks.soccer.state_space``)."""
    return py_hypot(gx - bx, gy - by)


def wall_segments(config) -> list:
    """The walls' segments ((x0, y0), (x1, y1)) of a :class:`~fuzzy_irl_ros.envs.soccer.config.SoccerConfig`,
    offset outwards by :data:`WALL_RADIUS` so that their inner faces lie exactly on the field and goal-box lines."""
    c = config
    hl, hw, gw, gd = c.field_length / 2, c.field_width / 2, c.goal_width / 2, c.goal_depth
    o = WALL_RADIUS
    return [
        ((-hl - o, -hw - o), (hl + o, -hw - o)),  # bottom side
        ((-hl - o, hw + o), (hl + o, hw + o)),  # top side
        ((-hl - o, -hw - o), (-hl - o, hw + o)),  # own end wall (closed)
        ((hl + o, -hw - o), (hl + o, -gw - o)),  # goal end wall, below the mouth
        ((hl + o, gw + o), (hl + o, hw + o)),  # goal end wall, above the mouth
        ((hl + o, -gw - o), (hl + gd + o, -gw - o)),  # goal box bottom
        ((hl + o, gw + o), (hl + gd + o, gw + o)),  # goal box top
        ((hl + gd + o, -gw - o), (hl + gd + o, gw + o)),  # goal box back
    ]

"""The game's rules on positions: the touch, the goal, and the ends of an episode.

Each rule is one compiled function of numbers (numba), which the world's properties, the compiled observation
(:mod:`~fuzzy_irl_ros.envs.soccer.observation`), the simulator node, the demonstrations and the match tests all
call, so there is one definition of each. A ``*_at`` function takes the field's numbers; the Python wrappers take a
:class:`~fuzzy_irl_ros.envs.soccer.config.SoccerConfig`.
"""

from __future__ import annotations

from collections.abc import Sequence

from numba import njit

from .hypot import py_hypot

#: Ball displacement (m) since the episode's start that counts as "the robot touched the ball".
TOUCH_EPS = 1e-5

#: The episode ends for these reasons (``SoccerWorld.terminal_reason``), in the order they are tested.
TERMINAL_REASONS = ("goal", "ball_out", "ball_lodged", "robot_out")
#: :func:`terminal_code` of a goal
GOAL_CODE = 1 + TERMINAL_REASONS.index("goal")


@njit(cache=True)
def ball_moved(x0, y0, x, y):
    """The ball moved more than TOUCH_EPS from (x0, y0) to (x, y): :func:`ball_touched` on numbers."""
    return py_hypot(x - x0, y - y0) > TOUCH_EPS


def ball_touched(ball_start: Sequence[float], ball_xy: Sequence[float]) -> bool:
    """The robot has touched the ball: it moved more than TOUCH_EPS from where it was at the episode's start."""
    return bool(ball_moved(float(ball_start[0]), float(ball_start[1]), float(ball_xy[0]), float(ball_xy[1])))


@njit(cache=True)
def ball_in_goal_at(bx, by, field_length, goal_width, ball_radius):
    """:func:`ball_in_goal` on numbers."""
    return bx - ball_radius > field_length / 2 and abs(by) < goal_width / 2


def ball_in_goal(ball_xy: Sequence[float], config) -> bool:
    """A goal: the ball has completely crossed the goal line inside the mouth (``ball_x - r > L/2``, ``|y| < w/2``),
    as in the football rule."""
    return bool(ball_in_goal_at(float(ball_xy[0]), float(ball_xy[1]), config.field_length, config.goal_width,
                                config.ball_radius))


@njit(cache=True)
def ball_out_at(bx, by, field_length, field_width, goal_width, goal_depth, ball_radius):
    """The ball centre more than a radius beyond the inner wall faces (field or goal box): a tunnelling guard."""
    hl, hw = field_length / 2, field_width / 2
    tol = ball_radius
    if abs(by) > hw + tol or bx < -hl - tol:
        return True
    if bx > hl + tol:  # past the goal line: must be inside the goal box
        return abs(by) > goal_width / 2 + tol or bx > hl + goal_depth + tol
    return False


@njit(cache=True)
def robot_out_at(x, y, field_length, field_width, goal_width, goal_depth):
    """The robot centre outside the field and goal box: a tunnelling guard."""
    hl, hw = field_length / 2, field_width / 2
    if abs(y) > hw or x < -hl or x > hl + goal_depth:
        return True
    return x > hl and abs(y) > goal_width / 2


@njit(cache=True)
def ball_lodged_at(bx, by, field_length, field_width, ball_radius, corner_margin):
    """The ball within ``corner_margin`` of a side and an end wall: stuck in a corner, where a pushing robot cannot
    get behind it."""
    hl, hw, m = field_length / 2, field_width / 2, corner_margin + ball_radius
    return abs(by) > hw - m and abs(bx) > hl - m


@njit(cache=True)
def terminal_code(x, y, bx, by, lines):
    """Why the episode is over as 1 + an index into TERMINAL_REASONS (goal, ball out, ball lodged, robot out, the
    first that holds), 0 if it is not, for the robot at (x, y) and the ball at (bx, by). ``lines``:
    (field_length, field_width, goal_width, goal_depth, ball_radius, corner_margin), :func:`field_lines`."""
    length, width, goal_width, goal_depth, radius, margin = lines
    if ball_in_goal_at(bx, by, length, goal_width, radius):
        return 1
    if ball_out_at(bx, by, length, width, goal_width, goal_depth, radius):
        return 2
    if ball_lodged_at(bx, by, length, width, radius, margin):
        return 3
    if robot_out_at(x, y, length, width, goal_width, goal_depth):
        return 4
    return 0


def field_lines(config) -> tuple:
    """The ``lines`` argument of :func:`terminal_code` for a config."""
    return (float(config.field_length), float(config.field_width), float(config.goal_width),
            float(config.goal_depth), float(config.ball_radius), float(config.corner_margin))

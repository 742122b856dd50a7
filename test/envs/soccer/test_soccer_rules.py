"""envs.soccer.rules: the touch, the goal and the ends of an episode, compiled, against the Python they replaced."""

from __future__ import annotations

import math

import numpy as np

from fuzzy_irl_ros.envs.soccer.config import SoccerConfig
from fuzzy_irl_ros.envs.soccer.geometry import TWO_PI
from fuzzy_irl_ros.envs.soccer.rules import TERMINAL_REASONS, TOUCH_EPS, ball_in_goal, ball_touched
from fuzzy_irl_ros.envs.soccer.world import SoccerWorld

CONFIG = SoccerConfig()


def test_touch_is_strictly_more_than_eps():
    assert not ball_touched((0.0, 0.0), (TOUCH_EPS, 0.0))
    assert ball_touched((0.0, 0.0), (TOUCH_EPS * 1.01, 0.0))
    assert ball_touched((1.0, 1.0), (1.0, 1.0 - 2e-5))


# the Python functions the compiled rules replaced, kept here verbatim
def _py_ball_touched(ball_start, ball_xy):
    return math.hypot(ball_xy[0] - ball_start[0], ball_xy[1] - ball_start[1]) > TOUCH_EPS


def _py_terminal_reason(robot_xy, ball_xy, c):
    """SoccerWorld.goal_scored / ball_out / ball_lodged / robot_out / terminal_reason as they were."""
    bx, by = ball_xy
    x, y = robot_xy
    hl, hw = c.field_length / 2, c.field_width / 2
    if bx - c.ball_radius > c.field_length / 2 and abs(by) < c.goal_width / 2:
        return "goal"
    tol = c.ball_radius
    if abs(by) > hw + tol or bx < -hl - tol:
        return "ball_out"
    if bx > hl + tol and (abs(by) > c.goal_width / 2 + tol or bx > hl + c.goal_depth + tol):
        return "ball_out"
    m = c.corner_margin + c.ball_radius
    if abs(by) > hw - m and abs(bx) > hl - m:
        return "ball_lodged"
    if abs(y) > hw or x < -hl or x > hl + c.goal_depth or (x > hl and abs(y) > c.goal_width / 2):
        return "robot_out"
    return None


def _points(rng, n):
    """Robot poses and ball positions over and around the field, many on the lines the tests draw."""
    c = CONFIG
    hl, hw = c.field_length / 2, c.field_width / 2
    robots = np.column_stack([rng.uniform(-hl - 0.3, hl + 0.4, n), rng.uniform(-hw - 0.2, hw + 0.2, n),
                              rng.uniform(-20.0, 20.0, n)])
    balls = np.column_stack([rng.uniform(-hl - 0.1, hl + c.goal_depth + 0.1, n), rng.uniform(-hw - 0.1, hw + 0.1, n)])
    edges = [hl + c.ball_radius, hl, -hl, hw, -hw, c.goal_width / 2, hl - c.corner_margin - c.ball_radius,
             hl + c.goal_depth + c.ball_radius, hw + c.ball_radius, 0.0, -0.0]
    k = n // 4
    balls[:k, 0] = rng.choice(edges, k) + rng.choice([0.0, 1e-16, -1e-16, 1e-9], k)
    balls[k:2 * k, 1] = rng.choice(edges, k) * rng.choice([1, -1], k)
    robots[2 * k:3 * k, 0] = rng.choice(edges, k)
    robots[2 * k:3 * k, 2] = rng.choice([0.0, -0.0, TWO_PI, -TWO_PI, math.pi, 1e-17, -1e-17], k)
    balls[3 * k:3 * k + 50] = robots[3 * k:3 * k + 50, :2]  # the ball on the robot's centre
    balls[3 * k + 50:3 * k + 100, 0] = robots[3 * k + 50:3 * k + 100, 0]  # straight above / below
    return robots, balls


def test_compiled_touch_and_terminal_tests_are_the_python_ones():
    rng = np.random.default_rng(12)
    robots, balls = _points(rng, 20000)
    world = SoccerWorld(CONFIG)
    reasons = set()
    for r, b in zip(robots.tolist(), balls.tolist()):
        b0 = (b[0] + rng.choice([0.0, TOUCH_EPS, -TOUCH_EPS * 0.7, 1e-6, 1e-4]), b[1] + rng.choice([0.0, TOUCH_EPS * 0.7]))
        assert ball_touched(b0, b) == _py_ball_touched(b0, b)
        want = _py_terminal_reason(r[:2], b, CONFIG)
        assert ball_in_goal(b, CONFIG) == (want == "goal")
        world.robot.position, world.ball.position = r[:2], b
        assert world.terminal_reason == want
        assert world.goal_scored == (want == "goal")
        if want != "goal":
            assert world.ball_out == (want == "ball_out")
        if want not in ("goal", "ball_out"):
            assert world.ball_lodged == (want == "ball_lodged")
        if want is None:
            assert not world.robot_out
        reasons.add(want)
    assert reasons == {None, *TERMINAL_REASONS}

"""envs.soccer.world: the pymunk world's physics and controls."""

import math

import numpy as np
import pytest

from fuzzy_irl_ros.envs.soccer.actions import BACKWARD, FORWARD, ROTATE_CCW, ROTATE_CW
from fuzzy_irl_ros.envs.soccer.config import SoccerConfig
from fuzzy_irl_ros.envs.soccer.geometry import wrap_angle
from fuzzy_irl_ros.envs.soccer.world import SoccerWorld

CFG = SoccerConfig()


def _inside(world, slack=1e-3):
    c = world.config
    bx, by = world.ball_position
    hl, hw, gw = c.field_length / 2, c.field_width / 2, c.goal_width / 2
    if abs(by) > hw - c.ball_radius + slack or bx < -hl + c.ball_radius - slack:
        return False
    if bx > hl - c.ball_radius + slack:  # at/over the goal line: must be in the mouth/box
        return abs(by) < gw - c.ball_radius + slack and bx < hl + c.goal_depth - c.ball_radius + slack
    return True


def test_ball_stays_inside_field_under_random_actions():
    world = SoccerWorld(CFG)
    rng = np.random.default_rng(123)
    for _ in range(6):
        world.reset(rng=rng)
        for _ in range(150):
            world.step_discrete(int(rng.integers(4)))
            assert _inside(world), world.ball_position
            assert not world.ball_out and not world.robot_out


def test_ball_hit_hard_stays_inside():
    # ball fired at walls, corners and the goal box at 3 m/s (3x what the robot
    # can give it); pymunk is discrete, so the overlap at impact is up to v*dt
    world = SoccerWorld(CFG)
    for ang in np.linspace(0, 2 * math.pi, 17)[:-1]:
        world.reset((-0.9, -0.7, 0.0), (0.0, 0.0))
        world.ball.velocity = (3 * math.cos(ang), 3 * math.sin(ang))
        for _ in range(40):
            world.step_discrete(FORWARD)
            assert _inside(world, slack=3.0 * CFG.dt), (ang, world.ball_position)
            assert not world.ball_out


def test_forward_and_backward_move_along_heading():
    world = SoccerWorld(CFG)
    th = 0.7
    world.reset((0.0, 0.0, th), (0.8, -0.6))
    for _ in range(5):
        world.step_discrete(FORWARD)
    x, y, th2 = world.robot_pose
    assert math.hypot(x, y) > 0.15
    assert abs(math.atan2(y, x) - th) < 1e-3
    assert abs(th2 - th) < 1e-6
    world.reset((0.0, 0.0, th), (0.8, -0.6))
    for _ in range(5):
        world.step_discrete(BACKWARD)
    x, y, _ = world.robot_pose
    assert x < -0.05 and y < -0.05
    assert abs(wrap_angle(math.atan2(y, x) - th) - math.pi) < 1e-3


def test_rotation_signs():
    world = SoccerWorld(CFG)
    world.reset((0.0, 0.0, 1.0), (0.8, 0.6))
    world.step_discrete(ROTATE_CCW)
    x, y, th = world.robot_pose
    assert th > 1.0 + math.radians(5)  # anticlockwise = +theta
    assert math.hypot(x, y) < 1e-3  # turns on the spot
    world.reset((0.0, 0.0, 1.0), (0.8, 0.6))
    world.step_discrete(ROTATE_CW)
    assert world.robot_pose[2] < 1.0 - math.radians(5)


def test_continuous_command_is_clamped():
    world = SoccerWorld(CFG)
    v, w = world.clamp_twist(10.0, 0.0)
    assert v == pytest.approx(CFG.max_wheel_speed)
    v, w = world.clamp_twist(0.0, 100.0)
    assert w == pytest.approx(2 * CFG.max_wheel_speed / CFG.wheel_base)
    world.reset((0.0, 0.0, 0.0), (0.8, 0.6))
    for _ in range(5):
        world.step_velocity(0.3, 1.0)
    x, y, th = world.robot_pose
    assert x > 0.05 and y > 0.0 and th > 0.4


def test_robot_pushes_ball():
    world = SoccerWorld(CFG)
    world.reset((0.0, 0.0, 0.0), (0.2, 0.0))
    for _ in range(10):
        world.step_discrete(FORWARD)
    bx, by = world.ball_position
    assert bx > 0.4 and abs(by) < 0.02

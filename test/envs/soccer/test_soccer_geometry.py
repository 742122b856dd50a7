"""envs.soccer.geometry: angles and the ball seen from the robot."""

import math

import numpy as np
import pytest

from fuzzy_irl_ros.envs.soccer.config import SoccerConfig
from fuzzy_irl_ros.envs.soccer.geometry import TWO_PI, ball_geometry, field_goal_bearing, mod_two_pi, relative_ball
from fuzzy_irl_ros.envs.soccer.world import SoccerWorld

CFG = SoccerConfig()


def test_mod_two_pi_is_python_modulo_bit_for_bit():
    """The kernels' shortcut for ``a % TWO_PI`` gives the very same double (sign of zero included) everywhere:
    the edges of each shortcut range, zeros, tiny values either side of them, far values, infinities and NaN."""
    import struct

    def bits(x):
        return struct.pack("<d", x)

    edges = [0.0, -0.0, TWO_PI, -TWO_PI, 2 * TWO_PI, -2 * TWO_PI, 3 * TWO_PI, math.pi, -math.pi, 1e300, -1e300]
    values = [math.inf, -math.inf, 5e-324, -5e-324, 1e-17, -1e-17]
    for e in edges:
        values += [e, np.nextafter(e, math.inf), np.nextafter(e, -math.inf)]
    values += list(np.random.default_rng(3).uniform(-3 * TWO_PI, 3 * TWO_PI, size=20_000))
    for x in map(float, values):
        got, want = mod_two_pi(x), x % TWO_PI if math.isfinite(x) else math.nan
        assert (math.isnan(got) and math.isnan(want)) or bits(got) == bits(want), x


def test_relative_ball():
    world = SoccerWorld(CFG)
    world.reset((0.0, 0.0, math.pi / 2), (0.0, -0.5))  # ball behind
    a, d = world.relative_ball()
    assert a == pytest.approx(math.pi) and d == pytest.approx(0.5)
    world.reset((0.0, 0.0, 0.0), (0.3, -0.01))  # just clockwise of heading
    a, _ = world.relative_ball()
    assert 0 <= a < 2 * math.pi and TWO_PI - math.radians(20) <= a  # the last of 18 angle ranges


def test_field_goal_bearing_is_zero_when_lined_up_and_pi_when_between():
    gx, gy = CFG.goal_center
    assert field_goal_bearing(-0.5, 0.0, 0.0, 0.0, gx, gy) == 0.0  # robot behind the ball, both on the goal line
    assert field_goal_bearing(0.5, 0.0, 0.0, 0.0, gx, gy) == pytest.approx(math.pi)  # robot between ball and goal
    assert ball_geometry(-0.5, 0.0, 0.0, 0.0, 0.0, gx, gy) == (*relative_ball(-0.5, 0.0, 0.0, 0.0, 0.0), 0.0)

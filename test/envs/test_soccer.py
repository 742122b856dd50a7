"""Tests for the pymunk soccer world, env, expert, demonstrations and renderer."""

import math
import os

import numpy as np
import pytest

from fuzzy_irl_ros.envs.soccer import (
    BACKWARD,
    FORWARD,
    ROTATE_CCW,
    ROTATE_CW,
    SoccerConfig,
    SoccerEnv,
    SoccerWorld,
    angle_bin,
    cell_to_bins,
    TWO_PI,
    distance_bin,
    mod_two_pi,
    state_cell,
    wrap_angle,
)
from fuzzy_irl_ros.envs.soccer_expert import (
    Demonstration,
    SoccerVelocityExpert,
    generate_demonstrations,
    run_expert,
)
from fuzzy_irl_ros.envs.soccer_render import render_state, render_world, save_gif, save_png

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


def test_config_yaml_matches_defaults():
    assert SoccerConfig.from_yaml() == CFG
    with pytest.raises(ValueError):
        SoccerConfig.from_dict({"no_such_key": 1})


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


def test_same_seed_same_trajectory():
    def run(seed):
        env = SoccerEnv()
        obs, _ = env.reset(seed=seed)
        traj = [obs]
        rng = np.random.default_rng(7)
        for _ in range(80):
            obs, *_ = env.step(int(rng.integers(4)))
            traj.append(obs)
        return np.array(traj), env.world.robot_pose, env.world.ball_position

    a, b, c = run(5), run(5), run(6)
    assert np.array_equal(a[0], b[0]) and a[1] == b[1] and a[2] == b[2]
    assert not np.array_equal(a[0], c[0])


def test_angle_and_distance_binning():
    eps = 1e-9
    assert angle_bin(2 * math.pi - 1e-6, CFG) == 17
    assert angle_bin(1e-6, CFG) == 0
    assert angle_bin(-1e-6, CFG) == 17  # wraps
    assert angle_bin(-eps * 1e-9, CFG) in (0, 17)  # no crash / out of range at -0
    assert angle_bin(2 * math.pi, CFG) == 0
    assert angle_bin(math.radians(19.99), CFG) == 0
    assert angle_bin(math.radians(20.01), CFG) == 1
    assert angle_bin(math.radians(-20.01), CFG) == 16
    assert angle_bin(4 * math.pi + math.radians(45), CFG) == 2
    w = CFG.distance_upper / CFG.n_distance_bins
    assert distance_bin(0.0, CFG) == 0
    assert distance_bin(w * 0.99, CFG) == 0
    assert distance_bin(w * 1.01, CFG) == 1
    assert distance_bin(100.0, CFG) == 9  # last range catches everything beyond
    assert state_cell(math.radians(45), w * 3.5, CFG) == 2 * 10 + 3
    assert state_cell(-1e-6, 100.0, CFG) == 179
    for cell in range(CFG.n_cells):
        ab, db = cell_to_bins(cell, CFG)
        assert state_cell(math.radians(20 * ab + 10), w * (db + 0.5), CFG) == cell
    cfg_diag = SoccerConfig(distance_max=None)
    assert cfg_diag.distance_upper == pytest.approx(math.hypot(2.2, 1.8))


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
    assert 0 <= a < 2 * math.pi and angle_bin(a, CFG) == 17


def test_goal_scored_and_reward():
    env = SoccerEnv()
    env.reset(seed=0, options={"robot_pose": (0.6, 0.0, 0.0), "ball": (0.8, 0.0)})
    total, term = 0.0, False
    for _ in range(40):
        _, r, term, trunc, info = env.step(FORWARD)
        total += r
        if term:
            break
    assert term and info["goal_scored"] and total == 1.0


FIXED_STARTS = [
    ((-0.5, 0.0, 0.0), (0.0, 0.0)),  # behind the ball, facing the goal
    ((0.5, 0.0, math.pi), (0.0, 0.0)),  # in front of the ball, facing it
    ((0.3, 0.5, -1.0), (-0.2, -0.3)),  # to the side, facing away
    ((-0.8, -0.6, 2.5), (0.5, 0.4)),  # far corner
    ((0.7, -0.3, 1.5), (0.2, 0.5)),
    ((0.0, 0.6, 4.0), (0.6, -0.5)),
]


@pytest.mark.parametrize("robot_pose,ball", FIXED_STARTS)
def test_expert_scores_from_fixed_starts(robot_pose, ball):
    demo = run_expert(CFG, robot_pose, ball)
    assert demo.success, (robot_pose, ball, len(demo))
    assert set(np.unique(demo.actions)) <= {0, 1, 2, 3}


def test_expert_success_rate_random_starts():
    demos = generate_demonstrations(CFG, 20, seed=1000)
    assert sum(d.success for d in demos) >= 18


def test_velocity_expert_scores():
    world = SoccerWorld(CFG)
    expert = SoccerVelocityExpert(CFG)
    world.reset((0.5, 0.3, math.pi), (0.0, 0.0))
    for _ in range(CFG.max_steps):
        world.step_velocity(*expert.act(world.robot_pose, world.ball_position))
        if world.goal_scored:
            break
    assert world.goal_scored


def test_check_env():
    from gymnasium.utils.env_checker import check_env

    check_env(SoccerEnv().unwrapped, skip_render_check=True)
    check_env(SoccerEnv(render_mode="rgb_array").unwrapped)


def test_env_truncates_and_spaces():
    env = SoccerEnv(max_steps=5)
    obs, info = env.reset(seed=3, options={"robot_pose": (-0.8, 0.0, math.pi), "ball": (0.5, 0.5)})
    assert env.observation_space.contains(obs) and 0 <= info["cell"] < 180
    for i in range(5):
        obs, r, term, trunc, info = env.step(ROTATE_CCW)
        assert env.observation_space.contains(obs)
    assert trunc and not term


def test_demo_roundtrip_and_bad_file(tmp_path):
    demo = run_expert(CFG, (-0.5, 0.1, 0.3), (0.0, 0.0), max_steps=30)
    p = str(tmp_path / "demo.npz")
    demo.save(p)
    back = Demonstration.load(p)
    for k in ("robot_pose", "ball", "actions", "states", "cells"):
        assert np.array_equal(getattr(demo, k), getattr(back, k))
    assert back.success == demo.success and len(back) == len(demo)
    assert back.cells[0] == state_cell(*back.states[0], CFG)
    bad = tmp_path / "garbage.npz"
    bad.write_bytes(b"not a zip file")
    with pytest.raises(ValueError, match="garbage.npz"):
        Demonstration.load(str(bad))
    other = tmp_path / "other.npz"
    np.savez(other, x=np.zeros(3))
    with pytest.raises(ValueError, match="other.npz"):
        Demonstration.load(str(other))
    with pytest.raises(ValueError, match="missing.npz"):
        Demonstration.load(str(tmp_path / "missing.npz"))


def test_render_and_save(tmp_path):
    env = SoccerEnv(render_mode="rgb_array")
    env.reset(seed=1)
    frames = [env.render()]
    for _ in range(3):
        env.step(FORWARD)
        frames.append(env.render())
    f = frames[-1]
    assert f.dtype == np.uint8 and f.ndim == 3 and f.shape[2] == 3
    img = render_state(CFG, (0, 0, 0), (0.1, 0), agent_path=[(0, 0), (0.5, 0.5)], expert_path=[(0, 0), (-0.5, 0.2)])
    assert img.shape == f.shape
    assert os.path.getsize(save_png(img, str(tmp_path / "a.png"))) > 0
    assert os.path.getsize(save_gif(frames, str(tmp_path / "a.gif"))) > 0
    assert render_world(env.world).shape == f.shape

"""envs.soccer.env: the gymnasium environment fuzzy_irl_ros:Soccer-v0."""

import math

import gymnasium as gym
import numpy as np

import fuzzy_irl_ros  # noqa: F401  (registers the environments)
from fuzzy_irl_ros.envs.soccer.actions import FORWARD, ROTATE_CCW
from fuzzy_irl_ros.envs.soccer.env import SoccerEnv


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


def test_check_env():
    from gymnasium.utils.env_checker import check_env

    check_env(SoccerEnv().unwrapped, skip_render_check=True)
    check_env(SoccerEnv(render_mode="rgb_array").unwrapped)


def test_env_truncates_and_spaces():
    env = SoccerEnv(max_steps=5)
    obs, info = env.reset(seed=3, options={"robot_pose": (-0.8, 0.0, math.pi), "ball": (0.5, 0.5)})
    assert env.observation_space.contains(obs)
    assert 0.0 <= info["angle"] < 2 * math.pi and info["distance"] == math.hypot(0.5 - -0.8, 0.5 - 0.0)
    for i in range(5):
        obs, r, term, trunc, info = env.step(ROTATE_CCW)
        assert env.observation_space.contains(obs)
    assert trunc and not term


def test_importing_the_package_registers_soccer_v0():
    env = gym.make("fuzzy_irl_ros:Soccer-v0")
    assert isinstance(env.unwrapped, SoccerEnv)
    obs, info = env.reset(seed=0)
    assert obs.shape == (8,)
    assert set(info) == {"angle", "distance", "robot_pose", "ball_position", "goal_scored", "steps"}

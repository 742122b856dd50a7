"""envs.soccer.expert: the scripted experts and their demonstrations."""

import math

import numpy as np
import pytest

from fuzzy_irl_ros.envs.soccer.config import SoccerConfig
from fuzzy_irl_ros.envs.soccer.expert import Demonstration, SoccerVelocityExpert, generate_demonstrations, run_expert
from fuzzy_irl_ros.envs.soccer.geometry import relative_ball_from
from fuzzy_irl_ros.envs.soccer.world import SoccerWorld

CFG = SoccerConfig()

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


def test_demo_roundtrip_and_bad_file(tmp_path):
    demo = run_expert(CFG, (-0.5, 0.1, 0.3), (0.0, 0.0), max_steps=30)
    p = str(tmp_path / "demo.npz")
    demo.save(p)
    back = Demonstration.load(p)
    for k in ("robot_pose", "ball", "actions", "states"):
        assert np.array_equal(getattr(demo, k), getattr(back, k))
    assert back.success == demo.success and len(back) == len(demo)
    assert tuple(back.states[0]) == relative_ball_from(back.robot_pose[0], back.ball[0])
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

"""envs.soccer.render: pictures of the field, GIF and PNG."""

import os

import numpy as np

from fuzzy_irl_ros.envs.soccer.actions import FORWARD
from fuzzy_irl_ros.envs.soccer.config import SoccerConfig
from fuzzy_irl_ros.envs.soccer.env import SoccerEnv
from fuzzy_irl_ros.envs.soccer.render import render_state, render_world, save_gif, save_png

CFG = SoccerConfig()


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

"""The soccer world as a gymnasium environment, ``fuzzy_irl_ros:Soccer-v0`` (:class:`SoccerEnv`)."""

from __future__ import annotations

import dataclasses
import math
import os
from typing import Any, Optional

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from .actions import N_ACTIONS
from .config import SoccerConfig
from .geometry import TWO_PI, relative_ball_from
from .world import SoccerWorld


class SoccerEnv(gym.Env):
    """
    ## Description
    The "robotic soccer game" of the ensemble-fuzzy IRL paper (§4.3, §4.4, Figs 3 and 8): one two-wheeled robot
    must push a ball into a goal.

    Coordinates: top-down 2-D, metres, right-handed. The field is the rectangle ``x ∈ [-L/2, L/2]``,
    ``y ∈ [-W/2, W/2]`` centred on the origin; ``θ`` is the robot heading measured anticlockwise from +x (so
    anticlockwise rotation increases θ). The goal mouth is an opening of width ``goal_width`` in the **+x end
    wall**, centred on ``y = 0``; behind it is a goal box of depth ``goal_depth`` (``x ∈ [L/2, L/2 +
    goal_depth]``). A goal is scored when the ball has *completely* crossed the goal line (``ball_x - r > L/2``,
    inside the mouth), as in the football rule.

    Physics (pymunk, :class:`~fuzzy_irl_ros.envs.soccer.world.SoccerWorld`): static wall segments around the field
    and the goal box; the ball is a dynamic circle (mass, elasticity, friction) whose rolling friction with the
    carpet is an exponential velocity damping plus a constant rolling deceleration every physics step; the robot
    is a dynamic box whose velocity is *driven* every physics step towards the wheel-kinematics target
    (differential drive: ``v = (vr+vl)/2``, ``ω = (vr-vl)/b``) through a traction model: the forward speed and the
    yaw rate change by at most ``max_accel·dt`` / ``max_ang_accel·dt``, and the sideways (skid) velocity is
    removed by a lateral friction impulse of at most ``lateral_friction·g·dt``. pymunk then resolves the contacts
    with the ball and the walls, so the robot pushes the ball and is stopped by walls. Everything is
    deterministic: a fresh space is built on every reset and the same calls are made for the same seed and
    actions.

    ## Action Space
    ``Discrete(4)``: 0 forward, 1 backward, 2 rotate clockwise (θ decreases), 3 rotate anticlockwise (θ
    increases), each held for one control period of ``substeps`` physics steps of ``dt`` seconds.

    ## Observation Space
    ``Box(8,) float32``: ``[angle, distance, robot_x, robot_y, cos θ, sin θ, ball_x, ball_y]``, where (angle,
    distance) is the ball seen from the robot: ``angle ∈ [0, 2π)`` from the heading to the robot→ball direction
    (anticlockwise positive), ``distance`` the centre-to-centre distance in metres (the paper's learner state,
    Fig. 8, before it is cut into cells: ``tasks.soccer.state_space.StateSpace``). ``info`` holds them unrounded
    (``angle``, ``distance``), the ``robot_pose`` and ``ball_position``, ``goal_scored``, ``steps`` and, after a
    step, the end tests ``ball_out``, ``ball_lodged`` and ``robot_out``.

    ## Rewards
    +1 when a goal is scored, 0 otherwise (IRL replaces it).

    ## Episode End
    terminated: goal scored, ball or robot out (tunnelling guards, never expected) or ball lodged in a corner;
    truncated: ``max_steps`` control steps.

    ## Arguments
    ``SoccerEnv(render_mode=None | "rgb_array", config=SoccerConfig | dict | path-to-yaml | None,
    max_steps=None)``. ``reset(options={"robot_pose": (x, y, θ), "ball": (x, y)})`` fixes the start; missing parts
    are sampled from ``np_random`` (``SoccerWorld.sample_start``).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(self, render_mode: Optional[str] = None, config: Any = None, max_steps: Optional[int] = None):
        if config is None:
            config = SoccerConfig()
        elif isinstance(config, dict):
            config = SoccerConfig.from_dict(config)
        elif isinstance(config, (str, os.PathLike)):
            config = SoccerConfig.from_yaml(str(config))
        if max_steps is not None:
            config = dataclasses.replace(config, max_steps=int(max_steps))
        self.config: SoccerConfig = config
        self.world = SoccerWorld(config)
        self.metadata = dict(self.metadata, render_fps=max(1, int(round(1.0 / config.control_period))))
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"unsupported render_mode {render_mode!r}")
        self.render_mode = render_mode

        c = config
        hl, hw = c.field_length / 2, c.field_width / 2
        xmax = hl + c.goal_depth
        dmax = math.hypot(xmax + hl, 2 * hw)
        self._obs_low = np.array([0.0, 0.0, -hl, -hw, -1.0, -1.0, -hl, -hw], dtype=np.float32)
        self._obs_high = np.array([TWO_PI, dmax, xmax, hw, 1.0, 1.0, xmax, hw], dtype=np.float32)
        self.observation_space = spaces.Box(self._obs_low, self._obs_high, dtype=np.float32)
        self.action_space = spaces.Discrete(N_ACTIONS)
        self.steps = 0
        self.path: list = []  # robot (x, y) history of the episode, for rendering

    def _obs_info(self) -> tuple:
        """Observation and info from one snapshot of the world."""
        w = self.world
        pose, ball = w.robot_pose, w.ball_position
        a, d = relative_ball_from(pose, ball)
        x, y, th = pose
        obs = np.array([a, d, x, y, math.cos(th), math.sin(th), ball[0], ball[1]], dtype=np.float32)
        np.clip(obs, self._obs_low, self._obs_high, out=obs)
        info = {"angle": a, "distance": d, "robot_pose": pose, "ball_position": ball, "goal_scored": w.goal_scored,
                "steps": self.steps}
        return obs, info

    def _check_action(self, action) -> None:
        if not isinstance(action, (int, np.integer)) or not 0 <= action < N_ACTIONS:
            if not self.action_space.contains(action):  # e.g. a 0-d array
                raise ValueError(f"invalid action {action!r}")

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        super().reset(seed=seed)
        options = options or {}
        self.world.reset(options.get("robot_pose"), options.get("ball"), rng=self.np_random)
        self.steps = 0
        obs, info = self._obs_info()
        self.path = [info["robot_pose"][:2]]
        return obs, info

    def step(self, action):
        self._check_action(action)
        self.world.step_discrete(int(action))
        self.steps += 1
        obs, info = self._obs_info()
        self.path.append(info["robot_pose"][:2])
        w = self.world
        info.update(ball_out=w.ball_out, ball_lodged=w.ball_lodged, robot_out=w.robot_out)
        terminated = bool(info["goal_scored"] or info["ball_out"] or info["ball_lodged"] or info["robot_out"])
        truncated = bool(not terminated and self.steps >= self.config.max_steps)
        return obs, 1.0 if info["goal_scored"] else 0.0, terminated, truncated, info

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        from .render import render_world

        return render_world(self.world, agent_path=self.path)

    def close(self):
        pass

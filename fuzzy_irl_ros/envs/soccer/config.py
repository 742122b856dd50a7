"""The soccer world's parameters: :class:`SoccerConfig`, read from ``config/soccer.yaml``."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Optional

from ...resources import data_path

#: the packaged world config/soccer.yaml, in a checkout or in an install's share/fuzzy_irl_ros/ (colcon, pip)
DEFAULT_CONFIG_PATH = str(data_path("config", "soccer.yaml"))


@dataclass
class SoccerConfig:
    """All parameters of the soccer world (SI units: m, s, kg, rad).

    Defaults: a MiroSot-like small-league field (2.2 m × 1.8 m) with a
    0.5 m goal, a 0.18 m robot and a golf-size ball.
    """

    # field
    field_length: float = 2.2  # x extent (m); goal is in the +x end wall
    field_width: float = 1.8  # y extent (m)
    goal_width: float = 0.5  # goal mouth opening (m)
    goal_depth: float = 0.18  # goal box depth behind the goal line (m)
    wall_elasticity: float = 0.6
    wall_friction: float = 0.4
    # robot (two-wheeled, differential drive)
    robot_size: float = 0.18  # square side (m)
    robot_mass: float = 1.5  # kg
    wheel_base: float = 0.15  # distance between wheels (m)
    max_wheel_speed: float = 1.0  # |wheel rim speed| limit (m/s)
    drive_wheel_speed: float = 0.5  # wheel speed for forward/backward actions
    turn_wheel_speed: float = 0.2  # wheel speed (opposite signs) for rotations
    max_accel: float = 4.0  # forward acceleration limit (m/s^2)
    max_ang_accel: float = 60.0  # yaw acceleration limit (rad/s^2)
    lateral_friction: float = 0.8  # tyre friction coefficient for skid removal
    robot_elasticity: float = 0.3
    robot_friction: float = 0.5
    # ball
    ball_radius: float = 0.0215  # m (golf ball)
    ball_mass: float = 0.046  # kg
    ball_elasticity: float = 0.7
    ball_friction: float = 0.3
    ball_damping: float = 0.6  # exponential velocity decay rate (1/s)
    ball_rolling_decel: float = 0.15  # constant rolling-friction deceleration (m/s^2)
    # time
    dt: float = 0.01  # physics step (s)
    substeps: int = 10  # physics steps per control step (control period = dt*substeps)
    solver_iterations: int = 10
    collision_slop: float = 0.0005  # allowed shape overlap (m); pymunk's default 0.1 is pixel-scale
    # episode / termination
    max_steps: int = 400  # truncation cap (control steps)
    corner_margin: float = 0.07  # ball within this of two walls at a corner = lodged
    # the learner's state grid (paper Fig 8), cut into cells by tasks.soccer.state_space.StateSpace; the transition
    # model measures on a refinement of it
    n_angle_bins: int = 18
    n_distance_bins: int = 10
    distance_max: Optional[float] = 1.5  # nominal upper edge of the last distance bin (distances beyond also land in it); None = field diagonal
    # random starts (env reset without options, and the expert demonstrations)
    start_margin: float = 0.2  # robot centre kept this far from the walls
    ball_start_x: tuple = (-0.7, 0.7)
    ball_start_y: tuple = (-0.6, 0.6)
    min_start_separation: float = 0.3  # robot-ball centre distance at start

    @property
    def control_period(self) -> float:
        return self.dt * self.substeps

    @property
    def field_diagonal(self) -> float:
        return math.hypot(self.field_length, self.field_width)

    @property
    def distance_upper(self) -> float:
        return self.field_diagonal if self.distance_max is None else float(self.distance_max)

    @property
    def goal_center(self) -> tuple:
        """The field goal's centre, the middle of the goal mouth on the +x end line."""
        return (self.field_length / 2.0, 0.0)

    @classmethod
    def from_dict(cls, d: dict) -> "SoccerConfig":
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = set(d) - names
        if unknown:
            raise ValueError(f"unknown SoccerConfig keys: {sorted(unknown)}")
        d = dict(d)
        for k in ("ball_start_x", "ball_start_y"):
            if k in d and d[k] is not None:
                d[k] = tuple(float(v) for v in d[k])
        return cls(**d)

    @classmethod
    def from_yaml(cls, path: Optional[str] = None) -> "SoccerConfig":
        """Load from a YAML file (default ``config/soccer.yaml``).

        The file may hold the keys at top level or under a ``soccer:`` key.
        """
        import yaml

        path = DEFAULT_CONFIG_PATH if path is None else path
        try:
            with open(path) as f:
                data = yaml.safe_load(f) or {}
        except OSError as e:
            raise FileNotFoundError(f"cannot read soccer config {path!r}: {e}") from e
        if not isinstance(data, dict):
            raise ValueError(f"soccer config {path!r} must be a mapping")
        if "soccer" in data and isinstance(data["soccer"], dict):
            data = data["soccer"]
        return cls.from_dict(data)

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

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
    def from_dict(cls, d: dict, source: str = "soccer config") -> "SoccerConfig":
        """A config from a mapping of field names (a YAML file's): every value checked against its field's kind and
        range (:data:`LIMITS`); ValueError naming ``source``, the key and the value otherwise."""
        if not isinstance(d, dict):
            raise ValueError(f"{source}: must be a mapping of SoccerConfig keys, got {type(d).__name__}")
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = set(d) - names
        if unknown:
            raise ValueError(f"{source}: unknown SoccerConfig keys: {sorted(map(str, unknown))}")
        d = {k: _checked(source, k, v) for k, v in d.items()}
        config = cls(**d)
        if not config.goal_width < config.field_width:
            raise ValueError(f"{source}: goal_width {config.goal_width!r} must be smaller than field_width "
                             f"{config.field_width!r}")
        for k in ("ball_start_x", "ball_start_y"):
            lo, hi = getattr(config, k)
            if lo > hi:
                raise ValueError(f"{source}: {k} {[lo, hi]!r} must be [low, high] with low <= high")
        return config

    @classmethod
    def from_yaml(cls, path: Optional[str] = None) -> "SoccerConfig":
        """Load from a YAML file (default ``config/soccer.yaml``).

        The file may hold the keys at top level or under a ``soccer:`` key. An unreadable file is FileNotFoundError,
        a file that is not such a mapping (or not YAML) ValueError, each naming the file (and the line of a YAML
        error).
        """
        import yaml

        path = DEFAULT_CONFIG_PATH if path is None else path
        try:
            with open(path) as f:
                text = f.read()
        except (OSError, UnicodeDecodeError) as e:
            raise FileNotFoundError(f"cannot read soccer config {path!r}: {e}") from e
        try:
            data = yaml.safe_load(text)
        except yaml.YAMLError as e:
            mark = getattr(e, "problem_mark", None)
            where = f" line {mark.line + 1}" if mark is not None else ""
            problem = getattr(e, "problem", None) or str(e).splitlines()[0]
            raise ValueError(f"soccer config {path!r}{where}: not YAML ({problem})") from None
        data = {} if data is None else data
        if isinstance(data, dict) and "soccer" in data and isinstance(data["soccer"], dict):
            data = data["soccer"]
        return cls.from_dict(data, source=f"soccer config {path!r}")

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


#: The range of each numeric field read from a file: (low, high, low inclusive); None = unbounded. The world is
#: built from these numbers (pymunk, the compiled traction step, the learner's grid), so a value outside them is
#: refused where it is read, with its key, rather than failing later somewhere in the physics.
LIMITS = {
    **{k: (0.0, None, False) for k in ("field_length", "field_width", "goal_width", "goal_depth", "robot_size",
                                       "robot_mass", "wheel_base", "max_wheel_speed", "max_accel", "max_ang_accel",
                                       "ball_radius", "ball_mass", "dt", "distance_max")},
    **{k: (0.0, None, True) for k in ("wall_friction", "drive_wheel_speed", "turn_wheel_speed", "lateral_friction",
                                      "robot_friction", "ball_friction", "ball_damping", "ball_rolling_decel",
                                      "collision_slop", "corner_margin", "start_margin", "min_start_separation")},
    **{k: (0.0, 1.0, True) for k in ("wall_elasticity", "robot_elasticity", "ball_elasticity")},
    **{k: (1, 100_000, True) for k in ("substeps", "solver_iterations", "max_steps", "n_angle_bins",
                                       "n_distance_bins")},
}
_INTS = {"substeps", "solver_iterations", "max_steps", "n_angle_bins", "n_distance_bins"}
_PAIRS = {"ball_start_x", "ball_start_y"}


def _checked(source: str, key: str, value):
    """``value`` of field ``key`` if it has the field's kind and range, else ValueError naming both."""
    def bad(why: str):
        return ValueError(f"{source}: {key} {value!r} {why}")

    if key == "distance_max" and value is None:
        return None
    if key in _PAIRS:
        if not isinstance(value, (list, tuple)) or len(value) != 2:
            raise bad("must be a pair [low, high]")
        pair = []
        for v in value:
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise bad("must be two finite numbers")
            pair.append(float(v))
        return tuple(pair)
    if key in _INTS:
        if isinstance(value, bool) or not isinstance(value, int):
            raise bad("must be a whole number")
    elif isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise bad("must be a finite number")
    low, high, low_inclusive = LIMITS[key]
    if (value < low if low_inclusive else value <= low) or (high is not None and value > high):
        lb = "[" if low_inclusive else "("
        raise bad(f"must be in {lb}{low}, {'∞' if high is None else high}]")
    return value


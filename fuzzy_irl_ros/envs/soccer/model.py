"""A transition model of the learner's (angle, distance) dynamics, measured in pymunk.

The learner state of the soccer task (paper Fig 8) is the ball's angle and distance
relative to the robot. With the ball at rest and no wall nearby, one control period of
an action moves that relative state by an amount that depends only on where the state is
and on how the robot was moving (its velocity when the period starts) — not on the
robot's absolute pose. This module measures that map once per world configuration:

* the relative state space ``angle ∈ [0, 2π) × distance ∈ [0, distance_max)`` is cut
  into a *fine* grid, ``angle_sub`` × ``distance_sub`` sub-cells per learner cell;
* for every fine cell, every *previous action* (the robot moving at that action's
  steady-state twist, or at rest for the first step of an episode) and every action,
  the real pymunk world is placed with the ball at the fine cell's centre (robot and
  ball symmetric about the field centre, so no wall is within reach), stepped one
  control period, and the resulting change of (angle, distance) is recorded, together
  with whether the robot touched the ball (the ball moved);
* the model step is then ``x' = x + Δ[fine(x), prev, a]`` on the *continuous* state
  (piecewise-constant displacement), terminal when that sample touched the ball;
* with the same samples, the turn Δψ of the robot→ball direction in the field frame
  (``bearing``): the field goal's bearing from the robot–ball line (``geometry.field_goal_bearing``, part of the
  goal-aware learner state of ``tasks.soccer.state_space``) moves by −Δψ while the ball is at rest, so the model
  extends to it without new measurements of its own.

The table is cached as ``.npz`` keyed on a hash of the configuration and the model
parameters (default folder ``~/.cache/fuzzy_irl_ros``; override with the environment
variable ``FUZZY_IRL_CACHE``).
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np
from numba import njit

from .actions import N_ACTIONS
from .config import SoccerConfig
from .geometry import TWO_PI, mod_two_pi, relative_ball_from
from .rules import ball_touched
from .world import SoccerWorld

MODEL_VERSION = 2  # 2: adds ``bearing``; delta and touch are unchanged from 1
REST = N_ACTIONS  # "previous action" index of a robot at rest (episode start)


def default_cache_dir() -> Path:
    return Path(os.environ.get("FUZZY_IRL_CACHE", Path.home() / ".cache" / "fuzzy_irl_ros"))


class FineGrid(NamedTuple):
    """The model's fine (angle, distance) grid: ``n_angle`` × ``n_distance`` cells over [0, 2π) × [0, distance_max)."""

    n_angle: int
    n_distance: int
    distance_max: float


class ModelTables(NamedTuple):
    """A model's tables as compiled code takes them (:meth:`TransitionModel.tables`). A kernel takes the arrays out
    once, before its loops (numba counts a reference each time an array is taken out of a tuple), and passes them to
    :func:`model_step`."""

    delta: np.ndarray  # (F, 5, 4, 2) Δangle, Δdistance
    touch: np.ndarray  # (F, 5, 4) the robot touched the ball
    bearing: np.ndarray  # (F, 5, 4) Δψ
    fine: FineGrid


@dataclass
class TransitionModel:
    """Measured one-step displacements of (angle, distance); see the module docstring."""

    n_angle: int  # fine angle bins (= n_angle_bins * angle_sub)
    n_distance: int  # fine distance bins (= n_distance_bins * distance_sub)
    distance_max: float
    delta: np.ndarray  # (F, 5, 4, 2) float64: Δangle (wrapped to (-π, π]), Δdistance
    touch: np.ndarray  # (F, 5, 4) bool: the robot touched the ball during the step
    bearing: np.ndarray  # (F, 5, 4) float64: Δψ, turn of the field-frame robot→ball direction, in (-π, π]
    key: str = ""
    build_s: float = 0.0

    def tables(self) -> ModelTables:
        return ModelTables(self.delta, self.touch, self.bearing,
                           FineGrid(int(self.n_angle), int(self.n_distance), float(self.distance_max)))

    def fine_cell(self, angle: float, distance: float) -> int:
        return int(polar_cell(angle, distance, self.n_angle, self.n_distance, self.distance_max))

    def step(self, angle: float, distance: float, prev: int, action: int) -> tuple[float, float, bool]:
        """One model step from a continuous state: (angle', distance', touched)."""
        a, d, t = _model_step(angle, distance, prev, action, self.delta, self.touch,
                              self.n_angle, self.n_distance, self.distance_max)
        return float(a), float(d), bool(t)

    def bearing_turn(self, angle: float, distance: float, prev: int, action: int) -> float:
        """Δψ of the step :meth:`step` takes from the same arguments (the same fine cell's sample)."""
        return float(self.bearing[self.fine_cell(angle, distance), prev, action])


@njit(cache=True, inline='always')
def polar_cell(angle, distance, n_angle, n_distance, distance_max):
    """Crisp cell of (angle, distance) on an ``n_angle`` × ``n_distance`` grid over [0, 2π) × [0, distance_max),
    angle-major; out-of-range bins are clipped. With the fine bins, the model's cell; with the learner's bins, the
    learner's (angle, distance) cell (``tasks.soccer.state_space.learner_cell``)."""
    ia = int(angle * n_angle / TWO_PI)
    if ia >= n_angle:
        ia = n_angle - 1
    if ia < 0:
        ia = 0
    idist = int(distance * n_distance / distance_max)
    if idist >= n_distance:
        idist = n_distance - 1
    if idist < 0:
        idist = 0
    return ia * n_distance + idist


@njit(cache=True, inline="always")
def model_step(angle, distance, prev, action, delta, touch, fine):
    """One model step from the continuous (angle, distance), the robot moving as after action ``prev`` (REST: at
    rest): (angle', distance', touched); ``delta``, ``touch``, ``fine``: those of :meth:`TransitionModel.tables`."""
    return _model_step(angle, distance, prev, action, delta, touch, fine.n_angle, fine.n_distance, fine.distance_max)


@njit(cache=True, inline="always")
def _model_step(angle, distance, prev, action, delta, touch, n_angle, n_distance, distance_max):
    f = polar_cell(angle, distance, n_angle, n_distance, distance_max)
    a = mod_two_pi(angle + delta[f, prev, action, 0])
    if a >= TWO_PI:
        a = 0.0
    d = distance + delta[f, prev, action, 1]
    if d < 0.0:
        d = 0.0
    return a, d, touch[f, prev, action]


def model_key(config: SoccerConfig, angle_sub: int, distance_sub: int) -> str:
    doc = {"v": MODEL_VERSION, "config": config.to_dict(), "angle_sub": angle_sub, "distance_sub": distance_sub}
    return hashlib.sha1(json.dumps(doc, sort_keys=True, default=list).encode()).hexdigest()[:16]


class _Placer:
    """Puts an existing pymunk world into a chosen relative state without rebuilding it."""

    def __init__(self, config: SoccerConfig):
        self.world = SoccerWorld(config)
        self.config = config

    def place(self, angle: float, distance: float, prev: int) -> None:
        """Robot and ball symmetric about the field centre, ball at (angle, distance) from the robot;
        robot velocity = steady-state twist of action ``prev`` (zero if ``prev == REST``)."""
        w = self.world
        theta = -angle  # the robot→ball direction is then the world +x axis
        w.robot.position = (-distance / 2.0, 0.0)
        w.robot.angle = theta
        if prev == REST:
            v, om = 0.0, 0.0
        else:
            v, om = w.action_twist(prev)
        w.robot.velocity = (v * math.cos(theta), v * math.sin(theta))
        w.robot.angular_velocity = om
        w.robot.force = (0.0, 0.0)
        w.robot.torque = 0.0
        w.ball.position = (distance / 2.0, 0.0)
        w.ball.velocity = (0.0, 0.0)
        w.ball.angular_velocity = 0.0
        w.ball.angle = 0.0
        w.space.reindex_shapes_for_body(w.robot)
        w.space.reindex_shapes_for_body(w.ball)

    def step(self, action: int) -> tuple[float, float, bool, float]:
        """One control period: (angle', distance', touched, Δψ); placed, the robot→ball direction is +x (ψ = 0)."""
        w = self.world
        b0 = w.ball_position
        w.step_discrete(action)
        b1 = w.ball_position
        pose = w.robot_pose
        a, d = relative_ball_from(pose, b1)
        psi = math.atan2(b1[1] - pose[1], b1[0] - pose[0])
        return a, d, ball_touched(b0, b1), psi


def measure(config: SoccerConfig, angle: float, distance: float, prev: int, action: int, placer=None):
    """One real pymunk transition from a relative state (for tests): (angle', distance', touched)."""
    placer = placer or _Placer(config)
    placer.place(angle, distance, prev)
    return placer.step(action)[:3]


def build_model(config: SoccerConfig, angle_sub: int = 2, distance_sub: int = 2) -> TransitionModel:
    """Measure the model in pymunk (no cache); see the module docstring."""
    started = time.perf_counter()
    na, nd = config.n_angle_bins * angle_sub, config.n_distance_bins * distance_sub
    dmax = config.distance_upper
    placer = _Placer(config)
    delta = np.zeros((na * nd, REST + 1, N_ACTIONS, 2))
    touch = np.zeros((na * nd, REST + 1, N_ACTIONS), dtype=bool)
    bearing = np.zeros((na * nd, REST + 1, N_ACTIONS))
    for ia in range(na):
        a0 = (ia + 0.5) * TWO_PI / na
        for idist in range(nd):
            d0 = (idist + 0.5) * dmax / nd
            f = ia * nd + idist
            for prev in range(REST + 1):
                for act in range(N_ACTIONS):
                    placer.place(a0, d0, prev)
                    a1, d1, t, psi = placer.step(act)
                    delta[f, prev, act, 0] = (a1 - a0 + math.pi) % TWO_PI - math.pi
                    delta[f, prev, act, 1] = d1 - d0
                    touch[f, prev, act] = t
                    bearing[f, prev, act] = psi
    return TransitionModel(na, nd, dmax, delta, touch, bearing, model_key(config, angle_sub, distance_sub),
                           time.perf_counter() - started)


def load_or_build_model(config: SoccerConfig, angle_sub: int = 2, distance_sub: int = 2,
                        cache_dir: Path | str | None = None) -> TransitionModel:
    """The cached model for this configuration, building (and caching) it if missing."""
    key = model_key(config, angle_sub, distance_sub)
    folder = Path(cache_dir) if cache_dir is not None else default_cache_dir()
    path = folder / f"soccer_model_{key}.npz"
    if path.exists():
        try:
            with np.load(path) as z:
                return TransitionModel(int(z["n_angle"]), int(z["n_distance"]), float(z["distance_max"]),
                                       z["delta"].copy(), z["touch"].copy(), z["bearing"].copy(), key,
                                       float(z["build_s"]))
        except (OSError, KeyError, ValueError):
            pass  # unreadable cache: rebuild
    model = build_model(config, angle_sub, distance_sub)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".{os.getpid()}.tmp.npz")
        np.savez(tmp, n_angle=model.n_angle, n_distance=model.n_distance, distance_max=model.distance_max,
                 delta=model.delta, touch=model.touch,
                 bearing=model.bearing, build_s=model.build_s)
        os.replace(tmp, path)
    except OSError:
        pass  # read-only cache folder: keep the in-memory model
    return model

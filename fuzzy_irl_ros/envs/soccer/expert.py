"""The scripted soccer expert and its demonstrations (save/load as .npz).

Expert strategy (:class:`SoccerExpert`), recomputed every control step from
the robot pose and ball position only:

1. Let ``u`` be the unit vector from the ball to the aim point (the goal
   centre) and ``P = ball - u * behind`` the *approach point* behind the ball
   on the ball-goal line (clamped inside the field).
2. **Push** when the robot is behind the ball (``along < 0`` on the ball-goal
   axis) and within a lateral tolerance of the line (hysteresis: a tighter
   tolerance to enter than to stay): face the ball, then drive forward.
3. Otherwise **approach**: drive to ``P``; if the straight path to ``P``
   would pass the ball too closely, first go to a detour point beside the
   ball on the robot's side.  Driving to a waypoint = rotate towards it while
   the heading error exceeds ``turn_tol``, else forward; a waypoint straight
   behind and close is reached by backing up.
4. If the robot has not moved for a while (stuck on a wall or the ball),
   back up for a few steps.

:class:`SoccerExpert` emits only the 4 discrete actions, so its trajectories
are learnable demonstrations; :class:`SoccerVelocityExpert` is a continuous
(v, ω) variant of the same logic for the ROS expert node
(``SoccerWorld.step_velocity``).

Demonstration start distribution (:func:`generate_demonstrations`): the
environment's documented random start (``SoccerWorld.sample_start``): ball
uniform in ``ball_start_x × ball_start_y`` (default x ∈ [-0.7, 0.7],
y ∈ [-0.6, 0.6]), robot uniform on the field minus ``start_margin`` with
uniform heading, at least ``min_start_separation`` from the ball.
"""

from __future__ import annotations

import math
import os
import zipfile
from dataclasses import dataclass, field
from typing import List, Optional, Sequence

import numpy as np

from .actions import BACKWARD, FORWARD, ROTATE_CCW, ROTATE_CW
from .config import SoccerConfig
from .geometry import TWO_PI, relative_ball_from
from .world import SoccerWorld


def _angdiff(a: float) -> float:
    """Wrap to (-π, π]."""
    a = math.fmod(a + math.pi, TWO_PI)
    if a < 0:
        a += TWO_PI
    return a - math.pi


class _ExpertLogic:
    """Shared geometry: which waypoint to go to, and whether to push."""

    def __init__(self, config: SoccerConfig, behind_gap: float = 0.07, lat_enter: float = 0.025,
                 lat_stay: float = 0.05, detour_gap: float = 0.10):
        c = config
        self.c = c
        self.contact = c.robot_size / 2 + c.ball_radius  # centre distance at contact (face-on)
        self.behind = self.contact + behind_gap
        self.lat_enter = lat_enter
        self.lat_stay = lat_stay
        self.clear = c.robot_size * 0.7071 + c.ball_radius + detour_gap * 0.5  # corner clearance
        self.detour = self.contact + detour_gap
        self.pushing = False
        self.hl, self.hw = c.field_length / 2, c.field_width / 2
        self.wall_margin = c.robot_size * 0.5 + 0.02

    def reset(self):
        self.pushing = False

    def aim_point(self, ball):
        """Aim at the back of the goal box, at the ball's own height clipped to a
        band where the robot itself still fits in the mouth."""
        c = self.c
        band = max(0.0, c.goal_width / 2 - c.robot_size / 2 - 0.01)
        return (self.hl + c.goal_depth, max(-band, min(band, ball[1])))

    def clamp(self, p):
        m = self.wall_margin
        return (min(max(p[0], -self.hl + m), self.hl - m), min(max(p[1], -self.hw + m), self.hw - m))

    def decide(self, pose, ball):
        """Return ('push', target) or ('goto', waypoint)."""
        x, y, th = pose
        bx, by = ball
        ax, ay = self.aim_point(ball)
        ux, uy = ax - bx, ay - by
        n = math.hypot(ux, uy) or 1.0
        ux, uy = ux / n, uy / n
        rx, ry = x - bx, y - by
        along = rx * ux + ry * uy  # < 0: robot is behind the ball
        lateral = -rx * uy + ry * ux  # signed offset from the ball-goal line
        tol = self.lat_stay if self.pushing else self.lat_enter
        # the pushing tolerance grows a little with distance (aiming is by facing the ball)
        if along < -self.contact * 0.8 and abs(lateral) < tol + 0.1 * max(0.0, -along - self.behind):
            self.pushing = True
            return "push", (bx, by)
        self.pushing = False

        def world(a, l):  # (along, lateral) in the ball-goal frame -> field xy
            return (bx + a * ux - l * uy, by + a * uy + l * ux)

        def clamped(a, l):
            w = world(a, l)
            cw = self.clamp(w)
            return cw, math.hypot(cw[0] - w[0], cw[1] - w[1]) > 0.03

        back = -self.behind
        if along < 0.7 * back:  # already behind the ball: straight to the approach point
            return "goto", clamped(back, 0.0)[0]
        # beside or in front: go round the ball on one side (prefer the robot's
        # side, unless the wall is in the way there)
        side = 1.0 if lateral >= 0 else -1.0
        _, blocked = clamped(back, side * self.detour)
        if blocked:
            _, blocked_other = clamped(back, -side * self.detour)
            if not blocked_other and abs(lateral) < self.detour:
                side = -side
        if abs(lateral) < 0.8 * self.detour and along > back:
            # first step sideways (keeping the along coordinate, not ahead of the ball's side)
            return "goto", clamped(max(along, back), side * self.detour)[0]
        return "goto", clamped(back, side * self.detour)[0]


class SoccerExpert:
    """Discrete-action (0 fwd, 1 back, 2 cw, 3 ccw) scripted expert."""

    def __init__(self, config: Optional[SoccerConfig] = None, turn_tol_deg: float = 12.0,
                 push_tol_deg: float = 9.0):
        self.config = config if config is not None else SoccerConfig()
        self.logic = _ExpertLogic(self.config)
        self.turn_tol = math.radians(turn_tol_deg)
        self.push_tol = math.radians(push_tol_deg)
        self.reset()

    def reset(self):
        self.logic.reset()
        self._last = None
        self._still = 0
        self._backing = 0

    def _turn(self, err: float) -> int:
        return ROTATE_CCW if err > 0 else ROTATE_CW

    def act(self, pose: Sequence[float], ball: Sequence[float]) -> int:
        x, y, th = pose
        # stuck detection (no translation and no rotation for a while)
        if self._last is not None:
            lx, ly, lth = self._last
            moved = math.hypot(x - lx, y - ly) + 0.05 * abs(_angdiff(th - lth))
            self._still = self._still + 1 if moved < 0.004 else 0
        self._last = (x, y, th)
        if self._backing > 0:
            self._backing -= 1
            return BACKWARD
        if self._still >= 4:
            self._still = 0
            self._backing = 3
            self.logic.reset()
            return BACKWARD
        mode, (tx, ty) = self.logic.decide(pose, ball)
        err = _angdiff(math.atan2(ty - y, tx - x) - th)
        if mode == "push":
            return FORWARD if abs(err) <= self.push_tol else self._turn(err)
        dist = math.hypot(tx - x, ty - y)
        if dist < 0.02:
            # at the approach point: face the ball
            berr = _angdiff(math.atan2(ball[1] - y, ball[0] - x) - th)
            return self._turn(berr) if abs(berr) > self.push_tol else FORWARD
        if abs(err) > math.pi - self.turn_tol and dist < 0.15:
            return BACKWARD  # waypoint is right behind: reverse onto it
        if abs(err) > self.turn_tol:
            return self._turn(err)
        return FORWARD

    __call__ = act


class SoccerVelocityExpert:
    """Continuous (linear m/s, angular rad/s) variant for ``step_velocity``."""

    def __init__(self, config: Optional[SoccerConfig] = None, v_max: Optional[float] = None,
                 k_w: float = 4.0, w_max: float = 4.0):
        self.config = config if config is not None else SoccerConfig()
        self.logic = _ExpertLogic(self.config)
        self.v_max = self.config.drive_wheel_speed if v_max is None else v_max
        self.k_w, self.w_max = k_w, w_max

    def reset(self):
        self.logic.reset()

    def act(self, pose, ball) -> tuple:
        x, y, th = pose
        mode, (tx, ty) = self.logic.decide(pose, ball)
        err = _angdiff(math.atan2(ty - y, tx - x) - th)
        dist = math.hypot(tx - x, ty - y)
        w = max(-self.w_max, min(self.w_max, self.k_w * err))
        if mode == "push":
            v = self.v_max * max(0.0, math.cos(err)) ** 4
        else:
            v = min(self.v_max, 2.0 * dist) * max(0.0, math.cos(err)) ** 3
        return v, w

    __call__ = act


# --------------------------------------------------------------------------
# demonstrations
# --------------------------------------------------------------------------
@dataclass
class Demonstration:
    """One expert episode.

    Arrays over time, ``T`` control steps: ``robot_pose (T+1, 3)`` [x, y, θ],
    ``ball (T+1, 2)``, ``actions (T,)`` int, ``states (T+1, 2)`` the ball's
    (angle, distance) from the robot (``geometry.relative_ball_from``).
    Entry ``t`` of pose/ball/state is *before* ``actions[t]``.
    """

    robot_pose: np.ndarray
    ball: np.ndarray
    actions: np.ndarray
    states: np.ndarray
    success: bool = False
    seed: int = -1

    _KEYS = ("robot_pose", "ball", "actions", "states", "success", "seed")

    def __len__(self) -> int:
        return int(len(self.actions))

    def save(self, path: str) -> str:
        d = os.path.dirname(os.path.abspath(path))
        os.makedirs(d, exist_ok=True)
        np.savez(
            path,
            robot_pose=np.asarray(self.robot_pose, dtype=np.float64),
            ball=np.asarray(self.ball, dtype=np.float64),
            actions=np.asarray(self.actions, dtype=np.int64),
            states=np.asarray(self.states, dtype=np.float64),
            success=np.asarray(bool(self.success)),
            seed=np.asarray(int(self.seed)),
        )
        return path if path.endswith(".npz") else path + ".npz"

    @classmethod
    def load(cls, path: str) -> "Demonstration":
        try:
            with np.load(path, allow_pickle=False) as z:
                missing = [k for k in cls._KEYS if k not in z.files]
                if missing:
                    raise ValueError(f"missing arrays {missing}")
                d = {k: z[k] for k in cls._KEYS}
        except (OSError, ValueError, zipfile.BadZipFile, EOFError) as e:
            raise ValueError(f"not a valid soccer demonstration file {path!r}: {e}") from e
        T = len(d["actions"])
        shapes_ok = (
            d["robot_pose"].shape == (T + 1, 3)
            and d["ball"].shape == (T + 1, 2)
            and d["states"].shape == (T + 1, 2)
            and d["actions"].ndim == 1
        )
        if not shapes_ok:
            raise ValueError(f"inconsistent array shapes in soccer demonstration file {path!r}")
        return cls(d["robot_pose"], d["ball"], d["actions"].astype(np.int64), d["states"], bool(d["success"]),
                   int(d["seed"]))


def run_expert(
    config: Optional[SoccerConfig] = None,
    robot_pose: Optional[Sequence[float]] = None,
    ball_xy: Optional[Sequence[float]] = None,
    seed: Optional[int] = None,
    max_steps: Optional[int] = None,
    world: Optional[SoccerWorld] = None,
) -> Demonstration:
    """Run the discrete expert for one episode (until goal, ball out/lodged,
    or ``max_steps``) and record it.  Missing start poses are sampled from
    ``np.random.default_rng(seed)``."""
    c = config if config is not None else (world.config if world is not None else SoccerConfig())
    world = world if world is not None else SoccerWorld(c)
    rng = np.random.default_rng(seed)
    world.reset(robot_pose, ball_xy, rng=rng)
    expert = SoccerExpert(c)
    cap = c.max_steps if max_steps is None else int(max_steps)
    poses, balls, acts, states = [], [], [], []

    def record():
        p, b = world.robot_pose, world.ball_position
        poses.append(p)
        balls.append(b)
        states.append(relative_ball_from(p, b))

    record()
    success = False
    for _ in range(cap):
        act = expert.act(world.robot_pose, world.ball_position)
        world.step_discrete(act)
        acts.append(act)
        record()
        if world.goal_scored:
            success = True
            break
        if world.ball_out or world.ball_lodged or world.robot_out:
            break
    return Demonstration(
        robot_pose=np.array(poses, dtype=np.float64),
        ball=np.array(balls, dtype=np.float64),
        actions=np.array(acts, dtype=np.int64),
        states=np.array(states, dtype=np.float64),
        success=success,
        seed=-1 if seed is None else int(seed),
    )


def generate_demonstrations(config: Optional[SoccerConfig], n: int, seed: int = 0,
                            only_successful: bool = False, max_tries: Optional[int] = None) -> List[Demonstration]:
    """``n`` expert episodes from the documented random start distribution;
    episode ``i`` uses start seed ``seed + i`` (recorded in ``.seed``).  With
    ``only_successful``, failed episodes are skipped (up to ``max_tries``
    total, default ``4 n``)."""
    c = config if config is not None else SoccerConfig()
    world = SoccerWorld(c)
    demos: List[Demonstration] = []
    i = 0
    tries = 4 * n if max_tries is None else max_tries
    while len(demos) < n and i < tries:
        d = run_expert(c, seed=seed + i, world=world)
        i += 1
        if d.success or not only_successful:
            demos.append(d)
    return demos

"""Single-robot soccer world (pymunk) and its gymnasium environment.

This is the "robotic soccer game" of the ensemble-fuzzy IRL paper (§4.3,
§4.4, Figs 3 and 8): one two-wheeled robot must push a ball into a goal.

Coordinates
-----------
Top-down 2-D, metres, right-handed: the field is the rectangle
``x ∈ [-L/2, L/2]``, ``y ∈ [-W/2, W/2]`` centred on the origin, ``θ`` is the
robot heading measured anticlockwise from +x (so *anticlockwise rotation
increases θ*).  The goal mouth is an opening of width ``goal_width`` in the
**+x end wall**, centred on ``y = 0``; behind it is a goal box of depth
``goal_depth`` (``x ∈ [L/2, L/2 + goal_depth]``).  A goal is scored when the
ball has *completely* crossed the goal line (``ball_x - r > L/2``, inside the
mouth), as in the football rule.

Physics
-------
* static wall segments around the field and the goal box;
* the ball is a dynamic circle (mass, elasticity, friction); rolling friction
  with the carpet is modelled by exponential velocity damping plus a constant
  rolling deceleration applied every physics step;
* the robot is a dynamic box.  Every physics step its velocity is *driven*
  towards the wheel-kinematics target (differential drive: ``v = (vr+vl)/2``,
  ``ω = (vr-vl)/b``) through a simple traction model: the forward speed and
  the yaw rate change by at most ``max_accel·dt`` / ``max_ang_accel·dt``, and
  the sideways (skid) velocity is removed by a lateral friction impulse of at
  most ``lateral_friction·g·dt``.  Contacts with the ball and walls are then
  resolved by pymunk, so the robot pushes the ball and is stopped by walls.

Everything is deterministic: a fresh ``pymunk.Space`` is built on every reset
and the same sequence of calls is made for the same seed and actions.

The per-physics-step loop (traction, ball friction, ``cpSpaceStep``) runs as one
numba-compiled function that calls chipmunk's C API directly
(:func:`_traction_control_step`).  It performs the same floating-point
operations in the same order as the pure-Python loop it replaced
(``SoccerWorld._run_python``, kept as the reference), calls the same chipmunk
functions with the same arguments, and uses a port of CPython's ``math.hypot``,
so trajectories are bit-identical to that loop's
(``test/envs/test_soccer_traction.py``).

Learner state (paper Fig 8)
---------------------------
``relative_ball()`` gives ``(angle, distance)``: ``angle ∈ [0, 2π)`` is the
angle from the robot heading to the robot→ball direction (anticlockwise
positive, wrapped), ``distance`` the centre-to-centre distance in metres.
:func:`state_cell` discretises it into 18 angle ranges (20° each) × 10
distance ranges = 180 cells, ``cell = angle_bin * n_distance_bins +
distance_bin`` (angle-major).  Distance bins are equal width over
``[0, distance_max]``; the last bin also catches everything beyond.

Actions
-------
``Discrete(4)``: 0 forward, 1 backward, 2 rotate clockwise (θ decreases),
3 rotate anticlockwise (θ increases); each held for one control period of
``substeps`` physics steps of ``dt`` seconds.
"""

from __future__ import annotations

import dataclasses
import math
import os
import platform
import sys
from dataclasses import dataclass, field
from typing import Any, Optional, Sequence

import gymnasium as gym
import numpy as np
import pymunk
from gymnasium import spaces
from llvmlite import binding as _llvm_binding
from llvmlite import ir as _ir
from numba import njit, types
from numba.core import cgutils
from numba.extending import intrinsic
from pymunk._chipmunk_cffi import ffi as _cp_ffi
from pymunk._chipmunk_cffi import lib as _cp_lib

from ..resources import data_path

TWO_PI = 2.0 * math.pi

FORWARD, BACKWARD, ROTATE_CW, ROTATE_CCW = 0, 1, 2, 3
ACTION_NAMES = ("forward", "backward", "rotate_cw", "rotate_ccw")

#: the packaged world config/soccer.yaml, in a checkout or in an install's share/fuzzy_irl_ros/ (colcon, pip)
DEFAULT_CONFIG_PATH = str(data_path("config", "soccer.yaml"))


# --------------------------------------------------------------------------
# configuration
# --------------------------------------------------------------------------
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
    # learner state grid (paper Fig 8)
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
    def n_cells(self) -> int:
        return self.n_angle_bins * self.n_distance_bins

    @property
    def goal_center(self) -> tuple:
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


# --------------------------------------------------------------------------
# learner state
# --------------------------------------------------------------------------
#: The episode ends for these reasons (``SoccerWorld.terminal_reason``).
TERMINAL_REASONS = ("goal", "ball_out", "ball_lodged", "robot_out")


# The learner state, the touch and the terminal tests are compiled (numba), each once: the Python functions
# below and SoccerWorld's properties call them, and so do the compiled frame reads of the engine's worlds
# (``tasks.soccer.PymunkWorlds``). They make the floating-point operations of the pure-Python functions they
# replaced in the same order; ``math.atan2`` is libm's atan2 (what CPython calls), ``np.fmod`` is C's fmod
# (exact, as CPython's ``math.fmod``) and ``math.hypot`` is CPython's own (:func:`_py_hypot`), so the results are
# bit-identical to theirs (``test/tasks/test_soccer_rollouts.py`` checks them against those functions, kept there).
# numba's cache does not see edits to a called compiled function in another file: after changing one, clear the
# callers' __pycache__/*.nb[ic] (tasks/, envs/).
@njit(cache=True, inline='always')
def mod_two_pi(a):
    """``a % TWO_PI`` with Python's semantics, bit for bit (compiled, inlined into the per-step kernels).

    Within one turn of [0, 2π) it skips the float modulo's fmod (~20 ns a call in the Q-learning kernels): for a
    in [2π, 4π) the result ``a - 2π`` is exact (Sterbenz), as fmod is; for a in (−2π, 0) it is the ``a + 2π``
    the modulo adds after fmod returns a (which may round to 2π, as with ``%``). Zeros of either sign, NaN and
    anything further out take ``%`` itself (−0.0 gives +0.0 there). ``test_soccer.py`` compares it with ``%``.
    """
    if 0.0 < a < TWO_PI:
        return a
    if TWO_PI <= a < 2.0 * TWO_PI:
        return a - TWO_PI
    if -TWO_PI < a < 0.0:
        return a + TWO_PI
    return a % TWO_PI


@njit(cache=True)
def wrap_angle(a):
    """Wrap an angle into [0, 2π) (compiled; callable from Python and from compiled code)."""
    a = np.fmod(a, TWO_PI)
    if a < 0.0:
        a += TWO_PI
    if a >= TWO_PI:  # fmod of tiny negatives can round up to 2π
        a = 0.0
    return a


def angle_bin(angle: float, config: SoccerConfig) -> int:
    """Angle range index in [0, n_angle_bins); the angle is wrapped first."""
    n = config.n_angle_bins
    b = int(wrap_angle(float(angle)) * n / TWO_PI)
    return min(max(b, 0), n - 1)


def distance_bin(distance: float, config: SoccerConfig) -> int:
    """Distance range index in [0, n_distance_bins); the last bin is open-ended."""
    n = config.n_distance_bins
    d = max(float(distance), 0.0)
    b = int(d * n / config.distance_upper)
    return min(b, n - 1)


def state_cell(angle: float, distance: float, config: SoccerConfig) -> int:
    """Discrete learner state: ``angle_bin * n_distance_bins + distance_bin``."""
    return angle_bin(angle, config) * config.n_distance_bins + distance_bin(distance, config)


def cell_to_bins(cell: int, config: SoccerConfig) -> tuple:
    """Inverse of :func:`state_cell`: ``(angle_bin, distance_bin)``."""
    return divmod(int(cell), config.n_distance_bins)


#: Ball displacement (m) since the episode's start that counts as "the robot touched the ball".
TOUCH_EPS = 1e-5


@njit(cache=True)
def ball_moved(x0, y0, x, y):
    """The ball moved more than TOUCH_EPS from (x0, y0) to (x, y): :func:`ball_touched` on numbers (compiled)."""
    return _py_hypot(x - x0, y - y0) > TOUCH_EPS


def ball_touched(ball_start: Sequence[float], ball_xy: Sequence[float]) -> bool:
    """The robot has touched the ball: it moved more than TOUCH_EPS from where it was at the episode's start.

    The one definition of a touch (:func:`ball_moved`): the worlds, the simulator node, the demonstrations and the
    match test use it.
    """
    return bool(ball_moved(float(ball_start[0]), float(ball_start[1]), float(ball_xy[0]), float(ball_xy[1])))


@njit(cache=True)
def goal_in(bx, by, field_length, goal_width, ball_radius):
    """:func:`ball_in_goal` on numbers (compiled)."""
    return bx - ball_radius > field_length / 2 and abs(by) < goal_width / 2


def ball_in_goal(ball_xy: Sequence[float], config: SoccerConfig) -> bool:
    """A goal: the ball has completely crossed the goal line inside the mouth (``ball_x - r > L/2``, ``|y| < w/2``).

    The one definition of a goal (:func:`goal_in`): the world's terminal test and the recorded demonstrations use it.
    """
    return bool(goal_in(float(ball_xy[0]), float(ball_xy[1]), config.field_length, config.goal_width,
                        config.ball_radius))


@njit(cache=True)
def ball_out_at(bx, by, field_length, field_width, goal_width, goal_depth, ball_radius):
    """``SoccerWorld.ball_out`` on numbers (compiled): the ball centre more than a radius beyond the inner wall faces."""
    hl, hw = field_length / 2, field_width / 2
    tol = ball_radius
    if abs(by) > hw + tol or bx < -hl - tol:
        return True
    if bx > hl + tol:  # past the goal line: must be inside the goal box
        return abs(by) > goal_width / 2 + tol or bx > hl + goal_depth + tol
    return False


@njit(cache=True)
def robot_out_at(x, y, field_length, field_width, goal_width, goal_depth):
    """``SoccerWorld.robot_out`` on numbers (compiled): the robot centre outside the field and goal box."""
    hl, hw = field_length / 2, field_width / 2
    if abs(y) > hw or x < -hl or x > hl + goal_depth:
        return True
    return x > hl and abs(y) > goal_width / 2


@njit(cache=True)
def ball_lodged_at(bx, by, field_length, field_width, ball_radius, corner_margin):
    """``SoccerWorld.ball_lodged`` on numbers (compiled): the ball within ``corner_margin`` of a side and an end wall."""
    hl, hw, m = field_length / 2, field_width / 2, corner_margin + ball_radius
    return abs(by) > hw - m and abs(bx) > hl - m


@njit(cache=True)
def terminal_code(x, y, bx, by, geometry):
    """Why the episode is over as 1 + an index into TERMINAL_REASONS (goal, ball out, ball lodged, robot out, the
    first that holds), 0 if it is not: ``SoccerWorld.terminal_reason`` on the robot and ball positions (compiled).
    ``geometry``: (field_length, field_width, goal_width, goal_depth, ball_radius, corner_margin), e.g.
    :func:`world_geometry`."""
    length, width, goal_width, goal_depth, radius, margin = geometry
    if goal_in(bx, by, length, goal_width, radius):
        return 1
    if ball_out_at(bx, by, length, width, goal_width, goal_depth, radius):
        return 2
    if ball_lodged_at(bx, by, length, width, radius, margin):
        return 3
    if robot_out_at(x, y, length, width, goal_width, goal_depth):
        return 4
    return 0


def world_geometry(config: SoccerConfig) -> tuple:
    """The ``geometry`` argument of :func:`terminal_code` for a config."""
    return (float(config.field_length), float(config.field_width), float(config.goal_width),
            float(config.goal_depth), float(config.ball_radius), float(config.corner_margin))


@njit(cache=True)
def relative_ball(x, y, th, bx, by):
    """(angle ∈ [0, 2π), distance) of the ball at (bx, by) seen from the robot pose (x, y, θ): :func:`relative_ball_from`
    on numbers (compiled)."""
    dx, dy = bx - x, by - y
    return wrap_angle(math.atan2(dy, dx) - th), _py_hypot(dx, dy)


def relative_ball_from(robot_pose: Sequence[float], ball_xy: Sequence[float]) -> tuple:
    """(angle ∈ [0, 2π), distance) of the ball as seen from a robot pose (:func:`relative_ball`)."""
    x, y, th = robot_pose
    return relative_ball(float(x), float(y), float(th), float(ball_xy[0]), float(ball_xy[1]))


@njit(cache=True)
def goal_bearing(x, y, bx, by, gx, gy):
    """β ∈ [0, 2π), the goal's bearing from the robot–ball line (compiled): the direction ball → goal (gx, gy) minus
    the direction robot (x, y) → ball (bx, by), wrapped (``tasks.soccer.goal_bearing_from``)."""
    return wrap_angle(math.atan2(gy - by, gx - bx) - math.atan2(by - y, bx - x))


@njit(cache=True)
def learner_state(x, y, th, bx, by, goal_aware, gx, gy):
    """The learner's state of a robot pose (x, y, θ) and a ball position as (α, d, β) (compiled): the ball's angle
    and distance from the robot (:func:`relative_ball`) and, if ``goal_aware``, the goal's bearing
    (:func:`goal_bearing`, goal at (gx, gy)), else β = 0. ``tasks.soccer.StateSpace.state`` and
    :func:`observe` call it."""
    a, d = relative_ball(x, y, th, bx, by)
    b = goal_bearing(x, y, bx, by, gx, gy) if goal_aware else 0.0
    return a, d, b


# --------------------------------------------------------------------------
# compiled physics loop: chipmunk's C API called from numba
# --------------------------------------------------------------------------
# The chipmunk functions pymunk itself calls (through cffi) are registered with
# LLVM under prefixed names: compiled code refers to them by name, so the numba
# on-disk cache stays valid across processes although the addresses differ.
_CP_PREFIX = "fuzzy_irl_ros_soccer_"
_CP_FUNCTIONS = ("cpSpaceStep", "cpBodyGetVelocity", "cpBodySetVelocity", "cpBodyGetAngle",
                 "cpBodyGetAngularVelocity", "cpBodySetAngularVelocity", "cpBodyGetPosition")
for _name in _CP_FUNCTIONS:
    _llvm_binding.add_symbol(_CP_PREFIX + _name, int(_cp_ffi.cast("uintptr_t", _cp_ffi.addressof(_cp_lib, _name))))
del _name

_F64 = _ir.DoubleType()
_PTR = _ir.IntType(8).as_pointer()
# cpVect {double x, y} by value is, on x86-64 SysV and AArch64, two FP registers both as an argument
# and as a return value -- what LLVM does for two double arguments and a {double, double} return
# (clang lowers cpVect the same way there).  Other ABIs differ: the compiled loop is not used there.
_VECT = _ir.LiteralStructType([_F64, _F64])
_CP_ABI_OK = platform.machine().lower() in ("x86_64", "amd64", "aarch64", "arm64")


def _cp_function(builder, name, ret, args):
    return cgutils.get_or_insert_function(builder.module, _ir.FunctionType(ret, args), _CP_PREFIX + name)


def _is_pointer_int(t) -> bool:
    return isinstance(t, types.Integer) and t.bitwidth == 64


@intrinsic
def _cp_space_step(typingctx, space, dt):
    """cpSpaceStep(space, dt); ``space`` is the cpSpace* as a 64-bit integer."""
    if not (_is_pointer_int(space) and isinstance(dt, (types.Float, types.Integer))):
        return None

    def codegen(context, builder, sig, args):
        fn = _cp_function(builder, "cpSpaceStep", _ir.VoidType(), [_PTR, _F64])
        builder.call(fn, [builder.inttoptr(args[0], _PTR), context.cast(builder, args[1], sig.args[1], types.float64)])
        return context.get_dummy_value()

    return types.void(space, dt), codegen


def _cp_body_vect_getter(cp_name: str):
    """An intrinsic ``f(body) -> (x, y)`` calling the chipmunk getter ``cp_name`` that returns a cpVect."""

    def getter(typingctx, body):
        if not _is_pointer_int(body):
            return None

        def codegen(context, builder, sig, args):
            fn = _cp_function(builder, cp_name, _VECT, [_PTR])
            v = builder.call(fn, [builder.inttoptr(args[0], _PTR)])
            return context.make_tuple(builder, sig.return_type,
                                      [builder.extract_value(v, 0), builder.extract_value(v, 1)])

        return types.UniTuple(types.float64, 2)(body), codegen

    getter.__name__ = getter.__qualname__ = f"_{cp_name}"
    getter.__doc__ = f"{cp_name}(body) as (x, y)."
    return intrinsic(getter)


_cp_body_get_velocity = _cp_body_vect_getter("cpBodyGetVelocity")
_cp_body_get_position = _cp_body_vect_getter("cpBodyGetPosition")  # what pymunk's Body.position returns


@intrinsic
def _cp_body_set_velocity(typingctx, body, vx, vy):
    """cpBodySetVelocity(body, cpv(vx, vy))."""
    if not (_is_pointer_int(body) and isinstance(vx, types.Float) and isinstance(vy, types.Float)):
        return None

    def codegen(context, builder, sig, args):
        fn = _cp_function(builder, "cpBodySetVelocity", _ir.VoidType(), [_PTR, _F64, _F64])
        builder.call(fn, [builder.inttoptr(args[0], _PTR), args[1], args[2]])
        return context.get_dummy_value()

    return types.void(body, types.float64, types.float64), codegen


@intrinsic
def _cp_body_get_angle(typingctx, body):
    """cpBodyGetAngle(body)."""
    if not _is_pointer_int(body):
        return None

    def codegen(context, builder, sig, args):
        fn = _cp_function(builder, "cpBodyGetAngle", _F64, [_PTR])
        return builder.call(fn, [builder.inttoptr(args[0], _PTR)])

    return types.float64(body), codegen


@intrinsic
def _cp_body_get_angular_velocity(typingctx, body):
    """cpBodyGetAngularVelocity(body)."""
    if not _is_pointer_int(body):
        return None

    def codegen(context, builder, sig, args):
        fn = _cp_function(builder, "cpBodyGetAngularVelocity", _F64, [_PTR])
        return builder.call(fn, [builder.inttoptr(args[0], _PTR)])

    return types.float64(body), codegen


@intrinsic
def _cp_body_set_angular_velocity(typingctx, body, w):
    """cpBodySetAngularVelocity(body, w)."""
    if not (_is_pointer_int(body) and isinstance(w, types.Float)):
        return None

    def codegen(context, builder, sig, args):
        fn = _cp_function(builder, "cpBodySetAngularVelocity", _ir.VoidType(), [_PTR, _F64])
        builder.call(fn, [builder.inttoptr(args[0], _PTR), args[1]])
        return context.get_dummy_value()

    return types.void(body, types.float64), codegen


@intrinsic
def _fma(typingctx, x, y, z):
    """x*y + z with a single rounding (C99 fma; llvm.fma is exact whether or not the CPU has an FMA unit)."""
    if not all(isinstance(t, types.Float) for t in (x, y, z)):
        return None

    def codegen(context, builder, sig, args):
        fn = cgutils.get_or_insert_function(builder.module, _ir.FunctionType(_F64, [_F64] * 3), "llvm.fma.f64")
        return builder.call(fn, args)

    return types.float64(types.float64, types.float64, types.float64), codegen


# CPython rewrote vector_norm (the core of math.hypot) in 3.12: exact products by fma instead of
# Veltkamp-Dekker splitting; both round differently in rare cases, so follow the running interpreter
# (numba's cache files are per Python minor version, so this constant is never stale).
_HYPOT_FMA = sys.version_info >= (3, 12)
_DBL_MIN = 2.2250738585072014e-308


@njit(cache=True)
def _vector_norm2_veltkamp(x0, x1, mx):
    """CPython 3.10/3.11 ``vector_norm`` for two finite values |x0|, |x1| <= mx, mx > 0 (line for line)."""
    T27 = 134217729.0
    csum, frac1, frac2, frac3 = 1.0, 0.0, 0.0, 0.0
    max_e = math.frexp(mx)[1]
    if max_e >= -1023:
        scale = math.ldexp(1.0, -max_e)
        for x in (x0, x1):
            x *= scale
            t = x * T27
            hi = t - (t - x)
            lo = x - hi

            x = hi * hi
            oldcsum = csum
            csum += x
            frac1 += (oldcsum - csum) + x

            x = 2.0 * hi * lo
            oldcsum = csum
            csum += x
            frac2 += (oldcsum - csum) + x

            frac3 += lo * lo
        h = math.sqrt(csum - 1.0 + (frac1 + frac2 + frac3))

        x = h
        t = x * T27
        hi = t - (t - x)
        lo = x - hi

        x = -hi * hi
        oldcsum = csum
        csum += x
        frac1 += (oldcsum - csum) + x

        x = -2.0 * hi * lo
        oldcsum = csum
        csum += x
        frac2 += (oldcsum - csum) + x

        x = -lo * lo
        oldcsum = csum
        csum += x
        frac3 += (oldcsum - csum) + x

        x = csum - 1.0 + (frac1 + frac2 + frac3)
        return (h + x / (2.0 * h)) / scale
    for x in (x0, x1):
        x /= mx
        x = x * x
        oldcsum = csum
        csum += x
        frac1 += (oldcsum - csum) + x
    return mx * math.sqrt(csum - 1.0 + frac1)


@njit(cache=True)
def _vector_norm2_fma(x0, x1, mx):
    """CPython 3.12+ ``vector_norm`` for two finite values |x0|, |x1| <= mx, mx > 0 (line for line;
    the subnormal branch's recursion unrolled: after the division by DBL_MIN it never recurses again)."""
    max_e = math.frexp(mx)[1]
    outer = 1.0
    if max_e < -1023:
        x0 /= _DBL_MIN
        x1 /= _DBL_MIN
        mx = mx / _DBL_MIN
        outer = _DBL_MIN
        max_e = math.frexp(mx)[1]
    scale = math.ldexp(1.0, -max_e)
    csum, frac1, frac2 = 1.0, 0.0, 0.0
    for x in (x0, x1):
        x *= scale
        pr_hi = x * x
        pr_lo = _fma(x, x, -pr_hi)
        sm_hi = csum + pr_hi
        sm_lo = (csum - sm_hi) + pr_hi
        csum = sm_hi
        frac1 += pr_lo
        frac2 += sm_lo
    h = math.sqrt(csum - 1.0 + (frac1 + frac2))
    pr_hi = -h * h
    pr_lo = _fma(-h, h, -pr_hi)
    sm_hi = csum + pr_hi
    sm_lo = (csum - sm_hi) + pr_hi
    csum = sm_hi
    frac1 += pr_lo
    frac2 += sm_lo
    x = csum - 1.0 + (frac1 + frac2)
    h += x / (2.0 * h)
    r = h / scale
    if outer != 1.0:
        r = outer * r
    return r


@njit(cache=True)
def _py_hypot(x, y):
    """``math.hypot(x, y)`` of the running CPython, bit for bit (its ``math_hypot`` + ``vector_norm``),
    not libm's hypot, which differs from it in the last bit for some inputs."""
    ax, ay = abs(x), abs(y)
    found_nan = math.isnan(ax) or math.isnan(ay)
    mx = 0.0
    if ax > mx:
        mx = ax
    if ay > mx:
        mx = ay
    if math.isinf(mx):
        return mx
    if found_nan:
        return math.nan
    if mx == 0.0:
        return mx
    if _HYPOT_FMA:
        return _vector_norm2_fma(ax, ay, mx)
    return _vector_norm2_veltkamp(ax, ay, mx)


@njit(cache=True, inline="always")
def _py_clamp(x, lo, hi):
    """``min(max(x, lo), hi)`` with the builtins' semantics (a later argument replaces the current one
    only if strictly greater / smaller), so signed zeros come out as they do in Python."""
    if lo > x:
        x = lo
    if hi < x:
        x = hi
    return x


@njit(cache=True)
def _traction_control_step(space, robot, ball, substeps, dt, v_cmd, w_cmd, dv_max, dw_max, dlat_max,
                           decay, ball_dv):
    """One control period: ``substeps`` × (robot traction, ball rolling friction, ``cpSpaceStep(dt)``).

    ``space``, ``robot`` and ``ball`` are the cpSpace* / cpBody* of the world as 64-bit integers.
    Specification: exactly ``SoccerWorld._run_python`` -- the same chipmunk calls with the same
    arguments in the same order, and the same floating-point operations in the same order
    (``min``/``max`` as :func:`_py_clamp`, ``math.hypot`` as :func:`_py_hypot`).
    """
    for _ in range(substeps):
        # --- robot traction model
        th = _cp_body_get_angle(robot)
        ch, sh = math.cos(th), math.sin(th)
        vx, vy = _cp_body_get_velocity(robot)
        v_fwd = vx * ch + vy * sh
        v_lat = -vx * sh + vy * ch
        v_fwd += _py_clamp(v_cmd - v_fwd, -dv_max, dv_max)
        v_lat -= _py_clamp(v_lat, -dlat_max, dlat_max)
        _cp_body_set_velocity(robot, v_fwd * ch - v_lat * sh, v_fwd * sh + v_lat * ch)
        w = _cp_body_get_angular_velocity(robot)
        _cp_body_set_angular_velocity(robot, w + _py_clamp(w_cmd - w, -dw_max, dw_max))
        # --- ball rolling friction
        bvx, bvy = _cp_body_get_velocity(ball)
        speed = _py_hypot(bvx, bvy)
        if speed > 0.0:
            new = speed * decay - ball_dv
            if 0.0 > new:  # max(new, 0.0)
                new = 0.0
            k = new / speed
            _cp_body_set_velocity(ball, bvx * k, bvy * k)
            _cp_body_set_angular_velocity(ball, _cp_body_get_angular_velocity(ball) * decay)
        _cp_space_step(space, dt)


@njit(cache=True)
def body_poses(robot, ball):
    """(x, y, θ, ball x, ball y) of the cpBody* ``robot`` and ``ball`` (64-bit integers) in one compiled call: what
    pymunk's ``robot.position``, ``robot.angle`` and ``ball.position`` return (θ not wrapped)."""
    x, y = _cp_body_get_position(robot)
    bx, by = _cp_body_get_position(ball)
    return x, y, _cp_body_get_angle(robot), bx, by


# An observation of the world for the engine's loops (``tasks.soccer.PymunkWorlds``), computed where the world is
# read: (x, y, θ wrapped, ball x, ball y, α, d, β, touched, terminal code) -- ``robot_pose``, ``ball_position``, the
# learner state (:func:`learner_state`), :func:`ball_moved` since the episode's start and :func:`terminal_code`.
# ``params`` (``SoccerWorld.observation_params``): ball start x, y, goal-aware 0/1, goal x, y, then the six numbers
# of :func:`world_geometry`.
@njit(cache=True)
def observe(x, y, th, bx, by, params):
    """The observation of a robot pose (θ not wrapped) and ball position (compiled)."""
    th = wrap_angle(th)
    a, d, b = learner_state(x, y, th, bx, by, params[2] != 0.0, params[3], params[4])
    moved = ball_moved(params[0], params[1], bx, by)
    code = terminal_code(x, y, bx, by, (params[5], params[6], params[7], params[8], params[9], params[10]))
    return x, y, th, bx, by, a, d, b, moved, code


@njit(cache=True)
def observe_bodies(robot, ball, params):
    """:func:`observe` of the cpBody* ``robot`` and ``ball``, read in the same call (:func:`body_poses`)."""
    x, y, th, bx, by = body_poses(robot, ball)
    return observe(x, y, th, bx, by, params)


@njit(cache=True)
def _traction_control_step_observe(space, robot, ball, substeps, dt, v_cmd, w_cmd, dv_max, dw_max, dlat_max,
                                   decay, ball_dv, params):
    """:func:`_traction_control_step`, then :func:`observe_bodies`: one control period and its observation in one
    compiled call."""
    _traction_control_step(space, robot, ball, substeps, dt, v_cmd, w_cmd, dv_max, dw_max, dlat_max, decay, ball_dv)
    return observe_bodies(robot, ball, params)


@njit(cache=True)
def _cp_probe(body, vx, vy, w):
    """Round trip through the compiled chipmunk bindings, for :func:`_compiled_loop_available`."""
    gx, gy = _cp_body_get_velocity(body)
    _cp_body_set_velocity(body, vy, vx)
    gw = _cp_body_get_angular_velocity(body)
    _cp_body_set_angular_velocity(body, -w)
    px, py, th, _, _ = body_poses(body, body)
    return gx, gy, gw, _cp_body_get_angle(body), px, py, th


_COMPILED_OK: Optional[bool] = None


def _compiled_loop_available() -> bool:
    """Whether :func:`_traction_control_step` can run here: a supported ABI and a round trip of
    values through the compiled chipmunk getters/setters that reads back exactly what pymunk sees
    (checked once per process)."""
    global _COMPILED_OK
    if _COMPILED_OK is None:
        ok = _CP_ABI_OK
        if ok:
            b = pymunk.Body(1.0, 1.0)
            b.velocity, b.angular_velocity, b.angle, b.position = (0.125, -3.5), 7.25, -1.5, (0.75, -2.5)
            got = _cp_probe(_cp_pointer(b._body), 0.125, -3.5, 7.25)
            ok = (got == (0.125, -3.5, 7.25, -1.5, 0.75, -2.5, -1.5) and tuple(b.velocity) == (-3.5, 0.125)
                  and b.angular_velocity == -7.25)
        _COMPILED_OK = bool(ok)
    return _COMPILED_OK


def _cp_pointer(cdata) -> int:
    return int(_cp_ffi.cast("intptr_t", cdata))


#: Radius (m) of the wall segments: thick, so that a robot driven into a wall can never tunnel through it.
WALL_RADIUS = 0.05


def wall_segments(config: SoccerConfig) -> list:
    """The walls' segments ((x0, y0), (x1, y1)), offset outwards by :data:`WALL_RADIUS` so that their inner faces lie
    exactly on the field and goal-box lines."""
    c = config
    hl, hw, gw, gd = c.field_length / 2, c.field_width / 2, c.goal_width / 2, c.goal_depth
    o = WALL_RADIUS
    return [
        ((-hl - o, -hw - o), (hl + o, -hw - o)),  # bottom side
        ((-hl - o, hw + o), (hl + o, hw + o)),  # top side
        ((-hl - o, -hw - o), (-hl - o, hw + o)),  # own end wall (closed)
        ((hl + o, -hw - o), (hl + o, -gw - o)),  # goal end wall, below the mouth
        ((hl + o, gw + o), (hl + o, hw + o)),  # goal end wall, above the mouth
        ((hl + o, -gw - o), (hl + gd + o, -gw - o)),  # goal box bottom
        ((hl + o, gw + o), (hl + gd + o, gw + o)),  # goal box top
        ((hl + gd + o, -gw - o), (hl + gd + o, gw + o)),  # goal box back
    ]


class RawSpace:
    """A world's chipmunk space built by direct calls of chipmunk's C API (pymunk's cffi library), without pymunk's
    Python objects: for compiled code that needs only the pointers (``tasks.soccer.PymunkWorlds``' compiled greedy
    rollouts), at a tenth of the cost of ``SoccerWorld.reset``.

    :meth:`build` makes exactly the chipmunk calls, with the same arguments in the same order, of
    ``SoccerWorld._build_space`` followed by ``SoccerWorld.reset`` (pymunk's user-data handles aside, which chipmunk
    never reads), so a rollout in it is the same as in the pymunk world (``test/tasks/test_soccer_rollouts.py``). One space
    at a time: :meth:`build` frees the previous one, :meth:`free` the last.
    """

    def __init__(self, config: SoccerConfig):
        self.config = config
        self._objects: tuple = ()  # (space, static body, shapes, bodies) of the current space

    def build(self, robot_pose: Sequence[float], ball_xy: Sequence[float]) -> tuple:
        """A fresh space with the robot at ``robot_pose`` (x, y, θ) and the ball at ``ball_xy``, both at rest;
        returns (cpSpace*, robot cpBody*, ball cpBody*) as 64-bit integers (``SoccerWorld.body_pointers``)."""
        self.free()
        c, lib = self.config, _cp_lib
        space = lib.cpSpaceNew()
        lib.cpSpaceSetGravity(space, (0.0, 0.0))
        lib.cpSpaceSetIterations(space, c.solver_iterations)
        lib.cpSpaceSetCollisionSlop(space, c.collision_slop)
        static = lib.cpBodyNewStatic()
        lib.cpSpaceAddBody(space, static)
        shapes = []
        for a, b in wall_segments(c):
            shape = lib.cpSegmentShapeNew(static, a, b, WALL_RADIUS)
            lib.cpShapeSetElasticity(shape, c.wall_elasticity)
            lib.cpShapeSetFriction(shape, c.wall_friction)
            lib.cpSpaceAddShape(space, shape)
            shapes.append(shape)
        robot = lib.cpBodyNew(c.robot_mass, lib.cpMomentForBox(c.robot_mass, c.robot_size, c.robot_size))
        robot_shape = lib.cpBoxShapeNew(robot, c.robot_size, c.robot_size, 0)
        lib.cpShapeSetElasticity(robot_shape, c.robot_elasticity)
        lib.cpShapeSetFriction(robot_shape, c.robot_friction)
        lib.cpSpaceAddBody(space, robot)
        lib.cpSpaceAddShape(space, robot_shape)
        ball = lib.cpBodyNew(c.ball_mass, lib.cpMomentForCircle(c.ball_mass, 0.0, c.ball_radius, (0, 0)))
        ball_shape = lib.cpCircleShapeNew(ball, c.ball_radius, (0, 0))
        lib.cpShapeSetElasticity(ball_shape, c.ball_elasticity)
        lib.cpShapeSetFriction(ball_shape, c.ball_friction)
        lib.cpSpaceAddBody(space, ball)
        lib.cpSpaceAddShape(space, ball_shape)
        self._objects = (space, static, shapes + [robot_shape, ball_shape], [robot, ball])
        # SoccerWorld.reset
        x, y, th = (float(v) for v in robot_pose)
        lib.cpBodySetPosition(robot, (x, y))
        lib.cpBodySetAngle(robot, th)
        lib.cpBodySetVelocity(robot, (0.0, 0.0))
        lib.cpBodySetAngularVelocity(robot, 0.0)
        lib.cpBodySetPosition(ball, (float(ball_xy[0]), float(ball_xy[1])))
        lib.cpBodySetVelocity(ball, (0.0, 0.0))
        lib.cpSpaceReindexShapesForBody(space, robot)
        lib.cpSpaceReindexShapesForBody(space, ball)
        return _cp_pointer(space), _cp_pointer(robot), _cp_pointer(ball)

    def free(self) -> None:
        """Free the current space and everything in it (as pymunk's finalisers do: shapes, then bodies)."""
        if not self._objects:
            return
        lib = _cp_lib
        space, static, shapes, bodies = self._objects
        self._objects = ()
        for shape in shapes:
            lib.cpSpaceRemoveShape(space, shape)
            lib.cpShapeFree(shape)
        for body in [static] + bodies:
            lib.cpSpaceRemoveBody(space, body)
            lib.cpBodyFree(body)
        lib.cpSpaceFree(space)

    def __del__(self):
        self.free()


# --------------------------------------------------------------------------
# world
# --------------------------------------------------------------------------
class SoccerWorld:
    """pymunk field + differential-drive robot + ball."""

    def __init__(self, config: Optional[SoccerConfig] = None):
        self.config = config if config is not None else SoccerConfig()
        c = self.config
        if c.goal_width >= c.field_width:
            raise ValueError("goal_width must be smaller than field_width")
        self.space: Optional[pymunk.Space] = None
        self.robot: Optional[pymunk.Body] = None
        self.ball: Optional[pymunk.Body] = None
        # precomputed per-physics-step constants
        self._ball_decay = math.exp(-c.ball_damping * c.dt)
        self._ball_dv = c.ball_rolling_decel * c.dt
        self._dv_max = c.max_accel * c.dt
        self._dw_max = c.max_ang_accel * c.dt
        self._dlat_max = c.lateral_friction * 9.81 * c.dt
        # private switch: the compiled physics loop, or the pure-Python reference loop (tests, bench)
        self._compiled = _compiled_loop_available()
        self._cp_objects: tuple = ()  # (space, robot, ball) whose C pointers are in _cp_pointers
        self._cp_pointers: tuple = ()
        self._derived_for = None  # the config object _geometry and _twists were derived from
        self.steps = 0  # control steps since reset
        self.reset()

    # ---------------------------------------------------------------- build
    def _build_space(self) -> None:
        """The pymunk space: thick walls (:func:`wall_segments`), the robot's box and the ball. Its chipmunk calls are
        those of :class:`RawSpace`, in the same order."""
        c = self.config
        space = pymunk.Space()
        space.gravity = (0.0, 0.0)
        space.iterations = c.solver_iterations
        # pymunk's defaults assume pixel units (collision_slop=0.1 would allow
        # 10 cm of overlap here); use a metric slop
        space.collision_slop = c.collision_slop
        segs = wall_segments(c)
        for a, b in segs:
            s = pymunk.Segment(space.static_body, a, b, WALL_RADIUS)
            s.elasticity = c.wall_elasticity
            s.friction = c.wall_friction
            space.add(s)
        self.walls = segs

        robot = pymunk.Body(c.robot_mass, pymunk.moment_for_box(c.robot_mass, (c.robot_size, c.robot_size)))
        rshape = pymunk.Poly.create_box(robot, (c.robot_size, c.robot_size))
        rshape.elasticity = c.robot_elasticity
        rshape.friction = c.robot_friction
        space.add(robot, rshape)

        ball = pymunk.Body(c.ball_mass, pymunk.moment_for_circle(c.ball_mass, 0.0, c.ball_radius))
        bshape = pymunk.Circle(ball, c.ball_radius)
        bshape.elasticity = c.ball_elasticity
        bshape.friction = c.ball_friction
        space.add(ball, bshape)

        self.space, self.robot, self.ball = space, robot, ball

    # ---------------------------------------------------------------- reset
    def sample_start(self, rng: np.random.Generator) -> tuple:
        """Documented random start: ball uniform in ``ball_start_x × ball_start_y``;
        robot uniform over the field minus ``start_margin``, heading uniform in
        [0, 2π), at least ``min_start_separation`` from the ball (rejection)."""
        c = self.config
        bx = rng.uniform(*c.ball_start_x)
        by = rng.uniform(*c.ball_start_y)
        hl, hw, m = c.field_length / 2 - c.start_margin, c.field_width / 2 - c.start_margin, c.min_start_separation
        for _ in range(1000):
            rx, ry = rng.uniform(-hl, hl), rng.uniform(-hw, hw)
            if math.hypot(rx - bx, ry - by) >= m:
                break
        th = rng.uniform(0.0, TWO_PI)
        return (float(rx), float(ry), float(th)), (float(bx), float(by))

    def reset(
        self,
        robot_pose: Optional[Sequence[float]] = None,
        ball_xy: Optional[Sequence[float]] = None,
        rng: Optional[np.random.Generator] = None,
    ) -> None:
        """Rebuild the world.  Missing poses are sampled from ``rng`` (see
        :meth:`sample_start`); with no rng, the defaults are robot at
        (-0.5, 0, 0) and ball at (0, 0)."""
        if robot_pose is None or ball_xy is None:
            if rng is not None:
                rp, bp = self.sample_start(rng)
            else:
                rp, bp = (-0.5, 0.0, 0.0), (0.0, 0.0)
            robot_pose = rp if robot_pose is None else robot_pose
            ball_xy = bp if ball_xy is None else ball_xy
        self._build_space()
        x, y, th = (float(v) for v in robot_pose)
        self.robot.position = (x, y)
        self.robot.angle = th
        self.robot.velocity = (0.0, 0.0)
        self.robot.angular_velocity = 0.0
        self.ball.position = (float(ball_xy[0]), float(ball_xy[1]))
        self.ball.velocity = (0.0, 0.0)
        self.space.reindex_shapes_for_body(self.robot)
        self.space.reindex_shapes_for_body(self.ball)
        self.steps = 0
        self.command = (0.0, 0.0)  # last (linear, angular) command

    # ---------------------------------------------------------------- control
    def wheel_speeds_to_twist(self, vl: float, vr: float) -> tuple:
        return 0.5 * (vl + vr), (vr - vl) / self.config.wheel_base

    def clamp_twist(self, linear: float, angular: float) -> tuple:
        """Clamp (v, ω) so both wheel speeds are within ``max_wheel_speed``,
        scaling both uniformly (keeps the path curvature)."""
        c = self.config
        half = 0.5 * c.wheel_base * angular
        vl, vr = linear - half, linear + half
        m = max(abs(vl), abs(vr))
        if m > c.max_wheel_speed:
            s = c.max_wheel_speed / m
            vl, vr = vl * s, vr * s
        return self.wheel_speeds_to_twist(vl, vr)

    def action_twist(self, action: int) -> tuple:
        c = self.config
        if action == FORWARD:
            vl = vr = c.drive_wheel_speed
        elif action == BACKWARD:
            vl = vr = -c.drive_wheel_speed
        elif action == ROTATE_CW:
            vl, vr = c.turn_wheel_speed, -c.turn_wheel_speed
        elif action == ROTATE_CCW:
            vl, vr = -c.turn_wheel_speed, c.turn_wheel_speed
        else:
            raise ValueError(f"invalid soccer action {action!r} (expected 0..3)")
        return self.clamp_twist(*self.wheel_speeds_to_twist(vl, vr))

    def _derive(self) -> None:
        """Values that follow from the config: the terminal tests' geometry and each discrete action's twist. Re-derived
        when the config object is replaced (``world.config = dataclasses.replace(...)``, as the simulator node does);
        like the traction constants of ``__init__``, not when a config is mutated in place."""
        c = self.config
        self._geometry = world_geometry(c)
        self._twists = tuple(self.action_twist(a) for a in range(4))
        self._derived_for = c

    def _discrete_twist(self, action: int) -> tuple:
        action = int(action)
        if self._derived_for is not self.config:
            self._derive()
        return self._twists[action] if 0 <= action < 4 else self.action_twist(action)

    def step_discrete(self, action: int) -> None:
        """Hold discrete action (0 fwd, 1 back, 2 cw, 3 ccw) for one control period."""
        v, w = self._discrete_twist(action)
        self._run(v, w)

    def step_discrete_observe(self, action: int, params: np.ndarray) -> tuple:
        """:meth:`step_discrete`, then :meth:`observe` -- in one compiled call where the compiled loop runs."""
        v, w = self._discrete_twist(action)
        return self._run(v, w, params)

    def step_velocity(self, linear: float, angular: float) -> None:
        """Hold a continuous (v m/s, ω rad/s) command for one control period
        (clamped to the wheel-speed limit)."""
        self._run(*self.clamp_twist(float(linear), float(angular)))

    def _run(self, v_cmd: float, w_cmd: float, observe_params: Optional[np.ndarray] = None) -> Optional[tuple]:
        """Hold (v_cmd, ω_cmd) for one control period (``substeps`` physics steps); with ``observe_params``, return
        :meth:`observe` of the new state (read in the same compiled call)."""
        pointers = self.compiled_pointers()
        if pointers is None:
            self._run_python(v_cmd, w_cmd)
            return None if observe_params is None else self.observe(observe_params)
        self.command = (v_cmd, w_cmd)
        sp, rb, bb = pointers
        self.steps += 1
        if observe_params is None:
            _traction_control_step(sp, rb, bb, *self.traction_args(), v_cmd, w_cmd, *self.traction_limits())
            return None
        return _traction_control_step_observe(sp, rb, bb, *self.traction_args(), v_cmd, w_cmd, *self.traction_limits(),
                                              observe_params)

    def compiled_pointers(self) -> Optional[tuple]:
        """:meth:`body_pointers` where the compiled physics loop can step the current space, else None (the loop is
        unavailable here, or Python collision handlers need pymunk's Space.step bookkeeping: locking, post-step
        callbacks)."""
        space = self.space
        if not self._compiled or space._handlers:
            return None
        if space._bodies_to_check:
            # pymunk validates newly added bodies (mass, moment) in its next Space.step: let it, with
            # dt = 0, for which cpSpaceStep returns at once (nothing moves, nothing is cached)
            space.step(0.0)
        return self.body_pointers()

    def traction_args(self) -> tuple:
        """(substeps, dt): the control period's arguments of :func:`_traction_control_step` before the command."""
        return self.config.substeps, self.config.dt

    def traction_limits(self) -> tuple:
        """(dv_max, dω_max, dlat_max, ball decay, ball dv): its arguments after the command."""
        return self._dv_max, self._dw_max, self._dlat_max, self._ball_decay, self._ball_dv

    def discrete_twists(self) -> np.ndarray:
        """The (linear, angular) command of each discrete action 0..3 (:meth:`step_discrete`), as a (4, 2) array."""
        return np.array([self._discrete_twist(a) for a in range(4)], dtype=np.float64)

    def _run_python(self, v_cmd: float, w_cmd: float) -> None:
        """The pure-Python physics loop: the specification of :func:`_traction_control_step`."""
        self.command = (v_cmd, w_cmd)
        robot, ball, space, dt = self.robot, self.ball, self.space, self.config.dt
        dv_max, dw_max, dlat_max = self._dv_max, self._dw_max, self._dlat_max
        decay, ball_dv = self._ball_decay, self._ball_dv
        for _ in range(self.config.substeps):
            # --- robot traction model
            th = robot.angle
            ch, sh = math.cos(th), math.sin(th)
            vx, vy = robot.velocity
            v_fwd = vx * ch + vy * sh
            v_lat = -vx * sh + vy * ch
            v_fwd += min(max(v_cmd - v_fwd, -dv_max), dv_max)
            v_lat -= min(max(v_lat, -dlat_max), dlat_max)
            robot.velocity = (v_fwd * ch - v_lat * sh, v_fwd * sh + v_lat * ch)
            w = robot.angular_velocity
            robot.angular_velocity = w + min(max(w_cmd - w, -dw_max), dw_max)
            # --- ball rolling friction
            bvx, bvy = ball.velocity
            speed = math.hypot(bvx, bvy)
            if speed > 0.0:  # (a resting ball is left alone: saves two cffi calls)
                new = max(speed * decay - ball_dv, 0.0)
                k = new / speed
                ball.velocity = (bvx * k, bvy * k)
                ball.angular_velocity *= decay
            space.step(dt)
        self.steps += 1

    # ---------------------------------------------------------------- queries
    def body_pointers(self) -> tuple:
        """(cpSpace*, robot cpBody*, ball cpBody*) of the current space as 64-bit integers, for compiled code
        (:func:`body_poses`, :func:`_traction_control_step`); valid until the next reset."""
        space, robot, ball = self.space, self.robot, self.ball
        objs = self._cp_objects
        if len(objs) != 3 or objs[0] is not space or objs[1] is not robot or objs[2] is not ball:
            self._cp_objects = (space, robot, ball)
            self._cp_pointers = (_cp_pointer(space._space), _cp_pointer(robot._body), _cp_pointer(ball._body))
        return self._cp_pointers

    def geometry(self) -> tuple:
        """The ``geometry`` argument of :func:`terminal_code` for this world's config (:func:`world_geometry`)."""
        if self._derived_for is not self.config:
            self._derive()
        return self._geometry

    def observation_params(self, ball_start: Sequence[float], goal: Optional[Sequence[float]] = None) -> np.ndarray:
        """The ``params`` of :meth:`observe`: the ball's position at the episode's start (for the touch), the goal
        (x, y) of a goal-aware learner state (None: the paper's state, β = 0) and this world's geometry."""
        gx, gy = (0.0, 0.0) if goal is None else (float(goal[0]), float(goal[1]))
        return np.array((float(ball_start[0]), float(ball_start[1]), 0.0 if goal is None else 1.0, gx, gy)
                        + self.geometry(), dtype=np.float64)

    def observe(self, params: np.ndarray) -> tuple:
        """(x, y, θ, ball x, ball y, α, d, β, touched, terminal code) of the current state (:func:`observe`): the
        robot pose and ball position (``robot_pose``, ``ball_position``), the learner state (:func:`learner_state`),
        whether the ball moved since its start (:func:`ball_moved`) and :func:`terminal_code`, in one compiled call;
        ``params`` from :meth:`observation_params`."""
        if self._compiled:
            _, robot, ball = self.body_pointers()
            return observe_bodies(robot, ball, params)
        (x, y), (bx, by) = self.robot.position, self.ball.position  # pymunk's reads, the same numbers
        return observe(float(x), float(y), self.robot.angle, float(bx), float(by), params)

    @property
    def robot_pose(self) -> tuple:
        x, y = self.robot.position
        return (float(x), float(y), wrap_angle(self.robot.angle))

    @property
    def ball_position(self) -> tuple:
        x, y = self.ball.position
        return (float(x), float(y))

    @property
    def ball_velocity(self) -> tuple:
        x, y = self.ball.velocity
        return (float(x), float(y))

    @property
    def robot_velocity(self) -> tuple:
        """(forward speed m/s, yaw rate rad/s) in the robot frame."""
        th = self.robot.angle
        vx, vy = self.robot.velocity
        return (float(vx * math.cos(th) + vy * math.sin(th)), float(self.robot.angular_velocity))

    def relative_ball(self) -> tuple:
        """(angle ∈ [0, 2π) from heading to ball direction, distance in m)."""
        return relative_ball_from(self.robot_pose, self.ball_position)

    def cell(self) -> int:
        a, d = self.relative_ball()
        return state_cell(a, d, self.config)

    @property
    def goal_scored(self) -> bool:
        """Ball completely over the goal line inside the mouth (:func:`ball_in_goal`)."""
        return ball_in_goal(tuple(self.ball.position), self.config)

    @property
    def ball_out(self) -> bool:
        """Ball centre more than a ball radius beyond the inner wall faces
        (field or goal box) -- a tunnelling guard, never expected (:func:`ball_out_at`)."""
        c = self.config
        bx, by = self.ball.position
        return bool(ball_out_at(bx, by, c.field_length, c.field_width, c.goal_width, c.goal_depth, c.ball_radius))

    @property
    def robot_out(self) -> bool:
        """Robot centre outside the field and goal box (tunnelling guard; :func:`robot_out_at`)."""
        c = self.config
        x, y = self.robot.position
        return bool(robot_out_at(x, y, c.field_length, c.field_width, c.goal_width, c.goal_depth))

    @property
    def ball_lodged(self) -> bool:
        """Ball stuck in a field corner (within ``corner_margin`` of both a side
        wall and an end wall); a pushing robot cannot get behind it (:func:`ball_lodged_at`)."""
        c = self.config
        bx, by = self.ball.position
        return bool(ball_lodged_at(bx, by, c.field_length, c.field_width, c.ball_radius, c.corner_margin))

    @property
    def terminal_reason(self) -> Optional[str]:
        """Why the episode is over (one of TERMINAL_REASONS), or None: goal, ball out, ball lodged, robot out
        (:func:`terminal_code`)."""
        x, y = self.robot.position
        bx, by = self.ball.position
        code = terminal_code(x, y, bx, by, self.geometry())
        return TERMINAL_REASONS[code - 1] if code else None

    @property
    def ball_stopped(self) -> bool:
        vx, vy = self.ball.velocity
        return math.hypot(vx, vy) < 1e-3

    def state(self) -> dict:
        return {
            "robot_pose": self.robot_pose,
            "ball_position": self.ball_position,
            "ball_velocity": self.ball_velocity,
        }


# --------------------------------------------------------------------------
# gymnasium env
# --------------------------------------------------------------------------
class SoccerEnv(gym.Env):
    """
    ## Description
    One two-wheeled robot must push a ball into the goal in the +x end wall
    (paper §4.3).  See the module docstring for geometry and physics.

    ## Action Space
    ``Discrete(4)``: 0 forward, 1 backward, 2 rotate clockwise, 3 rotate
    anticlockwise, each held for one control period (``dt*substeps`` s).

    ## Observation Space
    ``Box(8,) float32``: ``[angle, distance, robot_x, robot_y, cos θ, sin θ,
    ball_x, ball_y]`` where (angle, distance) is the robot-relative ball
    direction/distance of :meth:`SoccerWorld.relative_ball` (angle ∈ [0, 2π)).
    ``info["cell"]`` is the discrete 180-cell state (:func:`state_cell`).

    ## Rewards
    +1 when a goal is scored, 0 otherwise (IRL replaces it).

    ## Episode End
    terminated: goal scored, ball or robot out (tunnelling guards, never
    expected) or ball lodged in a corner; truncated: ``max_steps`` control steps.

    ## Arguments
    ``SoccerEnv(render_mode=None | "rgb_array", config=SoccerConfig | dict |
    path-to-yaml | None, max_steps=None)``.  ``reset(options={"robot_pose":
    (x, y, θ), "ball": (x, y)})`` fixes the start; missing parts are sampled
    from ``np_random``.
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
        self.action_space = spaces.Discrete(4)
        self.steps = 0
        self.path: list = []  # robot (x, y) history of the episode, for rendering

    def _obs_info(self) -> tuple:
        """Observation and info from one snapshot of the world."""
        w, c = self.world, self.config
        pose = w.robot_pose
        ball = w.ball_position
        a, d = relative_ball_from(pose, ball)
        x, y, th = pose
        obs = np.array([a, d, x, y, math.cos(th), math.sin(th), ball[0], ball[1]], dtype=np.float32)
        np.clip(obs, self._obs_low, self._obs_high, out=obs)
        info = {
            "cell": state_cell(a, d, c),
            "angle": a,
            "distance": d,
            "robot_pose": pose,
            "ball_position": ball,
            "goal_scored": w.goal_scored,
            "steps": self.steps,
        }
        return obs, info

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        super().reset(seed=seed)
        options = options or {}
        self.world.reset(options.get("robot_pose"), options.get("ball"), rng=self.np_random)
        self.steps = 0
        obs, info = self._obs_info()
        self.path = [info["robot_pose"][:2]]
        return obs, info

    def step(self, action):
        if not isinstance(action, (int, np.integer)) or not 0 <= action < 4:
            if not self.action_space.contains(action):  # e.g. a 0-d array
                raise ValueError(f"invalid action {action!r}")
        self.world.step_discrete(int(action))
        self.steps += 1
        obs, info = self._obs_info()
        self.path.append(info["robot_pose"][:2])
        scored = info["goal_scored"]
        info["ball_out"] = ball_out = self.world.ball_out
        info["ball_lodged"] = lodged = self.world.ball_lodged
        info["robot_out"] = robot_out = self.world.robot_out
        terminated = bool(scored or ball_out or lodged or robot_out)
        truncated = bool(not terminated and self.steps >= self.config.max_steps)
        reward = 1.0 if scored else 0.0
        return obs, reward, terminated, truncated, info

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        from fuzzy_irl_ros.envs.soccer_render import render_world

        return render_world(self.world, agent_path=self.path)

    def close(self):
        pass

"""The compiled physics loop: chipmunk's C API called from numba, and spaces built through it.

pymunk is a cffi binding of chipmunk. Stepping a world from Python costs a cffi call per body read and write, so
the per-physics-step loop of a control period (the robot's traction, the ball's rolling friction,
``cpSpaceStep``) runs as one compiled function, :func:`traction_control_step`, that calls the chipmunk functions
pymunk calls, with the same arguments in the same order, and makes the floating-point operations of
``SoccerWorld._run_python`` (its specification) in the same order (``min``/``max`` as :func:`py_clamp`,
``math.hypot`` as ``hypot.py_hypot``): trajectories are bit-identical to that loop's
(``test/envs/soccer/test_soccer_chipmunk.py``). :class:`RawSpace` builds a world's space by the same direct calls,
for compiled rollouts that need only the pointers.
"""

from __future__ import annotations

import math
import platform
from collections.abc import Sequence
from typing import Optional

import pymunk
from llvmlite import binding as _llvm_binding
from llvmlite import ir as _ir
from numba import njit, types
from numba.core import cgutils
from numba.extending import intrinsic
from pymunk._chipmunk_cffi import ffi as _cp_ffi
from pymunk._chipmunk_cffi import lib as _cp_lib

from .config import SoccerConfig
from .geometry import WALL_RADIUS, wall_segments
from .hypot import py_hypot
from .observation import observe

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
def cp_space_step(typingctx, space, dt):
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


@njit(cache=True, inline="always")
def py_clamp(x, lo, hi):
    """``min(max(x, lo), hi)`` with the builtins' semantics (a later argument replaces the current one
    only if strictly greater / smaller), so signed zeros come out as they do in Python."""
    if lo > x:
        x = lo
    if hi < x:
        x = hi
    return x


@njit(cache=True)
def traction_control_step(space, robot, ball, substeps, dt, v_cmd, w_cmd, dv_max, dw_max, dlat_max,
                          decay, ball_dv):
    """One control period: ``substeps`` × (robot traction, ball rolling friction, ``cpSpaceStep(dt)``).

    ``space``, ``robot`` and ``ball`` are the cpSpace* / cpBody* of the world as 64-bit integers.
    Specification: exactly ``SoccerWorld._run_python`` -- the same chipmunk calls with the same
    arguments in the same order, and the same floating-point operations in the same order
    (``min``/``max`` as :func:`py_clamp`, ``math.hypot`` as ``hypot.py_hypot``).
    """
    for _ in range(substeps):
        # --- robot traction model
        th = _cp_body_get_angle(robot)
        ch, sh = math.cos(th), math.sin(th)
        vx, vy = _cp_body_get_velocity(robot)
        v_fwd = vx * ch + vy * sh
        v_lat = -vx * sh + vy * ch
        v_fwd += py_clamp(v_cmd - v_fwd, -dv_max, dv_max)
        v_lat -= py_clamp(v_lat, -dlat_max, dlat_max)
        _cp_body_set_velocity(robot, v_fwd * ch - v_lat * sh, v_fwd * sh + v_lat * ch)
        w = _cp_body_get_angular_velocity(robot)
        _cp_body_set_angular_velocity(robot, w + py_clamp(w_cmd - w, -dw_max, dw_max))
        # --- ball rolling friction
        bvx, bvy = _cp_body_get_velocity(ball)
        speed = py_hypot(bvx, bvy)
        if speed > 0.0:
            new = speed * decay - ball_dv
            if 0.0 > new:  # max(new, 0.0)
                new = 0.0
            k = new / speed
            _cp_body_set_velocity(ball, bvx * k, bvy * k)
            _cp_body_set_angular_velocity(ball, _cp_body_get_angular_velocity(ball) * decay)
        cp_space_step(space, dt)


@njit(cache=True)
def body_poses(robot, ball):
    """(x, y, θ, ball x, ball y) of the cpBody* ``robot`` and ``ball`` (64-bit integers) in one compiled call: what
    pymunk's ``robot.position``, ``robot.angle`` and ``ball.position`` return (θ not wrapped)."""
    x, y = _cp_body_get_position(robot)
    bx, by = _cp_body_get_position(ball)
    return x, y, _cp_body_get_angle(robot), bx, by


@njit(cache=True)
def observe_bodies(robot, ball, params):
    """``observation.observe`` of the cpBody* ``robot`` and ``ball``, read in the same call (:func:`body_poses`)."""
    x, y, th, bx, by = body_poses(robot, ball)
    return observe(x, y, th, bx, by, params)


@njit(cache=True)
def traction_control_step_observe(space, robot, ball, substeps, dt, v_cmd, w_cmd, dv_max, dw_max, dlat_max,
                                  decay, ball_dv, params):
    """:func:`traction_control_step`, then :func:`observe_bodies`: one control period and its observation in one
    compiled call."""
    traction_control_step(space, robot, ball, substeps, dt, v_cmd, w_cmd, dv_max, dw_max, dlat_max, decay, ball_dv)
    return observe_bodies(robot, ball, params)


@njit(cache=True)
def _cp_probe(body, vx, vy, w):
    """Round trip through the compiled chipmunk bindings, for :func:`compiled_loop_available`."""
    gx, gy = _cp_body_get_velocity(body)
    _cp_body_set_velocity(body, vy, vx)
    gw = _cp_body_get_angular_velocity(body)
    _cp_body_set_angular_velocity(body, -w)
    px, py, th, _, _ = body_poses(body, body)
    return gx, gy, gw, _cp_body_get_angle(body), px, py, th


_COMPILED_OK: Optional[bool] = None


def compiled_loop_available() -> bool:
    """Whether :func:`traction_control_step` can run here: a supported ABI and a round trip of
    values through the compiled chipmunk getters/setters that reads back exactly what pymunk sees
    (checked once per process)."""
    global _COMPILED_OK
    if _COMPILED_OK is None:
        ok = _CP_ABI_OK
        if ok:
            b = pymunk.Body(1.0, 1.0)
            b.velocity, b.angular_velocity, b.angle, b.position = (0.125, -3.5), 7.25, -1.5, (0.75, -2.5)
            got = _cp_probe(cp_pointer(b._body), 0.125, -3.5, 7.25)
            ok = (got == (0.125, -3.5, 7.25, -1.5, 0.75, -2.5, -1.5) and tuple(b.velocity) == (-3.5, 0.125)
                  and b.angular_velocity == -7.25)
        _COMPILED_OK = bool(ok)
    return _COMPILED_OK


def cp_pointer(cdata) -> int:
    """The address of a cffi pointer (a pymunk object's ``_space`` / ``_body``) as an integer for compiled code."""
    return int(_cp_ffi.cast("intptr_t", cdata))


class RawSpace:
    """A world's chipmunk space built by direct calls of chipmunk's C API (pymunk's cffi library), without pymunk's
    Python objects, which cost most of ``SoccerWorld.reset``: for compiled code that needs only the pointers (the
    compiled greedy rollouts of ``tasks.soccer.worlds.PymunkWorlds``).

    :meth:`build` makes exactly the chipmunk calls, with the same arguments in the same order, of
    ``SoccerWorld._build_space`` followed by ``SoccerWorld.reset`` (pymunk's user-data handles aside, which chipmunk
    never reads), so a rollout in it is the same as in the pymunk world
    (``test/tasks/soccer/test_soccer_rollouts.py``). One space at a time: :meth:`build` frees the previous one,
    :meth:`free` the last.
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
        return cp_pointer(space), cp_pointer(robot), cp_pointer(ball)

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

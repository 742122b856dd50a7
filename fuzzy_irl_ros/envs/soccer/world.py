"""The soccer world: a pymunk field with a differential-drive robot and a ball (:class:`SoccerWorld`)."""

from __future__ import annotations

import math
from typing import Optional, Sequence

import numpy as np
import pymunk

from .actions import BACKWARD, FORWARD, ROTATE_CCW, ROTATE_CW
from .chipmunk import (compiled_loop_available, cp_pointer, observe_bodies, traction_control_step,
                       traction_control_step_observe)
from .config import SoccerConfig
from .geometry import TWO_PI, WALL_RADIUS, relative_ball_from, wall_segments, wrap_angle
from .observation import observation_params, observe
from .rules import (TERMINAL_REASONS, ball_in_goal, ball_lodged_at, ball_out_at, field_lines, robot_out_at,
                    terminal_code)


class SoccerWorld:
    """pymunk field + differential-drive robot + ball (the package docstring describes the physics)."""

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
        self._compiled = compiled_loop_available()
        self._cp_objects: tuple = ()  # (space, robot, ball) whose C pointers are in _cp_pointers
        self._cp_pointers: tuple = ()
        self._derived_for = None  # the config object _lines and _twists were derived from
        self.steps = 0  # control steps since reset
        self.reset()

    # ---------------------------------------------------------------- build
    def _build_space(self) -> None:
        """The pymunk space: thick walls (``geometry.wall_segments``), the robot's box and the ball. Its chipmunk calls
        are those of ``chipmunk.RawSpace``, in the same order."""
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
        """Values that follow from the config: the terminal tests' field lines and each discrete action's twist.
        Re-derived when the config object is replaced (``world.config = dataclasses.replace(...)``, as the simulator
        node does); like the traction constants of ``__init__``, not when a config is mutated in place."""
        c = self.config
        self._lines = field_lines(c)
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
            traction_control_step(sp, rb, bb, *self.traction_args(), v_cmd, w_cmd, *self.traction_limits())
            return None
        return traction_control_step_observe(sp, rb, bb, *self.traction_args(), v_cmd, w_cmd, *self.traction_limits(),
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
        """(substeps, dt): the control period's arguments of ``chipmunk.traction_control_step`` before the command."""
        return self.config.substeps, self.config.dt

    def traction_limits(self) -> tuple:
        """(dv_max, dω_max, dlat_max, ball decay, ball dv): its arguments after the command."""
        return self._dv_max, self._dw_max, self._dlat_max, self._ball_decay, self._ball_dv

    def discrete_twists(self) -> np.ndarray:
        """The (linear, angular) command of each discrete action 0..3 (:meth:`step_discrete`), as a (4, 2) array."""
        return np.array([self._discrete_twist(a) for a in range(4)], dtype=np.float64)

    def _run_python(self, v_cmd: float, w_cmd: float) -> None:
        """The pure-Python physics loop: the specification of ``chipmunk.traction_control_step``."""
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
        (``chipmunk.body_poses``, ``chipmunk.traction_control_step``); valid until the next reset."""
        space, robot, ball = self.space, self.robot, self.ball
        objs = self._cp_objects
        if len(objs) != 3 or objs[0] is not space or objs[1] is not robot or objs[2] is not ball:
            self._cp_objects = (space, robot, ball)
            self._cp_pointers = (cp_pointer(space._space), cp_pointer(robot._body), cp_pointer(ball._body))
        return self._cp_pointers

    def lines(self) -> tuple:
        """The ``lines`` argument of ``rules.terminal_code`` for this world's config (``rules.field_lines``)."""
        if self._derived_for is not self.config:
            self._derive()
        return self._lines

    def observation_params(self, ball_start: Sequence[float]) -> np.ndarray:
        """The ``params`` of :meth:`observe` for an episode whose ball started at ``ball_start``
        (``observation.observation_params``: the touch is measured from there, β from the field goal's centre)."""
        return observation_params(ball_start, self.config.goal_center, self.lines())

    def observe(self, params: np.ndarray) -> tuple:
        """The observation of the current state (``observation.observe``: robot pose, ball position, α, d, β, the
        touch since the episode's start and the terminal code) in one compiled call; ``params`` from
        :meth:`observation_params`."""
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

    def relative_ball(self) -> tuple:
        """(angle ∈ [0, 2π) from heading to ball direction, distance in m)."""
        return relative_ball_from(self.robot_pose, self.ball_position)

    @property
    def goal_scored(self) -> bool:
        """Ball completely over the goal line inside the mouth (``rules.ball_in_goal``)."""
        return ball_in_goal(tuple(self.ball.position), self.config)

    @property
    def ball_out(self) -> bool:
        """Ball centre more than a ball radius beyond the inner wall faces
        (field or goal box) -- a tunnelling guard, never expected (``rules.ball_out_at``)."""
        c = self.config
        bx, by = self.ball.position
        return bool(ball_out_at(bx, by, c.field_length, c.field_width, c.goal_width, c.goal_depth, c.ball_radius))

    @property
    def robot_out(self) -> bool:
        """Robot centre outside the field and goal box (tunnelling guard; ``rules.robot_out_at``)."""
        c = self.config
        x, y = self.robot.position
        return bool(robot_out_at(x, y, c.field_length, c.field_width, c.goal_width, c.goal_depth))

    @property
    def ball_lodged(self) -> bool:
        """Ball stuck in a field corner (within ``corner_margin`` of both a side
        wall and an end wall); a pushing robot cannot get behind it (``rules.ball_lodged_at``)."""
        c = self.config
        bx, by = self.ball.position
        return bool(ball_lodged_at(bx, by, c.field_length, c.field_width, c.ball_radius, c.corner_margin))

    @property
    def terminal_reason(self) -> Optional[str]:
        """Why the episode is over (one of TERMINAL_REASONS), or None: goal, ball out, ball lodged, robot out
        (``rules.terminal_code``)."""
        x, y = self.robot.position
        bx, by = self.ball.position
        code = terminal_code(x, y, bx, by, self.lines())
        return TERMINAL_REASONS[code - 1] if code else None

    def state(self) -> dict:
        return {
            "robot_pose": self.robot_pose,
            "ball_position": self.ball_position,
            "ball_velocity": self.ball_velocity,
        }

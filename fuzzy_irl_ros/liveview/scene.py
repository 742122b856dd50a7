"""The soccer scene as Foxglove SceneUpdate and FrameTransforms messages, from poses and the field's config.

Frames: everything lives in the fixed frame ``field`` (the simulator's frame: x along the field towards
the goal, z up, the centre spot at the origin), except the robot's body, drawn in the frame ``robot``
that a FrameTransform field → robot places at the robot's pose each frame (so the 3D panel can follow it).

Entities (ids; each update replaces the entities it names, the others stay):

=====================  ==========================================================================
``field``              the pitch (a thin green box), its walls with the goal mouth open, the centre line
``goal``               the goal box behind the +x wall (lines and a translucent floor)
``robot``              the robot's body (a cube of ``robot_size``) and its heading (an arrow), frame robot
``ball``               the ball (a sphere of ``ball_radius``)
``caption``            one line of text above the field: run, phase, iteration, episode, last event
``starts``             the task's demonstration starts: an arrow per robot start, a dot per ball start
``expert``             the first demonstration's robot and ball paths
``rollout/<k>``        learner k's first greedy rollout of the latest iteration: robot and ball paths,
                       and a translucent robot and ball replaying it in a loop at the control period
=====================  ==========================================================================

The builder holds no state but the config; the server decides what to send when (:mod:`.server`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
from foxglove.messages import (
    ArrowPrimitive,
    Color,
    CubePrimitive,
    CylinderPrimitive,
    FrameTransform,
    FrameTransforms,
    LinePrimitive,
    LinePrimitiveLineType,
    Point3,
    Pose,
    Quaternion,
    SceneEntity,
    SceneEntityDeletion,
    SceneEntityDeletionType,
    SceneUpdate,
    SpherePrimitive,
    TextPrimitive,
    Timestamp,
    Vector3,
)

from ..envs.soccer import SoccerConfig
from .channels import FIELD_FRAME, ROBOT_FRAME

__all__ = ["Rollout", "SceneBuilder", "COLORS", "timestamp", "quaternion_z", "caption_text"]

#: (r, g, b, a) of every entity, shared with the picture (:mod:`.render` reads them from the messages)
COLORS = {
    "pitch": (0.13, 0.42, 0.20, 1.0),
    "lines": (1.0, 1.0, 1.0, 1.0),
    "goal": (1.0, 0.85, 0.0, 1.0),
    "goal_floor": (1.0, 0.85, 0.0, 0.25),
    "robot": (0.10, 0.40, 1.0, 1.0),
    "heading": (1.0, 1.0, 1.0, 1.0),
    "ball": (1.0, 0.50, 0.0, 1.0),
    "caption": (1.0, 1.0, 1.0, 1.0),
    "start_robot": (0.55, 1.0, 0.55, 1.0),
    "start_ball": (1.0, 1.0, 1.0, 0.9),
    "expert_robot": (0.30, 0.90, 0.30, 1.0),
    "expert_ball": (0.85, 0.55, 0.20, 1.0),
    "rollout_robot": (0.0, 0.90, 1.0, 1.0),
    "rollout_ball": (1.0, 0.70, 0.35, 1.0),
    "ghost_robot": (0.0, 0.90, 1.0, 0.45),
    "ghost_ball": (1.0, 0.50, 0.0, 0.55),
}
ROBOT_HEIGHT = 0.08  # m (drawn; the simulator's world is 2-D)
PATH_Z = 0.006  # paths float just above the pitch
LINE_THICKNESS = 0.015  # m


class Rollout(NamedTuple):
    """A path to draw: the robot's (k, 2) and the ball's (k, 2) positions, one row per control step."""

    name: str  # learner node name, or "expert"
    iteration: int
    robot_xy: np.ndarray
    ball_xy: np.ndarray


def caption_text(status: dict | None, episode: int | None = None, event: str = "") -> str:
    """The caption's line: phase, run id (8 digits), iteration, the last ‖Δμ‖; the episode and its last event."""
    parts = []
    if status is not None:
        run = status.get("run_id") or "-"
        parts.append(f"{status.get('phase', '?')} · run {run[:8]} · iteration {status.get('iteration', 0)}")
        d = status.get("delta_mu_norm")
        if isinstance(d, float) and math.isfinite(d):
            parts.append(f"‖Δμ‖ {d:.4f}")
    if episode is not None:
        parts.append(f"episode {episode}" + (f" ({event})" if event else ""))
    return " · ".join(parts)


def timestamp(ns: int) -> Timestamp:
    sec, nsec = divmod(int(ns), 1_000_000_000)
    return Timestamp(sec, nsec)


def quaternion_z(yaw: float) -> Quaternion:
    return Quaternion(x=0.0, y=0.0, z=math.sin(yaw / 2.0), w=math.cos(yaw / 2.0))


def _color(name: str) -> Color:
    r, g, b, a = COLORS[name]
    return Color(r=r, g=g, b=b, a=a)


def _pose(x: float = 0.0, y: float = 0.0, z: float = 0.0, yaw: float = 0.0) -> Pose:
    return Pose(position=Vector3(x=float(x), y=float(y), z=float(z)), orientation=quaternion_z(yaw))


def _line(points, color: str, kind=LinePrimitiveLineType.LineStrip, thickness: float = LINE_THICKNESS,
          z: float = PATH_Z) -> LinePrimitive:
    return LinePrimitive(type=kind, pose=_pose(), thickness=thickness, scale_invariant=False,
                         points=[Point3(x=float(x), y=float(y), z=z) for x, y in points], color=_color(color))


def _as_xy(values) -> np.ndarray:
    a = np.asarray(values, dtype=np.float64).reshape(-1)
    a = a[: a.size - a.size % 2].reshape(-1, 2)
    return a[np.isfinite(a).all(axis=1)]


class SceneBuilder:
    """Messages of the scene for one field config (see the module docstring)."""

    def __init__(self, config: SoccerConfig):
        self.config = config

    # ------------------------------------------------------------------ the field (sent now and then)
    def field(self, stamp_ns: int) -> SceneUpdate:
        c = self.config
        hl, hw, gw, gd = c.field_length / 2, c.field_width / 2, c.goal_width / 2, c.goal_depth
        ts = timestamp(stamp_ns)
        walls = []
        for seg in (((-hl, -hw), (hl, -hw)), ((hl, -hw), (hl, -gw)), ((hl, gw), (hl, hw)), ((hl, hw), (-hl, hw)),
                    ((-hl, hw), (-hl, -hw)), ((0.0, -hw), (0.0, hw))):
            walls += seg
        pitch = SceneEntity(
            timestamp=ts, frame_id=FIELD_FRAME, id="field",
            cubes=[CubePrimitive(pose=_pose(z=-0.005), size=Vector3(x=c.field_length, y=c.field_width, z=0.01),
                                 color=_color("pitch"))],
            lines=[_line(walls, "lines", LinePrimitiveLineType.LineList, z=0.002)])
        goal = SceneEntity(
            timestamp=ts, frame_id=FIELD_FRAME, id="goal",
            cubes=[CubePrimitive(pose=_pose(hl + gd / 2, 0.0, -0.004), size=Vector3(x=gd, y=2 * gw, z=0.008),
                                 color=_color("goal_floor"))],
            lines=[_line([(hl, -gw), (hl + gd, -gw), (hl + gd, gw), (hl, gw)], "goal", thickness=0.02, z=0.002)])
        return SceneUpdate(entities=[pitch, goal])

    # ------------------------------------------------------------------ robot and ball (every frame)
    def bodies(self, stamp_ns: int, robot: tuple | None, ball: tuple | None, caption: str = "") -> SceneUpdate:
        c = self.config
        ts = timestamp(stamp_ns)
        entities = []
        if robot is not None:
            entities.append(SceneEntity(
                timestamp=ts, frame_id=ROBOT_FRAME, id="robot", frame_locked=True,
                cubes=[CubePrimitive(pose=_pose(z=ROBOT_HEIGHT / 2),
                                     size=Vector3(x=c.robot_size, y=c.robot_size, z=ROBOT_HEIGHT),
                                     color=_color("robot"))],
                arrows=[ArrowPrimitive(pose=_pose(z=ROBOT_HEIGHT + 0.01), shaft_length=0.11, shaft_diameter=0.02,
                                       head_length=0.05, head_diameter=0.045, color=_color("heading"))]))
        if ball is not None:
            d = 2 * c.ball_radius
            entities.append(SceneEntity(
                timestamp=ts, frame_id=FIELD_FRAME, id="ball",
                spheres=[SpherePrimitive(pose=_pose(ball[0], ball[1], c.ball_radius), size=Vector3(x=d, y=d, z=d),
                                         color=_color("ball"))]))
        if caption:
            entities.append(self._caption(ts, caption))
        return SceneUpdate(entities=entities)

    def _caption(self, ts: Timestamp, text: str) -> SceneEntity:
        c = self.config
        return SceneEntity(
            timestamp=ts, frame_id=FIELD_FRAME, id="caption",
            texts=[TextPrimitive(pose=_pose(0.0, c.field_width / 2 + 0.12, 0.05), billboard=True, font_size=14.0,
                                 scale_invariant=True, color=_color("caption"), text=text)])

    def transforms(self, stamp_ns: int, robot: tuple) -> FrameTransforms:
        x, y, yaw = robot
        return FrameTransforms(transforms=[FrameTransform(
            timestamp=timestamp(stamp_ns), parent_frame_id=FIELD_FRAME, child_frame_id=ROBOT_FRAME,
            translation=Vector3(x=float(x), y=float(y), z=0.0), rotation=quaternion_z(float(yaw)))])

    # ------------------------------------------------------------------ the run (when it changes)
    def starts(self, stamp_ns: int, robot_starts: Sequence[tuple], ball_starts: Sequence[tuple]) -> SceneUpdate:
        ts = timestamp(stamp_ns)
        arrows = [ArrowPrimitive(pose=_pose(x, y, 0.02, th), shaft_length=0.09, shaft_diameter=0.012,
                                 head_length=0.04, head_diameter=0.03, color=_color("start_robot"))
                  for x, y, th in robot_starts]
        d = 2 * self.config.ball_radius
        dots = [SpherePrimitive(pose=_pose(x, y, d / 2), size=Vector3(x=d, y=d, z=d), color=_color("start_ball"))
                for x, y in ball_starts]
        return SceneUpdate(entities=[SceneEntity(timestamp=ts, frame_id=FIELD_FRAME, id="starts", arrows=arrows,
                                                 spheres=dots)])

    def paths(self, stamp_ns: int, rollouts: Sequence[Rollout], expert: Rollout | None,
              stale_ids: Sequence[str] = ()) -> SceneUpdate:
        """The expert's and the learners' paths (entity ``expert`` and ``rollout/<k>``, k in rollout order);
        ``stale_ids``: rollout entities of an earlier update that no longer exist (deleted)."""
        ts = timestamp(stamp_ns)
        entities = []
        if expert is not None:
            entities.append(SceneEntity(timestamp=ts, frame_id=FIELD_FRAME, id="expert",
                                        lines=self._path_lines(expert, "expert_robot", "expert_ball", 0.01)))
        for k, r in enumerate(rollouts):
            entities.append(SceneEntity(timestamp=ts, frame_id=FIELD_FRAME, id=f"rollout/{k}",
                                        lines=self._path_lines(r, "rollout_robot", "rollout_ball", LINE_THICKNESS)))
        deletions = [SceneEntityDeletion(timestamp=ts, type=SceneEntityDeletionType.MatchingId, id=i)
                     for i in stale_ids]
        return SceneUpdate(deletions=deletions, entities=entities)

    def _path_lines(self, r: Rollout, robot_color: str, ball_color: str, thickness: float) -> list:
        lines = []
        robot, ball = _as_xy(r.robot_xy), _as_xy(r.ball_xy)
        if len(robot) >= 2:
            lines.append(_line(robot, robot_color, thickness=thickness))
        if len(ball) >= 2:
            lines.append(_line(ball, ball_color, thickness=thickness * 0.7, z=PATH_Z + 0.002))
        return lines

    def ghosts(self, stamp_ns: int, rollouts: Sequence[Rollout], step: int) -> SceneUpdate:
        """Translucent robot and ball of every rollout at control step ``step`` (modulo its length): the rollouts
        replayed in a loop (entity ``rollout/<k>/ghost``)."""
        c = self.config
        ts = timestamp(stamp_ns)
        entities = []
        d = 2 * c.ball_radius
        for k, r in enumerate(rollouts):
            robot, ball = _as_xy(r.robot_xy), _as_xy(r.ball_xy)
            n = min(len(robot), len(ball)) if len(ball) else len(robot)
            if n == 0:
                continue
            i = step % n
            rx, ry = robot[i]
            cyl = CylinderPrimitive(pose=_pose(rx, ry, ROBOT_HEIGHT / 2),
                                    size=Vector3(x=c.robot_size, y=c.robot_size, z=ROBOT_HEIGHT),
                                    bottom_scale=1.0, top_scale=1.0, color=_color("ghost_robot"))
            spheres = []
            if len(ball):
                bx, by = ball[i]
                spheres.append(SpherePrimitive(pose=_pose(bx, by, c.ball_radius), size=Vector3(x=d, y=d, z=d),
                                               color=_color("ghost_ball")))
            entities.append(SceneEntity(timestamp=ts, frame_id=FIELD_FRAME, id=f"rollout/{k}/ghost",
                                        cylinders=[cyl], spheres=spheres))
        return SceneUpdate(entities=entities)


"""RGB drawing of the soccer world with Pillow, and GIF/PNG writing.

World frame: metres, +x right, +y up.  Image frame: pixels, +y down.  The
field (plus the goal box and a margin) is scaled by ``px_per_m``.
"""

from __future__ import annotations

import math
import os
from typing import Optional, Sequence

import numpy as np
from PIL import Image, ImageDraw

FIELD_GREEN = (30, 110, 45)
LINE_WHITE = (235, 235, 235)
WALL_GREY = (70, 70, 70)
GOAL_YELLOW = (230, 200, 40)
ROBOT_BLUE = (40, 80, 200)
HEADING_WHITE = (255, 255, 255)
BALL_ORANGE = (255, 140, 0)
AGENT_PATH = (0, 220, 255)
EXPERT_PATH = (255, 60, 60)


class _View:
    def __init__(self, config, px_per_m: float, margin: float):
        self.c = config
        self.s = float(px_per_m)
        self.hl = config.field_length / 2
        self.hw = config.field_width / 2
        self.x0 = -self.hl - margin
        self.y1 = self.hw + margin
        self.width = int(math.ceil((config.field_length + config.goal_depth + 2 * margin) * self.s))
        self.height = int(math.ceil((config.field_width + 2 * margin) * self.s))

    def p(self, x: float, y: float) -> tuple:
        return ((x - self.x0) * self.s, (self.y1 - y) * self.s)


def render_world(
    world,
    agent_path: Optional[Sequence[Sequence[float]]] = None,
    expert_path: Optional[Sequence[Sequence[float]]] = None,
    px_per_m: float = 200.0,
    margin: float = 0.06,
) -> np.ndarray:
    """Draw a :class:`SoccerWorld` (duck-typed: ``config``, ``robot_pose``,
    ``ball_position``) and return an ``H×W×3 uint8`` array."""
    return render_state(
        world.config, world.robot_pose, world.ball_position, agent_path, expert_path, px_per_m, margin
    )


def render_state(
    config,
    robot_pose: Sequence[float],
    ball_xy: Sequence[float],
    agent_path=None,
    expert_path=None,
    px_per_m: float = 200.0,
    margin: float = 0.06,
) -> np.ndarray:
    """Draw the field, goal, robot (with heading line), ball and optional
    agent (cyan) / expert (red) path polylines of (x, y) points."""
    c = config
    v = _View(c, px_per_m, margin)
    img = Image.new("RGB", (v.width, v.height), WALL_GREY)
    d = ImageDraw.Draw(img)
    hl, hw, gw, gd = v.hl, v.hw, c.goal_width / 2, c.goal_depth
    # field and goal box
    d.rectangle([v.p(-hl, hw), v.p(hl, -hw)], fill=FIELD_GREEN)
    d.rectangle([v.p(hl, gw), v.p(hl + gd, -gw)], fill=(60, 60, 20))
    lw = max(1, int(round(0.01 * v.s)))
    d.rectangle([v.p(-hl, hw), v.p(hl, -hw)], outline=LINE_WHITE, width=lw)
    d.line([v.p(0, hw), v.p(0, -hw)], fill=LINE_WHITE, width=lw)
    r = 0.2 * v.s
    cx, cy = v.p(0, 0)
    d.ellipse([cx - r, cy - r, cx + r, cy + r], outline=LINE_WHITE, width=lw)
    d.line([v.p(hl, gw), v.p(hl + gd, gw), v.p(hl + gd, -gw), v.p(hl, -gw)], fill=GOAL_YELLOW, width=2 * lw)
    d.line([v.p(hl, gw), v.p(hl, -gw)], fill=GOAL_YELLOW, width=lw)
    # paths
    for path, colour in ((expert_path, EXPERT_PATH), (agent_path, AGENT_PATH)):
        if path is not None and len(path) >= 2:
            d.line([v.p(float(q[0]), float(q[1])) for q in path], fill=colour, width=lw, joint="curve")
    # robot: rotated square + heading line
    x, y, th = (float(q) for q in robot_pose)
    h = c.robot_size / 2
    ch, sh = math.cos(th), math.sin(th)
    corners = [(x + ch * ax - sh * ay, y + sh * ax + ch * ay) for ax, ay in ((h, h), (-h, h), (-h, -h), (h, -h))]
    d.polygon([v.p(*q) for q in corners], fill=ROBOT_BLUE, outline=HEADING_WHITE)
    d.line([v.p(x, y), v.p(x + ch * h, y + sh * h)], fill=HEADING_WHITE, width=2 * lw)
    # ball
    bx, by = v.p(float(ball_xy[0]), float(ball_xy[1]))
    br = max(2.0, c.ball_radius * v.s)
    d.ellipse([bx - br, by - br, bx + br, by + br], fill=BALL_ORANGE)
    return np.asarray(img, dtype=np.uint8).copy()


def save_png(frame: np.ndarray, path: str) -> str:
    """Write one H×W×3 uint8 frame as PNG; returns the path."""
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    Image.fromarray(np.asarray(frame, dtype=np.uint8)).save(path, format="PNG")
    return path


def save_gif(frames: Sequence[np.ndarray], path: str, fps: float = 10.0, loop: int = 0) -> str:
    """Write frames as an animated GIF; returns the path."""
    frames = list(frames)
    if not frames:
        raise ValueError(f"save_gif({path!r}): no frames")
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    imgs = [Image.fromarray(np.asarray(f, dtype=np.uint8)) for f in frames]
    imgs[0].save(
        path,
        format="GIF",
        save_all=True,
        append_images=imgs[1:],
        duration=max(1, int(round(1000.0 / fps))),
        loop=loop,
    )
    return path

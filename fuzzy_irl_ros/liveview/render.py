"""A picture of what the live view shows, drawn from the messages it sends.

    python -m fuzzy_irl_ros.liveview.render --summary runs/live_view/summary.json --out docs/live_view.png

The input is a run's ``summary.json`` (written by ``fuzzy-irl demo``: ω and its grid, the learner's first
greedy rollout of the last iteration, the first demonstration, ‖Δμ‖ and the dissimilarity per iteration).
From it the live view's own builders make the messages a client receives — the field, the paths, the
robot and the ball at the rollout's start, the replaying ghosts at ``--step``, the caption, the field → robot
transform (:mod:`.scene`), and ω's image (:mod:`.omega`) — each is encoded and decoded as a Foxglove client
decodes it (:func:`.wire.decode`), and the decoded primitives are drawn with matplotlib: the 3D panel seen
from above, the Image panel, and the Plot panel (‖Δμ‖ and the dissimilarity against the iteration).
"""

from __future__ import annotations

import argparse
import base64
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

from ..envs.soccer import SoccerConfig
from . import channels as ch
from .omega import grid_of_layout, omega_image
from .scene import Rollout, SceneBuilder, caption_text
from .wire import decode

__all__ = ["scene_messages", "render"]


def _num(d: dict, key: str, default: float = 0.0) -> float:
    return float(d.get(key, default))  # a decoded message leaves fields at their default out


def _xy(d: dict) -> tuple[float, float]:
    return _num(d, "x"), _num(d, "y")


def _yaw(q: dict) -> float:
    return 2.0 * math.atan2(_num(q, "z"), _num(q, "w", 0.0))


def _rgba(c: dict) -> tuple:
    return (_num(c, "r"), _num(c, "g"), _num(c, "b"), _num(c, "a"))


def _heading(path: np.ndarray) -> float:
    for a, b in zip(path, path[1:]):
        if np.hypot(*(b - a)) > 1e-4:
            return math.atan2(b[1] - a[1], b[0] - a[0])
    return 0.0


def scene_messages(summary: dict, config: SoccerConfig, step: int | None = None) -> dict:
    """The messages a client subscribed to the live view would hold for this run, decoded: ``scene`` (a list
    of SceneUpdates), ``tf`` (FrameTransforms), ``omega_image`` (RawImage) and ``iterations`` (the JSON records)."""
    b = SceneBuilder(config)
    ns = time.time_ns()
    learner = np.asarray(summary.get("learner_xy") or [], dtype=np.float64).reshape(-1, 2)
    learner_ball = np.asarray(summary.get("learner_ball_xy") or [], dtype=np.float64).reshape(-1, 2)
    rollouts = [Rollout("learner", int(summary.get("iterations", 0)), learner, learner_ball)] if len(learner) else []
    expert = None
    if summary.get("expert_xy"):
        expert = Rollout("expert", 0, np.asarray(summary["expert_xy"]).reshape(-1, 2),
                         np.asarray(summary.get("expert_ball_xy") or [], dtype=np.float64).reshape(-1, 2))
    start = expert.robot_xy if expert is not None else learner
    robot = (float(start[0][0]), float(start[0][1]), _heading(start)) if len(start) else None
    ball_path = expert.ball_xy if expert is not None else learner_ball
    ball = (float(ball_path[0][0]), float(ball_path[0][1])) if len(ball_path) else None
    history = summary.get("history") or []
    last = history[-1] if history else {}
    status = {"run_id": summary.get("run_id") or "", "phase": summary.get("phase") or "", "iteration":
              int(summary.get("iterations", 0)), "delta_mu_norm": last.get("delta_mu_norm")}
    if step is None:
        step = int(0.4 * len(learner))
    updates = [b.field(ns), b.paths(ns, rollouts, expert), b.bodies(ns, robot, ball, caption_text(status)),
               b.ghosts(ns, rollouts, step)]
    out = {"scene": [decode(u) for u in updates], "tf": decode(b.transforms(ns, robot)) if robot else None,
           "iterations": history, "omega_image": None}
    if summary.get("omega") and summary.get("grid_shape"):
        shape = [int(k) for k in summary["grid_shape"]]
        names = summary.get("dimension_names") or [f"dim{i}" for i in range(len(shape))]
        strides = [int(np.prod(shape[i:])) for i in range(len(shape))]
        grid = grid_of_layout(list(zip(names, shape, strides)), summary["omega"])
        img = omega_image(grid)
        from foxglove.messages import RawImage

        out["omega_image"] = decode(RawImage(width=img.width, height=img.height, encoding="rgb8", step=3 * img.width,
                                             data=img.rgb))
        out["omega_key"] = (names, shape, img.vmax, img.columns)
    return out


def _draw_scene(ax, messages: dict) -> None:
    from matplotlib import patches, transforms

    tf = messages["tf"]["transforms"][0] if messages.get("tf") else None
    frames = {ch.FIELD_FRAME: (0.0, 0.0, 0.0)}
    if tf is not None:
        tx, ty = _xy(tf.get("translation", {}))
        frames[tf["child_frame_id"]] = (tx, ty, _yaw(tf.get("rotation", {})))
    scale = ax.get_window_extent().width * 72.0 / ax.figure.dpi / np.ptp(ax.get_xlim())  # points per metre

    def place(entity, pose):
        fx, fy, fyaw = frames.get(entity.get("frame_id", ""), (0.0, 0.0, 0.0))
        p = pose.get("position", {})
        px, py = _xy(p)
        c, s = math.cos(fyaw), math.sin(fyaw)
        return fx + c * px - s * py, fy + s * px + c * py, fyaw + _yaw(pose.get("orientation", {"w": 1.0})), \
            _num(p, "z")

    for update in messages["scene"]:
        for e in update.get("entities", []):
            for cube in e.get("cubes", []):
                x, y, yaw, z = place(e, cube.get("pose", {}))
                sx, sy = _num(cube["size"], "x"), _num(cube["size"], "y")
                r = patches.Rectangle((x - sx / 2, y - sy / 2), sx, sy, color=_rgba(cube["color"]), zorder=2 + z * 10)
                r.set_transform(transforms.Affine2D().rotate_around(x, y, yaw) + ax.transData)
                ax.add_patch(r)
            for line in e.get("lines", []):
                pts = np.array([_xy(p) for p in line.get("points", [])])
                if not len(pts):
                    continue
                kind = line.get("type", "LINE_STRIP")
                segs = pts.reshape(-1, 2, 2) if kind == "LINE_LIST" else [np.vstack([pts, pts[:1]]) if kind ==
                                                                          "LINE_LOOP" else pts]
                for seg in segs:
                    ax.plot(seg[:, 0], seg[:, 1], color=_rgba(line["color"]), lw=_num(line, "thickness") * scale,
                            solid_capstyle="round", zorder=3)
            for key in ("spheres", "cylinders"):
                for prim in e.get(key, []):
                    x, y, _, z = place(e, prim.get("pose", {}))
                    ax.add_patch(patches.Circle((x, y), _num(prim["size"], "x") / 2, color=_rgba(prim["color"]),
                                                zorder=4 + z))
            for arrow in e.get("arrows", []):
                x, y, yaw, z = place(e, arrow.get("pose", {}))
                length = _num(arrow, "shaft_length") + _num(arrow, "head_length")
                ax.add_patch(patches.FancyArrow(x, y, length * math.cos(yaw), length * math.sin(yaw),
                                                width=_num(arrow, "shaft_diameter"),
                                                head_width=_num(arrow, "head_diameter"),
                                                head_length=_num(arrow, "head_length"), length_includes_head=True,
                                                color=_rgba(arrow["color"]), zorder=5 + z))
            for text in e.get("texts", []):
                x, y, _, _ = place(e, text.get("pose", {}))
                ax.text(x, y, text.get("text", ""), color=_rgba(text["color"]), ha="center", va="bottom",
                        fontsize=0.6 * _num(text, "font_size", 12.0), zorder=6)


def render(summary: dict, out: Path, config: SoccerConfig | None = None, step: int | None = None) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    config = config or SoccerConfig()
    messages = scene_messages(summary, config, step)
    fig = plt.figure(figsize=(12.5, 6.2), dpi=110, facecolor="#1e1e24")
    grid = fig.add_gridspec(2, 2, width_ratios=[1.55, 1.0], height_ratios=[1.1, 1.0], wspace=0.12, hspace=0.32,
                            left=0.03, right=0.97, top=0.9, bottom=0.08)
    ax = fig.add_subplot(grid[:, 0], facecolor="#2b2b33")
    hl, hw = config.field_length / 2, config.field_width / 2
    ax.set_xlim(-hl - 0.1, hl + config.goal_depth + 0.1)
    ax.set_ylim(-hw - 0.1, hw + 0.3)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_title(f"3D panel, from above: {ch.SCENE} + {ch.TF} (frame {ch.FIELD_FRAME})", color="w", fontsize=10)
    _draw_scene(ax, messages)
    img_ax = fig.add_subplot(grid[0, 1])
    if messages["omega_image"] is not None:
        im = messages["omega_image"]
        rgb = np.frombuffer(base64.b64decode(im["data"]), dtype=np.uint8).reshape(int(im["height"]),
                                                                                  int(im["width"]), 3)
        img_ax.imshow(rgb, interpolation="nearest")
        names, shape, vmax, cols = messages["omega_key"]
        tiles = f", a tile per {names[2]} bin ({cols} per row)" if len(shape) > 2 else ""
        img_ax.set_title(f"Image panel: {ch.OMEGA_IMAGE}, red ω > 0, blue < 0 (±{vmax:.3g})\n"
                         f"{names[0]} → , {names[1]} ↑{tiles}", color="w", fontsize=8.5)
    img_ax.set_xticks([])
    img_ax.set_yticks([])
    plot_ax = fig.add_subplot(grid[1, 1], facecolor="#2b2b33")
    hist = messages["iterations"]
    if hist:
        it = [h["iteration"] for h in hist]
        plot_ax.plot(it, [h["delta_mu_norm"] for h in hist], color="#4e98e2", label="‖Δμ‖")
        diss = [h.get("dissimilarity") for h in hist]
        if any(d is not None and math.isfinite(d) for d in diss):
            plot_ax.plot(it, [d if d is not None else math.nan for d in diss], color="#f5774d",
                         label="dissimilarity (eq. 11)")
        plot_ax.legend(fontsize=8, facecolor="#2b2b33", labelcolor="w", edgecolor="#555")
    plot_ax.set_title(f"Plot panel: {ch.ITERATIONS}, x = iteration", color="w", fontsize=9)
    plot_ax.tick_params(colors="#ccc", labelsize=8)
    plot_ax.set_xlabel("iteration", color="#ccc", fontsize=8)
    for spine in plot_ax.spines.values():
        spine.set_color("#555")
    fig.suptitle("live_view in the Foxglove app (config/foxglove_layout.json), drawn from the messages it sends",
                 color="w", fontsize=11)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, facecolor=fig.get_facecolor())
    plt.close(fig)
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m fuzzy_irl_ros.liveview.render", description=__doc__.split("\n")[0])
    p.add_argument("--summary", required=True, help="a run's summary.json (fuzzy-irl demo writes one)")
    p.add_argument("--out", required=True, help="PNG to write")
    p.add_argument("--step", type=int, default=None, help="control step of the replayed rollout shown (default: "
                   "40 %% of it)")
    p.add_argument("--config", default=None, help="soccer world YAML (default: the packaged one)")
    args = p.parse_args(argv)
    try:
        summary = json.loads(Path(args.summary).read_text())
        config = SoccerConfig.from_yaml(args.config)
    except (OSError, ValueError, TypeError) as exc:
        print(f"error: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
    print(f"wrote {render(summary, Path(args.out), config, args.step)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

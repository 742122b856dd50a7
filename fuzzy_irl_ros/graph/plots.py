"""Plots of a demo-graph run (from its summary.json dict)."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def draw_field(ax, goal=None, length: float = 2.2, width: float = 1.8, goal_width: float = 0.5) -> None:
    """The field outline and the goal mouth (centred on ``goal``, default the default world's)."""
    import matplotlib.pyplot as plt

    gx = float(goal[0]) if goal else length / 2
    ax.add_patch(plt.Rectangle((-gx, -width / 2), 2 * gx, width, fill=False, color="k"))
    ax.plot([gx, gx], [-goal_width / 2, goal_width / 2], color="gold", lw=4, label="goal")


def plot_run(summary: dict, out: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out)
    written = []
    hist = summary.get("history") or []
    fig, ax = plt.subplots(figsize=(6, 3.5))
    if hist:
        ax.plot([h["iteration"] for h in hist], [h["delta_mu_norm"] for h in hist], "o-")
    ax.set_xlabel("IRL iteration")
    ax.set_ylabel("‖Δμ‖ = ‖μ_E − μ_i‖")
    ax.set_title(f"{summary.get('method')} ({'matched' if summary.get('matched') else 'not matched'})")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / "delta_mu.png", dpi=100)
    plt.close(fig)
    written.append(out / "delta_mu.png")

    if summary.get("omega"):
        shape = summary.get("grid_shape") or [18, 10]
        w = np.asarray(summary["omega"], dtype=float).reshape(shape)
        title = f"reward weights ω ({' × '.join(map(str, shape))})"
        if w.ndim == 3:  # goal-aware: the slice where robot, ball and goal are lined up
            w = w[:, :, 0]
            title += ", bearing bin 0"
        fig, ax = plt.subplots(figsize=(5, 6))
        lim = float(np.max(np.abs(w))) or 1.0
        im = ax.imshow(w, cmap="RdBu_r", vmin=-lim, vmax=lim, aspect="auto", origin="lower",
                       extent=(0, w.shape[1], 0, 360))
        ax.set_xlabel("distance bin")
        ax.set_ylabel("angle (deg)")
        ax.set_title(title)
        fig.colorbar(im, ax=ax)
        fig.tight_layout()
        fig.savefig(out / "omega.png", dpi=100)
        plt.close(fig)
        written.append(out / "omega.png")

    fig, ax = plt.subplots(figsize=(6, 5))
    draw_field(ax, summary.get("goal"))
    # The expert is drawn wide underneath, so a learner that follows it exactly stays visible on top.
    for key, style, width, label in (("expert_xy", "g-", 6.0, "expert robot (first demo)"),
                                     ("expert_ball_xy", "y-", 4.0, "expert ball"),
                                     ("learner_xy", "b.-", 1.5, "learner robot (greedy)"),
                                     ("learner_ball_xy", "r.-", 1.2, "learner ball")):
        xy = summary.get(key)
        if xy:
            a = np.asarray(xy, dtype=float).reshape(-1, 2)
            ax.plot(a[:, 0], a[:, 1], style, ms=3, lw=width, alpha=0.6 if width > 2 else 1.0, label=label)
            ax.plot(a[0, 0], a[0, 1], "ko", ms=4)
    ax.set_aspect("equal")
    ax.set_xlim(-1.2, 1.35)
    ax.set_ylim(-1.0, 1.0)
    ax.legend(loc="upper left", fontsize=7)
    goals = summary.get("learner_goal_steps")
    ax.set_title("robot and ball paths" + (f" (learner's steps to the goal per start: "
                                           f"{', '.join('none' if g < 0 else str(g) for g in goals)})" if goals else ""),
                 fontsize=9)
    fig.tight_layout()
    fig.savefig(out / "paths.png", dpi=100)
    plt.close(fig)
    written.append(out / "paths.png")
    return written

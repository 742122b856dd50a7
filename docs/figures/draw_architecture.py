#!/usr/bin/env python3
"""Draw docs/figures/layers.png (the package's layers) and docs/figures/node_graph.png (the ROS 2 node graph).

    .venv/bin/python docs/figures/draw_architecture.py [--out docs/figures]

The layers are those test/test_layers.py enforces; the node graph is that of ``fuzzy-irl demo`` (graph/demo.py).
Edit the tables below when either changes, rerun, and commit the PNGs with the change.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.patches import FancyArrowPatch, FancyBboxPatch  # noqa: E402

#: (row from the bottom, [(package, what it holds)]); a package imports only from rows below it (and rosenv,
#: resources), never from its neighbour on the same row
LAYERS = [
    (0, [("engine/", "IRL math: features, μ, Q-learning,\nupdate rules, the IRL loop; no ROS")]),
    (1, [("envs/", "maze, mountain car, pymunk soccer,\nscripted experts"),
         ("bagio/", "rosbag2 MCAP writer/reader")]),
    (2, [("tasks/", "each experiment's definitions: state,\nfeatures, μ_E, match test, worlds")]),
    (3, [("coordination/", "the node graph's run logic without ROS:\nrun, answers, learners, checkpoint"),
         ("teleop/, liveview/", "drivers and the live view:\nROS-free logic the nodes adapt")]),
    (4, [("experiments/", "batch runs, tables,\nCSV/JSON, plots"),
         ("nodes/", "ROS 2 nodes: parameters,\ntopics, services, action")]),
    (5, [("graph/", "the demo: the node graph\nas processes, its plots"),
         ("cli.py", "fuzzy-irl: experiment,\nrender, demo, run, nodes")]),
]

#: node → (x, y) of its box centre in the node graph picture
NODES = {"you": (4.7, 4.1), "expert_player": (0.9, 2.2), "coordinator": (4.7, 2.2), "learner": (9.0, 2.2),
         "recorder": (4.7, 0.3), "simulator": (9.0, 0.3)}
ROLES = {"you": "RViz, Foxglove, scripts", "expert_player": "bag → topics", "coordinator": "μ_E, the IRL loop, the match",
         "learner": "Q-learning, rollouts → μ_i", "recorder": "topics → bag", "simulator": "N pymunk worlds, lockstep"}
#: (from, to, offset, label, label side): the topics, services and the action between them; an edge between two
#: boxes runs straight between their facing sides, shifted by ``offset`` across its direction, so that the two
#: directions of a pair do not overlap
EDGES = [
    ("expert_player", "coordinator", 0.0, "/demo/soccer/*\n(the replayed bag)", "above"),
    ("coordinator", "learner", 0.15, "/irl/task,\n/irl/reward_weights_full", "above"),
    ("learner", "coordinator", 0.15, "/irl/learner_feature_\nexpectations", "below"),
    ("learner", "simulator", 0.35, "/soccer/batch/configure (srv),\n/soccer/batch/action,\n/soccer/batch/reset", "right"),
    ("simulator", "learner", 0.35, "/soccer/batch/state", "left"),
    ("coordinator", "recorder", 0.0, "/irl/*, /demo/soccer/*\n(the run's bag)", "right"),
    ("coordinator", "you", 0.35, "/irl/reward_weights,\n/irl/status", "left"),
    ("you", "coordinator", 0.35, "irl/run (action)", "right"),
]


def _box(ax, x, y, w, h, title, body, color):
    ax.add_patch(FancyBboxPatch((x - w / 2, y - h / 2), w, h, boxstyle="round,pad=0.02,rounding_size=0.08",
                                facecolor=color, edgecolor="#333333", linewidth=1.2))
    ax.text(x, y + h / 2 - 0.17, title, ha="center", va="top", fontsize=11, fontweight="bold", family="monospace")
    if body:
        ax.text(x, y - 0.08, body, ha="center", va="center", fontsize=8.5, color="#222222")


def draw_layers(path: Path) -> None:
    fig, ax = plt.subplots(figsize=(8.0, 7.8))
    w, h, gap = 3.3, 0.95, 0.35
    colors = ["#d9e8f5", "#dcefd9", "#f5ecd2", "#e3f0ee", "#f3dcdc", "#e6dcf3"]
    centers = {}
    for row, units in LAYERS:
        xs = [4.0] if len(units) == 1 else [2.1, 5.9]
        y = row * (h + gap)
        for (name, body), x in zip(units, xs):
            _box(ax, x, y, w, h, name, body, colors[row])
            centers[name] = (x, y)
    for row, units in LAYERS[1:]:
        for name, _ in units:
            x, y = centers[name]
            for below, _ in dict(LAYERS)[row - 1]:
                bx, by = centers[below]
                ax.add_patch(FancyArrowPatch((x, y - h / 2), (bx, by + h / 2), arrowstyle="-|>", mutation_scale=12,
                                             color="#555555", linewidth=1.0))
    ax.text(4.0, -h / 2 - 0.35, "arrows: \"imports from\" (only downwards; test/test_layers.py)", ha="center",
            fontsize=8.5, style="italic")
    ax.set_xlim(0, 8)
    ax.set_ylim(-h / 2 - 0.6, (len(LAYERS) - 1) * (h + gap) + h / 2 + 0.1)
    ax.axis("off")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def draw_node_graph(path: Path) -> None:
    fig, ax = plt.subplots(figsize=(11.0, 5.6))
    w, h = 2.2, 0.75
    for name, (x, y) in NODES.items():
        _box(ax, x, y, w, h, name, ROLES[name], "#eeeeee" if name == "you" else "#d9e8f5")
    for a, b, offset, label, side in EDGES:
        (xa, ya), (xb, yb) = NODES[a], NODES[b]
        if ya == yb:  # side by side: from the facing vertical sides, shifted up (towards b on the right) or down
            sign = 1 if xb > xa else -1
            dy = offset * sign
            pa, pb = (xa + sign * w / 2, ya + dy), (xb - sign * w / 2, yb + dy)
        else:  # one above the other: from the facing horizontal sides, shifted left or right
            sign = 1 if yb > ya else -1
            dx = -offset * sign
            pa, pb = (xa + dx, ya + sign * h / 2), (xb + dx, yb - sign * h / 2)
        ax.add_patch(FancyArrowPatch(pa, pb, arrowstyle="-|>", mutation_scale=13, color="#335577", linewidth=1.2))
        mx, my = (pa[0] + pb[0]) / 2, (pa[1] + pb[1]) / 2
        place = {"above": (mx, my + 0.08, "center", "bottom"), "below": (mx, my - 0.08, "center", "top"),
                 "left": (mx - 0.1, my, "right", "center"), "right": (mx + 0.1, my, "left", "center")}[side]
        ax.text(place[0], place[1], label, ha=place[2], va=place[3], fontsize=8, family="monospace")
    ax.set_xlim(-0.4, 12.2)
    ax.set_ylim(-0.3, 4.7)
    ax.axis("off")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, default=Path(__file__).resolve().parent, help="output folder")
    args = p.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    draw_layers(args.out / "layers.png")
    draw_node_graph(args.out / "node_graph.png")
    print(f"wrote {args.out / 'layers.png'} and {args.out / 'node_graph.png'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""``fuzzy-irl experiment maze``: N seeds per method, Table-2-style report, CSV, JSON, plots."""

from __future__ import annotations

import argparse
import functools
import sys
from pathlib import Path

import numpy as np

from ..engine.loop import FEATURE_MAPS, METHODS
from ..engine.qlearning import QLearningConfig
from ..engine.readings import READINGS, get_reading
from ..envs.maze import DEFAULT_MAP, load_maze, shortest_path
from . import paper, plots, report
from .maze import maze_features, run_maze
from .runner import run_many



def comma_list(choices):
    def parse(text):
        items = [t.strip() for t in text.split(",") if t.strip()]
        bad = [t for t in items if t not in choices]
        if bad or not items:
            raise argparse.ArgumentTypeError(f"choose from {', '.join(choices)} (got {text!r})")
        return items
    return parse


def int_at_least(low: int):
    """An argparse type: a whole number >= ``low``, else one clear error."""

    def parse(text):
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
        if value < low:
            raise argparse.ArgumentTypeError(f"expected a number >= {low}, got {value}")
        return value

    return parse


positive_int = int_at_least(1)


def add_common_options(p: argparse.ArgumentParser, default_methods: str) -> None:
    """Options shared by every experiment (maze, mountain car, soccer)."""
    p.add_argument("--methods", type=comma_list(METHODS), default=default_methods.split(","),
                   help=f"comma-separated IRL methods from {', '.join(METHODS)} (default {default_methods})")
    p.add_argument("--seeds", type=positive_int, default=100, help="seeds per method (default 100)")
    p.add_argument("--first-seed", type=int, default=0, help="first seed (default 0)")
    p.add_argument("--jobs", type=positive_int, default=2, help="worker processes (default 2)")
    p.add_argument("--max-iterations", type=positive_int, default=300,
                   help="cap on IRL iterations; a run that has not matched by then is a failure (default 300)")
    p.add_argument("--epsilon", type=float, default=1e-3, help="also record the first iteration with ‖μ_E − μ_i‖₂ ≤ ε")
    p.add_argument("--readings", type=comma_list(tuple(READINGS)), default=["paper", "ours"],
                   help="decision sets on the paper's ambiguities, see docs/method.md (default paper,ours)")
    p.add_argument("--out", type=Path, default=None, help="output folder for CSV and PNG files")
    p.add_argument("--json", type=Path, default=None, help="write all runs as JSON to this file")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--features", choices=FEATURE_MAPS, default="auto",
                   help="feature map Φ for every method: 'auto' (default) is the paper's pairing, fuzzy memberships "
                        "(and the membership-weighted Q-learner where there is one) for the fuzzy method and one-hot "
                        "cells for the others; 'onehot' or 'fuzzy' forces that map for all methods, so the feature "
                        "map and the update rule can be measured separately (e.g. projection with fuzzy features; "
                        "fuzzy with onehot is the dissimilarity rule)")


def features_note(features: str) -> str:
    """The table header's mention of a forced feature map ("" for the paper's pairing, ``auto``)."""
    return "" if features == "auto" else f", {features} features for every method"


def add_q_learning_options(p: argparse.ArgumentParser, *, alpha: float, gamma: float, note: str) -> None:
    """Q-learning rate, discount and exploration, with an experiment's own defaults (``note`` says whose)."""
    p.add_argument("--alpha", type=float, default=alpha, help=f"Q-learning rate (default {alpha}{note})")
    p.add_argument("--gamma", type=float, default=gamma, help=f"discount (default {gamma}{note})")
    p.add_argument("--exploration", type=float, default=0.05,
                   help="ε-greedy exploration rate (default 5%%, Table 1)")


def add_parser(sub) -> None:
    p = sub.add_parser("maze", help="the maze of §4.1 (paper Table 2)")
    p.add_argument("--map", type=Path, default=DEFAULT_MAP, help="maze map file (default: the shipped 20×20 map)")
    add_common_options(p, "projection,ensemble,dissimilarity,fuzzy")
    add_q_learning_options(p, alpha=0.7, gamma=0.9, note=", Table 1")
    p.add_argument("--rounds", type=positive_int, default=200, help="Q-learning rounds per IRL iteration (Table 1: 200)")
    p.add_argument("--max-steps", type=positive_int, default=50, help="steps per round (Table 1: 50)")
    p.add_argument("--fuzzy-width", type=float, default=None,
                   help="triangle half-width in cells of the fuzzy features (the fuzzy method, or --features fuzzy)")
    p.set_defaults(run=main)


def _maze_job(method, seed, *, map_path, reading, q_config, max_iterations, epsilon, features="auto"):
    # Runs in a worker: reload the map there (cheap) instead of pickling arrays per task.
    return run_maze(load_maze(map_path), method, seed, reading, q_config, max_iterations, epsilon,
                    features=features)


def main(args: argparse.Namespace) -> int:
    maze = load_maze(args.map)
    try:
        q_config = QLearningConfig(alpha=args.alpha, gamma=args.gamma, epsilon=args.exploration,
                                   rounds=args.rounds, max_steps=args.max_steps)
    except ValueError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    expert = shortest_path(maze)
    if len(expert) - 1 > q_config.max_steps:
        print(f"warning: {args.map}: the expert path has {len(expert) - 1} moves, more than --max-steps "
              f"{q_config.max_steps}; no round can reach the goal", file=sys.stderr)
    out = args.out
    if out:
        out.mkdir(parents=True, exist_ok=True)
    print(f"maze {args.map} ({maze.shape[0]}×{maze.shape[1]}, expert path {len(expert) - 1} moves), "
          f"{args.seeds} seeds × {', '.join(args.methods)}, cap {args.max_iterations} iterations")
    # Load the compiled kernels once before the workers fork, so no run's wall time pays for it.
    run_maze(maze, "projection", 0, get_reading("ours"), q_config, max_iterations=1)
    all_runs = []
    for name in args.readings:
        reading = get_reading(name)
        if args.fuzzy_width is not None:
            reading = reading.with_options(fuzzy_width=args.fuzzy_width)
        job = functools.partial(_maze_job, map_path=str(args.map), reading=reading, q_config=q_config,
                                max_iterations=args.max_iterations, epsilon=args.epsilon, features=args.features)
        seeds = range(args.first_seed, args.first_seed + args.seeds)
        runs = run_many(job, args.methods, seeds, args.jobs, desc=f"maze/{name}", progress=not args.no_progress)
        for r in runs:
            r.reading = name
        all_runs += runs
        print(f"\n### reading `{name}` ({'Q warm-started' if reading.warm_start else 'Q re-learned from 0'} "
              f"each iteration{features_note(args.features)})\n")
        print(report.markdown_table(report.summarize(runs, args.methods), args.max_iterations))
        if out:
            _plots(maze, args, reading, q_config, runs, out / name)
    print("\n" + paper.mean_sd_line("Table 2", paper.TABLE_2))
    if out:
        report.write_csv(all_runs, out / "runs.csv")
        print(f"wrote {out}/runs.csv and plots under {out}/")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        report.write_json(all_runs, args.json, "maze", {"map": str(args.map), "features": args.features})
        print(f"wrote {args.json}")
    return 0


def _plots(maze, args, reading, q_config, runs, folder: Path) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    plots.iterations_boxplot(runs, args.methods, args.max_iterations, folder / "iterations.png",
                             f"maze, reading '{reading.name}', {args.seeds} seeds")
    seed = args.first_seed
    detail = {m: run_maze(maze, m, seed, reading, q_config, args.max_iterations, args.epsilon, keep_detail=True,
                          features=args.features)
              for m in args.methods}
    plots.delta_mu_curves({m: d.delta_mu_norms for m, d in detail.items()}, folder / "delta_mu.png",
                          f"maze, reading '{reading.name}', seed {seed}")
    rewards = {m: maze_features(maze, m, reading, args.features) @ np.asarray(d.omega) for m, d in detail.items()}
    paths = {m: [maze.cell(s) for s in d.agent_path] for m, d in detail.items()}
    plots.maze_reward_maps(maze.free, rewards, paths, [maze.cell(s) for s in shortest_path(maze)],
                           folder / "reward_map.png", f"learned R(s) = ω·φ(s), reading '{reading.name}', seed {seed}")

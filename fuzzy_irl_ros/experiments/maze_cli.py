"""``fuzzy-irl experiment maze``: N seeds per method, Table-2-style report, CSV, JSON, plots."""

from __future__ import annotations

import argparse
import functools
import json
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from ..engine.methods import paper_methods
from ..engine.qlearning import QLearningConfig
from ..engine.readings import READINGS, get_reading
from ..envs.maze import DEFAULT_MAP, load_maze, random_maze, shortest_path
from . import paper, plots, report
from .cli_options import (
    add_common_options,
    add_q_learning_options,
    features_note,
    int_at_least,
    positive_float_list,
    positive_int,
)
from .maze import STALL_PATIENCE, maze_features, run_maze, seed_free
from .results import checked_fields, detail_runs
from .runner import run_many


def add_parser(sub) -> None:
    p = sub.add_parser("maze", help="the maze of §4.1 (paper Table 2)")
    p.add_argument("--map", type=Path, default=DEFAULT_MAP, help="maze map file (default: the shipped 20×20 map)")
    add_common_options(p, ",".join(paper_methods()))
    add_q_learning_options(p, alpha=0.7, gamma=0.9, note=", Table 1")
    p.add_argument("--rounds", type=positive_int, default=200, help="Q-learning rounds per IRL iteration (Table 1: 200)")
    p.add_argument("--max-steps", type=positive_int, default=50, help="steps per round (Table 1: 50)")
    p.add_argument("--fuzzy-width", type=float, default=None,
                   help="triangle half-width in cells of the fuzzy features (the fuzzy method, or --features fuzzy)")
    p.add_argument("--absorbing-goal", choices=("reading", "on", "off"), default="reading",
                   help="the goal repeats forever in μ and in the Q target: 'reading' (default) as each reading says "
                        "(on in extended only), 'on' or 'off' for every reading (docs/method.md, "
                        "\"The maze's absorbing goal\")")
    p.add_argument("--maxent-learning-rate", type=positive_float_list, default=None,
                   help="Adam step size of the maxent method (default: the best measured step for the goal, "
                        "3 not absorbing, 30 absorbing); a comma-separated list runs every reading with each")
    p.add_argument("--generated", type=int_at_least(0), default=0,
                   help="run on this many generated 20×20 mazes instead of --map (envs.maze.random_maze, seeds "
                        "--maze-seed, --maze-seed + 1, …), --seeds seeds on each; the table pools them")
    p.add_argument("--maze-seed", type=int, default=0, help="first generator seed of --generated (default 0)")
    p.add_argument("--compare-with", default=None, metavar="READING|FILE:READING",
                   help="also print every reading's methods against projection of this reading of the run, or "
                        "of READING in a runs.json written by --json (ratio and Welch p)")
    p.add_argument("--stall-patience", type=int_at_least(0), default=STALL_PATIENCE,
                   help=f"end a run as a failure ('stalled') once ω has not moved for this many consecutive "
                        f"iterations (default {STALL_PATIENCE}; 0 never)")
    p.set_defaults(run=main)


GENERATED = "generated:"  # map spec of a generated maze: "generated:<seed>" (envs.maze.random_maze)


def load_map(spec: str):
    """A map file, or the generated maze of a ``generated:<seed>`` spec."""
    if spec.startswith(GENERATED):
        return random_maze(int(spec[len(GENERATED):]))
    return load_maze(spec)


def _maze_job(method, seed, *, map_path, reading, q_config, max_iterations, epsilon, features="auto",
              stall_patience=STALL_PATIENCE, detail_seed=None):
    # Runs in a worker: reload the map there (cheap) instead of pickling arrays per task. The run of detail_seed
    # keeps its detail for the plots (results.detail_runs).
    return run_maze(load_map(map_path), method, seed, reading, q_config, max_iterations, epsilon,
                    keep_detail=seed == detail_seed, features=features, stall_patience=stall_patience)


def _baseline_runs(spec: str, this_run: list, readings) -> tuple[list, str]:
    """Projection's runs to compare every method with: a reading of this run, or ``FILE:READING`` of a runs.json."""
    if spec in readings:
        return [r for r in this_run if r.reading == spec and r.method == "projection"], f"`{spec}` of this run"
    path, _, reading = spec.rpartition(":")
    return _file_baseline_runs(path, reading), f"`{reading}` of {path}"


#: what a comparison reads of each run of a runs.json (``maze`` only in sweeps over generated mazes)
BASELINE_FIELDS = {"reading": "str", "method": "str", "seed": "int", "iterations": "int | None", "matched": "bool",
                   "wall_s": "float", "maze": "str?"}


def _file_baseline_runs(path: str, reading: str) -> list:
    """Projection's runs of ``reading`` in the runs.json at ``path``, each checked (``results.result_from_record``);
    ValueError naming the file otherwise."""
    try:
        doc = json.loads(Path(path).read_text(encoding="utf-8"))
        records = doc["runs"]
        if not isinstance(records, list):
            raise ValueError(f"runs is {type(records).__name__}, not a list")
    except (OSError, ValueError, KeyError, TypeError, UnicodeDecodeError, RecursionError) as err:
        raise ValueError(f"--compare-with {path}: not a runs.json ({' '.join(str(err).split())})") from None
    runs = []
    for i, record in enumerate(records):
        run = SimpleNamespace(**checked_fields(record, BASELINE_FIELDS, f"--compare-with {path}: run {i}"))
        if run.reading == reading and run.method == "projection":
            runs.append(run)
    if not runs:
        raise ValueError(f"--compare-with {path}:{reading}: no projection runs of reading {reading!r} in {path}")
    return runs


def main(args: argparse.Namespace) -> int:
    try:
        q_config = QLearningConfig(alpha=args.alpha, gamma=args.gamma, epsilon=args.exploration,
                                   rounds=args.rounds, max_steps=args.max_steps)
    except ValueError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    if args.generated:
        specs = [f"{GENERATED}{args.maze_seed + k}" for k in range(args.generated)]
    else:
        specs = [str(args.map)]
    mazes = {spec: load_map(spec) for spec in specs}
    moves = {spec: len(shortest_path(m)) - 1 for spec, m in mazes.items()}
    for spec, n in moves.items():
        if n > q_config.max_steps:
            print(f"warning: {spec}: the expert path has {n} moves, more than --max-steps "
                  f"{q_config.max_steps}; no round can reach the goal", file=sys.stderr)
    out = args.out
    if out:
        out.mkdir(parents=True, exist_ok=True)
    maze = mazes[specs[0]]
    if args.generated:
        print(f"{args.generated} generated mazes (envs.maze.random_maze seeds {args.maze_seed}–"
              f"{args.maze_seed + args.generated - 1}, {maze.shape[0]}×{maze.shape[1]}), expert paths "
              f"{', '.join(str(moves[s]) for s in specs)} moves (mean {np.mean(list(moves.values())):.1f}), "
              f"{args.seeds} seeds per maze × {', '.join(args.methods)}, cap {args.max_iterations} iterations")
    else:
        print(f"maze {args.map} ({maze.shape[0]}×{maze.shape[1]}, expert path {moves[specs[0]]} moves), "
              f"{args.seeds} seeds × {', '.join(args.methods)}, cap {args.max_iterations} iterations")
    if args.compare_with and len(args.maxent_learning_rate or ()) > 1:
        print("error: --compare-with compares one setting per reading; give one --maxent-learning-rate",
              file=sys.stderr)
        return 2
    if args.compare_with and args.compare_with not in READINGS:
        try:  # a bad file is refused before the runs, not after them
            _file_baseline_runs(*args.compare_with.rpartition(":")[::2])
        except ValueError as err:
            print(f"error: {err}", file=sys.stderr)
            return 2
    # Load the compiled kernels once before the workers fork, so no run's wall time pays for it.
    run_maze(maze, "projection", 0, get_reading("ours"), q_config, max_iterations=1)
    all_runs = []
    for name in args.readings:
        reading = get_reading(name)
        if args.fuzzy_width is not None:
            reading = reading.with_options(fuzzy_width=args.fuzzy_width)
        if args.absorbing_goal != "reading":
            reading = reading.with_options(absorbing_goal=args.absorbing_goal == "on")
        for rate in args.maxent_learning_rate or [None]:
            all_runs += _reading_runs(args, specs, maze, name, reading, rate, q_config, out)
    if args.compare_with in READINGS and args.compare_with not in args.readings:
        print(f"\n(--compare-with {args.compare_with}: that reading is not part of this run; no comparison)")
    elif args.compare_with:
        try:
            base, where = _baseline_runs(args.compare_with, all_runs, args.readings)
        except (OSError, ValueError, KeyError) as err:
            print(f"error: {err}", file=sys.stderr)
            return 2
        label = "projection (baseline)"
        base_runs = [SimpleNamespace(method=label, iterations=b.iterations, matched=b.matched, wall_s=b.wall_s)
                     for b in base]
        for name in args.readings:
            if name == args.compare_with:
                continue
            mine = [r for r in all_runs if r.reading == name]
            print(f"\n### reading `{name}` against projection of {where}\n")
            print(report.markdown_table(report.summarize(mine + base_runs, [label] + list(args.methods),
                                                         baseline=label), args.max_iterations))
            if args.generated and all(hasattr(b, "maze") for b in base):
                print(f"\nmaze by maze, mean iterations against projection of {where}:\n")
                print(report.group_wins_table(report.group_wins(mine, args.methods, base)))
    print("\n" + paper.mean_sd_line("Table 2", paper.TABLE_2))
    if out:
        report.write_csv(all_runs, out / "runs.csv")
        print(f"wrote {out}/runs.csv" + ("" if args.generated else f" and plots under {out}/"))
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        where = ({"generated": {"count": args.generated, "first_seed": args.maze_seed,
                                "generator": "envs.maze.random_maze", "expert_moves": [moves[s] for s in specs]}}
                 if args.generated else {"map": str(args.map)})
        report.write_json(all_runs, args.json, "maze", {**where, "features": args.features,
                                                        "absorbing_goal": args.absorbing_goal,
                                                        "stall_patience": args.stall_patience})
        print(f"wrote {args.json}")
    return 0


def _reading_runs(args, specs, maze, name, reading, rate, q_config, out) -> list:
    """The runs of reading ``name`` (with MaxEnt's step ``rate``; None: the reading's) on every maze, its tables
    printed and, on the --map maze, its plots drawn (under ``out``/name, and step-RATE/ when several steps run)."""
    if rate is not None:
        reading = reading.with_options(maxent_learning_rate=rate)
    several = len(args.maxent_learning_rate or ()) > 1
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    runs = []
    for spec in specs:
        job = functools.partial(_maze_job, map_path=spec, reading=reading, q_config=q_config,
                                max_iterations=args.max_iterations, epsilon=args.epsilon, features=args.features,
                                stall_patience=args.stall_patience,
                                detail_seed=args.first_seed if out and not args.generated else None)
        desc = f"maze/{name}" + (f"/step {rate:g}" if several else "") + (f"/{spec}" if args.generated else "")
        for r in run_many(job, args.methods, seeds, args.jobs, desc=desc, progress=not args.no_progress,
                          backend=args.backend, address=args.address, seed_free=seed_free):
            r.reading = name
            r.maxent_learning_rate = rate
            if args.generated:
                r.maze = spec
            runs.append(r)
    print(f"\n### reading `{name}` ({'Q warm-started' if reading.warm_start else 'Q re-learned from 0'} "
          f"each iteration{', absorbing goal' if reading.absorbing_goal else ''}{features_note(args.features)})"
          + (f", MaxEnt's Adam step {rate:g}" if several else "") + "\n")
    print(report.markdown_table(report.summarize(runs, args.methods), args.max_iterations))
    if args.generated and "projection" in args.methods and len(args.methods) > 1:
        print("\nmaze by maze, mean iterations against projection of this reading:\n")
        print(report.group_wins_table(report.group_wins(
            runs, [m for m in args.methods if m != "projection"], [r for r in runs if r.method == "projection"])))
    if out and not args.generated:
        _plots(maze, args, reading, q_config, runs, out / name / f"step-{rate:g}" if several else out / name)
    return runs


def _plots(maze, args, reading, q_config, runs, folder: Path) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    plots.iterations_boxplot(runs, args.methods, args.max_iterations, folder / "iterations.png",
                             f"maze, reading '{reading.name}', {args.seeds} seeds")
    seed = args.first_seed
    detail = detail_runs(runs, seed, args.methods)
    plots.delta_mu_curves({m: d.delta_mu_norms for m, d in detail.items()}, folder / "delta_mu.png",
                          f"maze, reading '{reading.name}', seed {seed}")
    rewards = {m: maze_features(maze, m, reading, args.features) @ np.asarray(d.omega) for m, d in detail.items()}
    paths = {m: [maze.cell(s) for s in d.agent_path] for m, d in detail.items()}
    plots.maze_reward_maps(maze.free, rewards, paths, [maze.cell(s) for s in shortest_path(maze)],
                           folder / "reward_map.png", f"learned R(s) = ω·φ(s), reading '{reading.name}', seed {seed}")

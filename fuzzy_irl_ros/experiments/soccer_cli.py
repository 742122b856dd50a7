"""``fuzzy-irl experiment soccer``: Table 4 (projection vs fuzzy) and Table 5 (``--rounds`` list).

Same options and outputs as the maze (table, CSV, JSON with ``"env": "soccer"``, plots),
plus the soccer task settings; see :mod:`fuzzy_irl_ros.experiments.soccer`. Every run's final
greedy policy is also evaluated on ``--eval-starts`` held-out starts (with the expert, a random
policy and the reward transfer); ``--match score`` stops runs on the scoring match instead of the
frontal touch; ``--methods cloning`` adds the behaviour-cloning baseline.
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import json
import sys
from pathlib import Path

import numpy as np

from ..engine.loop import METHODS
from ..engine.qlearning import QLearningConfig
from ..engine.readings import get_reading
from ..envs.soccer import DEFAULT_CONFIG_PATH, SoccerConfig
from ..tasks.soccer import HELDOUT_SEED, MATCH_TESTS
from . import paper, plots, report
from .maze_cli import add_common_options, add_q_learning_options, comma_list, features_note, int_at_least, positive_int
from .runner import run_many
from .soccer import DEFAULT_EVAL_STARTS, SoccerSettings, cached_model, cached_task, heldout_baselines, run_soccer

DEFAULT_METHODS = "projection,fuzzy"
TABLE5_METHODS = ["dissimilarity", "fuzzy"]
#: the soccer experiment's methods: the IRL methods and the behaviour-cloning baseline (no IRL)
SOCCER_METHODS = (*METHODS, "cloning")


nonnegative_int = int_at_least(0)


def positive_float(text):
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not value > 0:
        raise argparse.ArgumentTypeError(f"expected a number > 0, got {value}")
    return value


def int_list(text):
    try:
        values = [int(t) for t in text.split(",") if t.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated whole numbers, got {text!r}") from None
    if not values or min(values) < 1:
        raise argparse.ArgumentTypeError(f"expected numbers >= 1, got {text!r}")
    return values


def add_soccer_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--config", type=Path, default=Path(DEFAULT_CONFIG_PATH), help="soccer world YAML (default config/soccer.yaml)")
    p.add_argument("--learner", choices=("model", "pymunk"), default="model",
                   help="Q-learn on the measured transition model (default) or directly in pymunk (slow)")
    add_q_learning_options(p, alpha=0.7, gamma=0.9, note=", as Table 1")
    p.add_argument("--max-steps", type=positive_int, default=100, help="steps per Q-learning round (default 100)")
    p.add_argument("--demos", type=positive_int, default=3, help="expert demonstrations = evaluation starts (default 3)")
    p.add_argument("--demo-seed", type=int, default=0, help="start seed of demonstration 0 (default 0)")
    p.add_argument("--tolerance", type=float, default=0.25,
                   help="match: touch the ball within ceil((1+tol) × expert steps) from every start (default 0.25)")
    p.add_argument("--fuzzy-width", type=float, default=1.0, help="triangle half-width in cells (default 1, Fig 4)")
    p.add_argument("--model-resolution", type=positive_int, default=2, help="model sub-cells per grid cell and dimension (default 2)")
    p.add_argument("--no-absorbing", action="store_true", help="do not treat the touch state as absorbing")
    p.add_argument("--match", choices=MATCH_TESTS, default="touch",
                   help="the match test that stops a run: 'touch' (default: a frontal touch within the touch caps "
                        "from every demonstration start) or 'score' (a goal from every demonstration start within "
                        "ceil(--score-factor × the expert's steps to the goal)); both are reported")
    p.add_argument("--score-factor", type=positive_float, default=1.5,
                   help="scoring match: steps allowed to score as a multiple of the expert's (default 1.5)")
    p.add_argument("--cache-dir", type=Path, default=None, help="transition-model cache (default ~/.cache/fuzzy_irl_ros)")


def add_parser(sub) -> None:
    p = sub.add_parser("soccer", help="the robot soccer game of §4.3–4.4 (paper Tables 4–5)",
                       conflict_handler="resolve")  # --methods below replaces the common one (adds cloning)
    add_common_options(p, DEFAULT_METHODS)
    p.add_argument("--methods", type=comma_list(SOCCER_METHODS), default=DEFAULT_METHODS.split(","),
                   help=f"comma-separated methods from {', '.join(SOCCER_METHODS)}; cloning = tabular behaviour "
                        f"cloning of the demonstrations, no IRL (default {DEFAULT_METHODS})")
    p.set_defaults(max_iterations=150)
    add_soccer_options(p)
    p.add_argument("--eval-starts", type=nonnegative_int, default=DEFAULT_EVAL_STARTS,
                   help=f"held-out random starts (none a demonstration start) on which every run's final policy, the "
                        f"expert and a random policy are played out, and the reward transfer is trained; 0 = none "
                        f"(default {DEFAULT_EVAL_STARTS})")
    p.add_argument("--eval-seed", type=int, default=HELDOUT_SEED,
                   help=f"start seed of held-out start 0 (then +1, …), also the random policy's seed "
                        f"(default {HELDOUT_SEED})")
    p.add_argument("--transfer-rounds", type=positive_int, default=None,
                   help="Q-learning rounds of the reward-transfer learner (default: the run's --rounds)")
    p.add_argument("--rounds", type=int_list, default=[100],
                   help="Q-learning rounds per IRL iteration; a list (e.g. 100,200,300,400,500) gives Table 5, "
                        "and then the default methods become dissimilarity,fuzzy (default 100)")
    p.set_defaults(run=main)


def settings_from(args) -> tuple[SoccerConfig, SoccerSettings]:
    config = SoccerConfig.from_yaml(str(args.config))
    settings = SoccerSettings(n_demos=args.demos, demo_seed=args.demo_seed, tolerance=args.tolerance,
                              fuzzy_width=args.fuzzy_width, learner=args.learner, angle_sub=args.model_resolution,
                              distance_sub=args.model_resolution, absorbing=not args.no_absorbing,
                              match=args.match, score_factor=args.score_factor)
    return config, settings


def _job(method, seed, *, config, settings, reading, q_config, max_iterations, epsilon, cache_dir, features="auto",
         eval_starts=0, eval_seed=HELDOUT_SEED, transfer_rounds=None):
    return run_soccer(config, settings, method, seed, reading, q_config, max_iterations, epsilon, cache_dir=cache_dir,
                      features=features, eval_starts=eval_starts, eval_seed=eval_seed, transfer_rounds=transfer_rounds)


FIELDS = ("reading", "rounds", "method", "seed", "iterations", "matched", "epsilon_iteration", "goal_reached",
          "touched", "goals", "cell_agreement", "steps", "wall_s", "q_learning_s", "rollout_s",
          "match_touch", "match_score", "heldout_touched", "heldout_scored", "transfer_touched", "transfer_scored",
          "expert_heldout_touched", "expert_heldout_scored", "random_heldout_touched", "random_heldout_scored",
          "heldout_s")


def write_csv(runs, path: Path) -> None:
    import csv

    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=FIELDS)
        w.writeheader()
        for r in runs:
            w.writerow({k: getattr(r, k) for k in FIELDS})


def write_json(runs, path: Path, extra: dict) -> None:
    doc = {"env": "soccer", **extra, "runs": [
        {k: (round(v, 6) if isinstance(v, float) else v) for k, v in ((k, getattr(r, k)) for k in FIELDS)}
        for r in runs]}
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(doc, indent=1) + "\n")


def outcome_line(runs, methods, n_starts) -> str:
    parts = []
    for m in methods:
        mine = [r for r in runs if r.method == m]
        if mine:
            parts.append(f"{m}: ball touched {sum(r.touched for r in mine)}/{n_starts * len(mine)}, "
                         f"goals {sum(r.goals for r in mine)}/{n_starts * len(mine)}, "
                         f"cell agreement {np.mean([r.cell_agreement for r in mine]):.2f}")
    return "task outcome of the final greedy policies (all runs, every start): " + "; ".join(parts)


def _share(values) -> str:
    values = [v for v in values if v is not None]
    if not values:
        return "—"
    return f"{np.mean(values):.3f}" + (f" ± {np.std(values, ddof=1):.3f}" if len(values) > 1 else "")


def heldout_section(runs, methods, rounds_list, base, score_caps, score_factor, max_steps) -> str:
    """The held-out section of the printed table: per method (and rounds, for Table 5) the demonstration-start
    matches of the final policies and their held-out shares (mean ± SD over runs), then the expert and random."""
    s = base.starts
    lines = [
        f"held-out evaluation: {len(s.starts)} random starts (start seeds {s.seeds[0]}…{s.seeds[-1]}, none a "
        f"demonstration start), greedy to the first touch within {max_steps} steps then up to {max_steps} more; "
        f"transfer = a fresh learner trained from zero on the final ω alone from these starts; "
        f"match score = a goal from every demonstration start within ceil({score_factor:g} × the expert's steps "
        f"to the goal) = {score_caps}",
        "",
        "| policy | " + ("rounds | " if len(rounds_list) > 1 else "") + "runs | match touch | match score | "
        "held-out touched | held-out scored | transfer touched | transfer scored |",
        "|---|" + ("---:|" if len(rounds_list) > 1 else "") + "---:|---:|---:|---:|---:|---:|---:|",
    ]
    for m in methods:
        for k in rounds_list:
            mine = [r for r in runs if r.method == m and r.rounds == k]
            if not mine:
                continue
            rounds_cell = f"{k} | " if len(rounds_list) > 1 else ""
            lines.append(f"| {m} | {rounds_cell}{len(mine)} | {sum(bool(r.match_touch) for r in mine)} | "
                         f"{sum(bool(r.match_score) for r in mine)} | {_share([r.heldout_touched for r in mine])} | "
                         f"{_share([r.heldout_scored for r in mine])} | {_share([r.transfer_touched for r in mine])} | "
                         f"{_share([r.transfer_scored for r in mine])} |")
    pad = "— | " if len(rounds_list) > 1 else ""
    lines.append(f"| expert (scripted) | {pad}— | — | — | {base.expert.touched:.3f} | {base.expert.scored:.3f} | — | — |")
    lines.append(f"| random (seed {base.seed}) | {pad}— | — | — | {base.random.touched:.3f} | {base.random.scored:.3f} "
                 f"| — | — |")
    return "\n".join(lines)


def table5(runs, methods, rounds_list, cap) -> str:
    head = "| rounds | " + " | ".join(f"{m} mean ± SD (failures)" for m in methods) + " |"
    lines = [head, "|---:|" + "---:|" * len(methods)]
    for k in rounds_list:
        cells = []
        for s in report.summarize([r for r in runs if r.rounds == k], methods, baseline=methods[0]):
            cells.append(f"{report._fmt(s.mean, '.3f')} ± {report._fmt(s.sd, '.3f')} ({s.failures})")
        lines.append(f"| {k} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + f"\n\n(failures: no match within {cap} iterations)"


def main(args: argparse.Namespace) -> int:
    try:
        config, settings = settings_from(args)
        base_q = QLearningConfig(alpha=args.alpha, gamma=args.gamma, epsilon=args.exploration,
                                 rounds=args.rounds[0], max_steps=args.max_steps)
    except (ValueError, FileNotFoundError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    methods = list(args.methods)
    if len(args.rounds) > 1 and methods == DEFAULT_METHODS.split(","):
        methods = list(TABLE5_METHODS)
    if "maxent" in methods:
        print("error: maxent needs a known tabular model; not available for soccer (use the maze)", file=sys.stderr)
        return 2
    task = cached_task(config, settings)  # build demos (and the model) once before forking workers
    base = heldout_baselines(config, settings, args.eval_starts, args.eval_seed) if args.eval_starts else None
    if settings.learner == "model":
        model = cached_model(config, settings, args.cache_dir)
        print(f"transition model {model.key}: {model.n_angle}×{model.n_distance} fine cells "
              f"(measured in {model.build_s:.1f} s, cached)")
    out = args.out
    if out:
        out.mkdir(parents=True, exist_ok=True)
    print(f"soccer: {len(task.starts)} demonstrations (start seeds {settings.demo_seed}…), expert steps to touch "
          f"{task.expert_touch_steps}, match caps {task.caps}; learner {settings.learner}; "
          f"{args.seeds} seeds × {', '.join(methods)}; rounds {args.rounds}; cap {args.max_iterations} iterations")
    all_runs = []
    for name in args.readings:
        reading = get_reading(name)
        runs = []
        for rounds in args.rounds:
            q_config = dataclasses.replace(base_q, rounds=rounds)
            job = functools.partial(_job, config=config, settings=settings, reading=reading, q_config=q_config,
                                    max_iterations=args.max_iterations, epsilon=args.epsilon, cache_dir=args.cache_dir,
                                    features=args.features, eval_starts=args.eval_starts, eval_seed=args.eval_seed,
                                    transfer_rounds=args.transfer_rounds)
            seeds = range(args.first_seed, args.first_seed + args.seeds)
            part = run_many(job, methods, seeds, args.jobs, desc=f"soccer/{name}/{rounds}", progress=not args.no_progress)
            for r in part:
                r.reading = name
            runs += part
        all_runs += runs
        print(f"\n### reading `{name}` ({'Q warm-started' if reading.warm_start else 'Q re-learned from 0'} "
              f"each iteration{features_note(args.features)})\n")
        if len(args.rounds) == 1:
            print(report.markdown_table(report.summarize(runs, methods), args.max_iterations))
        else:
            print(table5(runs, methods, args.rounds, args.max_iterations))
        print("\n" + outcome_line(runs, methods, len(task.starts)))
        if base is not None:
            print("\n" + heldout_section(runs, methods, args.rounds, base, task.score_caps, settings.score_factor,
                                         config.max_steps))
        if out:
            _plots(config, settings, task, args, reading, dataclasses.replace(base_q, rounds=args.rounds[0]),
                   methods, [r for r in runs if r.rounds == args.rounds[0]], out / name)
    print("\n" + (paper.table5_line() if len(args.rounds) > 1 else paper.mean_sd_line("Table 4", paper.TABLE_4)))
    if out:
        write_csv(all_runs, out / "runs.csv")
        print(f"wrote {out}/runs.csv and plots under {out}/")
    if args.json:
        write_json(all_runs, args.json, {"config": str(args.config), "features": args.features,
                                         "settings": dataclasses.asdict(settings),
                                         "score_caps": task.score_caps, "heldout": heldout_doc(base, args)})
        print(f"wrote {args.json}")
    return 0


def heldout_doc(base, args) -> dict | None:
    """The JSON's description of the held-out starts and the expert's and random policy's shares on them."""
    if base is None:
        return None
    return {"starts": len(base.starts.starts), "seed": base.seed, "start_seeds": base.starts.seeds,
            "transfer_rounds": args.transfer_rounds,  # None: each run's own --rounds
            "expert": base.expert._asdict(), "random": {**base.random._asdict(), "seed": base.seed}}


def reward_heatmaps(config, task, rewards: dict, paths: dict, path: Path, title: str) -> None:
    """ω as an 18 × 10 map (angle rows × distance columns) with the agent's and expert's cell paths."""
    import matplotlib.pyplot as plt

    nd = config.n_distance_bins
    n = len(rewards)
    fig, axes = plt.subplots(1, n, figsize=(4.0 * n, 5.2), squeeze=False)
    for ax, (method, w) in zip(axes[0], rewards.items()):
        im = ax.imshow(np.asarray(w).reshape(config.n_angle_bins, nd), cmap="viridis", aspect="auto", origin="lower")
        for cells, style, label in ((task.expert_cells[0], "-w", "expert"), (paths.get(method), "--r", "agent")):
            if cells:
                ar, dc = np.divmod(np.asarray(cells), nd)
                ax.plot(dc, ar, style, lw=2, alpha=0.85, label=label)
        ax.set_xlabel("distance bin")
        ax.set_ylabel("angle bin (20° each)")
        ax.set_title(method)
        fig.colorbar(im, ax=ax, fraction=0.046, pad=0.04)
    axes[0][0].legend(loc="upper right", fontsize=7)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _plots(config, settings, task, args, reading, q_config, methods, runs, folder: Path) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    plots.iterations_boxplot(runs, methods, args.max_iterations, folder / "iterations.png",
                             f"soccer, reading '{reading.name}', {args.seeds} seeds")
    seed = args.first_seed
    methods = [m for m in methods if m != "cloning"]  # no ω and no Δμ history: only in the boxplot
    if not methods:
        return
    detail = {m: run_soccer(config, settings, m, seed, reading, q_config, args.max_iterations, args.epsilon,
                            keep_detail=True, outcome=False, cache_dir=args.cache_dir, features=args.features)
              for m in methods}
    plots.delta_mu_curves({m: d.delta_mu_norms for m, d in detail.items()}, folder / "delta_mu.png",
                          f"soccer, reading '{reading.name}', seed {seed}")
    paths = {m: d.agent_path for m, d in detail.items()}
    reward_heatmaps(config, task, {m: d.omega for m, d in detail.items()}, paths, folder / "reward_map.png",
                    f"learned ω (angle × distance), reading '{reading.name}', seed {seed}, start 0")


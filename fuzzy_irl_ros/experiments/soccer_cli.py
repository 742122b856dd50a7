"""``fuzzy-irl experiment soccer``: Table 4 (projection vs fuzzy), Table 5 (``--rounds`` list) and
demonstrations vs performance (``--demos`` list).

Same options and outputs as the maze (table, CSV, JSON with ``"env": "soccer"``, plots),
plus the soccer task settings; see :mod:`fuzzy_irl_ros.experiments.soccer`. Every run's final
greedy policy is also evaluated on ``--eval-starts`` held-out starts (with the expert, a random
policy and the reward transfer); ``--match score`` stops runs on the scoring match instead of the
frontal touch; ``--methods cloning`` adds the behaviour-cloning baseline.

``--demos 1,3,10,30`` runs every method for every demonstration count (each count its own task: its
demonstrations, caps and held-out starts, none of them one of its demonstration starts) and prints the
held-out shares per (method, count), with the plot ``demos_vs_scoring.png``. Every run in the CSV and JSON
has its ``demos``; with a list, the JSON's ``settings.n_demos`` is the list and ``score_caps`` and
``heldout`` are keyed by the count (``"3"``); with one count they are as without the option.
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import json
import sys
from pathlib import Path

import numpy as np

from ..engine.qlearning import QLearningConfig
from ..engine.readings import get_reading
from ..envs.soccer.config import DEFAULT_CONFIG_PATH, SoccerConfig
from ..tasks.soccer.baselines import CLONERS
from ..tasks.soccer.match import MATCH_TESTS
from ..tasks.soccer.settings import LEARNERS, default_exploring_starts, default_learner
from ..tasks.soccer.starts import EVAL_SETS, HELDOUT_SEED, START_RANGES, eval_set_seed, range_of_seed
from ..tasks.soccer.state_space import STATE_SPACES
from . import paper, plots, report
from .cli_options import (
    add_common_options,
    add_q_learner_option,
    add_q_learning_options,
    features_note,
    nonnegative_int,
    positive_float,
    positive_int,
    positive_int_list,
    refuse_model_based,
)
from .results import detail_runs, result_from_record
from .runner import run_many
from .soccer import (DEFAULT_EVAL_STARTS, DEFAULT_ROUNDS, TRANSFER_STARTS, SoccerRunResult, SoccerSettings,
                     cached_model, cached_task, default_transfer_from, heldout_baselines, run_soccer)

DEFAULT_METHODS = "projection,fuzzy"
TABLE5_METHODS = ["dissimilarity", "fuzzy"]
#: the soccer experiment's baselines beside the IRL methods (engine.methods): (name, one-line help)
BASELINES = tuple((name, text) for name, (_, text) in CLONERS.items())


def add_soccer_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--config", type=Path, default=Path(DEFAULT_CONFIG_PATH), help="soccer world YAML (default config/soccer.yaml)")
    p.add_argument("--learner", choices=LEARNERS, default=None,
                   help="Q-learn on the measured transition model or directly in pymunk, stepping chipmunk from "
                        "compiled code (default " + ", ".join(f"{k.learner} with --state {k.name}"
                                                               for k in STATE_SPACES.values()) + ")")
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
                   help="the match test that stops a run (both are reported): "
                        + "; ".join(f"'{t.name}'{' (default)' if t.name == 'touch' else ''}: {t.help}"
                                    for t in MATCH_TESTS.values()).replace("score_factor", "--score-factor"))
    p.add_argument("--score-factor", type=positive_float, default=1.5,
                   help="scoring match: steps allowed to score as a multiple of the expert's (default 1.5)")
    p.add_argument("--state", choices=STATE_SPACES, default="paper",
                   help="the learner's state: "
                        + "; ".join(f"'{k.name}'{' (default)' if k.name == 'paper' else ''}: {k.help}"
                                    for k in STATE_SPACES.values()).replace("bearing_bins", "--bearing-bins"))
    p.add_argument("--bearing-bins", type=positive_int, default=SoccerSettings.bearing_bins,
                   help=f"goal-aware state: bins of the field goal's bearing (default {SoccerSettings.bearing_bins})")
    p.add_argument("--goal-bins", type=positive_int, default=SoccerSettings.goal_bins,
                   help="whole-kick state: bins of the ball's distance to the goal, besides the goal's own (default "
                        f"{SoccerSettings.goal_bins})")
    p.add_argument("--exploring-starts", type=nonnegative_int, default=None,
                   help="Q-learning also starts every other round from these many seeded random starts (exploring "
                        "starts; default " + ", ".join(f"{k.exploring_starts} with --state {k.name}"
                                                      for k in STATE_SPACES.values()) + ")")
    p.add_argument("--cache-dir", type=Path, default=None, help="transition-model cache (default ~/.cache/fuzzy_irl_ros)")


def add_parser(sub) -> None:
    p = sub.add_parser("soccer", help="the robot soccer game of §4.3–4.4 (paper Tables 4–5)",
                       conflict_handler="resolve")  # --demos below replaces add_soccer_options' (takes a list)
    add_common_options(p, DEFAULT_METHODS, baselines=BASELINES)
    add_q_learner_option(p)
    p.set_defaults(max_iterations=150)
    add_soccer_options(p)
    p.add_argument("--demos", type=positive_int_list, default=[3],
                   help="expert demonstrations = evaluation starts (default 3); a list (e.g. 1,3,10,30) runs every "
                        "method for each count and tabulates held-out scoring against it")
    p.add_argument("--eval-starts", type=nonnegative_int, default=DEFAULT_EVAL_STARTS,
                   help=f"held-out random starts (none a demonstration start) on which every run's final policy, the "
                        f"expert and a random policy are played out, and the reward transfer is trained; 0 = none "
                        f"(default {DEFAULT_EVAL_STARTS})")
    p.add_argument("--eval-set", choices=EVAL_SETS, default="validation",
                   help="the held-out start set: " + "; ".join(
                       f"'{n}'{' (default)' if n == 'validation' else ''}: start seeds {START_RANGES[n].first}…, "
                       f"{START_RANGES[n].purpose}" for n in EVAL_SETS) + " (docs/method.md)")
    p.add_argument("--eval-seed", type=int, default=None,
                   help="start seed of held-out start 0 (then +1, …), also the random policy's seed: a range of "
                        "your own instead of --eval-set's (default that set's first seed)")
    p.add_argument("--transfer-from", choices=TRANSFER_STARTS, default=None,
                   help="where the reward-transfer learner trains: " + "; ".join(
                       f"'{k}': {v}" for k, v in TRANSFER_STARTS.items()) + " (default training with --state kick, "
                       "heldout with the others, as their committed tables)")
    p.add_argument("--transfer-rounds", type=positive_int, default=None,
                   help="Q-learning rounds of the reward-transfer learner (default: the run's whole budget, its "
                        "iterations × --rounds)")
    p.add_argument("--reuse", type=Path, default=None, metavar="FILE",
                   help="take the runs this command would make that FILE (a runs.json of this command with the same "
                        "settings, e.g. a Table 4 sweep for Table 5's first rounds column) already holds — same "
                        "reading, demonstrations, rounds, method and seed — as they are, wall times included, "
                        "instead of running them again; FILE's settings must equal this command's")
    p.add_argument("--rounds", type=positive_int_list, default=None,
                   help="Q-learning rounds per IRL iteration (default "
                        + ", ".join(f"{v} with --state {k}" for k, v in DEFAULT_ROUNDS.items())
                        + "); a list (e.g. 100,200,300,400,500) gives Table 5, "
                        "and then the default methods become dissimilarity,fuzzy (default 100)")
    p.set_defaults(run=main)


def settings_from(args, n_demos: int | None = None) -> tuple[SoccerConfig, SoccerSettings]:
    """The world and task settings of ``args``; ``n_demos`` overrides ``args.demos`` (the experiment's is a list)."""
    config = SoccerConfig.from_yaml(str(args.config))
    settings = SoccerSettings(n_demos=args.demos if n_demos is None else n_demos, demo_seed=args.demo_seed, tolerance=args.tolerance,
                              fuzzy_width=args.fuzzy_width,
                              learner=default_learner(args.state) if args.learner is None else args.learner,
                              angle_sub=args.model_resolution,
                              distance_sub=args.model_resolution, absorbing=not args.no_absorbing,
                              match=args.match, score_factor=args.score_factor, state=args.state,
                              bearing_bins=args.bearing_bins,
                              exploring_starts=(default_exploring_starts(args.state) if args.exploring_starts is None
                                                else args.exploring_starts), goal_bins=args.goal_bins)
    return config, settings


def _job(method, seed, *, config, settings, reading, q_config, max_iterations, epsilon, cache_dir, features="auto",
         eval_starts=0, eval_seed=HELDOUT_SEED, transfer_rounds=None, q_learner="auto", detail_seed=None,
         transfer_from=None):
    # the run of detail_seed keeps its detail for the plots (results.detail_runs)
    return run_soccer(config, settings, method, seed, reading, q_config, max_iterations, epsilon,
                      keep_detail=seed == detail_seed, cache_dir=cache_dir, features=features, eval_starts=eval_starts,
                      eval_seed=eval_seed, transfer_rounds=transfer_rounds, q_learner=q_learner,
                      transfer_from=transfer_from)


#: the columns of the soccer CSV and the keys of each run in its JSON
FIELDS = ("reading", "demos", "rounds", "method", "seed", "iterations", "matched", "epsilon_iteration", "goal_reached",
          "touched", "goals", "cell_agreement", "steps", "wall_s", "q_learning_s", "rollout_s",
          "match_touch", "match_score", "heldout_touched", "heldout_scored", "transfer_touched", "transfer_scored",
          "transfer_rounds", "expert_heldout_touched", "expert_heldout_scored", "random_heldout_touched", "random_heldout_scored",
          "heldout_s")


def sweep_settings(args, settings, tasks: dict, bases: dict, q_config: QLearningConfig) -> dict:
    """What the JSON records of how its runs were made, besides each run's own reading, demonstrations, rounds,
    method and seed (and what ``--reuse`` checks)."""
    demos_list = list(tasks)
    if len(demos_list) == 1:
        task, base = tasks[demos_list[0]], bases[demos_list[0]]
        extra = {"settings": settings.to_doc(), "score_caps": task.score_caps,
                 "heldout": heldout_doc(base, args)}
    else:
        extra = {"settings": {**settings.to_doc(), "n_demos": demos_list},
                 "score_caps": {str(d): t.score_caps for d, t in tasks.items()},
                 "heldout": {str(d): heldout_doc(b, args) for d, b in bases.items()}}
    forced = {} if args.q_learner == "auto" else {"q_learner": args.q_learner}  # only when forced: ``auto`` writes no key
    # rounds: each run's own; warm_start: each reading's (run_soccer)
    q = {k: v for k, v in q_config.to_dict().items() if k not in ("rounds", "warm_start")}
    return {"config": str(args.config), "features": args.features, **forced, **extra,
            "q_learning": q, "max_iterations": args.max_iterations, "irl_epsilon": args.epsilon}


def reusable_runs(path: Path, mine: dict, config: SoccerConfig) -> dict:
    """``--reuse``: the runs of the runs.json at ``path`` by (reading, demos, rounds, method, seed), as results.
    Raises ValueError (naming the file and the first setting that differs) unless its settings are ``mine``
    (:func:`sweep_settings`) with the world config read from either file equal."""
    try:
        doc = json.loads(Path(path).read_text(encoding="utf-8"))
        theirs = {k: v for k, v in doc.items() if k not in ("env", "runs")}
        runs = doc["runs"]
        if not isinstance(runs, list):
            raise ValueError(f"runs is {type(runs).__name__}, not a list")
    except (OSError, ValueError, KeyError, AttributeError, UnicodeDecodeError, RecursionError) as err:
        raise ValueError(f"--reuse {path}: not a runs.json of this command ({' '.join(str(err).split())})") from None
    mine = json.loads(json.dumps(mine))  # as a JSON file holds them (tuples are lists)
    for key in sorted(set(theirs) | set(mine)):
        if key == "config" and key in theirs:
            try:
                if not isinstance(theirs[key], str):
                    raise ValueError(f"not a path: {theirs[key]!r}")
                same = SoccerConfig.from_yaml(theirs[key]) == config
            except (OSError, ValueError) as err:
                raise ValueError(f"--reuse {path}: its world config {theirs[key]!r} cannot be read ({err})") from None
        else:
            same = theirs.get(key) == mine.get(key)
        if not same:
            raise ValueError(f"--reuse {path}: made with other settings: {key} is {theirs.get(key)!r} there, "
                             f"{mine.get(key)!r} here")
    out = {}
    for i, record in enumerate(runs):
        where = f"--reuse {path}: run {i}"
        result = result_from_record(SoccerRunResult, record, where)
        if not isinstance(record.get("demos"), int) or isinstance(record.get("demos"), bool):
            raise ValueError(f"{where}: demos {record.get('demos')!r} is not a whole number")
        out[(result.reading, record["demos"], result.rounds, result.method, result.seed)] = result
    return out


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


def heldout_section(runs, methods, rounds_list, base, score_caps, score_factor, max_steps,
                    transfer_from: str = "heldout") -> str:
    """The held-out section of the printed table: per method (and rounds, for Table 5) the demonstration-start
    matches of the final policies and their held-out shares (mean ± SD over runs), then the expert and random."""
    s = base.starts
    where = "these starts" if transfer_from == "heldout" else "the training starts (demonstration and exploring starts)"
    named = range_of_seed(s.seeds[0])
    lines = [
        f"held-out evaluation: {len(s.starts)} random starts (start seeds {s.seeds[0]}…{s.seeds[-1]}"
        f"{f', the {named.name} set' if named is not None and s.seeds[-1] in named else ''}, none a "
        f"demonstration start), greedy to the first touch within {max_steps} steps then up to {max_steps} more; "
        f"transfer = a fresh learner trained from zero on the final ω alone from {where}; "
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
    if args.rounds is None:
        args.rounds = [DEFAULT_ROUNDS[args.state]]
    if args.eval_seed is None:
        args.eval_seed = eval_set_seed(args.eval_set)
    demos_list = list(dict.fromkeys(args.demos))  # a count given twice would only repeat its runs
    if len(demos_list) > 1 and len(args.rounds) > 1:
        print("error: give a list to --demos or to --rounds, not both (one table varies one setting)", file=sys.stderr)
        return 2
    try:
        config = None
        per_count = {}
        for d in demos_list:
            config, per_count[d] = settings_from(args, n_demos=d)
        base_q = QLearningConfig(alpha=args.alpha, gamma=args.gamma, epsilon=args.exploration,
                                 rounds=args.rounds[0], max_steps=args.max_steps)
    except (ValueError, FileNotFoundError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    methods = list(args.methods)
    if len(args.rounds) > 1 and methods == DEFAULT_METHODS.split(","):
        methods = list(TABLE5_METHODS)
    refused = refuse_model_based(methods, "soccer", "use the maze")
    if refused:
        print(refused, file=sys.stderr)
        return 2
    # build every count's demos and held-out baselines (and the model) once, before forking workers; each count's
    # held-out starts exclude that count's demonstration starts (heldout_baselines is keyed by the settings)
    try:
        tasks = {d: cached_task(config, st) for d, st in per_count.items()}
    except RuntimeError as err:  # the scripted expert cannot make the demonstrations in this world
        print(f"error: {err} in the world of {args.config}", file=sys.stderr)
        return 2
    bases = {d: heldout_baselines(config, st, args.eval_starts, args.eval_seed) if args.eval_starts else None
             for d, st in per_count.items()}
    settings = per_count[demos_list[0]]
    if settings.learner == "model":
        model = cached_model(config, settings, args.cache_dir)
        print(f"transition model {model.key}: {model.n_angle}×{model.n_distance} fine cells "
              f"(measured in {model.build_s:.1f} s, cached)")
    out = args.out
    if out:
        out.mkdir(parents=True, exist_ok=True)
    for d, task in tasks.items():
        print(f"soccer: {len(task.starts)} demonstrations (start seeds {settings.demo_seed}…), expert steps to touch "
              f"{task.expert_touch_steps}, match caps {task.caps}; learner {settings.learner}; "
              f"{args.seeds} seeds × {', '.join(methods)}; rounds {args.rounds}; cap {args.max_iterations} iterations")
    json_settings = sweep_settings(args, settings, tasks, bases, base_q)
    try:
        reuse = reusable_runs(args.reuse, json_settings, config) if args.reuse else {}
    except ValueError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    all_runs = []
    plotted_seed = args.first_seed if out and len(demos_list) == 1 else None  # the run _plots shows
    for name in args.readings:
        reading = get_reading(name)
        runs = []
        for d in demos_list:
            for rounds in args.rounds:
                q_config = dataclasses.replace(base_q, rounds=rounds)
                detail_seed = plotted_seed if rounds == args.rounds[0] else None
                job = functools.partial(_job, config=config, settings=per_count[d], reading=reading,
                                        q_config=q_config, max_iterations=args.max_iterations, epsilon=args.epsilon,
                                        cache_dir=args.cache_dir, features=args.features,
                                        eval_starts=args.eval_starts, eval_seed=args.eval_seed,
                                        transfer_rounds=args.transfer_rounds, q_learner=args.q_learner,
                                        detail_seed=detail_seed, transfer_from=args.transfer_from)
                seeds = range(args.first_seed, args.first_seed + args.seeds)
                desc = f"soccer/{name}/{rounds}" + (f"/demos {d}" if len(demos_list) > 1 else "")
                done = {(m, seed): reuse[key] for m in methods for seed in seeds
                        if (key := (name, d, rounds, m, seed)) in reuse and seed != detail_seed}  # plots need detail
                if done:
                    print(f"{desc}: {len(done)} of {len(methods) * len(seeds)} runs reused from {args.reuse}")
                part = run_many(job, methods, seeds, args.jobs, desc=desc, progress=not args.no_progress,
                                backend=args.backend, address=args.address, done=done)
                for r in part:
                    r.reading = name
                    r.demos = d
                runs += part
        all_runs += runs
        print(f"\n### reading `{name}` ({'Q warm-started' if reading.warm_start else 'Q re-learned from 0'} "
              f"each iteration{features_note(args.features, args.q_learner)})\n")
        if len(demos_list) > 1:
            print(demos_table(runs, methods, tasks, bases, args.max_iterations, settings.match))
            if out:
                for d in demos_list:
                    folder = out / name / f"demos-{d}"
                    folder.mkdir(parents=True, exist_ok=True)
                    plots.iterations_boxplot([r for r in runs if r.demos == d], methods, args.max_iterations,
                                             folder / "iterations.png",
                                             f"soccer, reading '{name}', {d} demonstrations, {args.seeds} seeds")
            continue
        task, base = tasks[demos_list[0]], bases[demos_list[0]]
        if len(args.rounds) == 1:
            print(report.markdown_table(report.summarize(runs, methods), args.max_iterations))
        else:
            print(table5(runs, methods, args.rounds, args.max_iterations))
        print("\n" + outcome_line(runs, methods, len(task.starts)))
        if base is not None:
            print("\n" + heldout_section(runs, methods, args.rounds, base, task.score_caps, settings.score_factor,
                                         config.max_steps, args.transfer_from or default_transfer_from(args.state)))
        if out:
            _plots(config, settings, task, args, reading, dataclasses.replace(base_q, rounds=args.rounds[0]),
                   methods, [r for r in runs if r.rounds == args.rounds[0]], out / name)
    if len(demos_list) > 1:
        print("\n(the paper has no table of demonstrations against performance)")
        if out and args.eval_starts:
            plots.demos_vs_scoring(demos_curves(all_runs, methods, args.readings, demos_list),
                                   {d: b.expert.scored for d, b in bases.items()}, out / "demos_vs_scoring.png",
                                   f"soccer, state '{settings.state}', {args.eval_starts} held-out starts, "
                                   f"{args.seeds} seeds")
    else:
        print("\n" + (paper.table5_line() if len(args.rounds) > 1 else paper.mean_sd_line("Table 4", paper.TABLE_4)))
    if out:
        report.write_csv(all_runs, out / "runs.csv", FIELDS)
        print(f"wrote {out}/runs.csv and plots under {out}/")
    if args.json:
        report.write_json(all_runs, args.json, "soccer", json_settings, report.fields_record(FIELDS))
        print(f"wrote {args.json}")
    return 0


def demos_curves(runs, methods, readings, demos_list) -> dict:
    """Per reading and method, the held-out scored shares of each demonstration count's runs, for the plot:
    {reading: {method: [(count, [share per run]), …]}} (counts without held-out shares left out)."""
    curves = {}
    for name in readings:
        per_method = {}
        for m in methods:
            points = []
            for d in demos_list:
                shares = [r.heldout_scored for r in runs
                          if r.reading == name and r.method == m and r.demos == d and r.heldout_scored is not None]
                if shares:
                    points.append((d, shares))
            if points:
                per_method[m] = points
        curves[name] = per_method
    return curves


def demos_table(runs, methods, tasks, bases, cap, match) -> str:
    """Demonstrations vs performance: per method and demonstration count the held-out shares of the final
    policies (mean ± SD over seeds), the scoring matches, the failures (no match of ``match`` within ``cap``
    iterations) and the mean iterations of the matched runs; then the expert's and a random policy's shares."""
    lines = [
        "demonstrations vs performance: held-out shares of the final greedy policies (mean ± SD over seeds); "
        f"match score = runs that score from every demonstration start within its cap; failures = no '{match}' "
        f"match within {cap} iterations; iterations = mean ± SD of the matched runs",
        "",
        "| policy | demos | runs | held-out scored | held-out touched | transfer scored | match score | failures | "
        "iterations |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for m in methods:
        for d in tasks:
            mine = [r for r in runs if r.method == m and r.demos == d]
            if not mine:
                continue
            (s,) = report.summarize(mine, [m], baseline=m)
            its = "—" if s.mean is None else f"{s.mean:.1f}" + ("" if s.sd is None else f" ± {s.sd:.1f}")
            lines.append(f"| {m} | {d} | {len(mine)} | {_share([r.heldout_scored for r in mine])} | "
                         f"{_share([r.heldout_touched for r in mine])} | {_share([r.transfer_scored for r in mine])} | "
                         f"{sum(bool(r.match_score) for r in mine)} | {s.failures} | {its} |")
    given = {d: b for d, b in bases.items() if b is not None}
    if given:
        # the held-out starts of two counts differ only if one count's demonstrations hit the held-out stream
        same = len({tuple(b.starts.seeds) for b in given.values()}) == 1
        for d, b in (given.items() if not same else [("all", next(iter(given.values())))]):
            lines.append(f"| expert (scripted) | {d} | — | {b.expert.scored:.3f} | {b.expert.touched:.3f} | — | — | — "
                         f"| — |")
        for d, b in (given.items() if not same else [("all", next(iter(given.values())))]):
            lines.append(f"| random (seed {b.seed}) | {d} | — | {b.random.scored:.3f} | {b.random.touched:.3f} | — | "
                         f"— | — | — |")
        b = next(iter(given.values()))
        lines.append("")
        lines.append(f"held-out: {len(b.starts.starts)} random starts (start seeds {b.starts.seeds[0]}…"
                     f"{b.starts.seeds[-1]}{'' if same else ', per count'}), none a demonstration start of its count; "
                     f"score caps per count: " + "; ".join(f"{d}: {t.score_caps}" for d, t in tasks.items()))
    return "\n".join(lines)


def heldout_doc(base, args) -> dict | None:
    """The JSON's description of the held-out starts and the expert's and random policy's shares on them."""
    if base is None:
        return None
    seeds = base.starts.seeds
    ranges = {range_of_seed(s) for s in (seeds[0], seeds[-1])}
    named = ranges.pop().name if len(ranges) == 1 and None not in ranges else None
    return {"starts": len(base.starts.starts), "seed": base.seed, "start_seeds": base.starts.seeds,
            "set": named,  # the start range all the held-out starts lie in (tasks.soccer.starts), None: a user's own
            "transfer_rounds": args.transfer_rounds,  # None: each run's iterations × --rounds
            "transfer_from": args.transfer_from or default_transfer_from(args.state),
            "expert": base.expert._asdict(), "random": {**base.random._asdict(), "seed": base.seed}}


def reward_heatmaps(config, task, rewards: dict, paths: dict, path: Path, title: str) -> None:
    """ω as an 18 × 10 map (angle rows × distance columns) with the agent's and expert's cell paths; for the
    goal-aware state the slice of bearing bin 0 (robot, ball and goal lined up), paths projected onto it."""
    import matplotlib.pyplot as plt

    space = task.space
    n = len(rewards)
    fig, axes = plt.subplots(1, n, figsize=(4.0 * n, 5.2), squeeze=False)
    for ax, (method, w) in zip(axes[0], rewards.items()):
        im = ax.imshow(space.angle_distance_slice(w), cmap="viridis", aspect="auto", origin="lower")
        for cells, style, label in ((task.expert_cells[0], "-w", "expert"), (paths.get(method), "--r", "agent")):
            if cells:
                ar, dc = space.angle_distance_bins(cells)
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
    methods = [m for m in methods if m not in CLONERS]  # no ω and no Δμ history: only in the boxplot
    if not methods:
        return
    detail = detail_runs(runs, seed, methods)
    plots.delta_mu_curves({m: d.delta_mu_norms for m, d in detail.items()}, folder / "delta_mu.png",
                          f"soccer, reading '{reading.name}', seed {seed}")
    paths = {m: d.agent_path for m, d in detail.items()}
    reward_heatmaps(config, task, {m: d.omega for m, d in detail.items()}, paths, folder / "reward_map.png",
                    f"learned ω (angle × distance{''.join(f', {d} bin 0' for d in task.space.dimension_names[2:])}), "
                    f"reading '{reading.name}', seed {seed}, start 0")


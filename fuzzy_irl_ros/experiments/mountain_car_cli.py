"""``fuzzy-irl experiment mountain-car``: N seeds per method, Table-3-style report, CSV, JSON, plots.

``--rounds 100,200,300,400,500`` (more than one value) runs the proposed method with and without
fuzzy features (``dissimilarity`` and ``fuzzy``) per rounds count and prints a Table-5-style table.
"""

from __future__ import annotations

import argparse
import functools
import sys
from pathlib import Path

import numpy as np

from ..engine.methods import uses_fuzzy_features
from ..engine.qlearning import QLearningConfig
from ..engine.readings import get_reading
from . import paper, plots, report
from .cli_options import (
    add_common_options,
    add_q_learner_option,
    add_q_learning_options,
    features_note,
    positive_int,
    positive_int_list,
    refuse_model_based,
)
from .fresh_probe import probe_table
from .mountain_car import DYNAMICS, MATCH_MODES, MountainCarSetup, MountainCarTask, run_mountain_car
from .results import detail_runs
from .runner import run_many

TABLE_5_METHODS = ("dissimilarity", "fuzzy")


def add_parser(sub) -> None:
    p = sub.add_parser("mountain-car", help="the mountain car of §4.2 (paper Table 3)")
    add_common_options(p, "projection,fuzzy")
    add_q_learner_option(p)
    add_q_learning_options(p, alpha=0.1, gamma=0.99, note="; docs/method.md, Mountain car")
    p.add_argument("--rounds", type=positive_int_list, default=[100],
                   help="Q-learning rounds per IRL iteration (default 100); a comma list (e.g. 100,200,300,400,500) "
                        "runs dissimilarity and fuzzy per value and prints a Table-5-style table")
    p.add_argument("--max-steps", type=positive_int, default=200,
                   help="step cap of every episode: Q-learning rounds, greedy rollouts, demonstrations (default 200)")
    p.add_argument("--position-cells", type=positive_int, default=12, help="grid cells over position (default 12)")
    p.add_argument("--velocity-cells", type=positive_int, default=12, help="grid cells over velocity (default 12)")
    p.add_argument("--fuzzy-width", type=float, default=1.0,
                   help="triangle half-width in cells of the fuzzy features (default 1: 2×2 active cells, Fig. 4)")
    p.add_argument("--starts", type=positive_int, default=2, help="demonstration start states (default 2)")
    p.add_argument("--start-seed", type=int, default=0, help="seed of gymnasium's reset for the start states (default 0)")
    p.add_argument("--goal-position", type=float, default=None,
                   help="goal position (default gymnasium's 0.5; the paper's 0.6 is gymnasium's clip bound)")
    p.add_argument("--match", choices=MATCH_MODES, default="steps",
                   help="'steps': greedy steps within --step-tolerance of the expert's from every start (default); "
                        "'cells': same crisp-cell route (repeats collapsed)")
    p.add_argument("--step-tolerance", type=int, default=5, help="allowed |steps − expert steps| per start (default 5)")
    p.add_argument("--dynamics", choices=DYNAMICS, default="compiled",
                   help="'compiled': gymnasium's step transcribed to numba, verified bit for bit against it (default); "
                        "'gymnasium': call MountainCarEnv.step every step (much slower: docs/performance.md)")
    p.add_argument("--probe-fresh", action="store_true",
                   help="also learn every iteration's ω with Q from zero and report when that fresh learner would "
                        "first have matched (why warm starting changes the count; docs/method.md); the runs "
                        "themselves are unchanged")
    p.set_defaults(run=main)


def _job(method, seed, *, reading, q_config, setup, max_iterations, epsilon, dynamics, features="auto",
         q_learner="auto", probe_fresh=False, detail_seed=None):
    # the run of detail_seed keeps its detail for the plots (results.detail_runs)
    return run_mountain_car(method, seed, reading, q_config, setup, max_iterations, epsilon,
                            keep_detail=seed == detail_seed, dynamics=dynamics, features=features,
                            q_learner=q_learner, probe_fresh=probe_fresh)


def _setup(args) -> MountainCarSetup:
    return MountainCarSetup(position_cells=args.position_cells, velocity_cells=args.velocity_cells,
                            fuzzy_width=args.fuzzy_width, n_starts=args.starts, start_seed=args.start_seed,
                            goal_position=args.goal_position, match=args.match, step_tolerance=args.step_tolerance)


def _q_config(args, rounds) -> QLearningConfig:
    return QLearningConfig(alpha=args.alpha, gamma=args.gamma, epsilon=args.exploration, rounds=rounds,
                           max_steps=args.max_steps)


def main(args: argparse.Namespace) -> int:
    try:
        setup = _setup(args)
        configs = [_q_config(args, r) for r in args.rounds]
        task = MountainCarTask(setup, False, args.max_steps, args.gamma)
    except ValueError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    table5 = len(args.rounds) > 1
    methods = list(TABLE_5_METHODS) if table5 else list(args.methods)
    refused = refuse_model_based(methods, "the mountain car")
    if refused:
        print(refused, file=sys.stderr)
        return 2
    out = args.out
    if out:
        out.mkdir(parents=True, exist_ok=True)
    print(f"mountain car (gymnasium MountainCar-v0 dynamics, goal position ≥ {task.dynamics.goal_position}), "
          f"grid {setup.position_cells}×{setup.velocity_cells}, {setup.n_starts} start states "
          f"(expert steps {task.expert_steps}), match '{setup.match}'"
          + (f" ±{setup.step_tolerance} steps" if setup.match == "steps" else "")
          + f"; {args.seeds} seeds × {', '.join(methods)}, rounds {','.join(map(str, args.rounds))} × ≤ "
            f"{args.max_steps} steps, cap {args.max_iterations} iterations")
    all_runs = []
    note = features_note(args.features, args.q_learner)
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    for name in args.readings:
        reading = get_reading(name)
        per_rounds = {}
        for q_config in configs:
            job = functools.partial(_job, reading=reading, q_config=q_config, setup=setup,
                                    max_iterations=args.max_iterations, epsilon=args.epsilon, dynamics=args.dynamics,
                                    features=args.features, q_learner=args.q_learner,
                                    probe_fresh=args.probe_fresh, detail_seed=args.first_seed if out else None)
            runs = run_many(job, methods, seeds, args.jobs, desc=f"mountain-car/{name}/r{q_config.rounds}",
                            progress=not args.no_progress, backend=args.backend, address=args.address)
            for r in runs:
                r.reading = name
                r.rounds = q_config.rounds
            per_rounds[q_config.rounds] = runs
            all_runs += runs
            steps = sum(getattr(r, "q_steps", 0) for r in runs)
            q_s = sum(getattr(r, "q_seconds", 0.0) for r in runs)
            its = sum(len(r.delta_mu_norms) or (r.iterations or args.max_iterations) for r in runs)
            wall = sum(r.wall_s for r in runs)
            print(f"\n### reading `{name}` ({'Q warm-started' if reading.warm_start else 'Q re-learned from 0'} "
                  f"each iteration{', absorbing goal' if reading.absorbing_goal else ''}), {q_config.rounds} rounds "
                  f"per iteration{note}\n")
            print(report.markdown_table(report.summarize(runs, methods), args.max_iterations))
            print(f"\n{steps / max(q_s, 1e-12) / 1e6:.2f} M Q-steps/s, {wall / max(its, 1) * 1e3:.1f} ms per IRL "
                  f"iteration (mean over {its} iterations)")
            if args.probe_fresh:
                print("\nFresh-learner probe: each iteration's ω also learned by Q from 0 (experiments.fresh_probe)\n")
                print(probe_table(runs, methods))
            if out and not table5:
                _plots(args, reading, q_config, setup, runs, methods, out / name)
        if table5:
            print(f"\n### Table-5-style: iterations to match, reading `{name}`{note}\n")
            print(table5_markdown(per_rounds, args.max_iterations))
            if out:
                _plots(args, reading, configs[-1], setup, per_rounds[configs[-1].rounds], methods, out / name)
    print("\n" + paper.mean_sd_line("Table 3", paper.TABLE_3))
    if table5:
        print(paper.table5_line())
    if out:
        report.write_csv(all_runs, out / "runs.csv")
        print(f"wrote {out}/runs.csv and plots under {out}/")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        report.write_json(all_runs, args.json, "mountain-car",
                          {"features": args.features,
                           # only when forced: ``auto`` writes no key, so the JSON says only what was chosen
                           **({} if args.q_learner == "auto" else {"q_learner": args.q_learner}),
                           "setup": setup.to_dict(),
                           # warm_start: each reading's own (run_mountain_car takes it from the reading), so
                           # the run's "reading" says it; a single value here would be wrong for all but one
                           "q_learning": [{k: v for k, v in c.to_dict().items() if k != "warm_start"}
                                          for c in configs],
                           "dynamics": args.dynamics, "expert_steps": task.expert_steps,
                           "start_states": task.starts.tolist()})
        print(f"wrote {args.json}")
    return 0


def table5_markdown(per_rounds: dict, cap: int) -> str:
    """Rows: methods; columns: rounds per iteration; cells: mean ± SD iterations (failures)."""
    rounds = list(per_rounds)
    lines = ["| method | " + " | ".join(f"{r} rounds" for r in rounds) + " |",
             "|---|" + "---:|" * len(rounds)]
    for method in TABLE_5_METHODS:
        cells = []
        for r in rounds:
            s = report.summarize(per_rounds[r], [method], baseline=method)[0]
            cells.append(f"{report._fmt(s.mean, '.2f')} ± {report._fmt(s.sd, '.2f')} ({s.failures} failed > {cap})")
        lines.append(f"| {method} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _plots(args, reading, q_config, setup, runs, methods, folder: Path) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    plots.iterations_boxplot(runs, methods, args.max_iterations, folder / "iterations.png",
                             f"mountain car, reading '{reading.name}', {args.seeds} seeds")
    seed = args.first_seed
    detail = detail_runs(runs, seed, methods)
    plots.delta_mu_curves({m: d.delta_mu_norms for m, d in detail.items()}, folder / "delta_mu.png",
                          f"mountain car, reading '{reading.name}', seed {seed}")
    reward_maps(detail, setup, q_config, folder / "reward_map.png",
                f"learned R(s) = ω·φ(s), reading '{reading.name}', seed {seed}", features=args.features)


def reward_maps(detail: dict, setup: MountainCarSetup, q_config: QLearningConfig, path: Path, title: str,
                features: str = "auto") -> None:
    """Heat map of the learned reward over position × velocity per method, with agent and expert trajectories."""
    import matplotlib.pyplot as plt  # plots already selected the Agg backend

    n = len(detail)
    fig, axes = plt.subplots(1, n, figsize=(5.2 * n, 4.2), squeeze=False)
    for ax, (method, d) in zip(axes[0], detail.items()):
        task = MountainCarTask(setup, uses_fuzzy_features(method, features), q_config.max_steps, q_config.gamma)
        ps, vs, r = task.reward_map(np.asarray(d.omega))
        im = ax.imshow(r, origin="lower", aspect="auto", cmap="viridis",
                       extent=(ps[0], ps[-1], vs[0], vs[-1]), interpolation="nearest")
        for i, states in enumerate(task.expert_states):
            ax.plot(states[:, 0], states[:, 1], "-", color="white", lw=2.5, alpha=0.8,
                    label="expert" if i == 0 else None)
        for i, states in enumerate(getattr(d, "agent_states", []) or []):
            ax.plot(states[:, 0], states[:, 1], "--", color="red", lw=1.3, label="agent (greedy)" if i == 0 else None)
        ax.axvline(task.dynamics.goal_position, color="orange", lw=1, ls=":")
        ax.set_xlabel("position")
        ax.set_ylabel("velocity")
        status = f"matched at {d.iterations}" if d.matched else "not matched"
        ax.set_title(f"{method} ({status})")
        fig.colorbar(im, ax=ax, fraction=0.046, pad=0.04)
    axes[0][0].legend(loc="lower left", fontsize=7)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)

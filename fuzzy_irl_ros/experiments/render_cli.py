"""``fuzzy-irl render soccer``: learn (or load) a soccer policy and draw one episode as GIF + PNG.

The episode starts at a demonstration start (``--start``) or at a held-out start the run never trained on
(``--heldout K``: start K of ``tasks.soccer.starts.heldout_starts``, the starts of the experiments' held-out
evaluation); the expert's path from the same start is drawn beside the policy's (the demonstration, or the
scripted expert played out from the held-out start)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from ..engine.methods import method_names, methods_help, uses_fuzzy_q_learner
from ..engine.qlearning import QLearningConfig
from ..engine.readings import READINGS, get_reading
from .cli_options import add_features_option, add_q_learner_option, refuse_model_based


def add_parser(sub) -> None:
    render = sub.add_parser("render", help="draw an episode of a learned policy")
    envs = render.add_subparsers(dest="env", required=True)
    p = envs.add_parser("soccer", help="soccer: field, robot, ball, agent path (cyan) vs expert path (red)")
    from .soccer_cli import add_soccer_options

    p.add_argument("--method", choices=method_names(), default="fuzzy",
                   help=f"IRL method (default fuzzy): {methods_help()}")
    add_features_option(p, help="feature map: 'auto' (default) = fuzzy for the fuzzy method only, else forced for any "
                                "method")
    add_q_learner_option(p, help="Q-learner: 'auto' (default) = the one that goes with the feature map, 'crisp' "
                                 "(tabular over the cells) or 'fuzzy' (membership-weighted) forced")
    p.add_argument("--seed", type=int, default=0, help="IRL seed (default 0)")
    p.add_argument("--reading", choices=tuple(READINGS), default="ours", help="decision set (default ours)")
    p.add_argument("--start", type=int, default=0, help="which demonstration start to draw (default 0)")
    p.add_argument("--heldout", type=int, default=None, metavar="K",
                   help="draw held-out start K instead (0-based, the experiments' --eval-starts order)")
    p.add_argument("--rounds", type=int, default=None,
                   help="Q-learning rounds per IRL iteration (default: the state's, as for experiment soccer)")
    p.add_argument("--max-iterations", type=int, default=150, help="IRL iteration cap (default 150)")
    p.add_argument("--policy", type=Path, default=None,
                   help="load Q from this JSON (written by an earlier render as policy.json) instead of learning")
    p.add_argument("--fps", type=float, default=10.0, help="GIF frame rate (default 10)")
    p.add_argument("--out", type=Path, default=Path("render_soccer"), help="output folder (default render_soccer)")
    add_soccer_options(p)
    p.set_defaults(run=main)


def main(args: argparse.Namespace) -> int:
    from ..envs.soccer.render import render_state, save_gif, save_png
    from ..tasks.soccer.baselines import ExpertPolicy
    from ..tasks.soccer.match import scored
    from ..tasks.soccer.policy import play_out, soccer_agent
    from ..tasks.soccer.starts import HELDOUT_SEED, heldout_starts
    from ..tasks.soccer.worlds import PymunkWorlds
    from .soccer import DEFAULT_ROUNDS, cached_task, run_soccer
    from .soccer_cli import settings_from

    refused = refuse_model_based([args.method], "soccer", "use the maze") if not args.policy else None
    if refused:
        print(refused, file=sys.stderr)
        return 2
    try:
        config, settings = settings_from(args)
        task = cached_task(config, settings)
    except (ValueError, FileNotFoundError, RuntimeError) as err:  # a bad world file, or a world without demos
        print(f"error: {err}", file=sys.stderr)
        return 2
    if not 0 <= args.start < len(task.starts):
        print(f"error: --start must be in 0..{len(task.starts) - 1}", file=sys.stderr)
        return 2
    if args.heldout is not None and args.heldout < 0:
        print("error: --heldout must be >= 0", file=sys.stderr)
        return 2
    rounds = DEFAULT_ROUNDS[settings.state] if args.rounds is None else args.rounds
    args.out.mkdir(parents=True, exist_ok=True)
    if args.policy:
        doc = json.loads(args.policy.read_text())
        q, method = np.asarray(doc["q"]), doc["method"]
        features = doc.get("features", "auto")  # policies written before --features: the paper's pairing
        q_learner = doc.get("q_learner", "auto")  # … and before --q-learner: the Q-learner of the feature map
        print(f"loaded policy {args.policy} ({method}" + ("" if features == "auto" else f", {features} features")
              + ("" if q_learner == "auto" else f", {q_learner} Q-learner") + ")")
    else:
        q_config = QLearningConfig(alpha=args.alpha, gamma=args.gamma, epsilon=args.exploration,
                                   rounds=rounds, max_steps=args.max_steps)
        r = run_soccer(config, settings, args.method, args.seed, get_reading(args.reading), q_config,
                       args.max_iterations, keep_detail=True, outcome=False, cache_dir=args.cache_dir,
                       features=args.features, q_learner=args.q_learner)
        q, method, features, q_learner = np.asarray(r.q), args.method, args.features, args.q_learner
        print(f"{method}, seed {args.seed}, reading {args.reading}: "
              f"{'matched at iteration ' + str(r.iterations) if r.matched else 'no match within the cap'}")
        (args.out / "policy.json").write_text(json.dumps({"method": method, "features": features,
                                                          "q_learner": q_learner, "seed": args.seed, "q": r.q,
                                                          "omega": r.omega, "iterations": r.iterations}))
    agent = soccer_agent(task, QLearningConfig(), uses_fuzzy_q_learner(method, q_learner, features), args.seed)
    if agent.q.shape != np.shape(q):
        print(f"error: the policy's Q has shape {np.shape(q)}, this task's is {agent.q.shape} (--state?)",
              file=sys.stderr)
        return 2
    agent.q[:] = q
    worlds = PymunkWorlds(config, space=task.space)
    if args.heldout is None:
        start, where = task.starts[args.start], f"demonstration start {args.start}"
        expert_xy = [tuple(p[:2]) for p in task.demos[args.start].robot_pose]
    else:
        start = heldout_starts(config, args.heldout + 1, task.starts, HELDOUT_SEED).starts[args.heldout]
        where = f"held-out start {args.heldout}"
        expert = play_out(ExpertPolicy(worlds), worlds, task, [start], config.max_steps)[0]
        expert_xy = [tuple(f.robot[:2]) for f in expert.infos + expert.after]
    roll = play_out(agent, worlds, task, [start], config.max_steps)[0]
    played = roll.infos + roll.after  # Frame(robot, ball, reason) per step
    frames = []
    for t, frame in enumerate(played):
        agent_xy = [tuple(f.robot[:2]) for f in played[: t + 1]]
        frames.append(render_state(config, frame.robot, frame.ball, agent_xy, expert_xy, px_per_m=160.0))
    name = f"soccer_{method}_seed{args.seed}" + ("" if args.heldout is None else f"_heldout{args.heldout}")
    gif = save_gif(frames, str(args.out / f"{name}.gif"), fps=args.fps)
    png = save_png(frames[-1], str(args.out / f"{name}.png"))
    print(f"episode from {where}: {len(roll.actions)} steps, ball {'touched' if roll.absorbed else 'not touched'}, "
          f"{'goal' if scored(roll) else 'no goal'}; wrote {gif} and {png}")
    return 0

"""``fuzzy-irl``: experiments, rendering, and every ROS node under one command."""

from __future__ import annotations

import argparse
import importlib
import sys

from .executables import NODE_EXECUTABLES

NODES = tuple(NODE_EXECUTABLES)


def build_parser() -> argparse.ArgumentParser:
    from .experiments import EXPERIMENTS

    parser = argparse.ArgumentParser(
        prog="fuzzy-irl",
        description="Ensemble-fuzzy inverse reinforcement learning: experiments and ROS 2 nodes.",
        epilog=f"ROS nodes: fuzzy-irl {{{','.join(NODES)}}} [--ros-args ...]",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    experiment = sub.add_parser("experiment", help="reproduce a paper experiment")
    envs = experiment.add_subparsers(dest="env", required=True)
    for module in EXPERIMENTS.values():
        importlib.import_module(f".experiments.{module}", __package__).add_parser(envs)
    importlib.import_module(".experiments.render_cli", __package__).add_parser(sub)
    importlib.import_module(".bagio.bag_cli", __package__).add_parser(sub)
    _add_demo_parser(sub)
    _add_run_parser(sub)
    _add_chaos_parser(sub)
    return parser


def _add_chaos_parser(sub) -> None:
    from .graph import chaos

    p = sub.add_parser("chaos", help="the node graph under faults at random moments (kill, freeze, late restart); "
                                     "exit 0 only if every run matched as undisturbed")
    chaos.add_arguments(p)
    p.set_defaults(run=chaos.run)


def _add_run_parser(sub) -> None:
    from .graph import run_client

    p = sub.add_parser("run", help="start an IRL run on a running coordinator (its irl/run action), follow it, "
                                   "Ctrl-C cancels")
    run_client.add_arguments(p)
    p.set_defaults(run=run_client.run)


def _add_demo_parser(sub) -> None:
    from .graph import demo

    p = sub.add_parser("demo", help="run the ROS node graph (simulator, expert_player, learner, coordinator, "
                                    "recorder) until the learner matches the expert")
    demo.add_arguments(p)
    p.set_defaults(run=demo.run)


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] in NODES:
        node = importlib.import_module(f".nodes.{argv[0]}", __package__)
        return node.main([f"fuzzy-irl {argv[0]}", *argv[1:]]) or 0
    if argv and argv[0] == "bag":
        return importlib.import_module(".bagio.bag_cli", __package__).main(argv[1:])
    args = build_parser().parse_args(argv)
    from .envs.maze import MazeMapError

    try:
        return args.run(args)
    except MazeMapError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())

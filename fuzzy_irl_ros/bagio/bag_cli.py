"""``fuzzy-irl bag recover IN OUT``: the command-line face of :mod:`fuzzy_irl_ros.bagio.recover`.

Prints one line on success (exit 0) and one ``error: ...`` line on failure (exit 2); the reader's per-chunk
warnings are summed up in that line instead of printed one by one. ``fuzzy-irl bag ...`` is dispatched to
:func:`main` before the experiments' parsers are built (they import numba: seconds of start-up).
"""

from __future__ import annotations

import argparse
import logging
import sys

__all__ = ["add_parser", "main"]


def add_parser(sub) -> None:
    _add_tools(sub.add_parser("bag", help="bag tools (rosbag2 MCAP)"))


def main(argv: list[str]) -> int:
    """``fuzzy-irl bag ARGS``."""
    parser = argparse.ArgumentParser(prog="fuzzy-irl bag", description="bag tools (rosbag2 MCAP)")
    _add_tools(parser)
    args = parser.parse_args(argv)
    return args.run(args)


def _add_tools(bag: argparse.ArgumentParser) -> None:
    tools = bag.add_subparsers(dest="bag_command", required=True)
    p = tools.add_parser(
        "recover", help="copy what survives in a bag (recorder killed, disk full, damaged file) into a new, "
                        "closed bag that rosbags and the mcap library read",
        description="Scan IN (a bag directory or .mcap file) record by record and write its complete chunks' "
                    "messages into the new bag directory OUT. Exit 0 on success, 2 with one 'error:' line if "
                    "IN keeps nothing or OUT cannot be written.")
    p.add_argument("input", metavar="IN", help="bag directory or .mcap file")
    p.add_argument("output", metavar="OUT", help="new bag directory (must not exist, or be empty)")
    p.set_defaults(run=_run_recover)


class _Quiet(logging.Handler):
    def emit(self, record) -> None:  # the report counts what the warnings would say
        pass


def _run_recover(args: argparse.Namespace) -> int:
    from .errors import BagError
    from .recover import recover

    log = logging.getLogger("fuzzy_irl_ros.bagio")
    quiet, propagate = _Quiet(), log.propagate
    log.addHandler(quiet)
    log.propagate = False
    try:
        report = recover(args.input, args.output)
    except BagError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    finally:
        log.removeHandler(quiet)
        log.propagate = propagate
    print(f"bag recover: {report.summary()}")
    return 0

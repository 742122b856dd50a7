"""Fill numba's on-disk cache of every compiled kernel once, before many processes need it.

    python -m fuzzy_irl_ros.experiments.warm

The kernels are compiled on first call and cached beside their source (``__pycache__/*.nb[ic]``). A fresh
checkout has no cache, and each process that needs a kernel compiles it itself: the test suite's workers,
started together, would each compile the same kernels (minutes of CPU on two cores). This runs a tiny version
of every experiment — each domain's update rules, feature maps, Q-learners, state spaces, learners and the
held-out play-outs — in one process, so that every later process loads the kernels instead. With a warm cache it
takes a few seconds. Outputs go to a temporary folder and are thrown away.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import io
import sys
import tempfile
import time

SMALL = ["--seeds", "1", "--max-iterations", "2", "--jobs", "1", "--no-progress"]

#: (experiment, extra options): together they call every kernel and every kernel variant
RUNS = (
    ("maze", ["--readings", "paper,ours,extended", "--methods", "projection,ensemble,dissimilarity,fuzzy,maxent"]),
    ("maze", ["--readings", "ours", "--methods", "projection", "--features", "fuzzy"]),
    ("mountain-car", ["--readings", "paper,ours", "--methods", "projection,fuzzy"]),
    ("mountain-car", ["--readings", "ours", "--methods", "projection", "--features", "fuzzy", "--q-learner", "crisp"]),
    ("mountain-car", ["--readings", "ours", "--methods", "projection", "--features", "onehot", "--q-learner", "fuzzy"]),
    ("soccer", ["--readings", "paper,ours", "--methods", "projection,fuzzy", "--eval-starts", "2"]),
    ("soccer", ["--readings", "ours", "--methods", "projection", "--features", "fuzzy", "--q-learner", "crisp",
                "--eval-starts", "0"]),
    ("soccer", ["--readings", "ours", "--methods", "projection", "--features", "onehot", "--q-learner", "fuzzy",
                "--eval-starts", "0"]),
    ("soccer", ["--state", "goal", "--match", "score", "--readings", "ours", "--methods", "fuzzy,cloning",
                "--eval-starts", "2"]),
    ("soccer", ["--learner", "pymunk", "--readings", "paper,ours", "--methods", "projection,fuzzy",
                "--eval-starts", "0"]),
    ("soccer", ["--learner", "pymunk", "--readings", "ours", "--methods", "projection", "--features", "fuzzy",
                "--q-learner", "crisp", "--eval-starts", "0"]),
    ("soccer", ["--state", "kick", "--match", "score", "--readings", "ours", "--methods", "fuzzy,knn",
                "--eval-starts", "2"]),
)


def _experiment_parser() -> argparse.ArgumentParser:
    from . import EXPERIMENTS

    parser = argparse.ArgumentParser(prog="fuzzy-irl experiment")
    envs = parser.add_subparsers(dest="env", required=True)
    for module in EXPERIMENTS.values():
        importlib.import_module(f".{module}", __package__).add_parser(envs)
    return parser


def main(argv=None) -> int:
    parser = _experiment_parser()
    t0 = time.monotonic()
    with tempfile.TemporaryDirectory(prefix="fuzzy_irl_ros_warm_") as tmp:
        for k, (experiment, extra) in enumerate(RUNS):
            out = io.StringIO()
            with contextlib.redirect_stdout(out):
                args = parser.parse_args([experiment, *SMALL, *extra, "--out", f"{tmp}/{k}",
                                          "--json", f"{tmp}/{k}.json"])
                code = args.run(args)
            if code != 0:
                print(f"warm: fuzzy-irl experiment {experiment} {' '.join(extra)} exited {code}:\n"
                      f"{out.getvalue()[-2000:]}", file=sys.stderr)
                return 1
    print(f"warm: every kernel compiled or loaded from numba's cache in {time.monotonic() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())

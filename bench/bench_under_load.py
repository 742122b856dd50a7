"""The demo graph and the kill tests beside two CPU hogs: do they still pass, and how much slower are they?

    .venv/bin/python bench/bench_under_load.py [--rounds 1] [--hogs 2] [--out FILE]

Two conditions, each the same pytest selection — the demo graph's end-to-end tests (test/graph/test_graph_e2e.py:
the paper's task and the goal-aware task to their match) and ``kill -9`` of each node mid-run
(test/graph/test_graph_assembly.py ``kill_9``) — run with 2 workers:

* ``quiet``  the tests alone (whatever else the machine runs: the load average is printed beside);
* ``hogs``   plus ``--hogs`` processes of ``yes > /dev/null``, each a busy core's worth of CPU.

Per round and condition: passed/failed, the wall time of the selection, the load average at its end. Then the
ratio of the medians, hogs to quiet (the ceiling is the quiet run of the same round). Rounds alternate the order
so a drift of the machine's load affects both. Lines go to stdout and to ``--out`` (default
``runs/bench/bench_under_load.txt``).
"""

from __future__ import annotations

import argparse
import os
import re
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SELECTION = ["test/graph/test_graph_e2e.py", "test/graph/test_graph_assembly.py", "-k",
             "kill_9 or scores_like_the_expert or matches_expert"]


def _run_tests() -> tuple[bool, float, str]:
    t0 = time.monotonic()
    out = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-n", "2", *SELECTION],
                         cwd=ROOT, capture_output=True, text=True, timeout=1800)
    wall = time.monotonic() - t0
    summary = next((line for line in reversed(out.stdout.splitlines()) if re.search(r"\d+ (passed|failed)", line)),
                   out.stdout[-200:])
    return out.returncode == 0, wall, summary.strip("= ")


def _condition(hogs: int) -> tuple[bool, float, str, float]:
    procs = [subprocess.Popen(["yes"], stdout=subprocess.DEVNULL) for _ in range(hogs)]
    try:
        ok, wall, summary = _run_tests()
    finally:
        for p in procs:
            p.kill()
            p.wait()
    return ok, wall, summary, os.getloadavg()[0]


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--rounds", type=int, default=1)
    p.add_argument("--hogs", type=int, default=2)
    p.add_argument("--out", type=Path, default=ROOT / "runs" / "bench" / "bench_under_load.txt")
    args = p.parse_args(argv)
    lines = [f"bench_under_load: {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, {os.cpu_count()} cores, "
             f"selection: pytest -n 2 {' '.join(SELECTION)}"]
    print(lines[0], flush=True)
    walls: dict[str, list[float]] = {"quiet": [], "hogs": []}
    all_ok = True
    for r in range(args.rounds):
        order = ("quiet", "hogs") if r % 2 == 0 else ("hogs", "quiet")
        for name in order:
            ok, wall, summary, load = _condition(args.hogs if name == "hogs" else 0)
            all_ok &= ok
            walls[name].append(wall)
            line = f"round {r + 1} {name:5s}: {'ok' if ok else 'FAILED'} ({summary}), {wall:.1f} s wall, load {load:.1f}"
            print(line, flush=True)
            lines.append(line)
    q, h = statistics.median(walls["quiet"]), statistics.median(walls["hogs"])
    lines.append(f"median wall: quiet {q:.1f} s, beside {args.hogs} hogs {h:.1f} s: {h / q:.2f}x the quiet run")
    print(lines[-1])
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text("\n".join(lines) + "\n")
    return 0 if all_ok else 1


if __name__ == "__main__":
    sys.exit(main())

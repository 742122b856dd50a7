"""Time for the demo node graph to match the expert (fuzzy_irl_ros.graph.demo), N runs.

    .venv/bin/python bench/bench_graph_demo.py [--seeds 0,1,2] [demo args...]

Each run is a fresh loopback domain and output folder under runs/bench_graph_demo/; prints
per run: matched, iterations, wall time, the learner's median lockstep steps/s (from its
per-iteration log lines), and the medians.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from fuzzy_irl_ros.graph import demo  # noqa: E402


def main() -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--seeds", default="0")
    known, rest = p.parse_known_args()
    rows = []
    for seed in [int(s) for s in known.seeds.split(",")]:
        out = Path("runs/bench_graph_demo") / f"seed{seed}_{time.strftime('%H%M%S')}"
        dp = argparse.ArgumentParser()
        demo.add_arguments(dp)
        args = dp.parse_args(["--out", str(out), "--seed", str(seed), "--quiet", *rest])
        t0 = time.monotonic()
        code = demo.run(args)
        wall = time.monotonic() - t0
        s = json.loads((out / "summary.json").read_text())
        rates = s.get("learner_steps_per_s") or []
        sps = statistics.median(rates) if rates else float("nan")
        rows.append((seed, s["matched"], s["iterations"], wall, sps))
        print(f"seed {seed}: matched={s['matched']} iterations={s['iterations']} wall={wall:.1f} s "
              f"learner {sps:.0f} steps/s ({s.get('worlds')} worlds) (exit {code})", flush=True)
    walls = [r[3] for r in rows if r[1]]
    rates = [r[4] for r in rows if r[4] == r[4]]
    rate = f"; median learner {statistics.median(rates):.0f} steps/s" if rates else ""
    print(f"matched {len(walls)}/{len(rows)}; median time to match {statistics.median(walls):.1f} s{rate}" if walls
          else f"matched 0/{len(rows)}{rate}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

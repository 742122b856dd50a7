"""Does watching a run slow it? The demo graph's time to match without and with ``live_view``.

    .venv/bin/python bench/bench_live_view.py [--rounds 3] [--task paper] [--seed 0] [--out FILE]

Three conditions, each run of the same deterministic demo (``fuzzy_irl_ros.graph.demo``, same seed: the
same iterations, the same work):

* ``without``   the demo graph alone;
* ``view``      plus a ``live_view`` node (no client connected: what a user pays for having it running);
* ``view+client`` plus a Foxglove WebSocket client subscribed to every channel the live view serves
  (the worst case: every frame built, encoded and sent). The client, in this process, counts what it
  receives without decoding it (a viewer's own work is not the live view's cost).

The conditions run interleaved, round by round, in a rotating order, so a drift in the machine's load
affects them alike. Per run: matched, iterations, wall time (the demo's own measure, start to match), the
CPU time of all the run's processes (the nodes are this process's children: ``RUSAGE_CHILDREN`` before and
after; CPU time per unit of work hardly depends on what else runs, wall time does), the live view's own CPU
time since its start-up (it logs it when it stops) and, with a client, the scene messages per second it
received (SceneUpdates: the frames, the rollouts' replay, the field now and then). Then per condition the median wall time and its
ratio to ``without``. Lines go to stdout and to ``--out`` (default ``runs/bench/bench_live_view_<task>.txt``).
"""

from __future__ import annotations

import argparse
import json
import resource
import socket
import statistics
import sys
import tempfile
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from fuzzy_irl_ros.graph import demo  # noqa: E402
from fuzzy_irl_ros.liveview import channels as ch  # noqa: E402

CONDITIONS = ("without", "view", "view+client")
SERVED = [ch.SCENE, ch.TF, ch.OMEGA_IMAGE, ch.OMEGA, ch.ITERATIONS, ch.RUN, ch.ROLLOUTS, ch.SIMULATOR]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Watcher(threading.Thread):
    """Connects to the live view as soon as it serves, subscribes to everything, and counts."""

    def __init__(self, port: int):
        super().__init__(daemon=True)
        self.port, self.client, self.done = port, None, threading.Event()
        self.connected_at = None

    def run(self) -> None:
        from fuzzy_irl_ros.liveview.wire import FoxgloveClient

        while not self.done.is_set():
            try:
                self.client = FoxgloveClient(f"ws://127.0.0.1:{self.port}", timeout=2.0, decode=False)
                self.client.subscribe(SERVED, timeout=10.0)
                self.connected_at = time.monotonic()
                return
            except Exception:
                self.client = None
                time.sleep(0.2)

    def scene_hz(self) -> float:
        c = self.client
        if c is None or self.connected_at is None:
            return float("nan")
        frames = [t for t, _, _ in c.messages[ch.SCENE]]  # frames, replaying rollouts, the field now and then
        return (len(frames) - 1) / (frames[-1] - frames[0]) if len(frames) > 1 else float("nan")

    def close(self) -> None:
        self.done.set()
        if self.client is not None:
            self.client.close()


def one_run(condition: str, task: str, seed: int, folder: Path) -> dict:
    port = free_port()
    order, commands = demo.NODES_ORDER, demo.node_commands
    watcher = None
    if condition != "without":
        demo.NODES_ORDER = (*order[:-1], "live_view", order[-1])  # before the player starts the run
        demo.node_commands = lambda *a: {**commands(*a), "live_view": ["-p", f"port:={port}"]}
    if condition == "view+client":
        watcher = Watcher(port)
        watcher.start()
    out = folder / f"{condition}_{time.strftime('%H%M%S')}"
    p = argparse.ArgumentParser()
    demo.add_arguments(p)
    args = p.parse_args(["--out", str(out), "--task", task, "--seed", str(seed), "--quiet", "--no-plots"])
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    try:
        code = demo.run(args)
    finally:
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        demo.NODES_ORDER, demo.node_commands = order, commands
        if watcher is not None:
            watcher.close()
    s = json.loads((out / "summary.json").read_text())
    row = {"condition": condition, "exit": code, "matched": s["matched"], "iterations": s["iterations"],
           "wall_s": s["wall_s"], "scene_hz": watcher.scene_hz() if watcher else None,
           "cpu_s": (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)}
    if condition != "without":
        log = (out / "logs" / "live_view.log").read_text()
        row["live_view_summary"] = log.strip().splitlines()[-1].split("]: ", 1)[-1] if log.strip() else ""
    return row


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--task", default="paper", choices=tuple(demo.TASKS))
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default=None, help="default runs/bench/bench_live_view_<task>.txt")
    a = ap.parse_args()
    a.out = a.out or f"runs/bench/bench_live_view_{a.task}.txt"
    lines = []

    def say(text: str) -> None:
        print(text, flush=True)
        lines.append(text)

    import os

    load = os.getloadavg()
    say(f"bench_live_view: task {a.task}, seed {a.seed}, {a.rounds} rounds x {len(CONDITIONS)} conditions, "
        f"interleaved; {time.strftime('%Y-%m-%d %H:%M')}, load average {load[0]:.1f} {load[1]:.1f} {load[2]:.1f}, "
        f"{os.cpu_count()} CPUs")
    rows = []
    with tempfile.TemporaryDirectory(prefix="bench_live_view_") as tmp:
        for r in range(a.rounds):
            k = r % len(CONDITIONS)
            for condition in CONDITIONS[k:] + CONDITIONS[:k]:
                row = one_run(condition, a.task, a.seed, Path(tmp))
                rows.append(row)
                hz = f", client got {row['scene_hz']:.1f} scene messages/s" if row["scene_hz"] else ""
                view = f"; live_view: {row['live_view_summary']}" if row.get("live_view_summary") else ""
                say(f"round {r + 1} {condition:12s} matched={row['matched']} iterations={row['iterations']} "
                    f"wall={row['wall_s']:.1f} s, processes' CPU {row['cpu_s']:.1f} s{hz}{view}")
    base = statistics.median(x["wall_s"] for x in rows if x["condition"] == "without")
    base_cpu = statistics.median(x["cpu_s"] for x in rows if x["condition"] == "without")
    for condition in CONDITIONS:
        walls = sorted(x["wall_s"] for x in rows if x["condition"] == condition)
        cpus = sorted(x["cpu_s"] for x in rows if x["condition"] == condition)
        med, cpu = statistics.median(walls), statistics.median(cpus)
        paired = [100.0 * (x["wall_s"] / w["wall_s"] - 1.0) for x, w in zip(
            [x for x in rows if x["condition"] == condition], [x for x in rows if x["condition"] == "without"])]
        say(f"{condition:12s} wall median {med:.1f} s (runs {', '.join(f'{w:.1f}' for w in walls)}), "
            f"{100.0 * (med / base - 1.0):+.1f} % against without; per round against that round's without: "
            f"{', '.join(f'{d:+.0f}' for d in paired)} %, median {statistics.median(paired):+.1f} %; "
            f"processes' CPU median {cpu:.1f} s (runs {', '.join(f'{c:.1f}' for c in cpus)}), "
            f"{100.0 * (cpu / base_cpu - 1.0):+.1f} %")
    load = os.getloadavg()
    say(f"load average at the end {load[0]:.1f} {load[1]:.1f} {load[2]:.1f}")
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    Path(a.out).write_text("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())

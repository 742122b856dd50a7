"""``fuzzy-irl chaos``: the node graph under faults at random moments; exit 0 only if every invariant held.

    fuzzy-irl chaos --seed S --duration-s N [--fault-rate F] [--nodes simulator,learner,...]
                    [--kinds kill,freeze,late_restart] [--fault NODE:KIND@ITERATION+SECONDS ...]
                    [--task goal|paper] [--out DIR] [--reference FILE]

The graph of ``fuzzy-irl demo`` (simulator, learner, coordinator, recorder, expert_player; each a process of
its own on a loopback domain reserved for this run, seed S) runs for N seconds. Run after run: when one ends, the
next is started with the irl/run action (the same settings). Meanwhile, at random moments drawn from S (about F a
minute, :class:`~fuzzy_irl_ros.graph.faults.FaultPlan`), a random node is killed with SIGKILL and restarted,
frozen with SIGSTOP for a few seconds and resumed, or killed and restarted late. ``--fault`` adds faults tied to
an iteration (``simulator:kill@4+0.2``: kill the simulator 0.2 s after the request of iteration 4 was sent), so
that a fault lands inside an iteration rather than on its boundary.

Before, an undisturbed run of the same graph and seed gives the reference (``OUT/reference.json``; ``--reference``
reuses one made with the same settings). Invariants (:class:`~fuzzy_irl_ros.graph.faults.Verdict`): every run ends
``matched`` at the reference's iteration with the reference's ‖Δμ‖ in every iteration (each counted exactly once,
from the coordinator's checkpoint); each node's memory grows by at most 10 % from the first to the last quarter; every
run bag reads (a killed recorder's bag after ``fuzzy-irl bag recover``: a restarted recorder writes the next bag,
``OUT/run_bag_<k>``). The summary — faults by kind with their recovery times (from the fault to the next counted
iteration), iterations lost, memory per node — is the command's last lines and ``OUT/chaos_summary.txt``.

The harness keeps the graph fed as a user would: when the coordinator waits for demonstrations and the player has
finished (a restarted coordinator whose run had ended), the player replays the bag again.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

from .faults import KINDS, NODES, FaultPlan, FaultRecord, RunRecord, Verdict, parse_scripted, summary_lines

#: a process's memory counts from this many seconds after its start (imports, worlds and caches built)
WARM_S = 15.0
#: how long a run may go on after ``--duration-s`` to reach its end (it is counted only once it has ended)
FINISH_S = 300.0


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--seed", type=int, default=0, help="seed of the graph (learner, coordinator) and of the faults")
    p.add_argument("--duration-s", type=float, default=120.0, help="how long faults are injected (s)")
    p.add_argument("--fault-rate", type=float, default=2.0, help="random faults a minute (default 2)")
    p.add_argument("--nodes", default=",".join(NODES), help=f"nodes to disturb (default {','.join(NODES)})")
    p.add_argument("--kinds", default=",".join(KINDS), help=f"fault kinds (default {','.join(KINDS)})")
    p.add_argument("--fault", action="append", default=[], metavar="NODE:KIND@ITERATION+SECONDS",
                   help="a fault tied to an iteration (repeatable), e.g. simulator:kill@4+0.2")
    p.add_argument("--task", default="goal", choices=("goal", "paper"), help="the demo task (default goal)")
    p.add_argument("--out", type=Path, default=None, help="output folder (default runs/chaos_<time>)")
    p.add_argument("--reference", type=Path, default=None,
                   help="the undisturbed run's reference.json to reuse (its settings must be this run's)")
    p.add_argument("--timeout", type=float, default=900.0, help="wall-clock cap of the undisturbed run (s)")


def run(args) -> int:
    try:
        scripted = [parse_scripted(t) for t in args.fault]
        plan = FaultPlan(args.seed, args.duration_s, args.fault_rate, _names(args.nodes, NODES, "--nodes"),
                         _names(args.kinds, tuple(KINDS), "--kinds"), scripted=scripted)
    except ValueError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    out = (args.out or Path(f"runs/chaos_{time.strftime('%Y%m%d_%H%M%S')}")).resolve()
    out.mkdir(parents=True, exist_ok=True)
    settings = {"task": args.task, "seed": args.seed}
    try:
        reference = _reference(args, out, settings)
    except ValueError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    if reference is None:
        print("error: the undisturbed run did not match; nothing to compare a disturbed run with", file=sys.stderr)
        return 1
    print(f"chaos: undisturbed run matched at iteration {len(reference)}; {len(plan.faults)} faults planned over "
          f"{args.duration_s:g} s", flush=True)
    for f in plan.faults:
        print(f"  planned: {f.describe()}", flush=True)
    verdict = Verdict(len(reference), reference)
    graph = Graph(args, out / "disturbed")
    try:
        graph.run(plan, verdict, args.duration_s)
    finally:
        graph.close()
    verdict.bags = graph.read_bags()
    lines = summary_lines(verdict)
    (out / "chaos_summary.txt").write_text("\n".join(lines) + "\n")
    print("\n".join(lines), flush=True)
    return 0 if not verdict.problems() else 1


def _names(text: str, allowed: tuple, option: str) -> tuple:
    names = tuple(t.strip() for t in text.split(",") if t.strip())
    bad = [n for n in names if n not in allowed]
    if bad or not names:
        raise ValueError(f"{option}: {', '.join(bad) or 'none given'}; choose from {', '.join(allowed)}")
    return names


def _reference(args, out: Path, settings: dict) -> list | None:
    """The undisturbed run's [(iteration, ‖Δμ‖)]: from ``--reference`` (same settings) or a run of its own."""
    if args.reference is not None:
        try:
            doc = json.loads(Path(args.reference).read_text())
            if doc["settings"] != settings:
                raise ValueError(f"made with {doc['settings']}, this run is {settings}")
            return [tuple(h) for h in doc["history"]]
        except (OSError, ValueError, KeyError, TypeError) as err:
            raise ValueError(f"--reference {args.reference}: {err}") from None
    graph = Graph(args, out / "undisturbed")
    try:
        record = graph.run_once(args.timeout)
    finally:
        graph.close()
    if record is None or record.phase != "matched":
        return None
    (out / "reference.json").write_text(json.dumps({"settings": settings, "history": record.history}, indent=1))
    return record.history


class Graph:
    """The graph's processes on a domain of their own, a monitor node, and the faults' hands on the processes."""

    def __init__(self, args, folder: Path):
        from ..rosenv import loopback_env, unique_domain_id
        from .demo import TASKS, apply_task_defaults

        self.folder = folder
        (folder / "logs").mkdir(parents=True, exist_ok=True)
        for stale in ("coordinator_checkpoint.json", "learner_state.json"):
            (folder / stale).unlink(missing_ok=True)
        demo_args = argparse.Namespace(task=args.task, method="fuzzy", crisp=False, rounds=None, max_steps=None,
                                       max_iterations=None, physics=None, demos=3, worlds=8, seed=args.seed, bag=None)
        apply_task_defaults(demo_args)
        self.demo_args, self.task = demo_args, TASKS[args.task]
        self.domain = unique_domain_id()
        self.env = {**loopback_env(self.domain), "ROS_HOME": str(folder / "ros_home")}
        self.procs: dict[str, subprocess.Popen] = {}
        self.frozen: set = set()
        self.started_at: dict[str, float] = {}  # node → when its current process started (s since t0)
        self.bag_index = 0
        self.lock = threading.RLock()
        self.t0 = time.monotonic()
        self.monitor = None

    # ------------------------------------------------------------------ processes
    def _command(self, name: str) -> list[str]:
        from ..resources import data_path
        from .demo import _exe, node_commands

        cmds = node_commands(self.demo_args, self.folder, data_path("bags", "soccer_expert_demo"))
        argv = list(cmds[name])
        if name == "recorder":
            argv = [a.replace(str(self.folder / "run_bag"), str(self.folder / f"run_bag_{self.bag_index}"))
                    for a in argv]
        return [_exe(), name, "--ros-args", *argv]

    def start(self, name: str) -> None:
        with self.lock:
            if name == "recorder":
                self.bag_index += 1
            log = open(self.folder / "logs" / f"{name}.log", "a")
            log.write(f"---- started at {time.monotonic() - self.t0:.1f} s ----\n")
            log.flush()
            self.started_at[name] = time.monotonic() - self.t0
            self.procs[name] = subprocess.Popen(self._command(name), env=self.env, stdout=log,
                                                stderr=subprocess.STDOUT)
            log.close()

    def kill(self, name: str) -> None:
        with self.lock:
            p = self.procs.get(name)
            if p is not None and p.poll() is None:
                if name in self.frozen:
                    p.send_signal(signal.SIGCONT)
                    self.frozen.discard(name)
                p.kill()
                p.wait(10)

    def freeze(self, name: str, on: bool) -> None:
        with self.lock:
            p = self.procs.get(name)
            if p is not None and p.poll() is None:
                p.send_signal(signal.SIGSTOP if on else signal.SIGCONT)
                (self.frozen.add if on else self.frozen.discard)(name)

    def start_all(self) -> None:
        from .demo import NODES_ORDER

        for name in NODES_ORDER:
            if name == "expert_player":
                time.sleep(1.0)  # the recorder and the coordinator subscribe first
            self.start(name)

    def close(self) -> None:
        """SIGINT every node, the recorder last (its bag closed after the others' last messages)."""
        with self.lock:
            for name in list(self.frozen):
                self.freeze(name, False)
            order = [n for n in self.procs if n != "recorder"] + (["recorder"] if "recorder" in self.procs else [])
            for name in order:
                p = self.procs[name]
                if p.poll() is None:
                    p.send_signal(signal.SIGINT)
                    try:
                        p.wait(15)
                    except subprocess.TimeoutExpired:
                        p.kill()
                        p.wait(5)
        if self.monitor is not None:
            self.monitor.close()
            self.monitor = None
        from ..rosenv import release_domain_id

        release_domain_id(self.domain)

    def rss(self, now: float) -> dict:
        """Each node's resident memory (bytes), for the processes up at least :data:`WARM_S` (a process still
        importing and building its worlds is not yet at its working size)."""
        out = {}
        with self.lock:
            for name, p in self.procs.items():
                if p.poll() is None and name not in self.frozen and now - self.started_at[name] >= WARM_S:
                    try:
                        text = Path(f"/proc/{p.pid}/status").read_text()
                    except OSError:
                        continue
                    for line in text.splitlines():
                        if line.startswith("VmRSS:"):
                            out[name] = int(line.split()[1]) * 1024
        return out

    def read_bags(self) -> list:
        """Every run bag of the disturbed graph: (path, messages or None, how it was read)."""
        import logging

        from ..bagio import BagError, BagReader, recover

        logging.getLogger(BagReader.__module__).setLevel(logging.ERROR)  # "not closed properly": the summary says it
        found = []
        for k in range(1, self.bag_index + 1):
            path = self.folder / f"run_bag_{k}"
            if not path.exists():
                found.append((str(path), None, "missing"))
                continue
            try:
                with BagReader(path) as reader:
                    n = sum(1 for _ in reader.messages())
                    if not reader.recovered:
                        found.append((str(path), n, "read"))
                        continue
            except (BagError, OSError, ValueError) as err:
                found.append((str(path), None, str(err)))
                continue
            try:  # a bag its killed recorder never closed: what survives, as a closed bag rosbags and mcap read
                report = recover(path, self.folder / f"run_bag_{k}_recovered")
                found.append((str(path), int(report.messages), "recovered"))
            except (BagError, OSError, ValueError) as err:
                found.append((str(path), None, f"recover: {err}"))
        return found

    # ------------------------------------------------------------------ runs
    def _checkpoint_history(self, run_id: str) -> list | None:
        try:
            doc = json.loads((self.folder / "coordinator_checkpoint.json").read_text())
        except (OSError, ValueError):
            return None
        if doc.get("run_id") != run_id:
            return None
        return [(int(h["iteration"]), float(h["delta_mu_norm"])) for h in doc["loop"]["history"]]

    def run_once(self, timeout: float) -> RunRecord | None:
        """The graph undisturbed until its first run ends: that run."""
        rclpy = self._init_rclpy()
        try:
            self.start_all()
            self.monitor = Monitor(self)
            end = time.monotonic() + timeout
            while time.monotonic() < end:
                self.monitor.spin(0.2)
                done = self.monitor.ended()
                if done:
                    return done[0]
                self._feed()
            return None
        finally:
            if self.monitor is not None:
                self.monitor.close()
                self.monitor = None
            rclpy.try_shutdown()

    def run(self, plan: FaultPlan, verdict: Verdict, duration_s: float) -> None:
        """Runs back to back for ``duration_s`` while ``plan``'s faults hit the nodes; the runs, faults and memory go
        into ``verdict``."""
        rclpy = self._init_rclpy()
        try:
            self.t0 = time.monotonic()
            self.start_all()
            self.monitor = Monitor(self)
            pending = sorted((f for f in plan.random), key=lambda f: f.at_s)
            scripted = list(plan.scripted)
            threads = []
            last_rss = 0.0
            finish_by = duration_s + FINISH_S
            while True:
                now = time.monotonic() - self.t0
                self.monitor.spin(0.1)
                for record in self.monitor.ended():
                    verdict.runs.append(record)
                    print(f"chaos: run {record.run_id} {record.phase} at iteration {record.iteration}", flush=True)
                    if now < duration_s:
                        self.monitor.start_run()
                if now >= duration_s and not self.monitor.in_run():
                    break
                if now >= finish_by:
                    print("chaos: the last run did not end in time", flush=True)
                    break
                while pending and pending[0].at_s <= now and now < duration_s:
                    threads.append(self._inject(pending.pop(0), verdict))
                for f in list(scripted):
                    seen = self.monitor.request_seen_at(f.iteration)
                    if seen is not None and now >= seen + f.after_s:
                        scripted.remove(f)
                        threads.append(self._inject(f, verdict))
                if now - last_rss >= 1.0:
                    last_rss = now
                    for name, b in self.rss(now).items():
                        verdict.rss.setdefault(name, []).append((now, b))
                self._feed()
                self._note_recoveries(verdict)
            for t in threads:
                t.join(30)
            verdict.duration_s = time.monotonic() - self.t0
        finally:
            if self.monitor is not None:
                self.monitor.close()
                self.monitor = None
            rclpy.try_shutdown()

    def _init_rclpy(self):
        """rclpy of this process on the graph's domain (the monitor is one of the graph's participants)."""
        import rclpy

        for key in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_STATIC_PEERS", "ROS_LOCALHOST_ONLY",
                    "AMENT_PREFIX_PATH"):
            if key in self.env:
                os.environ[key] = self.env[key]
            else:
                os.environ.pop(key, None)
        rclpy.init()
        return rclpy

    def _feed(self) -> None:
        """A coordinator waiting for demonstrations while the player has finished gets the bag replayed."""
        m = self.monitor
        with self.lock:
            player = self.procs.get("expert_player")
            idle = player is None or player.poll() is not None
        if idle and m.waiting_for_demonstrations_since() is not None and m.waiting_for_demonstrations_since() > 5.0:
            m.waiting_reset()
            self.start("expert_player")

    def _inject(self, fault, verdict: Verdict) -> threading.Thread:
        record = FaultRecord(fault, time.monotonic() - self.t0)
        record.run_id = self.monitor.run_id
        verdict.faults.append(record)
        print(f"chaos: [{record.injected_at_s:6.1f} s] {fault.kind} {fault.node} (hold {fault.hold_s:.1f} s)",
              flush=True)

        def act():
            if fault.kind == "freeze":
                self.freeze(fault.node, True)
                time.sleep(fault.hold_s)
                self.freeze(fault.node, False)
            else:
                was_running = self._running(fault.node)
                self.kill(fault.node)
                time.sleep(fault.hold_s)
                if was_running or fault.node != "expert_player":
                    self.start(fault.node)
            record.back_at_s = time.monotonic() - self.t0

        t = threading.Thread(target=act, name=f"fault-{fault.node}", daemon=True)
        t.start()
        return t

    def _running(self, name: str) -> bool:
        with self.lock:
            p = self.procs.get(name)
            return p is not None and p.poll() is None

    def _note_recoveries(self, verdict: Verdict) -> None:
        counted = self.monitor.counted_times()
        for r in verdict.faults:
            if r.recovered_at_s is None and r.back_at_s is not None:
                later = [t for t in counted if t > r.back_at_s]
                if later:
                    r.recovered_at_s = min(later)
            if r.fault.iteration is not None and r.counted_after_s is None:
                at = self.monitor.counted.get((r.run_id, r.fault.iteration))
                if at is not None:
                    r.counted_after_s = at - r.injected_at_s


class Monitor:
    """An rclpy node of the chaos process: the status of every run, the requests' first sightings, and the
    irl/run action to start the next run."""

    def __init__(self, graph: Graph):
        import rclpy
        from fuzzy_irl_ros_msgs.action import RunIrl
        from fuzzy_irl_ros_msgs.msg import IrlStatus, RewardWeights
        from rclpy.action import ActionClient

        from ..nodes import interfaces as ifc

        self.graph = graph
        self.node = rclpy.create_node("chaos_monitor")
        self.node.create_subscription(IrlStatus, ifc.STATUS, self._on_status, ifc.LATCHED_STREAM)
        self.node.create_subscription(RewardWeights, ifc.REWARD_WEIGHTS_FULL, self._on_request, ifc.LATCHED_STREAM)
        self.action = ActionClient(self.node, RunIrl, ifc.RUN_ACTION)
        self._Goal = RunIrl.Goal
        self.run_id = ""
        self.phase = ""
        self.iteration = 0
        self.finished: set = set()
        self._ended: list[RunRecord] = []
        self.requests: dict = {}  # (run_id, iteration) → first seen (s since the graph's start)
        self.counted: dict = {}  # (run_id, iteration) → first seen counted
        self._waiting_since = None
        self._starting = False

    def now(self) -> float:
        return time.monotonic() - self.graph.t0

    def spin(self, seconds: float) -> None:
        import rclpy

        rclpy.spin_once(self.node, timeout_sec=seconds)

    def _on_status(self, m) -> None:
        if m.phase == "waiting_for_demonstrations":
            if self._waiting_since is None:
                self._waiting_since = time.monotonic()
        else:
            self._waiting_since = None
        if not m.run_id:
            return
        if m.run_id != self.run_id:
            self.run_id, self._starting = m.run_id, False
        self.phase, self.iteration = m.phase, int(m.iteration)
        if m.iteration > 0:
            self.counted.setdefault((m.run_id, int(m.iteration)), self.now())
        if m.phase in ("matched", "failed") and m.run_id not in self.finished:
            history = self.graph._checkpoint_history(m.run_id)
            if history is None:
                return  # the checkpoint of this run is not written yet: the next status decides
            self.finished.add(m.run_id)
            self._ended.append(RunRecord(m.run_id, m.phase, int(m.iteration), history))

    def _on_request(self, m) -> None:
        self.requests.setdefault((m.run_id, int(m.iteration)), self.now())

    def ended(self) -> list[RunRecord]:
        out, self._ended = self._ended, []
        return out

    def in_run(self) -> bool:
        return self._starting or (bool(self.run_id) and self.run_id not in self.finished)

    def start_run(self) -> None:
        """The next run, with the coordinator's parameters (an irl/run goal with every field left unset)."""
        if self.action.wait_for_server(timeout_sec=10.0):
            self.action.send_goal_async(self._Goal())
            self._starting = True

    def request_seen_at(self, iteration: int) -> float | None:
        return self.requests.get((self.run_id, int(iteration)))

    def counted_times(self) -> list[float]:
        return list(self.counted.values())

    def waiting_for_demonstrations_since(self) -> float | None:
        return None if self._waiting_since is None else time.monotonic() - self._waiting_since

    def waiting_reset(self) -> None:
        self._waiting_since = time.monotonic()

    def close(self) -> None:
        self.action.destroy()
        self.node.destroy_node()


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="fuzzy-irl chaos", description=__doc__.split("\n")[0])
    add_arguments(p)
    return run(p.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())

"""The chaos run's plan and verdict, without ROS: which faults to inject when, and whether the run held.

:class:`FaultPlan` draws, from one seed, a fault at random moments: a node chosen from :data:`NODES` and a kind
from :data:`KINDS` (SIGKILL and restart, SIGSTOP for a few seconds and SIGCONT, SIGKILL with a late restart). A
plan may also hold scripted faults tied to an iteration ("kill the simulator 0.2 s into iteration 4"), so that a
fault lands inside an iteration rather than on its boundary.

:class:`Verdict` collects what the run did — each IRL run's counted iterations with their ‖Δμ‖, each fault's
recovery time, each node's memory — and checks the invariants against an undisturbed run of the same seed:

* every run ends ``matched`` at the undisturbed run's iteration, with the same ‖Δμ‖ in every iteration (each
  iteration counted exactly once: the coordinator's history has one entry per iteration, in order);
* each node's memory (RSS) grows by at most :data:`RSS_GROWTH` between the first and the last quarter of the run;
* every run bag reads (the last one may need ``fuzzy-irl bag recover``; a killed recorder's bags are recovered).

:func:`summary_lines` prints it; the chaos command's last lines.
"""

from __future__ import annotations

import math
import random
import statistics
from dataclasses import dataclass, field

#: the nodes a chaos run disturbs (the goal-aware graph of ``fuzzy-irl demo``)
NODES = ("simulator", "learner", "coordinator", "expert_player", "recorder")
#: fault kinds: name → what happens
KINDS = {
    "kill": "SIGKILL, restarted after 0.5–2 s",
    "freeze": "SIGSTOP for 2–6 s, then SIGCONT",
    "late_restart": "SIGKILL, restarted after 5–15 s",
}
#: the largest memory growth allowed between the first and the last quarter of the run
RSS_GROWTH = 0.10


@dataclass(frozen=True)
class Fault:
    """One fault: ``kind`` of :data:`KINDS` on ``node``, at ``at_s`` seconds into the run (random faults) or
    ``after_s`` seconds after the request of ``iteration`` was first seen (scripted faults); ``hold_s`` is the
    time the node stays down or frozen."""

    node: str
    kind: str
    hold_s: float
    at_s: float | None = None
    iteration: int | None = None
    after_s: float = 0.0

    def __post_init__(self):
        if self.node not in NODES:
            raise ValueError(f"unknown node {self.node!r}; choose from {', '.join(NODES)}")
        if self.kind not in KINDS:
            raise ValueError(f"unknown fault kind {self.kind!r}; choose from {', '.join(KINDS)}")
        if (self.at_s is None) == (self.iteration is None):
            raise ValueError("a fault has a time (at_s) or an iteration, not both")

    def describe(self) -> str:
        when = f"at {self.at_s:.1f} s" if self.at_s is not None else f"{self.after_s:g} s into iteration {self.iteration}"
        return f"{self.kind} {self.node} {when} (hold {self.hold_s:.1f} s)"


def parse_scripted(text: str) -> Fault:
    """A scripted fault from ``NODE:KIND@ITERATION+SECONDS`` (e.g. ``simulator:kill@4+0.2``)."""
    try:
        what, when = text.split("@")
        node, kind = what.split(":")
        iteration, _, after = when.partition("+")
        hold = {"kill": 1.0, "freeze": 3.0, "late_restart": 8.0}.get(kind, 1.0)
        return Fault(node, kind, hold, iteration=int(iteration), after_s=float(after or 0.0))
    except ValueError as err:
        raise ValueError(f"--fault {text!r}: expected NODE:KIND@ITERATION+SECONDS, e.g. simulator:kill@4+0.2 "
                         f"({err})") from None


class FaultPlan:
    """Random faults drawn from ``seed``: about ``rate_per_min`` a minute over ``duration_s`` seconds, each at a
    uniform moment of its slot, on a node and of a kind drawn uniformly from ``nodes`` and ``kinds``; two faults
    on one node never overlap (a node is disturbed again only after it came back). ``first_s``: no fault before."""

    def __init__(self, seed: int, duration_s: float, rate_per_min: float, nodes=NODES, kinds=tuple(KINDS),
                 first_s: float = 10.0, scripted=()):
        if duration_s <= 0 or not math.isfinite(duration_s):
            raise ValueError(f"--duration-s must be a positive number of seconds, got {duration_s!r}")
        if rate_per_min < 0 or not math.isfinite(rate_per_min):
            raise ValueError(f"--fault-rate must be >= 0 faults a minute, got {rate_per_min!r}")
        for n in nodes:
            Fault(n, "kill", 1.0, at_s=0.0)  # validates the name
        for k in kinds:
            Fault(NODES[0], k, 1.0, at_s=0.0)
        rng = random.Random(int(seed))
        self.scripted = list(scripted)
        self.random: list[Fault] = []
        busy_until = {n: 0.0 for n in nodes}
        count = int(round(rate_per_min * max(0.0, duration_s - first_s) / 60.0))
        slot = (duration_s - first_s) / count if count else 0.0
        for k in range(count):
            at = first_s + slot * (k + rng.random())
            kind = rng.choice(list(kinds))
            hold = {"kill": rng.uniform(0.5, 2.0), "freeze": rng.uniform(2.0, 6.0),
                    "late_restart": rng.uniform(5.0, 15.0)}[kind]
            free = [n for n in nodes if busy_until[n] <= at]
            if not free:
                continue
            node = rng.choice(free)
            busy_until[node] = at + hold + 5.0  # back, and a few seconds to settle, before the next fault on it
            self.random.append(Fault(node, kind, hold, at_s=at))

    @property
    def faults(self) -> list[Fault]:
        return self.scripted + self.random


@dataclass
class RunRecord:
    """One IRL run of the chaos run: its id, the final phase and iteration, and its history (the coordinator's
    per-iteration ‖Δμ‖, in the order counted)."""

    run_id: str
    phase: str = ""
    iteration: int = 0
    history: list = field(default_factory=list)  # [(iteration, ‖Δμ‖)]


@dataclass
class FaultRecord:
    fault: Fault
    injected_at_s: float
    back_at_s: float | None = None  # the node restarted or resumed
    recovered_at_s: float | None = None  # the next iteration counted after the node came back
    run_id: str = ""  # the IRL run it hit
    counted_after_s: float | None = None  # a scripted fault: its iteration was counted this long after the fault

    @property
    def recovery_s(self) -> float | None:
        return None if self.recovered_at_s is None else self.recovered_at_s - self.injected_at_s


@dataclass
class Verdict:
    """What a chaos run did, and the invariants it must have held (see the module docstring)."""

    reference_iterations: int
    reference_history: list  # [(iteration, ‖Δμ‖)] of the undisturbed run
    runs: list = field(default_factory=list)  # RunRecord
    faults: list = field(default_factory=list)  # FaultRecord
    rss: dict = field(default_factory=dict)  # node → [(t_s, bytes)]
    bags: list = field(default_factory=list)  # (path, messages or None, how it was read)
    duration_s: float = 0.0

    def problems(self) -> list[str]:
        out = []
        if not self.runs:
            out.append("no IRL run ended")
        for r in self.runs:
            its = [i for i, _ in r.history]
            if its != list(range(1, len(its) + 1)):
                out.append(f"run {r.run_id}: iterations counted {its[:20]}…, not once each in order")
            if r.phase != "matched" or r.iteration != self.reference_iterations:
                out.append(f"run {r.run_id}: {r.phase} at iteration {r.iteration}, the undisturbed run matched at "
                           f"{self.reference_iterations}")
            diverged = [(i, d, rd) for (i, d), (_, rd) in zip(r.history, self.reference_history) if d != rd]
            if diverged:
                i, d, rd = diverged[0]
                out.append(f"run {r.run_id}: ‖Δμ‖ of iteration {i} is {d!r}, undisturbed {rd!r}")
        for node, samples in sorted(self.rss.items()):
            growth = rss_growth(samples, self.duration_s)
            if growth is not None and growth > RSS_GROWTH:
                out.append(f"{node}: memory grew {growth:.0%} between the first and the last quarter of the run")
        for path, n, how in self.bags:
            if n is None:
                out.append(f"run bag {path} cannot be read ({how})")
        return out

    @property
    def iterations_lost(self) -> int:
        """Iterations counted twice or never (0 when every iteration was counted exactly once)."""
        lost = 0
        for r in self.runs:
            its = [i for i, _ in r.history]
            lost += len(its) - len(set(its)) + (max(its, default=0) - len(set(its)))
        return lost


def rss_growth(samples: list, duration_s: float) -> float | None:
    """Relative growth of the median RSS from the first quarter of the run to the last one (None without samples
    in both). The quarters are those of the time the samples span within ``duration_s`` (the harness samples a
    process only once it is warm: a node's first samples come some seconds after the run's start)."""
    if duration_s <= 0 or not samples:
        return None
    lo = min(t for t, _ in samples)
    span = max(duration_s, max(t for t, _ in samples)) - lo
    first = [b for t, b in samples if t <= lo + span / 4]
    last = [b for t, b in samples if t >= lo + 3 * span / 4]
    if not first or not last:
        return None
    return statistics.median(last) / statistics.median(first) - 1.0


def summary_lines(verdict: Verdict) -> list[str]:
    """The chaos run's summary, its last lines: faults by kind, recovery times, iterations lost, memory per node,
    the runs and the bags, the verdict."""
    lines = [f"chaos: {verdict.duration_s:.0f} s, {len(verdict.faults)} faults, {len(verdict.runs)} IRL runs "
             f"(undisturbed: matched at iteration {verdict.reference_iterations})"]
    by_kind: dict = {}
    for f in verdict.faults:
        by_kind.setdefault(f.fault.kind, []).append(f)
    for kind in KINDS:
        fs = by_kind.get(kind, [])
        rec = [f.recovery_s for f in fs if f.recovery_s is not None]
        nodes = ", ".join(f"{n} {sum(f.fault.node == n for f in fs)}" for n in NODES if any(f.fault.node == n for f in fs))
        times = f"recovery median {statistics.median(rec):.1f} s, max {max(rec):.1f} s" if rec else "recovery —"
        lines.append(f"  {kind:13s} {len(fs):3d} ({nodes or 'none'}); {times}")
    lines.append(f"  iterations lost: {verdict.iterations_lost}")
    for node in NODES:
        samples = verdict.rss.get(node, [])
        if samples:
            growth = rss_growth(samples, verdict.duration_s)
            lines.append(f"  RSS {node:13s} median {statistics.median(b for _, b in samples) / 2**20:6.1f} MiB, "
                         f"max {max(b for _, b in samples) / 2**20:6.1f} MiB, first→last quarter "
                         + ("—" if growth is None else f"{growth:+.1%}"))
    for f in verdict.faults:
        if f.fault.iteration is not None:
            where = ("not counted" if f.counted_after_s is None else
                     f"inside it: the iteration counted {f.counted_after_s:.2f} s after the fault"
                     if f.counted_after_s > 0 else "after the iteration was counted")
            lines.append(f"  scripted: {f.fault.describe()}: {where}")
    for r in verdict.runs:
        lines.append(f"  run {r.run_id}: {r.phase} at iteration {r.iteration}")
    readable = sum(n is not None for _, n, _ in verdict.bags)
    lines.append(f"  run bags: {readable} of {len(verdict.bags)} readable "
                 f"({sum(n or 0 for _, n, _ in verdict.bags)} messages)")
    problems = verdict.problems()
    lines += [f"  FAILED: {p}" for p in problems]
    lines.append("chaos: every invariant held" if not problems else f"chaos: {len(problems)} invariant(s) broken")
    return lines

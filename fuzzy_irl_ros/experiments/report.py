"""Tables and files of an experiment: Table-2-style markdown, per-seed CSV, JSON."""

from __future__ import annotations

import csv
import json
import math
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy import stats


@dataclass
class MethodSummary:
    method: str
    runs: int
    matched: int
    mean: float | None
    sd: float | None
    mean_wall_s: float
    ratio: float | None  # mean iterations / projection's mean iterations
    p_value: float | None  # Welch t-test of iterations against projection
    stalled: int = 0  # failures that ended because ω stopped moving (engine.loop.IrlLoop, stall_patience)

    @property
    def failures(self) -> int:
        return self.runs - self.matched


def _iterations(runs, method):
    return np.array([r.iterations for r in runs if r.method == method and r.matched], dtype=float)


def summarize(runs: Sequence, methods: Sequence[str], baseline: str = "projection") -> list[MethodSummary]:
    """Per-method mean and SD of iterations to match (matched runs only; failures counted apart)."""
    base = _iterations(runs, baseline) if baseline in methods else np.array([])
    out = []
    for method in methods:
        mine = [r for r in runs if r.method == method]
        its = _iterations(runs, method)
        mean = float(its.mean()) if its.size else None
        sd = float(its.std(ddof=1)) if its.size > 1 else None
        ratio = mean / float(base.mean()) if mean is not None and base.size else None
        p = None
        if method != baseline and its.size > 1 and base.size > 1:
            if np.ptp(its) == 0 and np.ptp(base) == 0:
                p = 1.0 if its[0] == base[0] else 0.0
            else:
                with warnings.catch_warnings():  # near-constant samples: scipy warns, the p-value is still right
                    warnings.simplefilter("ignore", RuntimeWarning)
                    p = float(stats.ttest_ind(its, base, equal_var=False).pvalue)
        out.append(
            MethodSummary(method, len(mine), int(its.size), mean, sd,
                          float(np.mean([r.wall_s for r in mine])) if mine else 0.0, ratio, p,
                          sum(getattr(r, "stalled_at", None) is not None for r in mine))
        )
    return out


def _fmt(value, spec):
    return "—" if value is None or (isinstance(value, float) and math.isnan(value)) else format(value, spec)


def markdown_table(summaries: Sequence[MethodSummary], cap: int) -> str:
    """The Table-2-style table: iterations to match (mean ± SD), failures, time, ratio, p."""
    lines = [
        "| method | runs | failures (> %d it.) | mean iterations | SD | ratio to projection | Welch p vs projection | mean wall s/run |" % cap,
        "|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for s in summaries:
        lines.append(
            f"| {s.method} | {s.runs} | {s.failures}{f' ({s.stalled} stalled)' if s.stalled else ''} | {_fmt(s.mean, '.3f')} | {_fmt(s.sd, '.3f')} | "
            f"{_fmt(s.ratio, '.3f')} | {_fmt(s.p_value, '.3g')} | {s.mean_wall_s:.3f} |"
        )
    return "\n".join(lines)


#: the CSV columns of the maze and the mountain car (the soccer experiment passes its own)
CSV_FIELDS = ("reading", "method", "seed", "iterations", "matched", "epsilon_iteration", "goal_reached", "steps", "wall_s")


def write_csv(runs: Sequence, path: Path, fields: Sequence[str] = CSV_FIELDS) -> None:
    """One row per run: the run attributes ``fields``, as they are."""
    with open(path, "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(fields))
        writer.writeheader()
        for r in runs:
            writer.writerow({k: getattr(r, k) for k in fields})


def run_record(r) -> dict:
    """A run as the maze's and the mountain car's JSON hold it: ``reading``, ``method``, ``seed``,
    ``iterations``, ``matched``, ``wall_s``, ``epsilon_iteration``; a run on a generated maze also has ``maze``,
    one of a sweep over MaxEnt's step ``maxent_learning_rate``, one that ended because ω stopped moving
    ``stalled_at``, one with the fresh-learner probe (experiments.fresh_probe) ``probe``."""
    return {"reading": r.reading, "method": r.method, "seed": r.seed, "iterations": r.iterations,
            "matched": r.matched, "wall_s": round(r.wall_s, 6), "epsilon_iteration": r.epsilon_iteration,
            **({"maze": r.maze} if getattr(r, "maze", "") else {}),
            **({"maxent_learning_rate": r.maxent_learning_rate}
               if getattr(r, "maxent_learning_rate", None) is not None else {}),
            **({"stalled_at": r.stalled_at} if getattr(r, "stalled_at", None) is not None else {}),
            **({"probe": r.probe} if getattr(r, "probe", None) else {})}


def fields_record(fields: Sequence[str]) -> Callable[[object], dict]:
    """A run as the run attributes ``fields``, every float rounded to 6 decimals (the soccer JSON's runs)."""
    def record(r) -> dict:
        return {k: (round(v, 6) if isinstance(v, float) else v) for k, v in ((k, getattr(r, k)) for k in fields)}
    return record


def write_json(runs: Sequence, path: Path, env: str, extra: dict,
               record: Callable[[object], dict] = run_record) -> None:
    """``{"env": env, <extra>, "runs": [record(run), …]}`` (default :func:`run_record`), one key per line."""
    doc = {"env": env, **extra, "runs": [record(r) for r in runs]}
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(doc, indent=1) + "\n")


def group_wins(runs: Sequence, methods: Sequence[str], baseline_runs: Sequence, group: str = "maze") -> list[tuple]:
    """Per group of runs (``group``: the run attribute, e.g. the generated maze): in how many groups each
    method's mean iterations over its matched runs are below the baseline's, and the two-sided sign test of
    that count (ties and groups where either has no matched run are left out). Pooled Welch tests treat
    every run as independent; this asks whether the difference holds maze by maze.

    Returns ``[(method, groups compared, fewer, more, p)]``.
    """
    def means(rs):
        by = {}
        for r in rs:
            if r.matched:
                by.setdefault(getattr(r, group), []).append(r.iterations)
        return {g: float(np.mean(v)) for g, v in by.items()}

    base = means(baseline_runs)
    out = []
    for method in methods:
        mine = means([r for r in runs if r.method == method])
        common = [g for g in mine if g in base]
        fewer = sum(mine[g] < base[g] for g in common)
        more = sum(mine[g] > base[g] for g in common)
        p = float(stats.binomtest(fewer, fewer + more).pvalue) if fewer + more else None
        out.append((method, len(common), fewer, more, p))
    return out


def group_wins_table(rows: Sequence[tuple], what: str = "mazes") -> str:
    lines = [f"| method | {what} compared | fewer iterations than the baseline | more | sign test p |",
             "|---|---:|---:|---:|---:|"]
    for method, n, fewer, more, p in rows:
        lines.append(f"| {method} | {n} | {fewer} | {more} | {_fmt(p, '.2g')} |")
    return "\n".join(lines)

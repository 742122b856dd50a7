"""One IRL run's result, shared by every experiment, and the loop that produces it."""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field

from ..engine.loop import IrlLoop, PolicyEvaluation, PolicyLearner


@dataclass
class RunResult:
    method: str
    seed: int
    iterations: int | None  # first matching iteration, None if the cap was hit
    matched: bool
    epsilon_iteration: int | None
    goal_reached: bool
    steps: int
    wall_s: float
    delta_mu_norms: list[float] = field(default_factory=list)
    omega: list[float] | None = None
    agent_path: list[int] | None = None
    reading: str = ""
    maze: str = ""  # the map of a run on generated mazes ("generated:<seed>"); "" for the --map run
    stalled_at: int | None = None  # the run ended as a failure because ω stopped moving from this iteration on
    maxent_learning_rate: float | None = None  # the maze CLI's MaxEnt step of a sweep over --maxent-learning-rate

    @classmethod
    def from_loop(cls, method: str, seed: int, loop: IrlLoop, last: PolicyEvaluation, started: float,
                  keep_detail: bool, agent_path=None, **extra) -> "RunResult":
        """The result of a finished ``loop`` whose last evaluation was ``last``.

        ``started`` is the run's ``time.perf_counter()`` at its start; with ``keep_detail`` the
        ‖Δμ‖ history, the final ω and ``agent_path`` (default: the last greedy trajectory) are kept.
        """
        record = loop.history[-1]
        return cls(
            method=method, seed=seed, iterations=loop.matched_at, matched=loop.matched_at is not None,
            epsilon_iteration=loop.epsilon_at, goal_reached=record.goal_reached, steps=record.steps,
            wall_s=time.perf_counter() - started, stalled_at=loop.stalled_at,
            delta_mu_norms=[r.delta_mu_norm for r in loop.history] if keep_detail else [],
            omega=loop.omega.tolist() if keep_detail else None,
            agent_path=(list(last.trajectory) if agent_path is None else list(agent_path)) if keep_detail else None,
            **extra,
        )


def detail_runs(runs, seed: int, methods) -> dict:
    """The run of ``seed`` of each of ``methods``, keyed by method: the runs the plots show. The sweep keeps their
    detail (its job runs that seed with ``keep_detail``), so no plot runs one again."""
    by_method = {r.method: r for r in runs if r.seed == seed}
    return {m: by_method[m] for m in methods}


def run_until_done(loop: IrlLoop, learner: PolicyLearner) -> PolicyEvaluation:
    """Drive ``loop`` with an in-process learner until it matches or hits its cap; the last evaluation."""
    evaluation = None
    while not loop.done:
        evaluation = learner.learn(loop.omega.copy())
        loop.observe(evaluation)
    return evaluation


def result_from_record(cls, record, where: str):
    """A result of dataclass ``cls`` (a :class:`RunResult` kind) from one run of a runs.json, every field checked
    against its annotation (int, float, bool, str, list, None and unions of them); fields the class does not have
    are ignored. ValueError naming ``where`` and the field otherwise, so a damaged file is refused where it is read
    instead of failing later in a table."""
    if not isinstance(record, dict):
        raise ValueError(f"{where}: a run must be an object, got {type(record).__name__}")
    values = {}
    for f in dataclasses.fields(cls):
        if f.name not in record:
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                raise ValueError(f"{where}: a run without {f.name!r}")
            continue
        value = record[f.name]
        if not _has_kind(value, str(f.type)):
            raise ValueError(f"{where}: {f.name} {value!r} is not {f.type}")
        values[f.name] = value
    return cls(**values)


def checked_fields(record, kinds: dict, where: str) -> dict:
    """The fields ``kinds`` names (field → annotation as in :func:`result_from_record`; a trailing ``?``: may be
    absent) of one run of a runs.json, each checked; ValueError naming ``where`` and the field otherwise."""
    if not isinstance(record, dict):
        raise ValueError(f"{where}: a run must be an object, got {type(record).__name__}")
    out = {}
    for name, kind in kinds.items():
        optional = kind.endswith("?")
        if name not in record:
            if optional:
                continue
            raise ValueError(f"{where}: a run without {name!r}")
        if not _has_kind(record[name], kind.rstrip("?")):
            raise ValueError(f"{where}: {name} {record[name]!r} is not {kind.rstrip('?')}")
        out[name] = record[name]
    return out


_KINDS = {"int": lambda v: isinstance(v, int) and not isinstance(v, bool),
          "float": lambda v: isinstance(v, (int, float)) and not isinstance(v, bool),
          "bool": lambda v: isinstance(v, bool), "str": lambda v: isinstance(v, str),
          "list": lambda v: isinstance(v, list), "None": lambda v: v is None}


def _has_kind(value, annotation: str) -> bool:
    """Whether ``value`` fits ``annotation`` ("int | None", "list[float]", …); an annotation of another kind fits."""
    kinds = [part.strip().split("[")[0] for part in annotation.split("|")]
    if any(k not in _KINDS for k in kinds):
        return True
    return any(_KINDS[k](value) for k in kinds)

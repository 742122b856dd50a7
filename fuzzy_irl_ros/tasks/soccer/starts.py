"""Where episodes start: the start sets, held-out starts, exploring starts, and each Q-learning round's start.

A start is ((robot x, y, θ), (ball x, y)), drawn by ``SoccerWorld.sample_start`` from
``np.random.default_rng(start seed)``. Every start seed belongs to one range of :data:`START_RANGES`, and every range
to one of three disjoint start sets (:data:`START_SETS`, docs/method.md, "Training, validation and test starts"):

* **training** — the demonstrations (start seeds ``demo_seed``, ``demo_seed`` + 1, …:
  ``envs.soccer.expert.generate_demonstrations``) and the Q-learners' exploring starts (:func:`exploring_starts_of`),
  the only starts any learner trains from;
* **validation** — the held-out starts on which every design choice is made (state, bins, rounds, reward features,
  learner settings);
* **test** — the held-out starts the tables report, used for nothing else.

Held-out starts (:func:`heldout_starts`) of an evaluation set skip any start equal to a demonstration start, so no
evaluation start is one a learner was shown.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from ...envs.soccer.config import SoccerConfig
from ...envs.soccer.geometry import TWO_PI
from ...envs.soccer.world import SoccerWorld


class StartRange(NamedTuple):
    """A range of start seeds, ``first`` … ``first + size − 1``, and the start set it belongs to."""

    name: str
    start_set: str  # one of START_SETS
    first: int
    size: int
    purpose: str  # one line, for the docs and the CLI's help

    def __contains__(self, seed) -> bool:
        return self.first <= int(seed) < self.first + self.size


#: Every range of start seeds, by name. The demonstrations' and the exploring starts' are those of the tables
#: before the split; the validation range is the held-out range those tables report (and on which their settings
#: were tuned); the test range is fresh: no setting was ever chosen on it.
START_RANGES = {r.name: r for r in (
    StartRange("demonstrations", "training", 0, 1_000_000,
               "the expert's demonstrations: demonstration i from start seed demo_seed + i"),
    StartRange("validation", "validation", 1_000_000, 1_000_000,
               "held-out starts for every design choice (state, bins, rounds, reward features, learner settings)"),
    StartRange("exploring", "training", 2_000_000, 1_000_000,
               "the Q-learners' exploring starts (the IRL runs' learners and the reward-transfer learner)"),
    StartRange("test", "test", 4_000_000, 1_000_000,
               "held-out starts the tables report, used for nothing else"),
)}

#: The three start sets and the ranges of each: no seed of one set lies in another's ranges (checked at import),
#: and no start of one is a start of another (``test/tasks/soccer/test_soccer_starts.py``).
START_SETS = {name: tuple(r for r in START_RANGES.values() if r.start_set == name)
              for name in ("training", "validation", "test")}

#: The sets a policy is evaluated on (``--eval-set``): the held-out ones.
EVAL_SETS = ("validation", "test")


def _check_disjoint() -> None:
    ranges = sorted(START_RANGES.values(), key=lambda r: r.first)
    for a, b in zip(ranges, ranges[1:]):
        if a.first + a.size > b.first:
            raise AssertionError(f"start ranges {a.name!r} and {b.name!r} overlap")


_check_disjoint()

#: Start seed of held-out start 0 of the validation set: start k is drawn from ``np.random.default_rng(HELDOUT_SEED
#: + k)`` — the seeding a demonstration from start seed s uses, a million seeds away from the demonstrations'.
HELDOUT_SEED = START_RANGES["validation"].first
#: Start seed of held-out start 0 of the test set.
TEST_SEED = START_RANGES["test"].first
#: Start seed of exploring start 0.
EXPLORING_SEED = START_RANGES["exploring"].first


def eval_set_seed(name: str) -> int:
    """The start seed of held-out start 0 of evaluation set ``name`` (:data:`EVAL_SETS`); ValueError names the
    choices."""
    if name not in EVAL_SETS:
        raise ValueError(f"unknown evaluation set {name!r}; choose from {', '.join(EVAL_SETS)}")
    return START_RANGES[name].first


def range_of_seed(seed: int) -> StartRange | None:
    """The start range a start seed belongs to, or None (a seed outside every range: a user's own)."""
    return next((r for r in START_RANGES.values() if seed in r), None)


class HeldoutStarts(NamedTuple):
    """Held-out starts and the start seed each was drawn from."""

    seeds: list
    starts: list  # ((robot x, y, θ), (ball x, y)) per start


def heldout_starts(config: SoccerConfig, n: int, exclude: Sequence = (), seed: int = HELDOUT_SEED) -> HeldoutStarts:
    """``n`` random starts for held-out evaluation, deterministic for ``seed``: start seeds ``seed``, ``seed`` + 1, …
    (``SoccerWorld.sample_start`` with ``np.random.default_rng(start seed)``), skipping a start equal to one in
    ``exclude`` (the demonstration starts) or to one already drawn (:func:`same_start`), so that none is a
    demonstration start."""
    world = SoccerWorld(config)
    exclude = list(exclude)
    drawn = set()  # exact coordinates: two draws from different seeds agree exactly or not at all
    seeds, starts = [], []
    s = int(seed)
    while len(starts) < n:
        start = world.sample_start(np.random.default_rng(s))
        key = start[0] + start[1]
        if key not in drawn and not any(same_start(start, t) for t in exclude):
            drawn.add(key)
            seeds.append(s)
            starts.append(start)
        s += 1
    return HeldoutStarts(seeds, starts)


def same_start(a, b, tol: float = 1e-9) -> bool:
    """Two starts ((robot x, y, θ), (ball x, y)) are the same: every coordinate within ``tol`` (θ modulo 2π), so a
    start read back from a world or a recording (θ wrapped, rounded) still equals the one it was drawn as."""
    (ra, ba), (rb, bb) = a, b
    dtheta = (float(ra[2]) - float(rb[2]) + math.pi) % TWO_PI - math.pi
    return (abs(dtheta) <= tol and all(abs(float(u) - float(v)) <= tol for u, v in zip(ra[:2], rb[:2]))
            and all(abs(float(u) - float(v)) <= tol for u, v in zip(ba, bb)))


_EXPLORING: dict = {}  # (config, n, exclude) → starts: a task is rebuilt for every transfer and task message


def exploring_starts_of(config: SoccerConfig, n: int, exclude: Sequence = ()) -> list:
    """``n`` seeded random starts (start seeds EXPLORING_SEED, EXPLORING_SEED + 1, …, drawn like
    :func:`heldout_starts`, none equal to one in ``exclude``) from which Q-learning also starts its rounds."""
    if n <= 0:
        return []
    key = (repr(config), int(n), tuple(exclude))
    if key not in _EXPLORING:
        if len(_EXPLORING) > 16:
            _EXPLORING.clear()
        _EXPLORING[key] = heldout_starts(config, n, exclude, EXPLORING_SEED).starts
    return list(_EXPLORING[key])


def training_starts(demo_starts: Sequence, exploring: Sequence, rounds: int, iteration: int) -> list:
    """The start of each of the ``rounds`` Q-learning rounds of IRL iteration ``iteration`` (1, 2, …).

    Without exploring starts: round r from demonstration start r mod k (the paper's setting, every iteration
    alike). With them, rounds alternate: even rounds go through the demonstration starts in turn, odd rounds
    through the exploring starts, continuing where the previous iteration stopped, so that over the iterations
    every exploring start is used (exploring starts, Sutton & Barto §5.3: the learner sees states the
    demonstrations never reach; docs/method.md, "The goal-aware soccer task").
    """
    demo_starts = list(demo_starts)
    if not exploring:
        return demo_starts
    n_exploring = rounds // 2  # the odd rounds
    offset = (int(iteration) - 1) * n_exploring
    out = []
    for r in range(rounds):
        if r % 2 == 0:
            out.append(demo_starts[(r // 2) % len(demo_starts)])
        else:
            out.append(exploring[(offset + r // 2) % len(exploring)])
    return out

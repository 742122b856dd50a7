"""Where episodes start: held-out starts, exploring starts, and each Q-learning round's start.

A start is ((robot x, y, θ), (ball x, y)). The demonstrations start from seeds ``demo_seed``, ``demo_seed`` + 1, …
(``envs.soccer.expert.generate_demonstrations``); the held-out starts (:func:`heldout_starts`) and the exploring
starts (:func:`exploring_starts_of`) are drawn the same way (``SoccerWorld.sample_start`` from
``np.random.default_rng(start seed)``), from seeds a million apart, and none is a demonstration start.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from ...envs.soccer.config import SoccerConfig
from ...envs.soccer.geometry import TWO_PI
from ...envs.soccer.world import SoccerWorld

#: Start seed of held-out start 0: start k is drawn from ``np.random.default_rng(HELDOUT_SEED + k)`` — the seeding a
#: demonstration from start seed s uses, but a million seeds away from the demonstrations' start seeds.
HELDOUT_SEED = 1_000_000
#: Start seed of exploring start 0: two million seeds away from the demonstrations' and a million from the held-out
#: starts', so that the learner never trains on a start it is evaluated on.
EXPLORING_SEED = 2_000_000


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

"""tasks.soccer.starts: held-out and exploring starts, and each Q-learning round's start."""

from __future__ import annotations

import pytest

from fuzzy_irl_ros.envs.soccer.config import SoccerConfig
from fuzzy_irl_ros.tasks.soccer.settings import SoccerSettings
from fuzzy_irl_ros.tasks.soccer.starts import (
    EXPLORING_SEED,
    HELDOUT_SEED,
    exploring_starts_of,
    heldout_starts,
    same_start,
    training_starts,
)
from fuzzy_irl_ros.tasks.soccer.task import demonstrations_task

CONFIG = SoccerConfig()


@pytest.fixture(scope="module")
def task():
    return demonstrations_task(CONFIG, SoccerSettings())


def test_heldout_starts_are_deterministic_and_disjoint_from_the_demonstrations(task):
    a = heldout_starts(CONFIG, 30, task.starts)
    b = heldout_starts(CONFIG, 30, task.starts)
    assert a == b  # the same seeds and starts every time
    assert a.seeds == list(range(HELDOUT_SEED, HELDOUT_SEED + 30))  # nothing skipped on the default stream
    demo = {tuple(r) + tuple(ball) for r, ball in task.starts}
    assert not demo & {tuple(r) + tuple(ball) for r, ball in a.starts}
    assert len({tuple(r) + tuple(ball) for r, ball in a.starts}) == 30  # no start twice
    assert heldout_starts(CONFIG, 30, task.starts, seed=HELDOUT_SEED + 1).starts[:29] == a.starts[1:]
    # the demonstrations are start seeds 0, 1, 2 (all three successful): a held-out stream from seed 0 skips them
    assert [d.seed for d in task.demos] == [0, 1, 2]
    assert heldout_starts(CONFIG, 2, task.starts, seed=0).seeds == [3, 4]
    assert heldout_starts(CONFIG, 2, (), seed=0).starts[0] == task.starts[0]  # seed 0 is demonstration 0's start


def test_exploring_starts_are_their_own_stream_and_alternate_with_the_demonstrations(task):
    exploring = exploring_starts_of(CONFIG, 5, task.starts)
    assert exploring == heldout_starts(CONFIG, 5, task.starts, EXPLORING_SEED).starts
    assert exploring_starts_of(CONFIG, 0, task.starts) == []
    assert not any(same_start(e, t) for e in exploring for t in task.starts)
    assert training_starts(task.starts, [], 4, 7) == list(task.starts)  # the paper's: round r from start r mod k
    first, second = training_starts(task.starts, exploring, 6, 1), training_starts(task.starts, exploring, 6, 2)
    assert first[0::2] == list(task.starts) and first[1::2] == exploring[:3]
    assert second[0::2] == list(task.starts) and second[1::2] == [exploring[3], exploring[4], exploring[0]]


def test_same_start_allows_rounding_and_a_turn_of_the_heading():
    a = ((0.1, 0.2, 0.3), (0.4, 0.5))
    assert same_start(a, ((0.1, 0.2, 0.3 + 2 * 3.141592653589793), (0.4, 0.5)))
    assert same_start(a, ((0.1 + 1e-12, 0.2, 0.3), (0.4, 0.5)))
    assert not same_start(a, ((0.1, 0.2, 0.3), (0.4, 0.5 + 1e-6)))

"""tasks.soccer.starts: the three start sets, held-out and exploring starts, and each Q-learning round's start."""

from __future__ import annotations

import pytest

from fuzzy_irl_ros.envs.soccer.config import SoccerConfig
from fuzzy_irl_ros.tasks.soccer.settings import SoccerSettings
from fuzzy_irl_ros.tasks.soccer.starts import (
    EVAL_SETS,
    EXPLORING_SEED,
    HELDOUT_SEED,
    START_RANGES,
    START_SETS,
    TEST_SEED,
    eval_set_seed,
    exploring_starts_of,
    heldout_starts,
    range_of_seed,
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


# ------------------------------------------------------------------ the three start sets
def test_the_start_sets_and_their_ranges():
    assert list(START_SETS) == ["training", "validation", "test"] and EVAL_SETS == ("validation", "test")
    assert [r.name for r in START_SETS["training"]] == ["demonstrations", "exploring"]
    assert (HELDOUT_SEED, EXPLORING_SEED, TEST_SEED) == (1_000_000, 2_000_000, 4_000_000)
    assert [eval_set_seed(n) for n in EVAL_SETS] == [HELDOUT_SEED, TEST_SEED]
    with pytest.raises(ValueError, match="unknown evaluation set 'training'"):
        eval_set_seed("training")
    ranges = sorted(START_RANGES.values(), key=lambda r: r.first)
    assert all(a.first + a.size <= b.first for a, b in zip(ranges, ranges[1:]))  # no seed in two ranges
    assert range_of_seed(0).name == "demonstrations" and range_of_seed(1_000_099).name == "validation"
    assert range_of_seed(2_000_999).name == "exploring" and range_of_seed(4_000_000).name == "test"
    assert range_of_seed(3_000_000) is None and range_of_seed(-1) is None


def _key(start):
    (x, y, th), (bx, by) = start
    return (x, y, th, bx, by)


def test_the_three_start_sets_are_pairwise_disjoint_as_starts():
    """Training (the 30 demonstrations of the largest count and the 1,000 exploring starts), validation and test
    (1,000 held-out starts each, the tables use 100) share no start: not a seed, and not a start drawn from two
    seeds (``same_start``, which also catches a start read back rounded). Sorting by the robot's x makes the pairwise
    check a sweep over neighbours."""
    task30 = demonstrations_task(CONFIG, SoccerSettings(n_demos=30))
    assert max(d.seed for d in task30.demos) < 1_000_000
    sets = {
        "training": list(task30.starts) + exploring_starts_of(CONFIG, 1000, task30.starts),
        "validation": heldout_starts(CONFIG, 1000, task30.starts, eval_set_seed("validation")).starts,
        "test": heldout_starts(CONFIG, 1000, task30.starts, eval_set_seed("test")).starts,
    }
    seeds = {"validation": heldout_starts(CONFIG, 1000, task30.starts, eval_set_seed("validation")).seeds,
             "test": heldout_starts(CONFIG, 1000, task30.starts, eval_set_seed("test")).seeds}
    assert all(range_of_seed(s).start_set == name for name, ss in seeds.items() for s in ss)
    tagged = sorted((_key(s), name) for name, starts in sets.items() for s in starts)
    assert len(tagged) == 1030 + 2000
    for i, (k, name) in enumerate(tagged):
        for k2, name2 in tagged[i + 1:]:
            if k2[0] - k[0] > 1e-9:
                break
            assert not (name != name2 and same_start((k[:3], k[3:]), (k2[:3], k2[3:]))), (name, name2, k)


def test_the_exploring_starts_are_never_held_out_starts():
    """A copy that drew the exploring starts from the held-out seeds would fail here: every exploring start comes
    from the exploring range and none equals a validation or test start."""
    task = demonstrations_task(CONFIG, SoccerSettings())
    exploring = exploring_starts_of(CONFIG, 1000, task.starts)
    assert exploring == heldout_starts(CONFIG, 1000, task.starts, EXPLORING_SEED).starts
    held = {_key(s) for n in EVAL_SETS for s in heldout_starts(CONFIG, 100, task.starts, eval_set_seed(n)).starts}
    assert not held & {_key(s) for s in exploring}

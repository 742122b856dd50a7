"""envs.soccer.model: the transition model of the ball seen from the robot, measured in pymunk."""

import math

import numpy as np
import pytest
from numba import njit

from fuzzy_irl_ros.envs.soccer.config import SoccerConfig
from fuzzy_irl_ros.envs.soccer.model import load_or_build_model, measure, model_step


@pytest.fixture(scope="module")
def cache():
    return None  # the default cache (~/.cache/fuzzy_irl_ros): the model is measured once per machine


@pytest.fixture(scope="module")
def config():
    return SoccerConfig()


@pytest.fixture(scope="module")
def model(config, cache):
    return load_or_build_model(config, 2, 2, cache)


def test_model_agrees_with_pymunk(config, model):
    rng = np.random.default_rng(1)
    for _ in range(40):
        a, d = rng.uniform(0, 2 * math.pi), rng.uniform(0.2, 1.4)
        prev, act = int(rng.integers(5)), int(rng.integers(4))
        a1, d1, t1 = measure(config, a, d, prev, act)
        a2, d2, t2 = model.step(a, d, prev, act)
        assert abs((a1 - a2 + math.pi) % (2 * math.pi) - math.pi) < math.radians(4)
        assert abs(d1 - d2) < 0.012
        assert t1 == t2 is False  # far from the ball: no touch


def test_model_touch_and_cache(config, model, cache):
    a, d, touched = model.step(0.01, 0.125, 4, 0)  # ball just ahead, drive forward
    assert touched
    again = load_or_build_model(config, 2, 2, cache)  # from the cache file
    assert again.key == model.key and np.array_equal(again.delta, model.delta)


@njit
def _steps(xs, prevs, acts, tables):
    delta, touch, _, fine = tables
    out = np.empty((xs.shape[0], 3))
    for i in range(xs.shape[0]):
        a, d, t = model_step(xs[i, 0], xs[i, 1], prevs[i], acts[i], delta, touch, fine)
        out[i, 0], out[i, 1], out[i, 2] = a, d, 1.0 if t else 0.0
    return out


def test_compiled_model_step_on_the_tables_is_the_models_step(model):
    """``model_step`` on ``TransitionModel.tables()``'s (what the kernels call) is ``TransitionModel.step``, bit for
    bit, over the whole state range and beyond it (angles wrapped, distances clipped)."""
    rng = np.random.default_rng(4)
    xs = np.column_stack([rng.uniform(-1.0, 7.5, 3000), rng.uniform(-0.1, 2.0, 3000)])
    prevs, acts = rng.integers(0, 5, 3000), rng.integers(0, 4, 3000)
    got = _steps(xs, prevs, acts, model.tables())
    for (a, d), p, act, row in zip(xs, prevs, acts, got):
        a2, d2, t = model.step(a, d, int(p), int(act))
        assert (row[0], row[1], bool(row[2])) == (a2, d2, t)

"""The named readings (engine/readings.py): ``paper`` carries the literal options, ``ours`` and
``extended`` theirs, and the rules built from them (engine.methods.make_rule) use those options.

The expected option tables below are written out from docs/method.md ("Readings"), not taken from
the module, so that swapping two readings' options fails here.
"""

from __future__ import annotations

import math
from dataclasses import FrozenInstanceError

import numpy as np
import pytest

from fuzzy_irl_ros.engine.methods import METHODS, make_rule
from fuzzy_irl_ros.engine.readings import READINGS, Reading, get_reading
from fuzzy_irl_ros.engine.updates import DissimilarityRule, EnsembleRule, MaxEntRule, ProjectionRule

EXPECTED_OPTIONS = {
    "paper": {
        "projection": {},
        "ensemble": {"atol": 1e-6, "literal_squared": True},
        "dissimilarity": {"scale": "rms", "omega_init": "zero"},
        "fuzzy": {"scale": "rms", "omega_init": "zero"},
        "maxent": {"learning_rate": 3.0},
    },
    "ours": {
        "projection": {},
        "ensemble": {"atol": 1e-6, "literal_squared": False},
        "dissimilarity": {"scale": "per_feature", "omega_init": "zero"},
        "fuzzy": {"scale": "per_feature", "omega_init": "zero"},
        "maxent": {"learning_rate": 3.0},
    },
    "extended": {
        "projection": {},
        "ensemble": {"atol": 1e-6, "literal_squared": False},
        "dissimilarity": {"scale": "normalized", "omega_init": "zero"},
        "fuzzy": {"scale": "normalized", "omega_init": "zero"},
        "maxent": {"learning_rate": 30.0},
    },
}

EXPECTED_FIELDS = {  # name: (warm_start, ensemble_literal_squared, dissimilarity_scale, absorbing_goal, maxent step)
    "paper": (False, True, "rms", False, 3.0),
    "ours": (True, False, "per_feature", False, 3.0),
    "extended": (True, False, "normalized", True, 30.0),
}


def test_the_three_readings_exist():
    assert list(READINGS) == ["paper", "ours", "extended"]
    assert set(METHODS) == {"projection", "ensemble", "dissimilarity", "fuzzy", "maxent"}


@pytest.mark.parametrize("name", ["paper", "ours", "extended"])
def test_reading_fields(name):
    r = get_reading(name)
    assert r is READINGS[name] and r.name == name
    assert (r.warm_start, r.ensemble_literal_squared, r.dissimilarity_scale, r.absorbing_goal) == EXPECTED_FIELDS[name][:4]
    # shared by all readings: Algorithm 1's exact feature test, ω₀ = 0, w = 1.1
    assert (r.feature_match_atol, r.omega_init, r.fuzzy_width) == (1e-6, "zero", 1.1)
    assert r.maxent_learning_rate is None and r.maxent_step() == EXPECTED_FIELDS[name][4]
    assert r.to_dict() == {
        "name": name, "warm_start": EXPECTED_FIELDS[name][0], "ensemble_literal_squared": EXPECTED_FIELDS[name][1],
        "dissimilarity_scale": EXPECTED_FIELDS[name][2], "feature_match_atol": 1e-6, "omega_init": "zero",
        "fuzzy_width": 1.1, "maxent_learning_rate": None, "absorbing_goal": EXPECTED_FIELDS[name][3],
    }


@pytest.mark.parametrize("name", ["paper", "ours", "extended"])
def test_maxent_step_follows_the_goal_unless_set(name):
    r = get_reading(name)
    assert r.with_options(absorbing_goal=False).rule_options("maxent") == {"learning_rate": 3.0}
    assert r.with_options(absorbing_goal=True).rule_options("maxent") == {"learning_rate": 30.0}
    assert r.with_options(maxent_learning_rate=0.5).rule_options("maxent") == {"learning_rate": 0.5}


@pytest.mark.parametrize("name", ["paper", "ours", "extended"])
@pytest.mark.parametrize("method", ["projection", "ensemble", "dissimilarity", "fuzzy", "maxent"])
def test_rule_options_exact(name, method):
    assert get_reading(name).rule_options(method) == EXPECTED_OPTIONS[name][method]


def test_paper_options_are_not_ours():
    paper, ours = get_reading("paper"), get_reading("ours")
    for method in ("ensemble", "dissimilarity", "fuzzy"):
        assert paper.rule_options(method) != ours.rule_options(method)
    assert paper.warm_start is False and ours.warm_start is True


@pytest.mark.parametrize("name", ["paper", "ours", "extended"])
@pytest.mark.parametrize("method", ["projection", "ensemble", "dissimilarity", "fuzzy", "maxent"])
def test_make_rule_carries_reading_options(name, method):
    literal, scale = EXPECTED_FIELDS[name][1], EXPECTED_FIELDS[name][2]
    rule = make_rule(method, get_reading(name).rule_options(method))
    if method == "projection":
        assert type(rule) is ProjectionRule
    elif method == "ensemble":
        assert type(rule) is EnsembleRule
        assert rule.literal_squared is literal and rule.atol == 1e-6 and rule.rtol == 0.0
    elif method in ("dissimilarity", "fuzzy"):
        assert type(rule) is DissimilarityRule
        assert rule.scale == scale and rule.omega_init == "zero" and rule.name == method
    else:
        assert type(rule) is MaxEntRule
        assert rule.learning_rate == EXPECTED_FIELDS[name][4]  # the reading's, not MaxEntRule's default 0.1
    assert rule.initial_omega(3, np.random.default_rng(0)).tolist() == [0.0, 0.0, 0.0]


# ω after one update of the rule each reading builds, worked by hand.
# Ensemble: m = 4, D₀ = 1/4, only feature 0 mismatched: E = 1/4, α = ln 3, e^{−α} = 1/3.
#   AdaBoost.M1 (ours, extended): D ∝ [1/4, 1/12, 1/12, 1/12], Z = 1/2 → D = [1/2, 1/6, 1/6, 1/6]
#   as printed (paper, D²):        D ∝ [1/4, 1/48, 1/48, 1/48], Z = 5/16 → D = [4/5, 1/15, 1/15, 1/15]
#   ω₁ = D ⊙ Δμ with Δμ = [1, 0, 0, 0].
ENSEMBLE_OMEGA = {"paper": [0.8, 0.0, 0.0, 0.0], "ours": [0.5, 0.0, 0.0, 0.0], "extended": [0.5, 0.0, 0.0, 0.0]}
ENSEMBLE_D = {"paper": [0.8] + [1 / 15] * 3, "ours": [0.5] + [1 / 6] * 3, "extended": [0.5] + [1 / 6] * 3}
# Dissimilarity: μ_E = [2, 0, 0], μ_0 = [0, 1, 0] → range [2, 1, 0], Δμ = [2, −1, 0], Δμ/range = [1, −1, 0 (unvisited)].
#   rms (paper):          S = √((1 + 1 + 0)/3) = √(2/3) for every feature → ω₁ = √(2/3)·[2, −1, 0]
#   per_feature (ours):   S = [1, 1, 0]                                   → ω₁ = [2, −1, 0]
#   normalized (extended): S = [1/2, 1, 0]                                → ω₁ = [1, −1, 0]
R = math.sqrt(2.0 / 3.0)
DISSIMILARITY_OMEGA = {"paper": [2 * R, -R, 0.0], "ours": [2.0, -1.0, 0.0], "extended": [1.0, -1.0, 0.0]}


@pytest.mark.parametrize("name", ["paper", "ours", "extended"])
def test_ensemble_rule_of_each_reading_one_update(name):
    rule = make_rule("ensemble", get_reading(name).rule_options("ensemble"))
    omega, info = rule.update(np.zeros(4), np.array([1.0, 0.0, 0.0, 0.0]), np.zeros(4))
    np.testing.assert_allclose(omega, ENSEMBLE_OMEGA[name], rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(rule.d, ENSEMBLE_D[name], rtol=1e-12)
    assert info["error_rate"] == pytest.approx(0.25) and info["alpha"] == pytest.approx(math.log(3.0))


@pytest.mark.parametrize("method", ["dissimilarity", "fuzzy"])
@pytest.mark.parametrize("name", ["paper", "ours", "extended"])
def test_dissimilarity_rule_of_each_reading_one_update(name, method):
    rule = make_rule(method, get_reading(name).rule_options(method))
    omega, _ = rule.update(np.zeros(3), np.array([2.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]))
    np.testing.assert_allclose(omega, DISSIMILARITY_OMEGA[name], rtol=1e-12, atol=1e-15)


def test_with_options_leaves_the_named_reading_alone():
    wide = get_reading("paper").with_options(fuzzy_width=2.0)
    assert isinstance(wide, Reading) and wide.fuzzy_width == 2.0 and wide.name == "paper"
    assert wide.rule_options("ensemble") == EXPECTED_OPTIONS["paper"]["ensemble"]
    assert get_reading("paper").fuzzy_width == 1.1
    with pytest.raises(FrozenInstanceError):  # frozen: a reading cannot be changed in place
        get_reading("paper").warm_start = True


def test_unknown_reading_names_the_choices():
    with pytest.raises(ValueError, match=r"unknown reading 'nope'; choose from paper, ours, extended"):
        get_reading("nope")

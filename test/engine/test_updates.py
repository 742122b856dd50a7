"""IRL update rules (engine/updates.py) on hand-computed numbers, their state, and the IRL loop's checkpoint."""

import json
import math

import numpy as np
import pytest

from fuzzy_irl_ros.engine.features import OneHotFeatures
from fuzzy_irl_ros.engine.methods import make_rule
from fuzzy_irl_ros.engine.qlearning import QLearningConfig
from fuzzy_irl_ros.engine.tabular import TabularQLearner, TabularTask
from fuzzy_irl_ros.engine.updates import (
    DissimilarityRule,
    EnsembleRule,
    MaxEntRule,
    ProjectionRule,
    adaboost_feature_weights,
    classifier_weight,
    dissimilarity,
    ensemble_error_rate,
    feature_expectation_difference,
    mismatched_features,
    projection_point,
)

A = np.array


# --------------------------------------------------------------------------- projection
def test_projection_first_steps_abbeel_ng():
    mu_e = A([1.0, 1.0, 0.0, 0.0])
    mu_0 = A([0.0, 0.0, 1.0, 0.0])
    mu_1 = A([1.0, 0.0, 0.0, 1.0])
    rule = ProjectionRule()
    # iteration 0: μ̄_0 = μ_0, ω_1 = μ_E − μ_0
    omega_1, stats = rule.update(np.zeros(4), mu_e, mu_0)
    np.testing.assert_allclose(rule.mu_bar, [0.0, 0.0, 1.0, 0.0])
    np.testing.assert_allclose(omega_1, [1.0, 1.0, -1.0, 0.0])
    assert stats["t"] == pytest.approx(math.sqrt(3.0))
    # iteration 1: μ_1 − μ̄_0 = [1, 0, −1, 1], μ_E − μ̄_0 = [1, 1, −1, 0]
    # dot = 2, ‖·‖² = 3 → μ̄_1 = [0, 0, 1, 0] + 2/3 [1, 0, −1, 1] = [2/3, 0, 1/3, 2/3]
    omega_2, stats = rule.update(omega_1, mu_e, mu_1)
    np.testing.assert_allclose(rule.mu_bar, [2 / 3, 0.0, 1 / 3, 2 / 3])
    np.testing.assert_allclose(omega_2, [1 / 3, 1.0, -1 / 3, -2 / 3])  # ω_2 = μ_E − μ̄_1
    assert stats["t"] == pytest.approx(math.sqrt(1 / 9 + 1 + 1 / 9 + 4 / 9))
    # ω_2 is orthogonal to the segment μ̄_0 → μ_1 (μ̄_1 is the orthogonal projection)
    assert float(omega_2 @ (mu_1 - mu_0)) == pytest.approx(0.0, abs=1e-12)


def test_projection_point_degenerate_segment_keeps_point():
    mu_bar = A([0.5, 0.5, 0.0])
    out = projection_point(mu_bar, mu_bar.copy(), A([1.0, 0.0, 0.0]))
    np.testing.assert_array_equal(out, mu_bar)
    assert out is not mu_bar


# --------------------------------------------------------------------------- ensemble
def test_ensemble_equations_by_hand():
    d = np.full(4, 0.25)
    mu_e = A([1.0, 0.9, 0.0, 0.0])
    mu_i = A([1.0, 0.9, 0.0, 0.5])
    wrong = mismatched_features(mu_e, mu_i)
    assert wrong.tolist() == [False, False, False, True]
    assert mismatched_features(mu_e, mu_e + 5e-7).tolist() == [False] * 4  # exact test, atol 1e-6
    assert mismatched_features(mu_e, mu_e + 2e-6).tolist() == [True] * 4
    # eq 6: E = Σ_{wrong} D = 0.25
    e = ensemble_error_rate(d, wrong)
    assert e == pytest.approx(0.25)
    # eq 7: α = ln(0.75 / 0.25) = ln 3
    alpha = classifier_weight(e)
    assert alpha == pytest.approx(math.log(3.0))
    # AdaBoost.M1: matched × e^{−α} = 1/3 → [1/12, 1/12, 1/12, 1/4], Z = 1/2
    np.testing.assert_allclose(adaboost_feature_weights(d, wrong, alpha), [1 / 6, 1 / 6, 1 / 6, 1 / 2])
    # literal step 5: matched × D·e^{−α} = 1/4 · 1/3 → 1/48 each, mismatched 1/4 → Z = 15/48
    np.testing.assert_allclose(
        adaboost_feature_weights(d, wrong, alpha, literal_squared=True), [1 / 15, 1 / 15, 1 / 15, 12 / 15]
    )


def test_classifier_weight_extremes_are_finite():
    assert classifier_weight(0.5) == pytest.approx(0.0)
    assert classifier_weight(0.0) == pytest.approx(math.log((1 - 1e-10) / 1e-10))
    assert classifier_weight(1.0) == pytest.approx(-math.log((1 - 1e-10) / 1e-10))
    assert math.isfinite(classifier_weight(0.0)) and math.isfinite(classifier_weight(1.0))


def test_ensemble_rule_two_iterations_by_hand():
    rule = EnsembleRule()
    omega = A([0.1, 0.2, 0.3, 0.4])
    mu_e = A([1.0, 0.9, 0.0, 0.0])
    # iteration 1: only feature 4 wrong → D_1 = [1/6, 1/6, 1/6, 1/2] (above); Δμ = [0, 0, 0, −0.5]
    omega, stats = rule.update(omega, mu_e, A([1.0, 0.9, 0.0, 0.5]))
    assert stats["error_rate"] == pytest.approx(0.25)
    assert stats["alpha"] == pytest.approx(math.log(3.0))
    np.testing.assert_allclose(rule.d, [1 / 6, 1 / 6, 1 / 6, 1 / 2])
    # eq 9 with the *new* D: ω_4 = 0.4 + 1/2 · (−0.5) = 0.15
    np.testing.assert_allclose(omega, [0.1, 0.2, 0.3, 0.15])
    # iteration 2: features 1 and 4 wrong → E = 1/6 + 1/2 = 2/3, α = ln(1/2), e^{−α} = 2
    # matched ×2 → [1/6, 1/3, 1/3, 1/2], Z = 4/3 → D_2 = [1/8, 1/4, 1/4, 3/8]
    mu_2 = A([0.5, 0.9, 0.0, 0.2])  # Δμ = [0.5, 0, 0, −0.2]
    omega, stats = rule.update(omega, mu_e, mu_2)
    assert stats["error_rate"] == pytest.approx(2 / 3)
    assert stats["alpha"] == pytest.approx(math.log(0.5))
    np.testing.assert_allclose(rule.d, [1 / 8, 1 / 4, 1 / 4, 3 / 8])
    np.testing.assert_allclose(omega, [0.1 + 0.5 / 8, 0.2, 0.3, 0.15 - 0.2 * 3 / 8])


def test_ensemble_rule_literal_squared_by_hand():
    rule = EnsembleRule(literal_squared=True)
    omega, _ = rule.update(np.zeros(4), A([1.0, 0.9, 0.0, 0.0]), A([1.0, 0.9, 0.0, 0.5]))
    np.testing.assert_allclose(rule.d, [1 / 15, 1 / 15, 1 / 15, 0.8])
    np.testing.assert_allclose(omega, [0.0, 0.0, 0.0, -0.4])


# --------------------------------------------------------------------------- dissimilarity
def test_dissimilarity_equation_11_readings():
    delta = A([0.5, -1.0, 0.0, 2.0])
    rng_ = A([1.0, 2.0, 0.0, 4.0])  # feature 3 never varied: range 0
    # scaled Δμ/range = [0.5, −0.5, 0, 0.5]; scalar RMS over n = 4: sqrt(0.75 / 4)
    s = dissimilarity(delta, rng_, scale="rms")
    np.testing.assert_allclose(s, np.full(4, math.sqrt(0.1875)))
    # per-feature reading: S_j = |Δμ_j| / range_j, each feature's own term
    np.testing.assert_allclose(dissimilarity(delta, rng_, scale="per_feature"), [0.5, 0.5, 0.0, 0.5])
    # normalized extension: S_j = 1 / range_j (0 where never visited)
    np.testing.assert_allclose(dissimilarity(delta, rng_, scale="normalized"), [1.0, 0.5, 0.0, 0.25])
    with pytest.raises(ValueError):
        dissimilarity(delta, rng_, scale="bogus")
    with pytest.raises(ValueError):
        DissimilarityRule(scale="bogus")


def test_dissimilarity_rule_range_bookkeeping_and_eq_12():
    mu_e = A([1.0, 0.9, 0.0])
    rule = DissimilarityRule(scale="per_feature")
    # first μ_0: range from μ_E and μ_0 → low [1, 0, 0], high [1, 0.9, 0.9]
    omega, stats = rule.update(np.zeros(3), mu_e, A([1.0, 0.0, 0.9]))
    np.testing.assert_allclose(rule.range.low, [1.0, 0.0, 0.0])
    np.testing.assert_allclose(rule.range.high, [1.0, 0.9, 0.9])
    # Δμ = [0, 0.9, −0.9], S = [0, 1, 1] → ω_1 = [0, 0.9, −0.9]
    np.testing.assert_allclose(omega, [0.0, 0.9, -0.9])
    assert stats["dissimilarity"] == pytest.approx(math.sqrt(2 / 3))
    # μ_1 = [1.5, 0.45, 0]: high[0] grows to 1.5 → range [0.5, 0.9, 0.9]
    # Δμ = [−0.5, 0.45, 0], S = [1, 0.5, 0] → ω_2 = ω_1 + [−0.5, 0.225, 0]
    omega, _ = rule.update(omega, mu_e, A([1.5, 0.45, 0.0]))
    np.testing.assert_allclose(rule.range.low, [1.0, 0.0, 0.0])
    np.testing.assert_allclose(rule.range.high, [1.5, 0.9, 0.9])
    np.testing.assert_allclose(omega, [-0.5, 1.125, -0.9])
    # a μ below the old low extends the low end
    rule.update(omega, mu_e, A([0.2, 0.45, 0.0]))
    np.testing.assert_allclose(rule.range.low, [0.2, 0.0, 0.0])
    np.testing.assert_allclose(rule.range.high, [1.5, 0.9, 0.9])


def test_dissimilarity_rule_scalar_reading():
    mu_e = A([1.0, 0.9, 0.0])
    rule = DissimilarityRule(scale="rms")
    omega, _ = rule.update(np.zeros(3), mu_e, A([1.0, 0.0, 0.9]))
    # scaled = [0 (zero range), 1, −1] → S = sqrt(2/3) for every feature
    s1 = math.sqrt(2 / 3)
    np.testing.assert_allclose(omega, [0.0, 0.9 * s1, -0.9 * s1])
    omega2, _ = rule.update(omega, mu_e, A([1.5, 0.45, 0.0]))
    # scaled = [−0.5/0.5, 0.45/0.9, 0] = [−1, 0.5, 0] → S = sqrt(1.25 / 3)
    s2 = math.sqrt(1.25 / 3)
    np.testing.assert_allclose(omega2, omega + s2 * A([-0.5, 0.45, 0.0]))


def test_dissimilarity_random_initial_omega():
    rule = DissimilarityRule(omega_init="random", omega_init_scale=0.01)
    w = rule.initial_omega(50, np.random.default_rng(0))
    assert w.shape == (50,) and np.all(np.abs(w) <= 0.01) and np.any(w != 0.0)
    assert np.all(DissimilarityRule().initial_omega(5, np.random.default_rng(0)) == 0.0)


# --------------------------------------------------------------------------- maxent
def test_maxent_first_adam_step_is_learning_rate_times_sign():
    rule = MaxEntRule(learning_rate=0.1)
    omega = A([1.0, 2.0, 3.0, 4.0])
    mu_e = A([3.0, 0.0, 1.0, 0.5])
    mu_i = A([1.0, 0.01, 1.0, 0.495])  # gradient μ_E − μ_i = [2, −0.01, 0, 0.005]
    new, stats = rule.update(omega, mu_e, mu_i)
    np.testing.assert_allclose(new - omega, [0.1, -0.1, 0.0, 0.1], atol=1e-5)
    assert stats["gradient_norm"] == pytest.approx(math.sqrt(4 + 1e-4 + 2.5e-5))
    # second step with the same gradient: still ≈ lr·sign (bias-corrected moments are unchanged)
    new2, _ = rule.update(new, mu_e, mu_i)
    np.testing.assert_allclose(new2 - new, [0.1, -0.1, 0.0, 0.1], atol=1e-5)


def test_difference_is_expert_minus_agent():
    np.testing.assert_array_equal(feature_expectation_difference(A([1.0, 2.0]), A([0.5, 3.0])), [0.5, -1.0])


# --------------------------------------------------------------------------- reward-scale invariance
CORRIDOR_MAZE = ["S.#...", "..#.#.", "....#G"]


def _small_task():
    from fuzzy_irl_ros.envs.maze import parse_maze
    from fuzzy_irl_ros.experiments.maze import maze_task

    maze = parse_maze("\n".join(CORRIDOR_MAZE))
    return maze_task(maze, OneHotFeatures(maze.n_cells).matrix())


def test_q_learning_is_positively_homogeneous_in_the_reward():
    """irl-notes: multiplying ω by k > 0 scales Q by k and leaves every greedy path unchanged."""
    task = _small_task()
    cfg = QLearningConfig()  # warm start: Q carried across the iterations below
    rng = np.random.default_rng(5)
    omegas = [rng.normal(size=task.n_features) for _ in range(6)]
    omegas[0][task.terminal.nonzero()[0]] = 1.0
    base, scaled = TabularQLearner(task, cfg, seed=11), TabularQLearner(task, cfg, seed=11)
    paths_changed = set()
    for omega in omegas:
        a = base.learn(omega)
        b = scaled.learn(7.0 * omega)
        assert a.trajectory == b.trajectory
        np.testing.assert_allclose(scaled.q, 7.0 * base.q, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(b.mu, a.mu)
        paths_changed.add(tuple(a.trajectory))
    assert np.any(base.q != 0.0)
    assert len(paths_changed) > 1  # the ω's really produced different behaviour
    # and a negative scale is not an invariance: the greedy behaviour changes
    neg = TabularQLearner(task, cfg, seed=11)
    assert any(neg.learn(-omega).trajectory != TabularQLearner(task, cfg, seed=11).learn(omega).trajectory
               for omega in omegas)


# --------------------------------------------------------------------------- rule state round trip
MATCH_PATTERN = np.array([[1, 0, 0, 0], [1, 1, 0, 0], [0, 0, 1, 0], [1, 0, 0, 1], [0, 1, 1, 0], [1, 0, 1, 0]], bool)


def _mu_sequence(mu_e, seed):
    """Random μ_i, with a changing set of exactly matched features (so the ensemble's D keeps moving)."""
    rng = np.random.default_rng(seed)
    mus = rng.uniform(0.0, 1.0, size=(len(MATCH_PATTERN), mu_e.size))
    return np.where(MATCH_PATTERN, mu_e, mus)


RULE_METHOD_OPTIONS = [
    ("projection", {}),
    ("ensemble", {}),
    ("ensemble", {"literal_squared": True}),
    ("dissimilarity", {"scale": "per_feature"}),
    ("dissimilarity", {"scale": "rms"}),
    ("dissimilarity", {"scale": "normalized"}),
    ("fuzzy", {}),
    ("maxent", {"learning_rate": 0.3}),
]


@pytest.mark.parametrize("method,options", RULE_METHOD_OPTIONS)
def test_rule_state_round_trip_gives_identical_next_update(method, options):
    mu_e = A([0.5, 0.9, 0.1, 0.3])
    mus = _mu_sequence(mu_e, seed=3)
    rule = make_rule(method, options)
    omega = np.zeros(4)
    for mu in mus[:4]:
        omega, _ = rule.update(omega, mu_e, mu)
    state = json.loads(json.dumps(rule.state_dict()))
    restored = make_rule(method, options)
    restored.load_state_dict(state)
    for mu in mus[4:]:
        omega_a, stats_a = rule.update(omega, mu_e, mu)
        omega_b, stats_b = restored.update(omega, mu_e, mu)
        np.testing.assert_array_equal(omega_a, omega_b)
        assert stats_a == stats_b
        omega = omega_a
    # the state really matters: a fresh rule gives a different update here
    fresh = make_rule(method, options)
    omega_fresh, _ = fresh.update(omega, mu_e, mus[5])
    omega_cont, _ = rule.update(omega, mu_e, mus[5])
    assert not np.array_equal(omega_fresh, omega_cont)

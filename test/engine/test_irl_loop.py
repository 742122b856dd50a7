"""The IRL loop (engine/loop.py): counting, stopping, method names, and checkpoint/resume."""

import json

import numpy as np
import pytest

from fuzzy_irl_ros.engine.loop import IrlLoop, PolicyEvaluation, exact_path_match
from fuzzy_irl_ros.engine.methods import METHODS, make_rule
from fuzzy_irl_ros.engine.updates import DissimilarityRule, EnsembleRule, MaxEntRule, ProjectionRule


# --------------------------------------------------------------------------- loop checkpoint
class FakeLearner:
    """Deterministic learner: μ = a nonlinear function of ω, snapped to μ_E where within ``snap``."""

    def __init__(self, n_features, mu_expert=None, snap=0.0):
        rng = np.random.default_rng(42)
        self.n_features = n_features
        self.mix = rng.normal(size=(n_features, n_features)) / n_features
        self.offset = rng.uniform(0.0, 1.0, n_features)
        self.mu_expert, self.snap = mu_expert, snap

    def learn(self, omega):
        mu = self.offset + np.tanh(self.mix @ omega)
        if self.mu_expert is not None:  # exact matches of some features (the ensemble's "correct" samples)
            mu = np.where(np.abs(mu - self.mu_expert) < self.snap, self.mu_expert, mu)
        return PolicyEvaluation(mu=mu, trajectory=[0, 1], goal_reached=True, steps=1)


def never(_evaluation):
    return False


@pytest.mark.parametrize("method", METHODS)
def test_irl_loop_checkpoint_continues_identically(method):
    n = 6
    mu_e = FakeLearner(n).offset + np.linspace(-0.4, 0.4, n)
    learner = FakeLearner(n, mu_e, snap=0.3)
    options = {"fuzzy": {"scale": "per_feature"}, "maxent": {"learning_rate": 0.2}}.get(method, {})
    a = IrlLoop(method, mu_e, never, rule_options=options, max_iterations=50, seed=3)
    for _ in range(5):
        a.iterate(learner)
    state = json.loads(json.dumps(a.state_dict()))
    if method == "ensemble":
        assert np.ptp(state["rule_state"]["d"]) > 0.01  # D has moved away from uniform
    b = IrlLoop.from_state_dict(state, never)
    assert b.iteration == a.iteration == 5
    np.testing.assert_array_equal(b.omega, a.omega)
    for _ in range(7):
        ra, rb = a.iterate(learner), b.iterate(learner)
        assert ra.__dict__ == rb.__dict__
    np.testing.assert_array_equal(a.omega, b.omega)
    assert [r.__dict__ for r in a.history] == [r.__dict__ for r in b.history]
    assert b.iteration == 12 and not b.done
    # continuing differs from restarting with a fresh rule at the same ω (the state is not trivial)
    c = IrlLoop(method, mu_e, never, rule_options=options, max_iterations=50, seed=3)
    c.omega = np.asarray(state["omega"])
    for _ in range(7):
        c.iterate(learner)
    assert not np.array_equal(c.omega, a.omega)


def test_irl_loop_stops_at_match_without_update_and_at_cap():
    learner = FakeLearner(3)
    hits = iter([False, False, True])
    loop = IrlLoop("ensemble", learner.offset + 0.1, lambda ev: next(hits), max_iterations=10)
    loop.iterate(learner)
    loop.iterate(learner)
    before = loop.omega.copy()
    record = loop.iterate(learner)
    assert record.matched and loop.matched_at == 3 and loop.done
    np.testing.assert_array_equal(loop.omega, before)  # a matching iteration does not update ω
    with pytest.raises(RuntimeError):
        loop.iterate(learner)
    capped = IrlLoop("projection", learner.offset + 0.1, never, max_iterations=4)
    while not capped.done:
        capped.iterate(learner)
    assert capped.iteration == 4 and capped.matched_at is None


def test_irl_loop_rejects_bad_mu():
    loop = IrlLoop("projection", np.zeros(3), never)
    with pytest.raises(ValueError):
        loop.observe(PolicyEvaluation(mu=np.zeros(4), trajectory=[], goal_reached=False, steps=0))
    with pytest.raises(ValueError):
        loop.observe(PolicyEvaluation(mu=np.array([0.0, np.nan, 0.0]), trajectory=[], goal_reached=False, steps=0))
    with pytest.raises(ValueError):
        make_rule("nonsense")


def test_make_rule_maps_method_names_and_options():
    assert isinstance(make_rule("projection"), ProjectionRule)
    ens = make_rule("ensemble", {"literal_squared": True, "atol": 1e-3})
    assert isinstance(ens, EnsembleRule) and ens.literal_squared and ens.atol == 1e-3
    fuzzy = make_rule("fuzzy", {"scale": "rms"})
    assert isinstance(fuzzy, DissimilarityRule) and fuzzy.name == "fuzzy" and fuzzy.scale == "rms"
    assert make_rule("dissimilarity").name == "dissimilarity"
    assert DissimilarityRule.name == "dissimilarity"  # naming one "fuzzy" did not rename the class
    assert isinstance(make_rule("maxent", {"learning_rate": 0.5}), MaxEntRule)
    assert set(METHODS) == {"projection", "ensemble", "dissimilarity", "fuzzy", "maxent"}


def test_exact_path_match():
    match = exact_path_match([0, 1, 2])
    ev = lambda path, goal=True: PolicyEvaluation(mu=np.zeros(1), trajectory=path, goal_reached=goal, steps=len(path) - 1)
    assert match(ev([0, 1, 2]))
    assert match(ev(np.array([0, 1, 2])))
    assert not match(ev([0, 1, 2], goal=False))
    assert not match(ev([0, 1, 2, 2]))
    assert not match(ev([0, 3, 2]))
    assert not match(ev([0, 1]))


def test_epsilon_iteration_is_recorded_once():
    learner = FakeLearner(3)
    mu_e = learner.offset + np.tanh(learner.mix @ np.zeros(3))  # ω₀ = 0 already reproduces μ_E
    loop = IrlLoop("projection", mu_e, never, max_iterations=3, epsilon=1e-3)
    r = loop.iterate(learner)
    assert r.delta_mu_norm == pytest.approx(0.0) and loop.epsilon_at == 1 and not r.matched
    loop.iterate(learner)
    assert loop.epsilon_at == 1


def test_observe_with_matched_override():
    learner = FakeLearner(3)
    loop = IrlLoop("dissimilarity", learner.offset + 0.2, lambda ev: False)
    record = loop.observe(learner.learn(loop.omega), matched=True)
    assert record.matched and loop.matched_at == 1 and loop.done


# --------------------------------------------------------------------------- projection can stop moving
class ScriptedLearner:
    """Returns the μ of a script, one per call (a greedy path that repeats returns the same μ)."""

    def __init__(self, mus):
        self.mus, self.n_features = [np.asarray(m, dtype=float) for m in mus], len(mus[0])
        self.calls = 0

    def learn(self, omega):
        mu = self.mus[min(self.calls, len(self.mus) - 1)]
        self.calls += 1
        return PolicyEvaluation(mu=mu, trajectory=[0], goal_reached=False, steps=0)


MU_E = np.array([1.0, 0.5, 0.0])
A, B = [0.2, 0.1, 0.7], [0.6, 0.0, 0.4]


def test_projection_step_is_exactly_zero_when_the_path_repeats():
    loop = IrlLoop("projection", MU_E, never, max_iterations=20)
    learner = ScriptedLearner([A])  # the first policy's path, over and over: μ_i = μ̄₀ = μ₀
    omegas = []
    for _ in range(3):
        loop.iterate(learner)
        omegas.append(loop.omega.copy())
    np.testing.assert_array_equal(omegas[0], MU_E - np.asarray(A))  # ω₁ = μ_E − μ̄₀
    np.testing.assert_array_equal(omegas[1], omegas[0])
    np.testing.assert_array_equal(omegas[2], omegas[0])
    assert loop.unchanged_since == 2 and loop.stalled_at is None and not loop.done  # patience 0: never stops


def test_stall_patience_ends_the_run_as_a_failure_and_names_the_first_still_iteration():
    loop = IrlLoop("projection", MU_E, never, max_iterations=50, stall_patience=4)
    learner = ScriptedLearner([A])
    while not loop.done:
        loop.iterate(learner)
    # iteration 1's update moves ω from ω₀ = 0; iterations 2, 3, 4, 5 leave it as it is
    assert loop.stalled_at == 2 and loop.iteration == 5 and loop.matched_at is None


def test_a_move_resets_the_stall_count():
    loop = IrlLoop("projection", MU_E, never, max_iterations=4, stall_patience=4)
    learner = ScriptedLearner([A, A, A, B])  # still at 2 and 3, then a new path moves the projection
    while not loop.done:
        loop.iterate(learner)
    assert loop.iteration == 4 and loop.stalled_at is None and loop.unchanged_since is None


def test_stall_state_survives_a_checkpoint():
    learner = ScriptedLearner([A])
    a = IrlLoop("projection", MU_E, never, max_iterations=50, stall_patience=5)
    for _ in range(3):
        a.iterate(learner)
    b = IrlLoop.from_state_dict(json.loads(json.dumps(a.state_dict())), never)
    assert (b.stall_patience, b.unchanged_since, b.stalled_at) == (5, 2, None)
    while not b.done:
        b.iterate(learner)
    assert b.stalled_at == 2 and b.iteration == 6


def test_rules_that_always_move_never_stall():
    for method in ("ensemble", "dissimilarity", "maxent"):
        loop = IrlLoop(method, MU_E, never, max_iterations=30, stall_patience=2)
        learner = ScriptedLearner([A])  # the same μ every time: Δμ ≠ 0, so these rules still step
        while not loop.done:
            loop.iterate(learner)
        assert loop.stalled_at is None and loop.iteration == 30, method

"""The Q-learner as its own option (engine.methods.Q_LEARNERS), separate from the feature map Φ and the update rule.

``auto`` reproduces the pairing before the option (the fuzzy Q-learner iff the fuzzy feature map); ``crisp`` /
``fuzzy`` force tabular or membership-weighted Q while R = ω·φ and μ keep the feature map — in mountain car and
in soccer (model learner and pymunk learner); the maze does not offer the option.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from fuzzy_irl_ros.cli import main as cli_main
from fuzzy_irl_ros.engine.methods import FEATURE_MAPS, METHODS, Q_LEARNERS, uses_fuzzy_features, uses_fuzzy_q_learner
from fuzzy_irl_ros.engine.kernels import QSchedule
from fuzzy_irl_ros.engine.qlearning import QLearningConfig, seed_kernels
from fuzzy_irl_ros.engine.readings import get_reading
from fuzzy_irl_ros.envs.mountain_car import gym_step
from fuzzy_irl_ros.experiments.mountain_car import (
    MOUNTAIN_CAR_Q,
    MountainCarSetup,
    MountainCarTask,
    mc_q_learning,
    run_mountain_car,
)

SETUP = MountainCarSetup(n_starts=1)


# ------------------------------------------------------------------ the rule
def test_auto_follows_the_feature_map_and_crisp_fuzzy_force():
    assert Q_LEARNERS == ("auto", "crisp", "fuzzy")
    for method in METHODS:
        for features in FEATURE_MAPS:
            assert uses_fuzzy_q_learner(method, "auto", features) is uses_fuzzy_features(method, features)
            assert uses_fuzzy_q_learner(method, "crisp", features) is False
            assert uses_fuzzy_q_learner(method, "fuzzy", features) is True
        assert uses_fuzzy_q_learner(method) is (method == "fuzzy")  # the paper's pairing


def test_bad_values_are_rejected():
    with pytest.raises(ValueError, match="Q-learner"):
        uses_fuzzy_q_learner("fuzzy", "onehot")
    with pytest.raises(ValueError, match="feature map"):
        uses_fuzzy_q_learner("fuzzy", "crisp", "crisp")
    with pytest.raises(ValueError, match="IRL method"):
        uses_fuzzy_q_learner("nope", "crisp")


@pytest.mark.parametrize("env", ["mountain-car", "soccer"])
def test_cli_rejects_an_unknown_q_learner(env, capsys):
    with pytest.raises(SystemExit) as exc:
        cli_main(["experiment", env, "--q-learner", "tabular"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "--q-learner" in err and "'auto', 'crisp', 'fuzzy'" in err


def test_maze_has_no_q_learner_option(capsys):
    """The maze's Q is tabular on its cells: the option is not offered, and argparse says so by name."""
    with pytest.raises(SystemExit) as exc:
        cli_main(["experiment", "maze", "--q-learner", "crisp"])
    assert exc.value.code == 2
    assert "unrecognized arguments: --q-learner" in capsys.readouterr().err


def test_help_explains_auto(capsys):
    with pytest.raises(SystemExit):
        cli_main(["experiment", "mountain-car", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "--q-learner {auto,crisp,fuzzy}" in text and "'auto' (default) follows the feature map" in text


# ------------------------------------------------------------------ mountain car
def _one_step_q(fuzzy_features: bool, fuzzy_q: bool, omega: np.ndarray, start=(-0.5, 0.0)):
    """Q after one Q-learning step from ``start`` (α = 1, so Q[c, a] = m_c(x) R(x'))."""
    task = MountainCarTask(SETUP, fuzzy_features, 200, 0.99)
    g = task.grid
    q = np.zeros((g.n_features, 3))
    seed_kernels(3)
    one_step = QSchedule(rounds=1, max_steps=1, alpha=1.0, gamma=0.99, epsilon=0.0, absorbing=False)
    mc_q_learning(q, omega, np.array([start]), task.dynamics.as_tuple(), g.kernel_args(fuzzy_q), one_step, fuzzy_q,
                  fuzzy_features)
    (a,) = np.flatnonzero(np.any(q != 0.0, axis=0))  # the one action taken
    p, v, _ = gym_step(start[0], start[1], int(a), *task.dynamics.as_tuple())
    return task, q, int(a), (p, v)


def test_mountain_car_crisp_q_with_fuzzy_features():
    """Crisp Q-learner, fuzzy Φ: one updated cell (the crisp cell of x), its value the membership-weighted reward."""
    omega = np.arange(144, dtype=np.float64)  # integer per cell: a one-hot reward is an integer, a fuzzy one is not
    task, q, a, x_next = _one_step_q(True, False, omega)
    fg = task.grid.fuzzy_grid()
    (row,) = np.flatnonzero(q[:, a])
    assert row == fg.crisp_cell((-0.5, 0.0))
    expected = float(omega @ fg.phi(x_next))
    assert q[row, a] == pytest.approx(expected, rel=1e-12)
    assert expected != round(expected)  # it is not ω at the crisp cell of x'


def test_mountain_car_fuzzy_q_with_onehot_features():
    """Fuzzy Q-learner, one-hot Φ: the update is spread over x's memberships, the reward is ω at x''s crisp cell."""
    omega = np.arange(144, dtype=np.float64) + 1.0
    task, q, a, x_next = _one_step_q(False, True, omega)
    fg = task.grid.fuzzy_grid()
    m = fg.phi((-0.5, 0.0))
    assert np.count_nonzero(m) == 4 and np.count_nonzero(q[:, a]) == 4
    np.testing.assert_allclose(q[:, a], m * omega[fg.crisp_cell(x_next)], rtol=1e-12)


def test_mountain_car_auto_is_the_pairing():
    """auto = the explicit pairing: (fuzzy Φ, fuzzy Q) for the fuzzy method, (one-hot, crisp) for the others."""
    reading = get_reading("ours")
    for method, features, q_learner in (("fuzzy", "fuzzy", "fuzzy"), ("projection", "onehot", "crisp")):
        auto = run_mountain_car(method, 1, reading, MOUNTAIN_CAR_Q, SETUP, max_iterations=3, keep_detail=True)
        forced = run_mountain_car(method, 1, reading, MOUNTAIN_CAR_Q, SETUP, max_iterations=3, keep_detail=True,
                                  features=features, q_learner=q_learner)
        assert auto.delta_mu_norms == forced.delta_mu_norms and np.array_equal(auto.omega, forced.omega)
    # --features fuzzy alone still brings the fuzzy Q-learner (q_learner auto), as before the option
    a = run_mountain_car("projection", 1, reading, MOUNTAIN_CAR_Q, SETUP, max_iterations=3, keep_detail=True,
                         features="fuzzy")
    b = run_mountain_car("projection", 1, reading, MOUNTAIN_CAR_Q, SETUP, max_iterations=3, keep_detail=True,
                         features="fuzzy", q_learner="fuzzy")
    assert a.delta_mu_norms == b.delta_mu_norms


def test_mountain_car_four_combinations_differ():
    """Φ × Q-learner: four different runs; the same Φ gives the same μ_E whatever the Q-learner."""
    reading = get_reading("ours")
    runs = {(f, q): run_mountain_car("projection", 1, reading, MOUNTAIN_CAR_Q, SETUP, max_iterations=3,
                                     keep_detail=True, features=f, q_learner=q)
            for f in ("onehot", "fuzzy") for q in ("crisp", "fuzzy")}
    curves = {k: tuple(r.delta_mu_norms) for k, r in runs.items()}
    assert len(set(curves.values())) == 4, curves
    # projection's ω₁ = μ_E − μ₀ with μ₀ of the policy of ω₀ = 0: Q stays 0, the greedy policy is the same
    # for every Q-learner, so iteration 1 depends on Φ only
    assert curves[("onehot", "crisp")][0] == curves[("onehot", "fuzzy")][0]
    assert curves[("fuzzy", "crisp")][0] == curves[("fuzzy", "fuzzy")][0]
    assert curves[("onehot", "crisp")][0] != curves[("fuzzy", "crisp")][0]


def test_mountain_car_cli_records_a_forced_q_learner(tmp_path, capsys):
    common = ["experiment", "mountain-car", "--seeds", "1", "--jobs", "1", "--no-progress", "--readings", "ours",
              "--starts", "1", "--max-iterations", "2", "--methods", "projection"]
    assert cli_main([*common, "--features", "fuzzy", "--q-learner", "crisp", "--json", str(tmp_path / "f.json")]) == 0
    out = capsys.readouterr().out
    assert "fuzzy features for every method, crisp Q-learner for every method" in out
    doc = json.loads((tmp_path / "f.json").read_text())
    assert doc["features"] == "fuzzy" and doc["q_learner"] == "crisp"
    assert cli_main([*common, "--json", str(tmp_path / "a.json")]) == 0
    assert "Q-learner for every method" not in capsys.readouterr().out
    assert "q_learner" not in json.loads((tmp_path / "a.json").read_text())  # auto: as the tables before it


# ------------------------------------------------------------------ soccer
@pytest.fixture(scope="module")
def soccer():
    from fuzzy_irl_ros.envs.soccer.config import SoccerConfig
    from fuzzy_irl_ros.envs.soccer.model import load_or_build_model
    from fuzzy_irl_ros.experiments.soccer import cached_task
    from fuzzy_irl_ros.tasks.soccer.settings import SoccerSettings

    config = SoccerConfig()
    return config, cached_task(config, SoccerSettings()), load_or_build_model(config, 2, 2, None)


@pytest.mark.parametrize("learner", ["model", "pymunk"])
def test_soccer_auto_is_the_pairing_and_the_combinations_differ(soccer, learner):
    from fuzzy_irl_ros.experiments.soccer import run_soccer
    from fuzzy_irl_ros.tasks.soccer.settings import SoccerSettings

    config = soccer[0]
    settings = SoccerSettings(n_demos=1, learner=learner)
    cfg = QLearningConfig(alpha=0.7, gamma=0.9, epsilon=0.05, rounds=100 if learner == "model" else 4,
                          max_steps=100 if learner == "model" else 30)
    reading = get_reading("ours")

    def run(method, **kw):
        r = run_soccer(config, settings, method, 0, reading, cfg, max_iterations=3, keep_detail=True, outcome=False,
                       **kw)
        return tuple(r.delta_mu_norms), np.asarray(r.q)

    auto = run("fuzzy")
    forced = run("fuzzy", features="fuzzy", q_learner="fuzzy")
    assert auto[0] == forced[0] and np.array_equal(auto[1], forced[1])
    combos = {(f, q): run("projection", features=f, q_learner=q) for f in ("onehot", "fuzzy") for q in ("crisp", "fuzzy")}
    assert combos[("onehot", "crisp")][0] == run("projection")[0]
    qs = [c[1] for c in combos.values()]
    assert all(not np.array_equal(qs[i], qs[j]) for i in range(4) for j in range(i + 1, 4))

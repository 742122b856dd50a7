"""Reward features (engine/features.py) and feature expectations (engine/expectations.py)."""

import numpy as np
import pytest

from fuzzy_irl_ros.engine.expectations import (
    discounted_feature_sum,
    feature_expectations,
    tabular_feature_expectations,
)
from fuzzy_irl_ros.engine.features import (
    FuzzyGrid,
    OneHotFeatures,
    linear_reward,
    triangular_memberships_1d,
)

GRIDS = [
    FuzzyGrid(lows=(0.0, 0.0), highs=(4.0, 360.0), counts=(4, 4), wrap=(False, True)),
    FuzzyGrid(lows=(0.0, 0.0), highs=(4.0, 360.0), counts=(4, 4), wrap=(False, False)),
    FuzzyGrid(lows=(0.0, 0.0), highs=(4.0, 360.0), counts=(4, 4), wrap=(True, True)),
    FuzzyGrid(lows=(-1.0, 0.0), highs=(1.0, 10.0), counts=(5, 7), wrap=(False, True), width=2.5),
    FuzzyGrid(lows=(-1.0, 0.0), highs=(1.0, 10.0), counts=(5, 7), width=2.5),
    FuzzyGrid(lows=(0.0, -2.0, 0.0), highs=(3.0, 2.0, 6.28), counts=(3, 4, 6), wrap=(False, False, True)),
    FuzzyGrid(lows=(0.0, -2.0, 0.0), highs=(3.0, 2.0, 6.28), counts=(3, 4, 6), wrap=(True, False, True), width=2.5),
    FuzzyGrid(lows=(0.0, -2.0, 0.0), highs=(3.0, 2.0, 6.28), counts=(3, 4, 6), width=2.5),
]


# --------------------------------------------------------------------------- fuzzy grid
@pytest.mark.parametrize("grid", GRIDS, ids=lambda g: f"{len(g.counts)}d-wrap{g.wrap}-w{g.width}")
def test_memberships_sum_to_one_at_random_points(grid):
    rng = np.random.default_rng(0)
    lows, highs = np.array(grid.lows), np.array(grid.highs)
    span = highs - lows
    # inside the grid and a little beyond it on both sides
    points = rng.uniform(lows - 0.2 * span, highs + 0.2 * span, size=(300, len(grid.counts)))
    for p in points:
        cells, weights = grid.memberships(p)
        assert cells.shape == weights.shape
        assert np.all(weights > 0.0)
        assert np.all((cells >= 0) & (cells < grid.n_features))
        assert len(set(cells.tolist())) == len(cells), "a cell listed twice"
        assert weights.sum() == pytest.approx(1.0, abs=1e-12)
        phi = grid.phi(p)
        assert phi.shape == (grid.n_features,)
        assert phi.sum() == pytest.approx(1.0, abs=1e-12)
        assert np.all(phi >= 0.0)


@pytest.mark.parametrize("width", [1.0, 2.5])
def test_1d_memberships_sum_to_one(width):
    rng = np.random.default_rng(1)
    for x in rng.uniform(-3.0, 13.0, 200):
        for wrap in (False, True):
            cells, w = triangular_memberships_1d(float(x), 0.0, 10.0, 5, wrap, width)
            assert w.sum() == pytest.approx(1.0, abs=1e-12)
            assert np.all((cells >= 0) & (cells < 5))


def test_width_one_activates_two_neighbours_by_linear_interpolation():
    # centres 1, 3, 5, 7, 9; x = 4.5 lies 3/4 of the way from centre 3 to centre 5
    cells, w = triangular_memberships_1d(4.5, 0.0, 10.0, 5, False, 1.0)
    assert cells.tolist() == [1, 2]
    np.testing.assert_allclose(w, [0.25, 0.75])


def test_wrapped_dimension_top_activates_last_and_first_cell():
    # angle grid [0, 360) in 4 cells, centres 45, 135, 225, 315
    cells, w = triangular_memberships_1d(359.0, 0.0, 360.0, 4, True, 1.0)
    assert sorted(cells.tolist()) == [0, 3]
    got = dict(zip(cells.tolist(), w.tolist()))
    # 359 is 44° past the last centre (315) and 46° short of the first (45 + 360)
    assert got[3] == pytest.approx(46 / 90)
    assert got[0] == pytest.approx(44 / 90)
    # just above 0 is the mirror image: mostly the first cell, a little of the last
    cells, w = triangular_memberships_1d(1.0, 0.0, 360.0, 4, True, 1.0)
    got = dict(zip(cells.tolist(), w.tolist()))
    assert sorted(got) == [0, 3]
    assert got[0] == pytest.approx(46 / 90)
    assert got[3] == pytest.approx(44 / 90)
    # same in 2-D: a point just below 360° in the wrapped angle dimension
    grid = FuzzyGrid(lows=(0, 0), highs=(4, 360), counts=(4, 4), wrap=(False, True))
    cells, w = grid.memberships((0.5, 359.9))  # distance exactly on centre 0
    assert sorted(cells.tolist()) == [0, 3]


def test_unwrapped_beyond_outer_centre_is_fully_in_outer_cell():
    for x in (3.6, 3.99, 4.5, 100.0):
        cells, w = triangular_memberships_1d(x, 0.0, 4.0, 4, False, 1.0)
        assert cells.tolist() == [3] and w.tolist() == [1.0], x
    for x in (0.4, 0.01, -0.5, -100.0):
        cells, w = triangular_memberships_1d(x, 0.0, 4.0, 4, False, 1.0)
        assert cells.tolist() == [0] and w.tolist() == [1.0], x
    # in 2-D the unwrapped distance dimension past its top, the angle dimension on a centre
    grid = FuzzyGrid(lows=(0, 0), highs=(4, 360), counts=(4, 4), wrap=(False, True))
    cells, w = grid.memberships((3.9, 135.0))
    assert cells.tolist() == [3 * 4 + 1]
    assert w.tolist() == pytest.approx([1.0])
    # while a wrapped dimension past its top wraps around instead
    cells, w = triangular_memberships_1d(3.9, 0.0, 4.0, 4, True, 1.0)
    assert sorted(cells.tolist()) == [0, 3]


def test_paper_worked_example_figs_4_and_5():
    """§3.3: input (1.3, 99°) → 0.08 ω1 + 0.12 ω2 + 0.32 ω5 + 0.48 ω6 (paper's 1-based names)."""
    grid = FuzzyGrid(lows=(0, 0), highs=(4, 360), counts=(4, 4), wrap=(False, True))
    cells, w = grid.memberships((1.3, 99))
    got = dict(zip(cells.tolist(), w.tolist()))
    assert sorted(got) == [0, 1, 4, 5]
    # distance 1.3: 0.2 in cell (0.5) and 0.8 in cell (1.5); angle 99: 0.4 in (45°), 0.6 in (135°)
    expected = {0: 0.2 * 0.4, 1: 0.2 * 0.6, 4: 0.8 * 0.4, 5: 0.8 * 0.6}
    for cell, m in expected.items():
        assert got[cell] == pytest.approx(m, abs=1e-12)
    assert [round(got[c], 10) for c in (0, 1, 4, 5)] == [0.08, 0.12, 0.32, 0.48]

    omega = np.arange(1.0, 17.0) ** 1.5  # distinct weights ω1 … ω16
    w1, w2, w5, w6 = omega[0], omega[1], omega[4], omega[5]
    reward = linear_reward(omega, grid.phi((1.3, 99)))
    assert reward == pytest.approx(0.08 * w1 + 0.12 * w2 + 0.32 * w5 + 0.48 * w6, rel=1e-12)


@pytest.mark.parametrize("grid", GRIDS, ids=lambda g: f"{len(g.counts)}d-wrap{g.wrap}-w{g.width}")
def test_crisp_cell_is_max_membership_cell_at_centres(grid):
    centres = grid.cell_centres()
    assert centres.shape == (grid.n_features, len(grid.counts))
    for k, x in enumerate(centres):
        assert grid.crisp_cell(x) == k
        phi = grid.phi(x)
        assert int(np.argmax(phi)) == k
        if grid.width == 1.0:
            assert phi[k] == pytest.approx(1.0)


def test_crisp_cell_inside_cells_and_wrap():
    grid = FuzzyGrid(lows=(0, 0), highs=(4, 360), counts=(4, 4), wrap=(False, True))
    assert grid.crisp_cell((1.3, 99)) == 1 * 4 + 1
    assert grid.crisp_cell((0.0, 0.0)) == 0
    assert grid.crisp_cell((3.99, 359.9)) == 15
    assert grid.crisp_cell((5.0, 370.0)) == 3 * 4 + 0  # distance clipped, angle wrapped
    assert grid.crisp_cell((-1.0, -10.0)) == 0 * 4 + 3


def test_padded_memberships_and_matrix_agree_with_phi():
    grid = GRIDS[3]
    rng = np.random.default_rng(2)
    points = rng.uniform((-1, 0), (1, 10), size=(20, 2))
    cells, weights = grid.padded_memberships(points)
    dense = grid.matrix_at(points)
    for r, p in enumerate(points):
        rebuilt = np.zeros(grid.n_features)
        np.add.at(rebuilt, cells[r], weights[r])
        np.testing.assert_allclose(rebuilt, grid.phi(p))
        np.testing.assert_allclose(dense[r], grid.phi(p))


def test_fuzzy_grid_rejects_bad_dimensions():
    with pytest.raises(ValueError):
        FuzzyGrid(lows=(0,), highs=(1, 2), counts=(2, 2))
    with pytest.raises(ValueError):
        FuzzyGrid(lows=(1,), highs=(1,), counts=(2,))
    with pytest.raises(ValueError):
        FuzzyGrid(lows=(0,), highs=(1,), counts=(2,), width=0.0)
    with pytest.raises(ValueError):
        FuzzyGrid(lows=(0, 0), highs=(1, 1), counts=(2, 2), wrap=(True,))


# --------------------------------------------------------------------------- one-hot
def test_one_hot_features():
    f = OneHotFeatures(5)
    assert f.n_features == 5
    phi = f.matrix()
    assert phi.shape == (5, 5)
    np.testing.assert_array_equal(phi, np.eye(5))
    omega = np.array([0.5, -1.0, 2.0, 0.0, 3.0])
    np.testing.assert_allclose(linear_reward(omega, phi), omega)  # R(s) = ω_s
    assert linear_reward(omega, phi[2]) == 2.0
    with pytest.raises(ValueError):
        OneHotFeatures(0)


# --------------------------------------------------------------------------- expectations
def test_discounted_sum_three_state_path_by_hand():
    gamma = 0.9
    phi = OneHotFeatures(3).matrix()
    path = [0, 2, 1]  # s0 = 0, s1 = 2, s2 = 1
    # μ = γ^0 φ(0) + γ^1 φ(2) + γ^2 φ(1) = [1, 0.81, 0.9]
    expected = np.array([1.0, 0.81, 0.9])
    np.testing.assert_allclose(discounted_feature_sum(phi[path], gamma), expected)
    np.testing.assert_allclose(tabular_feature_expectations([path], phi, gamma), expected)
    # a path that revisits a state sums the discounted visits: 0, 1, 0 → [1 + 0.81, 0.9, 0]
    np.testing.assert_allclose(tabular_feature_expectations([[0, 1, 0]], phi, gamma), [1.81, 0.9, 0.0])
    # several trajectories: the mean
    np.testing.assert_allclose(
        tabular_feature_expectations([path, [1, 1]], phi, gamma), (expected + np.array([0.0, 1.9, 0.0])) / 2
    )


def test_discounted_sum_fuzzy_features_by_hand():
    phis = np.array([[0.25, 0.75], [1.0, 0.0], [0.5, 0.5]])
    # [0.25 + 0.5·1 + 0.25·0.5, 0.75 + 0 + 0.25·0.5]
    np.testing.assert_allclose(discounted_feature_sum(phis, 0.5), [0.875, 0.875])
    np.testing.assert_allclose(feature_expectations([phis], 0.5), [0.875, 0.875])


def test_expectations_reject_bad_input():
    with pytest.raises(ValueError):
        discounted_feature_sum(np.zeros(3), 0.9)
    with pytest.raises(ValueError):
        feature_expectations([], 0.9)

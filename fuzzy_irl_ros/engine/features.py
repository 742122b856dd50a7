"""Reward features φ(s) and the linear reward R(s) = ω·φ(s).

Two feature maps are provided:

* :class:`OneHotFeatures` — the paper's 0/1 state indicators (§2.1).
* :class:`FuzzyGrid` — triangular memberships over a regular grid (§3.3, Figs 4–5).
  A continuous point activates the neighbouring grid cells; its membership in a cell
  is the product of 1-D triangular memberships, and the memberships sum to 1.
  Dimensions may wrap around (angles).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numba import njit


def linear_reward(omega: np.ndarray, phi: np.ndarray) -> np.ndarray:
    """Eq. (1): R(s) = ω·φ(s).

    ``phi`` is one feature vector (K,) or a matrix of them (S, K); returns R for each row.
    """
    return np.asarray(phi, dtype=np.float64) @ np.asarray(omega, dtype=np.float64)


@njit(cache=True, inline='always')
def linear_reward_active(omega, cells, weights, n_active):
    """Eq. (1) over a state's active cells: R(x) = ω·φ(x) = Σ_c m_c(x) ω_c (compiled, allocation-free).

    ``cells[:n_active]`` / ``weights[:n_active]`` are the output of :func:`memberships_into`
    (or one crisp cell with weight 1).
    """
    r = 0.0
    for i in range(n_active):
        r += weights[i] * omega[cells[i]]
    return r


class OneHotFeatures:
    """φ_k(s) = 1 if s is state k else 0 — the paper's 0/1 features (eq. 1)."""

    def __init__(self, n_states: int):
        if n_states < 1:
            raise ValueError(f"n_states must be >= 1, got {n_states}")
        self.n_features = int(n_states)

    def matrix(self) -> np.ndarray:
        """The (S, K) feature matrix Φ with Φ[s] = φ(s)."""
        return np.eye(self.n_features)


# --------------------------------------------------------------------------- triangular memberships (§3.3)
# The single implementation of Figs 4–5: every feature map, Q-learner and experiment kernel calls
# :func:`memberships_into` (allocation-free, callable from other compiled kernels); the allocating
# :func:`grid_memberships` / :meth:`FuzzyGrid.memberships` are thin wrappers around it.
@njit(cache=True, inline='always')
def _triangles_1d_into(x, low, high, count, wrap, width, cells, weights, row):
    """1-D triangular memberships of ``x`` into ``cells[row]``/``weights[row]`` (≥ 2·ceil(width) slots); returns n.

    Clipped or wrapped indices that coincide are merged into one slot; the memberships are
    normalised to sum to 1; if no triangle is active the nearest cell gets membership 1.
    (Rows of 2-D buffers are indexed, not sliced: a view costs two reference-count updates.)
    """
    step = (high - low) / count
    u = (x - low) / step - 0.5  # position in cell units; centre i sits at u == i
    reach = int(np.ceil(width))
    base = int(np.floor(u))
    n = 0
    unit = width == 1.0  # the default: x / 1.0 is x, so the division per candidate can be skipped
    for i in range(base - reach + 1, base + reach + 1):
        w = 1.0 - (abs(u - i) if unit else abs(u - i) / width)
        if w <= 0.0:
            continue
        c = i % count if wrap else min(max(i, 0), count - 1)
        merged = False
        for j in range(n):  # clipped or wrapped indices may coincide: merge them
            if cells[row, j] == c:
                weights[row, j] += w
                merged = True
                break
        if not merged:
            cells[row, n] = c
            weights[row, n] = w
            n += 1
    if n == 0:
        r = int(round(u))
        cells[row, 0] = r % count if wrap else min(max(r, 0), count - 1)
        weights[row, 0] = 1.0
        n = 1
    total = 0.0
    for j in range(n):
        total += weights[row, j]
    if total != 1.0:  # often exactly 1 already (two triangles of width 1), and w / 1.0 is w
        for j in range(n):
            weights[row, j] /= total
    return n


@njit(cache=True, inline='always')
def memberships_into(x, lows, highs, counts, wrap, width, out_cells, out_weights, scratch_cells, scratch_weights):
    """Product triangular memberships of ``x`` over a D-dim C-ordered grid, into buffers; returns n_active.

    The §3.3 memberships (see :class:`FuzzyGrid`): per dimension the 1-D triangles (wrapping
    or clipped, coinciding cells merged, normalised), then their products in C order (last
    dimension fastest). ``x``, ``lows``, ``highs``, ``counts``, ``wrap`` are length-D arrays or
    homogeneous tuples. Writes ``out_cells[:n_active]`` / ``out_weights[:n_active]`` (summing to 1,
    n_active ≤ (2·ceil(width))^D); ``scratch_*`` are (D, 2·ceil(width)) work arrays. Nothing is
    allocated; :func:`membership_buffers` / :meth:`FuzzyGrid.buffers` give correctly sized buffers.
    """
    k = 1
    out_cells[0] = 0
    out_weights[0] = 1.0
    for d in range(len(counts)):
        m = _triangles_1d_into(x[d], lows[d], highs[d], counts[d], wrap[d], width, scratch_cells, scratch_weights, d)
        count = counts[d]
        for i in range(k - 1, -1, -1):  # expand in place from the back: slot i → slots i·m … i·m + m − 1
            cell = out_cells[i]
            weight = out_weights[i]
            for j in range(m - 1, -1, -1):
                out_cells[i * m + j] = cell * count + scratch_cells[d, j]
                out_weights[i * m + j] = weight * scratch_weights[d, j]
        k *= m
    return k


@njit(cache=True)
def _crisp_cells_of(points, lows, highs, counts, wrap):
    out = np.empty(points.shape[0], dtype=np.int64)
    for i in range(points.shape[0]):
        out[i] = crisp_cell_of(points[i], lows, highs, counts, wrap)
    return out


@njit(cache=True)
def membership_buffers(n_dims, width):
    """(out_cells, out_weights, scratch_cells, scratch_weights) sized for :func:`memberships_into`.

    Output slots: (2·ceil(width))^D (also enough for one crisp cell); scratch: (D, 2·ceil(width)).
    """
    m = 2 * int(np.ceil(width))
    slots = m**n_dims
    return (np.zeros(slots, dtype=np.int64), np.zeros(slots),
            np.zeros((n_dims, m), dtype=np.int64), np.zeros((n_dims, m)))


@njit(cache=True, inline='always')
def crisp_cell_of(x, lows, highs, counts, wrap):
    """Index of the C-ordered grid cell containing ``x`` (the one-hot counterpart of the memberships).

    Per dimension ``floor((x − low) / (high − low) · count)``, wrapped or clipped to [0, count).
    """
    index = 0
    for d in range(len(counts)):
        n = counts[d]
        i = int(np.floor((x[d] - lows[d]) / (highs[d] - lows[d]) * n))
        i = i % n if wrap[d] else min(max(i, 0), n - 1)
        index = index * n + i
    return index


@njit(cache=True)
def grid_memberships(x, lows, highs, counts, wrap, width):
    """Product memberships over a C-ordered grid (compiled; allocating wrapper of :func:`memberships_into`)."""
    cells, weights, sc, sw = membership_buffers(counts.shape[0], width)
    n = memberships_into(x, lows, highs, counts, wrap, width, cells, weights, sc, sw)
    return cells[:n], weights[:n]


@njit(cache=True)
def _memberships_1d(x, low, high, count, wrap, width):
    m = 2 * int(np.ceil(width))
    cells = np.zeros((1, m), dtype=np.int64)
    weights = np.zeros((1, m))
    n = _triangles_1d_into(x, low, high, count, wrap, width, cells, weights, 0)
    return cells[0, :n], weights[0, :n]


def triangular_memberships_1d(
    x: float, low: float, high: float, count: int, wrap: bool, width: float = 1.0
) -> tuple[np.ndarray, np.ndarray]:
    """Triangular memberships of ``x`` in ``count`` cells evenly covering [low, high).

    Cell centres are ``low + (i + 0.5) * step`` with ``step = (high - low) / count``.
    Cell i's membership is ``max(0, 1 - |x - c_i| / (width * step))``, normalised so the
    active memberships sum to 1. With ``width == 1`` exactly two neighbouring cells are
    active (linear interpolation, Fig. 4). Without wrap, points beyond the outer centres
    belong fully to the outer cell; with wrap, distance is measured around the circle.

    Returns (cell indices, memberships), both 1-D, memberships summing to 1.
    """
    return _memberships_1d(float(x), float(low), float(high), int(count), bool(wrap), float(width))


@dataclass
class FuzzyGrid:
    """Fuzzy features over a D-dimensional regular grid (§3.3, Figs 4–5).

    ``lows``/``highs``/``counts`` define the grid per dimension; ``wrap[d]`` makes
    dimension d circular (angles). ``width`` is the triangle half-width in cells:
    1.0 reproduces Fig. 4 (each input activates 2 cells per dimension, 2^D in all),
    larger values spread membership further. Cells are numbered in C order
    (last dimension fastest), so cell = i_0 * counts[1] + i_1 for D = 2.
    """

    lows: tuple[float, ...]
    highs: tuple[float, ...]
    counts: tuple[int, ...]
    wrap: tuple[bool, ...] = ()
    width: float = 1.0
    n_features: int = field(init=False)

    def __post_init__(self):
        d = len(self.counts)
        if not (len(self.lows) == len(self.highs) == d):
            raise ValueError("lows, highs and counts must have the same length")
        if not self.wrap:
            self.wrap = (False,) * d
        if len(self.wrap) != d:
            raise ValueError("wrap must have one flag per dimension")
        for lo, hi, n in zip(self.lows, self.highs, self.counts):
            if not hi > lo or n < 1:
                raise ValueError(f"bad grid dimension: low={lo} high={hi} count={n}")
        if self.width <= 0:
            raise ValueError(f"width must be > 0, got {self.width}")
        self.n_features = int(np.prod(self.counts))
        self._lows = np.asarray(self.lows, dtype=np.float64)
        self._highs = np.asarray(self.highs, dtype=np.float64)
        self._counts = np.asarray(self.counts, dtype=np.int64)
        self._wrap = np.asarray(self.wrap, dtype=np.bool_)

    def crisp_cell(self, x) -> int:
        """Index of the grid cell containing ``x`` (the one-hot counterpart; :func:`crisp_cell_of`)."""
        return int(crisp_cell_of(np.asarray(x, dtype=np.float64), self._lows, self._highs, self._counts, self._wrap))

    def crisp_cells(self, points) -> np.ndarray:
        """:meth:`crisp_cell` of every row of ``points`` (N, D), in one compiled loop."""
        points = np.ascontiguousarray(np.atleast_2d(points), dtype=np.float64)
        return _crisp_cells_of(points, self._lows, self._highs, self._counts, self._wrap)

    def kernel_args(self) -> tuple:
        """(lows, highs, counts, wrap, width): the grid arguments of :func:`memberships_into` / :func:`crisp_cell_of`."""
        return self._lows, self._highs, self._counts, self._wrap, float(self.width)

    def buffers(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Correctly sized (out_cells, out_weights, scratch_cells, scratch_weights) for :func:`memberships_into`."""
        return membership_buffers(len(self.counts), float(self.width))

    def memberships(self, x) -> tuple[np.ndarray, np.ndarray]:
        """Active cells of ``x`` and their memberships (product of 1-D triangles), summing to 1."""
        return grid_memberships(
            np.asarray(x, dtype=np.float64), self._lows, self._highs, self._counts, self._wrap, float(self.width)
        )

    def phi(self, x) -> np.ndarray:
        """Dense fuzzy feature vector φ(x) of length ``n_features``."""
        out = np.zeros(self.n_features)
        cells, weights = self.memberships(x)
        np.add.at(out, cells, weights)
        return out

    def cell_centres(self) -> np.ndarray:
        """(n_features, D) array of cell centres in cell-index order."""
        axes = [
            lo + (np.arange(n) + 0.5) * (hi - lo) / n
            for lo, hi, n in zip(self.lows, self.highs, self.counts)
        ]
        mesh = np.meshgrid(*axes, indexing="ij")
        return np.stack([m.ravel() for m in mesh], axis=1)

    def padded_memberships(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Memberships of many points as fixed-width arrays (for compiled kernels).

        Returns (cells, weights) of shape (N, M); unused slots have weight 0 and cell 0.
        """
        rows = [self.memberships(p) for p in np.atleast_2d(points)]
        width = max(len(c) for c, _ in rows)
        cells = np.zeros((len(rows), width), dtype=np.int64)
        weights = np.zeros((len(rows), width))
        for r, (c, w) in enumerate(rows):
            cells[r, : len(c)] = c
            weights[r, : len(w)] = w
        return cells, weights

    def matrix_at(self, points: np.ndarray) -> np.ndarray:
        """(N, n_features) matrix of φ at each point."""
        return np.stack([self.phi(p) for p in np.atleast_2d(points)])

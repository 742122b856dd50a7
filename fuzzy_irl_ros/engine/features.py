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


class OneHotFeatures:
    """φ_k(s) = 1 if s is state k else 0 — the paper's 0/1 features (eq. 1)."""

    def __init__(self, n_states: int):
        if n_states < 1:
            raise ValueError(f"n_states must be >= 1, got {n_states}")
        self.n_features = int(n_states)

    def matrix(self) -> np.ndarray:
        """The (S, K) feature matrix Φ with Φ[s] = φ(s)."""
        return np.eye(self.n_features)


@njit(cache=True)
def _memberships_1d(x, low, high, count, wrap, width):
    step = (high - low) / count
    u = (x - low) / step - 0.5  # position in cell units; centre i sits at u == i
    reach = int(np.ceil(width))
    base = int(np.floor(u))
    cells = np.empty(2 * reach, dtype=np.int64)
    weights = np.zeros(2 * reach)
    n = 0
    for i in range(base - reach + 1, base + reach + 1):
        w = 1.0 - abs(u - i) / width
        if w <= 0.0:
            continue
        c = i % count if wrap else min(max(i, 0), count - 1)
        for j in range(n):  # clipped or wrapped indices may coincide: merge them
            if cells[j] == c:
                weights[j] += w
                break
        else:
            cells[n] = c
            weights[n] = w
            n += 1
    if n == 0:
        cells[0] = int(round(u)) % count if wrap else min(max(int(round(u)), 0), count - 1)
        weights[0] = 1.0
        n = 1
    total = weights[:n].sum()
    return cells[:n], weights[:n] / total


@njit(cache=True)
def grid_memberships(x, lows, highs, counts, wrap, width):
    """Product memberships over a C-ordered grid (compiled; see :class:`FuzzyGrid`)."""
    cells = np.zeros(1, dtype=np.int64)
    weights = np.ones(1)
    for d in range(counts.shape[0]):
        c, w = _memberships_1d(x[d], lows[d], highs[d], counts[d], wrap[d], width)
        new_cells = np.empty(cells.shape[0] * c.shape[0], dtype=np.int64)
        new_weights = np.empty(cells.shape[0] * c.shape[0])
        k = 0
        for i in range(cells.shape[0]):
            for j in range(c.shape[0]):
                new_cells[k] = cells[i] * counts[d] + c[j]
                new_weights[k] = weights[i] * w[j]
                k += 1
        cells, weights = new_cells, new_weights
    return cells, weights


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
        """Index of the grid cell containing ``x`` (the one-hot counterpart)."""
        index = 0
        for xi, lo, hi, n, wraps in zip(x, self.lows, self.highs, self.counts, self.wrap):
            i = int(np.floor((xi - lo) / (hi - lo) * n))
            i = i % n if wraps else min(max(i, 0), n - 1)
            index = index * n + i
        return index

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

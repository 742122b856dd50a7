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
    step = (high - low) / count
    u = (x - low) / step - 0.5  # position in units of cells, centre i at u == i
    reach = int(np.ceil(width))
    base = int(np.floor(u))
    cells = np.arange(base - reach + 1, base + reach + 1)
    dist = np.abs(u - cells)
    weights = np.maximum(0.0, 1.0 - dist / width)
    if wrap:
        cells = np.mod(cells, count)
    else:
        cells = np.clip(cells, 0, count - 1)
    keep = weights > 0.0
    cells, weights = cells[keep], weights[keep]
    if weights.size == 0:  # only possible when x lies on a boundary beyond the outer centre
        nearest = int(np.clip(np.rint(u), 0, count - 1)) if not wrap else int(np.rint(u)) % count
        return np.array([nearest]), np.array([1.0])
    unique, inverse = np.unique(cells, return_inverse=True)
    merged = np.zeros(unique.size)
    np.add.at(merged, inverse, weights)
    return unique, merged / merged.sum()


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
        cells = np.zeros(1, dtype=np.int64)
        weights = np.ones(1)
        for xi, lo, hi, n, wraps in zip(x, self.lows, self.highs, self.counts, self.wrap):
            c, w = triangular_memberships_1d(float(xi), lo, hi, n, wraps, self.width)
            cells = (cells[:, None] * n + c[None, :]).ravel()
            weights = (weights[:, None] * w[None, :]).ravel()
        return cells, weights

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

"""ω as a picture: the grid of a std_msgs/Float64MultiArray layout, drawn as an RGB image.

The coordinator publishes ω row-major with one layout dimension per grid dimension, each with its label,
size and stride (``angle`` 18 × ``distance`` 10, or × ``bearing`` 12 for the goal-aware state).
:func:`grid_of_layout` checks the layout against the data and reshapes; :func:`omega_image` draws it:

* the first dimension runs left to right (angle bin 0 at the left), the second bottom to top (distance
  bin 0 at the bottom), each cell ``cell_px`` pixels square;
* further dimensions become tiles, in row-major order of their indices, ``columns`` tiles per row (default:
  the smallest that makes the mosaic at least as wide as tall), separated by grey lines: the
  goal-aware ω is 12 tiles, one per bearing bin, bearing bin 0 (robot, ball and goal lined up) first
  (``gap`` = ``cell_px // 4`` pixels wide, at least 1);
* colours: matplotlib's diverging ``RdBu_r`` centred on 0 and scaled to max |ω| (red positive, blue negative,
  white 0); a non-finite weight is grey.

The image's key (shape, names, range, tile layout) goes out beside it as JSON (:func:`image_key`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

__all__ = ["Grid", "grid_of_layout", "OmegaImage", "omega_image", "image_key", "COLORMAP"]

COLORMAP = "RdBu_r"
NAN_RGB = (128, 128, 128)
SEPARATOR_RGB = (90, 90, 90)


class Grid(NamedTuple):
    names: tuple[str, ...]
    values: np.ndarray  # shape = one size per dimension


def grid_of_layout(dims: Sequence[tuple[str, int, int]], data: Sequence[float]) -> Grid:
    """The grid of a Float64MultiArray: ``dims`` = (label, size, stride) per layout dimension; ValueError if the
    layout does not describe ``data`` (sizes whose product is not the data's length, or strides that are not
    row-major). A layout without dimensions is one dimension ``index`` over the data."""
    values = np.asarray(data, dtype=np.float64).reshape(-1)
    if not dims:
        return Grid(("index",), values)
    sizes = [int(s) for _, s, _ in dims]
    if any(s <= 0 for s in sizes):
        raise ValueError(f"layout sizes {sizes} must be positive")
    total = math.prod(sizes)
    if total != values.size:
        raise ValueError(f"layout {'×'.join(map(str, sizes))} = {total} values, the message has {values.size}")
    stride = values.size
    for label, size, st in dims:
        if int(st) != stride:
            raise ValueError(f"layout dimension {label!r}: stride {st}, row-major needs {stride}")
        stride //= int(size)
    return Grid(tuple(str(label) or f"dim{i}" for i, (label, _, _) in enumerate(dims)), values.reshape(sizes))


class OmegaImage(NamedTuple):
    width: int
    height: int
    rgb: bytes  # row-major rgb8, row 0 at the top
    vmax: float  # the colour scale's |ω| at full colour
    columns: int  # tiles per row
    tiles: int


_LUT = None


def lut() -> np.ndarray:
    """The colour map as 256 RGB rows (loaded once)."""
    global _LUT
    if _LUT is None:
        from matplotlib import colormaps

        _LUT = (colormaps[COLORMAP](np.linspace(0.0, 1.0, 256))[:, :3] * 255.0 + 0.5).astype(np.uint8)
    return _LUT


def _default_columns(tiles: int, tile_w: int, tile_h: int) -> int:
    for cols in range(1, tiles + 1):
        rows = -(-tiles // cols)
        if cols * tile_w >= rows * tile_h:
            return cols
    return tiles


def omega_image(grid: Grid, cell_px: int = 8, columns: int | None = None) -> OmegaImage:
    v = grid.values
    if v.ndim == 1:
        v = v.reshape(-1, 1)
    nx, ny = v.shape[0], v.shape[1]
    tiles = v.reshape(nx, ny, -1)
    n_tiles = tiles.shape[2]
    finite = np.isfinite(tiles)
    vmax = float(np.max(np.abs(tiles[finite]))) if finite.any() else 0.0
    scaled = np.zeros(tiles.shape) if vmax == 0.0 else np.where(finite, tiles, 0.0) / vmax
    idx = np.clip(np.rint((scaled + 1.0) * 127.5), 0, 255).astype(np.intp)
    rgb = lut()[idx]  # (nx, ny, tiles, 3)
    rgb[~finite] = NAN_RGB
    tw, th = nx * cell_px, ny * cell_px
    gap = max(1, cell_px // 4)
    cols = columns or _default_columns(n_tiles, tw, th)
    rows = -(-n_tiles // cols)
    width, height = cols * tw + (cols - 1) * gap, rows * th + (rows - 1) * gap
    img = np.empty((height, width, 3), dtype=np.uint8)
    img[:] = SEPARATOR_RGB
    for t in range(n_tiles):
        r, c = divmod(t, cols)
        tile = rgb[:, :, t, :].transpose(1, 0, 2)[::-1]  # rows = second dimension, bin 0 at the bottom
        tile = np.repeat(np.repeat(tile, cell_px, axis=0), cell_px, axis=1)
        y0, x0 = r * (th + gap), c * (tw + gap)
        img[y0:y0 + th, x0:x0 + tw] = tile
    return OmegaImage(width, height, img.tobytes(), vmax, cols, n_tiles)


def image_key(grid: Grid, image: OmegaImage, cell_px: int) -> dict:
    """What the image shows, for a client beside it (JSON-ready)."""
    v = grid.values
    finite = v[np.isfinite(v)]
    return {
        "dimension_names": list(grid.names),
        "shape": [int(s) for s in v.shape],
        "x": grid.names[0] + " (bin 0 at the left)",
        "y": (grid.names[1] + " (bin 0 at the bottom)") if len(grid.names) > 1 else "",
        "tiles": f"{image.tiles} tiles, {image.columns} per row, row-major over "
                 f"{', '.join(grid.names[2:]) or '-'}",
        "cell_px": int(cell_px),
        "colormap": f"{COLORMAP}, 0 = white, ±{image.vmax:.6g} = full colour",
        "min": float(finite.min()) if finite.size else None,
        "max": float(finite.max()) if finite.size else None,
        "norm": float(np.linalg.norm(finite)) if finite.size else None,
        "non_finite": int(v.size - finite.size),
    }

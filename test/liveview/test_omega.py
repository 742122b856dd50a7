"""ω of a Float64MultiArray layout, drawn as an image."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fuzzy_irl_ros.liveview.omega import NAN_RGB, SEPARATOR_RGB, grid_of_layout, image_key, omega_image

PAPER = [("angle", 18, 180), ("distance", 10, 10)]
GOAL = [("angle", 18, 2160), ("distance", 10, 120), ("bearing", 12, 12)]


def test_layout_reshapes_row_major():
    g = grid_of_layout(PAPER, range(180))
    assert g.names == ("angle", "distance") and g.values.shape == (18, 10)
    assert g.values[2, 3] == 23
    g3 = grid_of_layout(GOAL, range(2160))
    assert g3.values[1, 2, 3] == 120 + 24 + 3


@pytest.mark.parametrize("dims, n, match", [
    (PAPER, 179, "180 values, the message has 179"),
    ([("angle", 18, 18), ("distance", 10, 10)], 180, "stride 18, row-major needs 180"),
    ([("angle", 0, 0)], 0, "must be positive"),
])
def test_bad_layouts_name_the_problem(dims, n, match):
    with pytest.raises(ValueError, match=match):
        grid_of_layout(dims, [0.0] * n)


def test_no_layout_is_one_dimension():
    assert grid_of_layout([], [1.0, 2.0]).values.shape == (2,)


def _rgb(img):
    return np.frombuffer(img.rgb, dtype=np.uint8).reshape(img.height, img.width, 3)


def test_image_orientation_and_colours():
    w = np.zeros((18, 10))
    w[0, 0] = 1.0  # angle bin 0, distance bin 0: bottom left, full red
    w[17, 9] = -1.0  # top right, full blue
    w[5, 5] = math.nan
    img = omega_image(grid_of_layout(PAPER, w.reshape(-1)), cell_px=4)
    assert (img.width, img.height, img.tiles, img.vmax) == (72, 40, 1, 1.0)
    px = _rgb(img)
    r, g, b = px[-1, 0]
    assert r > 90 and b < 60  # RdBu_r: positive is red
    r, g, b = px[0, -1]
    assert b > 90 and r < 60
    assert tuple(px[40 - 4 * 5 - 1, 4 * 5]) == NAN_RGB
    assert (px[20, 40] > 240).all()  # 0 is the colour map's (near) white centre


def test_goal_grid_is_a_mosaic_of_bearing_tiles():
    w = np.zeros((18, 10, 12))
    w[:, :, 11] = 2.0  # the last bearing tile is all positive
    img = omega_image(grid_of_layout(GOAL, w.reshape(-1)), cell_px=8)  # tiles 144 x 80, gaps of 2
    assert img.tiles == 12 and img.columns * 144 >= -(-12 // img.columns) * 80
    rows = -(-12 // img.columns)
    assert (img.width, img.height) == (img.columns * 146 - 2, rows * 82 - 2)
    px = _rgb(img)
    assert tuple(px[0, 144]) == tuple(px[0, 145]) == SEPARATOR_RGB  # between tile 0 and tile 1
    r, c = divmod(11, img.columns)
    tile = px[r * 82:r * 82 + 80, c * 146:c * 146 + 144]
    assert (tile[..., 0] > 90).all() and (tile[..., 2] < 60).all()
    key = image_key(grid_of_layout(GOAL, w.reshape(-1)), img, 8)
    assert key["shape"] == [18, 10, 12] and key["max"] == 2.0 and "bearing" in key["tiles"]


def test_all_zero_omega_is_white():
    img = omega_image(grid_of_layout(PAPER, [0.0] * 180), cell_px=1)
    px = _rgb(img)
    assert img.vmax == 0.0 and (px > 240).all() and (px == px[0, 0]).all()

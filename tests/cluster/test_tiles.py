"""Tiles of a frame (pipeline.cluster.tiles) against their definition, worked out by hand: they cover the frame
once, row by row from the top left, with edges on even pixels nearest to equal parts, and paste back into it."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.cluster.tiles import parse_grid, paste, tile_grid
from pipeline.errors import InputError

GRIDS = [((10, 6), 2, 2), ((90, 70), 2, 3), ((7, 5), 2, 3), ((64, 48), 24, 32), ((2, 2), 1, 1), ((1, 1), 1, 1),
         ((1, 9), 4, 1), ((33, 2), 1, 16), ((100, 3), 1, 7), ((5, 5), 2, 2)]


def _cuts(length: int, parts: int) -> list[int]:
    """0, for each k the even number nearest to length * k / parts (a tie: the one of the even half), length."""
    out = [0]
    for k in range(1, parts):
        exact = length * k / parts
        below = 2 * int(exact // 2)
        out.append(min((below, below + 2), key=lambda e: (abs(e - exact), (e // 2) % 2)))
    return out + [length]


@pytest.mark.parametrize("size, rows, columns", GRIDS)
def test_tiles_cover_the_frame_once_from_the_top_left_on_even_edges(size, rows, columns):
    width, height = size
    tiles = tile_grid(size, rows, columns)
    assert len(tiles) == rows * columns
    xs, ys = _cuts(width, columns), _cuts(height, rows)
    expected = [(x0, y0, x1 - x0, y1 - y0) for y0, y1 in reversed(list(zip(ys, ys[1:])))
                for x0, x1 in zip(xs, xs[1:])]
    assert [t.window for t in tiles] == expected
    covered = np.zeros((height, width), int)
    for t in tiles:
        covered[t.y:t.y + t.height, t.x:t.x + t.width] += 1
        assert min(t.width, t.height) >= min(2, width, height) and t.x % 2 == 0 and t.y % 2 == 0
    assert (covered == 1).all()
    assert tiles[0].x == 0 and tiles[0].y + tiles[0].height == height      # the image's top left first


@pytest.mark.parametrize("size, rows, columns", GRIDS)
def test_pasting_each_tiles_pixels_rebuilds_the_image(size, rows, columns):
    """A tile's pixels, top row first, are the image's rows from height - y - h to height - y (row 0 of a tile
    in window coordinates being at the bottom)."""
    width, height = size
    image = np.random.default_rng(width * 100 + height).integers(0, 256, (height, width, 3), dtype=np.uint8)
    canvas = np.zeros_like(image)
    for t in tile_grid(size, rows, columns):
        paste(canvas, t, image[height - t.y - t.height:height - t.y, t.x:t.x + t.width])
    assert np.array_equal(canvas, image)


@pytest.mark.parametrize("size, rows, columns", [((64, 48), 1, 33), ((64, 48), 25, 1), ((5, 5), 3, 1),
                                                 ((1, 1), 2, 1), ((3, 3), 1, 2)])
def test_a_grid_with_tiles_under_two_pixels_is_refused_naming_both(size, rows, columns):
    with pytest.raises(InputError, match=rf"^{rows}x{columns} tiles do not fit a {size[0]}x{size[1]} frame with tiles "
                       r"at least 2 pixels on a side \(edges fall on even pixels\)$"):
        tile_grid(size, rows, columns)


@pytest.mark.parametrize("text, grid", [("4x4", (4, 4)), (" 3 X 2 ", (3, 2)), ("1x12", (1, 12)), ("10x1", (10, 1))])
def test_a_grid_reads_rows_then_columns(text, grid):
    assert parse_grid(text) == grid


@pytest.mark.parametrize("text", ["3by2", "0x2", "2x0", "x2", "3x", "-1x2", "2x2x2", "", "2.5x2"])
def test_a_grid_that_is_not_rows_x_columns_is_refused_naming_it(text):
    with pytest.raises(InputError, match=rf"tiles must be ROWSxCOLUMNS, e.g. 4x4, got {text!r}"):
        parse_grid(text)

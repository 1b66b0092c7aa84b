"""Generated line soups for the diff against llvmpipe.

Every generator takes a NumPy generator and returns (clip positions (N, 4)
float32, draw mode). Together they cover the diamond-exit rule's cases: ends
on pixel centres, on diamond corners (half pixels) and on the 1/256 grid;
horizontal, vertical and 45-degree lines; lines shorter than a pixel;
lines leaving the viewport, crossing the near plane or behind the eye; and
strips and loops.
"""

from __future__ import annotations

import numpy as np

from tests.gl.coverage_corpus import H, W, _clip, _to_ndc


def soup(rng):
    n = rng.integers(3, 15)
    return _clip(rng.uniform(-1, 1, (2 * n, 2)), rng.uniform(-0.9, 0.9, (2 * n, 1))), "lines"


def pixel_centres(rng):
    n = rng.integers(3, 12)
    return _clip(_to_ndc(rng.integers(0, W, (2 * n, 2)) + 0.5)), "lines"


def half_pixels(rng):
    n = rng.integers(3, 12)
    return _clip(_to_ndc(rng.integers(0, 2 * W, (2 * n, 2)) / 2.0)), "lines"


def subpixel_grid(rng):
    n = rng.integers(3, 12)
    return _clip(_to_ndc(rng.integers(0, 256 * W, (2 * n, 2)) / 256.0)), "lines"


def axis_aligned(rng):
    n = rng.integers(3, 10)
    start = rng.integers(0, 4 * W, (n, 2)) / 4.0
    length = rng.integers(-40, 40, n) / 4.0
    end = start.copy()
    along_x = rng.random(n) < 0.5
    end[along_x, 0] += length[along_x]
    end[~along_x, 1] += length[~along_x]
    return _clip(_to_ndc(np.stack([start, end], 1).reshape(-1, 2))), "lines"


def diagonal(rng):
    n = rng.integers(3, 10)
    start = rng.integers(0, 4 * W, (n, 2)) / 4.0
    step = rng.integers(-30, 30, n) / 4.0
    sign = rng.choice([-1, 1], n)
    end = start + np.stack([step, sign * step], 1)
    return _clip(_to_ndc(np.stack([start, end], 1).reshape(-1, 2))), "lines"


def short(rng):
    n = rng.integers(5, 20)
    start = rng.uniform(0, W, (n, 2))
    end = start + rng.uniform(-1.2, 1.2, (n, 2))
    return _clip(_to_ndc(np.stack([start, end], 1).reshape(-1, 2))), "lines"


def leaving(rng):
    n = rng.integers(3, 12)
    return _clip(rng.uniform(-2.5, 2.5, (2 * n, 2)), rng.uniform(-1.5, 1.5, (2 * n, 1))), "lines"


def near_plane(rng):
    n = rng.integers(3, 10)
    w = rng.uniform(-1, 2, (2 * n, 1))
    return _clip(rng.uniform(-1, 1, (2 * n, 2)), rng.uniform(-1.2, 1.2, (2 * n, 1)), w), "lines"


def strip(rng):
    n = rng.integers(4, 16)
    mode = "line_strip" if rng.random() < 0.5 else "line_loop"
    return _clip(_to_ndc(rng.uniform(0, [W, H], (n, 2)))), mode


GENERATORS = [soup, pixel_centres, half_pixels, subpixel_grid, axis_aligned, diagonal, short, leaving,
              near_plane, strip]

"""Stage 8, the scanline rasteriser: which pixel centres each triangle covers.

As llvmpipe does it: vertices are snapped to a 1/256-pixel grid after moving
the origin to the first pixel centre, so pixel (i, j) samples the grid point
(256 i, 256 j). Each edge from v_k to v_k+1 of a triangle wound clockwise
(y up) has the integer edge function E = c + dx * Y - dy * X with
dx = x_k - x_k+1, dy = y_k - y_k+1 and c = dy * x_k - dx * y_k; a pixel is
covered when E > 0 on all three edges. Points exactly on an edge are settled
by the tie rule, made here by adding 1 to c for left edges (dy < 0) and for
bottom edges (dy == 0, dx > 0) [#fill]_, so two triangles sharing an edge
cover each pixel on it exactly once.

Work is per (triangle, row): the three edge functions are linear in the
column, so each row's covered columns are one span found with exact integer
division, vectorised over every row of every triangle.

.. [#fill] "left and bottom edges are inside": what llvmpipe's rules come to
   for a framebuffer whose rows grow upwards, as GL's window coordinates do.
"""

from __future__ import annotations

import numpy as np

from pipeline.stages.records import Coverage, WindowTriangles

SUBPIXEL_BITS = 8
ONE = 1 << SUBPIXEL_BITS
F32 = np.float32


def snap(coord: np.ndarray) -> np.ndarray:
    """Window coordinates to the fixed-point grid: round((c - 0.5) * 256), in float32, ties to even."""
    return np.rint(((coord.astype(F32, copy=False) - F32(0.5)) * F32(ONE)).astype(F32, copy=False)).astype(np.int64)


def rasterize(tris: WindowTriangles, bounds: tuple[int, int, int, int]) -> Coverage:
    """Covered pixels of every triangle inside ``bounds`` = (x0, y0, x1, y1), half-open, in draw order."""
    x0b, y0b, x1b, y1b = bounds
    empty = Coverage(np.zeros(0, np.int64), np.zeros(0, np.int32), np.zeros(0, np.int32))
    if len(tris.primitive_id) == 0 or x1b <= x0b or y1b <= y0b:
        return empty
    if tris.pos_fixed is not None:
        x, y = tris.pos_fixed[..., 0].copy(), tris.pos_fixed[..., 1].copy()
    else:
        x, y = snap(tris.pos_window[..., 0]), snap(tris.pos_window[..., 1])
    area = (x[:, 1] - x[:, 0]) * (y[:, 2] - y[:, 0]) - (x[:, 2] - x[:, 0]) * (y[:, 1] - y[:, 0])
    # Wind every triangle clockwise (y up) by swapping vertices 1 and 2 of the others.
    ccw = area > 0
    x[ccw, 1], x[ccw, 2] = x[ccw, 2].copy(), x[ccw, 1].copy()
    y[ccw, 1], y[ccw, 2] = y[ccw, 2].copy(), y[ccw, 1].copy()
    nxt = [1, 2, 0]
    dx = x - x[:, nxt]                                   # (T, 3) per edge k: v_k -> v_k+1
    dy = y - y[:, nxt]
    c = dy * x - dx * y
    c += (dy < 0) | ((dy == 0) & (dx > 0))               # the tie rule: left and bottom edges are inside
    row_lo = np.maximum(-((-y.min(axis=1)) // ONE), y0b)    # ceil(min y / 256)
    row_hi = np.minimum(y.max(axis=1) // ONE, y1b - 1)
    col_lo = np.maximum(-((-x.min(axis=1)) // ONE), x0b)
    col_hi = np.minimum(x.max(axis=1) // ONE, x1b - 1)
    rows = np.maximum(row_hi - row_lo + 1, 0)
    rows[area == 0] = 0
    tri = np.repeat(np.arange(len(rows)), rows)
    if len(tri) == 0:
        return empty
    first = np.cumsum(rows) - rows
    py = row_lo[tri] + (np.arange(len(tri)) - first[tri])
    lo, hi = col_lo[tri].copy(), col_hi[tri].copy()
    Y = py * ONE
    for k in range(3):
        a = c[tri, k] + dx[tri, k] * Y                   # E at column 0 of this row
        b = dy[tri, k] * ONE                             # E decreases by b per column
        # E(px) = a - b px > 0: px <= floor((a - 1) / b) when b > 0, px >= floor(-a / -b) + 1
        # when b < 0, and every column or none when b == 0. One division serves both signs.
        q = np.where(b > 0, a - 1, -a) // np.where(b == 0, 1, np.abs(b))
        hi = np.where(b > 0, np.minimum(hi, q), hi)
        lo = np.where(b < 0, np.maximum(lo, q + 1), lo)
        hi = np.where((b == 0) & (a <= 0), lo - 1, hi)
    width = np.maximum(hi - lo + 1, 0)
    frag_tri = np.repeat(tri, width)
    start = np.cumsum(width) - width
    px = np.repeat(lo, width) + (np.arange(len(frag_tri)) - np.repeat(start, width))
    return Coverage(frag_tri, px.astype(np.int32), np.repeat(py, width).astype(np.int32))

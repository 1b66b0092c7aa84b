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
column, so each row's covered columns are one span, found by division in
float64 (exact here: every edge value is an integer below 2^53), vectorised
over every row of every triangle.

.. [#fill] "left and bottom edges are inside": what llvmpipe's rules come to
   for a framebuffer whose rows grow upwards, as GL's window coordinates do.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from pipeline.gl.stages.records import Coverage, Spans, WindowPrimitives

SUBPIXEL_BITS = 8
ONE = 1 << SUBPIXEL_BITS
F32 = np.float32


def snap(coord: np.ndarray) -> np.ndarray:
    """Window coordinates to the fixed-point grid: round((c - 0.5) * 256), in float32, ties to even."""
    with np.errstate(invalid="ignore", over="ignore"):     # NaN or huge: such triangles cover nothing
        grid = coord.astype(F32, copy=False) - F32(0.5)    # in float32, as llvmpipe computes it
        grid *= F32(ONE)
        return np.rint(grid, out=grid).astype(np.int64)


def subpixel_snap(value: np.ndarray) -> np.ndarray:
    """``value`` (pixels, float32) to the 1/256 grid as llvmpipe's C setup of points and lines does it.

    util_iround on x86-64: (int)(f + 0.5f) for f >= 0, else (int)(f - 0.5f),
    in float32, so halves round away from zero (triangles, set up with SSE,
    round them to even: :func:`snap`).
    """
    f = value.astype(F32, copy=False) * F32(ONE)
    with np.errstate(invalid="ignore"):
        return np.trunc(np.where(f >= 0, f + F32(0.5), f - F32(0.5))).astype(np.int64)


def rasterize(tris: WindowPrimitives, bounds: tuple[int, int, int, int]) -> Coverage:
    """Covered pixels of every triangle inside ``bounds`` = (x0, y0, x1, y1), half-open, in draw order."""
    return covered(spans(tris, bounds))


class Edges(NamedTuple):
    """Each triangle's three edge functions (wound clockwise, y up) and the rows and columns it may cover."""

    dx: np.ndarray                      # (3, T) int64 per edge k: x_k - x_k+1 (1/256 pixels)
    dy: np.ndarray                      # (3, T) int64 y_k - y_k+1
    c: np.ndarray                       # (3, T) int64 dy x_k - dx y_k, plus 1 on left and bottom edges
    row_lo: np.ndarray                  # (T,) int64 its first row inside the bounds
    rows: np.ndarray                    # (T,) int64 how many rows from there (0: it covers nothing)
    col_lo: np.ndarray                  # (T,) int64 its columns' range inside the bounds
    col_hi: np.ndarray


def edges(tris: WindowPrimitives, bounds: tuple[int, int, int, int]) -> Edges | None:
    """The edge functions of every triangle, and its rows and columns inside ``bounds`` (None: nothing)."""
    x0b, y0b, x1b, y1b = bounds
    if len(tris.primitive_id) == 0 or x1b <= x0b or y1b <= y0b:
        return None
    fixed = tris.pos_fixed
    if fixed is None:
        fixed = np.stack([snap(tris.pos_window[..., 0]), snap(tris.pos_window[..., 1])], axis=-1)
    # Component-major (3 vertices, T triangles), so NumPy's loops run along triangles.
    x, y = fixed[..., 0].T, fixed[..., 1].T
    area = (x[1] - x[0]) * (y[2] - y[0]) - (x[2] - x[0]) * (y[1] - y[0])
    # Wind every triangle clockwise (y up) by swapping vertices 1 and 2 of the others.
    ccw = area > 0
    x = np.stack([x[0], np.where(ccw, x[2], x[1]), np.where(ccw, x[1], x[2])])
    y = np.stack([y[0], np.where(ccw, y[2], y[1]), np.where(ccw, y[1], y[2])])
    dx = x - x[[1, 2, 0]]                                # (3, T) per edge k: v_k -> v_k+1
    dy = y - y[[1, 2, 0]]
    c = dy * x - dx * y + ((dy < 0) | ((dy == 0) & (dx > 0)))   # the tie rule: left and bottom edges are inside
    row_lo = np.maximum(-((-y.min(axis=0)) // ONE), y0b)        # ceil(min y / 256)
    row_hi = np.minimum(y.max(axis=0) // ONE, y1b - 1)
    rows = np.maximum(row_hi - row_lo + 1, 0)
    rows[area == 0] = 0
    # A vertex at the clip-space origin (w = 0) has no window position (0 / 0): it covers nothing.
    rows[~np.isfinite(tris.pos_window[..., :2]).all(axis=(1, 2))] = 0
    col_lo = np.maximum(-((-x.min(axis=0)) // ONE), x0b)
    col_hi = np.minimum(x.max(axis=0) // ONE, x1b - 1)
    return Edges(dx, dy, c, row_lo, rows, col_lo, col_hi)


def row_spans(e: Edges) -> Spans:
    """The covered columns of every row of every triangle: where all three edge functions are > 0.

    (:mod:`pipeline.gl.compiled.raster` is its compiled twin.)
    """
    rows = e.rows
    n_rows = int(rows.sum())
    if n_rows == 0:
        return _EMPTY
    tri = np.repeat(np.arange(len(rows)), rows)
    first = np.cumsum(rows) - rows
    py = np.arange(n_rows) + np.repeat(e.row_lo - first, rows)
    # Column spans in float64: every edge value is an integer below 2^53, so the
    # quotients' floor and ceiling are exact.
    lo = np.repeat(e.col_lo.astype(np.float64), rows)
    hi = np.repeat(e.col_hi.astype(np.float64), rows)
    Y = (py * ONE).astype(np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        for k in range(3):
            a = np.repeat(e.c[k].astype(np.float64), rows) + np.repeat(e.dx[k].astype(np.float64), rows) * Y
            b = np.repeat((e.dy[k] * ONE).astype(np.float64), rows)   # E(px) = a - b px decreases by b per column
            q = a / b
            hi = np.where(b > 0, np.minimum(hi, np.ceil(q) - 1), hi)     # E > 0: px < a / b
            lo = np.where(b < 0, np.maximum(lo, np.floor(q) + 1), lo)    # E > 0: px > a / b
            hi = np.where((b == 0) & (a <= 0), -1.0, hi)                 # E constant along the row
    lo = lo.astype(np.int64)
    return Spans(tri, py, lo, np.maximum(hi.astype(np.int64), lo - 1))


def spans(tris: WindowPrimitives, bounds: tuple[int, int, int, int],
          of_rows: Callable[[Edges], Spans] = row_spans) -> Spans:
    """Each triangle's covered columns on each of its rows inside ``bounds`` (see the module's text);
    ``of_rows`` (:func:`row_spans`, or its compiled twin, as the draw's chain chose) walks the rows."""
    e = edges(tris, bounds)
    return _EMPTY if e is None else of_rows(e)


_NONE = np.zeros(0, np.int64)
_EMPTY = Spans(_NONE, _NONE, _NONE, _NONE)


def covered(s: Spans) -> Coverage:
    """The pixels of the spans, row by row."""
    width = s.hi - s.lo + 1
    n_frag = int(width.sum())
    start = np.cumsum(width) - width
    px = np.arange(n_frag, dtype=np.int32) - np.repeat((start - s.lo).astype(np.int32), width)
    return Coverage(np.repeat(s.triangle, width), px, np.repeat(s.y.astype(np.int32), width))

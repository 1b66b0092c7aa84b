"""Compiled twins of :func:`pipeline.gl.stages.raster.row_spans` and :func:`~pipeline.gl.stages.raster.covered`.

Row by row of each triangle, the same float64 arithmetic as the NumPy
stage: for each edge, a = c + dx * Y and b = dy * 256, the span's end cut at
ceil(a / b) - 1 where b > 0, its start at floor(a / b) + 1 where b < 0, and
the row emptied where b == 0 and a <= 0. The triangles' edge functions
(:func:`pipeline.gl.stages.raster.edges`) are set up by the NumPy stage.
"""

from __future__ import annotations

import numpy as np

from pipeline.gl.stages.raster import ONE, Edges, Spans
from pipeline.gl.stages.records import Coverage
from pipeline.numba_start import numba


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _row_spans(dx, dy, c, row_lo, rows, col_lo, col_hi, tri, py, lo_out, hi_out):  # pragma: no cover - compiled
    r = 0
    for t in range(rows.shape[0]):
        for j in range(rows[t]):
            y = row_lo[t] + j
            big_y = np.float64(y * ONE)
            lo = np.float64(col_lo[t])
            hi = np.float64(col_hi[t])
            for k in range(3):
                a = np.float64(c[k, t]) + np.float64(dx[k, t]) * big_y
                b = np.float64(dy[k, t] * ONE)
                if b > 0:
                    hi = min(hi, np.ceil(a / b) - 1)
                elif b < 0:
                    lo = max(lo, np.floor(a / b) + 1)
                elif a <= 0:
                    hi = -1.0
            first = np.int64(lo)
            tri[r] = t
            py[r] = y
            lo_out[r] = first
            hi_out[r] = max(np.int64(hi), first - 1)
            r += 1


def row_spans(e: Edges) -> Spans:
    """Bit for bit :func:`pipeline.gl.stages.raster.row_spans`, in one compiled pass over the rows."""
    n = int(e.rows.sum())
    tri, py, lo, hi = (np.empty(n, np.int64) for _ in range(4))
    if n:
        _row_spans(e.dx, e.dy, e.c, e.row_lo, e.rows, e.col_lo, e.col_hi, tri, py, lo, hi)
    return Spans(tri, py, lo, hi)


@numba.njit(cache=True, nogil=True)
def _covered(triangle, y, lo, hi, tri_out, x_out, y_out):  # pragma: no cover - compiled
    f = 0
    for r in range(triangle.shape[0]):
        for px in range(lo[r], hi[r] + 1):
            tri_out[f] = triangle[r]
            x_out[f] = px
            y_out[f] = y[r]
            f += 1


def covered(s: Spans) -> Coverage:
    """Bit for bit :func:`pipeline.gl.stages.raster.covered`: the pixels of the spans, row by row."""
    n = int((s.hi - s.lo + 1).sum())
    tri, x, y = np.empty(n, np.int64), np.empty(n, np.int32), np.empty(n, np.int32)
    _covered(s.triangle, s.y, s.lo, s.hi, tri, x, y)
    return Coverage(tri, x, y)

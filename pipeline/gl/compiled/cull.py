"""Compiled twin of :func:`pipeline.gl.stages.cull.snapped_area`: the triangles snapped to the 1/256-pixel grid
and their signed areas there, in one pass (the same float32 snap, rounding halves to even, and int64 area)."""

from __future__ import annotations

import numpy as np

from pipeline.gl.stages.raster import ONE
from pipeline.gl.stages.records import WindowPrimitives
from pipeline.numba_start import numba


@numba.njit(cache=True, nogil=True)
def _snapped_area(pos, fixed, area):  # pragma: no cover - compiled
    for t in range(pos.shape[0]):
        for v in range(3):
            for a in range(2):
                grid = (pos[t, v, a] - np.float32(0.5)) * np.float32(ONE)     # in float32, as snap()
                fixed[t, v, a] = np.int64(np.rint(grid))
        x0, y0 = fixed[t, 0, 0], fixed[t, 0, 1]
        area[t] = (fixed[t, 1, 0] - x0) * (fixed[t, 2, 1] - y0) - (fixed[t, 2, 0] - x0) * (fixed[t, 1, 1] - y0)


def snapped_area(tris: WindowPrimitives) -> tuple[np.ndarray, np.ndarray]:
    """Bit for bit :func:`pipeline.gl.stages.cull.snapped_area`."""
    pos = np.ascontiguousarray(tris.pos_window, np.float32)
    fixed, area = np.empty(pos.shape[:2] + (2,), np.int64), np.empty(len(pos), np.int64)
    _snapped_area(pos, fixed, area)
    return fixed, area

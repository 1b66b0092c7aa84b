"""Compiled twin of point setup's geometry (:func:`pipeline.gl.stages.setup.point_geometry`): each point's
square on the 1/256 grid, its two triangles' corners and window positions and gl_PointCoord's planes, in
one pass per point with the NumPy stage's float32 arithmetic and llvmpipe's roundings (halves away from
zero)."""

from __future__ import annotations

import numba
import numpy as np

from pipeline.gl.stages.raster import ONE
from pipeline.gl.state import MAX_POINT_SIZE

F32 = np.float32
# The square's corners (x, y) in units of its width, by triangle: (0, 1, 2) and (0, 2, 3), as stages.setup.
_TRIANGLE_CORNERS = np.array([[[0, 0], [1, 0], [1, 1]], [[0, 0], [1, 1], [0, 1]]], np.int64)


@numba.njit(cache=True, nogil=True, inline="always")
def _snap(value):  # pragma: no cover - compiled
    """stages.raster.subpixel_snap of one float32."""
    f = value * np.float32(ONE)
    return np.int64(np.trunc(f + np.float32(0.5) if f >= 0 else f - np.float32(0.5)))


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _squares(pos, inv_w, size, corners, fixed, out_pos, coord):  # pragma: no cover - compiled
    for p in range(pos.shape[0]):
        s = size[p]                                   # stages.setup.point_width
        if np.isnan(s) or s == -np.inf:
            s = np.float32(0)
        elif s == np.inf or s > np.float32(MAX_POINT_SIZE):
            s = np.float32(MAX_POINT_SIZE)
        width = max(_snap(s), ONE)
        x0 = _snap(pos[p, 0] - np.float32(0.5)) - width // 2
        y0 = _snap(pos[p, 1] - np.float32(0.5)) - width // 2
        for t in range(2):
            for v in range(3):
                row = 2 * p + t
                fixed[row, v, 0] = x0 + corners[t, v, 0] * width
                fixed[row, v, 1] = y0 + corners[t, v, 1] * width
                for a in range(2):
                    out_pos[row, v, a] = np.float32(np.float64(fixed[row, v, a] + ONE // 2) / np.float64(ONE))
                out_pos[row, v, 2] = pos[p, 2]
        per_pixel = np.float32(ONE) / np.float32(width)      # stages.setup.point_coord_planes
        zero = np.float32(0)
        cx, cy = pos[p, 0] - np.float32(0.5), pos[p, 1] - np.float32(0.5)
        iw = inv_w[p]
        coord[p, 0, 0] = (np.float32(0.5) - (per_pixel * cx + zero * cy)) * iw
        coord[p, 0, 1] = per_pixel * iw
        coord[p, 0, 2] = zero * iw
        coord[p, 1, 0] = (np.float32(0.5) - (zero * cx + -per_pixel * cy)) * iw
        coord[p, 1, 1] = zero * iw
        coord[p, 1, 2] = -per_pixel * iw


def point_geometry(pos_window: np.ndarray, inv_w: np.ndarray,
                   size: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Bit for bit :func:`pipeline.gl.stages.setup.point_geometry`."""
    n = len(pos_window)
    fixed, pos, coord = np.empty((2 * n, 3, 2), np.int64), np.empty((2 * n, 3, 3), F32), np.empty((n, 2, 3), F32)
    _squares(np.ascontiguousarray(pos_window, F32), np.ascontiguousarray(inv_w, F32),
             np.ascontiguousarray(size, F32), _TRIANGLE_CORNERS, fixed, pos, coord)
    return fixed, pos, coord

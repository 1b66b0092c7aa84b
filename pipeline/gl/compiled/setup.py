"""Compiled twins of point and line setup's geometry: each point's square on the 1/256 grid, its two
triangles' corners and window positions and gl_PointCoord's planes
(:func:`pipeline.gl.stages.setup.point_geometry`), and each line's diamond-exit parallelogram
(:func:`~pipeline.gl.stages.setup.line_quads`), in one pass per point or line with the NumPy stage's
float32 arithmetic and llvmpipe's roundings (halves away from zero)."""

from __future__ import annotations

import numpy as np

from pipeline.gl.stages.raster import ONE
from pipeline.gl.state import MAX_POINT_SIZE
from pipeline.numba_start import numba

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


@numba.njit(cache=True, nogil=True, inline="always")
def _sign(v):  # pragma: no cover - compiled
    return v >= 0


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _quads(p1, p2, half_width, quad, keep):  # pragma: no cover - compiled
    """stages.setup.line_quads, line by line: the diamond-exit moves of both ends along the major axis
    (stages.setup._line_ends for that axis), the snapped ends, the parallelogram and whether it winds right."""
    half = np.float32(0.5)
    e = np.empty((2, 2), np.int64)                    # the two ends on the grid, (x, y) each
    for line in range(p1.shape[0]):
        dx, dy = p1[line, 0] - p2[line, 0], p1[line, 1] - p2[line, 1]
        kept = dx * dx + dy * dy != 0
        x_major = np.abs(dx) >= np.abs(dy)
        a = 0 if x_major else 1                       # the major axis, b the minor
        b = 1 - a
        d_major, d_minor = (dx, dy) if x_major else (dy, dx)
        slope = d_minor / d_major
        d1x, d1y = p1[line, 0] - np.floor(p1[line, 0]) - half, p1[line, 1] - np.floor(p1[line, 1]) - half
        d2x, d2y = p2[line, 0] - np.floor(p2[line, 0]) - half, p2[line, 1] - np.floor(p2[line, 1]) - half
        if x_major:
            if d2y == -half and d_minor < 0:
                d2y = half
        elif d2x == -half and d_minor < 0:
            d2x = half
        d1a, d2a = (d1x, d2x) if x_major else (d1y, d2y)
        c1 = p1[line, b] - np.floor(p1[line, b]) + d1a * slope
        c2 = p2[line, b] - np.floor(p2[line, b]) + d2a * slope
        in_diamond1 = np.abs(d1x) + np.abs(d1y) < half
        in_diamond2 = np.abs(d2x) + np.abs(d2y) < half
        if x_major:
            if in_diamond1:
                draw_start = True
            elif _sign(d1x) == _sign(-dx):
                draw_start = False
            elif _sign(-d1y) != _sign(dy):
                draw_start = True
            else:
                draw_start = c1 < 1 and c1 > 0
            if in_diamond2 or _sign(d2x) != _sign(-dx):
                draw_end = False
            elif _sign(-d2y) == _sign(dy):
                draw_end = True
            else:
                draw_end = c2 < 1 and c2 > 0
            swap = dx < 0
            will_start = _sign(-d1x) != _sign(dx)
            will_end = _sign(d2x) == _sign(-dx) or d2x == 0
            shift1 = -d1x - half if swap else -d1x + half
            shift2 = -d2x - half if swap else -d2x + half
        else:
            if in_diamond1:
                draw_start = True
            elif _sign(-d1y) == _sign(dy):
                draw_start = False
            elif _sign(d1x) != _sign(-dx):
                draw_start = True
            else:
                draw_start = c1 < 1 and c1 > 0
            if in_diamond2 or _sign(-d2y) != _sign(dy):
                draw_end = False
            elif _sign(d2x) == _sign(-dx):
                draw_end = True
            else:
                draw_end = c2 < 1 and c2 >= 0
            swap = dy > 0
            will_start = _sign(d1y) == _sign(dy)
            will_end = _sign(-d2y) == _sign(dy) or d2y == 0
            shift1 = -d1y + half if swap else -d1y - half
            shift2 = -d2y + half if swap else -d2y - half
        move1 = shift1 if will_start != draw_start else np.float32(0)
        move2 = shift2 if will_end != draw_end else np.float32(0)
        for end in range(2):
            p = p1 if end == 0 else p2
            along = move1 if end == 0 else move2
            e[end, a] = _snap(p[line, a] + along - half)
            e[end, b] = _snap(p[line, b] + along * slope - half)
        first, last = (1, 0) if swap else (0, 1)            # ordered as llvmpipe orders them
        for k, end in enumerate((first, last, last, first)):      # fixed[:, [0, 1, 1, 0]]
            quad[line, k, 0], quad[line, k, 1] = e[end, 0], e[end, 1]
        for k, step in enumerate((-half_width, -half_width, half_width, half_width)):
            quad[line, k, b] += step
        along_major = quad[line, 0, 0] - quad[line, 1, 0] if x_major else quad[line, 1, 1] - quad[line, 0, 1]
        keep[line] = kept and along_major > 0


def line_quads(p1: np.ndarray, p2: np.ndarray, half_width: int) -> tuple[np.ndarray, np.ndarray]:
    """Bit for bit :func:`pipeline.gl.stages.setup.line_quads`."""
    n = len(p1)
    quad, keep = np.empty((n, 4, 2), np.int64), np.empty(n, np.bool_)
    _quads(np.ascontiguousarray(p1, F32), np.ascontiguousarray(p2, F32), np.int64(half_width), quad, keep)
    return quad, keep

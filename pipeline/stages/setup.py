"""Stage 7 for points: the square each point covers, as two triangles for the rasteriser.

As llvmpipe sets a point up (lp_setup_point.c): the size becomes a width on
the 1/256-pixel grid, ``max(256, round(size * 256))``, and the square runs
from the snapped centre minus half that width, so pixel (i, j) is covered
when its centre (256 i, 256 j on the grid) lies in the square with its left
and bottom edges included and its right and top edges not. Split along a
diagonal into two triangles, the rasteriser's tie rule gives exactly that
square. Every vertex of the two triangles carries the point's own depth,
1/w and varyings, so their planes are constant: each fragment gets the
point's values (times w over w for perspective-correct ones, as llvmpipe
computes them). gl_PointCoord gets planes of its own.
"""

from __future__ import annotations

import numpy as np

from pipeline.stages.raster import ONE, snap
from pipeline.stages.records import WindowPrimitives
from pipeline.state import MAX_POINT_SIZE

F32 = np.float32
# The square's corners (x, y) in units of its width, and the two triangles over them,
# both counter-clockwise (y up).
_CORNERS = np.array([[0, 0], [1, 0], [1, 1], [0, 1]])
_TRIANGLES = np.array([[0, 1, 2], [0, 2, 3]])


def point_width(size: np.ndarray) -> np.ndarray:
    """(P,) int64 square widths on the 1/256 grid for point sizes in pixels (at least one pixel)."""
    size = np.nan_to_num(np.asarray(size, F32), nan=0.0, posinf=MAX_POINT_SIZE, neginf=0.0)
    grid = np.minimum(size, F32(MAX_POINT_SIZE)) * F32(ONE)
    return np.maximum(np.rint(grid).astype(np.int64), ONE)


def point_squares(points: WindowPrimitives, size: np.ndarray) -> WindowPrimitives:
    """Two triangles per point (rows 2p and 2p + 1 for point p), with their grid positions set.

    ``size`` is (P,) in pixels: gl_PointSize per point, or glPointSize for all.
    """
    n = len(points.primitive_id)
    width = point_width(np.broadcast_to(size, (n,)))
    centre = np.stack([snap(points.pos_window[:, 0, 0]), snap(points.pos_window[:, 0, 1])], axis=-1)  # (P, 2)
    corner = centre - (width // 2)[:, None]                                      # bottom left
    corners = corner[:, None] + _CORNERS[None] * width[:, None, None]           # (P, 4, 2)
    fixed = corners[:, _TRIANGLES].reshape(2 * n, 3, 2)
    pos = np.empty((2 * n, 3, 3), F32)
    pos[..., :2] = (fixed + ONE // 2) / F32(ONE)     # window position of each corner (for reading only)
    pos[..., 2] = np.repeat(points.pos_window[:, 0, 2], 2)[:, None]

    def doubled(a: np.ndarray) -> np.ndarray:        # the point's value at all three corners of both triangles
        one = np.repeat(a[:, 0], 2, axis=0)
        return np.broadcast_to(one[:, None], (2 * n, 3) + one.shape[1:])

    coord = point_coord_planes(points.pos_window[:, 0], points.inv_w[:, 0], width)
    return WindowPrimitives(pos, doubled(points.inv_w[..., None])[..., 0], np.ones(2 * n, bool),
                            {k: doubled(a) for k, a in points.varyings.items()},
                            {k: np.repeat(a, 2, axis=0) for k, a in points.provoking.items()},
                            np.repeat(points.primitive_id, 2), pos_fixed=fixed,
                            point_coord=np.repeat(coord, 2, axis=0))


def point_coord_planes(pos_window: np.ndarray, inv_w: np.ndarray, width: np.ndarray) -> np.ndarray:
    """(P, 2, 3) planes (a0, dadx, dady) of gl_PointCoord's s and t over the pixel index, times 1/w.

    s runs from 0 at the square's left to 1 at its right and t from 0 at its
    top to 1 at its bottom (GL's upper-left origin), 0.5 at the centre; set up
    in float32 as llvmpipe does (lp_setup_point.c), as a perspective-correct
    input, so each fragment divides the plane by its interpolated 1/w.
    """
    per_pixel = F32(ONE) / width.astype(F32)
    x0 = pos_window[:, 0].astype(F32) - F32(0.5)
    y0 = pos_window[:, 1].astype(F32) - F32(0.5)
    zero = np.zeros_like(per_pixel)
    planes = np.empty((len(width), 2, 3), F32)
    planes[:, 0] = np.stack([F32(0.5) - (per_pixel * x0 + zero * y0), per_pixel, zero], axis=-1)
    planes[:, 1] = np.stack([F32(0.5) - (zero * x0 + -per_pixel * y0), zero, -per_pixel], axis=-1)
    return planes * inv_w.astype(F32)[:, None, None]

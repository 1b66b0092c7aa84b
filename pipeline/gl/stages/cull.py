"""Stage 7, face culling from the signed area in window space; zero-area triangles are dropped."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from pipeline.gl.stages.raster import snap
from pipeline.gl.stages.records import WindowPrimitives


def signed_area(fixed: np.ndarray) -> np.ndarray:
    """Twice the signed area of triangles (T, 3, 2) on the 1/256-pixel grid (> 0: counter-clockwise)."""
    x, y = fixed[..., 0], fixed[..., 1]
    return (x[:, 1] - x[:, 0]) * (y[:, 2] - y[:, 0]) - (x[:, 2] - x[:, 0]) * (y[:, 1] - y[:, 0])


def snapped_area(tris: WindowPrimitives) -> tuple[np.ndarray, np.ndarray]:
    """Each triangle's vertices on the 1/256-pixel grid (T, 3, 2) int64 and twice its signed area there.
    (:mod:`pipeline.gl.compiled.cull` is its compiled twin.)"""
    fixed = np.stack([snap(tris.pos_window[..., 0]), snap(tris.pos_window[..., 1])], axis=-1)
    return fixed, signed_area(fixed)


def window_determinant(tris: WindowPrimitives) -> tuple[np.ndarray, np.ndarray]:
    """The snapped vertices (as :func:`snapped_area`) and each triangle's determinant in float32 window
    coordinates, e x f with e = v0 - v2, f = v1 - v2 (> 0: counter-clockwise): how Mesa's draw module culls
    (draw_pipe_cull.c), which llvmpipe runs for triangles drawn as lines or points (glPolygonMode), so that a
    sliver the 1/256-pixel grid would flatten keeps its edges."""
    fixed, _ = snapped_area(tris)
    p = tris.pos_window.astype(np.float32, copy=False)
    e, f = p[:, 0, :2] - p[:, 2, :2], p[:, 1, :2] - p[:, 2, :2]
    return fixed, e[:, 0] * f[:, 1] - e[:, 1] * f[:, 0]


def cull(tris: WindowPrimitives, mode: str, front_face: str,
         measure: Callable[[WindowPrimitives], tuple[np.ndarray, np.ndarray]] = snapped_area) -> WindowPrimitives:
    """Keep the triangles that face the camera as ``mode`` asks, and mark each front or back facing.

    Facing comes from the winding in window coordinates (y up): counter-clockwise
    is front when ``front_face`` is "ccw". Area is measured on the snapped grid,
    as the rasteriser sees the triangle, so a triangle that snaps to zero area
    is dropped here whatever the mode. ``measure`` (:func:`snapped_area`, or its
    compiled twin, as the draw's chain chose) snaps and measures.
    """
    fixed, area = measure(tris)
    front = (area > 0) if front_face == "ccw" else (area < 0)
    keep = area != 0
    if mode == "back":
        keep &= front
    elif mode == "front":
        keep &= ~front
    elif mode == "both":
        keep &= False
    culled = tris.primitive_id[~keep]
    def kept(a: np.ndarray) -> np.ndarray:
        return np.compress(keep, a, axis=0)              # as a[keep], several times faster for 2-d rows
    return WindowPrimitives(kept(tris.pos_window), kept(tris.inv_w), kept(front),
                           {k: kept(a) for k, a in tris.varyings.items()},
                           {k: kept(a) for k, a in tris.provoking.items()},
                           kept(tris.primitive_id), np.concatenate([tris.culled, culled]), kept(fixed),
                           edges=None if tris.edges is None else kept(tris.edges))

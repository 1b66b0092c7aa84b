"""Stage 7 for triangles in polygon mode line or point (glPolygonMode): each triangle left after culling
becomes its edges as lines, or its vertices as points, which the line or point setup then takes.

As Mesa's unfilled stage (draw_pipe_unfilled.c), which llvmpipe runs after
clipping and culling: a triangle (v0, v1, v2) draws the lines (v2, v0),
(v0, v1), (v1, v2), or the points v0, v1, v2, in that order, each where
its edge is one of the primitive's (``edges``, which the clipper sets: the
pieces of a clipped triangle along a view-volume plane are not edges, nor
are the diagonals of its fan). The lines and points keep the triangle's
facing (gl_FrontFacing), primitive and flat varyings.
"""

from __future__ import annotations

import numpy as np

from pipeline.errors import InputError
from pipeline.gl.stages.records import WindowPrimitives

_LINE_ORDER = np.array([[2, 0], [0, 1], [1, 2]])   # edge k = 2, 0, 1: from vertex k to vertex k + 1


def unfilled(tris: WindowPrimitives, mode: str) -> WindowPrimitives:
    """The lines (k = 2) or points (k = 1) that ``mode`` ("line" or "point") draws of ``tris`` (k = 3)."""
    if mode not in ("line", "point"):
        raise InputError(f"unfilled takes polygon mode 'line' or 'point', got {mode!r}")
    n = len(tris.primitive_id)
    edges = np.ones((n, 3), bool) if tris.edges is None else tris.edges
    if mode == "line":
        order = _LINE_ORDER[:, 0]                          # the edges in Mesa's order, by their start
        drawn = edges[:, order]                            # (T, 3)
        tri, which = np.nonzero(drawn)
        corners = _LINE_ORDER[which]                       # (L, 2) vertices of each line
    else:
        tri, which = np.nonzero(edges)
        corners = which[:, None]                           # (P, 1)

    def take(a: np.ndarray) -> np.ndarray:
        return a[tri[:, None], corners]

    return WindowPrimitives(take(tris.pos_window), take(tris.inv_w), tris.front_facing[tri],
                            {k: take(a) for k, a in tris.varyings.items()},
                            {k: a[tri] for k, a in tris.provoking.items()}, tris.primitive_id[tri],
                            culled=tris.culled)

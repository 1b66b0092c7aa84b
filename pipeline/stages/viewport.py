"""Stage 6, the viewport transform: NDC to window coordinates (glViewport, glDepthRange)."""

from __future__ import annotations

import numpy as np

from pipeline.stages.records import NDCTriangles, WindowTriangles

F32 = np.float32


def viewport_transform(tris: NDCTriangles, viewport: tuple[int, int, int, int],
                       depth_range: tuple[float, float]) -> WindowTriangles:
    """window = ndc * scale + translate per axis, in float32, with y up and z in the depth range.

    scale = (w/2, h/2, (f-n)/2) and translate = (x + w/2, y + h/2, (f+n)/2); the
    same products and sums that :func:`pipeline.camera.viewport` writes as a matrix.
    """
    x, y, w, h = viewport
    n, f = (min(max(float(v), 0.0), 1.0) for v in depth_range)
    scale = np.array([w / 2, h / 2, (f - n) / 2], dtype=F32)
    translate = np.array([x + w / 2, y + h / 2, (f + n) / 2], dtype=F32)
    pos = (tris.pos_ndc * scale + translate).astype(F32, copy=False)
    src = tris.source
    return WindowTriangles(pos, tris.inv_w, np.ones(len(pos), dtype=bool), src.varyings, src.provoking,
                           src.primitive_id)

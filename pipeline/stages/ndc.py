"""Stage 5, the perspective divide: clip space to normalised device coordinates."""

from __future__ import annotations

import numpy as np

from pipeline.stages.records import ClipTriangles, NDCTriangles

F32 = np.float32


def perspective_divide(tris: ClipTriangles) -> NDCTriangles:
    """NDC = xyz * (1 / w), in float32 as llvmpipe computes it (a reciprocal, then a product).

    Clipping has removed every vertex with w <= 0, so the divide is safe.
    """
    inv_w = (F32(1.0) / tris.pos_clip[..., 3]).astype(F32, copy=False)
    return NDCTriangles((tris.pos_clip[..., :3] * inv_w[..., None]).astype(F32, copy=False), inv_w, tris)

"""Stage 5, the perspective divide: clip space to normalised device coordinates."""

from __future__ import annotations

import numpy as np

from pipeline.gl.stages.records import ClipPrimitives, NDCPrimitives

F32 = np.float32


def perspective_divide(tris: ClipPrimitives) -> NDCPrimitives:
    """NDC = xyz * (1 / w), in float32 as llvmpipe computes it (a reciprocal, then a product).

    Clipping has removed every vertex with w <= 0, so the divide is safe. A
    draw runs with denormals flushed, as llvmpipe's does (:func:`pipeline.gl.draw.draw`),
    so a w above 2^126 gives 1/w = 0 and a vertex on the viewport's centre.
    """
    clip = tris.pos_clip.astype(F32, copy=False)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        inv_w = F32(1.0) / clip[..., 3]
    ndc = np.empty(clip.shape[:-1] + (3,), F32)
    with np.errstate(invalid="ignore", over="ignore"):
        for axis in range(3):          # one axis at a time: long loops for NumPy
            np.multiply(clip[..., axis], inv_w, out=ndc[..., axis])
    return NDCPrimitives(ndc, inv_w, tris)

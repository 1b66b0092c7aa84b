"""Compiled twin of :func:`pipeline.gl.stages.ndc.perspective_divide`, and the divide, viewport transform
and grid snap of one vertex that the fused front end (:mod:`pipeline.gl.compiled.front_end`) runs.

In float32 as the NumPy stages round it: 1/w, then each coordinate times
it; the viewport's ndc * scale + translate with one rounding (llvmpipe's
fused multiply-add, emulated in float64) or, for a vertex the clipper
made, two; the snap (c - 0.5) * 256 in float32, rounded half to even.
"""

from __future__ import annotations

import numba
import numpy as np

from pipeline.gl.stages.raster import ONE
from pipeline.gl.stages.records import ClipPrimitives, NDCPrimitives

F32 = np.float32


@numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def window_and_grid(pos, i, scale, translate, made, inv_w, window, fixed):  # pragma: no cover - compiled
    """Vertex ``i`` of ``pos`` (N, 4) clip space to 1/w, window coordinates and the 1/256 grid."""
    iw = np.float32(1.0) / pos[i, 3]
    inv_w[i] = iw
    for a in range(3):
        ndc = pos[i, a] * iw
        if made:
            window[i, a] = ndc * scale[a] + translate[a]
        else:
            window[i, a] = np.float32(np.float64(ndc) * np.float64(scale[a]) + np.float64(translate[a]))
    for a in range(2):
        fixed[i, a] = np.int64(np.rint((window[i, a] - np.float32(0.5)) * np.float32(ONE)))


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _divide(clip, inv_w, ndc):  # pragma: no cover - compiled
    for i in range(clip.shape[0]):
        iw = np.float32(1.0) / clip[i, 3]
        inv_w[i] = iw
        for a in range(3):
            ndc[i, a] = clip[i, a] * iw


def perspective_divide(tris: ClipPrimitives) -> NDCPrimitives:
    """Bit for bit :func:`pipeline.gl.stages.ndc.perspective_divide`, in one compiled pass."""
    clip = np.ascontiguousarray(tris.pos_clip, F32)
    inv_w, ndc = np.empty(clip.shape[:-1], F32), np.empty(clip.shape[:-1] + (3,), F32)
    _divide(clip.reshape(-1, 4), inv_w.reshape(-1), ndc.reshape(-1, 3))
    return NDCPrimitives(ndc, inv_w, tris)

"""Compiled twin of :func:`pipeline.gl.stages.ndc.perspective_divide`: 1/w in float32, then each coordinate
times it, as the NumPy stage rounds them."""

from __future__ import annotations

import numpy as np

from pipeline.gl.stages.records import ClipPrimitives, NDCPrimitives
from pipeline.numba_start import numba

F32 = np.float32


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

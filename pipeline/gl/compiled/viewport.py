"""Compiled twin of :func:`pipeline.gl.stages.viewport.viewport_transform`: NDC to window coordinates.

Per vertex and axis, as the NumPy stage rounds it: ndc * scale + translate
with one rounding (the float64-emulated fused multiply-add of llvmpipe's
vertex epilogue), or with two (float32 product, then sum) for the vertices
Mesa's clipper made.
"""

from __future__ import annotations

import numpy as np

from pipeline.gl.stages.records import NDCPrimitives, WindowPrimitives
from pipeline.gl.stages.viewport import scale_and_translate
from pipeline.numba_start import numba

F32 = np.float32


@numba.njit(cache=True, nogil=True)
def _transform(ndc, scale, translate, made, pos):  # pragma: no cover - compiled
    any_made = made.shape[0] > 0
    for t in range(ndc.shape[0]):
        for v in range(ndc.shape[1]):
            for a in range(3):
                if any_made and made[t, v]:
                    pos[t, v, a] = ndc[t, v, a] * scale[a] + translate[a]
                else:
                    pos[t, v, a] = np.float32(np.float64(ndc[t, v, a]) * np.float64(scale[a]) + np.float64(translate[a]))


def viewport_transform(tris: NDCPrimitives, viewport: tuple[int, int, int, int],
                       depth_range: tuple[float, float], after_geometry_shader: bool = False) -> WindowPrimitives:
    """Bit for bit :func:`pipeline.gl.stages.viewport.viewport_transform`, in one compiled pass."""
    scale, translate = scale_and_translate(viewport, depth_range)
    ndc = np.ascontiguousarray(tris.pos_ndc, F32)
    made = np.ones(ndc.shape[:-1], np.bool_) if after_geometry_shader else tris.source.clipper_made
    pos = np.empty(ndc.shape, F32)
    _transform(ndc, scale, translate, np.zeros((0, 0), np.bool_) if made is None else made, pos)
    src = tris.source
    return WindowPrimitives(pos, tris.inv_w, np.ones(len(pos), dtype=bool), src.varyings, src.provoking,
                            src.primitive_id)

"""Compiled twin of :func:`pipeline.gl.stages.interpolate.plane_values`: the planes evaluated at each fragment.

Per fragment and value column, as the NumPy stage does it: the float64
product dadx * X and sum with a0 rounded to float32, then the float64
product dady * Y and sum with that, rounded to float32 (llvmpipe's
fma(dady, Y, fma(dadx, X, a0)) as the NumPy path emulates it); w = 1 / (1/w)
in float32 and perspective-correct columns times w. No fastmath, and
NumPy's error model (division by zero gives inf, as in the NumPy path).
"""

from __future__ import annotations

import numpy as np

from pipeline.gl.stages.interpolate import Column, PlaneValues
from pipeline.numba_start import numba

F32 = np.float32


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _evaluate(planes, t, x, y, first, perspective, z, oow, w, table):  # pragma: no cover - compiled
    """Fill z (if first == 0), oow, w (F,) and table (F, V): planes (T, 3, P) float32 (each triangle's
    together), t (F,) triangles, x, y (F,) pixels; ``perspective`` (V,) marks the columns times w."""
    columns = table.shape[1]
    for f in range(t.shape[0]):
        tri = t[f]
        px = np.float64(x[f])
        py = np.float64(y[f])
        if first == 0:
            v = np.float32(np.float64(planes[tri, 1, 0]) * px + np.float64(planes[tri, 0, 0]))
            z[f] = np.float32(np.float64(planes[tri, 2, 0]) * py + np.float64(v))
        v = np.float32(np.float64(planes[tri, 1, 1]) * px + np.float64(planes[tri, 0, 1]))
        o = np.float32(np.float64(planes[tri, 2, 1]) * py + np.float64(v))
        oow[f] = o
        wf = np.float32(1.0) / o
        w[f] = wf
        for c in range(columns):
            p = c + 2
            v = np.float32(np.float64(planes[tri, 1, p]) * px + np.float64(planes[tri, 0, p]))
            v = np.float32(np.float64(planes[tri, 2, p]) * py + np.float64(v))
            table[f, c] = v * wf if perspective[c] else v


def plane_values(tri_planes: np.ndarray, t: np.ndarray, x: np.ndarray, y: np.ndarray, layout: list[Column],
                 depth: bool) -> PlaneValues:
    """Bit for bit :func:`pipeline.gl.stages.interpolate.plane_values`, in one compiled pass."""
    n = len(t)
    widths = sum(c.width for c in layout)
    perspective = np.zeros(widths, np.bool_)
    for c in layout:
        perspective[c.start - 2:c.start - 2 + c.width] = c.perspective
    z = np.empty(n, F32) if depth else np.empty(0, F32)
    oow, w = np.empty(n, F32), np.empty(n, F32)
    table = np.empty((n, widths), F32)
    _evaluate(np.ascontiguousarray(tri_planes.transpose(2, 0, 1), F32), np.ascontiguousarray(t, np.int64), x, y,
              0 if depth else 1, perspective, z, oow, w, table)
    varyings = {}
    for c in layout:
        v = table if len(layout) == 1 else np.ascontiguousarray(table[:, c.start - 2:c.start - 2 + c.width])
        varyings[c.name] = v.reshape((n,) + c.shape).astype(c.dtype, copy=False)
    return PlaneValues(z if depth else None, oow, w, varyings)

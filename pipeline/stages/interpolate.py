"""Stage 9, attribute interpolation at each covered pixel centre.

Every triangle gets plane equations a(X, Y) = a0 + dadx X + dady Y over the
integer pixel index (X, Y), whose centre is (X + 0.5, Y + 0.5). Depth, 1/w
and ``noperspective`` varyings are planes (linear in window space); smooth
varyings are planes of a / w, multiplied at each fragment by the reciprocal
of the 1/w plane (perspective-correct); ``flat`` ones take the provoking
(last) vertex's value. gl_FragCoord is (X + 0.5, Y + 0.5, z, 1/w).

The arithmetic is llvmpipe's, in float32 and in its order, so that every
interpolated value is the one llvmpipe computes, bit for bit:

- setup (lp_state_setup.c) takes the vertices in the order its rasteriser
  gets them: a triangle wound counter-clockwise (y up) arrives as (v1, v0, v2);
- the planes are measured from the pixel grid's origin, with a0 moved there
  from vertex 0 (``a0 = a_0 - (dadx (x0 - 0.5) + dady (y0 - 0.5))``);
- each fragment evaluates fma(dady, Y, fma(dadx, X, a0)) (lp_bld_interp.c),
  and a perspective-correct varying is that times 1 / (1/w plane).
"""

from __future__ import annotations

import numpy as np

from pipeline.float32 import fma
from pipeline.stages.raster import snap
from pipeline.stages.records import Coverage, Fragments, WindowTriangles

F32 = np.float32


def setup_order(tris: WindowTriangles) -> np.ndarray:
    """(T, 3) vertex order of llvmpipe's triangle setup: (1, 0, 2) for counter-clockwise triangles."""
    fixed = tris.pos_fixed
    if fixed is None:
        fixed = np.stack([snap(tris.pos_window[..., 0]), snap(tris.pos_window[..., 1])], axis=-1)
    x, y = fixed[..., 0], fixed[..., 1]
    ccw = (x[:, 1] - x[:, 0]) * (y[:, 2] - y[:, 0]) - (x[:, 2] - x[:, 0]) * (y[:, 1] - y[:, 0]) > 0
    order = np.empty((len(ccw), 3), np.intp)
    order[:] = (0, 1, 2)
    order[ccw] = (1, 0, 2)
    return order


def planes(pos_window: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Plane coefficients (T, 3, P) = (a0, dadx, dady) of per-vertex values (T, 3, P), in float32.

    ``pos_window`` (T, 3, >=2) and ``values`` are in setup order; the planes are
    over the integer pixel index, as :func:`interpolate` evaluates them.
    """
    p = pos_window.astype(F32, copy=False)
    v = values.astype(F32, copy=False)
    x0c, y0c = p[:, 0, 0] - F32(0.5), p[:, 0, 1] - F32(0.5)
    dx01, dy01 = p[:, 0, 0] - p[:, 1, 0], p[:, 0, 1] - p[:, 1, 1]
    dx20, dy20 = p[:, 2, 0] - p[:, 0, 0], p[:, 2, 1] - p[:, 0, 1]
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):   # zero-area: never sampled
        ooa = F32(1) / (dx01 * dy20 - dy01 * dx20)
        dx20o, dy20o = (dx20 * ooa)[:, None], (dy20 * ooa)[:, None]
        dx01o, dy01o = (dx01 * ooa)[:, None], (dy01 * ooa)[:, None]
        da01, da20 = v[:, 0] - v[:, 1], v[:, 2] - v[:, 0]
        coef = np.empty((len(v), 3, v.shape[2]), F32)
        coef[:, 1] = da01 * dy20o - da20 * dy01o
        coef[:, 2] = da20 * dx01o - da01 * dx20o
        coef[:, 0] = v[:, 0] - (coef[:, 1] * x0c[:, None] + coef[:, 2] * y0c[:, None])
    return coef


def interpolate(coverage: Coverage, tris: WindowTriangles, interpolation: dict[str, str]) -> Fragments:
    """Fragments of ``coverage`` with every varying interpolated as its qualifier says."""
    t = coverage.triangle
    n_tri = len(tris.primitive_id)
    inv_w = tris.inv_w.astype(F32, copy=False)[:, :, None]
    # Columns of one value table per triangle vertex: z, 1/w, then each varying's components.
    columns = [tris.pos_window[:, :, 2:3], inv_w]
    layout = []
    offset = 2
    for name, per_vertex in tris.varyings.items():
        flat = per_vertex.reshape(n_tri, 3, -1).astype(F32, copy=False)
        perspective = interpolation.get(name, "smooth") != "noperspective"
        columns.append(flat * inv_w if perspective else flat)
        layout.append((name, offset, flat.shape[2], perspective, per_vertex))
        offset += flat.shape[2]
    rows = np.arange(n_tri)[:, None]
    order = setup_order(tris)
    coef = planes(tris.pos_window[rows, order], np.concatenate(columns, axis=2)[rows, order])[t]   # (F, 3, P)
    px = coverage.x.astype(F32)[:, None]
    py = coverage.y.astype(F32)[:, None]
    values = fma(coef[:, 2], py, fma(coef[:, 1], px, coef[:, 0]))                                 # (F, P)
    depth = values[:, 0].copy()
    oow = values[:, 1]
    with np.errstate(divide="ignore"):
        w = F32(1) / oow
    varyings = {}
    for name, start, width, perspective, per_vertex in layout:
        v = values[:, start:start + width]
        if perspective:
            with np.errstate(invalid="ignore", over="ignore"):
                v = v * w[:, None]
        varyings[name] = v.reshape((len(t),) + per_vertex.shape[2:]).astype(per_vertex.dtype, copy=False)
    for name, provoking in tris.provoking.items():
        varyings[name] = provoking[t]
    frag_coord = np.stack([px[:, 0] + F32(0.5), py[:, 0] + F32(0.5), depth, oow], axis=1)
    return Fragments(coverage.x, coverage.y, depth, frag_coord, tris.front_facing[t], tris.primitive_id[t], varyings)

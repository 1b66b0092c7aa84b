"""Stage 9, attribute interpolation at each covered pixel centre.

Each triangle gets plane equations a(x, y) = a0 + ax x + ay y in float64,
from its float window coordinates, evaluated at the pixel centre
(x + 0.5, y + 0.5) of every fragment. Depth, 1/w and ``noperspective``
varyings are planes (linear in window space); smooth varyings are planes
of a / w divided by the plane of 1/w (perspective-correct); ``flat`` ones
take the provoking (last) vertex's value. gl_FragCoord is
(x + 0.5, y + 0.5, z, 1/w).
"""

from __future__ import annotations

import numpy as np

from pipeline.stages.records import Coverage, Fragments, WindowTriangles


def planes(pos_window: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Plane coefficients (T, P, 3) = (a0, ax, ay) of per-vertex values (T, 3, P) over window x, y."""
    p = pos_window.astype(np.float64)
    x0, y0 = p[:, 0, 0], p[:, 0, 1]
    e1x, e1y = p[:, 1, 0] - x0, p[:, 1, 1] - y0
    e2x, e2y = p[:, 2, 0] - x0, p[:, 2, 1] - y0
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / (e1x * e2y - e2x * e1y)
    # Barycentric weights of vertices 1 and 2 as planes: l = c0 + cx x + cy y.
    l1 = np.stack([-(x0 * e2y - e2x * y0) * inv, e2y * inv, -e2x * inv], axis=1)     # (T, 3)
    l2 = np.stack([(e1y * x0 - e1x * y0) * inv, -e1y * inv, e1x * inv], axis=1)
    v = values.astype(np.float64)
    d1, d2 = v[:, 1] - v[:, 0], v[:, 2] - v[:, 0]                                       # (T, P)
    with np.errstate(invalid="ignore"):        # zero-area triangles never reach here with fragments
        coef = d1[:, :, None] * l1[:, None, :] + d2[:, :, None] * l2[:, None, :]
    coef[:, :, 0] += v[:, 0]
    return coef


def interpolate(coverage: Coverage, tris: WindowTriangles, interpolation: dict[str, str]) -> Fragments:
    """Fragments of ``coverage`` with every varying interpolated as its qualifier says."""
    t = coverage.triangle
    n_tri = len(tris.primitive_id)
    # Columns of one value table per triangle vertex: z, 1/w, then each varying's components.
    columns = [tris.pos_window[:, :, 2:3], tris.inv_w[:, :, None]]
    layout = []
    offset = 2
    inv_w = tris.inv_w[:, :, None].astype(np.float64)
    for name, per_vertex in tris.varyings.items():
        flat = per_vertex.reshape(n_tri, 3, -1).astype(np.float64)
        perspective = interpolation.get(name, "smooth") != "noperspective"
        columns.append(flat * inv_w if perspective else flat)
        layout.append((name, offset, flat.shape[2], perspective, per_vertex))
        offset += flat.shape[2]
    coef = planes(tris.pos_window, np.concatenate(columns, axis=2))[t]                   # (F, P, 3)
    sx = coverage.x.astype(np.float64) + 0.5
    sy = coverage.y.astype(np.float64) + 0.5
    values = coef[:, :, 0] + coef[:, :, 1] * sx[:, None] + coef[:, :, 2] * sy[:, None]  # (F, P)
    depth = values[:, 0].astype(np.float32)
    oow = values[:, 1]
    varyings = {}
    for name, start, width, perspective, per_vertex in layout:
        v = values[:, start:start + width]
        if perspective:
            with np.errstate(divide="ignore", invalid="ignore"):
                v = v / oow[:, None]
        varyings[name] = v.reshape((len(t),) + per_vertex.shape[2:]).astype(per_vertex.dtype)
    for name, provoking in tris.provoking.items():
        varyings[name] = provoking[t]
    frag_coord = np.stack([sx, sy, values[:, 0], oow], axis=1).astype(np.float32)
    return Fragments(coverage.x, coverage.y, depth, frag_coord, tris.front_facing[t], tris.primitive_id[t], varyings)

"""Stage 9, attribute interpolation at each covered pixel centre.

Barycentric weights come from the triangle's float window coordinates at
the pixel centre (x + 0.5, y + 0.5). Depth and ``noperspective`` varyings
are interpolated linearly in window space; smooth varyings perspective-
correctly, weighting each vertex by its 1/w; ``flat`` ones take the
provoking (last) vertex's value. gl_FragCoord is (x + 0.5, y + 0.5, z, 1/w).
"""

from __future__ import annotations

import numpy as np

from pipeline.stages.records import Coverage, Fragments, WindowTriangles


def interpolate(coverage: Coverage, tris: WindowTriangles, interpolation: dict[str, str]) -> Fragments:
    """Fragments of ``coverage`` with every varying interpolated as its qualifier says."""
    t = coverage.triangle
    p = tris.pos_window[t].astype(np.float64)                        # (F, 3, 3)
    sx = coverage.x.astype(np.float64) + 0.5
    sy = coverage.y.astype(np.float64) + 0.5
    x0, y0 = p[:, 0, 0], p[:, 0, 1]
    e1x, e1y = p[:, 1, 0] - x0, p[:, 1, 1] - y0
    e2x, e2y = p[:, 2, 0] - x0, p[:, 2, 1] - y0
    det = e1x * e2y - e2x * e1y
    with np.errstate(divide="ignore", invalid="ignore"):
        l1 = ((sx - x0) * e2y - e2x * (sy - y0)) / det
        l2 = (e1x * (sy - y0) - (sx - x0) * e1y) / det
    linear = np.stack([1.0 - l1 - l2, l1, l2], axis=1)              # (F, 3) window-space weights
    depth = np.sum(linear * p[:, :, 2], axis=1)
    inv_w = tris.inv_w[t].astype(np.float64)
    q = linear * inv_w
    q_sum = q.sum(axis=1)
    perspective = q / q_sum[:, None]
    varyings = {}
    for name, per_vertex in tris.varyings.items():
        mode = interpolation.get(name, "smooth")
        weights = linear if mode == "noperspective" else perspective
        v = per_vertex[t]
        w = weights.reshape(weights.shape + (1,) * (v.ndim - 2))
        varyings[name] = np.sum(w * v, axis=1).astype(per_vertex.dtype)
    for name, provoking in tris.provoking.items():
        varyings[name] = provoking[t]
    depth32 = depth.astype(np.float32)
    frag_coord = np.stack([sx, sy, depth, q_sum], axis=1).astype(np.float32)
    return Fragments(coverage.x, coverage.y, depth32, frag_coord, tris.front_facing[t],
                     tris.primitive_id[t], varyings)

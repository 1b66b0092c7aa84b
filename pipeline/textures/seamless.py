"""Seamless cube map filtering (GL_TEXTURE_CUBE_MAP_SEAMLESS): a bilinear footprint that crosses a face's
edge reads the texels beyond it from the neighbouring face, as llvmpipe does it (``lp_build_cube_new_coords``
and the seamless part of ``lp_build_sample_image_linear``).

Coordinates are floor(max(s, 0) * W - 0.5) and the next texel; a texel off
the face in x is read from the x-neighbour at its clamped y, one off in y
only from the y-neighbour. Where both are off (a corner, three faces meet
and the fourth texel does not exist), the missing texel's weight is shared
out by thirds among the other three and the four are summed with separate
multiplies and adds; llvmpipe takes that branch for a whole SIMD vector
when any of its lanes has a corner, so the other lanes of the vector are
summed the same way (``vectors``). Everywhere else it is the fused 2D lerp.
"""

from __future__ import annotations

import numpy as np

F32 = np.float32

# Per direction off the face (x < 0, x > m, y < 0, y > m) and source face (+x, -x, +y, -y, +z, -z): the
# neighbour face, then x' and y' as coefficients of (m, x, y).
_NEIGHBOUR = {
    "x-": [4, 5, 1, 1, 1, 0], "x+": [5, 4, 0, 0, 0, 1], "y-": [2, 2, 5, 4, 2, 2], "y+": [3, 3, 4, 5, 3, 3]}
_M, _X, _Y, _MX, _MY, _0 = (1, 0, 0), (0, 1, 0), (0, 0, 1), (1, -1, 0), (1, 0, -1), (0, 0, 0)
_NEW_X = {"x-": [_M, _M, _Y, _MY, _M, _M], "x+": [_0, _0, _MY, _Y, _0, _0],
          "y-": [_M, _0, _MX, _X, _X, _MX], "y+": [_M, _0, _X, _MX, _X, _MX]}
_NEW_Y = {"x-": [_Y, _Y, _0, _M, _Y, _Y], "x+": [_Y, _Y, _0, _M, _Y, _Y],
          "y-": [_MX, _X, _0, _M, _M, _0], "y+": [_X, _MX, _0, _M, _0, _M]}


def _apply(table: list[tuple[int, int, int]], face: np.ndarray, m: np.ndarray, x: np.ndarray,
           y: np.ndarray) -> np.ndarray:
    c = np.array(table, np.int64)[face]
    return c[:, 0] * m + c[:, 1] * x + c[:, 2] * y


def corner_texels(face: np.ndarray, x: np.ndarray, y: np.ndarray, size: np.ndarray) -> tuple:
    """(face, x, y) to read for texel (x, y) of ``face``, following the edges it is off."""
    m = size - 1
    inside_x = (x >= 0) & (x <= m)
    yc = np.clip(y, 0, m)                  # off in x: the neighbour in x, at the clamped y
    out_face, out_x, out_y = face.copy(), x.copy(), y.copy()
    for direction, off in (("x-", x < 0), ("x+", x > m), ("y-", inside_x & (y < 0)), ("y+", inside_x & (y > m))):
        rows = np.flatnonzero(off)
        if len(rows):
            f, mm, xx, yy = face[rows], m[rows], x[rows], yc[rows]
            out_face[rows] = np.array(_NEIGHBOUR[direction])[f]
            out_x[rows] = _apply(_NEW_X[direction], f, mm, xx, yy)
            out_y[rows] = _apply(_NEW_Y[direction], f, mm, xx, yy)
    return out_face, out_x, out_y


def seamless_linear(fetch, face: np.ndarray, s: np.ndarray, t: np.ndarray, size: np.ndarray,
                    vectors: np.ndarray | None, lerp) -> np.ndarray:
    """Bilinear filtering across cube faces: ``fetch(face, x, y)`` gives texels (L, 4) of the level."""
    size_f = size.astype(F32)
    u = (np.maximum(s, F32(0)) * size_f).astype(F32) - F32(0.5)
    v = (np.maximum(t, F32(0)) * size_f).astype(F32) - F32(0.5)
    x0, y0 = np.floor(u).astype(np.int64), np.floor(v).astype(np.int64)
    ws, wt = (u - np.floor(u)).astype(F32), (v - np.floor(v)).astype(F32)
    x1, y1 = x0 + 1, y0 + 1
    texels = {}
    for key, (x, y) in {"00": (x0, y0), "01": (x1, y0), "10": (x0, y1), "11": (x1, y1)}.items():
        texels[key] = fetch(*corner_texels(face, x, y, size))
    m = size - 1
    corners = {"00": (x0 < 0) & (y0 < 0), "01": (x1 > m) & (y0 < 0), "10": (x0 < 0) & (y1 > m),
               "11": (x1 > m) & (y1 > m)}
    any_corner = corners["00"] | corners["01"] | corners["10"] | corners["11"]
    summed = any_corner
    if vectors is not None and any_corner.any():          # the branch is per SIMD vector
        hits = np.bincount(vectors, weights=any_corner, minlength=int(vectors.max()) + 1)
        summed = (hits > 0)[vectors]
    out = lerp(wt, lerp(ws, texels["00"], texels["01"]), lerp(ws, texels["10"], texels["11"]))
    if summed.any():
        rows = np.flatnonzero(summed)
        a, b = ws[rows], wt[rows]
        wx0, wy0 = F32(1) - a, F32(1) - b
        weights = {"00": wx0 * wy0, "01": a * wy0, "10": wx0 * b, "11": a * b}
        missing = np.zeros(len(rows), F32)
        for key, corner in corners.items():
            missing = np.where(corner[rows], weights[key], missing)
        third = (missing * F32(1 / 3)).astype(F32)
        for key, corner in corners.items():
            weights[key] = np.where(corner[rows], F32(0), (weights[key] + third).astype(F32))
        total = (weights["00"][:, None] * texels["00"][rows]).astype(F32)
        for key in ("01", "10", "11"):
            total = ((weights[key][:, None] * texels[key][rows]).astype(F32) + total).astype(F32)
        out[rows] = total
    return out

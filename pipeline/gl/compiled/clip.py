"""Compiled twins of the line clipper's fractions (:func:`pipeline.gl.stages.clip.line_fractions`: each
line's distances to the planes, how far each end moves in and whether the line stays), of the point
clipper's test (:func:`~pipeline.gl.stages.clip.point_visibility`) and of the triangle clipper for the
triangles that cross a plane (:func:`clip_crossing_triangles`: Sutherland-Hodgman and the fan, as
:func:`~pipeline.gl.stages.clip.clip_triangles`), in one pass per line, vertex or triangle instead of
NumPy passes per plane; the same float32 arithmetic and Mesa's order of the planes."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from pipeline.gl.stages.clip import CLIP_DISTANCE, MAX_VERTICES
from pipeline.gl.stages.records import ClipPrimitives, ShadedVertices
from pipeline.numba_start import numba

F32 = np.float32


@numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _distance(pos, clip_distance, line, end, sign, axis):  # pragma: no cover - compiled
    """stages.clip._distance of one end: w +- a coordinate, or the clip distance for a user plane."""
    if sign == 0:
        return np.float32(clip_distance[line, end, axis])
    if sign > 0:
        return pos[line, end, axis] + pos[line, end, 3]
    return -pos[line, end, axis] + pos[line, end, 3]


@numba.njit(cache=True, nogil=True, inline="always")
def _maximum(a, b):  # pragma: no cover - compiled
    """np.maximum(a, b) as NumPy's vector loop gives it: the NaN when either is one (a's first), and b
    when the two are equal (so 0 and -0 give -0, as x86's maxps)."""
    return a if a > b or np.isnan(a) else b


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _fractions(pos, clip_distance, signs, axes, t, keep, outside):  # pragma: no cover - compiled
    for line in range(pos.shape[0]):
        t0, t1 = np.float32(0), np.float32(0)
        kept, out0, out1 = True, False, False
        for b in range(signs.shape[0]):
            dp0 = _distance(pos, clip_distance, line, 0, signs[b], axes[b])
            dp1 = _distance(pos, clip_distance, line, 1, signs[b], axes[b])
            o0, o1 = dp0 < 0, dp1 < 0
            out0, out1 = out0 or o0, out1 or o1
            if (o0 or o1) and not (np.isfinite(dp0) and np.isfinite(dp1)):
                kept = False                                    # as Mesa: an infinite distance drops it
            if o0:
                t0 = _maximum(t0, dp0 / (dp0 - dp1))
            if o1:
                t1 = _maximum(t1, dp1 / (dp1 - dp0))
            if not (t0 + t1 < 1) and (out0 or out1):
                kept = False
        t[line, 0], t[line, 1] = t0, t1
        keep[line] = kept and not (np.isnan(t0) or np.isnan(t1))
        outside[line, 0], outside[line, 1] = out0, out1


def line_fractions(pos: np.ndarray, clip_distance: np.ndarray | None,
                   planes: list[tuple[int, int]]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Bit for bit :func:`pipeline.gl.stages.clip.line_fractions`."""
    n = len(pos)
    distances = np.zeros((n, 2, 1), F32) if clip_distance is None else np.ascontiguousarray(clip_distance)
    if distances.ndim == 2:                           # one clip distance per vertex: (L, 2)
        distances = distances[..., None]
    t, keep, outside = np.empty((n, 2), F32), np.empty(n, np.bool_), np.empty((n, 2), np.bool_)
    _fractions(np.ascontiguousarray(pos, F32), distances, np.array([s for s, _ in planes], np.int64),
               np.array([a for _, a in planes], np.int64), t, keep, outside)
    return t, keep, outside


@numba.njit(cache=True, nogil=True)
def _visible(pos, clip_distance, finite, signs, axes, inside):  # pragma: no cover - compiled
    for i in range(pos.shape[0]):
        seen = finite[i] and pos[i, 3] > 0
        for b in range(signs.shape[0]):
            if signs[b] == 0:
                dp = np.float32(clip_distance[i, axes[b]])
            elif signs[b] > 0:
                dp = pos[i, axes[b]] + pos[i, 3]
            else:
                dp = -pos[i, axes[b]] + pos[i, 3]
            seen = seen and dp >= 0
        inside[i] = seen


def point_visibility(pos_clip: np.ndarray, clip_distance: np.ndarray | None, finite: np.ndarray,
                     planes: list[tuple[int, int]]) -> np.ndarray:
    """Bit for bit :func:`pipeline.gl.stages.clip.point_visibility`."""
    n = len(pos_clip)
    distances = np.zeros((n, 1), F32) if clip_distance is None else np.ascontiguousarray(clip_distance).reshape(n, -1)
    inside = np.empty(n, np.bool_)
    _visible(np.ascontiguousarray(pos_clip, F32), distances, np.ascontiguousarray(finite), np.array([s for s, _ in planes], np.int64),
             np.array([a for _, a in planes], np.int64), inside)
    return inside


@numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _lerp(t, out, inn):  # pragma: no cover - compiled
    """Mesa's LINTERP(t, out, in) = out + t * (in - out), in float32 (stages.clip._lerp)."""
    return out + t * (inn - out)


@numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _screen_coordinate(p, a):  # pragma: no cover - compiled
    return p[a] / p[3]


@numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _screen_t(t, out, inn, new):  # pragma: no cover - compiled
    """stages.clip._screen_t of one new vertex: its place between ``out`` and ``inn`` in window space, on
    x/w, else on y/w, else the clip-space ``t``."""
    for a in range(2):
        start, end = _screen_coordinate(out, a), _screen_coordinate(inn, a)
        if start != end:
            return (_screen_coordinate(new, a) - start) / (end - start)
    return t


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _clip_polygons(pos, varyings, linear, distance_at, clipmask, signs, axes, first, most):  # pragma: no cover
    """stages.clip._clip_polygons of triangles (P, 3, 4) that cross planes, their smooth varyings packed as
    (P, 3, C) float32 (``linear``: (C,) the noperspective components; ``distance_at``: the component of
    gl_ClipDistance[0]), each triangle's ``clipmask``, the planes (``signs``, ``axes``) and Mesa's
    ``most`` vertices a polygon may have. Returns the fan's corners: positions (3F, 4), varyings (3F, C),
    which the clipper made (3F,) and each fan triangle's triangle (F,)."""
    c = varyings.shape[2]
    any_linear = False
    for k in range(c):
        any_linear = any_linear or linear[k]
    # Two polygons (read one, write the other, plane after plane): position, varyings, made.
    poly_pos = np.empty((2, most, 4), np.float32)
    poly_var = np.empty((2, most, c), np.float32)
    poly_made = np.empty((2, most), np.bool_)
    dp = np.empty(most, np.float32)
    out = np.empty(4, np.float32)
    inn = np.empty(4, np.float32)
    capacity = 3 * max(pos.shape[0], 16)
    fan_pos = np.empty((capacity, 4), np.float32)
    fan_var = np.empty((capacity, c), np.float32)
    fan_made = np.empty(capacity, np.bool_)
    owner = np.empty(capacity // 3, np.int64)
    f = 0
    for p in range(pos.shape[0]):
        src = 0
        for v in range(3):
            poly_pos[0, v] = pos[p, v]
            poly_var[0, v] = varyings[p, v]
            poly_made[0, v] = False
        n, made = 3, 0
        for b in range(signs.shape[0]):
            if not (clipmask[p] >> b) & 1:      # as do_clip_tri: only the planes some vertex is outside of
                continue
            finite = True
            for v in range(n):
                if signs[b] == 0:
                    dp[v] = poly_var[src, v, distance_at + axes[b]]
                elif signs[b] > 0:
                    dp[v] = poly_pos[src, v, axes[b]] + poly_pos[src, v, 3]
                else:
                    dp[v] = -poly_pos[src, v, axes[b]] + poly_pos[src, v, 3]
                finite = finite and np.isfinite(dp[v])
            if not finite:                      # a vertex at an infinite or NaN distance: dropped
                n = 0
                break
            dst, m, lost = 1 - src, 0, False
            for i in range(n):                  # edges (i -> i + 1), the last back to vertex 0
                cur = i + 1 if i + 1 < n else 0
                dp_prev, dp_cur = dp[i], dp[cur]
                if dp_prev >= 0:
                    if m >= most:
                        lost = True
                        break
                    poly_pos[dst, m] = poly_pos[src, i]
                    poly_var[dst, m] = poly_var[src, i]
                    poly_made[dst, m] = poly_made[src, i]
                    m += 1
                if not (dp_cur * dp_prev <= 0 and dp_cur - dp_prev != 0):   # Mesa's DIFFERENT_SIGNS
                    continue
                if made >= most + 1 or m >= most:
                    lost = True
                    break
                made += 1
                denom = dp_cur - dp_prev
                # Which end plays "out" in LINTERP, as Mesa chooses it to keep t small.
                from_vert = -dp_cur < dp_prev if dp_cur < 0 else not (-dp_prev < dp_cur)
                a, z = (cur, i) if from_vert else (i, cur)
                t = dp_cur / denom if from_vert else -dp_prev / denom
                for k in range(4):
                    out[k], inn[k] = poly_pos[src, a, k], poly_pos[src, z, k]
                    poly_pos[dst, m, k] = _lerp(t, out[k], inn[k])
                t_screen = _screen_t(t, out, inn, poly_pos[dst, m]) if any_linear else t
                for k in range(c):
                    poly_var[dst, m, k] = _lerp(t_screen if linear[k] else t, poly_var[src, a, k],
                                                poly_var[src, z, k])
                poly_made[dst, m] = True
                m += 1
            if lost:                            # the polygon outgrew Mesa's vertices: dropped
                n = 0
                break
            src, n = dst, m
        if n < 3:
            continue
        if 3 * (f + n - 2) > fan_pos.shape[0]:
            grown = max(2 * fan_pos.shape[0], 3 * (f + n - 2))
            fan_pos, fan_var = _grown(fan_pos, grown), _grown(fan_var, grown)
            fan_made, owner = _grown(fan_made, grown), _grown(owner, grown // 3)
        for k in range(2, n):       # as emit_poly: (v[k-1], v[k], v[0]), or (v[0], v[k-1], v[k]) provoking first
            for j in range(3):
                slot = (0, k - 1, k)[j] if first else (k - 1, k, 0)[j]
                fan_pos[3 * f + j] = poly_pos[src, slot]
                fan_var[3 * f + j] = poly_var[src, slot]
                fan_made[3 * f + j] = poly_made[src, slot]
            owner[f] = p
            f += 1
    return fan_pos[:3 * f], fan_var[:3 * f], fan_made[:3 * f], owner[:f]


@numba.njit(cache=True, nogil=True)
def _grown(a, rows):  # pragma: no cover - compiled
    """``a`` with room for ``rows`` rows, its rows kept."""
    out = np.empty((rows,) + a.shape[1:], a.dtype)
    out[:a.shape[0]] = a
    return out


def clip_crossing_triangles(shaded: ShadedVertices, vertices: np.ndarray, primitive_id: np.ndarray,
                            clipmask: np.ndarray, interpolation: Mapping[str, str], planes: list[tuple[int, int]],
                            provoking_vertex: str) -> ClipPrimitives:
    """Bit for bit :func:`pipeline.gl.stages.clip.clip_triangles` of filled triangles (``vertices`` (P, 3),
    ``primitive_id`` (P,) in draw order) that all cross some plane of ``planes`` and have finite
    vertices; ``clipmask`` (P,) has bit b set where a vertex lies outside plane b. Every smooth varying
    must be float32 (the clipper interpolates each in its own type)."""
    flat = {k for k, v in interpolation.items() if v == "flat"}
    smooth = {k: a for k, a in shaded.varyings.items() if k not in flat}
    n, p = len(shaded.pos_clip), len(vertices)
    columns = [np.take(a.reshape(n, -1), vertices, axis=0) for a in smooth.values()]     # (P, 3, width) each
    widths = [c.shape[2] for c in columns]
    packed = np.concatenate(columns, axis=2) if columns else np.zeros((p, 3, 0), F32)
    linear = np.repeat([interpolation.get(k) == "noperspective" for k in smooth], widths).astype(np.bool_)
    names = list(smooth)
    distance_at = sum(widths[:names.index(CLIP_DISTANCE)]) if CLIP_DISTANCE in smooth else 0
    first = provoking_vertex == "first"
    pos, var, made, owner = _clip_polygons(
        np.take(np.ascontiguousarray(shaded.pos_clip, F32), vertices, axis=0), packed,
        linear, distance_at, np.ascontiguousarray(clipmask, np.int64), np.array([s for s, _ in planes], np.int64),
        np.array([a for _, a in planes], np.int64), first, MAX_VERTICES)
    f = len(owner)
    varyings, start = {}, 0
    for name, width in zip(names, widths):
        varyings[name] = var[:, start:start + width].reshape((f, 3) + smooth[name].shape[1:])
        start += width
    provoking_row = np.take(vertices[:, 0 if first else 2], owner)
    return ClipPrimitives(pos.reshape(f, 3, 4), varyings, np.take(primitive_id, owner),
                          {k: np.take(a, provoking_row, axis=0) for k, a in shaded.varyings.items() if k in flat},
                          np.zeros(0, np.int64), made.reshape(f, 3))

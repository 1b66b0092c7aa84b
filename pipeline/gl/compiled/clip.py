"""Compiled twins of the line clipper's fractions (:func:`pipeline.gl.stages.clip.line_fractions`: each
line's distances to the planes, how far each end moves in and whether the line stays) and of the point
clipper's test (:func:`~pipeline.gl.stages.clip.point_visibility`), in one pass per line or vertex
instead of NumPy passes per plane; the same float32 arithmetic and Mesa's order of the planes."""

from __future__ import annotations

import numba
import numpy as np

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

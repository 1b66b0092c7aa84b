"""The triangle front end of the untraced compiled chain in one pass: clip, divide, viewport and cull.

Bit for bit what the NumPy stages :func:`pipeline.gl.stages.clip.clip_triangles`,
:func:`~pipeline.gl.stages.ndc.perspective_divide`,
:func:`~pipeline.gl.stages.viewport.viewport_transform` and
:func:`~pipeline.gl.stages.cull.cull` give for filled triangles, with the same
counts. The divide, the viewport transform and the snap to the 1/256 grid
are functions of one vertex alone, so they run once per vertex here rather
than once per corner of every triangle, and only the triangles culling
keeps are gathered. Each vertex's outcode (a bit per plane it is outside,
the clipper's test) comes from the same pass; a triangle outside one plane
entirely is rejected and one that crosses a plane goes to the compiled
clipper (:func:`pipeline.gl.compiled.clip.clip_crossing_triangles`, the NumPy
clipper's rules and roundings), alone with the others that cross, its
fan triangles through the compiled divide, viewport and cull, and back
into draw order. In the usual draw no triangle crosses and nothing is
clipped at all.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import NamedTuple

import numpy as np

from pipeline.gl.compiled.clip import clip_crossing_triangles
from pipeline.gl.stages.clip import CLIP_DISTANCE, _planes
from pipeline.gl.stages.raster import ONE
from pipeline.gl.stages.records import ClipPrimitives, Primitives, ShadedVertices, WindowPrimitives
from pipeline.gl.stages.viewport import scale_and_translate
from pipeline.numba_start import numba

F32 = np.float32
# What the triangle pass finds for each triangle.
DROPPED, REJECTED, CROSSING, CULLED, FRONT, BACK = range(6)
CULL_CODES = {"none": 0, "back": 1, "front": 2, "both": 3}


class FrontEnd(NamedTuple):
    """What the fused stage gives: the triangles to rasterise, and what clipping would have counted."""

    rasterised: WindowPrimitives
    dropped_nonfinite: np.ndarray        # primitive ids of the primitives with a non-finite vertex
    clipped_primitives: int              # how many triangles clipping leaves (ClipPrimitives' length)


@numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def window_and_grid(pos, i, scale, translate, made, inv_w, window, fixed):  # pragma: no cover - compiled
    """Vertex ``i`` of ``pos`` (flat, 4 a vertex) clip space to 1/w, window coordinates (flat, 3 a vertex) and
    the 1/256 grid (flat, 2 a vertex), in float32 as the NumPy stages round them: 1/w, then each coordinate
    times it; ndc * scale + translate with one rounding (llvmpipe's fused multiply-add, emulated in float64)
    or, for a vertex the clipper ``made``, two; (c - 0.5) * 256, rounded half to even. The arrays are flat
    so that their strides are constants and LLVM vectorises the loops over vertices. (Here, not in a module
    of its own: Numba's cache of a kernel does not see a change in another module's function it inlines.)"""
    iw = np.float32(1.0) / pos[4 * i + 3]
    inv_w[i] = iw
    for a in range(3):
        ndc = pos[4 * i + a] * iw
        if made:
            window[3 * i + a] = ndc * scale[a] + translate[a]
        else:
            window[3 * i + a] = np.float32(np.float64(ndc) * np.float64(scale[a]) + np.float64(translate[a]))
    for a in range(2):
        fixed[2 * i + a] = np.int64(np.rint((window[3 * i + a] - np.float32(0.5)) * np.float32(ONE)))


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _vertices(pos, clip_distance, signs, axes, user, scale, translate,
              code, finite, inv_w, window, fixed):  # pragma: no cover - compiled
    """Per vertex: finite (position and enabled clip distances), the outcode over the planes (bit b: the
    plane signs[b], axes[b] as clip._distance measures it, < 0), and the divide, viewport and snap. One
    pass over the vertices per plane, each a loop LLVM vectorises (arrays flat, as window_and_grid's)."""
    n = pos.shape[0] // 4
    for i in range(n):
        finite[i] = (np.isfinite(pos[4 * i]) & np.isfinite(pos[4 * i + 1]) & np.isfinite(pos[4 * i + 2])
                     & np.isfinite(pos[4 * i + 3]))
        code[i] = 0
        window_and_grid(pos, i, scale, translate, False, inv_w, window, fixed)
    for u in user:
        for i in range(n):
            finite[i] &= np.isfinite(clip_distance[i, u])
    for b in range(signs.shape[0]):
        bit, axis = np.int64(1) << b, axes[b]
        if signs[b] == 0:
            for i in range(n):
                code[i] |= bit if np.float32(clip_distance[i, axis]) < 0 else 0
        elif signs[b] > 0:
            for i in range(n):
                code[i] |= bit if pos[4 * i + axis] + pos[4 * i + 3] < 0 else 0
        else:
            for i in range(n):
                code[i] |= bit if -pos[4 * i + axis] + pos[4 * i + 3] < 0 else 0


@numba.njit(cache=True, nogil=True)
def _triangles(vertices, prim, code, finite, window, inv_w, fixed, cull, ccw, status, corners, out_window, out_inv_w,
               out_fixed, front, kept_prim, culled):  # pragma: no cover - compiled
    """Per triangle (every array flat): DROPPED (a non-finite vertex), REJECTED (outside one plane), CROSSING,
    else its facing from the signed area on the grid and whether culling drops it; a kept triangle's corners,
    their window position, 1/w and grid position, its facing and primitive id go to the next row of the
    outputs, a culled one's id to ``culled``, in the same pass. Returns how many are kept, culled and cross."""
    k = c = crossing = 0
    for t in range(status.shape[0]):
        a, b, d = vertices[3 * t], vertices[3 * t + 1], vertices[3 * t + 2]
        if not (finite[a] and finite[b] and finite[d]):
            status[t] = DROPPED
        elif code[a] & code[b] & code[d]:
            status[t] = REJECTED
        elif code[a] | code[b] | code[d]:
            status[t] = CROSSING
            crossing += 1
        else:
            s = _facing(fixed[2 * a], fixed[2 * a + 1], fixed[2 * b], fixed[2 * b + 1], fixed[2 * d],
                        fixed[2 * d + 1], cull, ccw)
            status[t] = s
            if s == CULLED:
                culled[c] = prim[t]
                c += 1
                continue
            for v in range(3):
                i = vertices[3 * t + v]
                corners[3 * k + v] = i
                out_inv_w[3 * k + v] = inv_w[i]
                for axis in range(3):
                    out_window[9 * k + 3 * v + axis] = window[3 * i + axis]
                out_fixed[6 * k + 2 * v] = fixed[2 * i]
                out_fixed[6 * k + 2 * v + 1] = fixed[2 * i + 1]
            front[k] = s == FRONT
            kept_prim[k] = prim[t]
            k += 1
    return k, c, crossing


@numba.njit(cache=True, nogil=True, inline="always")
def _facing(x0, y0, x1, y1, x2, y2, cull, ccw):  # pragma: no cover - compiled
    """CULLED, FRONT or BACK for a triangle on the grid, as stages.cull.cull decides."""
    area = (x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0)
    front = area > 0 if ccw else area < 0
    if area == 0 or cull == 3 or (cull == 1 and not front) or (cull == 2 and front):
        return CULLED
    return FRONT if front else BACK


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _fan(pos, made, scale, translate, cull, ccw, inv_w, window, fixed, status):  # pragma: no cover - compiled
    """The clipper's triangles (T, 3, 4), each corner divided, transformed (two roundings for the corners
    the clipper made, as stages.viewport) and snapped, then measured and culled."""
    flat, window_flat, fixed_flat = pos.reshape(-1), window.reshape(-1), fixed.reshape(-1)
    for t in range(pos.shape[0]):
        for v in range(3):
            window_and_grid(flat, 3 * t + v, scale, translate, made[t, v], inv_w, window_flat, fixed_flat)
        k = 3 * t
        status[t] = _facing(fixed[k, 0], fixed[k, 1], fixed[k + 1, 0], fixed[k + 1, 1], fixed[k + 2, 0],
                            fixed[k + 2, 1], cull, ccw)


def front_end(shaded: ShadedVertices, primitives: Primitives, interpolation: Mapping[str, str],
              user_planes: tuple[int, ...], provoking_vertex: str, depth_clamp: bool,
              viewport: tuple[int, int, int, int], depth_range: tuple[float, float], cull: str,
              front_face: str) -> FrontEnd:
    """Filled triangles from assembly to the rasteriser: the NumPy chain's clip, ndc, viewport and cull
    records' end, bit for bit (module docstring)."""
    flat = {k for k, v in interpolation.items() if v == "flat"}
    planes = _planes(user_planes, depth_clamp)
    signs = np.array([s for s, _ in planes], np.int64)
    axes = np.array([a for _, a in planes], np.int64)
    scale, translate = scale_and_translate(viewport, depth_range)
    pos = np.ascontiguousarray(shaded.pos_clip, F32)
    n = len(pos)
    distances = shaded.varyings.get(CLIP_DISTANCE)
    distances = np.zeros((n, 1), F32) if distances is None else np.ascontiguousarray(distances.reshape(n, -1))
    code, finite = np.empty(n, np.int64), np.empty(n, np.bool_)
    inv_w, window, fixed = np.empty(n, F32), np.empty((n, 3), F32), np.empty((n, 2), np.int64)
    _vertices(pos.reshape(-1), distances, signs, axes, np.array(user_planes, np.int64), scale, translate,
              code, finite, inv_w, window.reshape(-1), fixed.reshape(-1))
    vertices = np.ascontiguousarray(primitives.vertices, np.int64)
    prim = primitives.primitive_id
    t = len(vertices)
    status, corners, front = np.empty(t, np.int8), np.empty((t, 3), np.int64), np.empty(t, np.bool_)
    pos_window, inv_w_kept, fixed_kept = np.empty((t, 3, 3), F32), np.empty((t, 3), F32), np.empty((t, 3, 2), np.int64)
    kept_prim, culled = np.empty(t, prim.dtype), np.empty(t, prim.dtype)
    ccw, mode = front_face == "ccw", CULL_CODES[cull]
    kept, culls, crossing = _triangles(vertices.reshape(-1), prim, code, finite, window.reshape(-1), inv_w,
                                       fixed.reshape(-1), mode, ccw, status, corners.reshape(-1),
                                       pos_window.reshape(-1), inv_w_kept.reshape(-1), fixed_kept.reshape(-1),
                                       front, kept_prim, culled)
    corners = corners[:kept]                                        # (K, 3) vertex rows
    provoking_row = corners[:, 0 if provoking_vertex == "first" else 2]
    parts = [WindowPrimitives(pos_window[:kept], inv_w_kept[:kept], front[:kept],
                              _corner_values({k: a for k, a in shaded.varyings.items() if k not in flat}, corners),
                              {k: np.take(a, provoking_row, axis=0) for k, a in shaded.varyings.items() if k in flat},
                              kept_prim[:kept], culled[:culls], fixed_kept[:kept])]
    clipped = kept + culls
    if crossing:
        cut = np.flatnonzero(status == CROSSING)
        crossing_corners = np.take(vertices, cut, axis=0)
        clipmask = np.bitwise_or.reduce(np.take(code, crossing_corners), axis=1)
        pieces = clip_crossing_triangles(shaded, crossing_corners, np.take(prim, cut), clipmask, interpolation,
                                         planes, provoking_vertex)
        parts.append(_window_and_cull(pieces, scale, translate, mode, ccw))
        clipped += len(pieces.primitive_id)
        parts = [_in_draw_order(parts)]
    return FrontEnd(parts[0], prim[status == DROPPED], clipped)


@numba.njit(cache=True, nogil=True)
def _gather_rows(corners, source, out):  # pragma: no cover - compiled
    """out[3 t + v] = source[corners[t, v]]: the rows of an (N, C) array at the corners, in one pass."""
    for t in range(corners.shape[0]):
        for v in range(3):
            i = corners[t, v]
            for c in range(source.shape[1]):
                out[3 * t + v, c] = source[i, c]


def _corner_values(varyings: dict[str, np.ndarray], corners: np.ndarray) -> dict[str, np.ndarray]:
    """Each varying at the corners (K, 3) of the kept triangles, (K, 3, ...) as np.take gives it: the
    float32 ones compiled, any other type by np.take."""
    out = {}
    for name, a in varyings.items():
        if a.dtype != F32 or not len(corners):
            out[name] = np.take(a, corners, axis=0)
            continue
        out[name] = np.empty((len(corners), 3) + a.shape[1:], F32)
        _gather_rows(corners, np.ascontiguousarray(a).reshape(len(a), -1), out[name].reshape(3 * len(corners), -1))
    return out


def window_primitives(clipped: ClipPrimitives, viewport: tuple[int, int, int, int],
                      depth_range: tuple[float, float], after_geometry_shader: bool = False) -> WindowPrimitives:
    """Bit for bit the NumPy stages' divide then viewport transform of ``clipped`` (any primitive kind), in
    one pass over the corners: for the chains whose primitives are not all filled triangles, or that run a
    geometry shader."""
    scale, translate = scale_and_translate(viewport, depth_range)
    pos = np.ascontiguousarray(clipped.pos_clip, F32)
    t, k = pos.shape[:2]
    made = (np.ones((t, k), np.bool_) if after_geometry_shader else np.zeros((t, k), np.bool_)
            if clipped.clipper_made is None else np.ascontiguousarray(clipped.clipper_made))
    inv_w, window, fixed = np.empty(t * k, F32), np.empty((t * k, 3), F32), np.empty((t * k, 2), np.int64)
    _corners(pos.reshape(-1), made.reshape(-1), scale, translate, inv_w, window.reshape(-1), fixed.reshape(-1))
    return WindowPrimitives(window.reshape(t, k, 3), inv_w.reshape(t, k), np.ones(t, dtype=bool), clipped.varyings,
                            clipped.provoking, clipped.primitive_id)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _corners(pos, made, scale, translate, inv_w, window, fixed):  # pragma: no cover - compiled
    for i in range(made.shape[0]):
        window_and_grid(pos, i, scale, translate, made[i], inv_w, window, fixed)


def _window_and_cull(clipped: ClipPrimitives, scale: np.ndarray, translate: np.ndarray, mode: int,
                     ccw: bool) -> WindowPrimitives:
    """The clipper's triangles through the divide, the viewport and culling (the NumPy stages' bits)."""
    pos = np.ascontiguousarray(clipped.pos_clip, F32)
    t = len(pos)
    made = clipped.clipper_made              # the clipper's own record: it always says which vertices it made
    inv_w, window, fixed = np.empty(3 * t, F32), np.empty((3 * t, 3), F32), np.empty((3 * t, 2), np.int64)
    status = np.empty(t, np.int8)
    _fan(pos, np.ascontiguousarray(made), scale, translate, mode, ccw, inv_w, window, fixed, status)
    keep = status >= FRONT
    return WindowPrimitives(window.reshape(t, 3, 3)[keep], inv_w.reshape(t, 3)[keep], status[keep] == FRONT,
                            {k: a[keep] for k, a in clipped.varyings.items()},
                            {k: a[keep] for k, a in clipped.provoking.items()},
                            clipped.primitive_id[keep], clipped.primitive_id[~keep], fixed.reshape(t, 3, 2)[keep])


def _in_draw_order(parts: list[WindowPrimitives]) -> WindowPrimitives:
    """The triangles no plane cut and the clipper's, merged by primitive id (a primitive's fan triangles
    in their order), as the NumPy clipper orders its record; the culled ids likewise."""
    order = np.argsort(np.concatenate([p.primitive_id for p in parts]), kind="stable")
    culled = np.concatenate([p.culled for p in parts])

    def merged(arrays: list[np.ndarray]) -> np.ndarray:
        return np.concatenate(arrays)[order]

    return WindowPrimitives(merged([p.pos_window for p in parts]), merged([p.inv_w for p in parts]),
                            merged([p.front_facing for p in parts]),
                            {k: merged([p.varyings[k] for p in parts]) for k in parts[0].varyings},
                            {k: merged([p.provoking[k] for p in parts]) for k in parts[0].provoking},
                            merged([p.primitive_id for p in parts]),
                            culled[np.argsort(culled, kind="stable")],
                            merged([p.pos_fixed for p in parts]))   # type: ignore[misc]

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
  gets them: a triangle wound counter-clockwise (y up) arrives as (v1, v0, v2),
  or under the first provoking-vertex convention as (v0, v2, v1) (:func:`setup_order`);
- the planes are measured from the pixel grid's origin, with a0 moved there
  from vertex 0 (``a0 = a_0 - (dadx (x0 - 0.5) + dady (y0 - 0.5))``);
- each fragment evaluates fma(dady, Y, fma(dadx, X, a0)) (lp_bld_interp.c),
  and a perspective-correct varying is that times 1 / (1/w plane).

Points and lines reach here as the triangles covering them, with the
planes their setup made (``pipeline.gl.stages.setup``): constant ones for a
point, along the line for a line.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import replace
from typing import NamedTuple

import numpy as np

from pipeline.gl.stages.raster import snap
from pipeline.gl.stages.records import Coverage, Fragments, WindowPrimitives
from pipeline.simd.float32 import fma

F32 = np.float32


class Column(NamedTuple):
    """Where one varying sits in the value table, and how it comes back out."""

    name: str
    start: int
    width: int
    perspective: bool
    shape: tuple[int, ...]
    dtype: np.dtype


def counter_clockwise(tris: WindowPrimitives) -> np.ndarray:
    """(T,) bool: wound counter-clockwise (y up) on the rasteriser's grid, which llvmpipe's setup turns over
    (:func:`setup_order`)."""
    fixed = tris.pos_fixed
    if fixed is None:
        fixed = np.stack([snap(tris.pos_window[..., 0]), snap(tris.pos_window[..., 1])], axis=-1)
    x, y = fixed[..., 0], fixed[..., 1]
    return (x[:, 1] - x[:, 0]) * (y[:, 2] - y[:, 0]) - (x[:, 2] - x[:, 0]) * (y[:, 1] - y[:, 0]) > 0


def planes(x: np.ndarray, y: np.ndarray, values: np.ndarray, pixel_offset: float = 0.5) -> np.ndarray:
    """Plane coefficients (3, P, T) = (a0, dadx, dady) of per-vertex ``values`` (3, P, T), in float32.

    ``x`` and ``y`` (3, T) are window positions; vertices are in setup order along
    the first axis. The planes are over the integer pixel index, as
    :func:`interpolate` evaluates them; with ``pixel_offset`` 0 (multisampling,
    as llvmpipe sets up then) over window coordinates from the pixel corner.
    """
    x, y, v = (a.astype(F32, copy=False) for a in (x, y, values))
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):   # zero-area: never sampled
        dx01, dy01 = x[0] - x[1], y[0] - y[1]
        dx20, dy20 = x[2] - x[0], y[2] - y[0]
        ooa = F32(1) / (dx01 * dy20 - dy01 * dx20)
        dx20, dy20, dx01, dy01 = dx20 * ooa, dy20 * ooa, dx01 * ooa, dy01 * ooa
        da01, da20 = v[0] - v[1], v[2] - v[0]
        coef = np.empty(v.shape, F32)
        coef[1] = da01 * dy20 - da20 * dy01
        coef[2] = da20 * dx01 - da01 * dx20
        off = F32(pixel_offset)
        coef[0] = v[0] - (coef[1] * (x[0] - off) + coef[2] * (y[0] - off))
    return coef


def vertex_values(tris: WindowPrimitives, interpolation: Mapping[str, str]) -> tuple[np.ndarray, list[Column]]:
    """Every value to interpolate, as one table (k vertices, P columns, T primitives) in float32.

    Component-major, so that NumPy's inner loops run along primitives and
    fragments: z, 1/w, then each varying's components (times 1/w where
    perspective-correct). The layout says where each varying's columns are.
    """
    n, k = tris.inv_w.shape
    inv_w = tris.inv_w.T.astype(F32)
    columns = [tris.pos_window[:, :, 2].T[:, None], inv_w[:, None]]
    layout = value_layout(tris, interpolation)
    for c in layout:
        flat = tris.varyings[c.name].reshape(n, k, c.width).astype(F32, copy=False).transpose(1, 2, 0)
        columns.append(flat * inv_w[:, None] if c.perspective else flat)
    return np.concatenate(columns, axis=1), layout


def value_layout(tris: WindowPrimitives, interpolation: Mapping[str, str]) -> list[Column]:
    """Where each varying's columns sit in the value table: after z and 1/w, in the record's order."""
    layout = []
    offset = 2
    for name, per_vertex in tris.varyings.items():
        width = int(np.prod(per_vertex.shape[2:], dtype=np.int64))
        perspective = interpolation.get(name, "smooth") != "noperspective"
        layout.append(Column(name, offset, width, perspective, per_vertex.shape[2:], per_vertex.dtype))
        offset += width
    return layout


def setup_order(tris: WindowPrimitives, provoking_vertex: str = "last") -> np.ndarray:
    """(3, T) which corner of each triangle is setup's v0, v1 and v2, as llvmpipe orders them (lp_setup_tri.c): one
    wound counter-clockwise (y up) is turned over, as (v1, v0, v2), or under the first provoking-vertex convention
    as (v0, v2, v1); the others stay (v0, v1, v2). The order decides how the planes round."""
    ccw = counter_clockwise(tris)
    if provoking_vertex == "first":
        return np.stack([np.zeros_like(ccw, np.intp), np.where(ccw, 2, 1), np.where(ccw, 1, 2)])
    return np.stack([np.where(ccw, 1, 0), np.where(ccw, 0, 1), np.full(len(ccw), 2, np.intp)])


def triangle_planes(tris: WindowPrimitives, table: np.ndarray, pixel_offset: float = 0.5,
                    provoking_vertex: str = "last") -> np.ndarray:
    """(3, P, T) planes of the per-vertex ``table`` over each triangle, set up in llvmpipe's vertex order
    (:func:`setup_order`)."""
    order = setup_order(tris, provoking_vertex)
    x = np.take_along_axis(tris.pos_window[:, :, 0].T, order, 0)
    y = np.take_along_axis(tris.pos_window[:, :, 1].T, order, 0)
    return planes(x, y, np.take_along_axis(table, order[:, None, :], 0), pixel_offset)


def evaluate(coef: np.ndarray, px: np.ndarray, py: np.ndarray) -> np.ndarray:
    """fma(dady, Y, fma(dadx, X, a0)) of planes ``coef`` (3, P, F or 1) at pixels (px, py) (F,): (P, F) float32.

    Each fma is the float64 product and sum rounded once to float32 (:func:`pipeline.simd.float32.fma`),
    a value column at a time through one float64 row, so that no (P, F) float64 array is made.
    """
    out = np.empty((coef.shape[1], len(px)), F32)
    row = np.empty(len(px), np.float64)
    for p in range(coef.shape[1]):
        np.multiply(coef[1, p], px, out=row, dtype=np.float64)
        np.add(row, coef[0, p], out=out[p], dtype=np.float64, casting="unsafe")
        np.multiply(coef[2, p], py, out=row, dtype=np.float64)
        np.add(row, out[p], out=out[p], dtype=np.float64, casting="unsafe")
    return out


def with_planes(tris: WindowPrimitives, interpolation: Mapping[str, str], pixel_offset: float = 0.5,
                provoking_vertex: str = "last") -> WindowPrimitives:
    """``tris`` with their planes set up (``planes``, from ``pixel_offset``, under the ``provoking_vertex``
    convention), unless a point's or line's setup gave them. Each is its own triangle's, so the planes of a
    piece of ``tris`` are that piece of theirs, to the bit: a draw sets up each chunk's triangles as it
    interpolates them."""
    if tris.planes is not None:
        return tris
    return replace(tris, planes=triangle_planes(tris, vertex_values(tris, interpolation)[0], pixel_offset,
                                                provoking_vertex))


class PlaneValues(NamedTuple):
    """What the planes give at each fragment: window z (or None), 1/w, and each varying, shaped (F, ...)."""

    z: np.ndarray | None
    oow: np.ndarray
    w: np.ndarray
    varyings: dict[str, np.ndarray]


def plane_values(tri_planes: np.ndarray, t: np.ndarray, x: np.ndarray, y: np.ndarray, layout: list[Column],
                 depth: bool) -> PlaneValues:
    """The planes ``tri_planes`` (3, P, T) of triangle ``t`` (F,) of each fragment, evaluated at its pixel
    (x, y): z (row 0, unless ``depth`` is False), 1/w (row 1), and the varyings of ``layout``, perspective-
    correct ones times w = 1 / (1/w). (:mod:`pipeline.gl.compiled.interpolate` is its compiled twin.)"""
    one_triangle = len(t) > 0 and t[0] == t[-1]      # the fragments of a band of one big triangle (t is sorted)
    coef = tri_planes[:, :, t[:1]] if one_triangle else np.take(tri_planes, t, axis=2)   # (3, P, F or 1)
    first = 0 if depth else 1                                   # row 0 of the planes is z
    values = evaluate(coef[:, first:], x.astype(np.float64), y.astype(np.float64))       # (P, F)
    z = values[0] if depth else None
    oow = values[1 - first]
    with np.errstate(divide="ignore"):
        w = F32(1) / oow
    varyings = {}
    for c in layout:
        v = values[c.start - first:c.start - first + c.width]
        if c.perspective:
            with np.errstate(invalid="ignore", over="ignore"):
                v *= w                                   # in the table: each column is read once
        varyings[c.name] = np.ascontiguousarray(v.T).reshape((len(t),) + c.shape).astype(c.dtype, copy=False)
    return PlaneValues(z, oow, w, varyings)


def interpolate(coverage: Coverage, tris: WindowPrimitives, interpolation: Mapping[str, str],
                depth: bool = True, evaluator: Callable[..., PlaneValues] = plane_values,
                multisample: bool = False, provoking_vertex: str = "last") -> Fragments:
    """Fragments of ``coverage`` with every varying interpolated as its qualifier says, and their window
    z unless ``depth`` is False (a draw with nothing to read it: its ``Fragments.depth`` is None).

    The planes are the triangles' own, or those a line's setup gave (``tris.planes``); ``evaluator``
    (:func:`plane_values`, or its compiled twin, as the draw's chain chose) evaluates them.
    ``multisample``: into a multisampled framebuffer, where llvmpipe sets the planes up from the pixel
    corner and evaluates them at the centre, X + 0.5 (lp_bld_interp.c), which rounds differently.
    ``provoking_vertex``: the draw's convention, which orders setup's vertices (:func:`setup_order`).
    """
    t = coverage.triangle
    offset = 0.0 if multisample else 0.5
    tri_planes = with_planes(tris, interpolation, offset, provoking_vertex).planes
    layout = value_layout(tris, interpolation)
    px, py = (coverage.x + 0.5, coverage.y + 0.5) if multisample else (coverage.x, coverage.y)
    z, oow, w, varyings = evaluator(tri_planes, t, px, py, layout, depth)
    if z is not None and tris.depth_offset is not None:          # polygon offset, after the z plane
        z = z + tris.depth_offset[t]
    for name, provoking in tris.provoking.items():
        varyings[name] = provoking[t]
    point_coord = None
    if tris.point_coord is not None:
        px, py = coverage.x.astype(np.float64), coverage.y.astype(np.float64)
        coef = np.take(tris.point_coord, t, axis=0)                                          # (F, 2, 3)
        plane = fma(coef[..., 2], py[:, None], fma(coef[..., 1], px[:, None], coef[..., 0]))
        with np.errstate(invalid="ignore", over="ignore"):
            point_coord = plane * w[:, None]
    if len(t) > 0 and t[0] == t[-1]:                 # one triangle's fragments: filled, not gathered
        front_facing = np.full(len(t), tris.front_facing[t[0]])
        primitive_id = np.full(len(t), tris.primitive_id[t[0]])
    else:
        front_facing, primitive_id = tris.front_facing[t], tris.primitive_id[t]
    return Fragments(coverage.x, coverage.y, z, oow, front_facing, primitive_id, varyings, point_coord)

"""Polygon offset: stage 8b for filled triangles (GL_POLYGON_OFFSET_FILL), a depth offset per triangle added
to its fragments' z; and stage 7a for triangles drawn as lines or points (GL_POLYGON_OFFSET_LINE, _POINT),
the offset added to their vertices' z before polygon mode takes their edges or corners.

GL 4.6, 14.6.5: o = m * factor + r * units, where m = max(abs(dz/dx), abs(dz/dy))
is the triangle's depth slope in window space and r the depth buffer's
minimum resolvable difference. llvmpipe (lp_state_setup.c, lp_do_offset_tri)
computes it per triangle in float32 from the window coordinates and adds it
to the interpolated z before the depth range clamp. r is twice Mesa's
util_get_depth_format_mrd, 2 / (2^bits - 1), for an unsigned normalised
depth buffer (llvmpipe scales units by 2 mrd; measured: one unit moves a
depth24 or depth16 value by two steps), and for a float one 2^(e - 23), e
the exponent of the largest abs(z) of the triangle's vertices (at least 0).

In polygon mode line or point, llvmpipe runs Mesa's draw module's offset
stage (draw_pipe_offset.c) after clipping and culling, before the unfilled
stage: the slope from the triangle's vertices in their own order, e = v0 - v2,
f = v1 - v2, det = ex fy - ey fx, dz/dx = (ey fz - ez fy) / det, dz/dy =
(ez fx - ex fz) / det, in float32; r * units with r as for filled triangles
(units * 2 / (2^bits - 1) in double for unorm depth, measured here too;
2^(e - 23) for float depth, e the exponent of the largest z); and the offset
added to each vertex's z, clamped to [0, 1].
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from pipeline.gl.stages.interpolate import setup_order
from pipeline.gl.stages.records import WindowPrimitives

F32 = np.float32


def depth_slope(tris: WindowPrimitives, provoking_vertex: str = "last") -> np.ndarray:
    """(T,) float32 max(abs(dz/dx), abs(dz/dy)) of each triangle's plane, in llvmpipe's arithmetic: its vertices
    in setup's order (:func:`~pipeline.gl.stages.interpolate.setup_order`), d01 = v0 - v1, d20 = v2 - v0, and
    dz/dx = (z20 y01 - y20 z01) / (x01 y20 - y01 x20), dz/dy = (x20 z01 - z20 x01) / (the same)."""
    p = tris.pos_window.astype(F32, copy=False)
    v0, v1, v2 = np.take_along_axis(p, setup_order(tris, provoking_vertex).T[:, :, None], 1).transpose(1, 0, 2)
    d01, d20 = v0 - v1, v2 - v0
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        ooa = F32(1) / (d01[:, 0] * d20[:, 1] - d01[:, 1] * d20[:, 0])
        dzdx = np.abs((d20[:, 2] * d01[:, 1] - d20[:, 1] * d01[:, 2]) * ooa)
        dzdy = np.abs((d20[:, 0] * d01[:, 2] - d20[:, 2] * d01[:, 0]) * ooa)
    return np.where((dzdx > dzdy) | np.isnan(dzdx), dzdx, dzdy).astype(F32)   # llvmpipe's unordered >


def units_offset(pos_window: np.ndarray, units: float, unorm_bits: int) -> np.ndarray:
    """(T,) float32 r * units of each triangle for a depth buffer of ``unorm_bits`` (0: float32)."""
    if unorm_bits:
        return np.full(len(pos_window), F32(units * 2.0 / ((1 << unorm_bits) - 1)))
    biggest = np.abs(pos_window[..., 2].astype(F32)).max(axis=1)
    exponent = (biggest.view(np.int32) & np.int32(0x7F800000)) - np.int32(23 << 23)
    return np.maximum(exponent, 0).view(F32) * F32(units)


def polygon_offset(tris: WindowPrimitives, factor: float, units: float, unorm_bits: int,
                   provoking_vertex: str = "last") -> WindowPrimitives:
    """The triangles with their ``depth_offset`` set (GL's o, see the module docstring), their slope from
    setup's vertex order under the ``provoking_vertex`` convention."""
    if len(tris.primitive_id) == 0:
        return tris
    offset = depth_slope(tris, provoking_vertex) * F32(factor) + units_offset(tris.pos_window, units, unorm_bits)
    return replace(tris, depth_offset=offset.astype(F32))




def offset_vertices(tris: WindowPrimitives, factor: float, units: float, unorm_bits: int) -> WindowPrimitives:
    """The triangles with their vertices' z moved by GL's o as the draw module's offset stage computes it (see
    the module docstring), each clamped to [0, 1]: for triangles drawn as lines or points."""
    if len(tris.primitive_id) == 0:
        return tris
    p = tris.pos_window.astype(F32)            # a copy: the records before stay as they were
    e, f = p[:, 0] - p[:, 2], p[:, 1] - p[:, 2]
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        inv_det = F32(1) / (e[:, 0] * f[:, 1] - e[:, 1] * f[:, 0])
        dzdx = np.abs((e[:, 1] * f[:, 2] - e[:, 2] * f[:, 1]) * inv_det)
        dzdy = np.abs((e[:, 2] * f[:, 0] - e[:, 0] * f[:, 2]) * inv_det)
        mult = np.fmax(dzdx, dzdy) * F32(factor)
        if unorm_bits:
            offset = F32(units * 2.0 / ((1 << unorm_bits) - 1)) + mult
        else:
            biggest = p[..., 2].max(axis=1)
            exponent = (biggest.view(np.int32) & np.int32(0x7F800000)) - np.int32(23 << 23)
            offset = np.maximum(exponent, 0).view(F32) * F32(units) + mult
        p[..., 2] = np.clip(p[..., 2] + offset[:, None].astype(F32), F32(0), F32(1))
    return replace(tris, pos_window=p)

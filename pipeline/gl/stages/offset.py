"""Stage 8b, polygon offset (GL_POLYGON_OFFSET_FILL): a depth offset per triangle, added to its fragments' z.

GL 4.6, 14.6.5: o = m * factor + r * units, where m = max(|dz/dx|, |dz/dy|)
is the triangle's depth slope in window space and r the depth buffer's
minimum resolvable difference. llvmpipe (lp_state_setup.c, lp_do_offset_tri)
computes it per triangle in float32 from the window coordinates and adds it
to the interpolated z before the depth range clamp; r is, as Mesa's
util_get_depth_format_mrd gives it, 1 / (2^bits - 1) for an unsigned
normalised depth buffer, and for a float one 2^(e - 23), e the exponent of
the largest |z| of the triangle's vertices (at least 0 as an exponent).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from pipeline.gl.stages.records import WindowPrimitives

F32 = np.float32


def depth_slope(pos_window: np.ndarray) -> np.ndarray:
    """(T,) float32 max(|dz/dx|, |dz/dy|) of each triangle's plane through its three window positions."""
    p = pos_window.astype(F32, copy=False)
    e = p[:, 0] - p[:, 2]                       # (T, 3) x, y, z of v0 - v2
    f = p[:, 1] - p[:, 2]
    det = e[:, 0] * f[:, 1] - e[:, 1] * f[:, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        inv_det = F32(1) / det
        dzdx = np.abs((e[:, 2] * f[:, 1] - e[:, 1] * f[:, 2]) * inv_det)
        dzdy = np.abs((e[:, 0] * f[:, 2] - e[:, 2] * f[:, 0]) * inv_det)
    return np.where(np.isfinite(dzdx) & np.isfinite(dzdy), np.maximum(dzdx, dzdy), F32(0)).astype(F32)


def minimum_resolvable_difference(pos_window: np.ndarray, unorm_bits: int) -> np.ndarray:
    """(T,) float32 r of each triangle for a depth buffer of ``unorm_bits`` (0: float32)."""
    if unorm_bits:
        return np.full(len(pos_window), F32(1.0 / ((1 << unorm_bits) - 1)))
    biggest = np.abs(pos_window[..., 2].astype(F32)).max(axis=1)
    exponent = (biggest.view(np.int32) & np.int32(0x7F800000)) - np.int32(23 << 23)
    return np.maximum(exponent, 0).view(F32)


def polygon_offset(tris: WindowPrimitives, factor: float, units: float, unorm_bits: int) -> WindowPrimitives:
    """The triangles with their ``depth_offset`` set (GL's o, see the module docstring)."""
    if len(tris.primitive_id) == 0:
        return tris
    slope = depth_slope(tris.pos_window)
    offset = slope * F32(factor) + minimum_resolvable_difference(tris.pos_window, unorm_bits) * F32(units)
    return replace(tris, depth_offset=offset.astype(F32))

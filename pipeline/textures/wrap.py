"""Texel addresses along one axis: a coordinate to texel indices and weights under a wrap mode.

Two sets of rules, as llvmpipe has two sampling paths (GL 4.6, 8.14.2
allows both: they differ only in rounding):

- :func:`float_axis`, the float path (``lp_bld_sample_soa.c``):
  u = s * size in float32, floor and fraction for linear filtering;
- :func:`fixed_nearest` and :func:`fixed_linear`, the 8-bit path (``lp_bld_sample_aos.c``) that 8-bit
  normalised formats take under repeat and clamp_to_edge: s * size on a
  1/256 grid (rounded half to even), an 8-bit weight.

Power-of-two sizes repeat by masking; others through fract(s), as
llvmpipe does (``npot`` is decided by the texture's base size). Offsets
(textureOffset) are in texels, added after scaling, except where the
coordinate is wrapped in normalised space (repeat of other sizes,
mirrored repeat), where they are added as offset / size first.
"""

from __future__ import annotations

import numpy as np

F32 = np.float32
# fract() kept below 1 (gallivm's lp_build_fract_safe).
_BELOW_ONE = F32(0.99999994)

Corner = tuple[np.ndarray, np.ndarray | None]      # (index in [0, size), outside -> border colour, or None)


def _itrunc(x: np.ndarray) -> np.ndarray:
    return np.trunc(x).astype(np.int64)


def _normalised(s: np.ndarray, offset: np.ndarray | None, size_f: np.ndarray) -> np.ndarray:
    return s if offset is None else (s + (offset.astype(F32) / size_f).astype(F32)).astype(F32)


def _fract(x: np.ndarray) -> np.ndarray:
    return (x - np.floor(x)).astype(F32)


def _mirror(s: np.ndarray, offset: np.ndarray | None, size_f: np.ndarray) -> np.ndarray:
    """|2 (c - round(c))| with c = s / 2: s folded into [0, 1] every other period."""
    c = (_normalised(s, offset, size_f) * F32(0.5)).astype(F32)
    return np.abs(F32(2) * (c - np.rint(c))).astype(F32)


def in_texels(s: np.ndarray, size_f: np.ndarray, unnormalised: bool) -> np.ndarray:
    """u = s * size in float32; a rectangle texture's coordinates already are (``unnormalised``)."""
    return s if unnormalised else (s * size_f).astype(F32)


def float_axis(s: np.ndarray, size: np.ndarray, mode: str, linear: bool, offset: np.ndarray | None,
               npot: bool, unnormalised: bool = False) -> tuple[list[Corner], np.ndarray | None]:
    """Texel indices along one axis (one for nearest, two for linear) and the linear weight."""
    size_f = size.astype(F32)
    last = size - 1
    if not linear:
        if mode == "repeat" and not npot:
            i = np.floor(in_texels(s, size_f, unnormalised)).astype(np.int64)
            return [((i if offset is None else i + offset) & last, None)], None
        if mode == "repeat":
            f = np.minimum(_fract(_normalised(s, offset, size_f)), _BELOW_ONE)
            return [(_itrunc((f * size_f).astype(F32)), None)], None
        if mode == "clamp_to_edge":
            u = in_texels(s, size_f, unnormalised)
            if offset is not None:
                u = (u + offset.astype(F32)).astype(F32)
            return [(np.clip(_itrunc(u), 0, last), None)], None
        if mode == "clamp_to_border":
            i = np.floor(in_texels(s, size_f, unnormalised)).astype(np.int64)
            i = i if offset is None else i + offset
            outside = (i < 0) | (i > last)
            return [(np.clip(i, 0, last), outside)], None
        m = _mirror(s, offset, size_f)
        return [(np.minimum(_itrunc((m * size_f).astype(F32)), last), None)], None
    if mode == "repeat" and not npot:
        u = (in_texels(s, size_f, unnormalised) - F32(0.5)).astype(F32)
        if offset is not None:
            u = (u + offset.astype(F32)).astype(F32)
        i0 = np.floor(u).astype(np.int64)
        return [(i0 & last, None), ((i0 + 1) & last, None)], _fract(u)
    if mode == "repeat":
        u = ((_fract(_normalised(s, offset, size_f)) * size_f).astype(F32) - F32(0.5)).astype(F32)
        i0 = np.floor(u).astype(np.int64)
        i0 = np.where(u < 0, last, i0)
        return [(i0, None), (np.where(i0 == last, 0, i0 + 1), None)], _fract(u)
    if mode == "clamp_to_edge":
        u = in_texels(s, size_f, unnormalised)
        if offset is not None:
            u = (u + offset.astype(F32)).astype(F32)
        u = np.maximum((np.minimum(u, size_f) - F32(0.5)).astype(F32), F32(0))
        i0 = np.floor(u).astype(np.int64)
        return [(i0, None), (np.minimum(i0 + 1, last), None)], _fract(u)
    if mode == "clamp_to_border":
        u = in_texels(s, size_f, unnormalised)
        if offset is not None:
            u = (u + offset.astype(F32)).astype(F32)
        u = (u - F32(0.5)).astype(F32)
        i0 = np.floor(u).astype(np.int64)
        corners = []
        for i in (i0, i0 + 1):
            outside = (i < 0) | (i > last)
            corners.append((np.clip(i, 0, last), outside))
        return corners, _fract(u)
    m = _mirror(s, offset, size_f)                     # mirrored_repeat: s folded into [0, 1] first
    u = ((m * size_f).astype(F32) - F32(0.5)).astype(F32)
    i0 = np.floor(u).astype(np.int64)
    return [(np.maximum(i0, 0), None), (np.minimum(i0 + 1, last), None)], _fract(u)


def fixed_nearest(s: np.ndarray, size: np.ndarray, mode: str, offset: np.ndarray | None, npot: bool,
                  unnormalised: bool = False) -> np.ndarray:
    """The 8-bit path's texel index under nearest filtering; ``mode`` is repeat or clamp_to_edge."""
    size_f = size.astype(F32)
    last = size - 1
    if mode == "repeat" and npot:
        f = np.minimum(_fract(_normalised(s, offset, size_f)), _BELOW_ONE)
        return _itrunc((f * size_f).astype(F32))
    i = np.floor(in_texels(s, size_f, unnormalised)).astype(np.int64)
    i = i if offset is None else i + offset
    return (i & last) if mode == "repeat" else np.clip(i, 0, last)


def fixed_linear(s: np.ndarray, size: np.ndarray, mode: str, offset: np.ndarray | None,
                 npot: bool, unnormalised: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """The 8-bit path's linear pair along one axis: (first texel i0, 8-bit weight 0-255 of the second).

    The second texel is :func:`fixed_next` of the first. Where clamp_to_edge
    puts both texels of the pair on the edge below 0 (i0 = -1), i0 is 0 and the
    weight 0, which is the same value.
    """
    size_f = size.astype(F32)
    last = size - 1
    if mode == "repeat" and npot:
        s = _fract(_normalised(s, offset, size_f))
        offset = None
    scaled = s * (F32(256) if unnormalised else size_f * F32(256))
    u = np.rint(scaled, out=scaled).astype(np.int32)          # 32-bit lanes, as llvmpipe's
    u -= 128
    weight = u & 255
    i0 = u
    i0 >>= 8
    if offset is not None:
        i0 += offset.astype(np.int32)
    if mode == "repeat" and npot:
        return np.minimum(np.where(i0 < 0, last, i0), last), weight
    if mode == "repeat":
        i0 &= last
        return i0, weight
    below = i0 < 0
    weight[below] = 0
    return np.clip(i0, 0, last, out=i0), weight


def fixed_next(i0: np.ndarray, size: np.ndarray, mode: str) -> np.ndarray:
    """The second texel of a linear pair whose first is i0 (in [0, size)): wrapped around, or the edge."""
    return np.where(i0 == size - 1, 0, i0 + 1) if mode == "repeat" else np.minimum(i0 + 1, size - 1)

"""texture(sampler2D, vec2) with implicit LOD on 8-bit textures, natively: the most common lookup.

A Numba twin of :func:`pipeline.textures.sampling.sample` for one case: a
2D texture of an 8-bit normalised format (llvmpipe's 8-bit path: r8 ...
rgba8) under repeat or clamp_to_edge, every filter and mipmap mode, read by
``texture()`` without bias, offset or reference in 2x2 quads. Step for step
the NumPy code's arithmetic in the same order and widths, one quad at a
time: the quad's derivatives (TR - TL, BL - TL), rho squared scaled by the
base level's size, the level selection of ``lod.select`` (its three paths,
gallivm's fast log2 and the state's bias and clamps), then per fragment
the 8-bit texel addresses of ``wrap.fixed_nearest`` / ``fixed_linear`` and
llvmpipe's 8-bit lerps, and the mip blend with the weight on a 1/256 grid.

Lanes the NumPy code would meet with NaN, infinite or huge coordinates
(where float to integer conversions leave the defined range) are not
computed here: the call returns a status and the NumPy sampler answers the
whole lookup instead, so the bits are the executor's everywhere.
"""

from __future__ import annotations

import numba
import numpy as np

from pipeline.glsl.compiled.runtime import f2u, u2f
from pipeline.textures import lod
from pipeline.textures.sampling import Request, swizzled, tables
from pipeline.textures.texture import Texture

F32 = np.float32
_WRAPS = {"repeat": 0, "clamp_to_edge": 1}


def handles(tex: Texture, lanes: int) -> bool:
    """Whether :func:`sample` computes this texture's implicit lookups (the NumPy sampler does the rest)."""
    return (tex.target == "2d" and tex.fmt.fits_8unorm and tex.incomplete() is None and lanes % 4 == 0
            and all(w in _WRAPS for w in tex.wrap[:2]))


def sample(tex: Texture, coords: np.ndarray) -> np.ndarray | None:
    """(L, 4) float32: ``sampling.sample`` of an implicit-LOD lookup at ``coords`` (L, 2) in quads, for a
    texture :func:`handles`; None where some lane needs the NumPy sampler."""
    table = tables(tex)
    state = lod.SamplerState.of(tex)
    base = tex.size(tex.base_level)
    level0 = tex.size(0)
    if state.min_lod == state.max_lod:
        path = 0
    elif not state.bias and not state.apply_min and not state.apply_max and state.mip_filter != "linear":
        path = 1
    else:
        path = 2
    floats = np.array([base[0], base[1], state.min_lod, state.max_lod, state.bias,
                       # |s| and |t| below which s * size * 256 fits int32 at every level
                       F32(2.0**30 / (256 * max(level0)))], F32)
    flags = np.array([path, bool(state.bias), state.apply_min, state.apply_max,
                      ("none", "nearest", "linear").index(state.mip_filter),
                      tex.mag_filter == "linear", tex.min_filter.split("_")[0] == "linear",
                      _WRAPS[tex.wrap[0]], _WRAPS[tex.wrap[1]],
                      bool(level0[0] & (level0[0] - 1)), bool(level0[1] & (level0[1] - 1)),
                      tex.base_level, tex.top_level], np.int64)
    coords = np.ascontiguousarray(coords, F32)
    out = np.empty((len(coords), 4), F32)
    texels = table.fixed
    if _sample(coords, texels, table.width.astype(np.int64), table.height.astype(np.int64),
               table.start.astype(np.int64), floats, flags, out):
        return None
    return swizzled(tex, out)


def numpy_sample(tex: Texture, coords: np.ndarray) -> np.ndarray:
    """The same lookup by the executor's sampler (the reference this twin is tested against)."""
    from pipeline.textures.sampling import sample as reference

    return reference(tex, Request(coords), len(coords), True, 2, False, False)


# --- the kernel ---------------------------------------------------------------------------------

@numba.njit(cache=True, nogil=True, inline="always")
def _floor(x):  # pragma: no cover - compiled
    """floor(x) as an int64, for a float32 well inside int64's range: a truncating conversion and a step
    down below zero (no call to the C library in the loop)."""
    i = np.int64(x)
    return i - 1 if F32(i) > x else i


@numba.njit(cache=True, nogil=True, inline="always")
def _rint(x):  # pragma: no cover - compiled
    """np.rint(x) (halves to even) as an int64, for |x| < 2^31: the float64 sum with 1.5 * 2^52 rounds x to
    an integer as the FPU rounds, exactly (a float32 is exact in float64)."""
    return np.int64((np.float64(x) + 6755399441055744.0) - 6755399441055744.0)


@numba.njit(cache=True, nogil=True, inline="always")
def _fract(x):  # pragma: no cover - compiled
    return F32(x - F32(_floor(x)))


@numba.njit(cache=True, nogil=True, inline="always")
def _nearest(s, size, mode, npot):  # pragma: no cover - compiled
    """wrap.fixed_nearest."""
    size_f = F32(size)
    last = size - 1
    if mode == 0 and npot:
        f = _fract(s)
        if f > F32(0.99999994):
            f = F32(0.99999994)
        return np.int64(F32(f * size_f))                 # truncated: f * size is not negative
    i = _floor(F32(s * size_f))
    if mode == 0:
        return i & last
    return min(max(i, 0), last)


@numba.njit(cache=True, nogil=True, inline="always")
def _linear(s, size, mode, npot):  # pragma: no cover - compiled
    """wrap.fixed_linear and fixed_next: (i0, i1, weight 0-255)."""
    size_f = F32(size)
    last = size - 1
    if mode == 0 and npot:
        s = _fract(s)
    u = _rint(F32(s * F32(size_f * F32(256)))) - 128
    weight = u & 255
    i0 = u >> 8
    if mode == 0:
        if npot:
            i0 = min(last if i0 < 0 else i0, last)
        else:
            i0 = i0 & last
        return i0, (0 if i0 == last else i0 + 1), weight
    if i0 < 0:
        weight = 0
    i0 = min(max(i0, 0), last)
    return i0, min(i0 + 1, last), weight


@numba.njit(cache=True, nogil=True, inline="always")
def _lerp8(w, a, b):  # pragma: no cover - compiled
    """sampling.lerp8 on one packed texel (four 16-bit lanes): floor((a (256 - w) + b w + 128) / 256) in each
    lane; at most 65408 before the shift, so no lane carries into the next."""
    x = a * np.uint64(256 - w) + b * np.uint64(w) + np.uint64(0x0080_0080_0080_0080)
    return (x >> np.uint64(8)) & np.uint64(0x00FF_00FF_00FF_00FF)


@numba.njit(cache=True, nogil=True, inline="always")
def _levels(r, path, mip, has_bias, apply_min, apply_max, first, last, min_lod, max_lod,
            bias):  # pragma: no cover - compiled
    """lod.select for one quad's rho squared: (minified, level, second level, weight of the second). Scalars
    only: arrays passed to a helper cost Numba reference counts per call."""
    if path == 1:                                   # straight from the exponent
        bits = np.int64(f2u(r))
        ipart = ((((bits >> 23) & 0xFF) - 127) + 1) >> 1
        level = min(max(first + ipart, first), last) if mip == 1 else first
        return r > F32(1), level, level, F32(0)
    if path == 0:
        x = min_lod
    else:                                           # 0.5 * fast_log2(rho^2), then the biases and clamps
        bits = np.int64(f2u(r))
        exponent = ((bits >> 23) & 0xFF) - 127
        mantissa = u2f(np.uint32((bits & 0x007FFFFF) | 0x3F800000))
        x = F32(F32(0.5) * F32(F32(exponent - 1) + mantissa))
        if has_bias:
            x = F32(x + bias)
        if apply_max and not x <= max_lod:
            x = max_lod
        if apply_min and not x >= min_lod:
            x = min_lod
    minified = x > F32(0)
    if mip == 0:
        return minified, first, first, F32(0)
    if mip == 1:
        level = min(max(first + _rint(x), first), last)
        return minified, level, level, F32(0)
    floor = _floor(x)
    weight = F32(x - F32(floor))
    if weight < F32(0):
        weight = F32(0)
    l0 = first + floor
    if l0 < first:
        return minified, first, first, F32(0)
    if l0 >= last:
        return minified, last, last, F32(0)
    return minified, l0, l0 + 1, weight


@numba.njit(cache=True, nogil=True)
def _sample(coords, texels, width, height, start, floats, flags, out):  # pragma: no cover - compiled
    limit = floats[5]
    scale_s, scale_t, min_lod, max_lod, bias = floats[0], floats[1], floats[2], floats[3], floats[4]
    path, has_bias, apply_min, apply_max, mip = flags[0], flags[1] != 0, flags[2] != 0, flags[3] != 0, flags[4]
    mag_linear = flags[5] != 0
    min_linear = flags[6] != 0
    wrap_s, wrap_t, npot_s, npot_t = flags[7], flags[8], flags[9] != 0, flags[10] != 0
    base, top = flags[11], flags[12]
    n = coords.shape[0]
    for k in range(n):
        if not (abs(coords[k, 0]) < limit and abs(coords[k, 1]) < limit):
            return 1                                # NaN, infinite or huge: the NumPy sampler's
    for q in range(n // 4):
        b = 4 * q
        s0 = coords[b, 0]
        t0 = coords[b, 1]
        rho = F32(0)
        for other in (b + 1, b + 2):
            u = F32(F32(coords[other, 0] - s0) * scale_s)
            v = F32(F32(coords[other, 1] - t0) * scale_t)
            total = F32(F32(u * u) + F32(v * v))
            if other == b + 1 or total > rho:
                rho = total
        minified, level, level2, weight = _levels(rho, path, mip, has_bias, apply_min, apply_max, base, top,
                                                  min_lod, max_lod, bias)
        if minified:
            linear = min_linear
            at = level if mip != 0 else base
        else:
            linear = mag_linear
            at = base
        blend = minified and mip == 2 and weight > F32(0)
        w8 = np.int64(F32(weight * F32(256)))            # truncated: the weight is in [0, 1)
        for lane in range(b, b + 4):
            s = coords[lane, 0]
            t = coords[lane, 1]
            value = np.uint64(0)
            for m in range(2 if blend else 1):          # the level, then the mip blend's second one
                lv = at if m == 0 else level2
                w = width[lv]
                h = height[lv]
                first = start[lv]
                if not linear:
                    texel = texels[first + _nearest(t, h, wrap_t, npot_t) * w + _nearest(s, w, wrap_s, npot_s)]
                else:
                    i0, i1, wi = _linear(s, w, wrap_s, npot_s)
                    j0, j1, wj = _linear(t, h, wrap_t, npot_t)
                    low = _lerp8(wi, texels[first + j0 * w + i0], texels[first + j0 * w + i1])
                    high = _lerp8(wi, texels[first + j1 * w + i0], texels[first + j1 * w + i1])
                    texel = _lerp8(wj, low, high)
                value = texel if m == 0 else _lerp8(w8, value, texel)
            for c in range(4):
                out[lane, c] = F32(np.int64((value >> np.uint64(16 * c)) & np.uint64(0xFFFF))) * F32(1 / 255)
    return 0

"""texture(sampler2D, vec2) with implicit LOD on 8-bit textures, natively: the most common lookup.

A Numba twin of :func:`pipeline.textures.sampling.sample` for one case: a
2D texture of an 8-bit normalised format (llvmpipe's 8-bit path: r8 ...
rgba8) under repeat or clamp_to_edge, every filter and mipmap mode, read by
``texture()`` without bias, offset or reference in 2x2 quads. Step for step
the NumPy code's arithmetic in the same order and widths: per quad its
derivatives (TR - TL, BL - TL), rho squared scaled by the base level's
size, the level selection of ``lod.select`` (its three paths, gallivm's
fast log2 and the state's bias and clamps), then per fragment the 8-bit
texel addresses of ``wrap.fixed_nearest`` / ``fixed_linear`` and
llvmpipe's 8-bit lerps, and the mip blend with the weight on a 1/256 grid.
The fragments are worked a block at a time in passes over arrays, which
LLVM turns into SIMD code (see :func:`_sample`).

Lanes the NumPy code would meet with NaN, infinite or huge coordinates
(where float to integer conversions leave the defined range) are not
computed here: the call returns a status and the NumPy sampler answers the
whole lookup instead, so the bits are the executor's everywhere.
"""

from __future__ import annotations

import numpy as np

from pipeline.glsl.compiled.runtime import f2u, u2f
from pipeline.numba_start import numba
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


# Lanes per block: the passes below run over a block's lanes one array at a time, in scratch arrays that stay
# in L1 (a multiple of 4: blocks hold whole quads).
BLOCK = 128


@numba.njit(cache=True, nogil=True)
def _sample(coords, texels, width, height, start, floats, flags, out):  # pragma: no cover - compiled
    """The lookup, a block of lanes at a time: the quads' levels (scalar, once per distinct rho squared), then
    per level passes over the block's lanes that LLVM vectorises (the wrap arithmetic, the lerps, the
    unpacking), with the texel reads (gathers, which it does not vectorise) a pass of their own. A lane with
    nearest filtering is a linear lookup of one texel twice with weight 0, and a quad without the mip blend
    a blend with weight 0 (lerp8 of weight 0 is its first operand): the same bits, no branch per lane."""
    limit = floats[5]
    scale_s, scale_t, min_lod, max_lod, bias = floats[0], floats[1], floats[2], floats[3], floats[4]
    path, has_bias, apply_min, apply_max, mip = flags[0], flags[1] != 0, flags[2] != 0, flags[3] != 0, flags[4]
    mag_linear = flags[5] != 0
    min_linear = flags[6] != 0
    wrap_s, wrap_t, npot_s, npot_t = flags[7], flags[8], flags[9] != 0, flags[10] != 0
    base, top = flags[11], flags[12]
    any_linear = mag_linear or min_linear
    any_nearest = not (mag_linear and min_linear)
    n = coords.shape[0]
    s_of = np.empty(BLOCK, F32)
    t_of = np.empty(BLOCK, F32)
    levels = np.empty((2, 3, BLOCK), np.int64)     # per lane, its two levels' width, height, first texel
    linear = np.empty(BLOCK, np.int64)              # per lane: 1 linear filtering, 0 nearest
    blend = np.empty(BLOCK, np.int64)               # per lane: the mip blend's weight (0-255)
    axes = np.empty((2, 6, BLOCK), np.int64)        # per level: i0, i1, weight of s; j0, j1, weight of t
    texel = np.empty((2, 4, BLOCK), np.uint64)      # per level: the four texels
    value = np.empty((2, BLOCK), np.uint64)         # per level: filtered
    value16 = value[0].view(np.uint16)
    flat = out.reshape(-1)
    quad = np.empty((4, BLOCK // 4), np.int64)      # per quad: level, second level, linear, blend weight
    rhos = np.empty(BLOCK // 4, F32)                # per quad: rho squared
    filled = np.full(4, -1, np.int64)               # the one quad's values every lane holds, if any
    for b in range(0, n, BLOCK):
        count = min(BLOCK, n - b)
        if not _split(coords, b, count, limit, s_of, t_of):
            return 1                                # NaN, infinite or huge: the NumPy sampler's
        last_rho = F32(-1)                          # rho squared is never negative
        at = second = base
        lin = w8 = 0
        uniform = True
        _rho(s_of, t_of, count >> 2, scale_s, scale_t, rhos)
        for k in range(0, count, 4):
            rho = rhos[k >> 2]
            if rho != last_rho:                     # neighbouring quads mostly share it
                last_rho = rho
                minified, level, level2, weight = _levels(rho, path, mip, has_bias, apply_min, apply_max, base,
                                                          top, min_lod, max_lod, bias)
                at = (level if mip != 0 else base) if minified else base
                lin = int(min_linear if minified else mag_linear)
                mixed = minified and mip == 2 and weight > F32(0)
                second = level2 if mixed else at
                w8 = np.int64(F32(weight * F32(256))) if mixed else 0     # truncated: the weight is in [0, 1)
                if k:
                    uniform &= at == quad[0, 0] and second == quad[1, 0] and lin == quad[2, 0] and w8 == quad[3, 0]
            quad[0, k >> 2] = at
            quad[1, k >> 2] = second
            quad[2, k >> 2] = lin
            quad[3, k >> 2] = w8
        # The lanes' copies: left as they are when every quad of this block and the last has the same values.
        if not (uniform and filled[0] == at and filled[1] == second and filled[2] == lin and filled[3] == w8):
            for lane in range(count):
                q = lane >> 2
                levels[0, 0, lane] = width[quad[0, q]]
                levels[0, 1, lane] = height[quad[0, q]]
                levels[0, 2, lane] = start[quad[0, q]]
                levels[1, 0, lane] = width[quad[1, q]]
                levels[1, 1, lane] = height[quad[1, q]]
                levels[1, 2, lane] = start[quad[1, q]]
                linear[lane] = quad[2, q]
                blend[lane] = quad[3, q]
            filled[0] = at if uniform else -1
            filled[1] = second
            filled[2] = lin
            filled[3] = w8
        two = False
        for q in range(count >> 2):
            two |= quad[0, q] != quad[1, q]
        for m in range(2 if two else 1):
            size, axis, four = levels[m], axes[m], texel[m]
            if any_linear:
                _linear_axis(s_of, size[0], count, wrap_s, npot_s, axis[0], axis[1], axis[2])
                _linear_axis(t_of, size[1], count, wrap_t, npot_t, axis[3], axis[4], axis[5])
            if any_nearest:
                _nearest_axis(s_of, size[0], linear, count, wrap_s, npot_s, axis[0], axis[1], axis[2])
                _nearest_axis(t_of, size[1], linear, count, wrap_t, npot_t, axis[3], axis[4], axis[5])
            _fetch(texels, size[0], size[2], axis[0], axis[1], axis[3], axis[4], count, four[0], four[1], four[2],
                   four[3])
            _bilinear(axis[2], axis[5], four[0], four[1], four[2], four[3], count, value[m])
        if two:
            _mix(blend, value[1], count, value[0])
        _unpack(value16, 4 * count, flat[4 * b:])
    return 0


# The passes over a block's lanes: each a loop over 1-D arrays, few enough of them that LLVM's runtime alias
# checks stay under its limit and it vectorises the loop.

@numba.njit(cache=True, nogil=True)
def _split(coords, b, count, limit, s_of, t_of):  # pragma: no cover - compiled
    """The block's s and t apart: whether every |s| and |t| is below ``limit`` (NaN is not)."""
    fits = True
    for k in range(count):
        s = coords[b + k, 0]
        t = coords[b + k, 1]
        s_of[k] = s
        t_of[k] = t
        fits &= (abs(s) < limit) & (abs(t) < limit)
    return fits


@numba.njit(cache=True, nogil=True)
def _rho(s_of, t_of, quads, scale_s, scale_t, rho):  # pragma: no cover - compiled
    """Each quad's rho squared (lod.rho_squared): its derivatives TR - TL and BL - TL scaled by the base
    level's size, the larger length squared."""
    for q in range(quads):
        k = 4 * q
        u = F32(F32(s_of[k + 1] - s_of[k]) * scale_s)
        v = F32(F32(t_of[k + 1] - t_of[k]) * scale_t)
        x = F32(F32(u * u) + F32(v * v))
        u = F32(F32(s_of[k + 2] - s_of[k]) * scale_s)
        v = F32(F32(t_of[k + 2] - t_of[k]) * scale_t)
        y = F32(F32(u * u) + F32(v * v))
        rho[q] = y if y > x else x


@numba.njit(cache=True, nogil=True)
def _linear_axis(x, size, count, mode, npot, i0, i1, weight):  # pragma: no cover - compiled
    for k in range(count):
        i0[k], i1[k], weight[k] = _linear(x[k], size[k], mode, npot)


@numba.njit(cache=True, nogil=True)
def _nearest_axis(x, size, linear, count, mode, npot, i0, i1, weight):  # pragma: no cover - compiled
    """The nearest texel of the lanes that filter nearest, as a linear pair of that texel twice, weight 0."""
    for k in range(count):
        i = _nearest(x[k], size[k], mode, npot)
        if linear[k] == 0:
            i0[k] = i
            i1[k] = i
            weight[k] = 0


@numba.njit(cache=True, nogil=True)
def _fetch(texels, width, first, i0, i1, j0, j1, count, t00, t01, t10, t11):  # pragma: no cover - compiled
    for k in range(count):
        low = first[k] + j0[k] * width[k]
        high = first[k] + j1[k] * width[k]
        t00[k] = texels[np.uint64(low + i0[k])]         # unsigned: no negative-index wraparound
        t01[k] = texels[np.uint64(low + i1[k])]
        t10[k] = texels[np.uint64(high + i0[k])]
        t11[k] = texels[np.uint64(high + i1[k])]


@numba.njit(cache=True, nogil=True)
def _bilinear(wi, wj, t00, t01, t10, t11, count, value):  # pragma: no cover - compiled
    for k in range(count):
        value[k] = _lerp8(wj[k], _lerp8(wi[k], t00[k], t01[k]), _lerp8(wi[k], t10[k], t11[k]))


@numba.njit(cache=True, nogil=True)
def _mix(weight, second, count, value):  # pragma: no cover - compiled
    for k in range(count):
        value[k] = _lerp8(weight[k], value[k], second[k])


@numba.njit(cache=True, nogil=True)
def _unpack(value16, count, out):  # pragma: no cover - compiled
    """sampling.unpack8: each 16-bit lane (little-endian: component c is lane c) times float32(1/255)."""
    for k in range(count):
        out[k] = F32(np.int64(value16[k])) * F32(1 / 255)

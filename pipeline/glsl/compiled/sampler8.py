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
from numba.core.compiler import CompilerBase, DefaultPassBuilder
from numba.core.compiler_machinery import FunctionPass, register_pass
from numba.core.typed_passes import NopythonTypeInference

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
    texels = _rgba8(table)
    if len(texels) >= 2**31 or _sample(coords, texels, table.width.astype(np.int32), table.height.astype(np.int32),
                                        table.start.astype(np.int32), floats, flags, out):
        return None
    return swizzled(tex, out)


def _rgba8(table) -> np.ndarray:
    """The table's 8-bit texels as one RGBA8 word each (component c in byte c): a texel is one 32-bit load and
    the filter works on 32-bit lanes. Made once per table, kept on it."""
    words = getattr(table, "rgba8", None)
    if words is None:
        words = table.rgba8 = table.fixed.view(np.uint16).reshape(-1, 4).astype(np.uint8).view(np.uint32).ravel()
    return words


def numpy_sample(tex: Texture, coords: np.ndarray) -> np.ndarray:
    """The same lookup by the executor's sampler (the reference this twin is tested against)."""
    from pipeline.textures.sampling import sample as reference

    return reference(tex, Request(coords), len(coords), True, 2, False, False)


# --- the kernel ---------------------------------------------------------------------------------

@register_pass(mutates_CFG=False, analysis_only=True)
class _NoAliasArguments(FunctionPass):
    """Marks the function's pointer arguments noalias (Numba's own flag, which its parallel loops set where they
    prove it): LLVM then knows that the texel table is not one of the arrays a loop stores to, and vectorises the
    loop's texel reads (as gathers), which it cannot bound for a runtime check."""

    _name = "sampler8_noalias_arguments"

    def __init__(self) -> None:
        FunctionPass.__init__(self)

    def run_pass(self, state) -> bool:
        state.flags.noalias = True
        return False


class NoAliasCompiler(CompilerBase):
    """Numba's nopython pipeline with :class:`_NoAliasArguments`: for a function whose array arguments never
    overlap."""

    def define_pipelines(self):
        pm = DefaultPassBuilder.define_nopython_pipeline(self.state)
        pm.add_pass_after(_NoAliasArguments, NopythonTypeInference)
        pm.finalize()
        return [pm]


# The arithmetic of one lane, inlined into the passes below: scalars in, scalars out. Inlined by LLVM
# (forceinline: its alwaysinline attribute), not by Numba (inline="always" copies and types the helper's IR at
# every call, nested: the lookup's two versions took 25 s of CPU to compile that way, 6 now).

@numba.njit(cache=True, nogil=True, forceinline=True)
def _floor(x):  # pragma: no cover - compiled
    """floor(x) as an int64, for a float32 well inside int64's range: a truncating conversion and a step
    down below zero (no call to the C library in the loop)."""
    i = np.int64(x)
    return i - 1 if F32(i) > x else i


@numba.njit(cache=True, nogil=True, forceinline=True)
def _rint(x):  # pragma: no cover - compiled
    """np.rint(x) (halves to even) as an int64, for |x| < 2^31: the float64 sum with 1.5 * 2^52 rounds x to
    an integer as the FPU rounds, exactly (a float32 is exact in float64)."""
    return np.int64((np.float64(x) + 6755399441055744.0) - 6755399441055744.0)


@numba.njit(cache=True, nogil=True, forceinline=True)
def _floor32(x):  # pragma: no cover - compiled
    """floor(x) as an int32, for |x| < 2^31: :func:`_floor` in 32-bit lanes, twice as many to a SIMD register
    (the lanes' coordinates are below the call's limit, so their products with a level's size fit)."""
    i = np.int32(x)
    return np.int32(i - 1) if F32(i) > x else i


@numba.njit(cache=True, nogil=True, forceinline=True)
def _fract(x):  # pragma: no cover - compiled
    return F32(x - F32(_floor32(x)))


@numba.njit(cache=True, nogil=True, forceinline=True)
def _nearest(s, size, mode, npot):  # pragma: no cover - compiled
    """wrap.fixed_nearest, int32."""
    size_f = F32(size)
    last = np.int32(size - 1)
    if mode == 0 and npot:
        return np.int32(F32(min(_fract(s), F32(0.99999994)) * size_f))     # truncated: not negative
    i = _floor32(F32(s * size_f))
    if mode == 0:
        return np.int32(i & last)
    return np.int32(min(max(i, np.int32(0)), last))


@numba.njit(cache=True, nogil=True, forceinline=True)
def _linear(s, size, mode, npot):  # pragma: no cover - compiled
    """wrap.fixed_linear and fixed_next: (i0, i1, weight 0-255), int32; the rounding to nearest even of
    np.rint is the conversion's own (cvtps2dq)."""
    last = np.int32(size - 1)
    if mode == 0 and npot:
        s = _fract(s)
    u = np.int32(np.int32(np.rint(F32(s * F32(F32(size) * F32(256))))) - np.int32(128))
    weight = np.int32(u & np.int32(255))
    i0 = np.int32(u >> np.int32(8))
    if mode == 0:
        if npot:
            i0 = min(last if i0 < 0 else i0, last)
        else:
            i0 = np.int32(i0 & last)
        return i0, (np.int32(0) if i0 == last else np.int32(i0 + 1)), weight
    weight = np.int32(0) if i0 < 0 else weight
    i0 = min(max(i0, np.int32(0)), last)
    return i0, min(np.int32(i0 + 1), last), weight


@numba.njit(cache=True, nogil=True, forceinline=True)
def _lerp8(w, a, b):  # pragma: no cover - compiled
    """sampling.lerp8 on two components of a texel, each in a 16-bit lane of a uint32 (red and blue, or
    green and alpha): floor((a (256 - w) + b w + 128) / 256) in each lane; at most 65408 before the shift, so
    no lane carries into the next."""
    x = np.uint32(np.uint32(a * np.uint32(256 - w)) + np.uint32(b * w) + np.uint32(0x0080_0080))
    return np.uint32((x >> np.uint32(8)) & np.uint32(0x00FF_00FF))


@numba.njit(cache=True, nogil=True, forceinline=True)
def _corners(s, t, width, height, first, nearest, wrap_s, wrap_t, npot_s, npot_t, any_linear,
             any_nearest):  # pragma: no cover - compiled
    """A lane's four texel addresses in a level of ``width`` x ``height`` from texel ``first`` ((i0, j0), (i1,
    j0), (i0, j1), (i1, j1)) and its weights in s and t; a lane that filters nearest gets its one texel four
    times and weights 0. Scalars only: arrays passed to an inlined helper cost Numba reference counts per lane,
    and the loop would not vectorise."""
    i0 = i1 = wi = j0 = j1 = wj = np.int32(0)
    if any_linear:
        i0, i1, wi = _linear(s, width, wrap_s, npot_s)
        j0, j1, wj = _linear(t, height, wrap_t, npot_t)
    if any_nearest:
        i = _nearest(s, width, wrap_s, npot_s)
        j = _nearest(t, height, wrap_t, npot_t)
        i0 = i if nearest else i0
        i1 = i if nearest else i1
        wi = np.int32(0) if nearest else wi
        j0 = j if nearest else j0
        j1 = j if nearest else j1
        wj = np.int32(0) if nearest else wj
    low = np.int32(first + np.int32(j0 * width))
    high = np.int32(first + np.int32(j1 * width))
    # Unsigned and below 2^31 (the table is smaller, and the sign bit known clear lets x86 gather with 32-bit
    # indices, 8 to a register): no negative-index wraparound.
    top = np.int32(0x7FFF_FFFF)
    return (np.uint32((low + i0) & top), np.uint32((low + i1) & top), np.uint32((high + i0) & top),
            np.uint32((high + i1) & top), np.uint32(wi), np.uint32(wj))


@numba.njit(cache=True, nogil=True, forceinline=True)
def _store(rb, ga, out, at):  # pragma: no cover - compiled
    """sampling.unpack8 of a filtered texel given as (red and blue, green and alpha) into out[at:at + 4]: each
    component times float32(1/255)."""
    mask = np.uint32(0xFF)
    out[np.uint64(at)] = F32(np.int32(rb & mask)) * F32(1 / 255)
    out[np.uint64(at + 1)] = F32(np.int32(ga & mask)) * F32(1 / 255)
    out[np.uint64(at + 2)] = F32(np.int32(rb >> np.uint32(16))) * F32(1 / 255)
    out[np.uint64(at + 3)] = F32(np.int32(ga >> np.uint32(16))) * F32(1 / 255)


@numba.njit(cache=True, nogil=True, forceinline=True)
def _bilinear(t00, t01, t10, t11, wi, wj):  # pragma: no cover - compiled
    """Four texels (RGBA8 words) lerped in s, then in t, as (red and blue, green and alpha) in 16-bit lanes."""
    mask = np.uint32(0x00FF_00FF)
    rb = _lerp8(wj, _lerp8(wi, t00 & mask, t01 & mask), _lerp8(wi, t10 & mask, t11 & mask))
    ga = _lerp8(wj, _lerp8(wi, (t00 >> np.uint32(8)) & mask, (t01 >> np.uint32(8)) & mask),
                _lerp8(wi, (t10 >> np.uint32(8)) & mask, (t11 >> np.uint32(8)) & mask))
    return rb, ga


@numba.njit(cache=True, nogil=True, forceinline=True)
def _levels(r, path, mip, has_bias, apply_min, apply_max, first, last, min_lod, max_lod,
            bias):  # pragma: no cover - compiled
    """lod.select for one quad's rho squared: (minified, level, second level, weight of the second). Every
    path's values are worked out and the state's picked by selects, with no branch: the quads' pass is then
    one loop LLVM vectorises (with branches on the state, it did not, and ran 10 ns a quad)."""
    bits = np.int64(f2u(r))
    exponent = ((bits >> 23) & 0xFF) - 127
    # path 1: straight from the exponent
    ipart = (exponent + 1) >> 1
    straight = min(max(first + ipart, first), last) if mip == 1 else first
    # path 2: 0.5 * fast_log2(rho^2), then the biases and clamps; path 0: min_lod
    mantissa = u2f(np.uint32((bits & 0x007FFFFF) | 0x3F800000))
    x = F32(F32(0.5) * F32(F32(exponent - 1) + mantissa))
    x = F32(x + bias) if has_bias else x
    x = max_lod if apply_max and not x <= max_lod else x
    x = min_lod if apply_min and not x >= min_lod else x
    x = min_lod if path == 0 else x
    nearest = min(max(first + _rint(x), first), last)
    floor = _floor(x)
    weight = F32(x - F32(floor))
    weight = F32(0) if weight < F32(0) else weight
    l0 = first + floor
    below, above = l0 < first, l0 >= last
    low = first if below else last if above else l0
    high = first if below else last if above else l0 + 1
    weight = F32(0) if below or above else weight
    if path == 1:
        return r > F32(1), straight, straight, F32(0)
    level = first if mip == 0 else nearest if mip == 1 else low
    return x > F32(0), level, (high if mip == 2 else level), (weight if mip == 2 else F32(0))


# Lanes per block: the passes below run over a block's lanes one array at a time, in scratch arrays that stay
# in L1 (a multiple of 4: blocks hold whole quads).
BLOCK = 128
QUADS = BLOCK // 4


@numba.njit(cache=True, nogil=True)
def _sample(coords, texels, width, height, start, floats, flags, out):  # pragma: no cover - compiled
    """The lookup, a block of lanes at a time, in passes that LLVM vectorises (32-bit lanes, arrays indexed by
    the lane with offsets known at compile time, helpers inlined, no branch on a lane that stores): s and t
    apart, the quads' rho squared, their levels, then (where the block's quads differ from the last block's)
    the lanes' copies of their quads' levels, then one pass that works out each lane's texel addresses, reads
    the texels (gathers), filters and blends the levels and writes the floats. A lane with nearest
    filtering is a linear lookup of one texel four times with weights 0 (lerp8 of weight 0 is its first
    operand): the same bits, no branch per lane."""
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
    pairs = coords.reshape(-1)
    st = np.empty(2 * BLOCK, F32)                   # the block's s, then its t
    lanes = np.empty((2, 4 * BLOCK), np.int32)      # per level, per lane: width, height, first texel, linear
    blend = np.empty(BLOCK, np.int32)               # per lane: the mip blend's weight (0-255)
    flat = out.reshape(-1)
    quad = np.empty(4 * QUADS, np.int32)            # per quad: level, second level, linear, blend weight
    rhos = np.empty(QUADS, F32)                     # per quad: rho squared
    filled = np.full(4, -1, np.int64)               # the one quad's values every lane holds, if any
    for b in range(0, n, BLOCK):
        count = min(BLOCK, n - b)
        if not _split(pairs, b, count, limit, st):
            return 1                                # NaN, infinite or huge: the NumPy sampler's
        _rho(st, count >> 2, scale_s, scale_t, rhos)
        _quads(rhos, count >> 2, path, mip, has_bias, apply_min, apply_max, base, top, min_lod, max_lod, bias,
               min_linear, mag_linear, quad)
        uniform = _uniform(quad, count >> 2)
        at, second, lin, w8 = quad[0], quad[QUADS], quad[2 * QUADS], quad[3 * QUADS]
        # The lanes' copies: left as they are when every quad of this block and the last has the same values.
        if not (uniform and filled[0] == at and filled[1] == second and filled[2] == lin and filled[3] == w8):
            for lane in range(count):
                q = lane >> 2
                for m in range(2):
                    level = quad[m * QUADS + q]
                    lanes[m, lane] = width[level]
                    lanes[m, BLOCK + lane] = height[level]
                    lanes[m, 2 * BLOCK + lane] = start[level]
                    lanes[m, 3 * BLOCK + lane] = quad[2 * QUADS + q]
                blend[lane] = quad[3 * QUADS + q]
            filled[0] = at if uniform else -1
            filled[1] = second
            filled[2] = lin
            filled[3] = w8
        two = False
        for q in range(count >> 2):
            two |= quad[q] != quad[QUADS + q]
        if any_nearest:
            _MIXED_LOOKUP(st, lanes, blend, texels, count, two, wrap_s, wrap_t, npot_s, npot_t, any_linear, b, flat)
        else:
            _LINEAR_LOOKUP(st, lanes, blend, texels, count, two, wrap_s, wrap_t, npot_s, npot_t, True, b, flat)
    return 0


# The passes over a block's lanes: each a loop over 1-D arrays (or rows of 2-D ones) that LLVM vectorises, with
# few enough arrays that its runtime alias checks stay under its limit (or, for the texel reads, none needed).

@numba.njit(cache=True, nogil=True)
def _split(pairs, b, count, limit, st):  # pragma: no cover - compiled
    """The block's s and t apart: whether every |s| and |t| is below ``limit`` (NaN is not). Indices are
    unsigned wherever an offset is added to the loop's: Numba's wraparound of negative indices would keep
    LLVM from vectorising."""
    fits = True
    for k in range(count):
        s = pairs[np.uint64(2 * (b + k))]
        t = pairs[np.uint64(2 * (b + k) + 1)]
        st[k] = s
        st[BLOCK + k] = t
        fits &= (abs(s) < limit) & (abs(t) < limit)
    return fits


@numba.njit(cache=True, nogil=True)
def _rho(st, quads, scale_s, scale_t, rho):  # pragma: no cover - compiled
    """Each quad's rho squared (lod.rho_squared): its derivatives TR - TL and BL - TL scaled by the base
    level's size, the larger length squared."""
    for q in range(quads):
        k = 4 * q
        u = F32(F32(st[k + 1] - st[k]) * scale_s)
        v = F32(F32(st[BLOCK + k + 1] - st[BLOCK + k]) * scale_t)
        x = F32(F32(u * u) + F32(v * v))
        u = F32(F32(st[k + 2] - st[k]) * scale_s)
        v = F32(F32(st[BLOCK + k + 2] - st[BLOCK + k]) * scale_t)
        y = F32(F32(u * u) + F32(v * v))
        rho[q] = y if y > x else x


@numba.njit(cache=True, nogil=True)
def _quads(rhos, quads, path, mip, has_bias, apply_min, apply_max, base, top, min_lod, max_lod, bias, min_linear,
           mag_linear, quad):  # pragma: no cover - compiled
    """Each quad's level, second level (its level where it reads one), linear filtering (1) or nearest (0) and
    the mip blend's weight on the 1/256 grid (0 where it reads one level)."""
    for q in range(quads):
        minified, level, level2, weight = _levels(rhos[q], path, mip, has_bias, apply_min, apply_max, base, top,
                                                  min_lod, max_lod, bias)
        at = (level if mip != 0 else base) if minified else base
        mixed = minified and mip == 2 and weight > F32(0)
        quad[q] = at
        quad[QUADS + q] = level2 if mixed else at
        quad[2 * QUADS + q] = min_linear if minified else mag_linear
        quad[3 * QUADS + q] = np.int32(F32(weight * F32(256))) if mixed else 0     # truncated: the weight is in [0, 1)


@numba.njit(cache=True, nogil=True)
def _uniform(quad, quads):  # pragma: no cover - compiled
    """Whether every quad has the first one's values."""
    same = True
    for q in range(quads):
        same &= (quad[q] == quad[0]) & (quad[QUADS + q] == quad[QUADS]) & (quad[2 * QUADS + q] == quad[2 * QUADS]) \
            & (quad[3 * QUADS + q] == quad[3 * QUADS])
    return same


def _lookups(any_nearest: bool):
    """The lookup's loop for blocks where some lane filters nearest, or none does (``any_nearest`` a constant
    in it: LLVM computes both sides of a branch for every lane, and linear filtering alone, the common case,
    then skips the nearest texel's arithmetic)."""

    @numba.njit(cache=True, nogil=True, pipeline_class=NoAliasCompiler)
    def lookup(st, lanes, blend, texels, count, two, wrap_s, wrap_t, npot_s, npot_t, any_linear, b,
               out):  # pragma: no cover - compiled
        """Each lane's filtered texel, as floats into ``out`` (flat) from lane ``b`` on: its level's bilinear
        blend, or with ``two`` the blend of its two levels' (weight 0 where a quad reads one). One loop with the
        texel reads inside (the arguments do not alias, so LLVM vectorises them as gathers), in two versions by
        ``two``."""
        for k in range(count if two else 0):
            a00, a01, a10, a11, wi, wj = _corners(st[k], st[BLOCK + k], lanes[0, k], lanes[0, BLOCK + k],
                                                  lanes[0, 2 * BLOCK + k], lanes[0, 3 * BLOCK + k] == 0, wrap_s,
                                                  wrap_t, npot_s, npot_t, any_linear, any_nearest)
            rb, ga = _bilinear(texels[a00], texels[a01], texels[a10], texels[a11], wi, wj)
            a00, a01, a10, a11, wi, wj = _corners(st[k], st[BLOCK + k], lanes[1, k], lanes[1, BLOCK + k],
                                                  lanes[1, 2 * BLOCK + k], lanes[1, 3 * BLOCK + k] == 0, wrap_s,
                                                  wrap_t, npot_s, npot_t, any_linear, any_nearest)
            rb1, ga1 = _bilinear(texels[a00], texels[a01], texels[a10], texels[a11], wi, wj)
            w = np.uint32(blend[k])
            _store(_lerp8(w, rb, rb1), _lerp8(w, ga, ga1), out, 4 * (b + k))
        for k in range(0 if two else count):
            a00, a01, a10, a11, wi, wj = _corners(st[k], st[BLOCK + k], lanes[0, k], lanes[0, BLOCK + k],
                                                  lanes[0, 2 * BLOCK + k], lanes[0, 3 * BLOCK + k] == 0, wrap_s,
                                                  wrap_t, npot_s, npot_t, any_linear, any_nearest)
            rb, ga = _bilinear(texels[a00], texels[a01], texels[a10], texels[a11], wi, wj)
            _store(rb, ga, out, 4 * (b + k))
    return lookup


_LINEAR_LOOKUP = _lookups(False)
_MIXED_LOOKUP = _lookups(True)

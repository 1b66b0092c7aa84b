"""Compiled twins of :mod:`pipeline.gl.stages.per_fragment`: the depth test, blending and the colour writes.

The NumPy stage groups a chunk's fragments into layers, one fragment per
pixel each, to keep GL's primitive order with whole-array passes; a
compiled loop takes the fragments one by one in draw order, which is that
order by construction, so it needs no layers. Each fragment does what the
NumPy stage does to it: its depth clamped to the depth range (NaN kept),
compared with the buffer's and written where it passes and depth writes
are on; its 8-bit colour blended with the same fixed-point arithmetic
(llvmpipe's normalised multiply) and written through the colour mask.
"""

from __future__ import annotations

import numpy as np

from pipeline.gl.framebuffer import Framebuffer
from pipeline.gl.stages import per_fragment
from pipeline.gl.stages.per_fragment import ColorWrites, PixelLayers, _one_primitive
from pipeline.gl.state import BLEND_EQUATIONS, BLEND_FACTORS, DEPTH_FUNCS, RenderState
from pipeline.glsl.compiled.runtime import f2u
from pipeline.numba_start import numba

# The state's names as the codes the kernels take (their positions in pipeline.gl.state's tuples).
_FUNC = {name: i for i, name in enumerate(DEPTH_FUNCS)}
_FACTOR = {name: i for i, name in enumerate(BLEND_FACTORS)}
_EQUATION = {name: i for i, name in enumerate(BLEND_EQUATIONS)}
LESS, LEQUAL, GREATER, GEQUAL = _FUNC["less"], _FUNC["lequal"], _FUNC["greater"], _FUNC["gequal"]
EQUAL, NOTEQUAL, ALWAYS = _FUNC["equal"], _FUNC["notequal"], _FUNC["always"]
ZERO, ONE, SRC_COLOR, ONE_MINUS_SRC_COLOR = (_FACTOR[n] for n in ("zero", "one", "src_color", "one_minus_src_color"))
DST_COLOR, ONE_MINUS_DST_COLOR = _FACTOR["dst_color"], _FACTOR["one_minus_dst_color"]
SRC_ALPHA, ONE_MINUS_SRC_ALPHA = _FACTOR["src_alpha"], _FACTOR["one_minus_src_alpha"]
DST_ALPHA = _FACTOR["dst_alpha"]
ADD, SUBTRACT, MIN, MAX = _EQUATION["add"], _EQUATION["subtract"], _EQUATION["min"], _EQUATION["max"]


@numba.njit(cache=True, nogil=True)
def _passes(func, z, d):  # pragma: no cover - compiled
    """``z FUNC d`` as NumPy's comparisons give it (NaN compares false, but for !=)."""
    if func == LESS:
        return z < d
    if func == LEQUAL:
        return z <= d
    if func == GREATER:
        return z > d
    if func == GEQUAL:
        return z >= d
    if func == EQUAL:
        return z == d
    if func == NOTEQUAL:
        return z != d
    return func == ALWAYS


@numba.njit(cache=True, nogil=True)
def _depth_test(depth, pixel, z, func, write, lo, hi, passed):  # pragma: no cover - compiled
    for i in range(pixel.shape[0]):
        zi = z[i]
        if zi <= lo:                 # np.maximum(z, lo), then np.minimum(.., hi): NaN stays NaN, and a tie
            zi = lo                  # takes the bound's bits (-0.0 against 0.0)
        if zi >= hi:
            zi = hi
        p = pixel[i]
        ok = _passes(func, zi, depth[p])
        passed[i] = ok
        if ok and write:
            depth[p] = zi


def depth_test(fb: Framebuffer, x: np.ndarray, y: np.ndarray, z: np.ndarray, state: RenderState,
               layers: PixelLayers | None = None) -> np.ndarray:
    """Bit for bit :func:`pipeline.gl.stages.per_fragment.depth_test`, the fragments taken in draw order."""
    if state.depth_test is None:
        return np.ones(len(x), dtype=bool)
    lo, hi = sorted(state.depth_range)
    pixel = y.astype(np.int64) * fb.width + x
    passed = np.empty(len(x), np.bool_)
    _depth_test(fb.depth.reshape(-1), pixel, np.ascontiguousarray(z, np.float32), _FUNC[state.depth_test],
                state.depth_write, np.float32(lo), np.float32(hi), passed)
    return passed


@numba.njit(cache=True, nogil=True)
def _mul8(a, b):  # pragma: no cover - compiled
    t = np.int32(a) * np.int32(b)
    return (t + (t >> 8) + 128) >> 8


@numba.njit(cache=True, nogil=True)
def _factor(name, c, src, dst):  # pragma: no cover - compiled
    """Blend factor ``name`` of channel c, in 8-bit units; src and dst are (4,) int32."""
    if name == ZERO:
        return 0
    if name == ONE:
        return 255
    if name == SRC_COLOR:
        return src[c]
    if name == ONE_MINUS_SRC_COLOR:
        return 255 - src[c]
    if name == DST_COLOR:
        return dst[c]
    if name == ONE_MINUS_DST_COLOR:
        return 255 - dst[c]
    if name == SRC_ALPHA:
        return src[3]
    if name == ONE_MINUS_SRC_ALPHA:
        return 255 - src[3]
    if name == DST_ALPHA:
        return dst[3]
    return 255 - dst[3]                               # one_minus_dst_alpha


@numba.njit(cache=True, nogil=True)
def _equation(name, s, d, sf, df):  # pragma: no cover - compiled
    """Blend equation ``name`` on 8-bit values, as pipeline.gl.stages.per_fragment._equation."""
    if name == MIN:
        return min(s, d)
    if name == MAX:
        return max(s, d)
    a, b = _mul8(s, sf), _mul8(d, df)
    if name == ADD:
        return min(a + b, 255)
    if name == SUBTRACT:
        return max(a - b, 0)
    return max(b - a, 0)                              # reverse_subtract


@numba.njit(cache=True, nogil=True)
def _write(color, pixel, src, mask, blending, factors, equations):  # pragma: no cover - compiled
    """color (H * W, 4) uint8; src (N, 4) uint8; factors (src_rgb, dst_rgb, src_alpha, dst_alpha) and equations
    (rgb, alpha) as codes; channels with mask[c] False are left as they are."""
    s = np.empty(4, np.int32)
    d = np.empty(4, np.int32)
    for i in range(pixel.shape[0]):
        p = pixel[i]
        for c in range(4):
            s[c] = src[i, c]
            d[c] = color[p, c]
        for c in range(4):
            if not mask[c]:
                continue
            if not blending:
                color[p, c] = src[i, c]
                continue
            k = 0 if c < 3 else 1
            out = _equation(equations[k], s[c], d[c], _factor(factors[2 * k], c, s, d), _factor(factors[2 * k + 1], c, s, d))
            color[p, c] = np.uint8(out)


def write_colors(fb: Framebuffer, writes: ColorWrites, state: RenderState, layers: PixelLayers | None = None) -> None:
    """Bit for bit :func:`pipeline.gl.stages.per_fragment.write_colors`, the fragments taken in draw order."""
    if len(writes.pixel) == 0:
        return
    b = state.blend
    factors = np.array([_FACTOR[f] for f in (b.src_rgb, b.dst_rgb, b.src_alpha, b.dst_alpha)] if b else [0] * 4,
                       np.int64)
    equations = np.array([_EQUATION[b.equation_rgb], _EQUATION[b.equation_alpha]] if b else [0, 0], np.int64)
    _write(fb.color.reshape(-1, 4), writes.pixel, np.ascontiguousarray(writes.src),
           np.array(state.color_mask, np.bool_), b is not None, factors, equations)


def pixel_layers(fb: Framebuffer, x: np.ndarray, y: np.ndarray, primitive_id: np.ndarray | None = None) -> None:
    """No grouping: the compiled depth test and writes take the fragments in draw order."""
    return None


@numba.njit(cache=True, nogil=True, inline="always")
def _unorm8(v):  # pragma: no cover - compiled
    """A float32 colour channel in 8 bits as to_unorm8 converts it: clamped to [0, 1] (NaN to 0), rounded.
    v * 255/256 + 2^15 puts round(255 v) in the low 8 mantissa bits (a float32 of [2^15, 2^15 + 1) steps by
    1/256), read from the bits with no conversion, so that a loop of it vectorises."""
    v = v if v >= np.float32(0) else np.float32(0)     # fmax(v, 0): NaN and negatives to 0
    v = v if v <= np.float32(1) else np.float32(1)
    return np.uint8(f2u(v * np.float32(255.0 / 256.0) + np.float32(32768.0)) & np.uint32(0xFF))


@numba.njit(cache=True, nogil=True)
def _color_writes(color, x, y, width, keep, pixel, src):  # pragma: no cover - compiled
    """Fill pixel (N,) and src (N, 4) with the kept fragments' pixels and 8-bit colours; returns N."""
    n = 0
    for i in range(x.shape[0]):
        if not keep[i]:
            continue
        pixel[n] = np.int64(y[i]) * width + x[i]
        for c in range(4):
            src[n, c] = _unorm8(color[i, c])
        n += 1
    return n


def color_writes(fb: Framebuffer, x: np.ndarray, y: np.ndarray, color: np.ndarray,
                 keep: np.ndarray | None = None, primitive_id: np.ndarray | None = None) -> ColorWrites:
    """Bit for bit :func:`pipeline.gl.stages.per_fragment.color_writes`, in one compiled pass."""
    if color.ndim != 2 or color.shape[1] != 4:
        return per_fragment.color_writes(fb, x, y, color, keep, primitive_id)
    keep = np.ones(len(x), np.bool_) if keep is None else keep
    pixel, src = np.empty(len(x), np.int64), np.empty((len(x), 4), np.uint8)
    n = _color_writes(np.ascontiguousarray(color, np.float32), x, y, fb.width, keep, pixel, src)
    return ColorWrites(pixel[:n], src[:n], _one_primitive(primitive_id))

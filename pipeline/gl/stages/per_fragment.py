"""Stage 11, per-fragment operations in GL order: stencil and depth test, blending, colour mask, write.

(The scissor test is the rasteriser's bounds: no fragment outside the box is made.)

Blending is done as llvmpipe does it for RGBA8 targets: the fragment colour
is converted to 8 bits first and the blend equation runs in 8-bit fixed point.

The result is what GL's sequential primitive order gives. Fragments are
grouped into layers, the k-th fragment of every pixel in layer k, and the
layers are handled in turn, so each fragment sees the depth and colour that
all earlier fragments on its pixel left behind.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pipeline.errors import InputError
from pipeline.gl.framebuffer import (
    COLOR_FORMATS,
    Framebuffer,
    converted_color,
    to_unorm8,
    unorm_depth,
    unorm_depth_value,
)
from pipeline.gl.state import Blend, RenderState, Stencil
from pipeline.simd.float32 import fma

_COMPARE = {
    "never": lambda z, d: np.zeros(z.shape, bool), "less": np.less, "equal": np.equal,
    "lequal": np.less_equal, "greater": np.greater, "notequal": np.not_equal,
    "gequal": np.greater_equal, "always": lambda z, d: np.ones(z.shape, bool),
}


# Layers peeled off with the scratch buffer before the rest is sorted: each peel is a
# few passes over the fragments left, so deep stacks on one pixel fall to the sort.
PEELED_LAYERS = 8


@dataclass(frozen=True)
class PixelLayers:
    """Fragments grouped by pixel into layers: every pixel's first fragment, then its second, ...

    Each layer holds fragment indices in draw order, at most one per pixel.
    ``layers`` is None when no pixel has two fragments (a closed mesh after
    culling, say), so that the draw order serves as it is.
    """

    pixel: np.ndarray                   # (F,) int64 y * width + x
    layers: list[np.ndarray] | None

    def select(self, keep: np.ndarray) -> PixelLayers | None:
        """The layers of the fragments ``keep`` marks, when that needs no new grouping (else None)."""
        return PixelLayers(self.pixel[keep], None) if self.layers is None else None


def pixel_layers(fb: Framebuffer, x: np.ndarray, y: np.ndarray, primitive_id: np.ndarray | None = None) -> PixelLayers:
    """Group fragments by pixel (see :class:`PixelLayers`).

    Fragments of one primitive (``primitive_id``, if given) are one layer as
    they come: GL covers each pixel at most once per primitive, however it is
    cut into triangles. Otherwise a scratch buffer with one entry per pixel
    does the work: writing each fragment's index to its pixel and reading it
    back tells whether any pixel has two fragments (one of them reads back
    another's index); the smallest index per pixel (``np.minimum.at``) is
    every pixel's first fragment, one layer peeled off. Past
    ``PEELED_LAYERS`` the rest is sorted by pixel.
    """
    return _pixel_layers(fb, y.astype(np.int64) * fb.width + x, _one_primitive(primitive_id))


def _one_primitive(primitive_id: np.ndarray | None) -> bool:
    """Whether these fragments are all of one primitive (so on distinct pixels); False if not known."""
    return primitive_id is not None and len(primitive_id) > 0 and bool(primitive_id.min() == primitive_id.max())


def _pixel_layers(fb: Framebuffer, pixel: np.ndarray, one_primitive: bool) -> PixelLayers:
    """:func:`pixel_layers` of fragments given by their pixels (y * width + x)."""
    if one_primitive:
        return PixelLayers(pixel, None)
    index = np.arange(len(pixel), dtype=np.int32)
    scratch = fb.scratch()
    scratch[pixel] = index
    if np.array_equal(scratch[pixel], index):
        return PixelLayers(pixel, None)
    layers = []
    rest = index
    while len(rest) and len(layers) < PEELED_LAYERS:
        p = pixel[rest]
        scratch[p] = len(pixel)
        np.minimum.at(scratch, p, rest)               # the earliest fragment left on each pixel
        first = scratch[p] == rest
        layers.append(rest[first])
        rest = rest[~first]
    if len(rest):
        layers.extend(_sorted_layers(pixel, rest))
    return PixelLayers(pixel, layers)


def _last_on_each_pixel(fb: Framebuffer, pixel: np.ndarray) -> np.ndarray:
    """Indices of the last fragment on each pixel, in draw order."""
    index = np.arange(len(pixel), dtype=np.int32)
    scratch = fb.scratch()
    scratch[pixel] = -1
    np.maximum.at(scratch, pixel, index)
    return np.nonzero(scratch[pixel] == index)[0]


def _sorted_layers(pixel: np.ndarray, index: np.ndarray) -> list[np.ndarray]:
    """Layers of the fragments ``index`` (in draw order) by a stable sort on pixel, then on rank."""
    order = index[np.argsort(pixel[index], kind="stable")]
    sorted_pixels = pixel[order]
    starts = np.r_[0, np.nonzero(np.diff(sorted_pixels))[0] + 1]
    group = np.repeat(np.arange(len(starts)), np.diff(np.r_[starts, len(sorted_pixels)]))
    rank = np.arange(len(sorted_pixels)) - starts[group]
    by_layer = order[np.argsort(rank, kind="stable")]
    return [np.sort(layer) for layer in np.split(by_layer, np.cumsum(np.bincount(rank))[:-1])]


def depth_test(fb: Framebuffer, x: np.ndarray, y: np.ndarray, z: np.ndarray, state: RenderState,
               layers: PixelLayers | None = None, front_facing: np.ndarray | None = None) -> np.ndarray:
    """Which fragments pass, in draw order; passing ones write their depth when depth writes are on.

    ``layers``, if given, is :func:`pixel_layers` of these same fragments.
    With the stencil test on (``state.stencil`` and a stencil buffer) or an
    integer depth format this is :func:`depth_stencil_test`, which needs
    ``front_facing`` for the stencil test.
    """
    if stencil_on(fb, state) or fb.depth_unorm_bits:
        if front_facing is None:
            front_facing = np.ones(len(x), dtype=bool)
        return depth_stencil_test(fb, x, y, z, front_facing, state, layers)
    if state.depth_test is None:
        return np.ones(len(x), dtype=bool)
    z = _window_depth(z, state)
    compare = _COMPARE[state.depth_test]
    flat_depth = fb.depth.reshape(-1)
    layers = layers or pixel_layers(fb, x, y)
    pixel = layers.pixel
    if layers.layers is None:                         # one fragment per pixel: one pass, in draw order
        passed = compare(z, flat_depth[pixel])
        if state.depth_write:
            flat_depth[pixel[passed]] = z[passed]
        return passed
    if not state.depth_write:                         # the depth buffer stays as it is: one pass
        return compare(z, flat_depth[pixel])
    passed = np.zeros(len(x), dtype=bool)
    for idx in layers.layers:                        # at most one fragment per pixel each
        p = pixel[idx]
        ok = compare(z[idx], flat_depth[p])
        passed[idx] = ok
        flat_depth[p[ok]] = z[idx][ok]
    return passed


def stencil_on(fb: Framebuffer, state: RenderState) -> bool:
    """Whether the stencil test runs: turned on and a stencil buffer to test (GL: without one it passes)."""
    return state.stencil is not None and fb.stencil is not None


def stencil_faces(state: RenderState, reads_facing: bool, front_facing: np.ndarray) -> np.ndarray:
    """Which faces' stencil state the fragments take (True: the front's): their triangle's face, as GL says.
    The lines and points of polygon mode take it as llvmpipe gives it (measured): their triangle's face when
    the fragment shader reads gl_FrontFacing (``reads_facing``; Mesa's unfilled stage then carries the face
    to the line and point setup), else the front's."""
    if state.polygon_mode == "fill" or reads_facing:
        return front_facing
    return np.ones_like(front_facing)


def _window_depth(z: np.ndarray, state: RenderState) -> np.ndarray:
    """Fragment depth clamped to the depth range, as llvmpipe clamps it before the test (float32)."""
    lo, hi = sorted(state.depth_range)
    return np.minimum(np.maximum(z, np.float32(lo)), np.float32(hi)).astype(np.float32, copy=False)


def _stencil_arrays(front: Stencil, back: Stencil, front_facing: np.ndarray) -> dict[str, np.ndarray | Stencil]:
    """Per fragment: the face's reference (clamped to 0..255 as GL clamps it) masked by its value mask,
    the value mask and the write mask (8 bits)."""
    def pick(a: int, b: int) -> np.ndarray:
        return np.where(front_facing, np.int32(a), np.int32(b))
    return {"ref": pick(min(max(front.ref, 0), 255), min(max(back.ref, 0), 255)),
            "value_mask": pick(front.value_mask & 0xFF, back.value_mask & 0xFF),
            "write_mask": pick(front.write_mask & 0xFF, back.write_mask & 0xFF)}


def _stencil_op(name: str, s: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """glStencilOp's operation on 8-bit stencil values (int32), before the write mask."""
    if name == "keep":
        return s
    if name == "zero":
        return np.zeros_like(s)
    if name == "replace":
        return ref
    if name == "incr":
        return np.minimum(s + 1, 255)
    if name == "decr":
        return np.maximum(s - 1, 0)
    if name == "incr_wrap":
        return (s + 1) & 0xFF
    if name == "decr_wrap":
        return (s - 1) & 0xFF
    return ~s & 0xFF                                   # invert


def _apply_stencil_ops(s: np.ndarray, ref: np.ndarray, front_facing: np.ndarray, front: Stencil, back: Stencil,
                       stencil_pass: np.ndarray, depth_pass: np.ndarray) -> np.ndarray:
    """The stencil values after sfail, dpfail or dppass of each fragment's face."""
    out = s.copy()
    for face, rows in ((front, front_facing), (back, ~front_facing)):
        for name, where in ((face.sfail, ~stencil_pass), (face.dpfail, stencil_pass & ~depth_pass),
                            (face.dppass, stencil_pass & depth_pass)):
            sel = rows & where
            if name != "keep" and sel.any():
                out[sel] = _stencil_op(name, s[sel], ref[sel])
    return out


def depth_stencil_test(fb: Framebuffer, x: np.ndarray, y: np.ndarray, z: np.ndarray, front_facing: np.ndarray,
                       state: RenderState, layers: PixelLayers | None = None) -> np.ndarray:
    """The stencil test, the depth test and the stencil operations, in draw order, as GL orders them
    (GL 4.6, 17.3.3 and 17.3.4): which fragments pass both.

    The stencil test compares ``ref & value_mask`` with ``stencil & value_mask``
    by each fragment's face's function; the face's sfail, dpfail or dppass
    operation then changes the bits of ``write_mask``. The depth buffer is
    written where both tests pass (with depth writes on). Depth in an
    unsigned normalised format is compared as llvmpipe compares it: the
    fragment's depth converted to the format's integer
    (:func:`pipeline.gl.framebuffer.unorm_depth`) against the stored one.
    """
    n = len(x)
    stencil = fb.stencil if stencil_on(fb, state) else None
    if state.depth_test is None and stencil is None:
        return np.ones(n, dtype=bool)
    bits = fb.depth_unorm_bits
    z = _window_depth(z, state)
    z_key = unorm_depth(z, bits).astype(np.int64) if bits else z
    z_stored = unorm_depth_value(z_key, bits) if bits else z
    flat_depth = fb.depth.reshape(-1)
    compare = _COMPARE[state.depth_test] if state.depth_test is not None else None
    write_depth = compare is not None and state.depth_write
    if stencil is not None:
        front, back = state.stencil, state.back_stencil
        flat_stencil = stencil.reshape(-1)
        per = _stencil_arrays(front, back, front_facing)
    layers = layers or pixel_layers(fb, x, y)
    pixel = layers.pixel
    passed = np.zeros(n, dtype=bool)
    for idx in (layers.layers if layers.layers is not None else [slice(None)]):
        p = pixel[idx]
        if compare is None:
            depth_pass = np.ones(len(p), dtype=bool)
        elif bits:
            depth_pass = compare(z_key[idx], np.rint(flat_depth[p].astype(np.float64) * ((1 << bits) - 1)))
        else:
            depth_pass = compare(z[idx], flat_depth[p])
        ok = depth_pass
        if stencil is not None:
            s = flat_stencil[p].astype(np.int32)
            ref, vmask, wmask = per["ref"][idx], per["value_mask"][idx], per["write_mask"][idx]
            facing = front_facing[idx]
            stencil_pass = np.where(facing, _COMPARE[front.func](ref & vmask, s & vmask),
                                    _COMPARE[back.func](ref & vmask, s & vmask))
            new = _apply_stencil_ops(s, ref, facing, front, back, stencil_pass, depth_pass)
            flat_stencil[p] = ((s & ~wmask) | (new & wmask)).astype(np.uint8)
            ok = stencil_pass & depth_pass
        passed[idx] = ok
        if write_depth:
            flat_depth[p[ok]] = z_stored[idx][ok]
    return passed


def _mul8(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a * b / 255 for 8-bit values, rounded as llvmpipe's normalised multiply: (t + (t >> 8) + 128) >> 8."""
    t = a.astype(np.int32) * b.astype(np.int32)
    return (t + (t >> 8) + 128) >> 8


def _factor(name: str, src: np.ndarray, dst: np.ndarray, constant: np.ndarray) -> np.ndarray:
    """A blend factor per channel, in 8-bit units (0..255); ``constant`` is glBlendColor's, in 8 bits."""
    one = np.full_like(src, 255)
    src_a = np.repeat(src[:, 3:4], 4, axis=1)
    dst_a = np.repeat(dst[:, 3:4], 4, axis=1)
    if name == "src_alpha_saturate":                  # (f, f, f, 1), f = min(As, 1 - Ad)
        f = np.minimum(src_a, one - dst_a)
        f[:, 3] = 255
        return f
    const = np.broadcast_to(constant.astype(src.dtype), src.shape)
    const_a = np.broadcast_to(constant[3:4].astype(src.dtype), src.shape)
    table = {
        "zero": np.zeros_like(src), "one": one, "src_color": src, "one_minus_src_color": one - src,
        "dst_color": dst, "one_minus_dst_color": one - dst,
        "src_alpha": src_a, "one_minus_src_alpha": one - src_a,
        "dst_alpha": dst_a, "one_minus_dst_alpha": one - dst_a,
        "constant_color": const, "one_minus_constant_color": one - const,
        "constant_alpha": const_a, "one_minus_constant_alpha": one - const_a,
    }
    return table[name]


def _equation(name: str, s: np.ndarray, d: np.ndarray, sf: np.ndarray, df: np.ndarray) -> np.ndarray:
    if name == "min":
        return np.minimum(s, d)
    if name == "max":
        return np.maximum(s, d)
    a, b = _mul8(s, sf), _mul8(d, df)
    if name == "add":
        return np.minimum(a + b, 255)
    if name == "subtract":
        return np.maximum(a - b, 0)
    return np.maximum(b - a, 0)                                  # reverse_subtract


def blend(src: np.ndarray, dst: np.ndarray, b: Blend,
          color: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)) -> np.ndarray:
    """GL blending on an RGBA8 target, in 8-bit fixed point as llvmpipe does it.

    ``src`` and ``dst`` are (F, 4) integers 0..255 (the fragment colour already
    converted to 8 bits); RGB and alpha use their own factors and equations;
    ``color`` is glBlendColor's constant, converted to 8 bits as the target's
    colours are.
    """
    s, d = src.astype(np.int32), dst.astype(np.int32)
    constant = to_unorm8(np.asarray(color, np.float32)).astype(np.int32)
    rgb = _equation(b.equation_rgb, s, d, _factor(b.src_rgb, s, d, constant), _factor(b.dst_rgb, s, d, constant))
    alpha = _equation(b.equation_alpha, s, d, _factor(b.src_alpha, s, d, constant),
                      _factor(b.dst_alpha, s, d, constant))
    return np.concatenate([rgb[:, :3], alpha[:, 3:]], axis=1).astype(np.uint8)


# The factors llvmpipe pairs with their complements: (X, one_minus_X) and (one_minus_X, X) blend as lerps.
_COMPLEMENTED = ("src_color", "src_alpha", "dst_alpha", "dst_color", "constant_color", "constant_alpha")


def _float_factor(name: str, src: np.ndarray, dst: np.ndarray, constant: np.ndarray) -> np.ndarray:
    """A blend factor per channel for a float target, in float32."""
    one = np.ones_like(src)
    src_a, dst_a = np.repeat(src[:, 3:4], 4, axis=1), np.repeat(dst[:, 3:4], 4, axis=1)
    if name == "src_alpha_saturate":
        f = np.minimum(src_a, one - dst_a)
        f[:, 3] = 1
        return f
    const, const_a = np.broadcast_to(constant, src.shape), np.broadcast_to(constant[3:4], src.shape)
    return {"zero": np.zeros_like(src), "one": one, "src_color": src, "one_minus_src_color": one - src,
            "dst_color": dst, "one_minus_dst_color": one - dst, "src_alpha": src_a, "one_minus_src_alpha": one - src_a,
            "dst_alpha": dst_a, "one_minus_dst_alpha": one - dst_a, "constant_color": const,
            "one_minus_constant_color": one - const, "constant_alpha": const_a,
            "one_minus_constant_alpha": one - const_a}[name]


def float_blend(src: np.ndarray, dst: np.ndarray, b: Blend,
                color: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0), one_channel: bool = False) -> np.ndarray:
    """GL blending on a float target, in float32 and unclamped: src * sfactor (op) dst * dfactor.

    On a one-channel target llvmpipe blends a factor and its complement, (X, one_minus_X) and
    (one_minus_X, X) (X: src_color, src_alpha, dst_alpha, dst_color, constant_color, constant_alpha), with
    "add" as lerps, fma(X, src - dst, dst) and fma(X, dst - src, src) (measured on r32f; its other targets
    and factors take the products). With "subtract" or "reverse_subtract" those pairs are something else
    again, not modelled (an error).
    """
    constant = np.asarray(color, np.float32)
    pair = (b.src_rgb, b.dst_rgb)
    plain = pair[0] if pair[1] == "one_minus_" + pair[0] else pair[1] if pair[0] == "one_minus_" + pair[1] else None
    if one_channel and plain in _COMPLEMENTED:
        if b.equation_rgb in ("subtract", "reverse_subtract"):
            raise InputError(f"blending a one-channel float attachment with {pair[0]}, {pair[1]} and "
                             f"{b.equation_rgb} is not modelled yet (llvmpipe's arithmetic for it is not known)")
        if b.equation_rgb == "add":
            x = _float_factor(plain, src, dst, constant)
            lerp = fma(x, src - dst, dst) if pair[0] == plain else fma(x, dst - src, src)
            return lerp.astype(np.float32)

    def equation(name: str, sf: np.ndarray, df: np.ndarray) -> np.ndarray:
        if name == "min":
            return np.minimum(src, dst)
        if name == "max":
            return np.maximum(src, dst)
        s_term, d_term = src * sf, dst * df
        return {"add": s_term + d_term, "subtract": s_term - d_term, "reverse_subtract": d_term - s_term}[name]
    rgb = equation(b.equation_rgb, _float_factor(b.src_rgb, src, dst, constant), _float_factor(b.dst_rgb, src, dst, constant))
    alpha = equation(b.equation_alpha, _float_factor(b.src_alpha, src, dst, constant),
                     _float_factor(b.dst_alpha, src, dst, constant))
    return np.concatenate([rgb[:, :3], alpha[:, 3:]], axis=1).astype(np.float32)


_LOGIC = {
    "clear": lambda s, d: np.zeros_like(s), "and": lambda s, d: s & d, "and_reverse": lambda s, d: s & ~d,
    "copy": lambda s, d: s, "and_inverted": lambda s, d: ~s & d, "noop": lambda s, d: d,
    "xor": lambda s, d: s ^ d, "or": lambda s, d: s | d, "nor": lambda s, d: ~(s | d),
    "equiv": lambda s, d: ~(s ^ d), "invert": lambda s, d: ~d, "or_reverse": lambda s, d: s | ~d,
    "copy_inverted": lambda s, d: ~s, "or_inverted": lambda s, d: ~s | d, "nand": lambda s, d: ~(s & d),
    "set": lambda s, d: ~np.zeros_like(s),
}


def logic_op(src: np.ndarray, dst: np.ndarray, op: str) -> np.ndarray:
    """glLogicOp on 8-bit colours (or integer ones), of the destination's type: the bitwise operation of the
    source and the destination."""
    return _LOGIC[op](src.astype(dst.dtype), dst).astype(dst.dtype)


@dataclass(frozen=True)
class ColorWrites:
    """The fragments to write, in draw order: their pixels and colours as the target takes them."""

    pixel: np.ndarray                   # (W,) int64 y * width + x
    src: np.ndarray                     # (W, 4) uint8, clamped and converted (to_unorm8) before blending
    one_primitive: bool = False         # all of one primitive, so on distinct pixels (see pixel_layers)
    # With several colour attachments or another format than RGBA8: location -> (W, 4) colour output, unconverted.
    outputs: dict[int, np.ndarray] | None = None


def color_writes(fb: Framebuffer, x: np.ndarray, y: np.ndarray, color: np.ndarray,
                 keep: np.ndarray | None = None, primitive_id: np.ndarray | None = None,
                 outputs: dict[int, np.ndarray] | None = None) -> ColorWrites:
    """The fragments ``keep`` marks (None: all) with their colours (F, 4) converted to 8 bits, and, for a
    framebuffer other than one RGBA8 attachment, every colour output (``outputs``, by location; None: the
    colour is location 0's). Reads nothing of the framebuffer but its width and formats, so a draw's worker
    threads make these."""
    src = to_unorm8(color)
    pixel = y.astype(np.int64) * fb.width + x
    if not fb.plain:
        outputs = dict(outputs) if outputs is not None else {0: color}
    if keep is not None and not keep.all():               # picked as 8-bit colours: a quarter of the bytes
        pixel, src = pixel[keep], src.view(np.uint32).reshape(-1)[keep].view(np.uint8).reshape(-1, 4)
        if outputs is not None:
            outputs = {k: v[keep] for k, v in outputs.items()}
    return ColorWrites(pixel, src, _one_primitive(primitive_id), outputs if not fb.plain else None)


def write_colors(fb: Framebuffer, writes: ColorWrites, state: RenderState, layers: PixelLayers | None = None) -> None:
    """Blend or apply the logic op (if on) and write the colours of :func:`color_writes`, honouring the
    colour mask.

    ``layers``, if given, is :func:`pixel_layers` of the written fragments.
    """
    pixel, src = writes.pixel, writes.src
    if len(pixel) == 0:
        return
    if not fb.plain:
        _write_attachments(fb, writes, state, layers)
        return
    mask = np.array(state.color_mask, dtype=bool)
    flat = fb.color.reshape(-1, 4)
    layers = layers or _pixel_layers(fb, pixel, writes.one_primitive)
    if state.blend is None and state.logic_op is None:   # the last fragment on each pixel wins
        if layers.layers is not None:
            last = _last_on_each_pixel(fb, pixel)
            pixel, src = pixel[last], src[last]
        if mask.all():
            fb.color.view(np.uint32).reshape(-1)[pixel] = src.view(np.uint32).reshape(-1)
        else:
            flat[pixel[:, None], np.nonzero(mask)[0][None, :]] = src[:, mask]
        return
    channels = np.nonzero(mask)[0][None, :]
    for idx in (layers.layers if layers.layers is not None else [slice(None)]):
        p = pixel[idx]
        out = (logic_op(src[idx], flat[p], state.logic_op) if state.logic_op is not None   # logic ops replace
               else blend(src[idx], flat[p], state.blend, state.blend_color))           # blending
        flat[p[:, None], channels] = out[:, mask]


def _write_attachments(fb: Framebuffer, writes: ColorWrites, state: RenderState, layers: PixelLayers | None) -> None:
    """The writes into the colour attachments: output location i into attachment ``state.draw_buffers[i]``
    (default i), converted as its format takes it, blended (8-bit formats) or logic-op'd (8-bit and integer
    formats), under draw buffer i's colour mask (glColorMaski) and blend state (glBlendFunci)."""
    pixel = writes.pixel
    layers = layers or _pixel_layers(fb, pixel, writes.one_primitive)
    count = len(state.draw_buffers) if state.draw_buffers is not None else len(fb.attachments)
    for location in range(count):
        a = state.draw_buffer(location, len(fb.attachments))
        if a is not None and a >= len(fb.attachments):
            raise InputError(f"draw_buffers sends location {location} to colour attachment {a}, but the "
                             f"framebuffer has {len(fb.attachments)} (GL_INVALID_OPERATION)")
        values = None if a is None or writes.outputs is None else writes.outputs.get(location)
        if values is None:                             # GL_NONE, or no output there: undefined, left as it is
            continue
        fmt = fb.color_formats[a]
        components, _, kind = COLOR_FORMATS[fmt]
        if kind == "srgb" and not state.framebuffer_srgb:    # no encoding: an 8-bit target like any other
            kind = "unorm"
        mask = np.array(state.buffer_color_mask(location)[:components], dtype=bool)
        b = state.buffer_blend(location)
        logic = state.logic_op if kind in ("unorm", "int") else None   # logic ops leave float targets alone
        blending = b is not None and kind != "int" and logic is None   # integer targets do not blend
        if blending and not (kind == "float" or (kind == "unorm" and components == 4)):
            raise InputError(f"blending a {fmt} attachment (attachment {a}) is not modelled yet; "
                             "rgba8 ones (and srgb8_alpha8 without GL_FRAMEBUFFER_SRGB) and float ones blend")
        if logic is not None and kind == "srgb":
            raise InputError(f"a logic op on a {fmt} attachment (attachment {a}) is not modelled yet")
        flat = fb.attachments[a].reshape(-1, components)
        new = converted_color(values, fmt, state.framebuffer_srgb)
        channels = np.nonzero(mask)[0][None, :]
        if not blending and logic is None:                 # the last fragment on each pixel wins
            last = slice(None) if layers.layers is None else _last_on_each_pixel(fb, pixel)
            flat[pixel[last][:, None], channels] = new[last][:, mask]
            continue
        for idx in (layers.layers if layers.layers is not None else [slice(None)]):
            p = pixel[idx]
            if logic is not None:
                out = logic_op(new[idx], flat[p], logic)
            elif kind == "float":                          # in float32, a missing alpha read as 1
                dst = np.zeros((len(p), 4), np.float32)
                dst[:, 3] = 1
                dst[:, :components] = flat[p]
                out = converted_color(float_blend(np.asarray(values[idx], np.float32), dst, b, state.blend_color,
                                                  components == 1), fmt, False)
            else:                                          # 8-bit blending, a missing alpha read as 1
                dst = np.zeros((len(p), 4), np.uint8)
                dst[:, 3] = 255
                dst[:, :components] = flat[p]
                out = blend(to_unorm8(np.asarray(values[idx], np.float32)), dst, b, state.blend_color)[:, :components]
            flat[p[:, None], channels] = out[:, mask]

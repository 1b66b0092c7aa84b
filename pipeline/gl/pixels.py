"""glBlitFramebuffer and glReadPixels on :class:`~pipeline.gl.framebuffer.Framebuffer`, as llvmpipe does them.

>>> import pipeline as pl
>>> msaa, single = pl.Framebuffer(4, 4, samples=4), pl.Framebuffer(4, 4)
>>> msaa.clear((1.0, 0.5, 0.0, 1.0))
>>> pl.blit(msaa, single)                        # the resolve: each pixel's samples averaged
>>> pl.read_pixels(single, 0, 0, 1, 1).tolist()
[[[255, 128, 0, 255]]]

A blit from a multisampled framebuffer resolves it: Mesa's blitter
(u_blitter.c, util_make_fs_msaa_resolve) adds the samples as floats in
order from 0 and multiplies by 1/4, and the sum is written as the
destination's format takes it; integer colour, depth and stencil take
sample 0 (a 16- or 24-bit depth through the float its fetch gives and
back). Other colour blits are what Mesa makes of them: the rectangles
are clipped to the destination, then to the source, each cut taken from
the other in proportion and rounded (_mesa_clip_blit, :func:`clip_blit`);
the blitter then draws the whole destination rectangle (a fan of two
triangles, corners in NDC as float32 x / width * 2 - 1) sampling the source
as a texture (clamped to its edge) at texture coordinates x / width of the
whole source rectangle's corners, with the filter asked for, scissored to
the clipped destination, through this pipeline's own stages (so flips and
any scale round as llvmpipe's do; an integer source through an isampler2D
or usampler2D). Depth and stencil are drawn the same way, nearest: the
blitter's shader writes the depth it samples (a 16- or 24-bit depth goes
through the float the sampler returns and back, as in llvmpipe) and exports
the stencil of the texel the same lookup picks.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from pipeline.errors import InputError, shown
from pipeline.gl import compiled
from pipeline.gl.draw import draw
from pipeline.gl.framebuffer import (
    COLOR_FORMATS,
    Framebuffer,
    converted_color,
    unorm_depth,
    unorm_depth_bits,
    unorm_depth_value,
)
from pipeline.gl.program import Program
from pipeline.gl.state import RenderState
from pipeline.textures.formats import FORMATS
from pipeline.textures.texture import Texture

BLIT_MASKS = ("color", "depth", "stencil")       # GL_COLOR_BUFFER_BIT, GL_DEPTH_BUFFER_BIT, GL_STENCIL_BUFFER_BIT
BLIT_FILTERS = ("nearest", "linear")             # GL_NEAREST, GL_LINEAR
F32 = np.float32
_UNORM8_SCALE = F32(1 / 255)                     # llvmpipe's unorm8 to float: k * (1/255) in float32


def blit(src: Framebuffer, dst: Framebuffer, src_rect: Sequence[int] | None = None,
         dst_rect: Sequence[int] | None = None, mask: Sequence[str] = ("color",), filter: str = "nearest") -> None:
    """glBlitFramebuffer(src_rect, dst_rect, mask, filter) from ``src`` (read buffer: colour attachment 0)
    to ``dst`` (its colour attachment 0); rectangles are (x0, y0, x1, y1), whole framebuffers by default,
    ``mask`` names the buffers ("color", "depth", "stencil"), ``filter`` is "nearest" or "linear".

    GL's errors are InputErrors: linear with depth or stencil, depth or stencil
    formats that differ, a multisampled destination, or a multisampled source
    with rectangles of different sizes (GL_INVALID_OPERATION).
    """
    for name, fb in (("src", src), ("dst", dst)):
        if not isinstance(fb, Framebuffer):
            raise InputError(f"blit {name} must be a Framebuffer, got {type(fb).__name__}")
    s_rect = _rect("src_rect", src_rect, src)
    d_rect = _rect("dst_rect", dst_rect, dst)
    masks = (mask,) if isinstance(mask, str) else tuple(mask)
    if not masks or any(m not in BLIT_MASKS for m in masks):
        raise InputError(f"blit mask must name some of {', '.join(BLIT_MASKS)}, got {shown(mask)}")
    if filter not in BLIT_FILTERS:
        raise InputError(f"blit filter must be one of {', '.join(BLIT_FILTERS)}, got {shown(filter)}")
    if filter == "linear" and ("depth" in masks or "stencil" in masks):
        raise InputError("a blit of depth or stencil must use filter 'nearest' (GL_INVALID_OPERATION)")
    if ("depth" in masks or "stencil" in masks) and src.depth_format != dst.depth_format:
        raise InputError(f"a blit of depth or stencil needs the same depth formats, got {src.depth_format} and "
                         f"{dst.depth_format} (GL_INVALID_OPERATION)")
    if dst.samples:
        raise InputError(f"blit dst {dst!r} is multisampled: GL blits into single-sample framebuffers only "
                         f"(GL_INVALID_OPERATION)")
    if "color" in masks and filter == "linear" and COLOR_FORMATS[src.color_formats[0]][2] == "int":
        raise InputError(f"a blit of an integer ({src.color_formats[0]}) colour buffer must use filter 'nearest' "
                         f"(GL_INVALID_OPERATION)")
    if src.samples:
        if (abs(s_rect[2] - s_rect[0]), abs(s_rect[3] - s_rect[1])) != (abs(d_rect[2] - d_rect[0]),
                                                                          abs(d_rect[3] - d_rect[1])):
            raise InputError(f"a blit from a multisampled framebuffer (the resolve) needs rectangles of one size, "
                             f"got {s_rect} and {d_rect} (GL_INVALID_OPERATION)")
        _resolve(src, dst, s_rect, d_rect, masks)
        dst.write_images()
        return
    clipped = clip_blit(s_rect, d_rect, (src.width, src.height), (dst.width, dst.height))
    if clipped is None:
        return
    if "color" in masks and _drawable(src, dst):
        _draw_blit(src, dst, s_rect, d_rect, filter, clipped[1])
    elif "color" in masks:
        _blit_color(src, dst, *_source_texels(s_rect, d_rect, clipped[1], src, filter), filter)
    depth_stencil = tuple(m for m in masks if m == "depth" or (m == "stencil" and src.stencil is not None
                                                                and dst.stencil is not None))
    if depth_stencil and not any(dst.origin):
        _draw_depth_stencil_blit(src, dst, s_rect, d_rect, clipped[1], depth_stencil)
    elif depth_stencil:
        rows, cols, inside = _source_texels(s_rect, d_rect, clipped[1], src, "nearest")
        if "depth" in depth_stencil:
            dst.depth[inside] = src.depth[rows[0], cols[0]]
        if "stencil" in depth_stencil:
            dst.stencil[inside] = src.stencil[rows[0], cols[0]]
    dst.write_images()                   # into the textures whose images dst holds, as GL's shared storage


_BLIT_VS = "in vec2 pos;\nin vec2 uv;\nout vec2 v_uv;\nvoid main() { gl_Position = vec4(pos, 0, 1); v_uv = uv; }"
_BLIT_FS = "uniform {p}sampler2D src;\nin vec2 v_uv;\nout {p}vec4 c;\nvoid main() {{ c = texture(src, v_uv); }}"


@functools.cache
def _blit_program(prefix: str) -> Program:
    """The blitter's program for a source of the sampler kind ``prefix`` ("", "i", "u": float, int, unsigned)."""
    return Program(_BLIT_VS, _BLIT_FS.format(p=prefix))


def _drawable(src: Framebuffer, dst: Framebuffer) -> bool:
    """A colour blit Mesa's blitter draws here: of a format it samples, into a framebuffer at the window's
    origin."""
    return src.color_formats[0] in FORMATS and not any(dst.origin)


def clip_blit(s_rect: tuple[int, int, int, int], d_rect: tuple[int, int, int, int], src_size: tuple[int, int],
              dst_size: tuple[int, int]) -> tuple[tuple[int, int, int, int], tuple[int, int, int, int]] | None:
    """The rectangles (x0, y0, x1, y1) clipped to the destination, then the source, each cut taken from the
    other proportionally, as Mesa's _mesa_clip_blit does (in float32, rounded half away, truncated); None when
    nothing is left. Mesa's state tracker draws the blit unclipped and scissors it to the clipped destination."""
    sx0, sy0, sx1, sy1 = s_rect
    dx0, dy0, dx1, dy1 = d_rect
    axes = ([sx0, sx1, dx0, dx1], [sy0, sy1, dy0, dy1])         # each axis: [s0, s1, d0, d1]
    for (s0, s1, d0, d1), src_max, dst_max in zip(axes, src_size, dst_size):
        if d0 == d1 or s0 == s1 or (d0 <= 0 and d1 <= 0) or (d0 >= dst_max and d1 >= dst_max) \
                or (s0 <= 0 and s1 <= 0) or (s0 >= src_max and s1 >= src_max):
            return None
    for cut, size in ((0, dst_size), (2, src_size)):         # the destination's edges, then the source's:
        for axis, top in zip(axes, size):                    # right/top of x then y, then left/bottom
            _clip_high(axis, cut, top)
        for axis in axes:
            _clip_low(axis, cut, 0)
    (sx0, sx1, dx0, dx1), (sy0, sy1, dy0, dy1) = axes
    return (sx0, sy0, sx1, sy1), (dx0, dy0, dx1, dy1)


def _clip_high(v: list[int], cut: int, top: int) -> None:
    """Mesa's clip_right_or_top on ``v`` = [s0, s1, d0, d1]: with ``cut`` 0, d clipped to ``top`` and s moved
    with it; with ``cut`` 2, the other way round."""
    o, c = (0, 2) if cut == 0 else (2, 0)           # o: the rectangle moved along, c: the one clipped
    a0, a1, b0, b1 = v[o], v[o + 1], v[c], v[c + 1]
    if b1 > top:
        t = F32(top - b0) / F32(b1 - b0)
        bias = F32(0.5) if a0 < a1 else F32(-0.5)
        b1, a1 = top, a0 + int(t * F32(a1 - a0) + bias)
    elif b0 > top:
        t = F32(top - b1) / F32(b0 - b1)
        bias = F32(-0.5) if a0 < a1 else F32(0.5)
        b0, a0 = top, a1 + int(t * F32(a0 - a1) + bias)
    v[o], v[o + 1], v[c], v[c + 1] = a0, a1, b0, b1


def _clip_low(v: list[int], cut: int, bottom: int) -> None:
    """Mesa's clip_left_or_bottom, as :func:`_clip_high`."""
    o, c = (0, 2) if cut == 0 else (2, 0)
    a0, a1, b0, b1 = v[o], v[o + 1], v[c], v[c + 1]
    if b0 < bottom:
        t = F32(bottom - b0) / F32(b1 - b0)
        bias = F32(0.5) if a0 < a1 else F32(-0.5)
        b0, a0 = bottom, a0 + int(t * F32(a1 - a0) + bias)
    elif b1 < bottom:
        t = F32(bottom - b1) / F32(b0 - b1)
        bias = F32(-0.5) if a0 < a1 else F32(0.5)
        b1, a1 = bottom, a1 + int(t * F32(a0 - a1) + bias)
    v[o], v[o + 1], v[c], v[c + 1] = a0, a1, b0, b1


def _draw_blit(src: Framebuffer, dst: Framebuffer, s_rect: tuple[int, int, int, int],
               d_rect: tuple[int, int, int, int], filter: str, clipped: tuple[int, int, int, int]) -> None:
    """The colour blit as u_blitter draws it (:func:`_blit_quad`), the source as a texture of its format."""
    texture = Texture(src.color, format=src.color_formats[0], min_filter=filter, mag_filter=filter,
                      wrap_s="clamp_to_edge", wrap_t="clamp_to_edge")
    fmt = src.color_formats[0]
    prefix = "" if COLOR_FORMATS[fmt][2] != "int" else "u" if COLOR_FORMATS[fmt][1] == np.uint32 else "i"
    _blit_quad(dst, _blit_program(prefix), {"src": texture}, (src.width, src.height), s_rect, d_rect, clipped,
               RenderState(depth_test=None, cull="none", draw_buffers=(0,)))


_BLIT_DEPTH_FS = """uniform sampler2D src;
uniform isampler2D texel;
in vec2 v_uv;
out ivec4 c;
void main() { c = texture(texel, v_uv); gl_FragDepth = texture(src, v_uv).r; }"""
# The depth texture format that samples a depth buffer's stored values as llvmpipe samples that buffer.
_DEPTH_TEXTURES = {"depth16": "depth_component16", "depth24": "depth_component24",
                   "depth24_stencil8": "depth_component24", "depth32f": "depth_component32f",
                   "depth32f_stencil8": "depth_component32f"}


def _draw_depth_stencil_blit(src: Framebuffer, dst: Framebuffer, s_rect: tuple[int, int, int, int],
                             d_rect: tuple[int, int, int, int], clipped: tuple[int, int, int, int],
                             masks: tuple[str, ...]) -> None:
    """A depth and/or stencil blit as u_blitter draws it (:func:`_blit_quad`, nearest): the shader writes the
    depth it samples, the test always passing, and exports the stencil of the texel it samples (found here by
    sampling a texture of each texel's own column and row at the same coordinates)."""
    nearest = {"min_filter": "nearest", "mag_filter": "nearest", "wrap_s": "clamp_to_edge",
               "wrap_t": "clamp_to_edge"}
    stored = src.depth_bits().astype(np.uint16 if src.depth_unorm_bits == 16 else np.uint32) \
        if src.depth_unorm_bits else src.depth
    depth = Texture(stored[..., None], format=_DEPTH_TEXTURES[src.depth_format], **nearest)
    rows, cols = np.indices((src.height, src.width), dtype=np.int32)
    texel = Texture(np.stack([cols, rows], -1), format="rg32i", **nearest)
    target = Framebuffer(dst.width, dst.height, color=("rgba32i",), depth=dst.depth_format)
    target.depth[...] = dst.depth
    target.attachments[0][...] = -1
    state = RenderState(depth_test="always" if "depth" in masks else None, cull="none", draw_buffers=(0,))
    _blit_quad(target, _blit_depth_program(), {"src": depth, "texel": texel}, (src.width, src.height), s_rect,
               d_rect, clipped, state)
    if "depth" in masks:
        dst.depth[...] = target.depth
    if "stencil" in masks:
        hit = target.attachments[0][..., 0] >= 0
        dst.stencil[hit] = src.stencil[target.attachments[0][..., 1][hit], target.attachments[0][..., 0][hit]]


@functools.cache
def _blit_depth_program() -> Program:
    """The depth and stencil blitter's program."""
    return Program(_BLIT_VS, _BLIT_DEPTH_FS)


def _blit_quad(dst: Framebuffer, program: Program, textures: dict[str, Texture], src_size: tuple[int, int],
               s_rect: tuple[int, int, int, int], d_rect: tuple[int, int, int, int],
               clipped: tuple[int, int, int, int], state: RenderState) -> None:
    """The blit's draw, as u_blitter's: the whole destination rectangle, the whole source rectangle sampled
    (see the module's text), ``state`` scissored to the ``clipped`` destination (:func:`clip_blit`)."""
    sx0, sy0, sx1, sy1 = s_rect
    dx0, dy0, dx1, dy1 = d_rect
    if dx1 < dx0:
        dx0, dx1, sx0, sx1 = dx1, dx0, sx1, sx0
    if dy1 < dy0:
        dy0, dy1, sy0, sy1 = dy1, dy0, sy1, sy0

    def ndc(v: int, size: int) -> np.float32:
        return F32(v) / F32(size) * F32(2) - F32(1)

    xs, ys = (ndc(dx0, dst.width), ndc(dx1, dst.width)), (ndc(dy0, dst.height), ndc(dy1, dst.height))
    us = (F32(sx0) / F32(src_size[0]), F32(sx1) / F32(src_size[0]))
    vs = (F32(sy0) / F32(src_size[1]), F32(sy1) / F32(src_size[1]))
    corners = ((0, 0), (1, 0), (1, 1), (0, 1))
    pos = np.array([[xs[i], ys[j]] for i, j in corners], F32)
    uv = np.array([[us[i], vs[j]] for i, j in corners], F32)
    x0, y0, x1, y1 = min(clipped[0], clipped[2]), min(clipped[1], clipped[3]), max(clipped[0], clipped[2]), \
        max(clipped[1], clipped[3])
    draw(dst, program, {"pos": pos, "uv": uv}, textures, indices=np.array([0, 1, 2, 0, 2, 3], np.uint32),
         state=replace(state, scissor=(x0, y0, x1 - x0, y1 - y0)))


def _rect(name: str, rect: Sequence[int] | None, fb: Framebuffer) -> tuple[int, int, int, int]:
    if rect is None:
        return (0, 0, fb.width, fb.height)
    if not (isinstance(rect, (tuple, list)) and len(rect) == 4
            and all(isinstance(v, (int, np.integer)) and not isinstance(v, bool) for v in rect)):
        raise InputError(f"blit {name} must be (x0, y0, x1, y1), four whole numbers, got {shown(rect)}")
    return tuple(int(v) for v in rect)  # type: ignore[return-value]


def _resolve(src: Framebuffer, dst: Framebuffer, s_rect: tuple[int, int, int, int],
             d_rect: tuple[int, int, int, int], masks: tuple[str, ...]) -> None:
    """The samples of ``src`` in ``s_rect`` into ``dst``'s ``d_rect`` (the same size, flipped where the
    rectangles run in opposite directions), clipped to both framebuffers."""
    cols = _one_to_one(s_rect[0], s_rect[2], d_rect[0], d_rect[2], src.width, dst.width)
    rows = _one_to_one(s_rect[1], s_rect[3], d_rect[1], d_rect[3], src.height, dst.height)
    if cols is None or rows is None:
        return
    (d_cols, s_cols), (d_rows, s_rows) = cols, rows
    at, of = (d_rows, d_cols), (s_rows, s_cols)
    if "color" in masks:
        fmt, out = src.color_formats[0], dst.color_formats[0]
        samples = src.color[of]                                     # (h, w, S, components)
        if COLOR_FORMATS[fmt][2] == "int":
            dst.attachments[0][at] = samples[:, :, 0].astype(dst.attachments[0].dtype)
        elif fmt == out == "rgba8" and compiled.engine(None, dst.width * dst.height)[0] == "compiled":
            from pipeline.gl.compiled.pixels import resolve_unorm8

            resolve_unorm8(samples, dst.attachments[0][at])
        else:
            values = _as_float(samples, fmt)                       # (h, w, S, components) float32
            total = values[:, :, 0] + values[:, :, 1]               # 0 + the first sample: the first sample
            for s in range(2, src.samples):
                total += values[:, :, s]
            total *= F32(1 / src.samples)
            average = total.reshape(-1, samples.shape[3])
            full = average if average.shape[1] == 4 else np.zeros((len(average), 4), F32)
            if full is not average:
                full[:, 3] = 1
                full[:, :average.shape[1]] = average
            dst.attachments[0][at] = converted_color(full, out, srgb_encode=False).reshape(
                total.shape[:2] + (-1,))
    if "depth" in masks:
        dst.depth[at] = _through_fetch(src.depth[of][:, :, 0], src.depth_unorm_bits)
    if "stencil" in masks and src.stencil is not None and dst.stencil is not None:
        dst.stencil[at] = src.stencil[of][:, :, 0]


def _through_fetch(depth: np.ndarray, bits: int) -> np.ndarray:
    """Stored depths as the blitter's resolve writes them back: a ``bits``-bit unsigned normalised one is fetched
    as float32(k) * float32(1 / (2^bits - 1)) and written as fragment depth (:func:`unorm_depth`), which may move
    it a step; float ones as they are."""
    if not bits:
        return depth
    top = (1 << bits) - 1
    fetched = unorm_depth_bits(depth, bits).astype(np.float32) * F32(1 / top)
    return unorm_depth_value(unorm_depth(fetched, bits), bits)


def _one_to_one(s0: int, s1: int, d0: int, d1: int, src_size: int, dst_size: int) -> tuple[slice, slice] | None:
    """Along one axis of a blit of equal sizes: the destination's slice and the source's (reversed where the
    rectangles run in opposite directions), clipped to both framebuffers; None when nothing is left."""
    flip = (s1 < s0) != (d1 < d0)
    lo_d, lo_s, hi_s = min(d0, d1), min(s0, s1), max(s0, s1)
    d = np.arange(lo_d, max(d0, d1))
    s = hi_s - 1 - (d - lo_d) if flip else lo_s + (d - lo_d)
    keep = (d >= 0) & (d < dst_size) & (s >= 0) & (s < src_size)
    if not keep.any():
        return None
    d, s = d[keep], s[keep]
    source = slice(int(s[0]), int(s[-1]) - 1 if s[-1] > 0 else None, -1) if flip else slice(int(s[0]), int(s[-1]) + 1)
    return slice(int(d[0]), int(d[-1]) + 1), source


def _source_texels(s_rect: tuple[int, int, int, int], d_rect: tuple[int, int, int, int],
                   clipped: tuple[int, int, int, int], src: Framebuffer,
                   filter: str) -> tuple[list[np.ndarray], list[np.ndarray], tuple[np.ndarray, ...]]:
    """For each destination pixel the blit writes (``inside``, an index of dst's rows and columns: those of
    the ``clipped`` destination, :func:`clip_blit`): the source rows and columns it reads, the whole
    rectangles mapped onto each other and clamped to the source's edge (nearest: one each; linear: the two
    around it and the weights, as lists)."""
    sx0, sy0, sx1, sy1 = s_rect
    dx0, dy0, dx1, dy1 = d_rect
    if dx1 < dx0:                     # GL: a flipped destination is the same as the source flipped
        dx0, dx1, sx0, sx1 = dx1, dx0, sx1, sx0
    if dy1 < dy0:
        dy0, dy1, sy0, sy1 = dy1, dy0, sy1, sy0
    xs = np.arange(min(clipped[0], clipped[2]), max(clipped[0], clipped[2]))
    ys = np.arange(min(clipped[1], clipped[3]), max(clipped[1], clipped[3]))
    u = _source_coord(xs, dx0, dx1, sx0, sx1)
    v = _source_coord(ys, dy0, dy1, sy0, sy1)
    # Nearest: the texel holding the mapped centre, clamped to the edge (GL_CLAMP_TO_EDGE, as u_blitter samples).
    ci = np.clip(np.floor(u).astype(np.int64), 0, src.width - 1)
    ri = np.clip(np.floor(v).astype(np.int64), 0, src.height - 1)
    yy, xx = np.meshgrid(ys, xs, indexing="ij")
    inside = (yy.ravel(), xx.ravel())
    if filter == "nearest":
        r, c = np.meshgrid(ri, ci, indexing="ij")
        return [r.ravel()], [c.ravel()], inside
    return _linear_taps(u, v, src, len(ys), len(xs)) + (inside,)  # type: ignore[return-value]


def _source_coord(p: np.ndarray, d0: int, d1: int, s0: int, s1: int) -> np.ndarray:
    """Where destination pixel centres ``p`` (+ 0.5) fall in the source, along one axis, in float32."""
    scale = F32(s1 - s0) / F32(d1 - d0)
    return F32(s0) + (p.astype(F32) + F32(0.5) - F32(d0)) * scale


def _linear_taps(u: np.ndarray, v: np.ndarray, src: Framebuffer, ny: int, nx: int):
    """The four texels around each mapped centre (clamped to the edge) and their weights."""
    a, b = u - F32(0.5), v - F32(0.5)
    c0, r0 = np.floor(a).astype(np.int64), np.floor(b).astype(np.int64)
    wx, wy = a - np.floor(a), b - np.floor(b)
    cols = [np.clip(c0, 0, src.width - 1), np.clip(c0 + 1, 0, src.width - 1)]
    rows = [np.clip(r0, 0, src.height - 1), np.clip(r0 + 1, 0, src.height - 1)]
    grid_r = [np.repeat(r, nx) for r in rows]
    grid_c = [np.tile(c, ny) for c in cols]
    return [grid_r, np.repeat(wy, nx)], [grid_c, np.tile(wx, ny)]


def _blit_color(src: Framebuffer, dst: Framebuffer, rows: list, cols: list, inside: tuple[np.ndarray, ...],
                filter: str) -> None:
    fmt, out = src.color_formats[0], dst.color_formats[0]
    if filter == "nearest":
        texels = src.color[rows[0], cols[0]]
        if COLOR_FORMATS[fmt][2] == "int" or fmt == out:
            dst.attachments[0][inside] = texels.astype(dst.attachments[0].dtype) if fmt != out else texels
            return
        values = _as_float(texels, fmt)
    else:
        (r0, r1), wy = rows
        (c0, c1), wx = cols
        t = [_as_float(src.color[r, c], fmt) for r, c in ((r0, c0), (r0, c1), (r1, c0), (r1, c1))]
        wx, wy = wx[:, None], wy[:, None]
        values = (t[0] * (1 - wx) + t[1] * wx) * (1 - wy) + (t[2] * (1 - wx) + t[3] * wx) * wy
    full = np.zeros((len(values), 4), F32)
    full[:, 3] = 1
    full[:, :values.shape[1]] = values
    dst.attachments[0][inside] = converted_color(full, out, srgb_encode=False)


def _as_float(texels: np.ndarray, fmt: str) -> np.ndarray:
    values = texels.astype(F32)
    if COLOR_FORMATS[fmt][1] == np.uint8:
        values *= _UNORM8_SCALE
    return values


READ_FORMATS = {"rgba": 4, "rgb": 3, "rg": 2, "red": 1, "green": 1, "blue": 1, "alpha": 1,
                "depth_component": 1, "stencil_index": 1, "rgba_integer": 4, "red_integer": 1}
READ_TYPES = {"unsigned_byte": np.uint8, "float": np.float32, "unsigned_int": np.uint32, "int": np.int32}
_CHANNELS = {"rgba": [0, 1, 2, 3], "rgb": [0, 1, 2], "rg": [0, 1], "red": [0], "green": [1], "blue": [2],
             "alpha": [3], "rgba_integer": [0, 1, 2, 3], "red_integer": [0]}


def read_pixels(fb: Framebuffer, x: int, y: int, width: int, height: int, format: str = "rgba",
                type: str = "unsigned_byte", attachment: int = 0) -> np.ndarray:
    """glReadPixels(x, y, width, height, format, type) from colour attachment ``attachment`` (glReadBuffer),
    or from the depth or stencil buffer by ``format``: (height, width, components) of ``type``, row 0 at
    the bottom. Pixels outside the framebuffer read 0, as GL leaves them undefined.

    ``format`` and ``type`` are GL's names in lower case without ``GL_``
    (:data:`READ_FORMATS`, :data:`READ_TYPES`); a normalised colour read as
    unsigned_byte is rounded to 8 bits, as float it is k / 255.
    """
    if not isinstance(fb, Framebuffer):
        raise InputError(f"read_pixels fb must be a Framebuffer, got {fb.__class__.__name__}")
    fb._single_sample()
    for name, v in (("x", x), ("y", y), ("width", width), ("height", height)):
        if not isinstance(v, (int, np.integer)) or isinstance(v, bool) or (name in ("width", "height") and v < 0):
            raise InputError(f"read_pixels {name} must be a whole number{' >= 0' if name in ('width', 'height') else ''}, "
                             f"got {shown(v)}")
    if format not in READ_FORMATS:
        raise InputError(f"read_pixels format must be one of {', '.join(READ_FORMATS)}, got {shown(format)}")
    if type not in READ_TYPES:
        raise InputError(f"read_pixels type must be one of {', '.join(READ_TYPES)}, got {shown(type)}")
    if not (isinstance(attachment, (int, np.integer)) and 0 <= attachment < len(fb.attachments)):
        raise InputError(f"read_pixels attachment must be in [0, {len(fb.attachments)}), got {shown(attachment)}")
    out = np.zeros((int(height), int(width), READ_FORMATS[format]), READ_TYPES[type])
    rows = slice(max(y, 0), min(y + height, fb.height))
    cols = slice(max(x, 0), min(x + width, fb.width))
    at = (slice(rows.start - y, rows.stop - y), slice(cols.start - x, cols.stop - x))
    if format == "depth_component":
        if type != "float":
            raise InputError(f"read_pixels depth_component takes type 'float' here (the stored depth), got {shown(type)}")
        out[at] = fb.depth[rows, cols][..., None]
        return out
    if format == "stencil_index":
        if fb.stencil is None:
            raise InputError(f"read_pixels stencil_index: {fb!r} has no stencil buffer (GL_INVALID_OPERATION)")
        out[at] = fb.stencil[rows, cols][..., None].astype(out.dtype)
        return out
    fmt = fb.color_formats[attachment]
    integer = COLOR_FORMATS[fmt][2] == "int"
    if integer != format.endswith("_integer") or (integer and type in ("unsigned_byte", "float")) \
            or (not integer and type in ("unsigned_int", "int")):
        raise InputError(f"read_pixels of a {fmt} attachment as {format}/{type}: GL reads integer attachments "
                         f"with an _integer format and type int or unsigned_int, the others with rgba... and "
                         f"unsigned_byte or float (GL_INVALID_OPERATION)")
    data = fb.attachments[attachment][rows, cols]
    full = np.zeros(data.shape[:2] + (4,), data.dtype)
    full[..., 3] = 1 if data.dtype != np.uint8 else 255
    full[..., :data.shape[2]] = data
    picked = full[..., _CHANNELS[format]]
    if integer:
        out[at] = picked.astype(out.dtype)
    elif type == "float":
        out[at] = _as_float(picked.reshape(-1, picked.shape[-1]), fmt).reshape(picked.shape)
    else:
        if data.dtype == np.uint8:
            out[at] = picked
        else:
            flat = np.zeros((picked.size // picked.shape[-1], 4), F32)
            flat[:, :picked.shape[-1]] = picked.reshape(-1, picked.shape[-1])
            out[at] = converted_color(flat, "rgba8", srgb_encode=False)[:, :picked.shape[-1]].reshape(picked.shape)
    return out

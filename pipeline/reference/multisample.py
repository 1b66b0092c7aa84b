"""Multisampled reference draws: llvmpipe draws into 4-sample textures, and every sample is read back.

GL reads a multisampled buffer only through a resolve; to compare each
sample, a second pass per sample s copies it with ``texelFetch(tex, pixel, s)``
from the multisample texture (colour, depth, and the stencil through
GL_DEPTH_STENCIL_TEXTURE_MODE = GL_STENCIL_INDEX) into single-sample float
and integer targets. A normalised depth's fetch is llvmpipe's float32(k) *
float32(1 / (2^bits - 1)) (gallivm's lp_build_unsigned_norm_to_float), up to
one step off k / (2^bits - 1) for 24 bits; the stored integer k is found back
exactly (:func:`stored_depth`). :func:`reference_depth_resolve` and :func:`reference_color_resolve` are
glBlitFramebuffer from the same multisampled framebuffer to a single-sample one, as llvmpipe does it.
"""

from __future__ import annotations

import ctypes
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass

import moderngl
import numpy as np

from pipeline.gl.draw import DrawCall
from pipeline.gl.framebuffer import COLOR_FORMATS, DEPTH_FORMATS, unorm_depth_value
from pipeline.reference.context import DEPTH_TEXTURES, gl_function, offscreen, reference_context
from pipeline.reference.defaults import reset_state
from pipeline.reference.draw import GLPass, _draw_pass
from pipeline.reference.fragment_state import clear_stencil, reset_fragment_state
from pipeline.reference.pixels import BLIT_BITS, blit_framebuffer, read_depth_stencil
from pipeline.textures.formats import FORMATS

SAMPLES = 4
_GL_TEXTURE_2D_MULTISAMPLE, _GL_FRAMEBUFFER = 0x9100, 0x8D40
_GL_DEPTH_ATTACHMENT, _GL_STENCIL_ATTACHMENT = 0x8D00, 0x8D20
_GL_DEPTH_STENCIL_TEXTURE_MODE, _GL_STENCIL_INDEX = 0x90EA, 0x1901
GL_COLOR_BUFFER_BIT, GL_DEPTH_BUFFER_BIT, GL_NEAREST = 0x4000, 0x0100, 0x2600

_QUAD = """#version 330 core
void main() {
    vec2 p = vec2(gl_VertexID == 1 ? 3.0 : -1.0, gl_VertexID == 2 ? 3.0 : -1.0);
    gl_Position = vec4(p, 0.0, 1.0);
}
"""
_FETCH = """#version 330 core
uniform sampler2DMS color;
uniform sampler2DMS depth;
uniform int sample_index;
layout(location = 0) out vec4 out_color;
layout(location = 1) out vec4 out_depth;
void main() {
    ivec2 p = ivec2(gl_FragCoord.xy);
    out_color = texelFetch(color, p, sample_index);
    out_depth = texelFetch(depth, p, sample_index);
}
"""
_FETCH_STENCIL = """#version 330 core
uniform usampler2DMS stencil;
uniform int sample_index;
layout(location = 0) out uint out_stencil;
void main() {
    out_stencil = texelFetch(stencil, ivec2(gl_FragCoord.xy), sample_index).r;
}
"""


@dataclass(frozen=True)
class ReferenceSamples:
    """Every sample llvmpipe drew, row 0 at the bottom: colour (H, W, 4, 4) uint8, depth (H, W, 4) float32 (of a
    normalised format: the stored integer k as k / (2^bits - 1), as Framebuffer.depth holds it)
    and, with a stencil format, stencil (H, W, 4) uint8."""

    color: np.ndarray
    depth: np.ndarray
    stencil: np.ndarray | None = None


def _multisample_texture(ctx: moderngl.Context, size: tuple[int, int], internal: int) -> moderngl.Texture:
    """A 4-sample texture of GL internal format ``internal`` (moderngl's own for the object, respecified)."""
    texture = ctx.texture(size, 4, samples=SAMPLES)
    bind = gl_function(ctx, "glBindTexture", None, ctypes.c_uint, ctypes.c_uint)
    storage = gl_function(ctx, "glTexImage2DMultisample", None, ctypes.c_uint, ctypes.c_int, ctypes.c_uint,
                          ctypes.c_int, ctypes.c_int, ctypes.c_ubyte)
    bind(_GL_TEXTURE_2D_MULTISAMPLE, texture.glo)
    storage(_GL_TEXTURE_2D_MULTISAMPLE, SAMPLES, internal, size[0], size[1], 1)
    bind(_GL_TEXTURE_2D_MULTISAMPLE, 0)
    return texture


@contextmanager
def multisampled(ctx: moderngl.Context, size: tuple[int, int], depth_format: str = "depth32f",
                 color_format: str = "rgba8") -> Iterator[tuple[moderngl.Framebuffer, moderngl.Texture,
                                                                moderngl.Texture]]:
    """A 4-sample framebuffer: a colour texture of ``color_format`` and a depth texture of ``depth_format`` (its
    stencil attached too where it has one), bound for the ``with`` block."""
    color = _multisample_texture(ctx, size, FORMATS[color_format].gl_enum)
    depth = _multisample_texture(ctx, size, DEPTH_TEXTURES[depth_format][0])
    fbo = ctx.framebuffer(color_attachments=[color])
    attach = gl_function(ctx, "glFramebufferTexture2D", None, ctypes.c_uint, ctypes.c_uint, ctypes.c_uint,
                         ctypes.c_uint, ctypes.c_int)
    try:
        fbo.use()
        attach(_GL_FRAMEBUFFER, _GL_DEPTH_ATTACHMENT, _GL_TEXTURE_2D_MULTISAMPLE, depth.glo, 0)
        if DEPTH_TEXTURES[depth_format][3]:
            attach(_GL_FRAMEBUFFER, _GL_STENCIL_ATTACHMENT, _GL_TEXTURE_2D_MULTISAMPLE, depth.glo, 0)
        yield fbo, color, depth
    finally:
        ctx.detect_framebuffer(0).use()
        fbo.release()
        color.release()
        depth.release()


def stored_depth(fetched: np.ndarray, bits: int) -> np.ndarray:
    """The depth llvmpipe stores, as the floats k / (2^bits - 1) the Framebuffer holds, from what texelFetch
    of a ``bits``-bit normalised depth texture gives, float32(k) * float32(1 / (2^bits - 1)): the k next to
    round(fetched * (2^bits - 1)) that gives it (one to one: consecutive k differ by more than a float32
    step, except 2^24 - 2 and 2^24 - 1, which both give 1.0, taken as the latter); ``bits`` 0 (float): as is."""
    if not bits:
        return fetched
    top = (1 << bits) - 1

    def gives(k: np.ndarray) -> np.ndarray:
        return np.clip(k, 0, top).astype(np.float32) * np.float32(1 / top) == fetched

    guess = np.clip(np.rint(fetched.astype(np.float64) * top).astype(np.int64), 0, top)
    k = np.where(gives(guess), guess, np.where(gives(guess - 1), guess - 1, guess + 1))
    return unorm_depth_value(np.clip(k, 0, top), bits)


def _read_samples(ctx: moderngl.Context, size: tuple[int, int], color: moderngl.Texture, depth: moderngl.Texture,
                  stencil: bool, depth_bits: int = 0) -> ReferenceSamples:
    """Every sample of the multisample textures, copied out one sample index at a time."""
    w, h = size
    out_color = np.empty((h, w, SAMPLES, 4), np.uint8)
    out_depth = np.empty((h, w, SAMPLES), np.float32)
    out_stencil = np.empty((h, w, SAMPLES), np.uint8) if stencil else None
    reset_state(ctx)
    reset_fragment_state(ctx)
    fetch = ctx.program(vertex_shader=_QUAD, fragment_shader=_FETCH)
    fetch_stencil = ctx.program(vertex_shader=_QUAD, fragment_shader=_FETCH_STENCIL) if stencil else None
    vao = ctx.vertex_array(fetch, [])
    tex_parameter = gl_function(ctx, "glTexParameteri", None, ctypes.c_uint, ctypes.c_uint, ctypes.c_int)
    bind = gl_function(ctx, "glBindTexture", None, ctypes.c_uint, ctypes.c_uint)
    try:
        color.use(0)
        depth.use(1)
        fetch["color"], fetch["depth"] = 0, 1
        for s in range(SAMPLES):
            fetch["sample_index"] = s
            with offscreen(ctx, size, [(4, "f4"), (4, "f4")]) as fbo:
                ctx.viewport = (0, 0, w, h)
                vao.render(moderngl.TRIANGLES, vertices=3)
                c = np.frombuffer(fbo.read(components=4, attachment=0, dtype="f4"), np.float32).reshape(h, w, 4)
                d = np.frombuffer(fbo.read(components=4, attachment=1, dtype="f4"), np.float32).reshape(h, w, 4)
            out_color[:, :, s] = np.rint(c * 255).astype(np.uint8)
            out_depth[:, :, s] = stored_depth(d[..., 0], depth_bits)
        if fetch_stencil is not None:
            svao = ctx.vertex_array(fetch_stencil, [])
            depth.use(2)
            bind(_GL_TEXTURE_2D_MULTISAMPLE, depth.glo)
            tex_parameter(_GL_TEXTURE_2D_MULTISAMPLE, _GL_DEPTH_STENCIL_TEXTURE_MODE, _GL_STENCIL_INDEX)
            fetch_stencil["stencil"] = 2
            for s in range(SAMPLES):
                fetch_stencil["sample_index"] = s
                with offscreen(ctx, size, [(1, "u4")]) as fbo:
                    ctx.viewport = (0, 0, w, h)
                    svao.render(moderngl.TRIANGLES, vertices=3)
                    v = np.frombuffer(fbo.read(components=1, attachment=0, dtype="u4"), np.uint32).reshape(h, w)
                out_stencil[:, :, s] = v.astype(np.uint8)  # type: ignore[index]
            svao.release()
    finally:
        vao.release()
        fetch.release()
        if fetch_stencil is not None:
            fetch_stencil.release()
    return ReferenceSamples(out_color, out_depth, out_stencil)


def reference_samples(size: tuple[int, int], calls: Sequence[DrawCall], clear_color=(0.0, 0.0, 0.0, 1.0),
                      clear_depth: float = 1.0, depth_format: str = "depth32f", clear_stencil_value: int = 0,
                      ctx: moderngl.Context | None = None, resolve: bool = False,
                      rects: tuple[tuple[int, int, int, int], tuple[int, int, int, int]] | None = None
                      ) -> tuple[ReferenceSamples, np.ndarray | None]:
    """Every sample of the draw ``calls`` into a 4-sample RGBA8 framebuffer with a ``depth_format`` depth buffer,
    as llvmpipe draws them; with ``resolve``, also the colour resolved by glBlitFramebuffer (of ``rects``, source
    and destination (x0, y0, x1, y1); default the whole framebuffer) into a single-sample RGBA8 framebuffer
    cleared to 0, (H, W, 4) uint8."""
    ctx = ctx or reference_context()
    reset_state(ctx)
    reset_fragment_state(ctx)
    stencil = DEPTH_TEXTURES[depth_format][3]
    resolved = None
    with multisampled(ctx, size, depth_format) as (fbo, color, depth):
        _clear_and_draw(ctx, fbo, size, calls, clear_color, clear_depth, stencil, clear_stencil_value)
        if resolve:
            with offscreen(ctx, size, [(4, "f1")]) as single:
                single.clear(0.0, 0.0, 0.0, 0.0)
                src_rect, dst_rect = rects or ((0, 0, *size), (0, 0, *size))
                blit_framebuffer(ctx, fbo, single, src_rect, dst_rect, GL_COLOR_BUFFER_BIT, GL_NEAREST)
                single.use()
                resolved = np.frombuffer(single.read(components=4), np.uint8).reshape(size[1], size[0], 4).copy()
        samples = _read_samples(ctx, size, color, depth, stencil, DEPTH_FORMATS[depth_format][0])
    reset_fragment_state(ctx)
    return samples, resolved


def reference_depth_resolve(size: tuple[int, int], calls: Sequence[DrawCall], clear_depth: float = 1.0,
                            depth_format: str = "depth32f", clear_stencil_value: int = 0,
                            ctx: moderngl.Context | None = None) -> tuple[np.ndarray, np.ndarray | None]:
    """The draw ``calls`` into a 4-sample framebuffer as :func:`reference_samples` draws them, then its depth (and
    stencil) resolved by glBlitFramebuffer into a single-sample one of ``depth_format``: (depth, stencil) as
    :class:`pipeline.gl.Framebuffer` stores them."""
    ctx = ctx or reference_context()
    reset_state(ctx)
    reset_fragment_state(ctx)
    stencil = DEPTH_TEXTURES[depth_format][3]
    bits = BLIT_BITS["depth"] | (BLIT_BITS["stencil"] if stencil else 0)
    with multisampled(ctx, size, depth_format) as (fbo, _, _):
        _clear_and_draw(ctx, fbo, size, calls, (0.0, 0.0, 0.0, 1.0), clear_depth, stencil, clear_stencil_value)
        with offscreen(ctx, size, depth=True, depth_format=depth_format) as single:
            blit_framebuffer(ctx, fbo, single, (0, 0, *size), (0, 0, *size), bits, GL_NEAREST)
            single.use()
            out = read_depth_stencil(ctx, size, depth_format)
    reset_fragment_state(ctx)
    return out


def reference_color_resolve(size: tuple[int, int], calls: Sequence[DrawCall], color_format: str,
                            target_format: str, clear_color=(0.0, 0.0, 0.0, 1.0),
                            ctx: moderngl.Context | None = None) -> np.ndarray:
    """The draw ``calls`` into a 4-sample framebuffer of colour format ``color_format``, resolved by
    glBlitFramebuffer into a single-sample one of the float ``target_format`` cleared to 0: (H, W, components)
    float32, row 0 at the bottom."""
    ctx = ctx or reference_context()
    reset_state(ctx)
    reset_fragment_state(ctx)
    components = COLOR_FORMATS[target_format][0]
    with multisampled(ctx, size, color_format=color_format) as (fbo, _, _):
        _clear_and_draw(ctx, fbo, size, calls, clear_color, 1.0, False, 0)
        with offscreen(ctx, size, [(components, "f4")]) as single:
            single.clear(0.0, 0.0, 0.0, 0.0)
            blit_framebuffer(ctx, fbo, single, (0, 0, *size), (0, 0, *size), GL_COLOR_BUFFER_BIT, GL_NEAREST)
            single.use()
            out = np.frombuffer(single.read(components=components, dtype="f4"), np.float32)
    reset_fragment_state(ctx)
    return out.reshape(size[1], size[0], components).copy()


def _clear_and_draw(ctx: moderngl.Context, fbo: moderngl.Framebuffer, size: tuple[int, int],
                    calls: Sequence[DrawCall], clear_color, clear_depth: float, stencil: bool,
                    clear_stencil_value: int) -> None:
    """Clear the bound 4-sample ``fbo`` (colour, depth, and the stencil where it has one) and draw ``calls``
    into it."""
    fbo.clear(*clear_color)
    clear_depth_buffer(ctx, clear_depth)       # moderngl clears only the depth attachments it made
    if stencil:
        clear_stencil(ctx, clear_stencil_value)
    for call in calls:
        _draw_pass(ctx, fbo, size, 1, GLPass.of(call))


def clear_depth_buffer(ctx: moderngl.Context, depth: float) -> None:
    """glClearDepth and glClear(GL_DEPTH_BUFFER_BIT) of the bound framebuffer, depth writes on."""
    gl_function(ctx, "glDepthMask", None, ctypes.c_ubyte)(1)
    gl_function(ctx, "glClearDepth", None, ctypes.c_double)(depth)
    gl_function(ctx, "glClear", None, ctypes.c_uint)(GL_DEPTH_BUFFER_BIT)

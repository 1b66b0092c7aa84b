"""The per-fragment state of a reference draw that moderngl does not wrap, set with raw GL calls.

Scissor, stencil, polygon offset, depth clamp, the blend colour, logic ops
and sRGB writes (:class:`pipeline.gl.state.RenderState`'s fields of those
names); and the stencil buffer's clear and read-back. Every capability is set on or off for each pass, so a
pass never inherits the one before it.
"""

from __future__ import annotations

import ctypes

import moderngl
import numpy as np

from pipeline.gl.state import DEPTH_FUNCS, LOGIC_OPS, RenderState, Stencil
from pipeline.reference.context import GLCalls, gl_calls

GL_SCISSOR_TEST, GL_STENCIL_TEST = 0x0C11, 0x0B90
# GL_POLYGON_OFFSET_FILL, _LINE and _POINT, by the polygon mode each enables the offset for.
POLYGON_OFFSET_CAPS = {"fill": 0x8037, "line": 0x2A02, "point": 0x2A01}
GL_DEPTH_CLAMP, GL_COLOR_LOGIC_OP, GL_FRAMEBUFFER_SRGB = 0x864F, 0x0BF2, 0x8DB9
GL_FRONT, GL_BACK, GL_FRONT_AND_BACK = 0x0404, 0x0405, 0x0408
GL_STENCIL_BUFFER_BIT = 0x0400
GL_MULTISAMPLE, GL_SAMPLE_ALPHA_TO_COVERAGE, GL_SAMPLE_ALPHA_TO_ONE = 0x809D, 0x809E, 0x809F
GL_SAMPLE_COVERAGE, GL_SAMPLE_MASK, GL_SAMPLE_SHADING = 0x80A0, 0x8E51, 0x8C36
_FUNCS = {name: 0x0200 + i for i, name in enumerate(DEPTH_FUNCS)}           # GL_NEVER ... GL_ALWAYS
STENCIL_OPS = {"keep": 0x1E00, "zero": 0, "replace": 0x1E01, "incr": 0x1E02, "decr": 0x1E03,
               "invert": 0x150A, "incr_wrap": 0x8507, "decr_wrap": 0x8508}
_LOGIC_OPS = {name: 0x1500 + i for i, name in enumerate(LOGIC_OPS)}          # GL_CLEAR ... GL_SET
BLEND_FACTORS = {"constant_color": 0x8001, "one_minus_constant_color": 0x8002, "constant_alpha": 0x8003,
                 "one_minus_constant_alpha": 0x8004, "src_alpha_saturate": 0x0308}

def _set(gl: GLCalls, cap: int, on: bool) -> None:
    (gl.enable if on else gl.disable)(cap)


def _stencil_face(gl: GLCalls, face: int, s: Stencil) -> None:
    gl.stencil_func(face, _FUNCS[s.func], s.ref, s.value_mask)
    gl.stencil_op(face, STENCIL_OPS[s.sfail], STENCIL_OPS[s.dpfail], STENCIL_OPS[s.dppass])
    gl.stencil_mask(face, s.write_mask)


def apply_fragment_state(ctx: moderngl.Context, state: RenderState) -> None:
    """Set (or turn off) every piece of ``state``'s per-fragment state moderngl does not set; after fbo.use(),
    which sets moderngl's own scissor."""
    gl = gl_calls(ctx)
    _set(gl, GL_SCISSOR_TEST, state.scissor is not None)
    if state.scissor is not None:
        gl.scissor(*state.scissor)
    _set(gl, GL_STENCIL_TEST, state.stencil is not None)
    if state.stencil is not None:
        _stencil_face(gl, GL_FRONT, state.stencil)
        _stencil_face(gl, GL_BACK, state.back_stencil)  # type: ignore[arg-type]
    for polygon_mode, cap in POLYGON_OFFSET_CAPS.items():
        _set(gl, cap, state.polygon_offset is not None and polygon_mode in state.polygon_offset_modes)
    gl.polygon_offset(*(state.polygon_offset or (0.0, 0.0)))
    _set(gl, GL_DEPTH_CLAMP, state.depth_clamp)
    gl.blend_color(*state.blend_color)
    _set(gl, GL_COLOR_LOGIC_OP, state.logic_op is not None)
    gl.logic_op(_LOGIC_OPS[state.logic_op or "copy"])
    _set(gl, GL_FRAMEBUFFER_SRGB, state.framebuffer_srgb)


def apply_multisample_state(ctx: moderngl.Context, state: RenderState) -> None:
    """GL_MULTISAMPLE, GL_SAMPLE_COVERAGE, GL_SAMPLE_ALPHA_TO_COVERAGE/ONE and GL_SAMPLE_MASK of ``state``, each
    set on or off."""
    gl = gl_calls(ctx)
    _set(gl, GL_MULTISAMPLE, state.multisample)
    for cap, on in ((GL_SAMPLE_ALPHA_TO_COVERAGE, state.alpha_to_coverage),
                    (GL_SAMPLE_ALPHA_TO_ONE, state.alpha_to_one),
                    (GL_SAMPLE_COVERAGE, state.sample_coverage is not None),
                    (GL_SAMPLE_MASK, state.sample_mask is not None),
                    (GL_SAMPLE_SHADING, state.min_sample_shading is not None)):
        _set(gl, cap, on)
    value, invert = state.sample_coverage or (1.0, False)
    gl.sample_coverage(value, int(invert))
    mask = 0xFFFFFFFF if state.sample_mask is None else state.sample_mask
    gl.sample_mask(0, mask)
    gl.min_sample_shading(0.0 if state.min_sample_shading is None else state.min_sample_shading)


# Colour formats (pipeline.gl.framebuffer's names) as moderngl textures: (components, dtype[, internal format]).
COLOR_TEXTURES = {"rgba8": (4, "f1"), "srgb8_alpha8": (4, "f1", 0x8C43), "r8": (1, "f1"), "rg8": (2, "f1"),
                  "rgba16f": (4, "f2"), "rgba32f": (4, "f4"), "r32f": (1, "f4"), "rg32f": (2, "f4"),
                  "r32i": (1, "i4"), "rgba32i": (4, "i4"), "r32ui": (1, "u4"), "rgba32ui": (4, "u4")}
_GL_COLOR_ATTACHMENT0, _GL_NONE, _GL_BLEND = 0x8CE0, 0, 0x0BE2


def apply_draw_buffers(ctx: moderngl.Context, state: RenderState, attachments: int, factors: dict[str, int],
                       equations: dict[str, int]) -> None:
    """glDrawBuffers, and glColorMaski and glEnablei/glBlendFunci per draw buffer where the state gives them
    (after fbo.use(), which sets moderngl's own draw buffers and masks)."""
    gl = gl_calls(ctx)
    count = len(state.draw_buffers) if state.draw_buffers is not None else attachments
    if state.draw_buffers is not None:
        bufs = (ctypes.c_uint * count)(*(_GL_NONE if state.draw_buffer(i, attachments) is None
                                         else _GL_COLOR_ATTACHMENT0 + state.draw_buffer(i, attachments)
                                         for i in range(count)))
        gl.draw_buffers(count, ctypes.addressof(bufs))
    for i in range(count):
        if state.color_masks is not None:
            gl.color_maski(i, *(int(c) for c in state.buffer_color_mask(i)))
        if state.blends is not None:
            b = state.buffer_blend(i)
            (gl.enablei if b is not None else gl.disablei)(_GL_BLEND, i)
            if b is not None:
                gl.blend_funci(i, factors[b.src_rgb], factors[b.dst_rgb], factors[b.src_alpha], factors[b.dst_alpha])
                gl.blend_equationi(i, equations[b.equation_rgb], equations[b.equation_alpha])


def reset_fragment_state(ctx: moderngl.Context) -> None:
    """GL's initial values of the state :func:`apply_fragment_state` sets (the capabilities are off:
    pipeline.reference.defaults turns them off)."""
    gl = gl_calls(ctx)
    _stencil_face(gl, GL_FRONT_AND_BACK, Stencil(write_mask=0xFFFFFFFF, value_mask=0xFFFFFFFF))
    gl.logic_op(_LOGIC_OPS["copy"])
    gl.clear_stencil(0)


def clear_stencil(ctx: moderngl.Context, value: int) -> None:
    """glClearStencil and glClear of the bound framebuffer's stencil buffer, all its bits written."""
    gl = gl_calls(ctx)
    gl.stencil_mask(GL_FRONT_AND_BACK, 0xFFFFFFFF)
    gl.clear_stencil(value)
    gl.clear(GL_STENCIL_BUFFER_BIT)


def read_stencil(ctx: moderngl.Context, size: tuple[int, int]) -> np.ndarray:
    """The bound framebuffer's stencil buffer (H, W) uint8, row 0 at the bottom."""
    gl = gl_calls(ctx)
    out = np.zeros((size[1], size[0]), np.uint8)
    gl.pixel_store(0x0D05, 1)                          # GL_PACK_ALIGNMENT
    gl.read_pixels(0, 0, size[0], size[1], 0x1901, 0x1401, out.ctypes.data)   # GL_STENCIL_INDEX, UNSIGNED_BYTE
    gl.pixel_store(0x0D05, 4)
    return out

"""GL's initial values for every piece of context state a reference draw relies on, set before each one.

The reference context is one per process and shared by every caller (a
test suite's worker runs hundreds of draws on it). Whatever a caller leaves
set, through moderngl or a raw GL call, must not change the next draw:
moderngl sets only what it wraps and skips what its own cache says is set
already, so :func:`reset_state` puts the rest back with raw GL calls
(OpenGL 4.6 core, tables 23.x: the initial values).
"""

from __future__ import annotations

import moderngl

from pipeline.reference.context import gl_calls

# Capabilities off by default (glIsEnabled): scissor, stencil, logic op, polygon offset (fill, line, point),
# rasterizer discard, primitive restart (both), sRGB writes, sample coverage, alpha-to-coverage and -to-one,
# sample shading, depth clamp, line and polygon smoothing, and seamless cube maps (which moderngl turns on
# when it makes a context: off, each face is filtered on its own, as pipeline.textures.sampling does).
_OFF = (0x0C11, 0x0B90, 0x0BF2, 0x8037, 0x2A02, 0x2A01, 0x8C89, 0x8F9D, 0x8D69, 0x8DB9, 0x80A0, 0x809E,
        0x809F, 0x8C36, 0x864F, 0x0B20, 0x0B41, 0x884F)
_ON = (0x0BD0, 0x809D)                          # dither, multisample
# glPixelStorei: swap bytes, LSB first, row length, image height, skip rows, pixels, images (0), alignment (4),
# for unpacking (uploads) and packing (read-backs).
_UNPACK = (0x0CF0, 0x0CF1, 0x0CF2, 0x806E, 0x0CF3, 0x0CF4, 0x806D)
_PACK = (0x0D00, 0x0D01, 0x0D02, 0x806C, 0x0D03, 0x0D04, 0x806B)
_UNPACK_ALIGNMENT, _PACK_ALIGNMENT = 0x0CF5, 0x0D05
_PIXEL_PACK_BUFFER, _PIXEL_UNPACK_BUFFER = 0x88EB, 0x88EC
_TEXTURE0, _FRONT_AND_BACK, _FILL, _LAST_VERTEX_CONVENTION = 0x84C0, 0x0408, 0x1B02, 0x8E4E
_CLAMP_READ_COLOR, _FIXED_ONLY = 0x891C, 0x891D
_TRANSFORM_FEEDBACK = 0x8E22


def reset_state(ctx: moderngl.Context) -> None:
    """Put back GL's initial values of the state a draw, an upload or a read-back reads but moderngl does not set."""
    gl = gl_calls(ctx)
    for cap in _OFF:
        gl.disable(cap)
    for cap in _ON:
        gl.enable(cap)
    for pname in _UNPACK + _PACK:
        gl.pixel_store(pname, 0)
    gl.pixel_store(_UNPACK_ALIGNMENT, 4)
    gl.pixel_store(_PACK_ALIGNMENT, 4)
    gl.bind_buffer(_PIXEL_UNPACK_BUFFER, 0)
    gl.bind_buffer(_PIXEL_PACK_BUFFER, 0)
    for unit in range(gl.units):            # a sampler object would override the texture's own parameters
        gl.bind_sampler(unit, 0)
    gl.active_texture(_TEXTURE0)
    gl.polygon_mode(_FRONT_AND_BACK, _FILL)
    gl.polygon_offset(0.0, 0.0)
    gl.provoking_vertex(_LAST_VERTEX_CONVENTION)
    gl.blend_color(0.0, 0.0, 0.0, 0.0)
    gl.clamp_color(_CLAMP_READ_COLOR, _FIXED_ONLY)
    gl.bind_transform_feedback(_TRANSFORM_FEEDBACK, 0)

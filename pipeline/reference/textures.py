"""A :class:`pipeline.Texture` made on the reference GL with the GL calls it stands for.

glTexImage per level (or level 0 and glGenerateMipmap, so that llvmpipe
makes its own mipmaps) and glTexParameter for every piece of sampler
state, through raw GL entry points: moderngl wraps only some targets,
formats and parameters.
"""

from __future__ import annotations

import ctypes
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from ctypes import c_float, c_int, c_uint, c_void_p

import moderngl
import numpy as np

from pipeline.reference.context import gl_function
from pipeline.textures.formats import Format
from pipeline.textures.texture import IDENTITY_SWIZZLE, Texture

_TARGETS = {"1d": 0x0DE0, "2d": 0x0DE1, "3d": 0x806F, "cube": 0x8513, "2d_array": 0x8C1A, "1d_array": 0x8C18,
            "rect": 0x84F5, "buffer": 0x8C2A}
_CUBE_POSITIVE_X = 0x8515
_FILTERS = {"nearest": 0x2600, "linear": 0x2601, "nearest_mipmap_nearest": 0x2700,
            "linear_mipmap_nearest": 0x2701, "nearest_mipmap_linear": 0x2702, "linear_mipmap_linear": 0x2703}
_WRAPS = {"repeat": 0x2901, "clamp_to_edge": 0x812F, "clamp_to_border": 0x812D, "mirrored_repeat": 0x8370}
_COMPARE_FUNCS = {"never": 0x0200, "less": 0x0201, "equal": 0x0202, "lequal": 0x0203, "greater": 0x0204,
                  "notequal": 0x0205, "gequal": 0x0206, "always": 0x0207}
_MIN_FILTER, _MAG_FILTER, _WRAP_S, _WRAP_T, _WRAP_R = 0x2801, 0x2800, 0x2802, 0x2803, 0x8072
_BORDER_COLOR, _MIN_LOD, _MAX_LOD, _BASE_LEVEL, _MAX_LEVEL, _LOD_BIAS = 0x1004, 0x813A, 0x813B, 0x813C, 0x813D, 0x8501
_COMPARE_MODE, _COMPARE_FUNC, _COMPARE_REF_TO_TEXTURE = 0x884C, 0x884D, 0x884E
_UNPACK_ALIGNMENT, _TEXTURE0 = 0x0CF5, 0x84C0
_CUBE_MAP_SEAMLESS = 0x884F          # ARB_seamless_cubemap_per_texture: a texture parameter too
# (components, integer?) -> pixel transfer format; dtype -> pixel transfer type; packed layouts -> both.
_PIXEL_FORMATS = {(1, False): 0x1903, (2, False): 0x8227, (3, False): 0x1907, (4, False): 0x1908,
                  (1, True): 0x8D94, (2, True): 0x8228, (3, True): 0x8D98, (4, True): 0x8D99}
_DEPTH_COMPONENT = 0x1902
_PIXEL_TYPES = {"i1": 0x1400, "u1": 0x1401, "i2": 0x1402, "u2": 0x1403, "i4": 0x1404, "u4": 0x1405, "f4": 0x1406,
                "f2": 0x140B}
_PACKED = {("rgb10_a2", False): (0x1908, 0x8368), ("rgb10_a2", True): (0x8D99, 0x8368),   # _2_10_10_10_REV
           ("r11f_g11f_b10f", False): (0x1907, 0x8C3B), ("rgb9_e5", False): (0x1907, 0x8C3E),
           ("depth24_stencil8", False): (0x84F9, 0x84FA)}                                  # DEPTH_STENCIL, _24_8
_SWIZZLE_RGBA = 0x8E46
_SWIZZLES = {"red": 0x1903, "green": 0x1904, "blue": 0x1905, "alpha": 0x1906, "zero": 0, "one": 1}


class _GL:
    """The raw entry points used here, looked up once per context."""

    def __init__(self, ctx: moderngl.Context) -> None:
        f = lambda name, *args: gl_function(ctx, name, None, *args)
        self.gen = f("glGenTextures", c_int, ctypes.POINTER(c_uint))
        self.delete = f("glDeleteTextures", c_int, ctypes.POINTER(c_uint))
        self.active = f("glActiveTexture", c_uint)
        self.bind = f("glBindTexture", c_uint, c_uint)
        self.pixel_store = f("glPixelStorei", c_uint, c_int)
        self.image1d = f("glTexImage1D", c_uint, c_int, c_int, c_int, c_int, c_uint, c_uint, c_void_p)
        self.image2d = f("glTexImage2D", c_uint, c_int, c_int, c_int, c_int, c_int, c_uint, c_uint, c_void_p)
        self.image3d = f("glTexImage3D", c_uint, c_int, c_int, c_int, c_int, c_int, c_int, c_uint, c_uint, c_void_p)
        self.parameter_i = f("glTexParameteri", c_uint, c_uint, c_int)
        self.parameter_f = f("glTexParameterf", c_uint, c_uint, c_float)
        self.parameter_fv = f("glTexParameterfv", c_uint, c_uint, ctypes.POINTER(c_float))
        self.parameter_iv = f("glTexParameteriv", c_uint, c_uint, ctypes.POINTER(c_int))
        self.parameter_iiv = f("glTexParameterIiv", c_uint, c_uint, ctypes.POINTER(c_int))
        self.parameter_iuiv = f("glTexParameterIuiv", c_uint, c_uint, ctypes.POINTER(c_uint))
        self.generate_mipmap = f("glGenerateMipmap", c_uint)
        self.buffer = f("glTexBuffer", c_uint, c_uint, c_uint)
        self.finish = f("glFinish")


_gl_cache: dict[int, _GL] = {}
# The buffer object behind each buffer texture, by (context, texture name): released with the texture.
_buffers: dict[tuple[int, int], moderngl.Buffer] = {}


def _gl(ctx: moderngl.Context) -> _GL:
    """The entry points of ``ctx``, looked up on its first use."""
    gl = _gl_cache.get(id(ctx))
    if gl is None:
        gl = _gl_cache[id(ctx)] = _GL(ctx)
    return gl


# Textures that live on a context across draws (render to texture): (context, texture) -> GL name. A draw
# sampling one binds that name instead of making the texture again, and does not delete it.
_resident: dict[tuple[int, int], int] = {}


@contextmanager
def resident(ctx: moderngl.Context, textures: Sequence[Texture]) -> Iterator[dict[int, int]]:
    """Make each texture on ``ctx`` once, for the ``with`` block: draws that sample it sample that GL texture,
    so what a framebuffer renders into it is what the next draw reads. Yields id(texture) -> GL name."""
    names: dict[int, int] = {}
    try:
        for texture in textures:
            if id(texture) not in names:
                names[id(texture)] = bind_texture(ctx, texture, 0)
                _resident[(id(ctx), id(texture))] = names[id(texture)]
        yield names
    finally:
        for key, name in names.items():
            del _resident[(id(ctx), key)]
            delete(ctx, name)


def bind_texture(ctx: moderngl.Context, texture: Texture, unit: int) -> int:
    """Make ``texture`` on ``ctx``, bound to texture unit ``unit``; returns its GL name (see :func:`delete`).
    A :func:`resident` texture is bound as it is, not made again."""
    gl = _gl(ctx)
    target = _TARGETS[texture.target]
    name = c_uint(_resident.get((id(ctx), id(texture)), 0))
    if name.value:
        gl.active(_TEXTURE0 + unit)
        gl.bind(target, name.value)
        gl.active(_TEXTURE0)
        return name.value
    gl.gen(1, ctypes.byref(name))
    gl.active(_TEXTURE0 + unit)
    gl.bind(target, name.value)
    gl.pixel_store(_UNPACK_ALIGNMENT, 1)
    fmt = texture.fmt
    if texture.target == "buffer":          # glTexBuffer: the texels are a buffer object's bytes, no sampler state
        data = _buffers[(id(ctx), name.value)] = ctx.buffer(np.ascontiguousarray(texture.raw[0]).tobytes())
        gl.buffer(target, fmt.gl_enum, data.glo)
        gl.active(_TEXTURE0)
        return name.value
    generate = texture.generated
    for level, raw in enumerate(texture.raw[:1] if generate else texture.raw):
        _upload(gl, texture.target, target, level, fmt.gl_enum, *_transfer(fmt, raw))
    if generate:
        gl.generate_mipmap(target)
        # llvmpipe makes the levels with a blit its rasteriser threads finish later; a vertex shader samples
        # on the drawing thread without waiting for them (Mesa 22.3), so under load it read unfinished
        # levels (zeros). Wait for the blit.
        gl.finish()
    gl.parameter_i(target, _MIN_FILTER, _FILTERS[texture.min_filter])
    gl.parameter_i(target, _MAG_FILTER, _FILTERS[texture.mag_filter])
    for pname, wrap in zip((_WRAP_S, _WRAP_T, _WRAP_R), texture.wrap):
        gl.parameter_i(target, pname, _WRAPS[wrap])
    border = texture.border_color
    if fmt.kind == "int":
        gl.parameter_iiv(target, _BORDER_COLOR, (c_int * 4)(*border.tolist()))
    elif fmt.kind == "uint":
        gl.parameter_iuiv(target, _BORDER_COLOR, (c_uint * 4)(*border.tolist()))
    else:
        gl.parameter_fv(target, _BORDER_COLOR, (c_float * 4)(*border.tolist()))
    gl.parameter_i(target, _BASE_LEVEL, texture.base_level)
    gl.parameter_i(target, _MAX_LEVEL, texture.max_level)
    gl.parameter_f(target, _MIN_LOD, texture.min_lod)
    gl.parameter_f(target, _MAX_LOD, texture.max_lod)
    gl.parameter_f(target, _LOD_BIAS, texture.lod_bias)
    gl.parameter_i(target, _COMPARE_MODE, _COMPARE_REF_TO_TEXTURE if texture.compare_mode != "none" else 0)
    gl.parameter_i(target, _COMPARE_FUNC, _COMPARE_FUNCS[texture.compare_func])
    if texture.target == "cube":
        gl.parameter_i(target, _CUBE_MAP_SEAMLESS, int(texture.cube_map_seamless))
    if texture.swizzle != IDENTITY_SWIZZLE:
        gl.parameter_iv(target, _SWIZZLE_RGBA, (c_int * 4)(*(_SWIZZLES[s] for s in texture.swizzle)))
    gl.active(_TEXTURE0)
    return name.value


def _transfer(fmt: Format, raw: np.ndarray) -> tuple[int, int, np.ndarray]:
    """glTexImage's (pixel format, pixel type, data) for a level, so that GL stores the texels given
    unchanged: packed words with their packed type; 24-bit depth as GL_UNSIGNED_INT with its bits
    replicated into the low byte (v << 8 | v >> 16: v / (2^24 - 1) as a 32-bit fraction, which GL's
    conversion to 24 bits gives back as v however it rounds)."""
    if fmt.packing:
        pixel_format, pixel_type = _PACKED[(fmt.packing, fmt.integer)]
        return pixel_format, pixel_type, raw
    pixel_type = _PIXEL_TYPES[raw.dtype.str[1:]]
    if fmt.kind == "depth":
        if fmt.bits == 24:
            raw = (raw << np.uint32(8)) | (raw >> np.uint32(16))
        return _DEPTH_COMPONENT, pixel_type, raw
    return _PIXEL_FORMATS[(fmt.components, fmt.integer)], pixel_type, raw


def delete(ctx: moderngl.Context, name: int) -> None:
    """glDeleteTextures for a name :func:`bind_texture` made (and the buffer object of a buffer texture); a
    :func:`resident` texture stays until its ``with`` block ends."""
    if name in _resident.values():
        return
    _gl(ctx).delete(1, ctypes.byref(c_uint(name)))
    data = _buffers.pop((id(ctx), name), None)
    if data is not None:
        data.release()


def _upload(gl: _GL, kind: str, target: int, level: int, internal: int, pixel_format: int, pixel_type: int,
            raw: np.ndarray) -> None:
    """glTexImage1D/2D/3D of one level (each face of a cube map)."""
    data = np.ascontiguousarray(raw)
    layers, h, w = data.shape[:3]
    if kind == "1d":
        gl.image1d(target, level, internal, w, 0, pixel_format, pixel_type, data.ctypes.data)
    elif kind == "1d_array":                 # the layers are the image's rows
        gl.image2d(target, level, internal, w, layers, 0, pixel_format, pixel_type, data.ctypes.data)
    elif kind in ("2d", "rect"):
        gl.image2d(target, level, internal, w, h, 0, pixel_format, pixel_type, data.ctypes.data)
    elif kind == "cube":
        for face in range(6):
            face_data = np.ascontiguousarray(data[face])
            gl.image2d(_CUBE_POSITIVE_X + face, level, internal, w, h, 0, pixel_format, pixel_type,
                       face_data.ctypes.data)
    else:
        gl.image3d(target, level, internal, w, h, layers, 0, pixel_format, pixel_type, data.ctypes.data)

"""glBlitFramebuffer and glReadPixels on the reference GL (llvmpipe), for :mod:`pipeline.gl.pixels` to be
diffed against."""

from __future__ import annotations

import ctypes

import moderngl
import numpy as np

from pipeline.gl.framebuffer import unorm_depth_bits, unorm_depth_value
from pipeline.reference.context import gl_calls, gl_function, offscreen, reference_context
from pipeline.reference.defaults import reset_state

_GL_READ_FRAMEBUFFER, _GL_DRAW_FRAMEBUFFER = 0x8CA8, 0x8CA9
BLIT_BITS = {"color": 0x4000, "depth": 0x0100, "stencil": 0x0400}
FILTERS = {"nearest": 0x2600, "linear": 0x2601}


def blit_framebuffer(ctx: moderngl.Context, src: moderngl.Framebuffer, dst: moderngl.Framebuffer,
                     src_rect: tuple[int, int, int, int], dst_rect: tuple[int, int, int, int], mask: int,
                     gl_filter: int) -> None:
    """glBlitFramebuffer from ``src`` to ``dst``, rectangles as (x0, y0, x1, y1)."""
    bind = gl_function(ctx, "glBindFramebuffer", None, ctypes.c_uint, ctypes.c_uint)
    blit = gl_function(ctx, "glBlitFramebuffer", None, *([ctypes.c_int] * 8), ctypes.c_uint, ctypes.c_uint)
    bind(_GL_READ_FRAMEBUFFER, src.glo)
    bind(_GL_DRAW_FRAMEBUFFER, dst.glo)
    blit(*src_rect, *dst_rect, mask, gl_filter)
    bind(_GL_READ_FRAMEBUFFER, 0)
    bind(_GL_DRAW_FRAMEBUFFER, 0)


def reference_blit(src: np.ndarray, dst_size: tuple[int, int], src_rect: tuple[int, int, int, int],
                   dst_rect: tuple[int, int, int, int], filter: str = "nearest", clear=(0.0, 0.0, 0.0, 0.0),
                   ctx: moderngl.Context | None = None) -> np.ndarray:
    """llvmpipe's glBlitFramebuffer of the RGBA8 (uint8) or RGBA32I (int32) colour ``src`` (H, W, 4, row 0 at
    the bottom) into a framebuffer of the same format and ``dst_size`` cleared to ``clear``: the destination
    (H, W, 4) of ``src``'s type."""
    ctx = ctx or reference_context()
    reset_state(ctx)
    h, w = src.shape[:2]
    dtype = "i4" if src.dtype == np.int32 else "f1"
    with offscreen(ctx, (w, h), [(4, dtype)]) as src_fbo:
        src_fbo.color_attachments[0].write(np.ascontiguousarray(src).tobytes())
        with offscreen(ctx, dst_size, [(4, dtype)]) as dst_fbo:
            dst_fbo.clear(*clear)
            blit_framebuffer(ctx, src_fbo, dst_fbo, src_rect, dst_rect, BLIT_BITS["color"], FILTERS[filter])
            dst_fbo.use()
            out = np.frombuffer(dst_fbo.read(components=4, dtype=dtype), src.dtype)
    return out.reshape(dst_size[1], dst_size[0], 4).copy()


READ_FORMATS = {"rgba": 0x1908, "rgb": 0x1907, "rg": 0x8227, "red": 0x1903, "green": 0x1904, "blue": 0x1905,
                "alpha": 0x1906, "depth_component": 0x1902, "stencil_index": 0x1901, "rgba_integer": 0x8D99,
                "red_integer": 0x8D94}
READ_TYPES = {"unsigned_byte": (0x1401, np.uint8), "float": (0x1406, np.float32),
              "unsigned_int": (0x1405, np.uint32), "int": (0x1404, np.int32)}


def reference_read_pixels(ctx: moderngl.Context, rect: tuple[int, int, int, int], format: str, type: str,
                          components: int, attachment: int = 0) -> np.ndarray:
    """glReadBuffer(GL_COLOR_ATTACHMENT0 + attachment) and glReadPixels(rect, format, type) of the bound
    framebuffer: (height, width, components), row 0 at the bottom."""
    gl = gl_calls(ctx)
    x, y, w, h = rect
    gl_type, dtype = READ_TYPES[type]
    out = np.zeros((h, w, components), dtype)
    gl_function(ctx, "glReadBuffer", None, ctypes.c_uint)(0x8CE0 + attachment)
    gl.pixel_store(0x0D05, 1)                          # GL_PACK_ALIGNMENT
    gl.read_pixels(x, y, w, h, READ_FORMATS[format], gl_type, out.ctypes.data)
    gl.pixel_store(0x0D05, 4)
    return out


_GL_TEXTURE_2D, _GL_DEPTH_COMPONENT, _GL_DEPTH_STENCIL = 0x0DE1, 0x1902, 0x84F9
_GL_UNSIGNED_INT, _GL_FLOAT = 0x1405, 0x1406
_GL_UNSIGNED_INT_24_8, _GL_FLOAT_32_UNSIGNED_INT_24_8_REV = 0x84FA, 0x8DAD


def _depth_stencil_pixels(depth: np.ndarray, stencil: np.ndarray | None, depth_format: str) -> tuple[np.ndarray, int, int]:
    """``depth`` (H, W) as the framebuffer stores it (float32; k / (2^n - 1) for n-bit unsigned normalised
    formats) and ``stencil`` (H, W) uint8 as pixels glTexSubImage2D and glReadPixels carry exactly: the data,
    format, type. (Mesa turns a 32-bit unsigned integer into 24 bits through a float and truncates, so a
    depth24 goes as a float; a depth16 as the integer whose top 16 bits are k and whose low 16 repeat them.)"""
    if depth_format == "depth24_stencil8":
        return (unorm_depth_bits(depth, 24) << 8) | stencil, _GL_DEPTH_STENCIL, _GL_UNSIGNED_INT_24_8
    if depth_format == "depth32f_stencil8":
        return np.stack([depth.astype(np.float32).view(np.uint32), stencil.astype(np.uint32)], -1), \
            _GL_DEPTH_STENCIL, _GL_FLOAT_32_UNSIGNED_INT_24_8_REV
    if depth_format == "depth16":
        return unorm_depth_bits(depth, 16) * 0x10001, _GL_DEPTH_COMPONENT, _GL_UNSIGNED_INT
    return depth.astype(np.float32), _GL_DEPTH_COMPONENT, _GL_FLOAT


def _stored(pixels: np.ndarray, depth_format: str) -> tuple[np.ndarray, np.ndarray | None]:
    """The inverse of :func:`_depth_stencil_pixels`: the depth as the framebuffer stores it and the stencil."""
    if depth_format == "depth24_stencil8":
        return unorm_depth_value(pixels >> 8, 24), (pixels & 0xFF).astype(np.uint8)
    if depth_format == "depth32f_stencil8":
        return pixels[..., 0].view(np.float32).copy(), (pixels[..., 1] & 0xFF).astype(np.uint8)
    if depth_format == "depth16":
        return unorm_depth_value(pixels >> 16, 16), None
    if depth_format == "depth24":
        return unorm_depth_value(unorm_depth_bits(pixels, 24), 24), None
    return pixels, None


def reference_depth_stencil_blit(src: tuple[np.ndarray, np.ndarray | None], dst: tuple[np.ndarray, np.ndarray | None],
                                 depth_format: str, src_rect: tuple[int, int, int, int],
                                 dst_rect: tuple[int, int, int, int], mask: tuple[str, ...],
                                 ctx: moderngl.Context | None = None) -> tuple[np.ndarray, np.ndarray | None]:
    """llvmpipe's glBlitFramebuffer(``mask`` of "depth", "stencil"; GL_NEAREST) from a framebuffer holding
    ``src`` = (depth, stencil) of ``depth_format`` into one holding ``dst``: its (depth, stencil) afterwards,
    as :class:`pipeline.gl.Framebuffer` stores them (row 0 at the bottom; stencil None without one)."""
    ctx = ctx or reference_context()
    reset_state(ctx)
    gl = gl_calls(ctx)
    sub_image = gl_function(ctx, "glTexSubImage2D", None, ctypes.c_uint, ctypes.c_int, ctypes.c_int, ctypes.c_int,
                            ctypes.c_int, ctypes.c_int, ctypes.c_uint, ctypes.c_uint, ctypes.c_void_p)
    bind = gl_function(ctx, "glBindTexture", None, ctypes.c_uint, ctypes.c_uint)

    def upload(fbo: moderngl.Framebuffer, content: tuple[np.ndarray, np.ndarray | None]) -> None:
        pixels, fmt, kind = _depth_stencil_pixels(*content, depth_format)
        pixels = np.ascontiguousarray(pixels)
        h, w = content[0].shape
        bind(_GL_TEXTURE_2D, fbo.depth_attachment.glo)
        gl.pixel_store(0x0CF5, 1)                      # GL_UNPACK_ALIGNMENT
        sub_image(_GL_TEXTURE_2D, 0, 0, 0, w, h, fmt, kind, pixels.ctypes.data)
        gl.pixel_store(0x0CF5, 4)
        bind(_GL_TEXTURE_2D, 0)

    bits = sum(BLIT_BITS[m] for m in mask)
    (sh, sw), (dh, dw) = src[0].shape, dst[0].shape
    with offscreen(ctx, (sw, sh), depth=True, depth_format=depth_format) as src_fbo:
        upload(src_fbo, src)
        with offscreen(ctx, (dw, dh), depth=True, depth_format=depth_format) as dst_fbo:
            upload(dst_fbo, dst)
            blit_framebuffer(ctx, src_fbo, dst_fbo, src_rect, dst_rect, bits, FILTERS["nearest"])
            dst_fbo.use()
            return read_depth_stencil(ctx, (dw, dh), depth_format)


def read_depth_stencil(ctx: moderngl.Context, size: tuple[int, int],
                       depth_format: str) -> tuple[np.ndarray, np.ndarray | None]:
    """glReadPixels of the bound framebuffer's depth (and stencil) buffer of ``depth_format``, exactly: (depth, stencil)
    as :class:`pipeline.gl.Framebuffer` stores them (row 0 at the bottom; stencil None without one)."""
    gl = gl_calls(ctx)
    w, h = size
    like, fmt, kind = _depth_stencil_pixels(np.zeros((h, w), np.float32), np.zeros((h, w), np.uint8), depth_format)
    out = np.zeros_like(like)
    gl.pixel_store(0x0D05, 1)                          # GL_PACK_ALIGNMENT
    gl.read_pixels(0, 0, w, h, fmt, kind, out.ctypes.data)
    gl.pixel_store(0x0D05, 4)
    return _stored(out, depth_format)

"""Render to texture on the reference GL: draws into a texture's level, cube face or array layer
(glFramebufferTexture2D, glFramebufferTextureLayer) or into every layer of a level (glFramebufferTexture, a
layered framebuffer), then draws that sample the same GL texture.

The textures are made once from the pipeline's :class:`~pipeline.textures.texture.Texture` objects as they
are before the first pass (:func:`pipeline.reference.textures.resident`), so every later pass and the final
frame read what llvmpipe rendered into them, not the pipeline's copy; their texels are read back at the end.
"""

from __future__ import annotations

import ctypes
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import moderngl
import numpy as np

from pipeline.gl.draw import DrawCall
from pipeline.gl.framebuffer import COLOR_FORMATS, LayeredImage, TextureImage
from pipeline.reference import textures
from pipeline.reference.context import DEPTH_TEXTURES, depth_texture, gl_function, reference_context
from pipeline.reference.defaults import reset_state
from pipeline.reference.draw import GLPass, ReferenceImages, _draw_pass, reference_frame
from pipeline.reference.fragment_state import reset_fragment_state
from pipeline.textures.texture import Texture

_FRAMEBUFFER, _COLOR_ATTACHMENT0, _DEPTH_ATTACHMENT, _DEPTH_STENCIL_ATTACHMENT = 0x8D40, 0x8CE0, 0x8D00, 0x821A
_STENCIL_BUFFER_BIT = 0x0400
_FRAMEBUFFER_COMPLETE, _PACK_ALIGNMENT = 0x8CD5, 0x0D05
_CUBE_POSITIVE_X = 0x8515


@dataclass(frozen=True)
class TexturePass:
    """Draw calls into one texture image, after an optional clear (colour, depth; None leaves either), as
    ``Framebuffer(w, h, color=image)`` (a ``depth`` format beside it) or ``depth=image`` would take them;
    or, layered, into a colour :class:`LayeredImage` with ``depth_image`` the layered depth beside it, as
    ``Framebuffer(w, h, color=image, depth=depth_image)``."""

    image: TextureImage | LayeredImage
    calls: Sequence[DrawCall]
    clear_color: Any = None
    clear_depth: float | None = None
    depth_format: str = "depth32f"          # the depth buffer beside a colour image
    clear_stencil: int | None = None        # a depth24_stencil8 image's stencil
    depth_image: LayeredImage | None = None  # the layered depth beside a layered colour image


def _gl(ctx: moderngl.Context, name: str, *args: type) -> Any:
    return gl_function(ctx, name, None, *args)


def _attach(ctx: moderngl.Context, point: int, image: TextureImage | LayeredImage, name: int) -> None:
    """glFramebufferTexture2D (2D, rectangle, a cube face), glFramebufferTextureLayer (array layer, 3D slice)
    or glFramebufferTexture (a whole level, layered)."""
    u, i = ctypes.c_uint, ctypes.c_int
    if point == _DEPTH_ATTACHMENT and image.texture.format == "depth24_stencil8":
        point = _DEPTH_STENCIL_ATTACHMENT
    if isinstance(image, LayeredImage):
        _gl(ctx, "glFramebufferTexture", u, u, u, i)(_FRAMEBUFFER, point, name, image.level)
        return
    target = image.texture.target
    if target in ("2d_array", "3d"):
        _gl(ctx, "glFramebufferTextureLayer", u, u, u, i, i)(_FRAMEBUFFER, point, name, image.level, image.layer)
        return
    tex_target = _CUBE_POSITIVE_X + image.layer if target == "cube" else textures._TARGETS[target]
    _gl(ctx, "glFramebufferTexture2D", u, u, u, u, i)(_FRAMEBUFFER, point, tex_target, name, image.level)


def _run_pass(ctx: moderngl.Context, p: TexturePass, names: dict[int, int]) -> None:
    """One pass into its texture image, through a framebuffer object made for it."""
    u = ctypes.c_uint
    size = p.image.size
    fbo_name = u(0)
    _gl(ctx, "glGenFramebuffers", ctypes.c_int, ctypes.POINTER(u))(1, ctypes.byref(fbo_name))
    _gl(ctx, "glBindFramebuffer", u, u)(_FRAMEBUFFER, fbo_name.value)
    beside = (None if p.depth_image is not None else depth_texture(ctx, size, p.depth_format) if not p.image.depth
              else ctx.texture(size, 4, dtype="f1"))
    try:
        if p.depth_image is not None:
            _attach(ctx, _COLOR_ATTACHMENT0, p.image, names[id(p.image.texture)])
            _attach(ctx, _DEPTH_ATTACHMENT, p.depth_image, names[id(p.depth_image.texture)])
        elif p.image.depth:
            _attach(ctx, _DEPTH_ATTACHMENT, p.image, names[id(p.image.texture)])
            _gl(ctx, "glFramebufferTexture2D", u, u, u, u, ctypes.c_int)(_FRAMEBUFFER, _COLOR_ATTACHMENT0,
                                                                         0x0DE1, beside.glo, 0)
        else:
            _attach(ctx, _COLOR_ATTACHMENT0, p.image, names[id(p.image.texture)])
            _gl(ctx, "glFramebufferTexture2D", u, u, u, u, ctypes.c_int)(_FRAMEBUFFER, _DEPTH_ATTACHMENT,
                                                                         0x0DE1, beside.glo, 0)
        status = gl_function(ctx, "glCheckFramebufferStatus", u, u)(_FRAMEBUFFER)
        if status != _FRAMEBUFFER_COMPLETE:
            raise RuntimeError(f"reference framebuffer for {p.image} is incomplete (status {status:#x})")
        fbo = ctx.detect_framebuffer(fbo_name.value)
        # moderngl sizes what it detects by asking for level 0 as a 2D texture's, which GL refuses for a cube
        # face or an array layer (GL_INVALID_OPERATION); the framebuffer is complete: drop that error, so
        # that the next GL error read is the next call's.
        ctx.error  # noqa: B018 - reading it is glGetError
        fbo.use()
        # The texture image keeps its texels unless cleared; the depth buffer beside a colour image starts at
        # 1, as a Framebuffer's does (a layered depth texture keeps its texels too). A layered framebuffer's
        # clear clears every layer.
        color = p.clear_color is not None and not p.image.depth
        depth = p.clear_depth is not None or not (p.image.depth or p.depth_image is not None)
        if color or depth:
            fbo.color_mask, fbo.depth_mask = (color,) * 4, depth
            fbo.use()
            fbo.clear(*(p.clear_color if color else (0.0, 0.0, 0.0, 0.0)),
                      depth=1.0 if p.clear_depth is None else p.clear_depth)
        if p.clear_stencil is not None:
            _gl(ctx, "glStencilMask", u)(0xFF)
            _gl(ctx, "glClearStencil", ctypes.c_int)(p.clear_stencil)
            _gl(ctx, "glClear", u)(_STENCIL_BUFFER_BIT)
        for call in p.calls:
            _draw_pass(ctx, fbo, size, 1, GLPass.of(call))
    finally:
        ctx.detect_framebuffer(0).use()
        _gl(ctx, "glDeleteFramebuffers", ctypes.c_int, ctypes.POINTER(u))(1, ctypes.byref(fbo_name))
        if beside is not None:
            beside.release()


def texture_texels(ctx: moderngl.Context, texture: Texture, name: int) -> list[np.ndarray]:
    """Every level of the GL texture ``name`` (made from ``texture``) as glGetTexImage reads it, shaped as
    ``texture.raw`` (layers, height, width, components) in its stored type."""
    u, i, p = ctypes.c_uint, ctypes.c_int, ctypes.c_void_p
    get = _gl(ctx, "glGetTexImage", u, i, u, u, p)
    target = textures._TARGETS[texture.target]
    _gl(ctx, "glBindTexture", u, u)(target, name)
    _gl(ctx, "glPixelStorei", u, i)(_PACK_ALIGNMENT, 1)
    fmt = texture.fmt
    pixel_format = 0x1902 if fmt.kind == "depth" else textures._PIXEL_FORMATS[(fmt.components, fmt.integer)]
    pixel_type = textures._PIXEL_TYPES[fmt.dtype.str[1:]]
    if fmt.packing == "depth24_stencil8":               # GL_DEPTH_STENCIL, GL_UNSIGNED_INT_24_8: as stored
        pixel_format, pixel_type = textures._PACKED[("depth24_stencil8", False)]
    out = []
    for level, raw in enumerate(texture.raw):
        data = np.zeros(raw.shape, raw.dtype)
        if texture.target == "cube":
            for face in range(6):
                get(_CUBE_POSITIVE_X + face, level, pixel_format, pixel_type, data[face].ctypes.data)
        else:
            get(target, level, pixel_format, pixel_type, data.ctypes.data)
        if fmt.kind == "depth" and fmt.bits == 24 and not fmt.packing:   # GL_UNSIGNED_INT: the top 24 bits
            data >>= np.uint32(8)
        out.append(data)
    _gl(ctx, "glPixelStorei", u, i)(_PACK_ALIGNMENT, 4)
    _gl(ctx, "glBindTexture", u, u)(target, 0)
    return out


def reference_render_to_texture(passes: Sequence[TexturePass], size: tuple[int, int], calls: Sequence[DrawCall],
                                clear_color=(0.0, 0.0, 0.0, 1.0), clear_depth: float = 1.0,
                                ctx: moderngl.Context | None = None, **frame: Any
                                ) -> tuple[ReferenceImages, dict[int, list[np.ndarray]]]:
    """The ``passes`` into texture images in order, then ``calls`` into an off-screen framebuffer of ``size``
    (:func:`~pipeline.reference.draw.reference_frame`'s, with ``frame``'s keywords), every texture the passes
    render into sampled where a call's uniforms name it. Returns the frame and, per texture (by id), its
    levels as llvmpipe left them."""
    ctx = ctx or reference_context()
    for p in passes:
        fmt = p.image.texture.format
        if not p.image.depth and COLOR_FORMATS[fmt][2] == "int":
            raise ValueError(f"the reference render-to-texture passes clear with floats; {fmt} is not offered")
        if p.image.depth and DEPTH_TEXTURES.get(p.depth_format) is None:
            raise ValueError(f"unknown depth format {p.depth_format}")
        if isinstance(p.image, LayeredImage) != (p.depth_image is not None):
            raise ValueError("a layered pass takes a colour LayeredImage and a depth_image, one of each")
    images_of = [im for p in passes for im in (p.image, p.depth_image) if im is not None]
    targets = list({id(im.texture): im.texture for im in images_of}.values())
    reset_state(ctx)
    reset_fragment_state(ctx)
    with textures.resident(ctx, targets) as names:
        for p in passes:
            _run_pass(ctx, p, names)
            reset_fragment_state(ctx)
        images = reference_frame(size, calls, clear_color, clear_depth, ctx, **frame)
        read = {key: texture_texels(ctx, t, names[key]) for key, t in ((id(t), t) for t in targets)}
    return images, read

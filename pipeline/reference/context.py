"""A headless moderngl context on Mesa's llvmpipe: the reference OpenGL.

OSMesa is the first choice: it renders in this process with no display and
no GPU. Mesa 25.1 removed OSMesa, so where ``libOSMesa`` is absent the same
llvmpipe rasteriser is reached through EGL on the surfaceless platform.
Both give an OpenGL 3.3 (or later) core profile context; the pipeline's own
output is compared against what this context renders.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import threading
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from typing import Literal

import moderngl

from pipeline.errors import InputError, ReferenceUnavailable

Backend = Literal["osmesa", "egl"]

# Attribute tokens of OSMesaCreateContextAttribs, from GL/osmesa.h.
_OSMESA_FORMAT = 0x22
_OSMESA_DEPTH_BITS = 0x30
_OSMESA_STENCIL_BITS = 0x31
_OSMESA_ACCUM_BITS = 0x32
_OSMESA_PROFILE = 0x33
_OSMESA_CORE_PROFILE = 0x34
_OSMESA_CONTEXT_MAJOR_VERSION = 0x36
_OSMESA_CONTEXT_MINOR_VERSION = 0x37
_GL_RGBA = 0x1908
_GL_UNSIGNED_BYTE = 0x1401


class _OSMesaLoader:
    """Owns an OSMesa context made current on a 1x1 buffer.

    moderngl asks a loader for GL entry points by name
    (``load_opengl_function``); here they come from ``OSMesaGetProcAddress``.
    All rendering then goes to framebuffer objects, so the tiny default
    buffer never matters.
    """

    def __init__(self, major: int, minor: int) -> None:
        name = ctypes.util.find_library("OSMesa") or "libOSMesa.so.8"
        try:
            lib = ctypes.CDLL(name)
        except OSError as exc:
            raise ReferenceUnavailable(f"OSMesa library {name!r} not found: {exc}") from exc
        lib.OSMesaCreateContextAttribs.restype = ctypes.c_void_p
        lib.OSMesaCreateContextAttribs.argtypes = [ctypes.POINTER(ctypes.c_int), ctypes.c_void_p]
        lib.OSMesaMakeCurrent.restype = ctypes.c_ubyte
        lib.OSMesaMakeCurrent.argtypes = [
            ctypes.c_void_p, ctypes.c_void_p, ctypes.c_uint, ctypes.c_int, ctypes.c_int,
        ]
        lib.OSMesaGetProcAddress.restype = ctypes.c_void_p
        lib.OSMesaGetProcAddress.argtypes = [ctypes.c_char_p]
        attribs = (ctypes.c_int * 15)(
            _OSMESA_FORMAT, _GL_RGBA,
            _OSMESA_DEPTH_BITS, 24,
            _OSMESA_STENCIL_BITS, 8,
            _OSMESA_ACCUM_BITS, 0,
            _OSMESA_PROFILE, _OSMESA_CORE_PROFILE,
            _OSMESA_CONTEXT_MAJOR_VERSION, major,
            _OSMESA_CONTEXT_MINOR_VERSION, minor,
            0,
        )
        self._lib = lib
        self._handle = lib.OSMesaCreateContextAttribs(attribs, None)
        if not self._handle:
            raise ReferenceUnavailable(f"OSMesa could not create an OpenGL {major}.{minor} core context")
        self._buffer = (ctypes.c_ubyte * 4)()
        if not lib.OSMesaMakeCurrent(self._handle, self._buffer, _GL_UNSIGNED_BYTE, 1, 1):
            raise ReferenceUnavailable("OSMesaMakeCurrent failed")

    def make_current(self) -> None:
        """Make this context the calling thread's current GL context again."""
        if not self._lib.OSMesaMakeCurrent(self._handle, self._buffer, _GL_UNSIGNED_BYTE, 1, 1):
            raise ReferenceUnavailable("OSMesaMakeCurrent failed")

    def load_opengl_function(self, name: str) -> int:
        """Address of the GL entry point ``name`` (0 when unknown)."""
        return self._lib.OSMesaGetProcAddress(name.encode()) or 0

    def release(self) -> None:
        """Nothing to do: the context lives as long as the process."""


def _osmesa_context(major: int, minor: int) -> moderngl.Context:
    loader = _OSMesaLoader(major, minor)
    moderngl.init_context(loader=loader)
    ctx = moderngl.get_context()
    ctx.extra = {"backend": "osmesa", "loader": loader}
    return ctx


def _egl_context(major: int, minor: int) -> moderngl.Context:
    # Surfaceless EGL with Mesa's software driver: llvmpipe, no display.
    os.environ.setdefault("EGL_PLATFORM", "surfaceless")
    os.environ.setdefault("LIBGL_ALWAYS_SOFTWARE", "1")
    os.environ.setdefault("GALLIUM_DRIVER", "llvmpipe")
    try:
        ctx = moderngl.create_context(standalone=True, backend="egl", require=major * 100 + minor * 10)
    except Exception as exc:  # glcontext raises bare Exception subclasses
        raise ReferenceUnavailable(f"EGL context creation failed: {exc}") from exc
    ctx.extra = {"backend": "egl"}
    return ctx


def reference_context(backend: Backend | None = None, version: tuple[int, int] = (3, 3)) -> moderngl.Context:
    """The calling thread's reference context, created on its first use there and made current on every call.

    ``backend=None`` takes OSMesa where the library exists and EGL otherwise;
    the environment variable ``PIPELINE_GL_BACKEND`` (``osmesa`` or ``egl``)
    overrides that choice. A GL context is current in one thread at a time,
    so each thread gets its own, made once even when threads race for it
    (a lock). They are kept for the life of the process: OSMesa contexts
    cannot be destroyed safely under moderngl. OSMesa and EGL share Mesa's
    one current-context slot per thread, so once another context (of either
    kind) has been made current, this one's objects would be looked up in
    that other context: hence making it current each time.
    """
    key = (threading.get_ident(), backend, version)
    ctx = _contexts.get(key)
    if ctx is None:
        with _creating:
            ctx = _contexts.get(key)
            if ctx is None:
                ctx = _contexts[key] = _new_context(backend, version)
    loader = ctx.extra.get("loader")
    if loader is not None:
        loader.make_current()
    else:
        ctx.__enter__()        # glcontext's eglMakeCurrent
    return ctx


_contexts: dict[tuple[int, Backend | None, tuple[int, int]], moderngl.Context] = {}
_creating = threading.Lock()


def _new_context(backend: Backend | None, version: tuple[int, int]) -> moderngl.Context:
    major, minor = version
    chosen = backend or os.environ.get("PIPELINE_GL_BACKEND") or None
    if chosen not in (None, "osmesa", "egl"):
        source = "backend" if backend else "PIPELINE_GL_BACKEND"
        raise InputError(f"{source} must be 'osmesa' or 'egl', got {chosen!r}")
    if chosen == "osmesa":
        return _osmesa_context(major, minor)
    if chosen == "egl":
        return _egl_context(major, minor)
    try:
        return _osmesa_context(major, minor)
    except ReferenceUnavailable:
        return _egl_context(major, minor)


def glsl_source(ctx: moderngl.Context, shader) -> str:
    """The text of ``shader`` (a :class:`pipeline.glsl.Shader`) as this context compiles it: the user's own
    GLSL, its version capped at the context's (GL 3.3 and later: GLSL version = GL version)."""
    return shader.source.reference_text(ctx.version_code)


def describe(ctx: moderngl.Context) -> str:
    """One line naming backend, renderer and GL version, for reports."""
    info = ctx.info
    return f"{ctx.extra['backend']}: {info['GL_RENDERER']} (GL {info['GL_VERSION']})"


_GL_TEXTURE_2D = 0x0DE1
_GL_FRAMEBUFFER, _GL_STENCIL_ATTACHMENT = 0x8D40, 0x8D20
# glTexImage2D's (internal format, format, type) for each depth format (pipeline.gl.framebuffer's names), and
# whether it has stencil bits.
DEPTH_TEXTURES = {
    "depth16": (0x81A5, 0x1902, 0x1405, False),            # GL_DEPTH_COMPONENT16, DEPTH_COMPONENT, UNSIGNED_INT
    "depth24": (0x81A6, 0x1902, 0x1405, False),            # GL_DEPTH_COMPONENT24
    "depth32f": (0x8CAC, 0x1902, 0x1406, False),           # GL_DEPTH_COMPONENT32F, FLOAT
    "depth24_stencil8": (0x88F0, 0x84F9, 0x84FA, True),    # GL_DEPTH24_STENCIL8, DEPTH_STENCIL, UNSIGNED_INT_24_8
    "depth32f_stencil8": (0x8CAD, 0x84F9, 0x8DAD, True),   # GL_DEPTH32F_STENCIL8, FLOAT_32_UNSIGNED_INT_24_8_REV
}


def gl_function(ctx: moderngl.Context, name: str, restype, *argtypes):
    """A raw GL entry point of the reference context, for the few calls moderngl does not wrap."""
    loader = ctx.extra.get("loader")
    if loader is not None:
        address = loader.load_opengl_function(name)
    else:
        egl = ctypes.CDLL(ctypes.util.find_library("EGL") or "libEGL.so.1")
        egl.eglGetProcAddress.restype = ctypes.c_void_p
        egl.eglGetProcAddress.argtypes = [ctypes.c_char_p]
        address = egl.eglGetProcAddress(name.encode())
    if not address:
        raise ReferenceUnavailable(f"GL function {name} not found")
    return ctypes.CFUNCTYPE(restype, *argtypes)(address)


_MAX_COMBINED_TEXTURE_IMAGE_UNITS = 0x8B4D


class GLCalls:
    """The raw GL entry points the reference uses beside moderngl's wrappers (state it does not set, the draw
    calls with every parameter, stencil read-back), looked up once per context by :func:`gl_calls`."""

    def __init__(self, ctx: moderngl.Context) -> None:
        u, i, f, p, b = ctypes.c_uint, ctypes.c_int, ctypes.c_float, ctypes.c_void_p, ctypes.c_ubyte
        pi = ctypes.POINTER(ctypes.c_int)

        def fn(name: str, *args: type) -> Callable[..., None]:
            return gl_function(ctx, name, None, *args)

        # State (pipeline.reference.defaults and fragment_state).
        self.enable, self.disable = fn("glEnable", u), fn("glDisable", u)
        self.enablei, self.disablei = fn("glEnablei", u, u), fn("glDisablei", u, u)
        self.pixel_store = fn("glPixelStorei", u, i)
        self.bind_buffer = fn("glBindBuffer", u, u)
        self.bind_sampler = fn("glBindSampler", u, u)
        self.active_texture = fn("glActiveTexture", u)
        self.polygon_mode = fn("glPolygonMode", u, u)
        self.polygon_offset = fn("glPolygonOffset", f, f)
        self.provoking_vertex = fn("glProvokingVertex", u)
        self.blend_color = fn("glBlendColor", f, f, f, f)
        self.clamp_color = fn("glClampColor", u, u)
        self.bind_transform_feedback = fn("glBindTransformFeedback", u, u)
        self.scissor = fn("glScissor", i, i, i, i)
        self.sample_coverage = fn("glSampleCoverage", f, b)
        self.sample_mask = fn("glSampleMaski", u, u)
        self.min_sample_shading = fn("glMinSampleShading", f)
        self.stencil_func = fn("glStencilFuncSeparate", u, u, i, u)
        self.stencil_op = fn("glStencilOpSeparate", u, u, u, u)
        self.stencil_mask = fn("glStencilMaskSeparate", u, u)
        self.logic_op = fn("glLogicOp", u)
        self.clear_stencil = fn("glClearStencil", i)
        self.clear = fn("glClear", u)
        self.read_pixels = fn("glReadPixels", i, i, i, i, u, u, p)
        self.draw_buffers = fn("glDrawBuffers", i, p)
        self.color_maski = fn("glColorMaski", u, b, b, b, b)
        self.blend_funci = fn("glBlendFuncSeparatei", u, u, u, u, u)
        self.blend_equationi = fn("glBlendEquationSeparatei", u, u, u)
        # The draw call (pipeline.reference.commands).
        self.use_program = fn("glUseProgram", u)
        self.bind_vertex_array = fn("glBindVertexArray", u)
        self.divisor = fn("glVertexAttribDivisor", u, u)
        self.restart_index = fn("glPrimitiveRestartIndex", u)
        self.arrays = fn("glDrawArraysInstancedBaseInstance", u, i, i, i, u)
        self.elements = fn("glDrawElementsInstancedBaseVertexBaseInstance", u, i, u, p, i, i, u)
        self.multi_arrays = fn("glMultiDrawArrays", u, pi, pi, i)
        self.multi_elements = fn("glMultiDrawElementsBaseVertex", u, pi, u, ctypes.POINTER(p), i, pi)
        get = gl_function(ctx, "glGetIntegerv", None, u, ctypes.POINTER(i))
        units = i()
        get(_MAX_COMBINED_TEXTURE_IMAGE_UNITS, ctypes.byref(units))
        self.units = units.value


_gl_calls: dict[int, GLCalls] = {}


def gl_calls(ctx: moderngl.Context) -> GLCalls:
    """``ctx``'s :class:`GLCalls`, looked up the first time it is asked for."""
    calls = _gl_calls.get(id(ctx))
    if calls is None:
        calls = _gl_calls[id(ctx)] = GLCalls(ctx)
    return calls


def depth_texture(ctx: moderngl.Context, size: tuple[int, int], depth_format: str = "depth32f") -> moderngl.Texture:
    """A depth texture of ``depth_format`` (moderngl's own is 24-bit fixed point only)."""
    internal, fmt, kind, _ = DEPTH_TEXTURES[depth_format]
    texture = ctx.depth_texture(size)
    tex_image = gl_function(ctx, "glTexImage2D", None, ctypes.c_uint, ctypes.c_int, ctypes.c_int, ctypes.c_int,
                            ctypes.c_int, ctypes.c_int, ctypes.c_uint, ctypes.c_uint, ctypes.c_void_p)
    bind = gl_function(ctx, "glBindTexture", None, ctypes.c_uint, ctypes.c_uint)
    bind(_GL_TEXTURE_2D, texture.glo)
    tex_image(_GL_TEXTURE_2D, 0, internal, size[0], size[1], 0, fmt, kind, None)
    bind(_GL_TEXTURE_2D, 0)
    return texture


@contextmanager
def offscreen(ctx: moderngl.Context, size: tuple[int, int],
              colors: Sequence[tuple[int, str] | tuple[int, str, int]] = ((4, "f1"),), depth: bool = False,
              depth_format: str = "depth32f") -> Iterator[moderngl.Framebuffer]:
    """A framebuffer of colour textures, each (components, dtype) or (components, dtype, GL internal format of
    8-bit RGBA data, e.g. GL_SRGB8_ALPHA8), and a depth texture of ``depth_format``
    if asked (its stencil attached too where the format has one), bound for the ``with`` block.

    Afterwards framebuffer 0 is bound again and everything is released.
    moderngl remembers the last framebuffer used as ``ctx.fbo`` and rebinds
    it when it makes the next one, so a released framebuffer must never be
    the one left bound (GL_INVALID_OPERATION would follow).
    """
    textures = [ctx.texture(size, c[0], dtype=c[1]) for c in colors]
    for c, texture in zip(colors, textures):
        if len(c) > 2:                                 # (components, dtype, GL internal format): respecified
            tex_image = gl_function(ctx, "glTexImage2D", None, ctypes.c_uint, ctypes.c_int, ctypes.c_int,
                                    ctypes.c_int, ctypes.c_int, ctypes.c_int, ctypes.c_uint, ctypes.c_uint,
                                    ctypes.c_void_p)
            bind = gl_function(ctx, "glBindTexture", None, ctypes.c_uint, ctypes.c_uint)
            bind(_GL_TEXTURE_2D, texture.glo)
            tex_image(_GL_TEXTURE_2D, 0, c[2], size[0], size[1], 0, 0x1908, 0x1401, None)   # GL_RGBA, UNSIGNED_BYTE
            bind(_GL_TEXTURE_2D, 0)
    depth_tex = depth_texture(ctx, size, depth_format) if depth else None
    fbo = ctx.framebuffer(color_attachments=textures, depth_attachment=depth_tex)
    try:
        fbo.use()
        if depth_tex is not None and DEPTH_TEXTURES[depth_format][3]:    # moderngl attaches the depth only
            attach = gl_function(ctx, "glFramebufferTexture2D", None, ctypes.c_uint, ctypes.c_uint, ctypes.c_uint,
                                 ctypes.c_uint, ctypes.c_int)
            attach(_GL_FRAMEBUFFER, _GL_STENCIL_ATTACHMENT, _GL_TEXTURE_2D, depth_tex.glo, 0)
        yield fbo
    finally:
        ctx.detect_framebuffer(0).use()
        fbo.release()
        for texture in textures + ([depth_tex] if depth_tex is not None else []):
            texture.release()

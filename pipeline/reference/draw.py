"""The same draw on the reference GL (llvmpipe): colour, depth, coverage and clip coordinates."""

from __future__ import annotations

import ctypes
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import moderngl
import numpy as np

from pipeline.gl.draw import DrawCall
from pipeline.gl.program import Program
from pipeline.gl.state import MAX_CLIP_DISTANCES, Blend, RenderState
from pipeline.glsl import Shader
from pipeline.reference import commands
from pipeline.reference.context import DEPTH_TEXTURES, gl_function, glsl_source, offscreen, reference_context
from pipeline.reference.defaults import reset_state
from pipeline.reference.fragment_state import BLEND_FACTORS as FRAGMENT_BLEND_FACTORS
from pipeline.reference.fragment_state import (
    COLOR_TEXTURES,
    apply_draw_buffers,
    apply_fragment_state,
    apply_multisample_state,
    clear_stencil,
    read_stencil,
    reset_fragment_state,
)
from pipeline.reference.shaders import set_uniforms, vertex_inputs

_DEPTH_FUNCS = {"never": "0", "less": "<", "equal": "==", "lequal": "<=", "greater": ">",
                "notequal": "!=", "gequal": ">=", "always": "1"}
_FACTORS = {"zero": moderngl.ZERO, "one": moderngl.ONE, "src_color": moderngl.SRC_COLOR,
            "one_minus_src_color": moderngl.ONE_MINUS_SRC_COLOR, "dst_color": moderngl.DST_COLOR,
            "one_minus_dst_color": moderngl.ONE_MINUS_DST_COLOR, "src_alpha": moderngl.SRC_ALPHA,
            "one_minus_src_alpha": moderngl.ONE_MINUS_SRC_ALPHA, "dst_alpha": moderngl.DST_ALPHA,
            "one_minus_dst_alpha": moderngl.ONE_MINUS_DST_ALPHA, **FRAGMENT_BLEND_FACTORS}
_EQUATIONS = {"add": moderngl.FUNC_ADD, "subtract": moderngl.FUNC_SUBTRACT,
              "reverse_subtract": moderngl.FUNC_REVERSE_SUBTRACT, "min": moderngl.MIN, "max": moderngl.MAX}

COVERAGE_FRAGMENT = """#version 330 core
layout(location = 0) out uint primitive;
layout(location = 1) out float count;
void main() {
    primitive = uint(gl_PrimitiveID + 1);
    count = 1.0;
}
"""


@dataclass(frozen=True)
class ReferenceImages:
    """What llvmpipe drew: colour (H, W, 4) uint8 (or float32), depth (H, W) float32 and, for a depth format
    with stencil, stencil (H, W) uint8, all row 0 at the bottom."""

    color: np.ndarray
    depth: np.ndarray
    stencil: np.ndarray | None = None
    attachments: tuple[np.ndarray, ...] = ()      # every colour attachment, the first being ``color``


@dataclass(frozen=True)
class ReferenceCoverage:
    """Per pixel: the last primitive drawn there (-1 for none) and how many fragments it got."""

    primitive: np.ndarray               # (H, W) int64
    count: np.ndarray                   # (H, W) int64


def _apply_state(ctx: moderngl.Context, state: RenderState, fb_size: tuple[int, int]) -> None:
    flags = 0
    if state.depth_test is not None:
        flags |= moderngl.DEPTH_TEST
        ctx.depth_func = _DEPTH_FUNCS[state.depth_test]
    if state.cull != "none":
        flags |= moderngl.CULL_FACE
        ctx.cull_face = {"back": "back", "front": "front", "both": "front_and_back"}[state.cull]
    ctx.front_face = state.front_face
    if state.blend is not None:
        flags |= moderngl.BLEND
        b = state.blend
        ctx.blend_func = (_FACTORS[b.src_rgb], _FACTORS[b.dst_rgb], _FACTORS[b.src_alpha], _FACTORS[b.dst_alpha])
        ctx.blend_equation = (_EQUATIONS[b.equation_rgb], _EQUATIONS[b.equation_alpha])
    if state.program_point_size:
        flags |= moderngl.PROGRAM_POINT_SIZE
    ctx.point_size = state.point_size
    ctx.line_width = state.line_width
    ctx.enable_only(flags)
    _enable_clip_distances(ctx, state.clip_distances)
    ctx.viewport = state.viewport or (0, 0, *fb_size)
    set_depth_range(ctx, state.depth_range)


_GL_CLIP_DISTANCE0 = 0x3000


def _enable_clip_distances(ctx: moderngl.Context, enabled: Sequence[int]) -> None:
    """glEnable(GL_CLIP_DISTANCEi) for the enabled planes and glDisable for the others (moderngl has no flag)."""
    gl_enable = gl_function(ctx, "glEnable", None, ctypes.c_uint)
    gl_disable = gl_function(ctx, "glDisable", None, ctypes.c_uint)
    for i in range(MAX_CLIP_DISTANCES):
        (gl_enable if i in enabled else gl_disable)(_GL_CLIP_DISTANCE0 + i)


def set_depth_range(ctx: moderngl.Context, depth_range: tuple[float, float]) -> None:
    """glDepthRange (moderngl only sets it together with depth clamping, which changes clipping)."""
    gl_depth_range = gl_function(ctx, "glDepthRange", None, ctypes.c_double, ctypes.c_double)
    gl_depth_range(float(depth_range[0]), float(depth_range[1]))


def _vertex_array(ctx, program: moderngl.Program, shader, attributes, indices, current, divisors):
    buffers, content = vertex_inputs(ctx, program, shader, attributes, current)
    index_buffer, size = None, 4
    if indices is not None:
        data, size = commands.index_bytes(indices)
        index_buffer = ctx.buffer(data)
        buffers.append(index_buffer)
    vao = ctx.vertex_array(program, content, index_buffer=index_buffer, index_element_size=size)
    commands.set_divisors(ctx, vao, program, shader, divisors)
    return vao, buffers


@dataclass(frozen=True)
class GLPass:
    """One draw call as the reference GL is given it: GLSL text, uniforms of both stages, vertex data, state.

    ``fragment_shader`` is the compiled fragment stage whose uniforms are
    set too (None for the probe shaders made here, which have none).
    """

    vertex_source: str
    fragment_source: str
    vertex_shader: Shader
    fragment_shader: Shader | None
    uniforms: Mapping[str, Any]
    attributes: Mapping[str, np.ndarray]
    indices: np.ndarray | None
    mode: str
    state: RenderState
    first: Any = 0                  # int, or a multi-draw's sequence (as count)
    count: Any = None
    current: Mapping[str, Any] = field(default_factory=dict)
    instances: int = 1
    base_instance: int = 0
    base_vertex: Any = 0
    divisors: Mapping[str, int] = field(default_factory=dict)
    geometry_source: str | None = None       # the geometry shader's GLSL, where the program has one
    geometry_shader: Shader | None = None

    @classmethod
    def of(cls, call: DrawCall, fragment_source: str | None = None, state: RenderState | None = None) -> GLPass:
        """A pipeline draw call as a pass, optionally with another fragment shader (which sets no uniforms)."""
        program, ctx = call.program, reference_context()
        return cls(glsl_source(ctx, program.vertex), fragment_source or glsl_source(ctx, program.fragment),
                   program.vertex, None if fragment_source else program.fragment, dict(call.uniforms),
                   call.attributes, call.indices, call.mode, state or call.state, call.first, call.count, call.current,
                   call.instances, call.base_instance, call.base_vertex, dict(call.divisors),
                   None if program.geometry is None else glsl_source(ctx, program.geometry), program.geometry)


def _draw_pass(ctx: moderngl.Context, fbo: moderngl.Framebuffer, size: tuple[int, int], n_colors: int,
               p: GLPass) -> None:
    program = ctx.program(vertex_shader=p.vertex_source, geometry_shader=p.geometry_source,
                          fragment_shader=p.fragment_source)
    try:
        blocks = set_uniforms(program, p.vertex_shader, p.uniforms)
        if p.geometry_shader is not None:
            blocks += set_uniforms(program, p.geometry_shader, p.uniforms)
        if p.fragment_shader is not None:
            blocks += set_uniforms(program, p.fragment_shader, p.uniforms)
        vao, buffers = _vertex_array(ctx, program, p.vertex_shader, p.attributes, p.indices, p.current, p.divisors)
        buffers += blocks
        _apply_state(ctx, p.state, size)
        # moderngl keeps the write masks on the framebuffer and applies them on use().
        fbo.depth_mask = p.state.depth_write
        mask = tuple(bool(c) for c in p.state.color_mask)
        fbo.color_mask = mask if n_colors == 1 else (mask,) * n_colors
        fbo.use()
        apply_fragment_state(ctx, p.state)
        apply_draw_buffers(ctx, p.state, n_colors, _FACTORS, _EQUATIONS)
        apply_multisample_state(ctx, p.state)
        commands.draw(ctx, program, vao, p.mode, p.state, p.indices, _vertices(p), p.first, p.count, p.instances,
                      p.base_instance, p.base_vertex)
        vao.release()
        for buf in buffers:
            buf.release()
    finally:
        ctx.enable_only(0)
        _enable_clip_distances(ctx, ())
        set_depth_range(ctx, (0.0, 1.0))
        program.release()


def _vertices(p: GLPass) -> int:
    """How many indices, or vertices of the per-vertex arrays, the draw may read."""
    if p.indices is not None:
        return int(np.size(p.indices))
    per_vertex = [a for name, a in p.attributes.items() if not p.divisors.get(name)]
    return len(per_vertex[0]) if per_vertex else 0


def _render(ctx: moderngl.Context, size: tuple[int, int], colors: Sequence[tuple[int, str]], depth: bool,
            clear: tuple[Any, float], passes: Sequence[GLPass], depth_format: str = "depth32f",
            clear_stencil_value: int | None = None) -> tuple[list[np.ndarray], np.ndarray | None, np.ndarray | None]:
    """Clear an off-screen framebuffer, run the passes into it in order, and read every attachment back
    (the stencil buffer too when ``clear_stencil_value`` is given, for a depth format with stencil)."""
    reset_state(ctx)
    reset_fragment_state(ctx)
    with offscreen(ctx, size, colors, depth=depth, depth_format=depth_format) as fbo:
        fbo.clear(*clear[0], depth=clear[1])
        if clear_stencil_value is not None:
            clear_stencil(ctx, clear_stencil_value)
        for p in passes:
            _draw_pass(ctx, fbo, size, len(colors), p)
        numpy_dtype = {"f1": np.uint8, "f2": np.float16, "f4": np.float32, "u4": np.uint32, "i4": np.int32}
        images = [np.frombuffer(fbo.read(components=c[0], attachment=i, dtype=c[1]), dtype=numpy_dtype[c[1]])
                  .reshape(size[1], size[0], c[0]).copy() for i, c in enumerate(colors)]
        depth_image = (np.frombuffer(fbo.read(components=1, attachment=-1, dtype="f4"), np.float32)
                       .reshape(size[1], size[0]).copy() if depth else None)
        stencil = read_stencil(ctx, size) if clear_stencil_value is not None else None
    reset_fragment_state(ctx)
    return images, depth_image, stencil


def reference_frame(size: tuple[int, int], calls: Sequence[DrawCall], clear_color=(0.0, 0.0, 0.0, 1.0),
                    clear_depth: float = 1.0, ctx: moderngl.Context | None = None,
                    float_color: bool = False, depth_format: str = "depth32f",
                    clear_stencil: int = 0, color_formats: Sequence[str] | None = None) -> ReferenceImages:
    """Colour, depth (and stencil) of several draw calls into one RGBA8 (or RGBA32F) framebuffer with a depth
    attachment of ``depth_format`` (pipeline.gl.framebuffer's names), its stencil cleared to ``clear_stencil``;
    with ``color_formats``, colour attachments of those formats instead (``ReferenceImages.attachments``)."""
    ctx = ctx or reference_context()
    has_stencil = DEPTH_TEXTURES[depth_format][3]
    targets = ([COLOR_TEXTURES[f] for f in color_formats] if color_formats is not None
               else [(4, "f4" if float_color else "f1")])
    images, depth, stencil = _render(ctx, size, targets, True, (clear_color, clear_depth),
                                     [GLPass.of(call) for call in calls], depth_format,
                                     clear_stencil if has_stencil else None)
    return ReferenceImages(images[0], depth, stencil, tuple(images))


def reference_draw(size: tuple[int, int], program: Program, attributes: Mapping[str, np.ndarray],
                   uniforms: Mapping[str, Any] | None = None, indices: np.ndarray | None = None,
                   mode: str = "triangles", state: RenderState | None = None,
                   clear_color=(0.0, 0.0, 0.0, 1.0), clear_depth: float = 1.0,
                   first: int = 0, count: int | None = None, ctx: moderngl.Context | None = None,
                   float_color: bool = False, current: Mapping[str, Any] | None = None,
                   depth_format: str = "depth32f", clear_stencil: int = 0, **command: Any) -> ReferenceImages:
    """Colour and depth as llvmpipe renders the draw into an RGBA8 + float32 depth framebuffer.

    With ``float_color`` the colour target is RGBA32F instead, so that shader
    outputs can be compared unrounded; ``depth_format`` picks another depth
    attachment (its stencil, if any, cleared to ``clear_stencil`` and read back).
    ``command`` takes :class:`~pipeline.gl.draw.DrawCall`'s ``instances``,
    ``base_instance``, ``base_vertex`` and ``divisors``.
    """
    call = DrawCall(program, attributes, uniforms or {}, indices, mode, state or RenderState(), first, count,
                    current or {}, **command)
    return reference_frame(size, [call], clear_color, clear_depth, ctx, float_color, depth_format, clear_stencil)


def reference_coverage(size: tuple[int, int], program: Program, attributes: Mapping[str, np.ndarray],
                       uniforms: Mapping[str, Any] | None = None, indices: np.ndarray | None = None,
                       mode: str = "triangles", state: RenderState | None = None,
                       first: int = 0, count: int | None = None,
                       ctx: moderngl.Context | None = None, **command: Any) -> ReferenceCoverage:
    """Which pixels llvmpipe covers: the last primitive id per pixel and the number of fragments.

    The user's vertex shader runs, then a fragment shader that writes
    gl_PrimitiveID + 1 to an R32UI target and adds 1 to a float counter;
    depth testing is off and a depth buffer is attached, so llvmpipe clips
    fully (it uses a guard band only without one). ``command`` as for :func:`reference_draw`.
    """
    ctx = ctx or reference_context()
    state = state or RenderState()
    counting = replace(state, depth_test=None, blend=Blend("one", "one", "one", "one"), color_mask=(True,) * 4)
    call = DrawCall(program, attributes, uniforms or {}, indices, mode, state, first, count, **command)
    (ids, counts), _, _ = _render(ctx, size, [(1, "u4"), (1, "f4")], True, ((0.0, 0.0, 0.0, 0.0), 1.0),
                               [GLPass.of(call, COVERAGE_FRAGMENT, counting)])
    return ReferenceCoverage(ids[..., 0].astype(np.int64) - 1, np.rint(counts[..., 0]).astype(np.int64))

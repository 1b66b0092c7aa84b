"""The chain of stages a draw runs after primitive assembly, built once from the mode, the state and the program.

As Mesa's draw module validates its pipeline from the state
(``draw_pipe_validate.c``), :func:`build_chain` picks each stage once: the
clipper for the primitive kind, culling for triangles or the setup of
points and lines, and the per-fragment order (the depth test before the
fragment shader when the shader neither writes depth nor discards, after it
otherwise). It also picks the engine of the per-fragment stages that have a
compiled twin (:mod:`pipeline.gl.compiled`, bit for bit the NumPy stage's
results): the NumPy stage for a traced draw (the debugger steps through the
reference stages, unless the compiled engine is asked for by name: the same
records either way) or where Numba is missing or not wanted, the compiled
one otherwise. :func:`pipeline.gl.draw.draw_primitives` runs the chain, the
debugger's Stepper walks it, and ``print(chain)`` shows it.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from functools import partial
from typing import Any, NamedTuple

import numpy as np

from pipeline.errors import InputError
from pipeline.gl import compiled
from pipeline.gl.compiled import Engine
from pipeline.gl.framebuffer import Framebuffer
from pipeline.gl.program import Program
from pipeline.gl.stages import per_fragment, raster
from pipeline.gl.stages import records as r
from pipeline.gl.stages.assembly import assemble
from pipeline.gl.stages.clip import (
    CLIP_DISTANCE,
    clip_lines,
    clip_points,
    clip_triangles,
    line_fractions,
    point_visibility,
)
from pipeline.gl.stages.cull import cull, snapped_area, window_determinant
from pipeline.gl.stages.fetch import NUMPY_INDEXING, Indexing
from pipeline.gl.stages.fragment import writes_depth_or_discards
from pipeline.gl.stages.interpolate import PlaneValues, plane_values
from pipeline.gl.stages.ndc import perspective_divide
from pipeline.gl.stages.offset import offset_vertices, polygon_offset
from pipeline.gl.stages.quads import needs_quads
from pipeline.gl.stages.raster import Edges
from pipeline.gl.stages.setup import line_parallelograms, line_quads, point_geometry, point_squares
from pipeline.gl.stages.unfilled import unfilled
from pipeline.gl.stages.viewport import viewport_transform
from pipeline.gl.state import RenderState


@dataclass(frozen=True)
class DrawContext:
    """What every stage of one draw may read besides the record before it."""

    fb: Framebuffer
    program: Program
    state: RenderState                   # viewport resolved to (x, y, width, height)
    interpolation: Mapping[str, str]     # each varying's qualifier
    fs_uniforms: Mapping[str, Any]


@dataclass(frozen=True)
class Stage:
    """One named stage: ``run(context, records so far) -> its record``, kept as ``DrawTrace.<record>``.

    ``records`` maps the DrawTrace names of the records made before
    ("shaded", "primitives", "clipped"...) to them.
    """

    name: str
    record: str
    run: Callable[[DrawContext, Mapping[str, Any]], Any]
    fused: bool = False     # the work of several stages in one pass: run gives their records as a dict


class ClipCounts(NamedTuple):
    """What clipping counts: the primitives it dropped as non-finite, and how many it left."""

    dropped_nonfinite: np.ndarray        # primitive ids
    clipped_primitives: int


def clip_counts(records: Mapping[str, Any]) -> ClipCounts:
    """The clip stage's counts, from its record or, where a fused front end made none, from that stage."""
    clipped = records.get("clipped")
    if clipped is None:
        return records["clip_counts"]
    return ClipCounts(clipped.dropped_nonfinite, len(clipped.primitive_id))


def _clip(clipper: Callable) -> Callable[[DrawContext, Mapping[str, Any]], r.ClipPrimitives]:
    def run(ctx: DrawContext, records: Mapping[str, Any]) -> r.ClipPrimitives:
        edges = {"edge_flags": True} if clipper is clip_triangles and ctx.state.polygon_mode != "fill" else {}
        return clipper(records["shaded"], records["primitives"], ctx.interpolation, ctx.state.clip_distances,
                       ctx.state.provoking_vertex, depth_clamp=ctx.state.depth_clamp, **edges)
    return run


def _ndc(divide: Callable[[r.ClipPrimitives], r.NDCPrimitives]) -> Callable[[DrawContext, Mapping[str, Any]],
                                                                             r.NDCPrimitives]:
    def run(ctx: DrawContext, records: Mapping[str, Any]) -> r.NDCPrimitives:
        return divide(records["clipped"])
    return run


def _window(ctx: DrawContext, records: Mapping[str, Any]) -> r.WindowPrimitives:
    """The divide and the viewport transform in one compiled pass (the untraced compiled chain)."""
    from pipeline.gl.compiled.front_end import window_primitives

    return window_primitives(records["clipped"], ctx.state.viewport, ctx.state.depth_range,
                             ctx.program.geometry is not None)


def _front_end(ctx: DrawContext, records: Mapping[str, Any]) -> dict[str, Any]:
    """Clip, divide, viewport and cull of filled triangles in one compiled pass (the untraced compiled chain).
    The varyings the fragment shader does not read go no further, as GL's linker removes them (Mesa's does):
    no record of this chain is kept, and they would be clipped, gathered and interpolated for nothing."""
    from pipeline.gl.compiled.front_end import front_end

    s = ctx.state
    shaded = records["shaded"]
    reads = ctx.program.fragment.interface.inputs
    if any(name not in reads and name != CLIP_DISTANCE for name in shaded.varyings):
        shaded = replace(shaded, varyings={name: v for name, v in shaded.varyings.items()
                                           if name in reads or name == CLIP_DISTANCE})
    out = front_end(shaded, records["primitives"], ctx.interpolation, s.clip_distances,
                    s.provoking_vertex, s.depth_clamp, s.viewport, s.depth_range, s.cull, s.front_face)
    return {"rasterised": out.rasterised, "clip_counts": ClipCounts(out.dropped_nonfinite, out.clipped_primitives)}


def _viewport(transform: Callable[..., r.WindowPrimitives]) -> Callable[[DrawContext, Mapping[str, Any]],
                                                                        r.WindowPrimitives]:
    def run(ctx: DrawContext, records: Mapping[str, Any]) -> r.WindowPrimitives:
        return transform(records["ndc"], ctx.state.viewport, ctx.state.depth_range, ctx.program.geometry is not None)
    return run


def _cull(measure: Callable[..., tuple[np.ndarray, np.ndarray]]) -> Callable[[DrawContext, Mapping[str, Any]],
                                                                            r.WindowPrimitives]:
    def run(ctx: DrawContext, records: Mapping[str, Any]) -> r.WindowPrimitives:
        window, edges = records["window"], records["clipped"].edges
        return cull(window if edges is None else replace(window, edges=edges), ctx.state.cull, ctx.state.front_face,
                    measure)
    return run


def _unfilled(ctx: DrawContext, records: Mapping[str, Any]) -> r.WindowPrimitives:
    return unfilled(records["culled"], ctx.state.polygon_mode)


def _unfilled_setup(ops: EngineOps) -> Callable[[DrawContext, Mapping[str, Any]], r.WindowPrimitives]:
    def run(ctx: DrawContext, records: Mapping[str, Any]) -> r.WindowPrimitives:
        """The line or point setup of a triangle's edges or corners; the triangles culled before stay counted."""
        polygons = records["unfilled"]
        if ctx.state.polygon_mode == "line":
            out = line_parallelograms(polygons, ctx.state.line_width, ctx.interpolation, ops.line_quads,
                                      _rectangular_lines(ctx))
        else:
            out = point_squares(polygons, np.float32(ctx.state.point_size), ctx.interpolation, ops.point_geometry)
        return replace(out, culled=polygons.culled)
    return run


def _offset_vertices(ctx: DrawContext, records: Mapping[str, Any]) -> r.WindowPrimitives:
    factor, units = ctx.state.polygon_offset  # type: ignore[misc]
    return offset_vertices(records["culled"], factor, units, ctx.fb.depth_unorm_bits)


def _polygon_offset(ctx: DrawContext, records: Mapping[str, Any]) -> r.WindowPrimitives:
    factor, units = ctx.state.polygon_offset  # type: ignore[misc]
    return polygon_offset(records["rasterised"], factor, units, ctx.fb.depth_unorm_bits, ctx.state.provoking_vertex)


def _point_setup(geometry: Callable[..., tuple[np.ndarray, ...]]) -> Callable[[DrawContext, Mapping[str, Any]],
                                                                           r.WindowPrimitives]:
    def run(ctx: DrawContext, records: Mapping[str, Any]) -> r.WindowPrimitives:
        sizes = records["clipped"].point_size     # gl_PointSize per point, where the shader writes it
        use_shader = ctx.state.program_point_size and sizes is not None
        return point_squares(records["window"], sizes if use_shader else np.float32(ctx.state.point_size),
                             ctx.interpolation, geometry)
    return run


def _line_setup(geometry: Callable[..., tuple[np.ndarray, np.ndarray]]) -> Callable[[DrawContext, Mapping[str, Any]],
                                                                                r.WindowPrimitives]:
    def run(ctx: DrawContext, records: Mapping[str, Any]) -> r.WindowPrimitives:
        return line_parallelograms(records["window"], ctx.state.line_width, ctx.interpolation, geometry,
                                   _rectangular_lines(ctx))
    return run


def _rectangular_lines(ctx: DrawContext) -> bool:
    """Whether lines are llvmpipe's rectangles rather than diamond-exit parallelograms: when multisampling
    (Mesa's st_atom_rasterizer.c sets line_rectangular then)."""
    return bool(ctx.fb.samples) and ctx.state.multisample


class EngineOps(NamedTuple):
    """The functions of the stages that have compiled twins, as the chain picked them."""

    line_fractions: Callable[..., tuple[np.ndarray, ...]]   # the line clipper's (stages.clip.line_fractions)
    point_visibility: Callable[..., np.ndarray]              # the point clipper's (stages.clip.point_visibility)
    point_geometry: Callable[..., tuple[np.ndarray, ...]]    # point setup's squares (stages.setup.point_geometry)
    line_quads: Callable[..., tuple[np.ndarray, np.ndarray]]  # line setup's parallelograms (stages.setup.line_quads)
    perspective_divide: Callable[[r.ClipPrimitives], r.NDCPrimitives]   # the divide (stages.ndc)
    viewport_transform: Callable[..., r.WindowPrimitives]   # the viewport transform (stages.viewport)
    snapped_area: Callable[..., tuple[np.ndarray, np.ndarray]]   # culling's grid and area (stages.cull)
    row_spans: Callable[[Edges], r.Spans]                # rasterisation (stages.raster)
    covered: Callable[[r.Spans], r.Coverage]
    evaluate_planes: Callable[..., PlaneValues]          # interpolation (stages.interpolate.plane_values)
    pixel_layers: Callable[..., Any]                     # the depth test and writes (stages.per_fragment)
    depth_test: Callable[..., np.ndarray]
    color_writes: Callable[..., per_fragment.ColorWrites]
    write_colors: Callable[..., None]


NUMPY_OPS = EngineOps(line_fractions, point_visibility, point_geometry, line_quads, perspective_divide, viewport_transform, snapped_area, raster.row_spans, raster.covered, plane_values, per_fragment.pixel_layers,
                        per_fragment.depth_test, per_fragment.color_writes, per_fragment.write_colors)
COMPILED_STAGES = ("clip + ndc + viewport + cull", "ndc + viewport", "ndc", "viewport", "cull", "rasterise", "interpolate", "depth test", "blend + write")


def _compiled_ops() -> EngineOps:
    from pipeline.gl.compiled import clip as compiled_clip
    from pipeline.gl.compiled import cull as compiled_cull
    from pipeline.gl.compiled import interpolate, ndc
    from pipeline.gl.compiled import per_fragment as compiled_per_fragment
    from pipeline.gl.compiled import raster as compiled_raster
    from pipeline.gl.compiled import setup as compiled_setup
    from pipeline.gl.compiled import viewport as compiled_viewport

    return EngineOps(compiled_clip.line_fractions, compiled_clip.point_visibility, compiled_setup.point_geometry,
                     compiled_setup.line_quads, ndc.perspective_divide, compiled_viewport.viewport_transform, compiled_cull.snapped_area, compiled_raster.row_spans, compiled_raster.covered, interpolate.plane_values,
                       compiled_per_fragment.pixel_layers, compiled_per_fragment.depth_test,
                       compiled_per_fragment.color_writes, compiled_per_fragment.write_colors)


@dataclass(frozen=True)
class Chain:
    """The stages of one draw after assembly: those run once on primitives, then the per-fragment order."""

    primitive_stages: tuple[Stage, ...]
    early_z: bool                        # depth test before the fragment shader
    # Per chunk of triangles: these run in turn (pipeline.gl.draw runs chunks side by side in worker threads, the
    # depth test and the writes in draw order on the calling thread).
    fragment_stages: tuple[tuple[str, str], ...]   # (name, DrawTrace record)
    engine: Engine = "numpy"             # of the stages with a compiled twin
    engine_reason: str = "the reference stages"
    ops: EngineOps = NUMPY_OPS         # those stages' functions, of the engine
    shader_engine: Engine = "numpy"      # of the fragment shader (choose_shader_engine)
    shader_engine_reason: str = "the shader executor"
    # The per-fragment stages fused by screen bands (pipeline.gl.compiled.bands, multisampled bands_ms) instead
    # of run chunk by chunk: an untraced draw of filled triangles on the compiled engine whose shader runs once
    # per pixel and, into a multisampled framebuffer, takes no derivatives.
    bands: bool = False

    @property
    def names(self) -> list[str]:
        return [s.name for s in self.primitive_stages] + [name for name, _ in self.fragment_stages]

    def __str__(self) -> str:
        compiled = set(COMPILED_STAGES) if self.engine == "compiled" else set()
        if self.shader_engine == "compiled":
            compiled.add("fragment shader")
        text = " -> ".join(f"{n} (compiled)" if n in compiled else n for n in self.names)
        return text + ", fused by screen bands" if self.bands else text


def choose_engine(engine: str | None, trace: bool, pixels: int, primitives: int) -> tuple[Engine, str]:
    """The engine of a draw's fixed-function stages (:func:`pipeline.gl.compiled.engine`), and why: the NumPy
    stages for a traced draw (the debugger steps through them) unless it names the compiled engine, whose
    records are the same."""
    chosen, reason = compiled.engine(engine, pixels, primitives)         # a bad request is refused first
    if trace and compiled.asked_for(engine) != "compiled":
        return "numpy", "a traced draw runs the reference stages"
    return chosen, reason


class VertexOps(NamedTuple):
    """The stages a draw runs before its chain, of the engine chosen: fetch's index reading and assembly."""

    indexing: Indexing                                   # stages.fetch.Indexing
    assemble: Callable[[r.ShadedVertices, str, str], r.Primitives]   # stages.assembly.assemble


def vertex_ops(engine: str | None, trace: bool, pixels: int, elements: int) -> VertexOps:
    """How a draw of ``elements`` into ``pixels`` fetches its vertices and assembles its primitives: the
    compiled twins on the compiled engine (:func:`choose_engine`), the same records."""
    chosen, _ = choose_engine(engine, trace, pixels, elements)
    if chosen == "numpy":
        return VertexOps(NUMPY_INDEXING, assemble)
    from pipeline.gl.compiled import assembly
    from pipeline.gl.compiled.fetch import INDEXING

    return VertexOps(INDEXING, assembly.assemble)


def choose_shader_engine(engine: str | None, trace: bool, pixels: int, primitives: int) -> tuple[Engine, str]:
    """The engine of a draw's shaders, and why: native kernels (:mod:`pipeline.glsl.compiled`) for a big draw
    on the compiled engine, or wherever ``PIPELINE_SHADER_ENGINE=compiled`` asks on that engine; the executor
    for a traced draw (the debugger's engine), on the NumPy engine, for ``PIPELINE_SHADER_ENGINE=numpy``, and
    for a small draw: compiling a shader the first time takes seconds, more than a small draw saves."""
    stages, _ = choose_engine(engine, trace, pixels, primitives)
    asked = os.environ.get("PIPELINE_SHADER_ENGINE", "auto")
    if asked not in compiled.ENGINES:
        raise InputError(f"PIPELINE_SHADER_ENGINE must be one of {', '.join(compiled.ENGINES)}, got {asked!r}")
    if trace:
        return "numpy", "a traced draw runs the shader executor"
    if stages == "numpy":
        return "numpy", "the draw runs on the NumPy engine"
    if asked != "auto":
        return asked, f"asked for (PIPELINE_SHADER_ENGINE={asked})"          # type: ignore[return-value]
    if pixels >= compiled.BIG_DRAW_PIXELS or primitives >= compiled.BIG_DRAW_PRIMITIVES:
        return "compiled", "a big draw on the compiled engine"
    return "numpy", "a small draw: compiling its shaders would cost more than it saves"


def not_compiled(state: RenderState, depth_format: str = "depth32f",
                 color_formats: tuple[str, ...] = ("rgba8",)) -> str | None:
    """The first per-fragment feature of ``state`` (into a depth buffer of ``depth_format`` and colour
    attachments of ``color_formats``) that the compiled twins do not have, so that the draw runs the NumPy
    stages; None when they have all."""
    new_factors = {"constant_color", "one_minus_constant_color", "constant_alpha", "one_minus_constant_alpha",
                   "src_alpha_saturate"}
    b = state.blend
    for on, what in ((state.stencil is not None, "stencil test"),
                     (depth_format != "depth32f", f"{depth_format} depth buffer"),
                     (color_formats != ("rgba8",), "colour attachments other than one rgba8"),
                     (b is not None and bool(new_factors & {b.src_rgb, b.dst_rgb, b.src_alpha, b.dst_alpha}),
                      "constant or saturate blend factor"),
                     (state.logic_op is not None, "logic op")):
        if on:
            return what
    return None


def sample_shading(state: RenderState, samples: int) -> bool:
    """Whether GL_SAMPLE_SHADING runs the fragment shader per sample into a framebuffer of ``samples``:
    glMinSampleShading's fraction of them is more than one."""
    return state.min_sample_shading is not None and bool(np.ceil(np.float32(state.min_sample_shading) * samples) > 1)


def shades_per_sample(state: RenderState, program: Program, samples: int) -> bool:
    """Whether the fragment shader runs once per sample (else once per pixel) into a framebuffer of
    ``samples`` (0: one): multisampling on and :func:`sample_shading`, or a shader reading gl_SampleID or
    gl_SamplePosition, or with ``sample`` inputs."""
    return bool(samples) and state.multisample and (sample_shading(state, samples) or program.shades_per_sample)


def build_chain(mode: str, state: RenderState, program: Program, engine: str | None = None,
                trace: bool = False, pixels: int = 0, primitives: int = 0, depth_format: str = "depth32f",
                color_formats: tuple[str, ...] = ("rgba8",), samples: int = 0) -> Chain:
    """The chain for ``primitives`` of ``mode`` ("points", "lines" or "triangles") into ``pixels`` (of ``samples`` each, 0: one) under
    ``state``, on the engine ``engine`` asks for (:func:`pipeline.gl.compiled.engine`; a traced draw runs
    the NumPy stages unless it names the compiled engine, and so does a draw with state the compiled twins
    lack, :func:`not_compiled`; its shaders: :func:`choose_shader_engine`)."""
    chosen, reason = choose_engine(engine, trace, pixels, primitives)
    missing = not_compiled(state, depth_format, color_formats)
    if chosen == "compiled" and missing is not None:
        chosen, reason = "numpy", f"{missing}: not compiled"
    shader_engine, shader_reason = choose_shader_engine(engine, trace, pixels, primitives)
    ops = _compiled_ops() if chosen == "compiled" else NUMPY_OPS
    clipper = {"points": partial(clip_points, visibility=ops.point_visibility),
               "lines": partial(clip_lines, fractions=ops.line_fractions),
               "triangles": clip_triangles}[mode]
    last: tuple[Stage, ...] = {"points": (Stage("point setup", "rasterised", _point_setup(ops.point_geometry)),),
                               "lines": (Stage("line setup", "rasterised", _line_setup(ops.line_quads)),),
                               "triangles": (Stage("cull", "rasterised", _cull(ops.snapped_area)),)}[mode]
    # GL_POLYGON_OFFSET_FILL, _LINE or _POINT: the offset enabled for the triangles' polygon mode.
    offset = state.polygon_offset is not None and state.polygon_mode in state.polygon_offset_modes
    if mode == "triangles" and state.polygon_mode != "fill":      # glPolygonMode: edges or corners, after culling
        last = (Stage("cull", "culled", _cull(window_determinant)),
                *((Stage("polygon offset", "culled", _offset_vertices),) if offset else ()),
                Stage("polygon mode", "unfilled", _unfilled),
                Stage(f"{state.polygon_mode} setup", "rasterised", _unfilled_setup(ops)))
    primitive_stages = (Stage("clip", "clipped", _clip(clipper)), Stage("ndc", "ndc", _ndc(ops.perspective_divide)),
                        Stage("viewport", "window", _viewport(ops.viewport_transform)), *last)
    if chosen == "compiled" and not trace:      # no record is kept: stages fused into one pass
        if mode == "triangles" and state.polygon_mode == "fill" and program.geometry is None:
            primitive_stages = (Stage("clip + ndc + viewport + cull", "rasterised", _front_end, fused=True),)
        else:
            primitive_stages = (primitive_stages[0], Stage("ndc + viewport", "window", _window), *last)
    if mode == "triangles" and offset and state.polygon_mode == "fill":
        primitive_stages += (Stage("polygon offset", "rasterised", _polygon_offset),)
    early_z = not writes_depth_or_discards(program.fragment)
    shading = [("depth test", "depth_passed"), ("fragment shader", "shaded_fragments")]
    if not early_z:
        shading.reverse()
    # Fused by bands: no records between the per-fragment stages (so not traced), triangles as they are set
    # up here (not polygon mode's lines and points, nor points with gl_PointCoord), the shader once per pixel
    # (multisampled: pipeline.gl.compiled.bands_ms), in 2x2 quads (a shader that takes derivatives) only into
    # a single-sampled framebuffer.
    bands = (chosen == "compiled" and not trace and mode == "triangles" and state.polygon_mode == "fill"
             and not (samples and needs_quads(program.fragment)) and not shades_per_sample(state, program, samples))
    return Chain(primitive_stages, early_z,
                 (("rasterise", "coverage"), ("interpolate", "fragments"), *shading, ("blend + write", "")),
                 chosen, reason, ops, shader_engine, shader_reason, bands)

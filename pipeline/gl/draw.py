"""``draw``: one GL draw call, stage by stage, into a Framebuffer.

>>> import numpy as np
>>> import pipeline as pl
>>> program = pl.Program(pl.shader_path("lecture_old.vert"), pl.shader_path("lecture_red.frag"))
>>> fb = pl.Framebuffer(8, 8)
>>> fb.clear()
>>> triangle = np.array([[-1, -1, 0, 1], [1, -1, 0, 1], [-1, 1, 0, 1]], np.float32)
>>> trace = pl.draw(fb, program, {"vPosition": triangle}, trace=True)
>>> trace.clipped.pos_clip.shape  # every record of every stage, to read in a debugger
(1, 3, 4)
>>> fb.image()[7, 0].tolist(), fb.image()[0, 7].tolist()   # bottom-left inside, top-right not
([255, 0, 0, 255], [0, 0, 0, 255])
"""

from __future__ import annotations

import contextvars
import sys
import threading
import time
import types
from collections import deque
from collections.abc import Callable, Iterator, Mapping
from concurrent.futures import Future, ThreadPoolExecutor
from contextlib import contextmanager, nullcontext
from dataclasses import dataclass, field, replace
from functools import partial
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from pipeline.errors import InputError, InputTypeError
from pipeline.gl.band_queue import BandQueue, Piece
from pipeline.gl.chain import (
    Chain,
    DrawContext,
    EngineOps,
    build_chain,
    choose_shader_engine,
    clip_counts,
    sample_shading,
    shades_per_sample,
    vertex_ops,
)
from pipeline.gl.framebuffer import Framebuffer
from pipeline.gl.program import Program
from pipeline.gl.stages import records as r
from pipeline.gl.stages.cull import signed_area
from pipeline.gl.stages.fetch import Counts, Indexing, fetch, restart_index
from pipeline.gl.stages.fragment import shade_fragments
from pipeline.gl.stages.geometry_shader import (
    check_draw_mode,
    geometry_primitives,
    shade_geometry,
)
from pipeline.gl.stages.interpolate import Column, interpolate, value_layout, with_planes
from pipeline.gl.stages.layers import by_layer
from pipeline.gl.stages.multisample import (
    ROW_REACH,
    SAMPLES,
    SampleRows,
    SampleSpans,
    alpha_coverage,
    centroid_varyings,
    coverage_masks,
    per_sample_fragments,
    sample_depths,
    sample_rows,
    sample_spans,
    state_mask,
)
from pipeline.gl.stages.per_fragment import (
    ColorWrites,
    PixelLayers,
    stencil_faces,
    stencil_on,
)
from pipeline.gl.stages.quads import needs_quads, quad_coverage
from pipeline.gl.stages.raster import ONE, spans
from pipeline.gl.stages.vertex import shade_vertices
from pipeline.gl.state import RenderState
from pipeline.gl.threads import threads
from pipeline.glsl.executor.watchdog import Watchdog, budget
from pipeline.simd.fpstate import denormal_mode

# Fragment work is cut into chunks of whole triangles of about this many
# fragments, so memory stays bounded at 4K and with millions of triangles;
# it also keeps temporaries under glibc's 32 MiB mmap threshold, so they are
# reused from the heap instead of page-faulted in afresh.
CHUNK_FRAGMENTS = 200_000

# An untraced draw of more primitives than this runs from the vertex shader on in pieces of this many
# primitives, in draw order, so that no stage holds an array over the whole mesh past fetch; a traced
# draw keeps every record whole.
CHUNK_PRIMITIVES = 1 << 16


@dataclass(frozen=True)
class DrawCall:
    """One draw call's inputs besides the framebuffer: what :func:`draw` and the reference GL both take."""

    program: Program
    attributes: Mapping[str, np.ndarray]
    uniforms: Mapping[str, Any] = field(default_factory=dict)
    indices: np.ndarray | None = None
    mode: str = "triangles"
    state: RenderState = RenderState()
    first: Counts = 0                 # a sequence, with count's, for a multi-draw
    count: Counts = None
    current: Mapping[str, Any] = field(default_factory=dict)   # glVertexAttrib4f values of inputs given no array
    instances: int = 1
    base_instance: int = 0
    base_vertex: Counts = 0
    divisors: Mapping[str, int] = field(default_factory=dict)  # glVertexAttribDivisor of instanced arrays

    def run(self, fb: Framebuffer, trace: bool = False, engine: str | None = None) -> DrawTrace:
        """:func:`draw` this call into ``fb`` (on ``engine``, as :func:`draw` takes it)."""
        return draw(fb, self.program, self.attributes, self.uniforms, self.indices, self.mode, self.state,
                    trace, self.first, self.count, self.current, engine=engine, instances=self.instances,
                    base_instance=self.base_instance, base_vertex=self.base_vertex, divisors=self.divisors)


@dataclass(repr=False)
class DrawTrace:
    """The records of one draw. With ``trace=False`` only the counts are kept."""

    counts: dict[str, int] = field(default_factory=dict)
    # Wall time per stage, summed over the threads; with trace=False chunks are
    # rasterised and shaded side by side, so the stages can add up to more than the draw took.
    seconds: dict[str, float] = field(default_factory=dict)
    vertices: r.Vertices | None = None
    geometry: r.GeometryVertices | None = None   # model, world, view, clip space, where the matrices are known
    shaded: r.ShadedVertices | None = None
    primitives: r.Primitives | None = None
    emitted: r.GeometryShaded | None = None        # a geometry shader's emitted vertices and strips,
    emitted_primitives: r.Primitives | None = None  # and the primitives made of them (rows of ``emitted``)
    clipped: r.ClipPrimitives | None = None
    ndc: r.NDCPrimitives | None = None
    window: r.WindowPrimitives | None = None
    rasterised: r.WindowPrimitives | None = None   # triangles after culling, or those covering points and lines
    culled: r.WindowPrimitives | None = None       # polygon mode line or point: the triangles after culling,
    unfilled: r.WindowPrimitives | None = None     # and the lines or points of their edges or corners
    # Into a layered framebuffer: the records of each layer a primitive was drawn into, by layer (the
    # records from clipping on, and the pixels, are there; those before it here).
    layers: dict[int, DrawTrace] = field(default_factory=dict)

    chain: Chain | None = None                          # the stages this draw ran, in order
    state: RenderState | None = None                    # the draw's state, viewport resolved
    before: tuple[np.ndarray, np.ndarray] | None = None  # (colour, depth) of the framebuffer before the draw
    stencil_before: np.ndarray | None = None            # its stencil buffer before the draw, if it has one
    depth_format: str = "depth32f"                      # its depth buffer's format
    reads_facing: bool = False                          # its fragment shader reads gl_FrontFacing
    coverage: list[r.Coverage] = field(default_factory=list)          # one per chunk
    fragments: list[r.Fragments] = field(default_factory=list)
    shaded_fragments: list[r.ShadedFragments] = field(default_factory=list)
    depth_passed: list[np.ndarray] = field(default_factory=list)

    def __str__(self) -> str:
        return "draw: " + ", ".join(f"{k} {v}" for k, v in self.counts.items())

    @property
    def drawn_primitives(self) -> r.Primitives | None:
        """The primitives the clipper took, which the records after it number: the geometry shader's where
        the program has one, else primitive assembly's."""
        return self.emitted_primitives if self.emitted_primitives is not None else self.primitives

    __repr__ = __str__        # the records themselves show their fields' shapes (pipeline.gl.stages.records)

    @contextmanager
    def timed(self, stage: str) -> Iterator[None]:
        """Add the wall time of the ``with`` block to ``seconds[stage]``."""
        t0 = time.perf_counter()
        try:
            yield
        finally:
            with _TIMING:
                self.seconds[stage] = self.seconds.get(stage, 0.0) + time.perf_counter() - t0


_TIMING = threading.Lock()     # DrawTrace.timed is called from the draw's worker threads too


def draw(fb: Framebuffer, program: Program, attributes: Mapping[str, ArrayLike],
         uniforms: Mapping[str, Any] | None = None, indices: ArrayLike | None = None,
         mode: str = "triangles", state: RenderState | None = None, trace: bool = False,
         first: Counts = 0, count: Counts = None, current: Mapping[str, Any] | None = None,
         watchdog: Watchdog | None = None, engine: str | None = None, instances: int = 1,
         base_instance: int = 0, base_vertex: Counts = 0, divisors: Mapping[str, int] | None = None) -> DrawTrace:
    """Run one draw call into ``fb`` and return what each stage produced.

    Vertex shader inputs are bound as GL binds them (:mod:`pipeline.gl.stages.fetch`):
    an input with no array reads ``current[name]``, else (0, 0, 0, 1); an
    array with fewer components is completed from (0, 0, 0, 1).

    The call is any of GL 3.3's drawing commands (:mod:`pipeline.gl.stages.fetch`):
    ``instances`` draws the vertices that many times, gl_InstanceID 0, 1, ...,
    the arrays named in ``divisors`` advancing once every that many instances
    from row ``base_instance``; ``base_vertex`` is added to every index;
    ``first`` and ``count`` given as sequences make a multi-draw.

    With ``trace=False`` the chunks of a big draw are rasterised, interpolated
    and shaded in worker threads, side by side, while the calling thread does
    the depth tests and writes in primitive order (the same image);
    ``trace=True`` runs every stage in turn on the calling thread, to step
    through in a debugger. An untraced draw of more than
    :data:`CHUNK_PRIMITIVES` primitives runs from the vertex shader on in
    pieces of that many, in draw order, each shading the vertices its
    primitives use, so that its memory is set by the piece and not by the
    mesh (a traced draw keeps every record whole): the same image, bit for bit.

    All the draw's shader runs share one ``watchdog`` budget (default: a
    million loop passes or 30 s); past it, :class:`~pipeline.glsl.executor.watchdog.ShaderTimeout`.

    ``engine`` ("auto", "numpy" or "compiled"; None: the ``PIPELINE_ENGINE``
    environment variable, else "auto") picks the per-fragment stages' engine
    (:mod:`pipeline.gl.compiled`): the same image either way, bit for bit.
    """
    # GL has no floating-point exceptions: NaN and inf in the geometry flow through (and are dropped
    # or clipped where GL says), without NumPy's warnings. Denormals are flushed, as everywhere in
    # llvmpipe's draw (its generated code sets the CPU's FTZ and DAZ bits and its C clipper and setup
    # run after it): a vertex with w above 2^126 has 1/w = 0 and lands on the viewport's centre.
    with budget(watchdog), np.errstate(all="ignore"), denormal_mode("flush"):
        return _draw(fb, program, attributes, uniforms, indices, mode, state, trace, first, count, current, engine,
                     dict(instances=instances, base_instance=base_instance, base_vertex=base_vertex,
                          divisors=divisors))


def _draw(fb, program, attributes, uniforms, indices, mode, state, trace, first, count, current,
          engine, command) -> DrawTrace:
    for name, value, kind in (("fb", fb, Framebuffer), ("program", program, Program),
                              ("state", state or RenderState(), RenderState)):
        if not isinstance(value, kind):
            raise InputTypeError(f"{name} must be a {kind.__name__}, got {type(value).__name__}")
    if not isinstance(attributes, Mapping) or (uniforms is not None and not isinstance(uniforms, Mapping)):
        raise InputTypeError("attributes and uniforms must be mappings of names to values "
                             f"(dicts), got {type(attributes).__name__} and {type(uniforms).__name__}")
    state = state or RenderState()
    vs_uniforms, fs_uniforms = program.stage_uniforms(uniforms or {}, state.depth_range)
    program.fragment.check_uniforms(fs_uniforms)      # now, not after the depth test has written
    gs_uniforms = program.geometry_uniforms(uniforms or {}, state.depth_range)
    check_draw_mode(program.geometry, mode)
    if program.geometry is not None:
        program.geometry.check_uniforms(gs_uniforms)
    out = DrawTrace()
    with out.timed("fetch"):
        restart = restart_index(indices, state.primitive_restart, state.primitive_restart_fixed_index)
        ops = vertex_ops(engine, trace, fb.width * fb.height, 0 if indices is None else np.size(indices))
        vertices = fetch(attributes, indices, first, count, program.vertex.interface.inputs, current,
                         restart_index=restart, indexing=ops.indexing, **command)
    shader_engine, _ = choose_shader_engine(engine, trace, fb.width * fb.height, len(vertices.vertex_id))
    out.seconds["vertex shader"] = 0.0                  # the stages' times in draw order
    with out.timed("assembly"):
        primitives = ops.assemble(vertices, mode, state.provoking_vertex)
    out.counts.update(vertices=len(vertices.vertex_id), primitives=len(primitives.primitive_id))
    if trace or len(primitives.primitive_id) <= CHUNK_PRIMITIVES:
        with out.timed("vertex shader"):
            shaded = shade_vertices(vertices, program.vertex, vs_uniforms, shader_engine,
                                    None if program.geometry else program.unwritten_inputs)
        if trace:
            out.vertices, out.shaded, out.primitives = vertices, shaded, primitives
        shaded, primitives = _geometry_stage(program, shaded, primitives, gs_uniforms, state, shader_engine, out)
        with _band_queue(out) as bands:
            return _draw_layers(fb, program, shaded, primitives, fs_uniforms, state, trace, out, engine,
                                bands=bands.piece())
    counts: dict[str, int] = {}
    counting = threading.Lock()

    def front_end(piece: Piece, part_vertices: r.Vertices, part: r.Primitives) -> None:
        with out.timed("vertex shader"):
            shaded = shade_vertices(part_vertices, program.vertex, vs_uniforms, shader_engine,
                                    None if program.geometry else program.unwritten_inputs)
        made = DrawTrace(seconds=out.seconds)              # the piece's counts
        shaded, part = _geometry_stage(program, shaded, part, gs_uniforms, state, shader_engine, made)
        made = _draw_layers(fb, program, shaded, part, fs_uniforms, state, False, made, engine,
                            len(primitives.primitive_id), bands=piece)
        with counting:
            for name, value in made.counts.items():
                counts[name] = counts.get(name, 0) + value
            out.chain = made.chain

    # Piece by piece in draw order, at most two in flight. With the band kernels a piece's front end is a task
    # too (the vertex shader to the bands' binning), run beside the bands of the piece before it and the front
    # end of the next; otherwise (render to texture, a geometry shader, whose primitives the chain is not built
    # for here) it runs here, in turn.
    tasks = (not fb.images and program.geometry is None
             and _chain(fb, program, state, primitives.mode, engine, False, len(primitives.primitive_id)).bands)
    with _band_queue(out) as bands:
        if tasks:
            bands.start()                    # the threads, while this one cuts the first pieces
        for k, cut in enumerate(_pieces(vertices, primitives, ops.indexing)):
            bands.wait(k - 2)
            part_vertices, part = cut()      # after the wait: no third piece's vertices held meanwhile
            piece = bands.piece()
            if tasks:
                bands.front(piece, partial(front_end, piece, part_vertices, part))
            else:
                front_end(piece, part_vertices, part)
        bands.drain()
        out.counts.update(counts)
    return out


def _geometry_stage(program: Program, shaded: r.ShadedVertices, primitives: r.Primitives,
                    gs_uniforms: Mapping[str, Any], state: RenderState,
                    engine: str, out: DrawTrace) -> tuple[r.ShadedVertices, r.Primitives]:
    """The vertices and primitives the clipper takes: those of the program's geometry shader
    (:mod:`pipeline.gl.stages.geometry_shader`, on the executor for either engine), else the vertex shader's.
    A traced draw keeps both records."""
    if program.geometry is None:
        return shaded, primitives
    with out.timed("geometry shader"):
        emitted = shade_geometry(shaded, primitives, program.geometry, gs_uniforms, engine, program.unwritten_inputs)
        shaded, primitives = geometry_primitives(emitted, state.provoking_vertex)
    if out.shaded is not None:            # traced
        out.emitted, out.emitted_primitives = emitted, primitives
    out.counts.update(emitted_vertices=out.counts.get("emitted_vertices", 0) + len(emitted.pos_clip))
    return shaded, primitives


def _chain(fb: Framebuffer, program: Program, state: RenderState, mode: str, engine: str | None, trace: bool,
           primitives: int) -> Chain:
    """The chain of stages for a draw of ``primitives`` of ``mode`` into ``fb`` (:func:`build_chain`)."""
    return build_chain(mode, state, program, engine, trace, fb.width * fb.height, primitives, fb.depth_format,
                       fb.color_formats, fb.samples)


@contextmanager
def _band_queue(out: DrawTrace) -> Iterator[BandQueue]:
    """The draw's band tasks (:mod:`pipeline.gl.band_queue`), all done when the block ends, their fragments
    added to ``out``'s counts."""
    workers, _ = threads()          # read (and checked) before anything is drawn
    with BandQueue(workers - 1) as bands:      # beside the calling thread
        yield bands
        bands.drain()
    if bands.fragments or bands.shaded:
        out.counts["fragments"] += bands.fragments
        out.counts["shaded_fragments"] += bands.shaded


def _pieces(vertices: r.Vertices, primitives: r.Primitives,
            indexing: Indexing) -> Iterator[Callable[[], tuple[r.Vertices, r.Primitives]]]:
    """The draw cut into runs of at most CHUNK_PRIMITIVES primitives, all of one size but the last (so that
    pieces whose front ends run side by side end together), in draw order, each with the vertices it uses
    (as llvmpipe's draw module splits a big draw, draw_pt_vsplit.c: a vertex that two pieces share is
    shaded in each, to the same bits), renumbered by ``indexing.piece_vertices``. The primitives keep their
    numbers in the draw. Each piece comes as the call that cuts it, to be made in order when the piece is
    wanted (so that a piece's arrays are made no sooner)."""
    count = len(primitives.primitive_id)
    size = -(-count // -(-count // CHUNK_PRIMITIVES)) if count else 1

    def cut(s: slice) -> tuple[r.Vertices, r.Primitives]:
        used, rows = indexing.piece_vertices(primitives.vertices[s].reshape(-1))
        # The piece's rows of each array: a view where they follow each other (a mesh's pieces mostly do).
        which = slice(int(used[0]), int(used[-1]) + 1) if len(used) and used[-1] - used[0] + 1 == len(used) else used
        part_vertices = r.Vertices({k: _rows(a, which) for k, a in vertices.attributes.items()},
                                   _rows(vertices.vertex_id, which), rows,
                                   instance_id=None if vertices.instance_id is None
                                   else _rows(vertices.instance_id, which))
        return part_vertices, replace(primitives, vertices=rows.reshape(primitives.vertices[s].shape),
                                      primitive_id=primitives.primitive_id[s],
                                      instance_id=None if primitives.instance_id is None else primitives.instance_id[s])

    for lo in range(0, count, size):
        yield partial(cut, slice(lo, lo + size))


def _rows(a: np.ndarray, which: slice | np.ndarray) -> np.ndarray:
    """Rows ``which`` of ``a``: a view for a slice, else gathered (np.take: several times fancy indexing's speed)."""
    return a[which] if isinstance(which, slice) else np.take(a, which, axis=0)


def draw_primitives(fb: Framebuffer, program: Program, shaded: r.ShadedVertices, primitives: r.Primitives,
                    fs_uniforms: Mapping[str, Any], state: RenderState, trace: bool = False,
                    out: DrawTrace | None = None, engine: str | None = None) -> DrawTrace:
    """The stages after primitive assembly, as :func:`pipeline.gl.chain.build_chain` orders them: clip, divide,
    viewport, cull or set up, then per chunk rasterise, interpolate, depth test and shade (in the chain's
    order), blend and write.

    Separate from :func:`draw` so that a comparison can start here with another
    implementation's clip coordinates (``pipeline.reference.diff``, isolated mode).
    Runs, as :func:`draw` does, with denormals flushed and without NumPy's float warnings.
    """
    out = out if out is not None else DrawTrace()
    with np.errstate(all="ignore"), denormal_mode("flush"), _band_queue(out) as bands:
        return _draw_layers(fb, program, shaded, primitives, fs_uniforms, state, trace, out, engine,
                            bands=bands.piece())


def _draw_layers(fb, program, shaded, primitives, fs_uniforms, state, trace, out, engine,
                 in_draw: int | None = None, *, bands: Piece) -> DrawTrace:
    """:func:`draw_primitives`, of ``primitives`` that are a piece of a draw of ``in_draw`` primitives
    (which picks the engines, as for the whole draw); its band tasks go to the piece ``bands``, sealed
    here, whose queue's owner waits for them. Into a layered framebuffer, each layer's primitives
    (:mod:`pipeline.gl.stages.layers`) into that layer's framebuffer, in layer order, each with a record
    of its own (``out.layers``, traced) and their counts summed in ``out``."""
    try:
        if not fb.layers:
            return _draw_piece(fb, program, shaded, primitives, fs_uniforms, state, trace, out, engine, in_draw,
                               bands)
        whole = len(primitives.primitive_id) if in_draw is None else in_draw
        for layer, part in by_layer(primitives, len(fb.layers)):
            made = _draw_piece(fb.layers[layer], program, shaded, part, fs_uniforms, state, trace,
                               DrawTrace(seconds=out.seconds), engine, whole, bands)
            for name, value in made.counts.items():
                out.counts[name] = out.counts.get(name, 0) + value
            out.chain = made.chain
            if trace:
                made.vertices, made.shaded, made.primitives = out.vertices, out.shaded, out.primitives
                made.emitted, made.emitted_primitives = out.emitted, part
                out.layers[layer], out.state = made, made.state
        return out
    finally:
        bands.seal()


def _draw_piece(fb, program, shaded, primitives, fs_uniforms, state, trace, out, engine, in_draw: int | None,
                bands: Piece) -> DrawTrace:
    interpolation = program.interpolation
    _check_clip_distances(state, shaded)
    carried = set(interpolation) | ({"gl_ClipDistance"} if state.clip_distances else set())
    shaded = replace(shaded, varyings={k: v for k, v in shaded.varyings.items() if k in carried})
    ox, oy = fb.origin
    if trace and (ox or oy):
        raise InputError(f"a traced draw needs a framebuffer at the origin (the records' pixels are window "
                         f"coordinates), got origin {fb.origin}")
    viewport = tuple(state.viewport or (ox, oy, fb.width, fb.height))
    chain = _chain(fb, program, state, primitives.mode, engine, trace,
                   len(primitives.primitive_id) if in_draw is None else in_draw)
    ctx = DrawContext(fb, program, replace(state, viewport=viewport), interpolation, fs_uniforms)
    records: dict[str, Any] = {"shaded": shaded, "primitives": primitives}
    for stage in chain.primitive_stages:
        with out.timed(stage.name):
            made = stage.run(ctx, records)
            records.update(made if stage.fused else {stage.record: made})
    clipped, rasterised = records.get("clipped"), records["rasterised"]
    dropped, clipped_primitives = clip_counts(records)
    vx, vy, vw, vh = viewport
    window = (ox, oy, ox + fb.width, oy + fb.height)         # the framebuffer's pixels, in window coordinates
    bounds = (max(vx, window[0]), max(vy, window[1]), min(vx + vw, window[2]), min(vy + vh, window[3]))
    if (primitives.mode == "points" or primitives.mode == "triangles" and state.polygon_mode == "point") \
            and not state.program_point_size:
        # A point is kept or dropped by its centre, and llvmpipe lets a wide one of
        # glPointSize cover pixels outside the viewport (one of gl_PointSize it does not).
        bounds = window
    if state.scissor is not None:                 # the scissor test: no fragment outside its box is made
        sx, sy, sw, sh = state.scissor
        bounds = (max(bounds[0], sx), max(bounds[1], sy), min(bounds[2], sx + sw), min(bounds[3], sy + sh))
        bounds = (bounds[0], bounds[1], max(bounds[2], bounds[0]), max(bounds[3], bounds[1]))
    out.counts.update(dropped_nonfinite=len(dropped), clipped_primitives=clipped_primitives,
                      culled=len(rasterised.culled), rasterised_triangles=len(rasterised.primitive_id))
    out.chain = chain
    if trace:
        out.clipped, out.ndc, out.window, out.rasterised = clipped, records["ndc"], records["window"], rasterised
        out.culled, out.unfilled = records.get("culled"), records.get("unfilled")
        out.state = ctx.state
        out.before = (fb.color.copy(), fb.depth.copy())
        out.stencil_before = None if fb.stencil is None else fb.stencil.copy()
        out.depth_format = fb.depth_format
        out.reads_facing = reads_facing(program)
    ops = chain.ops
    tested = state.depth_test is not None or stencil_on(fb, state)    # a depth or stencil test runs
    # Multisampled, the tests run per sample, after the shader with alpha-to-coverage or gl_SampleMask
    # (which the shader makes) and GL_MULTISAMPLE off (which tests sample 0 alone).
    early = chain.early_z and tested and not (fb.samples and (not state.multisample or state.alpha_to_coverage
                                                              or "gl_SampleMask" in program.fragment.interface.outputs))
    work = _FragmentWork(fb, program, fs_uniforms, state, early, out, trace, ops, primitives.gl_primitive_id,
                         chain.shader_engine, shared_pixels=primitives.mode == "triangles" and state.polygon_mode != "fill"
                         or _split(rasterised))
    depth = trace or tested or "gl_FragCoord" in program.fragment.interface.inputs   # something reads window z
    if chain.bands:
        (_draw_sample_bands if fb.samples else _draw_bands)(work, rasterised, bounds, interpolation, depth, bands)
    else:
        bands.drain()                      # the chunks write on this thread, after every band put before
        _draw_chunks(work, rasterised, bounds, interpolation, depth)
    if fb.images:                          # into the textures whose images are attached (render to texture),
        bands.drain()                      # piece by piece
    fb.write_images()
    out.counts.update(fragments=work.fragments, shaded_fragments=work.shaded)
    return out


def _split(rasterised: r.WindowPrimitives) -> bool:
    """Whether the clipper cut some primitive into several triangles (they come in draw order, so a
    primitive's triangles are next to each other)."""
    primitive_id = rasterised.primitive_id
    return bool(np.any(primitive_id[1:] == primitive_id[:-1]))


def _draw_chunks(work: _FragmentWork, rasterised: r.WindowPrimitives, bounds: tuple[int, int, int, int],
                 interpolation: Mapping[str, str], depth: bool) -> None:
    """The per-fragment stages chunk by chunk (a chunk of fragments at a time through each stage): the
    traced draws', and the untraced ones' that the screen-band kernels do not take."""
    fb, state, program, trace = work.fb, work.state, work.program, work.trace
    chunks = _chunks(rasterised, bounds, ROW_REACH if fb.samples and state.multisample else 0)
    parallel = not trace and len(chunks) > 1
    workers, _ = threads()
    ahead = workers if parallel else 0
    with _worker_pool(workers) if parallel else nullcontext() as pool:
        run = partial(_submit, pool)
        # Chunks in draw order: rasterised, interpolated and (without an early depth test) shaded in the
        # pool; the early depth test and then, a few chunks behind, the writes on this thread.
        shading: deque[Future] = deque()
        for task in _fragment_chunks(rasterised, chunks, bounds, interpolation, work.ops, work.out, run,
                                     ahead if work.early_z else 0, then=None if work.early_z else work.shade,
                                     quads=needs_quads(program.fragment), keep_coverage=trace, depth=depth,
                                     multisample=bool(fb.samples) and state.multisample,
                                     centroid=program.centroid, per_sample=_per_sample(fb, state, program),
                                     provoking_vertex=state.provoking_vertex):
            if work.early_z:
                chunk = task.result()
                work.early_tests(chunk)
                task = run(work.shade, chunk)
            shading.append(task)
            if len(shading) > ahead:
                work.write(shading.popleft().result())
        while shading:
            work.write(shading.popleft().result())


# Threads at work on a draw's fragments (with trace=False), pipeline.gl.threads.threads() of them: chunks
# are rasterised, interpolated and shaded in that many pool threads while the calling thread tests and
# writes them in order; band tasks run in the calling thread and one pool thread fewer (1: all on the
# calling thread). NumPy and the kernels let go of the GIL in their loops, so the threads share the cores
# much as llvmpipe's do.


@contextmanager
def _worker_pool(workers: int) -> Iterator[ThreadPoolExecutor]:
    """The draw's ``workers`` worker threads; on an error (a shader's timeout, Ctrl-C) the chunks not yet
    started are dropped rather than run."""
    pool = ThreadPoolExecutor(max_workers=workers, thread_name_prefix="pipeline")
    try:
        yield pool
    except BaseException:
        pool.shutdown(wait=True, cancel_futures=True)
        raise
    pool.shutdown(wait=True)


def _submit(pool: ThreadPoolExecutor | None, fn: Callable[..., Any], *args: Any) -> Future:
    """``fn(*args)`` in the pool, or now on this thread when there is none (a trace, or one chunk)."""
    if pool is not None:
        return pool.submit(contextvars.copy_context().run, _in_worker, fn, *args)   # the watchdog's budget
    done: Future = Future()
    done.set_result(fn(*args))
    return done


def _in_worker(fn: Callable[..., Any], *args: Any) -> Any:
    """``fn(*args)`` with the draw's float settings, which each thread has its own of."""
    with np.errstate(all="ignore"), denormal_mode("flush"):
        return fn(*args)


@dataclass
class _Chunk:
    """One chunk's fragments on their way through the per-fragment stages."""

    lo: int                                  # its first triangle in the rasterised record
    coverage: r.Coverage | None
    fragments: r.Fragments
    shaded_rows: np.ndarray | None = None    # early depth test: the rows that run the shader
    passed: np.ndarray | None = None         # early depth test: the rows that passed it
    layers: PixelLayers | None = None
    centroid: CentroidInputs | None = None   # multisampled, with centroid inputs: what they are made of
    sample_passed: np.ndarray | None = None   # multisampled, early tests: the samples of each row that passed,
    passed_rows: SampleRows | None = None      # and those samples, one row each


@dataclass(frozen=True)
class CentroidInputs:
    """What a chunk's ``centroid`` varyings are interpolated from once its samples' masks are known."""

    planes: np.ndarray                        # (3, P, T) the chunk's triangles' planes, from the pixel corner
    layout: list[Any]                         # their columns (pipeline.gl.stages.interpolate.Column)
    names: frozenset[str]
    triangle: np.ndarray                      # (F,) each fragment's triangle


class _FragmentWork:
    """The per-fragment stages of one draw, chunk by chunk: the early depth test and the writes read and
    write the framebuffer, so they run on the calling thread in draw order; shading reads only the
    chunk, so it may run in any thread."""

    def __init__(self, fb: Framebuffer, program: Program, uniforms: Mapping[str, Any], state: RenderState,
                 early_z: bool, out: DrawTrace, trace: bool, ops: EngineOps,
                 gl_primitive_id: np.ndarray | None = None, engine: str = "numpy", shared_pixels: bool = False) -> None:
        self.fb, self.program, self.uniforms, self.state = fb, program, uniforms, state
        self.early_z, self.out, self.trace, self.ops = early_z, out, trace, ops
        self.gl_primitive_id = gl_primitive_id     # of each primitive of an instanced draw
        self.engine = engine             # the fragment shader's (the chain's shader engine)
        # A primitive covers each pixel once, which lets one primitive's fragments go as one layer, but a
        # triangle of polygon mode line or point is its edges or corners, which share pixels, and the fan
        # of triangles the clipper makes of a primitive may fold over itself where a vertex's w is tiny
        # (a w of 1e-30 puts it far out in window space, rounded): its triangles then share pixels too.
        self.shared_pixels = shared_pixels
        self.fragments = self.shaded = 0
        self.ox, self.oy = fb.origin             # fragments are in window coordinates, the buffers from the origin
        self.tested = state.depth_test is not None or stencil_on(fb, state)   # a depth or stencil test runs
        self.stencil = stencil_on(fb, state)
        self.reads_facing = reads_facing(program)
        self.writes_depth = "gl_FragDepth" in program.fragment.interface.outputs

    def _facing(self, fragments: r.Fragments, rows: Any) -> dict[str, np.ndarray]:
        """The keyword the stencil test takes (each fragment's face), or none without one (the compiled
        depth test, which the chain picks only then, does not take it)."""
        if not self.stencil:
            return {}
        return {"front_facing": stencil_faces(self.state, self.reads_facing, fragments.front_facing[rows])}

    def early_tests(self, chunk: _Chunk) -> None:
        """The depth test before the shader, which writes depth as it goes."""
        fragments, helper = chunk.fragments, chunk.fragments.helper   # helper: rows no triangle covers
        if self.fb.samples:
            self._early_sample_tests(chunk)
            return
        with self.out.timed("depth test"):
            live = slice(None) if helper is None else ~helper
            layers = self.ops.pixel_layers(self.fb, fragments.x[live] - self.ox, fragments.y[live] - self.oy,
                                              self._primitives(fragments, live))
            passed = np.zeros(len(fragments.x), dtype=bool)
            passed[live] = self.ops.depth_test(self.fb, fragments.x[live] - self.ox, fragments.y[live] - self.oy,
                                               fragments.depth[live], self.state, layers,
                                               **self._facing(fragments, live))
            chunk.layers = None if layers is None else layers.select(passed[live])
            # A quad runs while any of its fragments passed; the others run as helpers.
            chunk.shaded_rows = passed if helper is None else np.repeat(passed.reshape(-1, 4).any(1), 4)
            chunk.passed = passed

    def _centroid(self, chunk: _Chunk) -> r.Fragments:
        """The chunk's fragments with their ``centroid`` varyings, interpolated at the first of each pixel's
        samples that is covered (and passed an early depth test), as llvmpipe picks it."""
        fragments, inputs = chunk.fragments, chunk.centroid
        mask = chunk.sample_passed
        if mask is None:
            mask = fragments.sample_mask & state_mask(self.state.sample_mask, self.state.sample_coverage)
        with np.errstate(divide="ignore"):
            w = np.float32(1) / fragments.inv_w
        values = centroid_varyings(inputs.planes, inputs.layout, inputs.names, inputs.triangle, fragments.x,
                                   fragments.y, mask, w)
        return replace(fragments, varyings={**fragments.varyings, **values})

    def _early_sample_tests(self, chunk: _Chunk) -> None:
        """Multisampled: the depth (and stencil) test of each covered sample before the shader; a pixel runs
        it where any of its samples passed, and keeps the samples that did (which the centroid follows)."""
        fragments, state = chunk.fragments, self.state
        live = np.ones(len(fragments.x), bool) if fragments.helper is None else ~fragments.helper
        mask = np.where(live, fragments.sample_mask & state_mask(state.sample_mask, state.sample_coverage), 0)
        rows = sample_rows(fragments.x, mask.astype(np.uint8))
        buffer = self.fb.sample_buffer
        with self.out.timed("depth test"):
            kept = self.ops.depth_test(buffer, rows.x - buffer.origin[0], fragments.y[rows.fragment] - self.oy,
                                       fragments.sample_depth[rows.sample, rows.fragment], state,
                                       **self._facing(fragments, rows.fragment))
        passed_mask = np.bincount(rows.fragment[kept], weights=1 << rows.sample[kept],
                                  minlength=len(fragments.x)).astype(np.uint8)
        chunk.sample_passed = passed_mask          # gl_SampleMaskIn stays the coverage
        chunk.passed_rows = SampleRows(rows.fragment[kept], rows.x[kept], rows.sample[kept])
        passed = passed_mask != 0
        chunk.shaded_rows = passed if fragments.helper is None else np.repeat(passed.reshape(-1, 4).any(1), 4)
        chunk.passed = passed

    def shade(self, chunk: _Chunk) -> _Shaded:
        """The fragment shader over the chunk's fragments (those that passed an early depth test), and,
        unless a depth test is still to come, the writes it makes."""
        fragments = chunk.fragments
        if chunk.centroid is not None:
            fragments = chunk.fragments = self._centroid(chunk)
        if chunk.shaded_rows is not None:
            fragments = _select(fragments, chunk.shaded_rows)
            if fragments.helper is not None:
                fragments = replace(fragments, helper=~chunk.passed[chunk.shaded_rows])
        with self.out.timed("fragment shader"):
            shaded = _Shaded(chunk, fragments, shade_fragments(fragments, self.program.fragment, self.uniforms,
                                                               self.gl_primitive_id, self.engine))
        with self.out.timed("blend + write"):
            if self.fb.samples:
                shaded.passed = ~shaded.shaded.discarded if fragments.helper is None \
                    else ~shaded.shaded.discarded & ~fragments.helper
            elif chunk.shaded_rows is not None:
                shaded.passed = chunk.passed
                shaded.writes = self._writes(fragments, shaded.shaded,
                                             None if fragments.helper is None else ~fragments.helper)
            else:
                helper, discarded = fragments.helper, shaded.shaded.discarded
                shaded.passed = ~discarded if helper is None else ~discarded & ~helper
                if not self.tested:
                    shaded.writes = self._writes(fragments, shaded.shaded, shaded.passed)
        return shaded

    def _writes(self, fragments: r.Fragments, shaded: r.ShadedFragments, keep: np.ndarray | None) -> ColorWrites:
        x, y = fragments.x - self.ox, fragments.y - self.oy
        if self.fb.plain:
            return self.ops.color_writes(self.fb, x, y, shaded.color, keep, self._primitives(fragments))
        return self.ops.color_writes(self.fb, x, y, shaded.color, keep, self._primitives(fragments), shaded.outputs)

    def _primitives(self, fragments: r.Fragments, rows: Any = slice(None)) -> np.ndarray | None:
        """The primitive of each fragment, for the layers of the depth test and the writes; None where one
        primitive may cover a pixel twice."""
        return None if self.shared_pixels else fragments.primitive_id[rows]

    def write(self, done: _Shaded) -> None:
        """The depth test after the shader (if any), blending and the colour writes."""
        state, chunk, fragments, shaded = self.state, done.chunk, done.chunk.fragments, done.shaded
        helper = fragments.helper
        self.fragments += len(fragments.x) - (0 if helper is None else np.count_nonzero(helper))
        self.shaded += len(done.fragments.x)
        passed = done.passed
        if self.fb.samples:
            self._write_samples(done)
        elif done.writes is None:                   # the depth test after the shader
            with self.out.timed("depth test"):
                kept = passed
                passed = np.zeros(len(fragments.x), dtype=bool)
                passed[kept] = self.ops.depth_test(self.fb, fragments.x[kept] - self.ox, fragments.y[kept] - self.oy,
                                                   shaded.depth[kept], state, **self._facing(fragments, kept))
        if not self.fb.samples:
            with self.out.timed("blend + write"):
                writes = done.writes if done.writes is not None else self._writes(fragments, shaded, passed)
                self.ops.write_colors(self.fb, writes, state, chunk.layers)
        if self.trace:   # triangle indices of the whole rasterised record, not of this chunk
            source = np.arange(len(fragments.x)) if chunk.shaded_rows is None else np.flatnonzero(chunk.shaded_rows)
            out = self.out
            out.coverage.append(r.Coverage(chunk.coverage.triangle + chunk.lo, chunk.coverage.x, chunk.coverage.y))
            out.fragments.append(fragments)
            out.shaded_fragments.append(replace(shaded, source=source))
            out.depth_passed.append(passed)

    def _write_samples(self, done: _Shaded) -> None:
        """Into a multisampled framebuffer: each covered sample of each shaded fragment, through the depth
        (and stencil) test at the sample's own depth and the writes, in the sample buffer.

        With GL_MULTISAMPLE off, llvmpipe draws as into one sample: the depth and
        stencil test and write sample 0 at the pixel centre's depth, and the colour
        goes to every sample of the pixels that pass.
        """
        state, fragments, shaded = self.state, done.fragments, done.shaded
        early = done.chunk.shaded_rows is not None          # the samples' tests ran before the shader
        color = shaded.color
        if state.multisample:
            if early:
                mask = np.where(done.passed, done.chunk.sample_passed[done.chunk.shaded_rows], 0)
            else:
                mask = np.where(done.passed, fragments.sample_mask & state_mask(state.sample_mask,
                                                                                state.sample_coverage), 0)
            if state.alpha_to_coverage:
                mask &= alpha_coverage(color[:, 3])
            if state.alpha_to_one:
                color = color.copy()
                color[:, 3] = 1.0
        else:
            mask = done.passed.astype(np.uint8)
        if shaded.sample_mask is not None and state.multisample:     # gl_SampleMask, written by the shader
            mask = mask & (shaded.sample_mask & 0xFF).astype(np.uint8)
        if early:            # the samples that passed, their fragments counted among those shaded
            r = done.chunk.passed_rows
            rows = SampleRows((np.cumsum(done.chunk.shaded_rows) - 1)[r.fragment], r.x, r.sample)
        else:
            rows = sample_rows(fragments.x, mask.astype(np.uint8))
        buffer = self.fb.sample_buffer
        x, y = rows.x - buffer.origin[0], fragments.y[rows.fragment] - self.oy
        with self.out.timed("depth test"):
            if self.tested and not early:
                if self.writes_depth or not state.multisample:
                    z = shaded.depth[rows.fragment]
                else:
                    z = fragments.sample_depth[rows.sample, rows.fragment]
                kept = self.ops.depth_test(buffer, x, y, z, state, **self._facing(fragments, rows.fragment))
            else:
                kept = None                         # every row is written
        if not state.multisample:                   # the colour of each passing pixel to all its samples
            hit = np.zeros(len(fragments.x), np.uint8)
            hit[rows.fragment if kept is None else rows.fragment[kept]] = 0xF
            rows = sample_rows(fragments.x, hit)
            x, y, kept = rows.x - buffer.origin[0], fragments.y[rows.fragment] - self.oy, None
        with self.out.timed("blend + write"):
            written = (buffer, x, y, color[rows.fragment], kept, fragments.primitive_id[rows.fragment])
            if buffer.plain:                        # what the compiled twin takes
                writes = self.ops.color_writes(*written)
            else:
                writes = self.ops.color_writes(*written, None if shaded.outputs is None
                                               else {k: v[rows.fragment] for k, v in shaded.outputs.items()})
            self.ops.write_colors(buffer, writes, state)


def _draw_bands(work: _FragmentWork, tris: r.WindowPrimitives, bounds: tuple[int, int, int, int],
                interpolation: Mapping[str, str], depth: bool, queue: Piece) -> None:
    """The per-fragment stages fused by screen bands (:mod:`pipeline.gl.compiled.bands`): each band of rows,
    a task of the piece ``queue``, rasterised, depth-tested (before the shader) and interpolated by one kernel, a
    buffer of fragments at a time, shaded, then depth-tested (after the shader), blended and written by
    another. A band owns its pixels, so each pixel takes its fragments in primitive order, as chunk by chunk
    (the bands' rows are the same in every piece of a draw: its bounds are). A fragment shader that takes
    derivatives runs in 2x2 quads with helper invocations (``bands.band_quads``), which the bands' even edges
    hold whole."""
    from pipeline.gl.compiled import bands as fused

    x0b, y0b, x1b, y1b = bounds
    if len(tris.primitive_id) == 0 or x1b <= x0b or y1b <= y0b:
        return
    fb, state, out = work.fb, work.state, work.out
    fixed = tris.pos_fixed
    layout, perspective, vary, inv_w, window, offset, func, lo_z, hi_z, factors, equations, mask, col_bounds = \
        _band_inputs(state, tris, interpolation, bounds)
    first = state.provoking_vertex == "first"           # setup's vertex order (interpolate.setup_order)
    with out.timed("bin"):
        edges = fused.bands(y0b, y1b, x1b - x0b, CHUNK_FRAGMENTS)
        start, order = fused.bin_triangles(fixed, window, edges)
    early, late = (func, -1) if work.early_z else (-1, func)
    b = state.blend
    flat_depth, frame = fb.depth.reshape(-1), fb.color.reshape(-1, 4)
    ox, oy, width = fb.origin[0], fb.origin[1], fb.width
    no_keep = np.zeros(0, np.bool_)
    quads = needs_quads(work.program.fragment)
    kernel = fused.band_quads if quads else fused.band_fragments
    buffers = partial(_band_buffers, edges, bounds, layout, tris.primitive_id.dtype, quads)

    def run_band(k: int, scratch: tuple[np.ndarray, ...]) -> tuple[int, int]:
        y0, y1 = int(edges[k]), int(edges[k + 1])
        x, y, t, z, oow, table, at, facing, primitive_id = scratch[3:12]
        helper = scratch[12] if quads else None
        mine = order[start[k]:start[k + 1]]
        position = covered = shaded = 0
        while position < len(mine):
            with out.timed("rasterise + interpolate"):
                position, n, count = kernel(
                    mine, position, fixed, window, inv_w, vary, perspective, first, depth, offset, tris.front_facing,
                    tris.primitive_id, col_bounds, y0, y1, early, state.depth_write, lo_z, hi_z, flat_depth, width,
                    ox, oy, *scratch)
                covered += count
                shaded += n
                if n == 0:
                    continue
                fragments = r.Fragments(x[:n], y[:n], z[:n] if depth else None, oow[:n], facing[:n],
                                        primitive_id[:n], _band_varyings(table, at, t, n, layout, tris),
                                        helper=None if helper is None else helper[:n])
            with out.timed("fragment shader"):
                result = shade_fragments(fragments, work.program.fragment, work.uniforms, work.gl_primitive_id,
                                         work.engine)
            with out.timed("blend + write"):
                if helper is not None:              # helpers (and, early, the quads' lanes that failed) never write
                    keep = ~(helper[:n] | result.discarded)
                else:
                    keep = ~result.discarded if result.discarded.any() else no_keep
                fused.band_writes(x[:n], y[:n], np.ascontiguousarray(result.color, np.float32), keep,
                                  z[:n] if result.depth is None else np.ascontiguousarray(result.depth, np.float32),
                                  late, state.depth_write, lo_z, hi_z, flat_depth, frame, width, ox, oy, mask,
                                  b is not None, factors, equations)
        return covered, shaded

    _put_bands(queue, ("bands", quads, int(np.diff(edges).max()), x1b - x0b, tuple(c.width for c in layout),
                       tris.primitive_id.dtype.str),
               edges, start, buffers, run_band)


def _draw_sample_bands(work: _FragmentWork, tris: r.WindowPrimitives, bounds: tuple[int, int, int, int],
                       interpolation: Mapping[str, str], depth: bool, queue: Piece) -> None:
    """:func:`_draw_bands` into a multisampled framebuffer (:mod:`pipeline.gl.compiled.bands_ms`), the shader
    once per pixel: each band rasterised at the 4 samples, the early depth test at each covered sample and
    the inputs interpolated (``centroid`` ones at the centroid) by one kernel, shaded with the mask of
    covered samples (gl_SampleMaskIn), then each sample the masks keep tested, blended and written in the
    sample buffer by another; with GL_MULTISAMPLE off, rasterised as one sample (``bands.band_fragments``)."""
    from pipeline.gl.compiled import bands as fused
    from pipeline.gl.compiled import bands_ms

    x0b, y0b, x1b, y1b = bounds
    if len(tris.primitive_id) == 0 or x1b <= x0b or y1b <= y0b:
        return
    fb, state, out, multisample = work.fb, work.state, work.out, work.state.multisample
    fixed = tris.pos_fixed
    layout, perspective, vary, inv_w, window, offset, func, lo_z, hi_z, factors, equations, mask, col_bounds = \
        _band_inputs(state, tris, interpolation, bounds)
    first = state.provoking_vertex == "first"           # setup's vertex order (interpolate.setup_order)
    with out.timed("bin"):
        edges = fused.bands(y0b, y1b, x1b - x0b, CHUNK_FRAGMENTS)
        start, order = fused.bin_triangles(bands_ms.reach_grid(fixed) if multisample else fixed, window, edges)
    early, late = (func, -1) if work.early_z else (-1, func)
    centroid = np.zeros(len(perspective), np.bool_)
    for c in layout:
        centroid[c.start - 2:c.start - 2 + c.width] = c.name in work.program.centroid
    samples = state_mask(state.sample_mask, state.sample_coverage)
    buffer = fb.sample_buffer
    flat_depth, frame, width = buffer.depth.reshape(-1), buffer.color.reshape(-1, 4), buffer.width
    ox, oy = fb.origin
    no_keep, no_mask = np.zeros(0, np.bool_), np.zeros(0, np.int64)
    no_cover, no_depths = np.zeros(0, np.uint8), np.zeros((0, SAMPLES), np.float32)     # GL_MULTISAMPLE off

    def buffers() -> tuple[np.ndarray, ...]:
        one = _band_buffers(edges, bounds, layout, tris.primitive_id.dtype)
        if not multisample:
            return one
        rows, capacity = one[0].shape[0], one[3].shape[0]
        return (np.empty((rows, SAMPLES + 1, 2), np.int64), np.empty((SAMPLES, 9), np.int64),
                np.empty((1, 3, 2), np.int64), *one[2:], np.empty(capacity, np.uint8), np.empty(capacity, np.uint8),
                np.empty((capacity, SAMPLES), np.float32))

    def run_band(k: int, scratch: tuple[np.ndarray, ...]) -> tuple[int, int]:
        y0, y1 = int(edges[k]), int(edges[k + 1])
        x, y, t, z, oow, table, at, facing, primitive_id = scratch[4:13] if multisample else scratch[3:]
        cover, passed, sample_z = scratch[13:] if multisample else (no_cover, no_cover, no_depths)
        mine = order[start[k]:start[k + 1]]
        position = covered = shaded = 0
        while position < len(mine):
            with out.timed("rasterise + interpolate"):
                if multisample:
                    position, n, count = bands_ms.band_sample_fragments(
                        mine, position, fixed, window, inv_w, vary, perspective, first, centroid, depth, offset,
                        tris.front_facing, tris.primitive_id, col_bounds, y0, y1, early, state.depth_write, lo_z,
                        hi_z, samples, flat_depth, width, ox, oy, *scratch)
                else:
                    position, n, count = fused.band_fragments(
                        mine, position, fixed, window, inv_w, vary, perspective, first, depth, offset, tris.front_facing,
                        tris.primitive_id, col_bounds, y0, y1, -1, False, lo_z, hi_z, flat_depth, width, ox, oy,
                        *scratch)
                covered += count
                shaded += n
                if n == 0:
                    continue
                fragments = r.Fragments(x[:n], y[:n], z[:n] if depth else None, oow[:n], facing[:n],
                                        primitive_id[:n], _band_varyings(table, at, t, n, layout, tris),
                                        sample_mask=cover[:n] if multisample else None)
            with out.timed("fragment shader"):
                result = shade_fragments(fragments, work.program.fragment, work.uniforms, work.gl_primitive_id,
                                         work.engine)
            with out.timed("blend + write"):
                keep = ~result.discarded if result.discarded.any() else no_keep
                bands_ms.band_sample_writes(
                    x[:n], y[:n], np.ascontiguousarray(result.color, np.float32), keep,
                    z[:n] if result.depth is None else np.ascontiguousarray(result.depth, np.float32), sample_z[:n],
                    cover[:n], passed[:n], multisample, work.early_z, late, state.depth_write, lo_z, hi_z,
                    work.writes_depth, flat_depth, frame, width, ox, oy, samples, state.alpha_to_coverage,
                    state.alpha_to_one, no_mask if result.sample_mask is None else result.sample_mask, mask,
                    state.blend is not None, factors, equations)
        return covered, shaded

    _put_bands(queue, ("sample bands", multisample, int(np.diff(edges).max()), x1b - x0b,
                       tuple(c.width for c in layout), tris.primitive_id.dtype.str), edges, start, buffers, run_band)


class _BandInputs(NamedTuple):
    """What the screen-band kernels take of a draw's triangles and state (:mod:`pipeline.gl.compiled.bands`)."""

    layout: list[Column]            # the varyings' columns (interpolate.value_layout)
    perspective: np.ndarray         # (V,) bool: each column is perspective-correct
    vary: np.ndarray                # (T, 3, V) float32 the varyings' components, as vertex_values takes them
    inv_w: np.ndarray               # (T, 3) float32
    window: np.ndarray              # (T, 3, 3) float32 window positions
    offset: np.ndarray              # (T,) float32 polygon offset, or empty
    func: int                       # the depth test's code (-1: none)
    lo_z: np.float32                # the depth range, in order
    hi_z: np.float32
    factors: np.ndarray             # (4,) int64 blend factors' codes (src_rgb, dst_rgb, src_alpha, dst_alpha)
    equations: np.ndarray           # (2,) int64 blend equations' codes (rgb, alpha)
    mask: np.ndarray                # (4,) bool the colour mask
    col_bounds: np.ndarray          # (2,) int64 the columns drawn, [x0, x1)


def _band_inputs(state: RenderState, tris: r.WindowPrimitives, interpolation: Mapping[str, str],
                 bounds: tuple[int, int, int, int]) -> _BandInputs:
    """What the band kernels take of ``tris`` drawn under ``state`` inside ``bounds`` (as the state's codes)."""
    from pipeline.gl.compiled import bands as fused

    layout = value_layout(tris, interpolation)
    columns = sum(c.width for c in layout)
    perspective = np.zeros(columns, np.bool_)
    for c in layout:
        perspective[c.start - 2:c.start - 2 + c.width] = c.perspective
    count = len(tris.primitive_id)
    parts = [tris.varyings[c.name].reshape(count, 3, c.width) for c in layout]     # as vertex_values takes them
    vary = (np.zeros((count, 3, 0), np.float32) if not parts else np.ascontiguousarray(parts[0], np.float32)
            if len(parts) == 1 else np.concatenate(parts, axis=2, dtype=np.float32))
    func = -1 if state.depth_test is None else fused.DEPTH_FUNC_CODES[state.depth_test]
    lo_z, hi_z = (np.float32(v) for v in sorted(state.depth_range))
    offset = tris.depth_offset if tris.depth_offset is not None else np.zeros(0, np.float32)
    b = state.blend
    factors = np.array([fused.BLEND_FACTOR_CODES[f] for f in (b.src_rgb, b.dst_rgb, b.src_alpha, b.dst_alpha)]
                       if b else [0] * 4, np.int64)
    equations = np.array([fused.BLEND_EQUATION_CODES[b.equation_rgb], fused.BLEND_EQUATION_CODES[b.equation_alpha]]
                         if b else [0, 0], np.int64)
    return _BandInputs(layout, perspective, vary, np.ascontiguousarray(tris.inv_w, np.float32),
                       np.ascontiguousarray(tris.pos_window, np.float32), offset, func, lo_z, hi_z, factors, equations,
                       np.array(state.color_mask, np.bool_), np.array([bounds[0], bounds[2]], np.int64))


def _band_buffers(edges: np.ndarray, bounds: tuple[int, int, int, int], layout: list[Column],
                  primitive_dtype: np.dtype, quads: bool = False) -> tuple[np.ndarray, ...]:
    """The scratch and fragment buffers ``bands.band_fragments`` (with ``quads``, ``bands.band_quads``, and its
    helper flags last) takes after its inputs, for bands ``edges`` of ``bounds``: any triangle's part of a band
    fits them (in quads: a pair of rows holds at most two runs of quads over the columns, and half a quad more
    at each end). The varyings' table holds each varying of ``layout`` as a (capacity, width) block, so that
    the shader takes a call's first rows of one without a copy; ``at`` says where each column is. Each lane
    buffer and block has ``bands.SPARE`` lanes past the capacity, which the kernels' vector passes may run into."""
    from pipeline.gl.compiled import bands as fused

    rows = int(np.diff(edges).max())
    width = bounds[2] - bounds[0]
    capacity = max(CHUNK_FRAGMENTS, (rows // 2 + 1) * 4 * (width // 2 + 2) if quads else rows * width)
    columns = sum(c.width for c in layout)
    lanes = capacity + fused.SPARE                     # the lanes a pass may run past the last (bands._interpolate)
    at = np.array([(lanes * (c.start - 2) + j, c.width) for c in layout for j in range(c.width)],
                  np.int64).reshape(columns, 2)
    return (np.empty((rows, 2), np.int64), np.empty(9, np.int64), np.empty((3, columns + 2)),
            np.empty(lanes, np.int32), np.empty(lanes, np.int32), np.empty(lanes, np.int64),
            np.empty(lanes, np.float32), np.empty(lanes, np.float32), np.empty(lanes * columns, np.float32),
            at, np.empty(lanes, np.bool_), np.empty(lanes, primitive_dtype),
            *((np.empty(lanes, np.bool_),) if quads else ()))


def _band_varyings(table: np.ndarray, at: np.ndarray, t: np.ndarray, n: int, layout: list[Column],
                   tris: r.WindowPrimitives) -> dict[str, np.ndarray]:
    """The varyings of a band kernel's first ``n`` fragments (of triangles ``t``) from its value ``table``
    (each varying a block of it, starting where ``at`` puts its first column: :func:`_band_buffers`)."""
    varyings = {}
    for c in layout:
        base = int(at[c.start - 2, 0])
        v = table[base:base + n * c.width].reshape((n,) + c.shape)
        varyings[c.name] = v.astype(c.dtype, copy=False)
    for name, provoking in tris.provoking.items():
        varyings[name] = provoking[t[:n]]
    return varyings


def _put_bands(queue: Piece, key: tuple[Any, ...], edges: np.ndarray, start: np.ndarray,
               buffers: Callable[[], tuple[np.ndarray, ...]],
               run_band: Callable[[int, tuple[np.ndarray, ...]], tuple[int, int]]) -> None:
    """Each band k with triangles (start[k] < start[k + 1]) as a task ``run_band(k, scratch)`` -> (fragments
    covered, shaded) of the piece ``queue`` (:mod:`pipeline.gl.band_queue`: bands side by side, each band's
    tasks in draw order); ``scratch`` is one of the sets of ``buffers()`` the queue keeps under ``key`` (their
    shapes), one per thread at work for the whole draw, so that no band pays for fresh pages."""

    def band(k: int) -> tuple[int, int]:
        with queue.scratch(key, buffers) as scratch:
            return run_band(k, scratch)

    for k in range(len(edges) - 1):
        if start[k + 1] > start[k]:
            queue.put(int(edges[k]), partial(band, k))


@dataclass
class _Shaded:
    """One chunk after its fragment shader."""

    chunk: _Chunk
    fragments: r.Fragments                   # the chunk's fragments that ran the shader
    shaded: r.ShadedFragments
    passed: np.ndarray | None = None         # rows of the chunk's fragments written, or left to the depth test
    writes: ColorWrites | None = None        # what the writes take, unless a depth test is still to come


def reads_facing(program: Program) -> bool:
    """Whether the program's fragment shader reads gl_FrontFacing (which polygon mode's stencil face follows)."""
    return "gl_FrontFacing" in program.fragment.interface.inputs


def _check_clip_distances(state: RenderState, shaded: r.ShadedVertices) -> None:
    """Each enabled GL_CLIP_DISTANCEi must be one the vertex shader writes (GL leaves the others undefined)."""
    if not state.clip_distances:
        return
    written = shaded.varyings["gl_ClipDistance"].shape[1] if "gl_ClipDistance" in shaded.varyings else 0
    missing = [i for i in state.clip_distances if i >= written]
    if missing:
        raise InputError(f"clip_distances enables GL_CLIP_DISTANCE{missing[0]}, but the vertex shader's "
                         f"gl_ClipDistance has {written} element{'s' if written != 1 else ''}: write "
                         f"gl_ClipDistance[{missing[0]}] (or redeclare it with that size)")


def _fragment_chunks(tris: r.WindowPrimitives, chunks: list[tuple[int, int, int, int]],
                     bounds: tuple[int, int, int, int], interpolation: Mapping[str, str],
                     ops: EngineOps, out: DrawTrace,
                     run: Callable[..., Future], ahead: int, then: Callable[[_Chunk], Any] | None,
                     quads: bool, keep_coverage: bool, depth: bool,
                     multisample: bool = False, centroid: frozenset[str] = frozenset(),
                     per_sample: frozenset[str] | None = None, provoking_vertex: str = "last") -> Iterator[Future]:
    """Rasterise and interpolate the triangles chunk by chunk (``chunks``, from :func:`_chunks`), and pass
    each chunk on to ``then`` if given: the tasks, in draw order.

    With ``quads`` the fragments are whole 2x2 quads (:mod:`pipeline.gl.stages.quads`),
    ``Fragments.helper`` marking the rows the coverage does not hold; the
    coverage itself is then made only with ``keep_coverage`` (for a trace).
    Window z is interpolated only with ``depth`` (something reads it).
    With ``multisample`` (into a multisampled framebuffer, GL_MULTISAMPLE on)
    the pixels are those with any sample covered, each with its samples'
    mask and depths (:mod:`pipeline.gl.stages.multisample`), and their ``centroid``
    varyings interpolated where llvmpipe puts the centroid; with ``per_sample``
    (the varyings interpolated at each sample) one fragment per covered sample.
    ``provoking_vertex``, the draw's convention, orders setup's vertices.

    The triangles' planes are set up chunk by chunk (a band of a big triangle
    sets up its one triangle again), never for all of them at once.
    The tasks are started by ``run`` (:func:`_submit`) at most ``ahead``
    chunks ahead of the caller, so memory stays bounded. They read the
    triangles and nothing else, so whichever thread runs them, the caller
    can write the framebuffer in primitive order and the image is the same.
    """
    def prepare(lo: int, hi: int, row_lo: int, row_hi: int) -> _Chunk:
        part = _take(tris, lo, hi)
        table = None
        with out.timed("rasterise"):
            if multisample:
                table = sample_spans(part, (bounds[0], row_lo, bounds[2], row_hi), ops.row_spans, bounds)
                rows = table.union
            else:
                rows = spans(part, (bounds[0], row_lo, bounds[2], row_hi), ops.row_spans)
            coverage = ops.covered(rows) if keep_coverage or not quads else None
        if not quads:
            with out.timed("interpolate"):
                fragments = interpolate(coverage, part, interpolation, depth, ops.evaluate_planes, table is not None,
                                        provoking_vertex)
            return _chunk(lo, coverage, fragments, coverage, part, table, interpolation, centroid, per_sample,
                          provoking_vertex)
        with out.timed("quads"):
            grown, helper = quad_coverage(rows)
        with out.timed("interpolate"):
            fragments = replace(interpolate(grown, part, interpolation, depth, ops.evaluate_planes, table is not None,
                                            provoking_vertex), helper=helper)
        return _chunk(lo, coverage, fragments, grown, part, table, interpolation, centroid, per_sample, provoking_vertex)

    def task(*chunk: int) -> Any:
        prepared = prepare(*chunk)
        return prepared if then is None else then(prepared)

    pending: deque[Future] = deque()
    for chunk in chunks:
        pending.append(run(task, *chunk))
        if len(pending) > ahead:
            yield pending.popleft()
    yield from pending


def _per_sample(fb: Framebuffer, state: RenderState, program: Program) -> frozenset[str] | None:
    """Into a multisampled framebuffer: the varyings interpolated at each sample when the fragment shader
    runs once per sample (:func:`~pipeline.gl.chain.shades_per_sample`; glMinSampleShading above 1/4: all of
    them; a shader reading gl_SampleID or gl_SamplePosition, or with ``sample`` inputs: those); None when it
    runs once per pixel."""
    if not shades_per_sample(state, program, fb.samples):
        return None
    if sample_shading(state, fb.samples):
        return frozenset(name for name, how in program.interpolation.items() if how != "flat")
    if needs_quads(program.fragment):
        raise InputError("a fragment shader run per sample (gl_SampleID, gl_SamplePosition, sample inputs or "
                         "min_sample_shading) that takes derivatives is not modelled here")
    return program.sample_inputs


def _chunk(lo: int, coverage: r.Coverage | None, fragments: r.Fragments, shaded_coverage: r.Coverage,
           tris: r.WindowPrimitives, table: SampleSpans | None, interpolation: Mapping[str, str],
           centroid: frozenset[str], per_sample: frozenset[str] | None = None, provoking_vertex: str = "last") -> _Chunk:
    """A chunk of ``fragments`` (of ``shaded_coverage``); multisampled (``table``), with the samples their
    triangles cover and the window z at each, and what their ``centroid`` varyings need; a pixel of the
    union of the samples' spans that no sample covers is dropped (in quads: made a helper)."""
    if table is None:
        return _Chunk(lo, coverage, fragments)
    mask = coverage_masks(table, shaded_coverage, of_union=fragments.helper is None)
    tri_planes = with_planes(tris, interpolation, 0.0, provoking_vertex).planes
    t = shaded_coverage.triangle
    depth = sample_depths(tri_planes[:, :1], t, shaded_coverage.x, shaded_coverage.y)
    if tris.depth_offset is not None:                          # polygon offset, after the z plane
        depth += tris.depth_offset[t]
    out = replace(fragments, sample_mask=mask, sample_depth=depth)
    if fragments.helper is not None:
        out = replace(out, helper=fragments.helper | (mask == 0))
    elif not mask.all():
        out, t = _select(out, mask != 0), t[mask != 0]
    if per_sample is not None:
        out, t = per_sample_fragments(out, t, tri_planes, value_layout(tris, interpolation), per_sample)
    inputs = CentroidInputs(tri_planes, value_layout(tris, interpolation), centroid, t) if centroid else None
    return _Chunk(lo, coverage, out, centroid=inputs)


def _chunks(tris: r.WindowPrimitives, bounds: tuple[int, int, int, int],
            reach: int = 0) -> list[tuple[int, int, int, int]]:
    """Pieces of the work of about CHUNK_FRAGMENTS pixels each: (first, end triangle, first, end row).

    Runs of small triangles go together, all rows; a triangle that alone covers
    more is cut into bands of rows, so that memory is set by the chunk and not
    by the size of any triangle: the rows its pixel centres cover, and those its
    samples cover, ``reach`` (1/256 pixels) further up and down (multisampled). A triangle covers at most its area plus its
    bounding box's half-perimeter (and one) pixels, and at most its bounding
    box within ``bounds``: close for small triangles as well as large ones.

    No integer here or in the rasteriser can overflow: the viewport is clamped
    to GL's limits (RenderState) and primitives are clipped to it, so window
    coordinates lie within 2^16 pixels of the origin, 2^24 on the 1/256 grid,
    and products of two stay below 2^53, exact in float64 too.
    """
    n = len(tris.primitive_id)
    if n == 0:
        return []
    x0b, y0b, x1b, y1b = bounds
    x, y = tris.pos_fixed[..., 0], tris.pos_fixed[..., 1]
    cols = np.clip(x.max(1) // ONE + 1, x0b, x1b) - np.clip(-((-x.min(1)) // ONE), x0b, x1b)
    row_lo = np.clip(-((reach - y.min(1)) // ONE), y0b, y1b)
    row_hi = np.clip((y.max(1) + reach) // ONE + 1, y0b, y1b)
    box = np.maximum(cols, 0) * np.maximum(row_hi - row_lo, 0)
    area = np.abs(signed_area(tris.pos_fixed)) // (2 * ONE * ONE) + (x.max(1) - x.min(1) + y.max(1) - y.min(1)) // ONE + 2
    estimate = np.minimum(area, box + 1)
    chunks: list[tuple[int, int, int, int]] = []
    start = 0
    for big in [*np.flatnonzero(estimate > CHUNK_FRAGMENTS).tolist(), n]:
        if big > start:                                   # the small triangles before it, grouped
            total = np.cumsum(estimate[start:big])
            cuts = start + np.searchsorted(total, np.arange(CHUNK_FRAGMENTS, total[-1], CHUNK_FRAGMENTS), side="right")
            edges = np.unique(np.r_[start, cuts, big])
            chunks += [(int(a), int(b), y0b, y1b) for a, b in zip(edges[:-1], edges[1:])]
        if big < n:                                       # the big one, in bands of rows
            chunks += [(big, big + 1, a, b) for a, b in _bands(_take(tris, big, big + 1),
                                                                (x0b, int(row_lo[big]), x1b, int(row_hi[big])))]
            start = big + 1
    return chunks


def _bands(tri: r.WindowPrimitives, bounds: tuple[int, int, int, int]) -> list[tuple[int, int]]:
    """Rows (first, end) of one triangle cut into bands of about equal numbers of covered pixels, at most
    CHUNK_FRAGMENTS, by the widths of its rows (so that a narrow end is not a chunk of its own); each
    starts on an even row, so that no 2x2 quad is split."""
    rows = spans(tri, bounds)
    y0, y1 = bounds[1], bounds[3]
    if len(rows.y) == 0:
        return [(y0, y1)]
    widths = np.maximum(rows.hi - rows.lo + 1, 0)
    covered_before = np.cumsum(widths)
    total = int(covered_before[-1])
    # Each band ends on the row pair where its share runs out, so it may hold up to two rows more.
    bands = -(-total // max(CHUNK_FRAGMENTS - 2 * int(widths.max()), 1))
    cuts = [y0]
    for k in range(1, bands):
        i = int(np.searchsorted(covered_before, k * total // bands, side="right"))
        cut = max(int(rows.y[min(i, len(rows.y) - 1)]) & ~1, (cuts[-1] + 2) & ~1)   # even, past an odd first row
        if cut >= y1:
            break
        cuts.append(cut)
    return list(zip(cuts, cuts[1:] + [y1]))


def _take(tris: r.WindowPrimitives, lo: int, hi: int) -> r.WindowPrimitives:
    s = slice(lo, hi)
    return r.WindowPrimitives(tris.pos_window[s], tris.inv_w[s], tris.front_facing[s],
                             {k: v[s] for k, v in tris.varyings.items()},
                             {k: v[s] for k, v in tris.provoking.items()}, tris.primitive_id[s],
                             pos_fixed=tris.pos_fixed[s],
                             point_coord=None if tris.point_coord is None else tris.point_coord[s],
                             planes=None if tris.planes is None else tris.planes[..., s],
                             depth_offset=None if tris.depth_offset is None else tris.depth_offset[s],
                             bins=None if tris.bins is None else tris.bins[s])


def _select(f: r.Fragments, keep: np.ndarray) -> r.Fragments:
    if keep.all():
        return f
    def kept(a: np.ndarray) -> np.ndarray:
        return np.compress(keep, a, axis=0)
    depth = None if f.depth is None else kept(f.depth)
    return r.Fragments(kept(f.x), kept(f.y), depth, kept(f.inv_w), kept(f.front_facing),
                       kept(f.primitive_id), {k: kept(v) for k, v in f.varyings.items()},
                       None if f.point_coord is None else kept(f.point_coord),
                       None if f.helper is None else kept(f.helper),
                       None if f.sample_mask is None else kept(f.sample_mask),
                       None if f.sample_depth is None else np.compress(keep, f.sample_depth, axis=1),
                       None if f.sample_id is None else kept(f.sample_id),
                       None if f.sample_position is None else kept(f.sample_position))


class _CallableModule(types.ModuleType):
    """``pipeline.gl.draw`` is this module and, when called, its :func:`draw`.

    Importing the submodule makes ``pipeline.gl.draw`` the module; this keeps
    ``pl.draw(fb, program, ...)`` a draw call all the same, while
    ``pipeline.gl.draw.DrawTrace`` and ``from pipeline.gl.draw import draw`` work as
    for any module.
    """

    def __call__(self, *args: Any, **kwargs: Any) -> DrawTrace:
        return draw(*args, **kwargs)


sys.modules[__name__].__class__ = _CallableModule

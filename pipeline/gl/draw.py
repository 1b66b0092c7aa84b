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
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from pipeline.errors import InputError, InputTypeError
from pipeline.gl.chain import (
    Chain,
    DrawContext,
    EngineOps,
    build_chain,
    choose_shader_engine,
    clip_counts,
    vertex_ops,
)
from pipeline.gl.framebuffer import Framebuffer
from pipeline.gl.program import Program
from pipeline.gl.stages import records as r
from pipeline.gl.stages.cull import signed_area
from pipeline.gl.stages.fetch import Counts, fetch, restart_index
from pipeline.gl.stages.fragment import shade_fragments
from pipeline.gl.stages.interpolate import interpolate, with_planes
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
from pipeline.glsl.executor.watchdog import Watchdog, budget
from pipeline.simd.fpstate import denormal_mode

# Fragment work is cut into chunks of whole triangles of about this many
# fragments, so memory stays bounded at 4K and with millions of triangles;
# it also keeps temporaries under glibc's 32 MiB mmap threshold, so they are
# reused from the heap instead of page-faulted in afresh.
CHUNK_FRAGMENTS = 200_000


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
    clipped: r.ClipPrimitives | None = None
    ndc: r.NDCPrimitives | None = None
    window: r.WindowPrimitives | None = None
    rasterised: r.WindowPrimitives | None = None   # triangles after culling, or those covering points and lines
    culled: r.WindowPrimitives | None = None       # polygon mode line or point: the triangles after culling,
    unfilled: r.WindowPrimitives | None = None     # and the lines or points of their edges or corners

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
    through in a debugger.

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
    out = DrawTrace()
    with out.timed("fetch"):
        restart = restart_index(indices, state.primitive_restart, state.primitive_restart_fixed_index)
        ops = vertex_ops(engine, trace, fb.width * fb.height, 0 if indices is None else np.size(indices))
        vertices = fetch(attributes, indices, first, count, program.vertex.interface.inputs, current,
                         restart_index=restart, indexing=ops.indexing, **command)
    with out.timed("vertex shader"):
        shader_engine, _ = choose_shader_engine(engine, trace, fb.width * fb.height, len(vertices.vertex_id))
        shaded = shade_vertices(vertices, program.vertex, vs_uniforms, shader_engine, program.unwritten_inputs)
    with out.timed("assembly"):
        primitives = ops.assemble(shaded, mode, state.provoking_vertex)
    out.counts.update(vertices=len(vertices.vertex_id), primitives=len(primitives.primitive_id))
    if trace:
        out.vertices, out.shaded, out.primitives = vertices, shaded, primitives
    return draw_primitives(fb, program, shaded, primitives, fs_uniforms, state, trace, out, engine)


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
    with np.errstate(all="ignore"), denormal_mode("flush"):
        return _draw_primitives(fb, program, shaded, primitives, fs_uniforms, state, trace, out, engine)


def _draw_primitives(fb, program, shaded, primitives, fs_uniforms, state, trace, out, engine) -> DrawTrace:
    out = out if out is not None else DrawTrace()
    interpolation = program.interpolation
    _check_clip_distances(state, shaded)
    carried = set(interpolation) | ({"gl_ClipDistance"} if state.clip_distances else set())
    shaded = replace(shaded, varyings={k: v for k, v in shaded.varyings.items() if k in carried})
    ox, oy = fb.origin
    if trace and (ox or oy):
        raise InputError(f"a traced draw needs a framebuffer at the origin (the records' pixels are window "
                         f"coordinates), got origin {fb.origin}")
    viewport = tuple(state.viewport or (ox, oy, fb.width, fb.height))
    chain = build_chain(primitives.mode, state, program, engine, trace, fb.width * fb.height,
                        len(primitives.primitive_id), fb.depth_format, fb.color_formats)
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
    work = _FragmentWork(fb, program, fs_uniforms, state, chain.early_z and tested, out, trace, ops,
                         primitives.gl_primitive_id, chain.shader_engine)
    chunks = _chunks(rasterised, bounds)
    parallel = not trace and len(chunks) > 1
    ahead = WORKERS if parallel else 0
    with _worker_pool() if parallel else nullcontext() as pool:
        run = partial(_submit, pool)
        # Chunks in draw order: rasterised, interpolated and (without an early depth test) shaded in the
        # pool; the early depth test and then, a few chunks behind, the writes on this thread.
        shading: deque[Future] = deque()
        for task in _fragment_chunks(rasterised, chunks, bounds, interpolation, ops, out, run,
                                     ahead if work.early_z else 0, then=None if work.early_z else work.shade,
                                     quads=needs_quads(program.fragment), keep_coverage=trace,
                                     depth=trace or tested
                                     or "gl_FragCoord" in program.fragment.interface.inputs):
            if work.early_z:
                chunk = task.result()
                work.early_tests(chunk)
                task = run(work.shade, chunk)
            shading.append(task)
            if len(shading) > ahead:
                work.write(shading.popleft().result())
        while shading:
            work.write(shading.popleft().result())
    out.counts.update(fragments=work.fragments, shaded_fragments=work.shaded)
    return out


# Threads that rasterise, interpolate and shade chunks (with trace=False): NumPy lets go of the GIL in
# its loops, so they share the cores much as llvmpipe's threads do.
WORKERS = 2


@contextmanager
def _worker_pool() -> Iterator[ThreadPoolExecutor]:
    """The draw's worker threads; on an error (a shader's timeout, Ctrl-C) the chunks not yet started
    are dropped rather than run."""
    pool = ThreadPoolExecutor(max_workers=WORKERS, thread_name_prefix="pipeline")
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


class _FragmentWork:
    """The per-fragment stages of one draw, chunk by chunk: the early depth test and the writes read and
    write the framebuffer, so they run on the calling thread in draw order; shading reads only the
    chunk, so it may run in any thread."""

    def __init__(self, fb: Framebuffer, program: Program, uniforms: Mapping[str, Any], state: RenderState,
                 early_z: bool, out: DrawTrace, trace: bool, ops: EngineOps,
                 gl_primitive_id: np.ndarray | None = None, engine: str = "numpy") -> None:
        self.fb, self.program, self.uniforms, self.state = fb, program, uniforms, state
        self.early_z, self.out, self.trace, self.ops = early_z, out, trace, ops
        self.gl_primitive_id = gl_primitive_id     # of each primitive of an instanced draw
        self.engine = engine             # the fragment shader's (the chain's shader engine)
        self.fragments = self.shaded = 0
        self.ox, self.oy = fb.origin             # fragments are in window coordinates, the buffers from the origin
        self.tested = state.depth_test is not None or stencil_on(fb, state)   # a depth or stencil test runs
        self.stencil = stencil_on(fb, state)
        self.reads_facing = reads_facing(program)

    def _facing(self, fragments: r.Fragments, rows: Any) -> dict[str, np.ndarray]:
        """The keyword the stencil test takes (each fragment's face), or none without one (the compiled
        depth test, which the chain picks only then, does not take it)."""
        if not self.stencil:
            return {}
        return {"front_facing": stencil_faces(self.state, self.reads_facing, fragments.front_facing[rows])}

    def early_tests(self, chunk: _Chunk) -> None:
        """The depth test before the shader, which writes depth as it goes."""
        fragments, helper = chunk.fragments, chunk.fragments.helper   # helper: rows no triangle covers
        with self.out.timed("depth test"):
            live = slice(None) if helper is None else ~helper
            layers = self.ops.pixel_layers(self.fb, fragments.x[live] - self.ox, fragments.y[live] - self.oy,
                                              fragments.primitive_id[live])
            passed = np.zeros(len(fragments.x), dtype=bool)
            passed[live] = self.ops.depth_test(self.fb, fragments.x[live] - self.ox, fragments.y[live] - self.oy,
                                               fragments.depth[live], self.state, layers,
                                               **self._facing(fragments, live))
            chunk.layers = None if layers is None else layers.select(passed[live])
            # A quad runs while any of its fragments passed; the others run as helpers.
            chunk.shaded_rows = passed if helper is None else np.repeat(passed.reshape(-1, 4).any(1), 4)
            chunk.passed = passed

    def shade(self, chunk: _Chunk) -> _Shaded:
        """The fragment shader over the chunk's fragments (those that passed an early depth test), and,
        unless a depth test is still to come, the writes it makes."""
        fragments = chunk.fragments
        if chunk.shaded_rows is not None:
            fragments = _select(fragments, chunk.shaded_rows)
            if fragments.helper is not None:
                fragments = replace(fragments, helper=~chunk.passed[chunk.shaded_rows])
        with self.out.timed("fragment shader"):
            shaded = _Shaded(chunk, fragments, shade_fragments(fragments, self.program.fragment, self.uniforms,
                                                               self.gl_primitive_id, self.engine))
        with self.out.timed("blend + write"):
            if chunk.shaded_rows is not None:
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
            return self.ops.color_writes(self.fb, x, y, shaded.color, keep, fragments.primitive_id)
        return self.ops.color_writes(self.fb, x, y, shaded.color, keep, fragments.primitive_id, shaded.outputs)

    def write(self, done: _Shaded) -> None:
        """The depth test after the shader (if any), blending and the colour writes."""
        state, chunk, fragments, shaded = self.state, done.chunk, done.chunk.fragments, done.shaded
        helper = fragments.helper
        self.fragments += len(fragments.x) - (0 if helper is None else np.count_nonzero(helper))
        self.shaded += len(done.fragments.x)
        passed = done.passed
        if done.writes is None:                     # the depth test after the shader
            with self.out.timed("depth test"):
                kept = passed
                passed = np.zeros(len(fragments.x), dtype=bool)
                passed[kept] = self.ops.depth_test(self.fb, fragments.x[kept] - self.ox, fragments.y[kept] - self.oy,
                                                   shaded.depth[kept], state, **self._facing(fragments, kept))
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
                     quads: bool, keep_coverage: bool, depth: bool) -> Iterator[Future]:
    """Rasterise and interpolate the triangles chunk by chunk (``chunks``, from :func:`_chunks`), and pass
    each chunk on to ``then`` if given: the tasks, in draw order.

    With ``quads`` the fragments are whole 2x2 quads (:mod:`pipeline.gl.stages.quads`),
    ``Fragments.helper`` marking the rows the coverage does not hold; the
    coverage itself is then made only with ``keep_coverage`` (for a trace).
    Window z is interpolated only with ``depth`` (something reads it).

    The tasks are started by ``run`` (:func:`_submit`) at most ``ahead``
    chunks ahead of the caller, so memory stays bounded. They read the
    triangles and nothing else, so whichever thread runs them, the caller
    can write the framebuffer in primitive order and the image is the same.
    """
    def prepare(lo: int, hi: int, row_lo: int, row_hi: int) -> _Chunk:
        part = _take(tris, lo, hi)
        with out.timed("rasterise"):
            rows = spans(part, (bounds[0], row_lo, bounds[2], row_hi), ops.row_spans)
            coverage = ops.covered(rows) if keep_coverage or not quads else None
        if not quads:
            with out.timed("interpolate"):
                return _Chunk(lo, coverage, interpolate(coverage, part, interpolation, depth, ops.evaluate_planes))
        with out.timed("quads"):
            grown, helper = quad_coverage(rows)
        with out.timed("interpolate"):
            fragments = interpolate(grown, part, interpolation, depth, ops.evaluate_planes)
        return _Chunk(lo, coverage, replace(fragments, helper=helper))

    def task(*chunk: int) -> Any:
        prepared = prepare(*chunk)
        return prepared if then is None else then(prepared)

    tris = with_planes(tris, interpolation) if len(chunks) > 1 else tris
    pending: deque[Future] = deque()
    for chunk in chunks:
        pending.append(run(task, *chunk))
        if len(pending) > ahead:
            yield pending.popleft()
    yield from pending


def _chunks(tris: r.WindowPrimitives, bounds: tuple[int, int, int, int]) -> list[tuple[int, int, int, int]]:
    """Pieces of the work of about CHUNK_FRAGMENTS pixels each: (first, end triangle, first, end row).

    Runs of small triangles go together, all rows; a triangle that alone covers
    more is cut into bands of rows, so that memory is set by the chunk and not
    by the size of any triangle. A triangle covers at most its area plus its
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
    row_lo = np.clip(-((-y.min(1)) // ONE), y0b, y1b)
    row_hi = np.clip(y.max(1) // ONE + 1, y0b, y1b)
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
        cut = max(int(rows.y[min(i, len(rows.y) - 1)]) & ~1, cuts[-1] + 2)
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
                             depth_offset=None if tris.depth_offset is None else tris.depth_offset[s])


def _select(f: r.Fragments, keep: np.ndarray) -> r.Fragments:
    if keep.all():
        return f
    def kept(a: np.ndarray) -> np.ndarray:
        return np.compress(keep, a, axis=0)
    depth = None if f.depth is None else kept(f.depth)
    return r.Fragments(kept(f.x), kept(f.y), depth, kept(f.inv_w), kept(f.front_facing),
                       kept(f.primitive_id), {k: kept(v) for k, v in f.varyings.items()},
                       None if f.point_coord is None else kept(f.point_coord),
                       None if f.helper is None else kept(f.helper))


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

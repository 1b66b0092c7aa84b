"""Stepping through a traced draw: the stages in order, and one vertex, primitive or pixel followed through them.

    trace = draw(fb, program, attributes, uniforms, trace=True)   # or render(..., trace=True).objects[i].trace
    steps = Stepper(trace)
    steps.stage, steps.record          # "fetch", the Vertices record
    steps.step(); steps.goto("clip")   # walk it as a debugger would
    print(vertex(trace, 0))            # the vertex in every coordinate space
    print(primitive(trace, 3))         # clipped? culled, and why? how many fragments?
    print(pixel(trace, 120, 80))       # every fragment on that pixel, its depth test and blend

Each query returns a small record whose ``str()`` is an aligned table with
the coordinate space named on every row. Everything is read from the
:class:`~pipeline.gl.draw.DrawTrace`'s records, whose rows say where they came
from (``Coverage.triangle``, ``ShadedFragments.source``), so nothing is guessed.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pipeline.errors import InputError, shown
from pipeline.gl.draw import DrawCall, DrawTrace
from pipeline.gl.framebuffer import Framebuffer
from pipeline.gl.pixels import blit
from pipeline.gl.stages.cull import signed_area
from pipeline.gl.stages.fragment import shader_inputs
from pipeline.gl.stages.multisample import SAMPLE_POSITIONS, alpha_coverage, state_mask
from pipeline.gl.stages.per_fragment import color_writes, depth_test, stencil_faces, write_colors
from pipeline.gl.stages.vertex import vertex_builtins
from pipeline.gl.stages.viewport import clip_to_window
from pipeline.gl.state import Stencil
from pipeline.glsl.observers.check import EXAMPLES, Finding
from pipeline.glsl.shader import ShaderTrace
from pipeline.math.checks import integer

# The stages in front of the draw's chain: (stage name, DrawTrace attribute of its record). World and view space
# are the lecture's steps between fetch (model space) and the vertex shader (clip space): both read the
# geometry record a scene render keeps (pos_model, pos_world, pos_view, pos_clip from mM, mV and mP).
FRONT = (("fetch", "vertices"), ("world", "geometry"), ("view", "geometry"), ("vertex shader", "shaded"),
         ("assembly", "primitives"), ("geometry shader", "emitted"), ("geometry shader's primitives", "emitted_primitives"))


def _traced(trace: DrawTrace) -> None:
    if trace.vertices is None:
        raise InputError("this DrawTrace kept no records: draw with trace=True")


class Stepper:
    """Walks a traced draw's records in pipeline order: ``step()``, ``back()``, ``goto(name)``, ``stage``, ``record``.

    The order is the draw's own chain (``trace.chain``: the clipper, culling or
    point/line setup, and the depth test before or after the fragment shader
    as that draw ran them), after the stages in front of it.
    """

    def __init__(self, trace: DrawTrace) -> None:
        _traced(trace)
        self.trace = trace
        chain = [(s.name, s.record) for s in trace.chain.primitive_stages]
        chain += [(name, record) for name, record in trace.chain.fragment_stages if record]
        self._records = {name: attr for name, attr in (*FRONT, *chain) if getattr(trace, attr) is not None}
        self.stages = list(self._records)
        self.index = 0

    @property
    def stage(self) -> str:
        return self.stages[self.index]

    @property
    def record(self) -> Any:
        """The current stage's record (a list of one record per chunk for the per-fragment stages)."""
        return getattr(self.trace, self._records[self.stage])

    def step(self) -> str:
        """Go to the next stage (staying at the last) and return its name."""
        self.index = min(self.index + 1, len(self.stages) - 1)
        return self.stage

    def back(self) -> str:
        """Go to the previous stage (staying at the first) and return its name."""
        self.index = max(self.index - 1, 0)
        return self.stage

    def goto(self, name: str) -> str:
        """Go to the stage called ``name``."""
        if name not in self.stages:
            raise InputError(f"no stage {name!r} in this trace; the stages are {', '.join(self.stages)}")
        self.index = self.stages.index(name)
        return self.stage

    def __repr__(self) -> str:
        return " -> ".join(f"[{s}]" if i == self.index else s for i, s in enumerate(self.stages))


def _fmt(v: Any) -> str:
    a = np.asarray(v)
    if a.dtype.kind == "f":
        a = a + a.dtype.type(0)                       # -0 shows as 0
        return "(" + ", ".join(f"{x:.6g}" for x in a.reshape(-1)) + ")" if a.ndim else f"{float(a):.6g}"
    return str(a.tolist())


def _table(title: str, rows: list[tuple[str, str]]) -> str:
    width = max((len(k) for k, _ in rows), default=0)
    return "\n".join([title] + [f"  {k:<{width}}  {v}" for k, v in rows])


@dataclass(frozen=True)
class VertexReport:
    """One vertex in every coordinate space, its varyings, and the primitives that use it."""

    index: int                           # the vertex number (gl_VertexID)
    spaces: list[tuple[str, np.ndarray]]  # (space, position) in pipeline order
    varyings: dict[str, np.ndarray]
    primitives: list[int]
    instance: int | None = None          # its gl_InstanceID, in an instanced draw

    def __str__(self) -> str:
        rows = [(space, _fmt(p)) for space, p in self.spaces]
        rows += [(f"varying {k}", _fmt(v)) for k, v in self.varyings.items()]
        rows.append(("used by primitives", ", ".join(map(str, self.primitives)) or "none"))
        title = f"vertex {self.index}" + ("" if self.instance is None else f" of instance {self.instance}")
        return _table(title, rows)


def vertex_row(trace: DrawTrace, index: int, instance: int = 0) -> int:
    """The row of the traced records that holds vertex ``index`` (gl_VertexID) of ``instance`` (gl_InstanceID)."""
    ids, instances = trace.vertices.vertex_id, trace.vertices.instance_id
    index, instance = integer("vertex", index), integer("instance", instance)
    rows = np.flatnonzero(ids == index)
    if len(rows) == 0:
        raise InputError(f"vertex {index} is not in this draw; it fetched vertices {int(ids.min())} to {int(ids.max())}")
    count = 1 if instances is None else int(instances.max()) + 1
    if not (isinstance(instance, (int, np.integer)) and 0 <= instance < count):
        raise InputError(f"instance {instance} is not in this draw, which has instances 0 to {count - 1}")
    return int(rows[0] if instances is None else rows[np.flatnonzero(instances[rows] == instance)[0]])


def vertex(trace: DrawTrace, index: int, instance: int = 0) -> VertexReport:
    """Vertex ``index`` (its gl_VertexID) of ``instance`` (gl_InstanceID) from model space to window coordinates."""
    _traced(trace)
    row = vertex_row(trace, index, instance)
    instanced = trace.vertices.instance_id is not None
    spaces: list[tuple[str, np.ndarray]] = []
    g = trace.geometry
    if g is not None:
        spaces += [("model space", g.pos_model[row]), ("world space", g.pos_world[row]),
                   ("view space (eye)", g.pos_view[row]), ("clip space (mP * view)", g.pos_clip[row])]
    clip = trace.shaded.pos_clip[row].astype(np.float32)
    spaces.append(("clip space (gl_Position)", clip))
    if clip[3] > 0:                    # the draw's own float32 divide and viewport transform
        ndc, window = clip_to_window(clip[None], trace.state.viewport, trace.state.depth_range)
        spaces.append(("NDC", ndc[0]))
        spaces.append(("window (pixels, depth)", window[0]))
    else:
        spaces.append(("NDC", np.full(3, np.nan, np.float32)))    # w <= 0: behind the eye, only clipping helps
    used = trace.primitives.primitive_id[np.any(trace.primitives.vertices == row, axis=1)]
    return VertexReport(index, spaces, {k: v[row] for k, v in trace.shaded.varyings.items()},
                        [int(p) for p in used], instance if instanced else None)


@dataclass(frozen=True)
class PrimitiveReport:
    """One primitive through clipping, culling and rasterisation."""

    id: int
    vertex_ids: list[int]
    clip_space: np.ndarray               # (k, 4) of its vertices as the vertex shader wrote them
    clipped_into: int                    # how many primitives the clipper made of it (0: outside the view volume)
    clipper_made: int                    # how many of their vertices the clipper made
    window: np.ndarray | None            # (k, 3) window coordinates of the first clipped piece
    signed_area: float | None            # in pixels squared, counter-clockwise positive (triangles)
    facing: str | None
    culled: bool
    dropped_nonfinite: bool
    fragments: int
    planes: list[str] = field(default_factory=list)   # the view-volume planes some vertex is outside of
    instance: int | None = None          # in an instanced draw: its gl_InstanceID and gl_PrimitiveID
    gl_primitive_id: int | None = None
    # Made by a geometry shader: the input primitive (gl_PrimitiveIDIn) and invocation (gl_InvocationID) that
    # emitted it; ``vertex_ids`` are then rows of the trace's emitted vertices.
    emitted_by: tuple[int, int] | None = None

    def __str__(self) -> str:
        if self.emitted_by is None:
            rows = [("vertices (gl_VertexID)", ", ".join(map(str, self.vertex_ids)))]
        else:
            rows = [("emitted vertices (rows of trace.emitted)", ", ".join(map(str, self.vertex_ids))),
                    ("emitted by", f"input primitive {self.emitted_by[0]} (gl_PrimitiveIDIn), "
                                   f"invocation {self.emitted_by[1]} (gl_InvocationID)")]
        if self.instance is not None:
            rows.append(("instance (gl_InstanceID)", str(self.instance)))
            rows.append(("gl_PrimitiveID", str(self.gl_primitive_id)))
        rows += [(f"clip space, vertex {v}", _fmt(p)) for v, p in zip(self.vertex_ids, self.clip_space)]
        if self.dropped_nonfinite:
            rows.append(("clipping", "dropped: a coordinate is NaN or infinite"))
        else:
            rows.append(("clipping", "outside the view volume" if self.clipped_into == 0 else
                         f"{self.clipped_into} piece(s), {self.clipper_made} vertices made by the clipper"))
            rows.append(("vertices outside", ", ".join(self.planes) or "none: inside the view volume"))
        if self.window is not None:
            rows += [(f"window, corner {i}", _fmt(p)) for i, p in enumerate(self.window)]
        if self.signed_area is not None:
            rows.append(("signed area (window)", f"{self.signed_area:.6g} px^2, {self.facing}"))
        rows.append(("culled", "yes" if self.culled else "no"))
        rows.append(("fragments", str(self.fragments)))
        return _table(f"primitive {self.id}", rows)


def primitive(trace: DrawTrace, k: int) -> PrimitiveReport:
    """Primitive ``k`` (its number in the draw; gl_PrimitiveID but in an instanced draw, which counts each
    instance's from 0; with a geometry shader, the number of the primitive it emitted): its vertices,
    clipping, facing, culling and fragment count."""
    _traced(trace)
    k = integer("primitive", k)
    emitted = trace.emitted
    ids = trace.drawn_primitives.primitive_id
    if not 0 <= k < len(ids):
        maker = "the geometry shader emitted" if emitted is not None else "this draw has"
        raise InputError(f"primitive {k} is not in this draw: {maker} primitives 0 to {len(ids) - 1}"
                         if len(ids) else f"primitive {k} is not in this draw: {maker} no primitives")
    rows = trace.drawn_primitives.vertices[k]     # rows of the vertices the clipper took, as assembled
    pieces = np.flatnonzero(trace.clipped.primitive_id == k)
    made = trace.clipped.clipper_made
    window = area = facing = None
    if len(pieces):
        window = trace.window.pos_window[pieces[0]]
        if window.shape[0] == 3:                       # triangles have an area and a facing
            area = float(np.asarray(signed_area(window[None, :, :2].astype(np.float64)))[0]) / 2
            front = (area > 0) == (trace.state.front_face == "ccw")      # y-up window coordinates, as GL's
            facing = "front-facing" if front else "back-facing"
    pos_clip = trace.shaded.pos_clip if emitted is None else emitted.pos_clip
    clip = pos_clip[rows].astype(np.float64)
    x, y, z, w = clip.T
    tests = {"x < -w": x < -w, "x > w": x > w, "y < -w": y < -w, "y > w": y > w, "z < -w (near)": z < -w,
             "z > w (far)": z > w}
    planes = [name for name, outside in tests.items() if outside.any()]
    triangles = np.flatnonzero(trace.rasterised.primitive_id == k)
    fragments = sum(int(np.isin(c.triangle, triangles).sum()) for c in trace.coverage)
    if emitted is None:
        vertex_ids, instance, emitted_by = [int(trace.vertices.vertex_id[r]) for r in rows], _instance_of(trace, k), None
    else:
        source = int(emitted.primitive[rows[0]])
        vertex_ids, instance = [int(r) for r in rows], (None, None)
        emitted_by = (int(emitted.source.primitive_id[source]), int(emitted.invocation[rows[0]]))
    return PrimitiveReport(k, vertex_ids, pos_clip[rows],
                           len(pieces), int(made[pieces].sum()) if made is not None and len(pieces) else 0,
                           window, area, facing, bool(np.isin(k, trace.window.culled if trace.rasterised is None
                                                               else trace.rasterised.culled)),
                           bool(np.isin(k, trace.clipped.dropped_nonfinite)), fragments, planes,
                           *instance, emitted_by)


def _instance_of(trace: DrawTrace, k: int) -> tuple[int | None, int | None]:
    """Primitive ``k``'s gl_InstanceID and gl_PrimitiveID in an instanced draw; (None, None) otherwise."""
    p = trace.primitives
    if p.instance_id is None:
        return None, None
    return int(p.instance_id[k]), int(p.gl_primitive_id[k])   # type: ignore[index]


@dataclass(frozen=True)
class FragmentStep:
    """One fragment on a pixel, in primitive order."""

    primitive: int
    depth: float
    depth_before: float
    depth_passed: bool
    discarded: bool
    shaded: bool                         # run by the fragment shader (early z skips failing ones)
    color: np.ndarray | None             # the shader's output, float
    blended_from: np.ndarray | None      # the framebuffer's colour before this fragment (8-bit)
    result: np.ndarray | None            # the colour written (8-bit), None when nothing was written
    stencil_before: int | None = None    # the stencil value before this fragment (None: no stencil test)
    stencil_after: int | None = None     # and after its stencil operation
    front_facing: bool = True            # the face whose stencil state it took


@dataclass(frozen=True)
class SampleStep:
    """One fragment at one sample of a multisampled pixel: whether it covers the sample, its depth there,
    the depth test, and the colour the sample holds after it."""

    primitive: int
    covered: bool                        # by the triangle and the sample masks (GL_SAMPLE_MASK, coverage...)
    depth: float
    depth_before: float
    depth_passed: bool
    result: np.ndarray | None            # the sample's colour after it (8-bit), None when nothing was written


@dataclass(frozen=True)
class PixelHistory:
    """Every fragment a draw made on one pixel, with the depth test, the shader output and the blend of each."""

    x: int
    y: int
    before: np.ndarray                   # colour (8-bit) before the draw
    depth_test: str | None = "less"
    fragments: list[FragmentStep] = field(default_factory=list)
    final: np.ndarray | None = None      # the framebuffer's colour after the draw
    stencil_test: Stencil | None = None  # the front faces' stencil state, None when no stencil test ran
    stencil_final: int | None = None     # the stencil value after the draw
    # A multisampled framebuffer's pixel: each sample's steps, and its colour after the draw.
    samples: list[list[SampleStep]] | None = None
    sample_finals: list[np.ndarray] | None = None

    def __str__(self) -> str:
        lines = [f"pixel ({self.x}, {self.y}) (window coordinates, row 0 at the bottom)",
                 f"  before the draw       colour {self.before.tolist()}"]
        if self.samples is not None:
            return "\n".join(lines + self._sample_lines())
        for f in self.fragments:
            test = "passed" if f.depth_passed else "FAILED"
            head = (f"  primitive {f.primitive:<6} depth {f.depth:.7g} against {f.depth_before:.7g}: {test}"
                    if self.depth_test else f"  primitive {f.primitive:<6} depth {f.depth:.7g} (no depth test)")
            if f.stencil_before is not None:
                head += (f"; stencil ({'front' if f.front_facing else 'back'}) {f.stencil_before} -> "
                         f"{f.stencil_after}")
            if f.discarded:
                lines.append(head + ", discarded by the shader")
                continue
            if f.color is not None:
                head += f"; shader colour {_fmt(f.color)}"
            if f.result is not None:
                head += f"; {f.blended_from.tolist()} -> {f.result.tolist()}"
            lines.append(head)
        lines.append(f"  final                 colour {self.final.tolist()}"
                     + ("" if self.stencil_final is None else f", stencil {self.stencil_final}"))
        return "\n".join(lines)

    def _sample_lines(self) -> list[str]:
        lines = []
        for f in self.fragments:
            head = f"  primitive {f.primitive:<6}" + (" discarded by the shader" if f.discarded else
                                                      f" shader colour {_fmt(f.color)}" if f.color is not None else "")
            lines.append(head)
        for s, (steps, final) in enumerate(zip(self.samples, self.sample_finals)):   # type: ignore[arg-type]
            lines.append(f"  sample {s} at {SAMPLE_POSITIONS[s]}")
            for st in steps:
                if not st.covered:
                    lines.append(f"    primitive {st.primitive:<6} not covered")
                    continue
                test = "passed" if st.depth_passed else "FAILED"
                line = (f"    primitive {st.primitive:<6} depth {st.depth:.7g} against {st.depth_before:.7g}: {test}"
                        if self.depth_test else f"    primitive {st.primitive:<6} depth {st.depth:.7g} (no depth test)")
                lines.append(line + ("" if st.result is None else f" -> {st.result.tolist()}"))
            lines.append(f"    final colour {final.tolist()}")
        lines.append(f"  resolved              colour {self.final.tolist()}")
        return lines


def pixel(trace: DrawTrace, x: int, y: int, layer: int | None = None) -> PixelHistory:
    """The history of pixel (x, y) (window coordinates, y up) in this draw; of a draw into a layered
    framebuffer, on ``layer`` (``trace.layers`` holds the layers it drew into).

    The depth test is replayed against the depth each earlier fragment
    left, and the blend against the colour it left, so the last ``result``
    is the framebuffer's value (``final``), as a test checks.
    """
    if trace.layers or layer is not None:
        drawn = ", ".join(str(k) for k in sorted(trace.layers)) or "none"
        if layer not in trace.layers:
            raise InputError(f"pixel layer {shown(layer)}: this draw drew into layers {drawn} of a layered "
                             "framebuffer (trace.layers); name one" if trace.layers else
                             f"pixel layer {shown(layer)}: this draw's framebuffer is not layered")
        trace = trace.layers[layer]
    _traced(trace)
    x, y = integer("pixel x", x), integer("pixel y", y)
    color0, depth0 = trace.before
    h, w = depth0.shape[:2]
    if not (0 <= x < w and 0 <= y < h):
        raise InputError(f"pixel ({x}, {y}) is outside the {w} x {h} framebuffer")
    state = trace.state
    if depth0.ndim == 3:
        return _sample_history(trace, x, y)
    # A one-pixel framebuffer of the draw's formats replays each fragment through the draw's own
    # per-fragment stages: the stencil and depth test, blending or the logic op, the masks.
    replay = Framebuffer(1, 1, depth=trace.depth_format)
    replay.color[0, 0], replay.depth[0, 0] = color0[y, x], depth0[y, x]
    stencil_on = replay.stencil is not None and state.stencil is not None
    if replay.stencil is not None and trace.stencil_before is not None:
        replay.stencil[0, 0] = trace.stencil_before[y, x]
    before = color0[y, x].copy()
    one = np.zeros(1, np.int64)
    steps = []
    for frags, shaded, passed in zip(trace.fragments, trace.shaded_fragments, trace.depth_passed):
        here = (frags.x == x) & (frags.y == y)
        rows = np.flatnonzero(here if frags.helper is None else here & ~frags.helper)   # helpers are not fragments
        where_shaded = {int(s): i for i, s in enumerate(shaded.source)} if len(rows) else {}
        for row in rows:
            i = where_shaded.get(int(row))
            z = float(shaded.depth[i]) if i is not None else float(frags.depth[row])
            discarded = bool(shaded.discarded[i]) if i is not None else False
            ok = bool(passed[row])
            facing = bool(stencil_faces(state, trace.reads_facing, frags.front_facing[row:row + 1])[0])   # its stencil's
            depth_before = float(replay.depth[0, 0])
            stencil_before = int(replay.stencil[0, 0]) if stencil_on else None
            if not discarded and (i is not None or not ok):     # a fragment that reached the tests
                depth_test(replay, one, one, np.array([z], np.float32), state, front_facing=np.array([facing]))
            step_color = result = blended_from = None
            if i is not None and not discarded:
                step_color = shaded.color[i]
            if ok:
                blended_from = replay.color[0, 0].copy()
                write_colors(replay, color_writes(replay, one, one, shaded.color[i][None]), state)
                result = replay.color[0, 0].copy()
            steps.append(FragmentStep(int(frags.primitive_id[row]), z, depth_before, ok, discarded, i is not None,
                                      step_color, blended_from, result, stencil_before,
                                      int(replay.stencil[0, 0]) if stencil_on else None, facing))
    return PixelHistory(x, y, before, state.depth_test, steps, replay.color[0, 0].copy(),
                        state.stencil if stencil_on else None,
                        int(replay.stencil[0, 0]) if replay.stencil is not None else None)


def _sample_history(trace: DrawTrace, x: int, y: int) -> PixelHistory:
    """A multisampled pixel's history: each fragment shaded once, then each sample replayed on a one-pixel
    framebuffer through the draw's own depth test and writes, at the fragment's depth at that sample, where
    the triangle and the sample masks cover it (the stencil is not replayed here). With GL_MULTISAMPLE off
    sample 0 is tested at the pixel centre's depth and the colour of a fragment that passes goes to all."""
    color0, depth0 = trace.before
    state = trace.state
    replays = []
    for s in range(depth0.shape[2]):
        fb = Framebuffer(1, 1)
        fb.color[0, 0], fb.depth[0, 0] = color0[y, x, s], depth0[y, x, s]
        replays.append(fb)
    one = np.zeros(1, np.int64)
    steps: list[FragmentStep] = []
    per_sample: list[list[SampleStep]] = [[] for _ in replays]
    keep = state_mask(state.sample_mask, state.sample_coverage)
    for frags, shaded in zip(trace.fragments, trace.shaded_fragments):
        here = (frags.x == x) & (frags.y == y)
        rows = np.flatnonzero(here if frags.helper is None else here & ~frags.helper)
        where_shaded = {int(r): i for i, r in enumerate(shaded.source)} if len(rows) else {}
        for row in rows:
            i = where_shaded.get(int(row))
            discarded = i is not None and bool(shaded.discarded[i])
            color = None if i is None or discarded else shaded.color[i]
            depth = frags.depth if frags.sample_depth is None else frags.sample_depth[0]
            steps.append(FragmentStep(int(frags.primitive_id[row]), float(depth[row]), 0.0, True,
                                      discarded, i is not None, color, None, None))
            mask = 0 if frags.sample_mask is None else int(frags.sample_mask[row]) & keep
            if color is not None and state.alpha_to_coverage:
                mask &= int(alpha_coverage(color[None, 3])[0])
            if i is not None and shaded.sample_mask is not None:
                mask &= int(shaded.sample_mask[i])
            if not state.multisample:
                _single_sample_step(replays, per_sample, int(frags.primitive_id[row]), color,
                                    float(shaded.depth[i]) if i is not None else float(frags.depth[row]), state)
                continue
            for s, fb in enumerate(replays):
                z = float(shaded.depth[i]) if i is not None and _writes_frag_depth(shaded) \
                    else float(frags.sample_depth[s, row])
                before = float(fb.depth[0, 0])
                covered = bool(mask >> s & 1) and color is not None
                passed = covered and bool(depth_test(fb, one, one, np.array([z], np.float32), state)[0])
                result = None
                if passed:
                    written = color.copy()
                    if state.alpha_to_one:
                        written[3] = 1.0
                    write_colors(fb, color_writes(fb, one, one, written[None]), state)
                    result = fb.color[0, 0].copy()
                per_sample[s].append(SampleStep(int(frags.primitive_id[row]), covered, z, before, passed, result))
    finals = [fb.color[0, 0].copy() for fb in replays]
    resolved = Framebuffer(1, 1)
    samples = Framebuffer(1, 1, samples=len(replays))
    samples.color[0, 0] = np.stack(finals)
    blit(samples, resolved)
    return PixelHistory(x, y, color0[y, x, 0].copy(), state.depth_test, steps, resolved.color[0, 0].copy(),
                        samples=per_sample, sample_finals=finals)


def _single_sample_step(replays: list[Framebuffer], per_sample: list[list[SampleStep]], primitive: int,
                        color: np.ndarray | None, z: float, state: Any) -> None:
    """GL_MULTISAMPLE off: the depth test at sample 0, and the colour to every sample where it passes."""
    one = np.zeros(1, np.int64)
    before = float(replays[0].depth[0, 0])
    passed = color is not None and bool(depth_test(replays[0], one, one, np.array([z], np.float32), state)[0])
    for s, fb in enumerate(replays):
        result = None
        if passed:
            write_colors(fb, color_writes(fb, one, one, color[None]), state)
            result = fb.color[0, 0].copy()
        per_sample[s].append(SampleStep(primitive, color is not None, z, before if s == 0 else float(fb.depth[0, 0]),
                                        passed, result))


def _writes_frag_depth(shaded: Any) -> bool:
    """Whether the shader wrote gl_FragDepth (else a shaded record's depth is its fragments' own)."""
    return shaded.depth is not shaded.fragments.depth


class NoFragment(InputError):
    """No fragment of the draw was shaded at the pixel asked for (:func:`shader_trace`): a caller looking for the
    object drawn last there goes on to the next; any other error is the trace's own."""


def shader_trace(call: DrawCall, trace: DrawTrace, vertex: int | None = None, instance: int = 0,
                 pixel: tuple[int, int] | None = None) -> ShaderTrace:
    """The vertex shader run for vertex ``vertex`` (of ``instance``), or the fragment shader for the last fragment
    drawn on ``pixel``.

    ``call`` is the draw's :class:`~pipeline.gl.draw.DrawCall` (program and uniforms), ``trace`` its trace.
    """
    _traced(trace)
    program = call.program
    vs_uniforms, fs_uniforms = program.stage_uniforms(call.uniforms, call.state.depth_range)
    if (vertex is None) == (pixel is None):
        raise InputError("shader_trace takes one of vertex= or pixel=")
    if vertex is not None:
        row = vertex_row(trace, vertex, instance)
        shader = program.vertex
        inputs = {k: v for k, v in trace.vertices.attributes.items() if k in shader.interface.inputs}
        return shader.trace(inputs, vs_uniforms, row, vertex_builtins(trace.vertices, shader))
    x, y = pixel
    shader = program.fragment
    last = None
    for shaded in trace.shaded_fragments:
        f = shaded.fragments
        here = (f.x == x) & (f.y == y)
        rows = np.flatnonzero(here if f.helper is None else here & ~f.helper)
        if len(rows):
            last = (f, int(rows[-1]))
    if last is None:
        raise NoFragment(f"no fragment was shaded at pixel ({x}, {y})")
    fragments, row = last
    inputs, builtins = shader_inputs(fragments, shader, trace.drawn_primitives.gl_primitive_id)
    return shader.trace(inputs, fs_uniforms, row, builtins, quads=fragments.helper is not None)



def check_draw(call: DrawCall, trace: DrawTrace) -> list[Finding]:
    """Undefined behaviour and suspicious values in a traced draw's shaders, over every vertex and every
    fragment it shaded (:mod:`pipeline.glsl.observers.check`). Vertex findings give gl_VertexIDs as examples,
    fragment findings pixels."""
    _traced(trace)
    program = call.program
    vs_uniforms, fs_uniforms = program.stage_uniforms(call.uniforms, call.state.depth_range)
    shader = program.vertex
    inputs = {k: v for k, v in trace.vertices.attributes.items() if k in shader.interface.inputs}
    findings = shader.check(inputs, vs_uniforms, vertex_builtins(trace.vertices, shader),
                            count=len(trace.vertices.vertex_id))
    for f in findings:                   # invocations are fetch rows: name them by gl_VertexID, as GL does
        f.examples = [int(trace.vertices.vertex_id[i]) for i in f.examples]
    merged: dict[tuple, Finding] = {}
    for shaded in trace.shaded_fragments:
        fragments = shaded.fragments
        if len(fragments.x) == 0:
            continue
        frag_inputs, frag_builtins = shader_inputs(fragments, program.fragment, trace.drawn_primitives.gl_primitive_id)
        quads = fragments.helper is not None
        for f in program.fragment.check(frag_inputs, fs_uniforms, frag_builtins, count=len(fragments.x), quads=quads):
            pixels = [(int(fragments.x[i]), int(fragments.y[i])) for i in f.examples
                      if not quads or not fragments.helper[i]]
            key = (f.rule, f.file, f.line)
            if key in merged:
                merged[key].count += f.count
                merged[key].examples = (merged[key].examples + pixels)[:EXAMPLES]
            else:
                f.examples = pixels
                merged[key] = f
    return findings + sorted(merged.values(), key=lambda f: (f.file, f.line or 0, f.rule))

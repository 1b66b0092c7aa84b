"""Stage-by-stage comparison of one draw: our pipeline against llvmpipe.

``diff_draw`` runs the draw both ways and reports, per stage, how many
elements were compared, how many differ, the largest and mean error and
the first differing elements:

- clip coordinates and varyings per vertex (llvmpipe's by transform feedback),
- NDC and window coordinates derived from them, and how many window
  positions land on a different point of the 1/256-pixel grid,
- coverage: the last primitive id per pixel and the number of fragments,
- interpolated varyings and depth of the visible fragment per pixel,
- the final colour.

In ``isolated`` mode our clipper and everything after it start from
llvmpipe's own clip coordinates and varyings, so that a difference is pinned
on the stage that makes it; end to end, ours start from our vertex shader.

NDC and window coordinates are not read back from llvmpipe: both sides'
are derived from their own clip coordinates by the same float32 divide and
viewport transform, so a vertex whose clip coordinates differ (within their
tolerance, or not) can differ there by more. Such a difference is inherited,
not made by the stage: it is counted in the row's ``inherited`` column, and
only a difference on a vertex whose clip coordinates are identical fails
those rows. Integer varyings (flat ``int``, ``uint``) are compared exactly.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from pipeline.gl.draw import DrawCall, DrawTrace, draw_primitives
from pipeline.gl.framebuffer import Framebuffer
from pipeline.gl.program import Program
from pipeline.gl.stages import records as r
from pipeline.gl.stages.assembly import assemble
from pipeline.gl.stages.fetch import fetch, restart_index
from pipeline.gl.stages.geometry_shader import geometry_primitives, shade_geometry
from pipeline.gl.stages.raster import snap
from pipeline.gl.stages.vertex import shade_vertices
from pipeline.gl.stages.viewport import clip_to_window
from pipeline.gl.state import RenderState
from pipeline.reference.context import reference_context
from pipeline.reference.draw import GLPass, ReferenceImages, _render, reference_coverage, reference_draw
from pipeline.reference.shaders import run_geometry_stage, run_vertex_shader
from pipeline.reference.ulp import ulp_distance


@dataclass
class StageDiff:
    """One stage's comparison. Errors are in ``unit``: "ulp", "abs", "1/255" or "pixels".

    ``differing`` counts, in every row alike, the elements (vertices,
    pixels) whose error is beyond the row's ``tolerance``; the row passes
    when there are none. ``max_error`` and ``mean_error`` are over all
    compared elements, so a row can pass with a non-zero largest error.
    """

    stage: str
    compared: int
    differing: int
    max_error: float
    mean_error: float
    unit: str
    first: list[tuple[Any, Any, Any]] = field(default_factory=list)   # (index, ours, llvmpipe)
    tolerance: str = "exact"
    inherited: int = 0              # beyond the tolerance, but on elements whose inputs already differed

    @property
    def passed(self) -> bool:
        return self.differing == 0

    def __str__(self) -> str:
        verdict = "pass" if self.passed else "FAIL"
        if self.inherited:
            verdict += f" ({self.inherited} inherited)"
        head = (f"{self.stage:<28} {self.compared:>9} {self.differing:>9} {self.max_error:>12.4g} "
                f"{self.mean_error:>12.4g} {self.unit:<9} {self.tolerance:<20} {verdict}")
        return head + "".join(f"\n    at {i}: ours {o} llvmpipe {t}" for i, o, t in self.first)


@dataclass
class DiffReport:
    """Every stage's :class:`StageDiff`, in pipeline order, and both pictures.

    ``ours`` is our framebuffer, ``reference`` llvmpipe's colour and depth
    (row 0 at the bottom, as GL's); ``passed`` is True when every stage is
    within its tolerance.
    """

    mode: str
    stages: list[StageDiff]
    ours: Framebuffer
    reference: ReferenceImages | None = None
    notes: list[str] = field(default_factory=list)

    def stage(self, name: str) -> StageDiff:
        return next(s for s in self.stages if s.stage == name)

    @property
    def passed(self) -> bool:
        return all(s.passed for s in self.stages)

    def __str__(self) -> str:
        lines = [f"diff against llvmpipe ({self.mode})",
                 f"{'stage':<28} {'compared':>9} {'differing':>9} {'max error':>12} {'mean error':>12} "
                 f"{'unit':<9} {'tolerance':<20} verdict"]
        lines += [str(s) for s in self.stages]
        lines += self.notes
        failed = [s.stage for s in self.stages if not s.passed]
        lines.append("PASS: every stage within its tolerance" if not failed else f"FAIL: {', '.join(failed)}")
        return "\n".join(lines)


# Per-vertex and per-fragment float values: within 4 ULP, or 1e-6 where values cancel to near zero
# (the GLSL corpus's bound for products and sums; two implementations may round differently).
ULP_TOLERANCE, ABS_TOLERANCE = 4, 1e-6


def float_diff(stage: str, ours: np.ndarray, theirs: np.ndarray, tolerance_ulp: int = ULP_TOLERANCE,
               tolerance_abs: float = ABS_TOLERANCE, upstream: np.ndarray | None = None) -> StageDiff:
    """Element-wise comparison of two float arrays with a leading element axis: ULP distance, and an
    element differs when any component is beyond both ``tolerance_ulp`` and ``tolerance_abs``, unless
    ``upstream`` (per element) says its inputs already differed: then it is counted as inherited."""
    a, b = np.asarray(ours, np.float32), np.asarray(theirs, np.float32)
    n = len(a)
    tolerance = f"<= {tolerance_ulp} ulp or {tolerance_abs:g}" if tolerance_abs else f"<= {tolerance_ulp} ulp"
    if n == 0:
        return StageDiff(stage, 0, 0, 0.0, 0.0, "ulp", tolerance=tolerance)
    ulps = ulp_distance(a, b).reshape(n, -1)
    close = (ulps <= tolerance_ulp) | (np.abs(a.astype(np.float64) - b).reshape(n, -1) <= tolerance_abs)
    beyond = ~close.all(axis=1)
    inherited = beyond & upstream if upstream is not None else np.zeros(n, bool)
    bad = np.nonzero(beyond & ~inherited)[0]
    worst = ulps.max(axis=1).astype(np.float64)
    first = [(int(i), a[i].tolist(), b[i].tolist()) for i in bad[:3]]
    return StageDiff(stage, n, len(bad), float(worst.max()), float(worst.mean()), "ulp", first, tolerance,
                     int(inherited.sum()))


def exact_diff(stage: str, ours: np.ndarray, theirs: np.ndarray) -> StageDiff:
    """Element-wise comparison of two integer arrays with a leading element axis: any difference counts."""
    a, b = np.asarray(ours), np.asarray(theirs)
    n = len(a)
    if n == 0:
        return StageDiff(stage, 0, 0, 0.0, 0.0, "abs")
    err = np.abs(a.astype(np.int64) - b.astype(np.int64)).reshape(n, -1).max(axis=1)
    bad = np.nonzero(err)[0]
    first = [(int(i), a[i].tolist(), b[i].tolist()) for i in bad[:3]]
    return StageDiff(stage, n, len(bad), float(err.max()), float(err.mean()), "abs", first)


def _compare(stage: str, ours: np.ndarray, theirs: np.ndarray) -> StageDiff:
    """Floats within their ULP tolerance, integers exactly."""
    return exact_diff(stage, ours, theirs) if np.asarray(ours).dtype.kind in "iu" else float_diff(stage, ours, theirs)


def _visible(trace: DrawTrace, size: tuple[int, int]) -> tuple[np.ndarray, dict[str, np.ndarray], np.ndarray]:
    """Per pixel, from our trace: the last fragment that passed the depth test (index -1 for none)."""
    w, h = size
    depth = np.full((h, w), np.nan, np.float32)
    values: dict[str, np.ndarray] = {}
    covered = np.zeros((h, w), bool)
    for shaded, passed in zip(trace.shaded_fragments, trace.depth_passed):
        keep = passed[shaded.source]          # of the shaded fragments, those that passed the depth test
        f = shaded.fragments
        x, y = f.x[keep], f.y[keep]
        depth[y, x] = shaded.depth[keep]
        covered[y, x] = True
        for name, v in f.varyings.items():
            integer = v.dtype.kind in "iu"                      # integer varyings keep their type
            img = values.setdefault(name, np.full((h, w) + v.shape[1:], 0 if integer else np.nan,
                                                  v.dtype if integer else np.float32))
            img[y, x] = v[keep]
    return depth, values, covered


def _geometry_diff(program: Program, shaded: r.ShadedVertices, primitives: r.Primitives, attributes, uniforms,
                   mode: str, state: RenderState, arrays: bool, stages: list[StageDiff],
                   notes: list[str]) -> tuple[r.ShadedVertices, r.Primitives]:
    """Our geometry stage on ``shaded`` (the clipper then takes its primitives, in isolated mode too), its
    output primitives' vertices compared with llvmpipe's transform feedback of the geometry stage (a draw of
    arrays only: the capture draws the attributes with glDrawArrays)."""
    gs_uniforms = program.geometry_uniforms(uniforms, state.depth_range)
    emitted = shade_geometry(shaded, primitives, program.geometry, gs_uniforms,   # type: ignore[arg-type]
                             unwritten=program.unwritten_inputs)
    shaded, primitives = geometry_primitives(emitted, state.provoking_vertex)
    if arrays:
        rows = primitives.vertices.reshape(-1)
        gl = run_geometry_stage(program.vertex, program.geometry, attributes, uniforms, mode)  # type: ignore[arg-type]
        stages.append(exact_diff("geometry shader: vertices of its primitives", np.array([len(rows)]),
                                 np.array([len(gl["gl_Position"])])))
        if len(rows) == len(gl["gl_Position"]):
            stages.append(float_diff("geometry shader gl_Position", emitted.pos_clip[rows], gl["gl_Position"]))
            stages += [_compare(f"geometry shader {name}", v[rows], gl[name])
                       for name, v in emitted.varyings.items() if name in gl]
    else:
        notes.append("geometry shader: its output is compared by transform feedback for draws of arrays only")
    return shaded, primitives


def comparable_inputs(program: Program) -> list[tuple[str, Any]]:
    """The fragment shader's inputs read back after interpolation: variables of their own (a struct or block
    member, "s.f", is not one the probe shader can redeclare) of at most four components."""
    return [(n, s) for n, s in program.fragment.interface.inputs.items()
            if not s.builtin and s.dtype.kind in "fiu" and n.isidentifier() and int(np.prod(s.shape)) <= 4]


def _reference_varyings(ctx, program: Program, attributes, uniforms, indices, mode, state, size, command):
    """llvmpipe's interpolated varyings of the visible fragment, from float32 attachments.

    Only varyings that are a variable of their own with at most four components: the probe shader
    redeclares each by its name, which a struct member or block member ("s.f", "Blk.x") is not, and
    reads it back as one vec4 (their values are still compared after the vertex stage).
    """
    inputs = [(n, s) for n, s in comparable_inputs(program)]
    if not inputs:
        return {}
    decl = [f"{'' if s.interpolation == 'smooth' else s.interpolation + ' '}in {s.glsl_type} {n};" for n, s in inputs]
    prefix = {"f": "", "i": "i", "u": "u"}
    outs = [f"layout(location = {i}) out {prefix[s.dtype.kind]}vec4 pipeline_out{i};" for i, (_, s) in enumerate(inputs)]
    body = []
    for i, (n, s) in enumerate(inputs):
        comps = int(np.prod(s.shape)) if s.shape else 1
        zero = "0.0" if s.dtype.kind == "f" else "0" if s.dtype.kind == "i" else "0u"
        pad = ", ".join([zero] * (4 - comps))
        body.append(f"    pipeline_out{i} = {prefix[s.dtype.kind]}vec4({n}{', ' + pad if pad else ''});")
    source = "\n".join(["#version 330 core", *decl, *outs, "void main() {", *body, "}"])
    call = DrawCall(program, attributes, uniforms, indices, mode, state, **command)
    targets = [(4, {"f": "f4", "i": "i4", "u": "u4"}[s.dtype.kind]) for _, s in inputs]
    images, _, _ = _render(ctx, size, targets, True, ((0.0, 0.0, 0.0, 0.0), 1.0),
                        [GLPass.of(call, source, replace(state, blend=None, color_mask=(True,) * 4))])
    result = {}
    for (n, s), img in zip(inputs, images):
        comps = int(np.prod(s.shape)) if s.shape else 1
        result[n] = img[..., :comps].reshape(img.shape[:2] + s.shape)
    return result


def diff_draw(size: tuple[int, int], program: Program, attributes: Mapping[str, np.ndarray],
              uniforms: Mapping[str, Any] | None = None, indices: np.ndarray | None = None,
              mode: str = "triangles", state: RenderState | None = None, isolated: bool = False,
              clear_color=(0.0, 0.0, 0.0, 1.0), clear_depth: float = 1.0,
              depth_format: str = "depth32f", **command: Any) -> DiffReport:
    """Run the draw in our pipeline and in llvmpipe and compare every stage (see the module docstring), into a
    depth buffer of ``depth_format`` (with a stencil format, the stencil buffers are compared too).

    ``command`` takes :class:`~pipeline.gl.draw.DrawCall`'s ``instances``, ``base_instance``, ``base_vertex``
    and ``divisors``: the vertex stage is then compared per fetched row (vertex of an instance), its inputs
    as fetched, so a shader reading gl_InstanceID or gl_VertexID is compared after the vertex stage only."""
    ctx = reference_context()
    state = state or RenderState()
    uniforms = dict(uniforms or {})
    width, height = size
    attributes = {k: np.asarray(v) for k, v in attributes.items()}
    stages: list[StageDiff] = []
    notes: list[str] = []

    # Vertex stage: ours against transform feedback, per fetched vertex.
    vertices = fetch(attributes, indices, inputs=program.vertex.interface.inputs,
                     restart_index=restart_index(indices, state.primitive_restart, state.primitive_restart_fixed_index),
                     **command)
    vs_uniforms, fs_uniforms = program.stage_uniforms(uniforms, state.depth_range)
    shaded = shade_vertices(vertices, program.vertex, vs_uniforms, unwritten=program.unwritten_inputs)
    gl = run_vertex_shader(program.vertex, vertices.attributes, vs_uniforms)
    stages.append(float_diff("clip coordinates", shaded.pos_clip, gl["gl_Position"]))
    for name, ours in shaded.varyings.items():
        if name in gl:
            stages.append(_compare(f"varying {name}", ours, gl[name]))
        else:
            notes.append(f"varying {name}: not captured by transform feedback, not compared after the vertex shader")
    viewport = state.viewport or (0, 0, width, height)
    finite = np.all(np.isfinite(shaded.pos_clip), axis=1) & np.all(np.isfinite(gl["gl_Position"]), axis=1)
    front = (shaded.pos_clip[:, 3] > 0) & (gl["gl_Position"][:, 3] > 0) & finite
    clip_apart = np.any(shaded.pos_clip[front].view(np.int32) != gl["gl_Position"][front].astype(np.float32)
                        .view(np.int32), axis=1)              # a difference the divide and viewport inherit
    ndc_ours, win_ours = clip_to_window(shaded.pos_clip[front], viewport, state.depth_range)
    ndc_gl, win_gl = clip_to_window(gl["gl_Position"][front], viewport, state.depth_range)
    stages.append(float_diff("NDC (w > 0)", ndc_ours, ndc_gl, upstream=clip_apart))
    stages.append(float_diff("window (w > 0)", win_ours, win_gl, upstream=clip_apart))
    snapped_apart = np.any(snap(win_ours[:, :2]) != snap(win_gl[:, :2]), axis=1)
    max_px = float(np.abs(win_ours[:, :2].astype(np.float64) - win_gl[:, :2]).max()) if len(win_ours) else 0.0
    own = snapped_apart & ~clip_apart
    stages.append(StageDiff("window on the 1/256 grid", len(win_ours), int(own.sum()), max_px * 256,
                            0.0, "1/256 px", [(int(i), win_ours[i].tolist(), win_gl[i].tolist())
                                              for i in np.nonzero(own)[0][:3]], "same grid point",
                            int((snapped_apart & clip_apart).sum())))

    # Our pipeline from the clipper on, fed our own or (isolated) llvmpipe's vertex outputs.
    if isolated:
        shaded = r.ShadedVertices(gl["gl_Position"].astype(np.float32),     # (point sizes stay ours)
                                  {k: gl[k] for k in shaded.varyings if k in gl}, shaded.elements, shaded.point_size,
                                  shaded.runs, shaded.instance_id)
    primitives = assemble(shaded, mode, state.provoking_vertex)
    if program.geometry is not None:
        shaded, primitives = _geometry_diff(program, shaded, primitives, attributes, uniforms, mode, state,
                                            indices is None and not command, stages, notes)
    fb = Framebuffer(width, height, depth=depth_format)
    fb.clear(clear_color, clear_depth, stencil=0)
    trace = draw_primitives(fb, program, shaded, primitives, fs_uniforms, state, trace=True)

    # Coverage: last primitive id and fragment count per pixel, depth test off.
    cover_state = replace(state, depth_test=None, blend=None, color_mask=(True,) * 4)
    cover_fb = Framebuffer(width, height)
    cover = draw_primitives(cover_fb, program, shaded, primitives, fs_uniforms, cover_state, trace=True)
    ids = np.full((height, width), -1, np.int64)
    counts = np.zeros((height, width), np.int64)
    for cov in cover.coverage:
        np.add.at(counts, (cov.y, cov.x), 1)
        ids[cov.y, cov.x] = cover.rasterised.primitive_id[cov.triangle]
    if primitives.gl_primitive_id is not None:          # instanced: compare gl_PrimitiveID, as llvmpipe writes it
        ids = np.where(ids >= 0, primitives.gl_primitive_id[np.maximum(ids, 0)], -1)
    ref_cov = reference_coverage(size, program, attributes, uniforms, indices, mode, state, **command)
    wrong = (ids != ref_cov.primitive) | (counts != ref_cov.count)
    ys, xs = np.nonzero(wrong)
    stages.append(StageDiff("coverage", width * height, int(wrong.sum()), float(wrong.sum()), float(wrong.mean()),
                            "pixels", [((int(x), int(y)), (int(ids[y, x]), int(counts[y, x])),
                                        (int(ref_cov.primitive[y, x]), int(ref_cov.count[y, x])))
                                       for x, y in zip(xs[:3], ys[:3])], "identical"))

    # Visible fragment: depth and interpolated varyings, then colour.
    depth, values, covered = _visible(trace, size)
    ref = reference_draw(size, program, attributes, uniforms, indices, mode, state, clear_color, clear_depth,
                         depth_format=depth_format, **command)
    ref_vary = _reference_varyings(ctx, program, attributes, uniforms, indices, mode, state, size, command)
    both = covered & (ref.depth != np.float32(clear_depth)) if state.depth_test else covered
    err = np.abs(fb.depth.astype(np.float64) - ref.depth)[both]
    bad = np.nonzero(both & (np.abs(fb.depth.astype(np.float64) - ref.depth) > 2.0 ** -22))
    stages.append(StageDiff("depth", int(both.sum()), len(bad[0]), float(err.max()) if err.size else 0.0,
                            float(err.mean()) if err.size else 0.0, "abs",
                            [((int(x), int(y)), float(fb.depth[y, x]), float(ref.depth[y, x]))
                             for y, x in zip(*bad)][:3], "<= 2^-22"))
    for name, img in values.items():
        if name not in ref_vary:
            notes.append(f"interpolated {name}: a struct or block member, or over four components; compared "
                         "after the vertex shader only")
            continue
        same_pixels = both & ~wrong
        a, b = img[same_pixels].reshape(int(same_pixels.sum()), -1), ref_vary[name][same_pixels].reshape(int(same_pixels.sum()), -1)
        if len(a) == 0:
            continue
        # Mesa's clipper gives noperspective varyings NaN on edges along a side plane
        # (see pipeline.gl.stages.clip._screen_t); ours stay finite there, and such
        # pixels are counted apart rather than compared.
        mesa_nan = np.isnan(b).any(axis=1) & np.isfinite(a).all(axis=1)
        a, b = a[~mesa_nan], b[~mesa_nan]
        if len(a) == 0:
            continue
        stages.append(_compare(f"interpolated {name}", a, b))
        if mesa_nan.any():
            notes.append(f"interpolated {name}: llvmpipe gives NaN on {int(mesa_nan.sum())} pixels where ours is "
                         "finite (Mesa's clipper divides 0 by 0 for noperspective varyings on side-plane edges); "
                         "those pixels are left out of the comparison")
    if fb.stencil is not None:
        apart = fb.stencil != ref.stencil
        ys, xs = np.nonzero(apart)
        stages.append(StageDiff("stencil", width * height, int(apart.sum()), float(apart.sum()), float(apart.mean()),
                                "pixels", [((int(x), int(y)), int(fb.stencil[y, x]), int(ref.stencil[y, x]))
                                           for x, y in zip(xs[:3], ys[:3])], "identical"))
    color_err = np.abs(fb.color.astype(np.int64) - ref.color).max(axis=2)
    cbad = np.nonzero(color_err > 1)
    stages.append(StageDiff("colour", width * height, len(cbad[0]), float(color_err.max()), float(color_err.mean()),
                            "1/255", [((int(x), int(y)), fb.color[y, x].tolist(), ref.color[y, x].tolist())
                                      for y, x in zip(*cbad)][:3], "<= 1/255"))
    if wrong.any():
        notes.append(f"coverage differs on {int(wrong.sum())} pixels ({wrong.mean():.4%}); "
                     f"{int(snapped_apart.sum())} vertices snap to a different 1/256-pixel grid point "
                     f"(largest window difference {max_px * 256:.3g}/256 px)")
    return DiffReport("isolated" if isolated else "end to end", stages, fb, ref, notes)

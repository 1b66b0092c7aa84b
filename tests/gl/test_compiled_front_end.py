"""The compiled front end (vertex fetch, the fused clip + divide + viewport + cull, the divide) against the
NumPy stages: random draws of every mode, the same records, counts and framebuffer bits.

Each draw comes from hypothesis: any mode, indexed or not, primitive restart,
instancing with a divisor, base vertex, two user clip distances, w <= 0 and
the fuzz suite's extreme coordinates, near and far plane crossings, depth
clamp, either provoking vertex, cull modes and windings, polygon modes, and
smooth, flat and noperspective varyings. It is drawn traced on both engines
(every record equal bit for bit: the compiled engine's traced chain runs the
compiled fetch and divide), untraced on both (framebuffers and counts equal:
the compiled chain runs the fused front end), and the fused front end is
compared with the NumPy stages' record at its end. A draw that fails must
fail alike on every engine. Draws of hundreds of triangles around the
planes (w near 0, huge coordinates, clip distances) compare the compiled
triangle clipper's record with the NumPy clipper's. ``PIPELINE_FUZZ_EXAMPLES``
cases; ``make fuzz`` runs thousands.
"""

from __future__ import annotations

import itertools
import os
from dataclasses import fields, is_dataclass, replace
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipeline import Framebuffer, Program, RenderState, draw
from pipeline.gl.compiled import available
from pipeline.simd.fpstate import denormal_mode

pytestmark = pytest.mark.skipif(not available(), reason="Numba is not installed")

EXAMPLES = int(os.environ.get("PIPELINE_FUZZ_EXAMPLES", "25"))
fuzz = settings(max_examples=EXAMPLES, deadline=None, derandomize="PIPELINE_FUZZ_EXAMPLES" not in os.environ)

VERTEX = """#version 330 core
in vec4 p;
in vec3 a;
in vec2 d;
in float per_instance;
out vec3 smooth_v;
noperspective out vec2 screen_v;
flat out vec3 flat_v;
flat out int id;
void main() {
    gl_Position = p;
    gl_PointSize = 2.0;
    gl_ClipDistance[0] = d.x;
    gl_ClipDistance[1] = d.y;
    smooth_v = a;
    screen_v = a.yz * 2.0 + per_instance;
    flat_v = a.zxy;
    id = gl_VertexID + 7 * gl_InstanceID;
}
"""
FRAGMENT = """#version 330 core
in vec3 smooth_v;
noperspective in vec2 screen_v;
flat in vec3 flat_v;
flat in int id;
out vec4 o;
void main() {
    o = vec4(smooth_v.x + flat_v.y, screen_v.y, gl_FragCoord.z, float(id % 5) * 0.25 + 0.125 * smooth_v.z);
}
"""
PROGRAM = Program(VERTEX, FRAGMENT)
MODES = ("points", "lines", "line_strip", "line_loop", "triangles", "triangle_strip", "triangle_fan")
RESTART = 65535

coordinate = st.one_of(st.floats(-1.5, 1.5, width=32), st.floats(-40, 40, width=32),
                       st.sampled_from([0.0, -0.0, 1e-40, 1e-30, 1e30, -1e30, 3.4028235e38, float("inf"),
                                        float("nan")]))
weight = st.one_of(st.floats(0.0625, 4, width=32), st.sampled_from([1.0, -1.0, 0.0, -0.5, 1e-30, 1e30]))


def _floats(draw_from, strategy, shape):
    return np.array(draw_from(st.lists(strategy, min_size=int(np.prod(shape)), max_size=int(np.prod(shape)))),
                    np.float32).reshape(shape)


@st.composite
def draws(draw_from):
    n = draw_from(st.integers(3, 24))
    xyz, w = _floats(draw_from, coordinate, (n, 3)), _floats(draw_from, weight, (n, 1))
    with np.errstate(invalid="ignore", over="ignore"):
        p = np.concatenate([xyz * np.abs(w), w], 1)
    instances = draw_from(st.integers(1, 3))
    attributes = {"p": p, "a": _floats(draw_from, st.floats(-4, 4, width=32), (n, 3)),
                  "d": _floats(draw_from, st.one_of(st.floats(-1, 1, width=32), st.sampled_from([0.0, float("inf")])),
                               (n, 2)),
                  "per_instance": np.arange(instances + 1, dtype=np.float32)}
    command = {"instances": instances, "divisors": {"per_instance": 1}}
    restart = draw_from(st.booleans())
    if draw_from(st.booleans()):
        base = draw_from(st.integers(0, 2))
        count = draw_from(st.integers(1, 3 * n))
        indices = np.array(draw_from(st.lists(st.one_of(st.integers(0, n - 1 - base), st.just(RESTART)),
                                              min_size=count, max_size=count)), np.uint16)
        # A draw that uses no vertex at all with an instanced array fails in the shader executor (on both
        # engines, as before the compiled front end): every draw here uses one.
        indices[0] = min(indices[0], n - 1 - base)
        if not restart:
            indices[indices == RESTART] = 0
        command.update(indices=indices, base_vertex=base)
    depth_range = draw_from(st.sampled_from([(0.0, 1.0), (0.9, 0.1), (0.25, 0.5)]))
    polygon_mode = draw_from(st.sampled_from(["fill", "fill", "line", "point"]))
    state = RenderState(cull=draw_from(st.sampled_from(["none", "back", "front", "both"])),
                        front_face=draw_from(st.sampled_from(["ccw", "cw"])),
                        provoking_vertex=draw_from(st.sampled_from(["last", "first"])),
                        depth_clamp=draw_from(st.booleans()), depth_range=depth_range,
                        clip_distances=draw_from(st.sampled_from([(), (0,), (1,), (0, 1)])),
                        depth_test=draw_from(st.sampled_from([None, "less"])),
                        polygon_mode=polygon_mode,
                        primitive_restart=RESTART if restart else None,
                        viewport=draw_from(st.sampled_from([None, (-5, 3, 41, 17)])),
                        line_width=draw_from(st.sampled_from([1.0, 2.0])), program_point_size=polygon_mode != "point" and draw_from(st.booleans()))
    mode = draw_from(st.sampled_from(MODES + ("triangles", "triangle_strip", "triangle_fan")))  # half triangles
    return attributes, mode, state, command


def _same(a, b, where: str = "") -> None:
    """Records (dataclasses of arrays, dicts, nested records) equal bit for bit: shapes, types and bytes."""
    if is_dataclass(a):
        assert type(a) is type(b), where
        for f in fields(a):
            _same(getattr(a, f.name), getattr(b, f.name), f"{where}.{f.name}")
    elif isinstance(a, dict):
        assert list(a) == list(b), where
        for k in a:
            _same(a[k], b[k], f"{where}[{k}]")
    elif isinstance(a, np.ndarray):
        assert isinstance(b, np.ndarray) and a.shape == b.shape and a.dtype == b.dtype, where
        assert np.array_equal(np.ascontiguousarray(a).view(np.uint8), np.ascontiguousarray(b).view(np.uint8)), where
    else:
        assert a == b, where


def _framebuffer(attributes, mode, state, command, engine, trace=False):
    fb = Framebuffer(37, 23)            # odd: the viewport's scale is no power of two, its products round
    fb.clear((0.1, 0.2, 0.3, 1.0))
    out = draw(fb, PROGRAM, attributes, mode=mode, state=state, engine=engine, trace=trace, **command)
    return fb, out


@fuzz
@given(draws())
def test_random_draws_give_the_same_records_counts_and_bits_on_both_engines(case):
    attributes, mode, state, command = case
    images, errors = {}, {}
    for trace in (True, False):
        for engine in ("numpy", "compiled"):
            try:
                fb, out = _framebuffer(attributes, mode, state, command, engine, trace)
            except Exception as error:          # the same failure on both engines is the same behaviour
                errors[trace, engine] = (type(error), str(error))
                continue
            images[trace, engine] = (fb.color, fb.depth.view(np.uint32), dict(out.counts), out)
    assert len(set(errors.values())) <= 1 and len(errors) in (0, 4), errors
    if errors:
        return
    for trace in (True, False):
        (color_a, depth_a, counts_a, _), (color_b, depth_b, counts_b, _) = images[trace, "numpy"], images[trace, "compiled"]
        assert np.array_equal(color_a, color_b) and np.array_equal(depth_a, depth_b), trace
        assert counts_a == counts_b, trace
    numpy_trace, compiled_trace = images[True, "numpy"][3], images[True, "compiled"][3]
    assert compiled_trace.chain.engine == "compiled" or compiled_trace.chain.engine_reason.endswith("not compiled")
    for record in ("vertices", "shaded", "primitives", "clipped", "ndc", "window", "rasterised"):
        _same(getattr(numpy_trace, record), getattr(compiled_trace, record), record)
    if images[False, "compiled"][3].chain.engine != "compiled":
        return
    if numpy_trace.primitives.mode == "triangles" and state.polygon_mode == "fill":
        assert images[False, "compiled"][3].chain.names[0] == "clip + ndc + viewport + cull"
        _fused_is_the_numpy_chain(numpy_trace)
    else:
        from pipeline.gl.compiled.front_end import window_primitives

        assert images[False, "compiled"][3].chain.names[1] == "ndc + viewport"
        with np.errstate(all="ignore"), denormal_mode("flush"):
            window = window_primitives(numpy_trace.clipped, numpy_trace.state.viewport, numpy_trace.state.depth_range)
        _same(numpy_trace.window, window, "window")


@pytest.mark.parametrize("cull, front_face, provoking_vertex", [("none", "ccw", "last"), ("back", "ccw", "first"),
                                                               ("front", "cw", "last"), ("both", "cw", "first")])
def test_the_fused_front_end_keeps_and_culls_hundreds_of_triangles_as_the_numpy_stages_do(rng, cull, front_face,
                                                                                           provoking_vertex):
    """Triangles of both windings over the view volume, those with a vertex past the right plane crossing it or
    rejected, one with a NaN vertex: the kept ones' corners, facing, ids and varyings and the culled ids are
    the NumPy stages' rasterised record (the random draws are too few and small to keep many)."""
    n = 600
    p = np.concatenate([rng.uniform(-0.9, 0.9, (n, 3)), np.ones((n, 1))], 1).astype(np.float32)
    p[::40, 0] = 3.0
    p[7, 3] = np.nan
    attributes = {"p": p, "a": rng.normal(size=(n, 3)).astype(np.float32), "d": np.zeros((n, 2), np.float32),
                  "per_instance": np.zeros(2, np.float32)}
    state = RenderState(cull=cull, front_face=front_face, provoking_vertex=provoking_vertex)
    _, trace = _framebuffer(attributes, "triangles", state, {"divisors": {"per_instance": 1}}, "numpy", trace=True)
    kept, culled = trace.rasterised.front_facing, trace.rasterised.culled
    if cull == "both":
        assert len(kept) == 0 and len(culled) > 100
    else:
        assert np.count_nonzero(kept == (cull != "front")) > 50 and (cull == "none") == (len(culled) == 0)
    assert len(trace.clipped.dropped_nonfinite) == 1 and len(trace.clipped.primitive_id) > n // 3
    _fused_is_the_numpy_chain(trace)


def _fused_is_the_numpy_chain(trace) -> None:
    """The fused front end on the traced draw's vertices and primitives gives its rasterised record."""
    from pipeline.gl.compiled.front_end import front_end

    s = trace.state
    carried = set(PROGRAM.interpolation) | ({"gl_ClipDistance"} if s.clip_distances else set())
    shaded = replace(trace.shaded, varyings={k: v for k, v in trace.shaded.varyings.items() if k in carried})
    with np.errstate(all="ignore"), denormal_mode("flush"):         # as draw() runs it
        out = front_end(shaded, trace.primitives, PROGRAM.interpolation, s.clip_distances, s.provoking_vertex,
                        s.depth_clamp, s.viewport, s.depth_range, s.cull, s.front_face)
    _same(trace.rasterised, out.rasterised, "rasterised")
    _same(trace.clipped.dropped_nonfinite, out.dropped_nonfinite, "dropped")
    assert len(trace.clipped.primitive_id) == out.clipped_primitives


# Where a crossing draw puts its vertices, in units of w: near a plane (|c| = w), on it, far out, huge.
PLACES = (st.floats(-1.25, 1.25, width=32), st.floats(-4, 4, width=32), st.sampled_from([1.0, -1.0, 1e30, -3e38]))
W_NEAR_ZERO = st.sampled_from([1e-30, -1e-30, 1e-7, -1e-7, 0.0, -0.0, 1e-3, 3e38])


@st.composite
def crossing_draws(draw_from):
    """Draws where most triangles cross planes: hundreds of triangles around the near and far planes, the
    side planes and the clip distances' zero, some vertices at w near 0 or huge; every qualifier, either
    provoking vertex, depth clamp, clip distances, culling. A seed makes the arrays; hypothesis the rest."""
    rng = np.random.default_rng(draw_from(st.integers(0, 2 ** 32 - 1)))
    n = 3 * draw_from(st.integers(1, 200))
    w = rng.choice([rng.uniform(0.25, 3, n), rng.uniform(-1, 3, n)], axis=0, p=[0.7, 0.3]).astype(np.float32)
    tiny = rng.random(n) < draw_from(st.sampled_from([0.0, 0.05, 0.3]))
    w[tiny] = draw_from(W_NEAR_ZERO)
    xyz = rng.uniform(-1.4, 1.4, (n, 3)).astype(np.float32)
    xyz[:, 2] = rng.uniform(*draw_from(st.sampled_from([(-3, 0.5), (-0.5, 3), (-2, 2)])), n)    # near, far, both
    xyz[rng.random((n, 3)) < 0.1] = draw_from(PLACES[0])
    xyz[rng.random((n, 3)) < 0.05] = draw_from(PLACES[1])
    xyz[rng.random((n, 3)) < draw_from(st.sampled_from([0.0, 0.02]))] = draw_from(PLACES[2])
    with np.errstate(over="ignore"):
        p = np.concatenate([xyz * np.abs(w)[:, None], w[:, None]], 1).astype(np.float32)
    p[:3] = [[-1, -1, -2, 1], [3, -1, 0, 1], [-1, 3, 0, 1]]           # one triangle through the near plane
    d = rng.uniform(-0.5, 1, (n, 2)).astype(np.float32)
    d[:3] = 0.5
    attributes = {"p": p, "a": rng.uniform(-4, 4, (n, 3)).astype(np.float32), "d": d,
                  "per_instance": np.zeros(1, np.float32)}
    state = RenderState(cull=draw_from(st.sampled_from(["none", "back", "front"])),
                        front_face=draw_from(st.sampled_from(["ccw", "cw"])),
                        provoking_vertex=draw_from(st.sampled_from(["last", "first"])),
                        depth_clamp=draw_from(st.booleans()),
                        depth_range=draw_from(st.sampled_from([(0.0, 1.0), (0.9, 0.1)])),
                        clip_distances=draw_from(st.sampled_from([(), (0,), (1,), (0, 1)])),
                        depth_test=draw_from(st.sampled_from([None, "less"])),
                        viewport=draw_from(st.sampled_from([None, (-5, 3, 41, 17)])))
    return attributes, state


@fuzz
@given(crossing_draws())
def test_triangles_crossing_planes_are_clipped_by_the_compiled_clipper_as_by_the_numpy_one(case):
    """The compiled clipper's record for a draw's crossing triangles is the NumPy clipper's bit for bit
    (positions, varyings, flat values, ids, which vertices it made), the fused front end's record is the
    NumPy chain's, and the framebuffers and counts of both engines are the same."""
    from pipeline.gl.compiled.clip import clip_crossing_triangles
    from pipeline.gl.stages.clip import _planes, clip_triangles
    from pipeline.gl.stages.records import Primitives

    attributes, state = case
    instanced = {"divisors": {"per_instance": 1}}
    fb, trace = _framebuffer(attributes, "triangles", state, instanced, "numpy", trace=True)
    _fused_is_the_numpy_chain(trace)
    planes = _planes(state.clip_distances, state.depth_clamp)
    shaded, primitives = trace.shaded, trace.primitives
    with np.errstate(all="ignore"):
        codes = np.zeros(len(shaded.pos_clip), np.int64)
        for bit, (sign, axis) in enumerate(planes):
            distance = shaded.varyings["gl_ClipDistance"][:, axis] if sign == 0 else sign * shaded.pos_clip[:, axis] + shaded.pos_clip[:, 3]
            codes |= (distance < 0).astype(np.int64) << bit
        finite = np.isfinite(shaded.pos_clip).all(axis=1) & np.isfinite(shaded.varyings["gl_ClipDistance"]).all(axis=1)
    corners = np.take(codes, primitives.vertices)
    crossing = ((np.bitwise_and.reduce(corners, axis=1) == 0) & (np.bitwise_or.reduce(corners, axis=1) != 0)
                & np.take(finite, primitives.vertices).all(axis=1))
    assert crossing[0]
    vertices, ids = primitives.vertices[crossing], primitives.primitive_id[crossing]
    carried = {k: v for k, v in shaded.varyings.items() if k in set(PROGRAM.interpolation) | {"gl_ClipDistance"}}
    shaded = replace(shaded, varyings=carried)
    with np.errstate(all="ignore"), denormal_mode("flush"):
        expected = clip_triangles(shaded, Primitives("triangles", vertices, ids), PROGRAM.interpolation,
                                  state.clip_distances, state.provoking_vertex, depth_clamp=state.depth_clamp)
        made = clip_crossing_triangles(shaded, vertices, ids, np.bitwise_or.reduce(corners[crossing], axis=1),
                                       PROGRAM.interpolation, planes, state.provoking_vertex)
    _same(expected, made, "clipped")
    compiled, out = _framebuffer(attributes, "triangles", state, instanced, "compiled")
    assert out.chain.names[0] == "clip + ndc + viewport + cull"
    assert np.array_equal(fb.color, compiled.color) and np.array_equal(fb.depth.view(np.uint32),
                                                                       compiled.depth.view(np.uint32))
    assert dict(trace.counts) == dict(out.counts)


def test_many_triangles_crossing_the_planes_merge_back_in_draw_order(rng):
    """A big draw where a part of the triangles crosses the near, far and side planes and a clip distance:
    the fused front end's record is the NumPy chain's, the crossing ones clipped by the compiled clipper."""
    n = 3000
    p = np.concatenate([rng.uniform(-1.6, 1.6, (n, 3)), rng.uniform(0.5, 2, (n, 1))], 1).astype(np.float32)
    p[::50, 3] = -1.0
    attributes = {"p": p, "a": rng.uniform(-2, 2, (n, 3)).astype(np.float32),
                  "d": rng.uniform(-0.2, 1, (n, 2)).astype(np.float32)}
    for state in (RenderState(cull="none", clip_distances=(1,)),
                  RenderState(cull="back", provoking_vertex="first", viewport=(-3, 2, 39, 19), depth_range=(0.9, 0.2))):
        fb, trace = _framebuffer(attributes, "triangles", state, {}, "numpy", trace=True)
        assert trace.clipped.clipper_made.any() and len(trace.clipped.primitive_id) > n // 3
        _fused_is_the_numpy_chain(trace)
        compiled, _ = _framebuffer(attributes, "triangles", state, {}, "compiled")
        assert np.array_equal(fb.color, compiled.color) and np.array_equal(fb.depth, compiled.depth)


def _fetched(indexing, *args, **kwargs):
    """fetch's record, or the message of the error it raises."""
    from pipeline.errors import InputError
    from pipeline.gl.stages.fetch import fetch

    try:
        return fetch(*args, indexing=indexing, **kwargs)
    except InputError as error:
        return str(error)


def test_fetch_reads_indices_the_numpy_way_and_refuses_the_same(rng, monkeypatch):
    """Every index type, its largest value and -1 among the indices or not, restart indices that meet them
    (or that no index can equal), base vertices, a multi-draw, an index out of range and the last in range.
    The twin reads every draw it accepts itself: it hands the NumPy stage only the draws it refuses, for the
    stage's words."""
    from pipeline.gl.compiled import fetch as compiled_stage
    from pipeline.gl.compiled.fetch import INDEXING
    from pipeline.gl.stages import fetch as numpy_stage

    handed = []
    monkeypatch.setattr(compiled_stage, "numpy_stage", SimpleNamespace(
        draw_elements=lambda *args: handed.append(args) or numpy_stage.draw_elements(*args)))
    attributes = {"p": rng.normal(size=(40, 4)).astype(np.float32)}
    outcomes = set()
    for dtype, top in itertools.product((np.uint8, np.uint16, np.uint32, np.int32, np.int64), (37, 39)):
        full = rng.integers(0, top + 1, 200).astype(dtype)
        full[::7] = np.iinfo(dtype).max if np.iinfo(dtype).min == 0 else -1
        for restart, base in itertools.product((None, 255, 65535, 2 ** 32 - 1, 5, -1, 70000), (0, 2, 3)):
            for indices in (full, full[(full >= 0) & (full < 40)]):      # and without the largest value or -1
                call = dict(first=[3, 0], count=[50, 120], base_vertex=[base, 0], restart_index=restart)
                handed.clear()
                a, b = (_fetched(indexing, attributes, indices, **call) for indexing in (None, INDEXING))
                assert bool(handed) == isinstance(a, str)
                if isinstance(a, str):
                    assert a == b
                else:
                    _same(a, b)
                outcomes.add(isinstance(a, str))
    assert outcomes == {True, False}
    handed.clear()
    only_restarts = np.full(9, RESTART, np.uint16)                     # a draw that keeps no vertex
    _same(*(_fetched(indexing, attributes, only_restarts, restart_index=RESTART) for indexing in (None, INDEXING)))
    assert not handed


def test_a_pieces_vertices_are_renumbered_as_np_unique_numbers_them_on_both_engines(rng):
    """np.unique's sorted vertices and inverse for the pieces' corners: a span used whole, one with holes, one
    vertex again and again, two far apart, and none."""
    from pipeline.gl.compiled.fetch import INDEXING
    from pipeline.gl.stages.fetch import NUMPY_INDEXING

    for corners in (rng.permutation(np.arange(5, 305).repeat(3)), rng.integers(1000, 3000, 600),
                    np.full(9, 7), np.array([100_000, 3, 99_999]), np.zeros(0, np.int64)):
        expected = np.unique(corners, return_inverse=True)
        for indexing in (NUMPY_INDEXING, INDEXING):
            used, rows = indexing.piece_vertices(corners.astype(np.int64))
            assert np.array_equal(used, expected[0]) and np.array_equal(rows, expected[1].reshape(-1))
            assert used.dtype == rows.dtype == np.int64


def test_the_line_clippers_fractions_are_the_numpy_ones_bit_for_bit(rng):
    """Lines crossing every plane and clip distances, ends at w <= 0, on a plane, huge, infinite and NaN."""
    from pipeline.gl.compiled import clip as compiled_stage
    from pipeline.gl.stages import clip as numpy_stage

    n = 20_000
    with np.errstate(over="ignore"):             # past float32's range: inf, on purpose
        pos = (rng.normal(size=(n, 2, 4)) * rng.choice([0.5, 2, 1e20, 3e38], size=(n, 2, 1))).astype(np.float32)
    pos[::11, 1] = pos[::11, 0]                                        # zero length
    pos[::13, 0, 0] = pos[::13, 0, 3]                                  # on a side plane
    pos[::97, 1, 2], pos[::89, 0, 1], pos[::83, 1, 3] = np.nan, np.inf, -np.inf
    distances = rng.normal(size=(n, 2, 3)).astype(np.float32)
    distances[::7, 0, 1] = np.inf
    for planes in (numpy_stage._planes(()), numpy_stage._planes((0, 2), depth_clamp=True)):
        with np.errstate(all="ignore"):
            ours = numpy_stage.line_fractions(pos, distances, planes)
            twin = compiled_stage.line_fractions(pos, distances, planes)
        (t_a, keep_a, outside_a), (t_b, keep_b, outside_b) = ours, twin
        assert np.array_equal(keep_a, keep_b) and np.array_equal(outside_a, outside_b)
        # The t of the lines kept, bit for bit (a dropped line's NaN t may differ in its sign bit: LLVM keeps
        # no NaN's sign, and NumPy's -x + w gives -NaN).
        assert t_a.dtype == t_b.dtype and np.array_equal(t_a[keep_a].view(np.uint32), t_b[keep_a].view(np.uint32))
        assert keep_a.any() and not keep_a.all()


def test_assembly_cuts_runs_the_numpy_way(rng):
    """Every mode and provoking vertex over many runs of every length (0, 1, 2, 3...), instanced or not, and
    over no vertex at all."""
    from pipeline.gl.compiled import assembly as compiled_stage
    from pipeline.gl.stages import assembly as numpy_stage
    from pipeline.gl.stages.records import ShadedVertices

    n = 3000
    lengths = rng.integers(0, 7, 700)
    runs = np.unique(np.r_[0, np.cumsum(lengths)[:-1]].clip(0, n - 1))
    records = [ShadedVertices(np.zeros((n, 4), np.float32), {}, rng.integers(0, n, n), runs=runs,
                              instance_id=instance_id) for instance_id in (None, np.repeat(np.arange(3, dtype=np.int32), n // 3))]
    records.append(ShadedVertices(np.zeros((0, 4), np.float32), {}, np.zeros(0, np.int64),
                                  runs=np.zeros(1, np.int64)))      # no vertex: fetch's one run at 0
    for shaded in records:
        for mode in MODES:
            for provoking in ("last", "first"):
                _same(numpy_stage.assemble(shaded, mode, provoking), compiled_stage.assemble(shaded, mode, provoking),
                      f"{mode} {provoking}")


def test_the_point_clippers_test_is_the_numpy_one(rng):
    """Vertices inside, on and outside every plane and clip distance, at w <= 0, huge and non-finite."""
    from pipeline.gl.compiled import clip as compiled_stage
    from pipeline.gl.stages import clip as numpy_stage

    n = 20_000
    with np.errstate(over="ignore"):             # past float32's range: inf, on purpose
        pos = (rng.normal(size=(n, 4)) * rng.choice([0.3, 1, 1e20, 3e38], size=(n, 1))).astype(np.float32)
    pos[::13, 0] = pos[::13, 3]                                        # on a side plane
    pos[::17, 3] = 0
    pos[::97, 2], pos[::89, 1] = np.nan, np.inf
    distances = rng.normal(size=(n, 3)).astype(np.float32)
    finite = np.isfinite(pos).all(axis=1)
    for planes in (numpy_stage._planes(()), numpy_stage._planes((0, 2), depth_clamp=True)):
        with np.errstate(all="ignore"):
            ours = numpy_stage.point_visibility(pos, distances, finite, planes)
            twin = compiled_stage.point_visibility(pos, distances, finite, planes)
        assert np.array_equal(ours, twin) and ours.any() and not ours.all()


def test_point_setup_squares_are_the_numpy_ones_bit_for_bit(rng):
    """Sizes of every kind (tiny, exact halves of a grid step, over the limit, 0, NaN, +-inf), centres on
    and off the grid and huge, any 1/w. (No NaN or infinite centre: clipping drops such points, and a NaN
    made from two NaNs may carry either one's sign bit, which LLVM does not keep.)"""
    from pipeline.gl.compiled import setup as compiled_stage
    from pipeline.gl.stages import setup as numpy_stage

    n = 20_000
    pos = (rng.uniform(-50, 50, (n, 3)) * rng.choice([1, 1e6, 1e30], size=(n, 1))).astype(np.float32)
    pos[::5, :2] = np.round(pos[::5, :2] * 512) / 512                   # exact halves of a grid step
    inv_w = rng.uniform(0.01, 3, n).astype(np.float32)
    size = rng.choice(np.array([0.1, 1.0, 2.5, 3.0 + 1 / 512, 7.75, 254.99, 300.0, 0.0, -1.0, np.nan, np.inf, -np.inf],
                               np.float32), n)
    with np.errstate(all="ignore"):
        ours = numpy_stage.point_geometry(pos, inv_w, size)
        twin = compiled_stage.point_geometry(pos, inv_w, size)
    for a, b in zip(ours, twin):
        assert a.shape == b.shape and a.dtype == b.dtype and np.array_equal(a.view(np.uint8), b.view(np.uint8))


def test_line_setup_parallelograms_are_the_numpy_ones_bit_for_bit(rng):
    """Lines along x, along y and diagonal (|dx| = |dy|), zero and tiny lengths, ends on pixel centres,
    edges and corners (the diamond tests' ties), in every direction, thin and wide."""
    from pipeline.gl.compiled import setup as compiled_stage
    from pipeline.gl.stages import setup as numpy_stage

    n = 20_000
    p1 = rng.uniform(-20, 60, (n, 3)).astype(np.float32)
    p2 = (p1 + rng.normal(size=(n, 3)) * rng.choice([0.01, 0.7, 5, 40], size=(n, 1))).astype(np.float32)
    p1[::3, :2] = np.round(p1[::3, :2] * 2) / 2                          # on centres, edges and corners
    p2[::5, :2] = np.round(p2[::5, :2] * 2) / 2
    p2[::7, 1] = p1[::7, 1]                                              # along x
    p2[::11, 0] = p1[::11, 0]                                            # along y
    p2[::13] = p1[::13] + np.float32(1.5) * rng.choice([-1, 1], size=(len(p1[::13]), 1))   # diagonal
    p2[::17] = p1[::17]                                                  # zero length
    for half_width in (128, 384):
        with np.errstate(all="ignore"):
            (quad_a, keep_a), (quad_b, keep_b) = (module.line_quads(p1, p2, half_width)
                                                  for module in (numpy_stage, compiled_stage))
        assert np.array_equal(quad_a, quad_b) and np.array_equal(keep_a, keep_b)
        assert keep_a.any() and not keep_a.all()


INSTANCED = {"divisors": {"per_instance": 1}}


def test_a_crossing_triangle_whose_plane_distance_overflows_is_dropped_on_both_engines(rng):
    """A finite vertex whose distance to a plane overflows float32 (x + w past 3.4e38) in a triangle crossing
    another plane: both clippers drop it (Mesa's clipper drops a polygon with a non-finite distance), among
    ordinary crossing triangles; the same records' counts and bits on both engines."""
    n = 60
    p = np.concatenate([rng.uniform(-1.5, 1.5, (3 * n, 3)), np.ones((3 * n, 1))], 1).astype(np.float32)
    p[:3] = [[3e38, 0, 0, 3e38], [-3, -0.5, 0, 1], [0, 0.5, 0, 1]]
    attributes = {"p": p, "a": rng.uniform(-4, 4, (3 * n, 3)).astype(np.float32),
                  "d": np.full((3 * n, 2), 0.5, np.float32), "per_instance": np.zeros(1, np.float32)}
    state = RenderState(cull="none")
    results = []
    for engine in ("numpy", "compiled"):
        fb, out = _framebuffer(attributes, "triangles", state, INSTANCED, engine)
        results.append((fb.color.copy(), fb.depth.copy(), dict(out.counts)))
    assert results[0][2] == results[1][2]
    assert np.array_equal(results[0][0], results[1][0]) and np.array_equal(results[0][1], results[1][1])
    fb, trace = _framebuffer(attributes, "triangles", state, INSTANCED, "numpy", trace=True)
    assert 0 not in trace.rasterised.primitive_id and 1 in trace.rasterised.primitive_id

"""Geometry shaders against llvmpipe: what they emit (transform feedback of the geometry stage: every
vertex of every output primitive, in GL's order, identical) and the pictures (colour, depth identical)
for each input primitive, each draw mode that makes it and each output primitive; max_vertices reached,
EndPrimitive in the middle, primitives dropped by emitting nothing, points made into quads, triangles
with flat normals, several invocations. The pictures on both engines (the geometry stage is the executor's on
both; the matrix of modes on the NumPy engine, one draw mode per input and output primitive on the compiled
one), what does not depend on the engine once."""

import numpy as np
import pytest

from pipeline import Framebuffer, Program, RenderState, draw, shader_path
from pipeline.errors import InputError
from pipeline.gl.program import UnwrittenInputWarning
from pipeline.glsl.frontend.compiler import ShaderCompileError
from pipeline.reference.draw import reference_draw
from pipeline.reference.shaders import run_geometry_stage

both_engines = pytest.mark.usefixtures("pipeline_engine")

VERTEX = """#version 330 core
in vec4 pos;
in vec3 col;
out vec3 vColor;
void main() { gl_Position = pos; vColor = col; }
"""

# One body per output primitive, run for each vertex i of the input primitive (n of them, centre their mean).
BODIES = {
    # each vertex and the centre as points of growing size
    "points": """
        gl_Position = gl_in[i].gl_Position; gColor = vColor[i]; gl_PointSize = 1.0 + float(i);
        gl_PrimitiveID = gl_PrimitiveIDIn * 16 + i; EmitVertex();
        if (i == n - 1) { gl_Position = centre; gColor = vec3(1.0); gl_PrimitiveID = 99; EmitVertex(); }""",
    # a spoke from the centre to each vertex, a strip of its own (EndPrimitive in the middle)
    "line_strip": """
        gl_Position = centre; gColor = vec3(0.5); gl_PrimitiveID = gl_PrimitiveIDIn * 16 + i; EmitVertex();
        gl_Position = gl_in[i].gl_Position + vec4(0.05, 0.1, 0.0, 0.0); gColor = vColor[i]; EmitVertex();
        EndPrimitive();""",
    # a small triangle at each vertex, then a quad of 4 (a strip's odd triangle) around the centre
    "triangle_strip": """
        vec4 p = gl_in[i].gl_Position;
        gl_Position = p; gColor = vColor[i]; gl_PrimitiveID = gl_PrimitiveIDIn * 16 + i; EmitVertex();
        gl_Position = p + vec4(0.3, 0.0, 0.1, 0.0); gColor = vColor[i].zxy; EmitVertex();
        gl_Position = p + vec4(0.0, 0.3, -0.2, 0.0); gColor = vColor[i].yzx; EmitVertex();
        EndPrimitive();
        if (i == n - 1) {
            for (int k = 0; k < 4; k++) {
                gl_Position = centre + vec4(k % 2 == 0 ? -0.2 : 0.2, k < 2 ? -0.2 : 0.2, 0.05 * float(k), 0.0);
                gColor = vec3(float(k) / 3.0, 0.2, 0.7); gl_PrimitiveID = 40 + k; EmitVertex();
            }
        }""",
}

GEOMETRY = """#version 330 core
layout({input}) in;
layout({output}, max_vertices = {most}) out;
in vec3 vColor[];
out vec3 gColor;
void main() {{
    int n = gl_in.length();
    vec4 centre = vec4(0.0);
    for (int i = 0; i < n; i++) centre += gl_in[i].gl_Position / float(n);
    for (int i = 0; i < n; i++) {{{body}
    }}
}}
"""

FRAGMENT = """#version 330 core
in vec3 gColor;
out vec4 color;
void main() { color = vec4(gColor, float(gl_PrimitiveID % 8) / 7.0); }
"""

MODES = {"points": ("points",), "lines": ("lines", "line_strip", "line_loop"),
         "triangles": ("triangles", "triangle_strip", "triangle_fan")}
CASES = [(given, mode, output) for given, modes in MODES.items() for mode in modes for output in BODIES]
# The draws of the matrix on each engine: every case on the NumPy one, each input's first mode on the compiled one.
ENGINE_CASES = [(*case, "numpy") for case in CASES] + [(*case, "compiled") for case in CASES
                                                       if case[1] == MODES[case[0]][0]]
SIZE = (40, 32)


def _program(given: str, output: str, geometry: str | None = None) -> Program:
    most = {"points": 4, "lines": 6, "triangles": 13}[given]
    return Program(VERTEX, geometry or GEOMETRY.format(input=given, output=output, most=most, body=BODIES[output]),
                   FRAGMENT)


def _attributes(rng: np.random.Generator, n: int = 6) -> dict[str, np.ndarray]:
    pos = np.c_[rng.uniform(-0.8, 0.6, (n, 2)), rng.uniform(-0.5, 0.5, n), np.ones(n)].astype(np.float32)
    return {"pos": pos, "col": rng.uniform(0, 1, (n, 3)).astype(np.float32)}


def _emitted(program: Program, attributes, mode: str, uniforms=None) -> dict[str, np.ndarray]:
    """Our geometry stage's output primitives, vertex by vertex, as transform feedback writes them."""
    trace = draw(Framebuffer(*SIZE), program, attributes, uniforms or {}, mode=mode, trace=True)
    rows = trace.emitted_primitives.vertices.reshape(-1)
    return {"gl_Position": trace.emitted.pos_clip[rows], **{k: v[rows] for k, v in trace.emitted.varyings.items()}}


def _assert_emits_as_llvmpipe(program: Program, attributes, mode: str, uniforms=None) -> int:
    theirs = run_geometry_stage(program.vertex, program.geometry, attributes, uniforms or {}, mode)
    ours = _emitted(program, attributes, mode, uniforms)
    assert ours.keys() == theirs.keys()
    for name in ours:
        assert np.array_equal(ours[name], theirs[name]), name
    return len(ours["gl_Position"])


def _assert_draws_as_llvmpipe(program: Program, attributes, mode: str, state: RenderState | None = None,
                              uniforms=None) -> np.ndarray:
    state = state or RenderState()
    fb = Framebuffer(*SIZE)
    fb.clear((0, 0, 0, 0))
    draw(fb, program, attributes, uniforms or {}, mode=mode, state=state)
    ref = reference_draw(SIZE, program, attributes, uniforms, mode=mode, state=state, clear_color=(0, 0, 0, 0))
    assert np.array_equal(fb.color, ref.color), f"{np.count_nonzero(np.any(fb.color != ref.color, -1))} pixels"
    assert np.array_equal(fb.depth, ref.depth)
    return fb.color


@pytest.mark.parametrize(("given", "mode", "output", "engine"), ENGINE_CASES)
def test_each_input_mode_and_output_primitive_emit_and_draw_as_llvmpipe(rng, monkeypatch, given, mode, output, engine):
    monkeypatch.setenv("PIPELINE_ENGINE", engine)
    program, attributes = _program(given, output), _attributes(rng)
    if engine == "numpy":
        assert _assert_emits_as_llvmpipe(program, attributes, mode) > 0
    color = _assert_draws_as_llvmpipe(program, attributes, mode, RenderState(program_point_size=True, cull="none"))
    assert np.count_nonzero(color[..., :3].any(-1)) > 4          # something drawn


@both_engines
def test_strips_keep_their_winding_under_culling(rng):
    attributes = _attributes(rng)
    for cull in ("back", "front"):
        _assert_draws_as_llvmpipe(_program("triangles", "triangle_strip"), attributes, "triangles",
                                  RenderState(cull=cull))


LIMITS = """#version 330 core
layout(triangles) in;
layout(triangle_strip, max_vertices = 5) out;
in vec3 vColor[];
out vec3 gColor;
void main() {
    if (gl_PrimitiveIDIn == 1) return;                        // this one emits nothing: dropped
    for (int k = 0; k < 9; k++) {                             // past max_vertices: the rest are not emitted
        gl_Position = gl_in[k % 3].gl_Position + vec4(0.0, 0.15 * float(k / 3), 0.0, 0.0);
        gColor = vColor[k % 3] * float(k + 1) / 9.0;
        gl_PrimitiveID = k;
        EmitVertex();
        if (k == gl_PrimitiveIDIn) EndPrimitive();            // a strip cut where the primitive says
    }
}
"""


@both_engines
def test_max_vertices_end_primitive_and_empty_invocations_as_llvmpipe(rng):
    program, attributes = Program(VERTEX, LIMITS, FRAGMENT), _attributes(rng, 12)
    trace = draw(Framebuffer(*SIZE), program, attributes, trace=True)
    assert trace.emitted.emitted.reshape(-1).tolist() == [5, 0, 5, 5]
    # Strips of 1 and 4 vertices (2 triangles), of 3 and 2 (1), of 4 and 1 (2): 5 triangles.
    assert _assert_emits_as_llvmpipe(program, attributes, "triangles") == 5 * 3
    _assert_draws_as_llvmpipe(program, attributes, "triangles", RenderState(cull="none"))


MATRICES = {"mM": np.eye(4, dtype=np.float32), "mV": np.eye(4, dtype=np.float32), "mP": np.eye(4, dtype=np.float32),
            "mN": np.eye(3, dtype=np.float32)}


@both_engines
def test_points_expanded_to_quads_as_llvmpipe(rng):
    program = Program(shader_path("mesh_gs.vert"), shader_path("billboard.geom"), shader_path("vertex_color.frag"))
    n = 7
    attributes = {"position": rng.uniform(-1, 1, (n, 3)).astype(np.float32),
                  "color": rng.uniform(0, 1, (n, 3)).astype(np.float32)}
    uniforms = {**MATRICES, "size": 0.3}
    assert _assert_emits_as_llvmpipe(program, attributes, "points", uniforms) == n * 2 * 3
    color = _assert_draws_as_llvmpipe(program, attributes, "points", uniforms=uniforms)
    assert np.count_nonzero(color[..., 3]) > 30


@both_engines
def test_flat_normals_from_a_passing_through_shader_as_llvmpipe(rng):
    program = Program(shader_path("mesh_gs.vert"), shader_path("flat_normals.geom"), shader_path("normals.frag"))
    n = 12
    attributes = {"position": rng.uniform(-0.9, 0.9, (n, 3)).astype(np.float32),
                  "normal": rng.normal(size=(n, 3)).astype(np.float32)}
    assert _assert_emits_as_llvmpipe(program, attributes, "triangles", MATRICES) == n
    color = _assert_draws_as_llvmpipe(program, attributes, "triangles", RenderState(cull="none"), MATRICES)
    # One normal, so one colour, per triangle: no more distinct colours than triangles.
    assert len(np.unique(color[color[..., 3] > 0].reshape(-1, 4), axis=0)) <= n // 3


INVOCATIONS = """#version 400 core
layout(triangles, invocations = 3) in;
layout(triangle_strip, max_vertices = 3) out;
in vec3 vColor[];
out vec3 gColor;
void main() {
    for (int i = 0; i < 3; i++) {
        gl_Position = gl_in[i].gl_Position + vec4(0.3 * float(gl_InvocationID) - 0.3, 0.0, 0.0, 0.0);
        gColor = vColor[i] * float(gl_InvocationID + 1) / 3.0;
        gl_PrimitiveID = gl_PrimitiveIDIn * 3 + gl_InvocationID;
        EmitVertex();
    }
}
"""


@both_engines
def test_invocations_as_llvmpipe(rng):
    program, attributes = Program(VERTEX, INVOCATIONS, FRAGMENT), _attributes(rng)
    assert _assert_emits_as_llvmpipe(program, attributes, "triangle_strip") == 4 * 3 * 3
    _assert_draws_as_llvmpipe(program, attributes, "triangle_strip", RenderState(cull="none"))


def test_a_draw_mode_that_does_not_make_the_input_primitive_is_refused():
    program = _program("triangles", "points")
    fb = Framebuffer(4, 4)
    with pytest.raises(InputError, match="GL_INVALID_OPERATION"):
        draw(fb, program, _attributes(np.random.default_rng(0)), mode="lines")


def test_max_vertices_over_llvmpipes_limit_is_refused():
    """GL_MAX_GEOMETRY_OUTPUT_VERTICES is 1024 in llvmpipe (glslang's default is 256: given llvmpipe's)."""
    source = GEOMETRY.format(input="points", output="points", most=1024, body=BODIES["points"])
    assert _program("points", "points", source).geometry.layout.max_vertices == 1024
    with pytest.raises(ShaderCompileError, match="max_vertices.*too large") as caught:
        _program("points", "points", source.replace("1024", "1025"))
    assert caught.value.line == 3


FLAT_FRAGMENT = FRAGMENT.replace("in vec3 gColor", "flat in vec3 gColor")


@both_engines
@pytest.mark.parametrize(("given", "mode", "output"), [("triangles", "triangle_strip", "triangle_strip"),
                                                       ("lines", "line_loop", "triangle_strip"),
                                                       ("points", "points", "line_strip")])
def test_provoking_vertex_first_with_flat_outputs_as_llvmpipe(rng, given, mode, output):
    """Flat outputs from each output primitive's first vertex (the depth under the first convention:
    tests/gl/test_drawing_commands.py's setup-order test)."""
    most = {"points": 4, "lines": 6, "triangles": 13}[given]
    source = GEOMETRY.format(input=given, output=output, most=most, body=BODIES[output])
    program = Program(VERTEX, source.replace("out vec3 gColor", "flat out vec3 gColor"), FLAT_FRAGMENT)
    _assert_draws_as_llvmpipe(program, _attributes(rng), mode, RenderState(cull="none", provoking_vertex="first"))


CLIPPING = """#version 330 core
layout(triangles) in;
layout(triangle_strip, max_vertices = 3) out;
in vec3 vColor[];
out vec3 gColor;
void main() {
    for (int i = 0; i < 3; i++) {
        gl_Position = gl_in[i].gl_Position * vec4(1.6, 1.6, 1.0, 1.0);        // partly outside: clipped
        gl_ClipDistance[0] = 0.2 + gl_Position.x - 0.5 * gl_Position.y;
        gColor = vColor[i];
        gl_PrimitiveID = gl_PrimitiveIDIn;
        EmitVertex();
    }
}
"""


@both_engines
def test_clip_distances_and_the_view_volume_clip_what_the_geometry_shader_emits_as_llvmpipe(rng):
    program = Program(VERTEX, CLIPPING, FRAGMENT)
    _assert_draws_as_llvmpipe(program, _attributes(rng, 12), "triangles", RenderState(cull="none", clip_distances=(0,)))


def test_a_primitive_id_the_geometry_shader_does_not_write_reads_0_with_a_warning_where_llvmpipe_draws_otherwise(rng):
    """GL leaves the fragment shader's gl_PrimitiveID undefined then; Mesa 22.3's llvmpipe draws another
    picture altogether (coverage and depth too), shown so that a Mesa that changes is seen."""
    with pytest.warns(UnwrittenInputWarning, match="gl_PrimitiveID"):
        program = Program(VERTEX, CLIPPING.replace("gl_PrimitiveID = gl_PrimitiveIDIn;", ""), FRAGMENT)
    attributes, state = _attributes(rng, 12), RenderState(cull="none")
    fb = Framebuffer(*SIZE)
    fb.clear((0, 0, 0, 0))
    draw(fb, program, attributes, state=state)
    assert np.count_nonzero(fb.color[..., :3].any(-1)) > 50 and not fb.color[..., 3].any()        # read as 0
    theirs = reference_draw(SIZE, program, attributes, state=state, clear_color=(0, 0, 0, 0))
    assert np.count_nonzero(np.any(theirs.color != fb.color, -1)) > 50


def test_a_big_draw_in_pieces_is_the_draw_run_whole(rng, monkeypatch):
    import pipeline.gl.draw as draw_module

    program, attributes = _program("triangles", "triangle_strip"), _attributes(rng, 30)
    whole = Framebuffer(*SIZE)
    draw(whole, program, attributes, mode="triangle_strip")
    monkeypatch.setattr(draw_module, "CHUNK_PRIMITIVES", 4)
    pieces = Framebuffer(*SIZE)
    counts = draw(pieces, program, attributes, mode="triangle_strip").counts
    assert np.array_equal(whole.color, pieces.color) and np.array_equal(whole.depth, pieces.depth)
    assert counts["emitted_vertices"] == 28 * 13


def test_the_debugger_steps_the_fragment_shader_with_the_geometry_shaders_primitive_id(rng):
    from pipeline.debug.steps import shader_trace
    from pipeline.gl.draw import DrawCall

    call = DrawCall(_program("triangles", "triangle_strip"), _attributes(rng), state=RenderState(cull="none"))
    fb = Framebuffer(*SIZE)
    trace = call.run(fb, trace=True)
    from pipeline.debug.steps import Stepper

    stepper = Stepper(trace)
    at = stepper.stages.index("vertex shader")
    assert stepper.stages[at:at + 5] == ["vertex shader", "assembly", "geometry shader", "geometry shader's primitives",
                                         "clip"]
    assert stepper.goto("geometry shader") and stepper.record is trace.emitted
    y, x = np.argwhere(fb.color[..., 3] > 0)[0]
    steps = shader_trace(call, trace, pixel=(int(x), int(y)))          # fb.color is indexed [window y, x]
    alpha = np.float32(steps.given_values["gl_PrimitiveID"] % 8) / np.float32(7)
    assert round(float(alpha) * 255) == fb.color[y, x, 3]


ADJACENT = """#version 330 core
layout({input}) in;
layout(triangle_strip, max_vertices = 12) out;
in vec3 vColor[];
out vec3 gColor;
void main() {{
    int n = gl_in.length();
    for (int i = 0; i < n; i++) {{          // a small triangle from each vertex towards the next
        vec4 p = gl_in[i].gl_Position, q = gl_in[(i + 1) % n].gl_Position;
        gl_Position = p; gColor = vColor[i]; gl_PrimitiveID = gl_PrimitiveIDIn * 8 + i; EmitVertex();
        gl_Position = mix(p, q, 0.4) + vec4(0.0, 0.1, 0.0, 0.0); gColor = vColor[i].yzx; EmitVertex();
        gl_Position = mix(p, q, 0.4) - vec4(0.0, 0.1, 0.0, 0.0); gColor = vColor[i].zxy; EmitVertex();
        EndPrimitive();
    }}
}}
"""


@both_engines
@pytest.mark.parametrize(("given", "mode", "count"), [("lines_adjacency", "lines_adjacency", 12),
                                                      ("lines_adjacency", "line_strip_adjacency", 9),
                                                      ("triangles_adjacency", "triangles_adjacency", 12),
                                                      ("triangles_adjacency", "triangle_strip_adjacency", 13)])
def test_adjacency_primitives_as_llvmpipe(rng, given, mode, count):
    program, attributes = Program(VERTEX, ADJACENT.format(input=given), FRAGMENT), _attributes(rng, count)
    assert _assert_emits_as_llvmpipe(program, attributes, mode) > 0
    _assert_draws_as_llvmpipe(program, attributes, mode, RenderState(cull="none"))


def test_an_adjacency_mode_without_a_geometry_shader_is_refused():
    program = Program(VERTEX, FRAGMENT.replace("gColor", "vColor"))
    with pytest.raises(InputError, match=r"'lines_adjacency' without a geometry shader .* give the Program a geometry shader$"):
        draw(Framebuffer(4, 4), program, _attributes(np.random.default_rng(0), 8), mode="lines_adjacency")


def test_the_stage_diff_compares_the_geometry_stage_and_passes(rng):
    from pipeline.reference.diff import diff_draw

    program = _program("triangles", "triangle_strip")
    report = diff_draw(SIZE, program, _attributes(rng), state=RenderState(cull="none"))
    names = [s.stage for s in report.stages]
    assert "geometry shader gl_Position" in names and "geometry shader gColor" in names
    assert report.passed, str(report)


CLIP_VERTEX = """#version 330 core
in vec4 pos;
in vec3 col;
out vec3 vColor;
void main() { gl_Position = pos; gl_ClipDistance[0] = 0.1 + pos.x - pos.y; vColor = col; }
"""

CLIP_PASSING = """#version 330 core
layout(triangles) in;
layout(triangle_strip, max_vertices = 3) out;
in vec3 vColor[];
out vec3 gColor;
void main() {
    for (int i = 0; i < 3; i++) {
        gl_Position = gl_in[i].gl_Position;
        gl_ClipDistance[0] = gl_in[i].gl_ClipDistance[0];      // the vertex shader's distance, read through gl_in
        gColor = vColor[i];
        gl_PrimitiveID = gl_PrimitiveIDIn;
        EmitVertex();
    }
}
"""


@both_engines
def test_clip_distances_of_the_vertex_shader_read_through_gl_in_clip_as_llvmpipe(rng):
    program = Program(CLIP_VERTEX, CLIP_PASSING, FRAGMENT)
    _assert_draws_as_llvmpipe(program, _attributes(rng, 12), "triangles", RenderState(cull="none", clip_distances=(0,)))


NOTHING_EMITTED = """#version 330 core
layout(triangles) in;
layout(triangle_strip, max_vertices = 3) out;
in vec3 vColor[];
out vec3 gColor;
void main() {
    if (gl_PrimitiveIDIn < 100) return;                   // every primitive of the draw: nothing emitted
    gl_Position = gl_in[0].gl_Position; gColor = vColor[0]; gl_PrimitiveID = gl_PrimitiveIDIn; EmitVertex();
}
"""


def test_a_draw_whose_geometry_shader_emits_nothing_draws_nothing_as_llvmpipe(rng):
    program = Program(VERTEX, NOTHING_EMITTED, FRAGMENT)
    assert not _assert_draws_as_llvmpipe(program, _attributes(rng, 6), "triangles").any()


def test_the_primitive_report_of_a_draw_with_a_geometry_shader_is_of_the_primitives_it_emitted(rng):
    """Primitive k of the report is the geometry shader's k-th output primitive: its corners as llvmpipe's
    transform feedback of the geometry stage has them, the input primitive and invocation that emitted it (GL
    runs a primitive's invocations in order), and its fragments, which add up to the draw's."""
    from pipeline.debug.steps import primitive

    program, attributes = Program(VERTEX, INVOCATIONS, FRAGMENT), _attributes(rng)
    trace = draw(Framebuffer(*SIZE), program, attributes, mode="triangle_strip", state=RenderState(cull="none"),
                 trace=True)
    theirs = run_geometry_stage(program.vertex, program.geometry, attributes, {}, "triangle_strip")["gl_Position"]
    reports = [primitive(trace, k) for k in range(len(theirs) // 3)]
    assert len(reports) == 12
    for k, report in enumerate(reports):
        assert np.array_equal(report.clip_space, theirs[3 * k:3 * k + 3])
        assert report.emitted_by == (k // 3, k % 3)
        assert report.vertex_ids == [3 * k, 3 * k + 1, 3 * k + 2]
    assert sum(r.fragments for r in reports) == trace.counts["fragments"] > 0
    assert "input primitive 2 (gl_PrimitiveIDIn), invocation 1 (gl_InvocationID)" in str(reports[7])
    with pytest.raises(InputError, match=r"^primitive 12 is not in this draw: the geometry shader emitted "
                                         r"primitives 0 to 11$"):
        primitive(trace, 12)


WHO_EMITTED = """#version 400 core
layout(triangles, invocations = 2) in;
layout(points, max_vertices = 3) out;
in vec3 vColor[];
out vec3 gColor;
flat out int gFrom;
flat out int gInvocation;
void main() {
    for (int k = 0; k < (gl_PrimitiveIDIn + 2 * gl_InvocationID) % 4; k++) {   // 0 to 3 vertices each
        gl_Position = gl_in[k].gl_Position; gColor = vColor[k];
        gFrom = gl_PrimitiveIDIn; gInvocation = gl_InvocationID; gl_PrimitiveID = gl_PrimitiveIDIn;
        EmitVertex();
    }
}
"""


def test_the_trace_says_which_primitive_and_invocation_emitted_each_vertex_as_llvmpipe(rng):
    """trace.emitted.primitive and .invocation, row by row, against what llvmpipe's transform feedback says the
    shader itself saw (gl_PrimitiveIDIn, gl_InvocationID) when it emitted the vertex; invocations emit 0 to 3."""
    program, attributes = Program(VERTEX, WHO_EMITTED, FRAGMENT), _attributes(rng, 12)
    theirs = run_geometry_stage(program.vertex, program.geometry, attributes, {}, "triangles")
    emitted = draw(Framebuffer(*SIZE), program, attributes, mode="triangles", trace=True).emitted
    assert np.array_equal(emitted.primitive, theirs["gFrom"].reshape(-1))
    assert np.array_equal(emitted.invocation, theirs["gInvocation"].reshape(-1))
    assert emitted.emitted.tolist() == [[p % 4, (p + 2) % 4] for p in range(4)]


@pytest.mark.parametrize(("given", "mode", "output"), [("triangles", "triangles", "line_strip"), ("points", "points", "points"),
                                                       ("lines", "lines", "triangle_strip")])
def test_a_traced_draw_on_the_compiled_engine_keeps_the_numpy_engines_records(rng, given, mode, output):
    """The compiled twins of the traced chain after a geometry shader (its vertices mapped to the window as
    llvmpipe's draw_pt_post_vs.c maps them): the window positions and the picture of the NumPy stages, bit for bit."""
    program, attributes = _program(given, output), _attributes(rng)
    state = RenderState(program_point_size=True, cull="none")
    frames = []
    for engine in ("numpy", "compiled"):
        fb = Framebuffer(*SIZE)
        trace = draw(fb, program, attributes, mode=mode, state=state, trace=True, engine=engine)
        frames.append((trace.window.pos_window.view(np.uint32), fb.color.copy(), fb.depth.view(np.uint32).copy()))
    for ours, twin in zip(*frames):
        assert np.array_equal(ours, twin)
    assert frames[0][1].any()

"""GL 3.3's drawing commands against llvmpipe: instancing (gl_InstanceID, divisors, base instance), base
vertex, primitive restart, multi-draw and the provoking vertex, each drawn by both and compared by colour
(the flat varyings carry gl_VertexID and gl_InstanceID into it), coverage (gl_PrimitiveID per pixel) and,
for the vertex stage, transform feedback."""

import numpy as np
import pytest

from pipeline.errors import InputError
from pipeline.gl.draw import DrawCall
from pipeline.gl.framebuffer import Framebuffer
from pipeline.gl.program import Program
from pipeline.gl.stages.fetch import fetch
from pipeline.gl.stages.vertex import shade_vertices
from pipeline.gl.state import RenderState
from pipeline.reference.draw import reference_coverage, reference_draw, reference_frame
from pipeline.reference.shaders import run_vertex_shader

pytestmark = pytest.mark.usefixtures("pipeline_engine")   # every test on both engines

VS = """#version 330 core
in vec2 pos;
in vec2 offset;
in vec3 tint;
out vec3 v_tint;
flat out int v_vertex;
flat out int v_instance;
void main() {
    gl_Position = vec4(pos * 0.3 + offset, float(gl_VertexID) * 0.01, 1.0);
    v_tint = tint;
    v_vertex = gl_VertexID;
    v_instance = gl_InstanceID;
}
"""
FS = """#version 330 core
in vec3 v_tint;
flat in int v_vertex;
flat in int v_instance;
out vec4 c;
void main() { c = vec4(v_tint, float(v_vertex % 16) / 16.0 + float(v_instance % 4) / 64.0); }
"""
W, H = 48, 40
STATE = RenderState(depth_test=None, cull="none")


@pytest.fixture(scope="module")
def program():
    return Program(VS, FS)


def grid(rng, n=12):
    """``n`` vertices scattered over the view, some beyond it (to be clipped), and their tints."""
    pos = rng.uniform(-1.6, 1.6, (n, 2)).astype(np.float32)
    return {"pos": pos, "tint": rng.uniform(0, 1, (n, 3)).astype(np.float32)}


def ours(call: DrawCall):
    fb = Framebuffer(W, H)
    fb.clear((0, 0, 0, 0))
    trace = call.run(fb, trace=True)
    ids = np.full((H, W), -1, np.int64)
    counts = np.zeros((H, W), np.int64)
    gl_ids = trace.primitives.gl_primitive_id
    for cov in trace.coverage:
        np.add.at(counts, (cov.y, cov.x), 1)
        prim = trace.rasterised.primitive_id[cov.triangle]
        ids[cov.y, cov.x] = prim if gl_ids is None else gl_ids[prim]
    return fb.color, ids, counts, trace


def compare(call: DrawCall):
    """Colour and coverage of ``call``, ours and llvmpipe's; returns our trace."""
    color, ids, counts, trace = ours(call)
    ref = reference_frame((W, H), [call], clear_color=(0, 0, 0, 0))
    cov = reference_coverage((W, H), call.program, call.attributes, call.uniforms, call.indices, call.mode, call.state,
                             call.first, call.count, instances=call.instances, base_instance=call.base_instance,
                             base_vertex=call.base_vertex, divisors=call.divisors, current=call.current)
    assert counts.sum() > 0
    np.testing.assert_array_equal(counts, cov.count)
    np.testing.assert_array_equal(ids, cov.primitive)
    np.testing.assert_array_equal(color, ref.color)
    return trace


MODES = ["points", "lines", "line_strip", "line_loop", "triangles", "triangle_strip", "triangle_fan"]


@pytest.mark.parametrize("mode", MODES)
def test_instanced_draws_with_divisors_and_base_instance(program, rng, mode):
    attributes = grid(rng, 7)
    offsets = rng.uniform(-0.6, 0.6, (8, 2)).astype(np.float32)
    tints = rng.uniform(0, 1, (8, 3)).astype(np.float32)
    indexed = mode in ("triangles", "lines", "line_loop")      # glDrawElementsInstancedBaseVertex
    call = DrawCall(program, {"pos": attributes["pos"], "offset": offsets, "tint": tints}, mode=mode,
                    state=replace_state(point_size=3.0, line_width=2.0),
                    indices=rng.integers(0, 6, 12).astype(np.uint16) if indexed else None,
                    base_vertex=1 if indexed else 0, instances=5, base_instance=1, divisors={"offset": 1, "tint": 2})
    trace = compare(call)
    assert set(trace.vertices.instance_id.tolist()) == set(range(5))


def replace_state(**kw):
    from dataclasses import replace

    return replace(STATE, **kw)


def test_instanced_vertex_outputs_by_transform_feedback(program, rng):
    attributes = grid(rng, 9)
    attributes["offset"] = rng.uniform(-1, 1, (3, 2)).astype(np.float32)
    vertices = fetch(attributes, inputs=program.vertex.interface.inputs, instances=6, divisors={"offset": 2})
    shaded = shade_vertices(vertices, program.vertex, {})
    gl = run_vertex_shader(program.vertex, attributes, {}, instances=6, divisors={"offset": 2})
    np.testing.assert_array_equal(shaded.pos_clip, gl["gl_Position"])
    for name in ("v_tint", "v_vertex", "v_instance"):
        np.testing.assert_array_equal(shaded.varyings[name], gl[name])
    np.testing.assert_array_equal(gl["v_instance"], np.repeat(np.arange(6), 9))


@pytest.mark.parametrize("mode", ["triangle_strip", "triangle_fan", "line_strip", "line_loop", "points"])
@pytest.mark.parametrize("restart", ["fixed_uint8", "fixed_uint16", "fixed_uint32", "index"])
def test_primitive_restart(program, rng, mode, restart):
    attributes = grid(rng, 10)
    dtype = {"fixed_uint8": np.uint8, "fixed_uint16": np.uint16}.get(restart, np.uint32)
    indices = rng.integers(0, 10, 24).astype(dtype)
    cut = np.iinfo(dtype).max if restart.startswith("fixed") else 3
    indices[[0, 5, 6, 13, 23]] = cut                      # a restart first, two in a row, one last
    state = replace_state(point_size=2.0, primitive_restart_fixed_index=restart.startswith("fixed"),
                          primitive_restart=None if restart.startswith("fixed") else 3)
    compare(DrawCall(program, attributes, indices=indices, mode=mode, state=state, instances=2,
                     divisors={}, current={"offset": (0.1, -0.1)}))


def test_restart_runs_and_primitive_ids_continue_across_them(program):
    pos = np.zeros((6, 2), np.float32)
    vertices = fetch({"pos": pos}, np.array([0, 1, 2, 9, 3, 4, 5, 9, 9], np.uint32), restart_index=9)
    np.testing.assert_array_equal(vertices.runs, [0, 3])
    np.testing.assert_array_equal(vertices.elements, [0, 1, 2, 3, 4, 5])


@pytest.mark.parametrize("mode", ["triangles", "triangle_strip", "line_strip", "points"])
def test_base_vertex_and_multi_draw(program, rng, mode):
    attributes = grid(rng, 16)
    indices = rng.integers(0, 8, 30).astype(np.uint32)
    state = replace_state(point_size=2.0)
    extra = {"current": {"offset": (0.05, 0.0)}}
    compare(DrawCall(program, attributes, indices=indices, mode=mode, state=state, base_vertex=5, **extra))
    compare(DrawCall(program, attributes, indices=indices, mode=mode, state=state, first=[0, 9, 20],
                     count=[7, 9, 10], base_vertex=[0, 8, 3], **extra))
    compare(DrawCall(program, attributes, mode=mode, state=state, first=[0, 4, 10], count=[5, 6, 6], **extra))


@pytest.mark.parametrize("mode", MODES)
def test_provoking_vertex_first_and_last(program, rng, mode):
    attributes = grid(rng, 11)
    attributes["pos"] *= 2.5                # some vertices beyond the view: clipped triangles keep the convention
    images = []
    for provoking in ("first", "last"):
        state = replace_state(provoking_vertex=provoking, point_size=2.0, line_width=3.0)
        trace = compare(DrawCall(program, attributes, mode=mode, state=state, current={"offset": (0.0, 0.0)}))
        images.append(trace)
    if mode != "points":                     # the flat gl_VertexID tells the two conventions apart
        first, last = (np.concatenate([s.color for s in t.shaded_fragments]) for t in images)
        assert not np.array_equal(first, last)


def test_drawing_command_errors_name_the_value(program):
    attributes = {"pos": np.zeros((4, 2), np.float32), "offset": np.zeros((2, 2), np.float32)}
    fb = Framebuffer(4, 4)
    cases = [
        (dict(instances=0), r"instances must be at least 1, got 0"),
        (dict(instances=3, divisors={"offset": 1}), r"attribute 'offset' \(divisor 1\) has 2 rows; 3 instances"),
        (dict(divisors={"offst": 1}), r"divisor of 'offst': no attribute array of that name"),
        (dict(divisors={"offset": -1}), r"divisor of 'offset' \(glVertexAttribDivisor\) must be at least 0, got -1"),
        (dict(base_vertex=2), r"base_vertex is added to indices"),
        (dict(first=[0, 1], count=[2]), r"one entry per draw"),
        (dict(indices=np.array([0, 1, 3], np.uint32), base_vertex=1, divisors={"offset": 1}),
         r"index 3 \+ base_vertex 1 at position 2 is out of range for 4 vertices"),
    ]
    for kw, message in cases:
        kw.setdefault("divisors", {"offset": 1})
        with pytest.raises(InputError, match=message):
            DrawCall(program, attributes, **kw).run(fb)
    with pytest.raises(InputError, match=r"provoking_vertex must be one of last, first, got 'middle'"):
        RenderState(provoking_vertex="middle")
    with pytest.raises(InputError, match=r"primitive_restart must be None or an index in \[0, 4294967295\]"):
        RenderState(primitive_restart=-1)


def test_the_debugger_follows_one_instance_of_a_vertex(program, rng):
    from pipeline.debug import steps

    attributes = grid(rng, 6)
    attributes["offset"] = np.array([[0.0, 0.0], [0.5, 0.0], [0.0, 0.5]], np.float32)
    call = DrawCall(program, attributes, mode="triangles", state=STATE, instances=3, divisors={"offset": 1})
    _, _, _, trace = ours(call)
    report = steps.vertex(trace, 4, instance=2)
    assert str(report).splitlines()[0] == "vertex 4 of instance 2"
    gl = run_vertex_shader(program.vertex, attributes, {}, instances=3, divisors={"offset": 1})
    np.testing.assert_array_equal(dict(report.spaces)["clip space (gl_Position)"], gl["gl_Position"][2 * 6 + 4])
    assert report.varyings["v_instance"] == 2
    vs_run = steps.shader_trace(call, trace, vertex=4, instance=2)
    assert vs_run is not None
    prim = steps.primitive(trace, 3)        # the second instance's second triangle
    assert (prim.instance, prim.gl_primitive_id) == (1, 1)
    with pytest.raises(InputError, match=r"instance 3 is not in this draw, which has instances 0 to 2"):
        steps.vertex(trace, 4, instance=3)


@pytest.mark.parametrize("mode", ["triangles", "triangle_strip", "triangle_fan"])
@pytest.mark.parametrize("polygon", ["line", "point"])
def test_polygon_mode_draws_edges_or_corners_after_clipping_and_culling(program, rng, mode, polygon):
    attributes = grid(rng, 12)
    attributes["pos"] *= 2.5                # clipped triangles: their pieces along the view's planes are no edges
    for provoking, cull, width in (("last", "none", 1.0), ("first", "back", 3.0)):
        state = replace_state(polygon_mode=polygon, provoking_vertex=provoking, cull=cull, line_width=width,
                              point_size=width)
        trace = compare(DrawCall(program, attributes, mode=mode, state=state, current={"offset": (0.0, 0.0)}))
        assert trace.chain.names[3:6] == ["cull", "polygon mode", f"{polygon} setup"]


CLIP_VS = """#version 330 core
in vec2 pos;
flat out int v_vertex;
void main() {
    gl_Position = vec4(pos, 0.0, 1.0);
    gl_ClipDistance[0] = pos.x + 0.3 * pos.y;
    v_vertex = gl_VertexID;
}
"""
FACING_FS = """#version 330 core
flat in int v_vertex;
out vec4 c;
void main() { c = vec4(gl_FrontFacing ? 1.0 : 0.25, float(v_vertex % 8) / 8.0, 0.5, 1.0); }
"""


@pytest.mark.parametrize("polygon", ["line", "point"])
def test_polygon_mode_keeps_the_facing_and_draws_edges_along_user_clip_planes(rng, polygon):
    program = Program(CLIP_VS, FACING_FS)
    attributes = {"pos": rng.uniform(-1.3, 1.3, (30, 2)).astype(np.float32)}
    state = replace_state(polygon_mode=polygon, clip_distances=(0,), point_size=2.0, line_width=2.0)
    trace = compare(DrawCall(program, attributes, mode="triangles", state=state))
    assert trace.rasterised.front_facing.any() and not trace.rasterised.front_facing.all()


def test_the_stepper_walks_a_polygon_mode_draw(program, rng):
    from pipeline.debug import steps

    call = DrawCall(program, grid(rng, 6), state=replace_state(polygon_mode="line"), current={"offset": (0.0, 0.0)})
    _, _, _, trace = ours(call)
    stepper = steps.Stepper(trace)
    assert ["cull", "polygon mode", "line setup"] == [s for s in stepper.stages if s in
                                                      ("cull", "polygon mode", "line setup")]
    stepper.goto("polygon mode")
    assert stepper.record.pos_window.shape == (3 * len(trace.culled.primitive_id), 2, 3)


def test_a_matrix_per_instance(rng):
    vs = """#version 330 core
in vec2 pos;
in mat4 model;
in vec3 tint;
out vec3 v_tint;
flat out int v_vertex;
flat out int v_instance;
void main() {
    gl_Position = model * vec4(pos * 0.3, 0.0, 1.0);
    v_tint = tint;
    v_vertex = gl_VertexID;
    v_instance = gl_InstanceID;
}
"""
    attributes = grid(rng, 6)
    model = np.tile(np.eye(4, dtype=np.float32), (4, 1, 1))      # m[row, col]: a shear and a move each
    model[:, 0, 3], model[:, 1, 3], model[:, 0, 1] = [-0.5, 0.5, -0.5, 0.5], [-0.5, -0.5, 0.5, 0.5], 0.3
    attributes["model"] = model
    compare(DrawCall(Program(vs, FS), attributes, state=STATE, instances=4, divisors={"model": 1}))


@pytest.mark.parametrize("provoking", ["last", "first"])
def test_assembly_of_many_runs_is_each_run_assembled_alone(rng, provoking):
    from pipeline.gl.stages.assembly import assemble
    from pipeline.gl.stages.records import ShadedVertices

    e = rng.integers(0, 50, 200)
    runs = np.unique(np.r_[0, rng.integers(1, 200, 30)])
    pos = np.zeros((50, 4), np.float32)
    for mode in MODES:
        whole = assemble(ShadedVertices(pos, {}, e, runs=runs), mode, provoking).vertices
        alone = [assemble(ShadedVertices(pos, {}, part), mode, provoking).vertices
                 for part in np.split(e, runs[1:])]
        np.testing.assert_array_equal(whole, np.concatenate(alone))


COLOR_VS = "#version 330 core\nin vec4 pos;\nin vec4 col;\nout vec4 v;\nvoid main() { gl_Position = pos; v = col; }"
COLOR_FS = "#version 330 core\nin vec4 v;\nout vec4 c;\nvoid main() { c = v; }"


@pytest.mark.parametrize("polygon", ["line", "point"])
@pytest.mark.parametrize("func", ["less", "greater"])
def test_a_triangles_edges_or_corners_depth_test_each_other_where_they_share_pixels(rng, polygon, func):
    """One triangle of polygon mode line or point is three lines or points of one primitive, which meet on
    its corner pixels: the later fails the depth test there against the earlier, as in llvmpipe (the draw
    took one primitive's fragments as one layer of distinct pixels, so both passed and the last won)."""
    program = Program(COLOR_VS, COLOR_FS)
    clear_depth = 1.0 if func == "less" else 0.0
    state = RenderState(depth_test=func, cull="none", polygon_mode=polygon, point_size=3.0)
    for _ in range(6):
        pos = np.concatenate([rng.uniform(-0.9, 0.9, (3, 2)), rng.uniform(-0.5, 0.5, (3, 1)), np.ones((3, 1))],
                             axis=1).astype(np.float32)
        attributes = {"pos": pos, "col": rng.uniform(0, 1, (3, 4)).astype(np.float32)}
        fb = Framebuffer(32, 24)
        fb.clear((0, 0, 0, 1), clear_depth)
        DrawCall(program, attributes, state=state).run(fb)
        ref = reference_draw((32, 24), program, attributes, state=state, clear_color=(0, 0, 0, 1),
                             clear_depth=clear_depth)
        assert np.abs(fb.color.astype(int) - ref.color).max() <= 1
        assert np.array_equal(fb.depth, ref.depth)


SETUP_VS = """#version 330 core
in vec4 pos;
in vec3 col;
out vec3 v;
flat out vec3 f;
void main() { gl_Position = pos; v = col; f = col.zxy; }
"""
SETUP_GS = """#version 330 core
layout(triangles) in;
layout(triangle_strip, max_vertices = 3) out;
in vec3 v[];
flat in vec3 f[];
out vec3 gv;
flat out vec3 gf;
void main() { for (int i = 0; i < 3; i++) { gl_Position = gl_in[i].gl_Position; gv = v[i]; gf = f[i]; EmitVertex(); } }
"""
SETUP_FS = """#version 330 core
in vec3 {v};
flat in vec3 {f};
out vec4 c;
void main() {{ c = vec4({v} * 0.5 + {f} * 0.5, 1.0); }}
"""


@pytest.mark.parametrize("offset", [None, (1.5, 2.0)], ids=["plain", "polygon_offset"])
@pytest.mark.parametrize("geometry", [False, True], ids=["vertex", "geometry"])
def test_the_provoking_vertex_orders_triangle_setup_as_llvmpipe(rng, geometry, offset):
    """llvmpipe turns a triangle wound counter-clockwise over before setting up its planes, as (v1, v0, v2), or
    under the first provoking-vertex convention as (v0, v2, v1) (lp_setup_tri.c): the order rounds the depth
    planes (and the polygon offset's slope) differently, so depth is compared to the bit, both windings, both
    conventions, with a geometry shader passing the triangles through too (679 of 3072 depths differed with the
    first convention before, 361 after a geometry shader)."""
    program = Program(SETUP_VS, SETUP_GS, SETUP_FS.format(v="gv", f="gf")) if geometry else \
        Program(SETUP_VS, SETUP_FS.format(v="v", f="f"))
    n, size = 40, (64, 48)
    pos = np.c_[rng.uniform(-1, 1, (3 * n, 2)), rng.uniform(-0.9, 0.9, 3 * n), rng.uniform(0.5, 2, 3 * n)]
    pos[:, :3] *= pos[:, 3:]
    attributes = {"pos": pos.astype(np.float32), "col": rng.uniform(0, 1, (3 * n, 3)).astype(np.float32)}
    for provoking in ("last", "first"):
        state = RenderState(cull="none", depth_test="always", provoking_vertex=provoking, polygon_offset=offset)
        fb = Framebuffer(*size)
        fb.clear((0, 0, 0, 0))
        DrawCall(program, attributes, state=state).run(fb)
        ref = reference_draw(size, program, attributes, None, state=state, clear_color=(0, 0, 0, 0))
        assert np.array_equal(fb.depth.view(np.uint32), ref.depth.view(np.uint32)), provoking
        assert np.array_equal(fb.color, ref.color), provoking
        assert (fb.depth != 1).mean() > 0.5

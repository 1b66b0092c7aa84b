"""The per-fragment state of GL 3.3 core against llvmpipe: scissor, stencil, depth formats, polygon offset,
depth clamp, constant blend factors, src_alpha_saturate and logic ops.

Every draw is made by us and by llvmpipe into the same formats, and compared:
colour (RGBA8) identical, depth identical (the stored integers of the unsigned
normalised formats, the floats of the float ones), stencil identical.
"""

from dataclasses import replace

import numpy as np
import pytest

import pipeline.gl.stages.per_fragment
from pipeline.debug.steps import pixel
from pipeline.errors import InputError, InputTypeError
from pipeline.gl import compiled
from pipeline.gl.chain import build_chain
from pipeline.gl.draw import DrawCall, draw
from pipeline.gl.framebuffer import DEPTH_FORMATS, Framebuffer, to_unorm8
from pipeline.gl.program import Program
from pipeline.gl.state import BLEND_FACTORS, LOGIC_OPS, STENCIL_FUNCS, STENCIL_OPS, Blend, RenderState, Stencil
from pipeline.reference.draw import reference_frame

pytestmark = pytest.mark.usefixtures("pipeline_engine")

W, H = 40, 30
CLEAR = (0.1, 0.2, 0.3, 0.4)
VS = "in vec4 pos;\nin vec4 col;\nout vec4 v_col;\nvoid main() { gl_Position = pos; v_col = col; }"
FS = "in vec4 v_col;\nout vec4 c;\nvoid main() { c = v_col; }"
# Discards, so the depth and stencil tests run after the shader (no early z).
DISCARD_FS = "in vec4 v_col;\nout vec4 c;\nvoid main() { if (v_col.g > 0.8) discard; c = v_col; }"


@pytest.fixture(scope="module")
def programs():
    return {"early": Program(VS, FS), "late": Program(VS, DISCARD_FS)}


def layers(rng, n=8, z_range=0.9, w_range=(1.0, 1.0)):
    """Overlapping big triangles, both windings, some flat at tied depths, some sloped."""
    xy = rng.uniform(-1.3, 1.3, (3 * n, 2))
    z = np.repeat(rng.choice([-0.5, 0.0, 0.25], n), 3)[:, None]
    z = z + np.where(rng.random((3 * n, 1)) < 0.5, 0.0, rng.uniform(-z_range, z_range, (3 * n, 1)))
    w = rng.uniform(*w_range, (3 * n, 1))
    pos = np.concatenate([xy * w, z * w, w], axis=1).astype(np.float32)
    return {"pos": pos, "col": rng.uniform(0, 1, (3 * n, 4)).astype(np.float32)}


def both(calls, depth_format="depth24_stencil8", clear_stencil=0, clear_depth=0.75):
    """Our framebuffer and llvmpipe's images after the same draw calls."""
    fb = Framebuffer(W, H, depth=depth_format)
    fb.clear(CLEAR, clear_depth, stencil=clear_stencil)
    for call in calls:
        call.run(fb)
    ref = reference_frame((W, H), calls, CLEAR, clear_depth, depth_format=depth_format, clear_stencil=clear_stencil)
    return fb, ref


def assert_identical(fb, ref):
    assert np.array_equal(fb.color, ref.color), f"{np.count_nonzero(np.any(fb.color != ref.color, -1))} pixels differ"
    bits = fb.depth_unorm_bits
    if bits:
        theirs = np.rint(ref.depth.astype(np.float64) * ((1 << bits) - 1)).astype(np.uint32)
        assert np.array_equal(fb.depth_bits(), theirs), np.abs(fb.depth_bits().astype(np.int64) - theirs).max()
    else:
        assert np.array_equal(fb.depth, ref.depth), np.abs(fb.depth - ref.depth).max()
    if fb.stencil is not None:
        assert np.array_equal(fb.stencil, ref.stencil), f"{np.count_nonzero(fb.stencil != ref.stencil)} stencil values"


SCISSORS = [(5, 3, 20, 12), (-4, -6, 15, 40), (0, 0, 0, 10), (30, 20, 30, 30)]


@pytest.mark.parametrize("box", SCISSORS)
@pytest.mark.parametrize("mode", ["triangles", "lines", "points"])
def test_scissor_matches_llvmpipe(box, mode, programs, rng):
    state = RenderState(cull="none", scissor=box, point_size=5.0, line_width=3.0)
    fb, ref = both([DrawCall(programs["early"], layers(rng), mode=mode, state=state)], "depth32f")
    assert_identical(fb, ref)
    x, y, w, h = box
    outside = np.ones((H, W), bool)
    outside[max(y, 0):max(y + h, 0), max(x, 0):max(x + w, 0)] = False
    assert np.all(fb.color[outside] == to_unorm8(np.array(CLEAR)))          # nothing drawn outside the box


def _stencil_case(rng, op_index):
    """Front and back stencil state that puts the op at ``op_index`` (and its neighbours) in every slot."""
    ops = STENCIL_OPS
    pick = [ops[(op_index + k) % len(ops)] for k in range(6)]
    front = Stencil(STENCIL_FUNCS[op_index], int(rng.integers(0, 256)), int(rng.choice([0xFF, 0x0F, 0x3C])),
                    pick[0], pick[1], pick[2], int(rng.choice([0xFF, 0xF3, 0x5B])))
    back = Stencil(STENCIL_FUNCS[-1 - op_index], int(rng.integers(-3, 300)), 0xFFFFFFFF,
                   pick[3], pick[4], pick[5], 0xFFFF)
    return front, back


@pytest.mark.parametrize("op_index", range(len(STENCIL_OPS)), ids=lambda i: f"{STENCIL_OPS[i]}-{STENCIL_FUNCS[i]}")
@pytest.mark.parametrize("tests", ["early", "late"])
def test_stencil_test_and_operations_match_llvmpipe(op_index, tests, programs, rng):
    """Every op in every slot and every function, front and back faces apart, masks, values that wrap
    (cleared to 254 or 1, then eight layers deep), with the depth test on and off."""
    front, back = _stencil_case(rng, op_index)
    calls = [DrawCall(programs[tests], layers(rng),
                      state=RenderState(depth_test=depth, cull="none", stencil=front, stencil_back=back))
             for depth in ("lequal", None)]
    cleared = 254 if op_index % 2 else 1
    fb, ref = both(calls, clear_stencil=cleared)
    assert_identical(fb, ref)
    assert np.any(fb.stencil != cleared)


@pytest.mark.parametrize("func", STENCIL_FUNCS)
def test_stencil_functions_against_a_written_stencil_buffer(func, programs, rng):
    """A first draw replaces the stencil with each triangle's own reference; a second tests against it."""
    write = [DrawCall(programs["early"], layers(rng, n=1),
                      state=RenderState(depth_test=None, cull="none", stencil=Stencil("always", ref, dppass="replace")))
             for ref in (3, 7, 12)]
    test = DrawCall(programs["early"], layers(rng),
                    state=RenderState(depth_test="always", cull="none", stencil=Stencil(func, 7, 0x0E, "zero")))
    fb, ref = both([*write, test], "depth32f_stencil8")
    assert_identical(fb, ref)


@pytest.mark.parametrize("face", ["front", "back"])
@pytest.mark.parametrize("ref, clear", [(0, 0), (-5, 0), (255, 255), (300, 255)])
def test_each_faces_stencil_ref_is_clamped_to_the_buffers_range(face, ref, clear, programs, rng):
    """glStencilFuncSeparate's ref is clamped to [0, 255] (GL 4.6, 17.3.3) for the face it is given to: "equal"
    with a ref at or past either end passes on a stencil buffer cleared to that end (and inverts it there), the
    other face failing "never"; against llvmpipe."""
    tested, other = Stencil("equal", ref, dppass="invert"), Stencil("never")
    state = RenderState(depth_test=None, cull="none", stencil=tested if face == "front" else other,
                        stencil_back=tested if face == "back" else other)
    fb, ref_fb = both([DrawCall(programs["early"], layers(rng), state=state)], clear_stencil=clear)
    assert_identical(fb, ref_fb)
    assert (fb.stencil == 255 - clear).any()


@pytest.mark.parametrize("depth_format", list(DEPTH_FORMATS))
@pytest.mark.parametrize("func", ["lequal", "greater", "equal"])
def test_depth_formats_are_stored_and_compared_as_llvmpipe_does(depth_format, func, programs, rng):
    attributes = layers(rng, w_range=(0.5, 2.0))
    fb, ref = both([DrawCall(programs["early"], attributes, state=RenderState(depth_test=func, cull="none"))],
                   depth_format, clear_depth=0.3 if func == "greater" else 0.75)
    assert_identical(fb, ref)


def test_the_stencil_test_passes_without_a_stencil_buffer(programs, rng):
    state = RenderState(cull="none", stencil=Stencil("never"))
    fb, ref = both([DrawCall(programs["early"], layers(rng), state=state)], "depth24")
    assert_identical(fb, ref)
    assert len(np.unique(fb.color.reshape(-1, 4), axis=0)) > 4


OFFSETS = [(0.0, 1.0), (0.0, -3.0), (1.0, 0.0), (2.5, 4.0), (-1.0, -1.0)]


@pytest.mark.parametrize("depth_format", ["depth16", "depth24", "depth32f"])
@pytest.mark.parametrize("offset", OFFSETS)
def test_polygon_offset_matches_llvmpipe(depth_format, offset, programs, rng):
    state = RenderState(depth_test="always", cull="none", polygon_offset=offset)
    fb, ref = both([DrawCall(programs["early"], layers(rng), state=state)], depth_format)
    assert_identical(fb, ref)


def test_polygon_offset_moves_a_coplanar_decal_in_front(programs, rng):
    """The use it is for: a second, coplanar triangle passes GL_LESS only when pulled forward."""
    tri = {"pos": np.array([[-1, -1, 0.3, 1], [3, -1, 0.1, 1], [-1, 3, 0.5, 1]], np.float32),
           "col": np.ones((3, 4), np.float32)}
    for offset, expect in ((None, 0), ((-1.0, -1.0), W * H)):
        fb = Framebuffer(W, H, depth="depth24")
        fb.clear((0, 0, 0, 1))
        draw(fb, programs["early"], tri, state=RenderState(cull="none"))
        fb.color[...] = 0
        draw(fb, programs["early"], tri, state=RenderState(cull="none", polygon_offset=offset))
        assert np.count_nonzero(fb.color[..., 0]) == expect


@pytest.mark.parametrize("depth_format", ["depth16", "depth32f"])
def test_polygon_offset_of_a_single_triangle_matches_llvmpipe(depth_format, programs):
    """A draw of one sloped triangle, inside the view volume (so not cut into several), is offset as a draw of
    many (its depth against llvmpipe's)."""
    one = {"pos": np.array([[-0.8, -0.7, -0.4, 1], [0.9, -0.5, 0.3, 1], [0.1, 0.8, 0.6, 1]], np.float32),
           "col": np.ones((3, 4), np.float32)}
    state = RenderState(depth_test="always", cull="none", polygon_offset=(2.5, 4.0))
    fb, ref = both([DrawCall(programs["early"], one, state=state)], depth_format)
    assert_identical(fb, ref)
    plain, _ = both([DrawCall(programs["early"], one, state=replace(state, polygon_offset=None))], depth_format)
    assert np.count_nonzero(fb.depth != plain.depth) > 100


def test_depth_test_off_on_a_float_depth_buffer_draws_everything_and_writes_no_depth(programs, rng):
    """GL_DEPTH_TEST disabled: every fragment passes, in draw order, and the depth buffer keeps its clear value,
    on a float depth buffer without stencil as on the others (against llvmpipe); the pixel history of a pixel
    that the most triangles cover shows each fragment passing and ends on llvmpipe's colour."""
    attributes = layers(rng)
    state = RenderState(depth_test=None, cull="none")
    fb, ref = both([DrawCall(programs["early"], attributes, state=state)], "depth32f")
    assert_identical(fb, ref)
    assert (fb.depth == np.float32(0.75)).all() and len(np.unique(fb.color.reshape(-1, 4), axis=0)) > 4
    traced = Framebuffer(W, H, depth="depth32f")
    traced.clear(CLEAR, 0.75)
    trace = draw(traced, programs["early"], attributes, state=state, trace=True)
    covered = np.zeros((H, W), int)
    for f in trace.fragments:
        np.add.at(covered, (f.y, f.x), 1)
    y, x = (int(v) for v in np.argwhere(covered == covered.max())[0])
    history = pixel(trace, x, y)
    assert len(history.fragments) >= 2 and all(f.depth_passed and f.depth_before == 0.75 for f in history.fragments)
    assert np.array_equal(history.final, ref.color[y, x])


def test_polygon_mode_draws_mesas_edges_and_corners_of_triangles_given_without_edge_flags():
    """The unfilled stage on triangles that carry no edge flags (made outside a draw's clipper): every edge,
    as Mesa's draw_pipe_unfilled.c orders them, (v2, v0), (v0, v1), (v1, v2); or the corners v0, v1, v2;
    each keeping its triangle's face, flat varyings and primitive id; with flags, only the flagged edges (edge k
    from vertex k to k + 1), in the same order."""
    from pipeline.gl.stages.records import WindowPrimitives
    from pipeline.gl.stages.unfilled import unfilled

    pos = np.arange(2 * 3 * 3, dtype=np.float32).reshape(2, 3, 3)
    tris = WindowPrimitives(pos, np.ones((2, 3), np.float32), np.array([True, False]),
                            {"v": pos[..., :1] * 10}, {"f": np.array([5.0, 6.0], np.float32)}, np.array([3, 8]))
    lines = unfilled(tris, "line")
    corners = [(2, 0), (0, 1), (1, 2)]
    assert np.array_equal(lines.pos_window, np.array([pos[t, list(c)] for t in (0, 1) for c in corners]))
    assert np.array_equal(lines.varyings["v"][:, :, 0], lines.pos_window[..., 0] * 10)
    assert lines.primitive_id.tolist() == [3] * 3 + [8] * 3 and lines.front_facing.tolist() == [True] * 3 + [False] * 3
    assert lines.provoking["f"].tolist() == [5.0] * 3 + [6.0] * 3
    points = unfilled(tris, "point")
    assert np.array_equal(points.pos_window, pos.reshape(6, 1, 3)) and points.primitive_id.tolist() == [3] * 3 + [8] * 3
    flagged = unfilled(WindowPrimitives(pos, tris.inv_w, tris.front_facing, {}, {}, tris.primitive_id,
                                        edges=np.array([[True, False, True], [False, False, True]])), "line")
    assert np.array_equal(flagged.pos_window, np.array([pos[0, [2, 0]], pos[0, [0, 1]], pos[1, [2, 0]]]))


@pytest.mark.parametrize("polygon_mode", ["line", "point"])
def test_polygon_offset_fill_leaves_polygon_mode_lines_and_points_alone(polygon_mode, programs, rng):
    """GL_POLYGON_OFFSET_FILL offsets filled triangles only (GL 4.6, 14.6.5): drawn as their edges or corners
    (glPolygonMode), the triangles draw as llvmpipe draws them, which is as they draw with no offset."""
    attributes = layers(rng)
    state = RenderState(depth_test="lequal", cull="none", polygon_mode=polygon_mode, point_size=3.0,
                        polygon_offset=(2.5, 4.0))
    assert "polygon offset" not in build_chain("triangles", state, programs["early"]).names
    fb, ref = both([DrawCall(programs["early"], attributes, state=state)], "depth24")
    assert_identical(fb, ref)
    plain, _ = both([DrawCall(programs["early"], attributes, state=replace(state, polygon_offset=None))], "depth24")
    assert np.array_equal(fb.depth_bits(), plain.depth_bits()) and np.array_equal(fb.color, plain.color)


@pytest.mark.parametrize("depth_format", ["depth16", "depth24", "depth32f"])
@pytest.mark.parametrize("polygon_mode", ["line", "point"])
def test_polygon_offset_line_and_point_match_llvmpipe(depth_format, polygon_mode, programs, rng):
    """GL_POLYGON_OFFSET_LINE and _POINT: the offset of each triangle moves the z of the lines or points polygon
    mode draws of it (Mesa's draw module offsets the triangle's vertices, clamped to [0, 1]); identical to
    llvmpipe's depth for three offsets, one of them large enough to clamp."""
    for offset in ((2.5, 4.0), (-1.0, -300.0), (0.0, 3e6)):
        state = RenderState(depth_test="always", cull="none", polygon_mode=polygon_mode, point_size=3.0,
                            line_width=2.0, polygon_offset=offset, polygon_offset_modes=("fill", polygon_mode))
        attributes = layers(rng)
        fb, ref = both([DrawCall(programs["early"], attributes, state=state)], depth_format)
        assert_identical(fb, ref)
        plain = Framebuffer(W, H, depth=depth_format)
        plain.clear(CLEAR, 0.75)
        DrawCall(programs["early"], attributes, state=replace(state, polygon_offset_modes=("fill",))).run(plain)
        moved = (fb.depth != plain.depth) & (plain.depth != np.float32(0.75))
        assert moved.mean() > 0.05                   # the offset moved them
    assert "polygon offset" in build_chain("triangles", state, programs["early"]).names


def test_polygon_mode_keeps_the_edges_of_a_sliver_that_snaps_flat(programs):
    """A nearly flat triangle, clipped at the top: the fan's second triangle is a sliver whose area on the
    1/256-pixel grid is zero, but Mesa's draw module culls by the float determinant and keeps it, so its edge
    is drawn (over the first one's: two fragments per pixel)."""
    pos = np.array([[-0.4132242, 0.19947894, -0.04177807, 1], [-0.5178847, 0.4478153, -0.4837833, 1],
                    [-0.8549174, 1.2482358, 0.764836, 1]], np.float32)
    call = DrawCall(programs["early"], {"pos": pos, "col": np.array([[1, 0, 0, 1], [0, 1, 0, 1], [0, 0, 1, 1]],
                                                                    np.float32)},
                    state=RenderState(depth_test="always", cull="none", polygon_mode="line"))
    fb, ref = both([call], "depth24")
    assert_identical(fb, ref)
    assert len(call.run(Framebuffer(W, H), trace=True).culled.primitive_id) == 2


@pytest.mark.parametrize("polygon_mode", ["line", "point"])
def test_polygon_mode_lines_and_points_take_the_stencil_face_llvmpipe_gives_them(polygon_mode, programs, rng):
    """Polygon mode's lines and points of back-facing triangles take the back stencil state where the fragment
    shader reads gl_FrontFacing, the front's where it does not (as llvmpipe's line and point setup): the back
    state's sfail writes 3 only in the first case. The pixel history replays the same faces."""
    facing = Program(VS, "out vec4 c;\nvoid main() { c = gl_FrontFacing ? vec4(1, 0, 0, 1) : vec4(0, 1, 0, 1); }")
    state = RenderState(depth_test=None, cull="none", polygon_mode=polygon_mode, point_size=3.0,
                        stencil=Stencil("always", 7, dppass="replace"), stencil_back=Stencil("never", 3, sfail="replace"))
    attributes = layers(rng)
    for program, back_state in ((programs["early"], False), (facing, True)):
        fb, ref = both([DrawCall(program, attributes, state=state)])
        assert_identical(fb, ref)
        assert (3 in fb.stencil) == back_state and 7 in fb.stencil
        traced = Framebuffer(W, H, depth="depth24_stencil8")
        traced.clear(CLEAR, 0.75, stencil=0)
        trace = draw(traced, program, attributes, state=state, trace=True)
        for value in (3, 7) if back_state else (7,):
            y, x = (int(v) for v in np.argwhere(fb.stencil == value)[0])
            history = pixel(trace, x, y)
            assert history.stencil_final == value and history.fragments[-1].front_facing == (value == 7)


SHIFTED_VS = ("in vec4 pos;\nin vec4 col;\nin vec2 shift;\nout vec4 v_col;\n"
              "void main() { gl_Position = pos + vec4(shift * pos.w, 0.0, 0.0); v_col = col; }")


def test_stencil_and_scissor_over_instanced_and_multi_draws(rng):
    """The per-fragment operations over the drawing commands, as llvmpipe: an instanced draw's instances
    run the stencil ops on both faces in draw order, and a multi-draw with a base vertex keeps to the
    scissor box and tests what the instances left."""
    program = Program(SHIFTED_VS, FS)
    attributes = layers(rng, n=6)
    shifts = rng.uniform(-0.4, 0.4, (3, 2)).astype(np.float32)
    counting = RenderState(depth_test="lequal", cull="none", stencil=Stencil("always", 0, dpfail="invert", dppass="incr"),
                           stencil_back=Stencil("notequal", 2, dppass="decr_wrap"))
    testing = RenderState(depth_test=None, cull="none", scissor=(3, 2, 30, 22), stencil=Stencil("lequal", 1, 0x3))
    calls = [DrawCall(program, {**attributes, "shift": shifts}, state=counting, instances=3, divisors={"shift": 1}),
             DrawCall(program, attributes, indices=np.arange(18, dtype=np.uint32), state=testing,
                      first=[0, 9], count=[6, 9], base_vertex=[0, -3], current={"shift": (0.1, -0.1)})]
    fb, ref = both(calls)
    assert_identical(fb, ref)
    assert len(np.unique(fb.stencil)) > 2


@pytest.mark.parametrize("clamp", [False, True])
@pytest.mark.parametrize("depth_format", ["depth24", "depth32f"])
def test_depth_clamp_matches_llvmpipe(clamp, depth_format, programs, rng):
    """Triangles through the near and far planes: clipped there, or (clamped) kept with depth clamped."""
    attributes = layers(rng, z_range=2.5, w_range=(0.5, 2.0))
    fb, ref = both([DrawCall(programs["early"], attributes,
                             state=RenderState(depth_test="lequal", cull="none", depth_clamp=clamp))], depth_format)
    assert_identical(fb, ref)


CONSTANT_BLENDS = [Blend("constant_color", "one_minus_constant_color", "constant_alpha", "one_minus_constant_alpha"),
                   Blend("src_alpha_saturate", "one", "src_alpha_saturate", "zero"),
                   Blend("one_minus_constant_alpha", "src_alpha_saturate", "one", "constant_color", "subtract")]


@pytest.mark.parametrize("b", CONSTANT_BLENDS, ids=lambda b: f"{b.src_rgb}-{b.dst_rgb}")
def test_constant_and_saturate_blend_factors_match_llvmpipe(b, programs, rng):
    state = RenderState(depth_test=None, cull="none", blend=b, blend_color=(0.2, 0.7, 1.33, 0.6))
    fb, ref = both([DrawCall(programs["early"], layers(rng), state=state)], "depth32f")
    assert_identical(fb, ref)


@pytest.mark.parametrize("op", LOGIC_OPS)
def test_logic_ops_match_llvmpipe(op, programs, rng):
    """Each of glLogicOp's sixteen, with blending also on (the logic op wins) and a colour mask."""
    state = RenderState(depth_test="lequal", cull="none", logic_op=op, blend=Blend(), color_mask=(True, True, False, True))
    fb, ref = both([DrawCall(programs["early"], layers(rng), state=state)], "depth32f")
    assert_identical(fb, ref)


def test_every_state_value_is_drawn_by_some_test():
    """A value of the per-fragment state that no test above draws fails here."""
    drawn_ops = {op for i in range(len(STENCIL_OPS)) for op in STENCIL_OPS[i:] + STENCIL_OPS[:i]}
    factors = {f for b in CONSTANT_BLENDS for f in (b.src_rgb, b.dst_rgb, b.src_alpha, b.dst_alpha)}
    assert drawn_ops == set(STENCIL_OPS) and set(STENCIL_FUNCS) <= {STENCIL_FUNCS[i] for i in range(8)}
    new_factors = set(BLEND_FACTORS) - {"zero", "one", "src_color", "one_minus_src_color", "dst_color",
                                        "one_minus_dst_color", "src_alpha", "one_minus_src_alpha", "dst_alpha",
                                        "one_minus_dst_alpha"}
    assert new_factors <= factors
    assert set(DEPTH_FORMATS) == {"depth16", "depth24", "depth32f", "depth24_stencil8", "depth32f_stencil8"}


def test_clear_keeps_to_the_scissor_box_and_the_stencil_bits():
    fb = Framebuffer(8, 6, depth="depth24_stencil8")
    fb.clear((1, 0, 0, 1), 0.5, stencil=0x1F3)
    fb.clear((0, 1, 0, 1), 0.25, stencil=9, scissor=(2, 1, 3, 10))
    inside = np.zeros((6, 8), bool)
    inside[1:6, 2:5] = True
    assert np.all(fb.stencil[inside] == 9) and np.all(fb.stencil[~inside] == 0xF3)
    assert np.all(fb.color[inside] == [0, 255, 0, 255]) and np.all(fb.color[~inside] == [255, 0, 0, 255])
    assert np.all(fb.depth_bits()[inside] == round(0.25 * (2**24 - 1)))
    assert np.all(fb.depth_bits()[~inside] == round(0.5 * (2**24 - 1)))


def test_the_compiled_engine_leaves_out_what_it_lacks(programs):
    """State the compiled twins lack picks the NumPy stages, with the reason; state that is off costs nothing:
    the chain is the one without it."""
    if not compiled.available():
        pytest.skip("Numba is not installed")
    program = programs["early"]
    plain = build_chain("triangles", RenderState(), program, "compiled")
    assert plain.engine == "compiled" and "polygon offset" not in plain.names
    for state, depth_format, reason in (
            (RenderState(stencil=Stencil()), "depth32f", "stencil test: not compiled"),
            (RenderState(), "depth24_stencil8", "depth24_stencil8 depth buffer: not compiled"),
            (RenderState(logic_op="xor"), "depth32f", "logic op: not compiled"),
            (RenderState(blend=Blend("constant_color")), "depth32f", "constant or saturate blend factor: not compiled")):
        chain = build_chain("triangles", state, program, "compiled", depth_format=depth_format)
        assert (chain.engine, chain.engine_reason) == ("numpy", reason)
    for state in (RenderState(scissor=(0, 0, 4, 4)), RenderState(depth_clamp=True),
                  RenderState(polygon_offset=(1.0, 1.0))):
        assert build_chain("triangles", state, program, "compiled").engine == "compiled"
    assert "polygon offset" in build_chain("triangles", RenderState(polygon_offset=(1.0, 1.0)), program).names


def test_pixel_history_shows_the_stencil_test(programs, rng):
    fb = Framebuffer(W, H, depth="depth24_stencil8")
    fb.clear(CLEAR, 0.75, stencil=5)
    state = RenderState(depth_test="lequal", cull="none",
                        stencil=Stencil("gequal", 6, 0xFF, "decr", "invert", "incr"), stencil_back=Stencil(dppass="zero"))
    trace = draw(fb, programs["early"], layers(rng), state=state, trace=True)
    deepest = max(((x, y) for y in range(H) for x in range(W)),
                  key=lambda p: sum(int(np.count_nonzero((f.x == p[0]) & (f.y == p[1]))) for f in trace.fragments))
    history = pixel(trace, *deepest)
    assert len(history.fragments) >= 3
    assert history.stencil_final == fb.stencil[deepest[1], deepest[0]]
    assert history.fragments[0].stencil_before == 5
    assert all(a.stencil_after == b.stencil_before for a, b in zip(history.fragments, history.fragments[1:]))
    assert np.array_equal(history.final, fb.color[deepest[1], deepest[0]])
    assert "stencil (front)" in str(history) or "stencil (back)" in str(history)


def test_bad_per_fragment_state_is_refused_by_name():
    for kwargs, message in (
            ({"scissor": (0, 0, -1, 4)}, r"scissor width and height must be >= 0"),
            ({"scissor": (0, 0, 4)}, r"scissor must be None or \(x, y, width, height\)"),
            ({"stencil_back": Stencil()}, r"stencil_back needs stencil"),
            ({"polygon_offset": (1.0, float("nan"))}, r"polygon_offset must be None or \(factor, units\)"),
            ({"polygon_offset": (1.0, 1.0), "polygon_offset_modes": ("line", "line")},
             r"polygon_offset_modes must be distinct polygon modes of fill, line, point"),
            ({"polygon_offset_modes": ("point",)}, r"polygon_offset_modes \('point',\) needs polygon_offset"),
            ({"depth_clamp": 1}, r"depth_clamp must be True or False"),
            ({"blend_color": (1, 2, 3)}, r"blend_color must be 4 finite numbers"),
            ({"logic_op": "nxor"}, r"logic_op must be None or one of clear, and"),
            ({"framebuffer_srgb": "yes"}, r"framebuffer_srgb must be True or False")):
        with pytest.raises((InputError, InputTypeError), match=message):
            RenderState(**kwargs)
    with pytest.raises(InputTypeError, match=r"stencil must be None or a Stencil"):
        RenderState(stencil="always")
    for kwargs, message in (({"func": "lesser"}, r"stencil func must be one of never"),
                            ({"sfail": "increment"}, r"stencil sfail must be one of keep, zero, replace"),
                            ({"ref": 1.5}, r"stencil ref must be a whole number"),
                            ({"write_mask": -1}, r"stencil write_mask must be a whole number in \[0, 0xFFFFFFFF\]")):
        with pytest.raises(InputError, match=message):
            Stencil(**kwargs)
    with pytest.raises(InputError, match=r"framebuffer depth must be one of depth16, depth24"):
        Framebuffer(4, 4, depth="depth24_stencil")
    with pytest.raises(InputTypeError, match=r"clear stencil must be an integer, got 0.5"):
        Framebuffer(4, 4).clear(stencil=0.5)


def test_per_fragment_module_names_each_stencil_op():
    """The ops the stage implements are the state's list (no name is silently a no-op)."""
    s = np.arange(256, dtype=np.int32)
    results = {op: pipeline.gl.stages.per_fragment._stencil_op(op, s, np.full(256, 7, np.int32)) for op in STENCIL_OPS}
    assert len({r.tobytes() for r in results.values()}) == len(STENCIL_OPS)
    assert all(r.min() >= 0 and r.max() <= 255 for r in results.values())

"""draw() against llvmpipe: depth functions, blending, masks, culling, interpolation, built-ins, bad input."""

import os

import numpy as np
import pytest

import pipeline.gl.draw
import pipeline.gl.stages.per_fragment
from pipeline import camera
from pipeline import transforms as tf
from pipeline.gl import compiled
from pipeline.gl.draw import draw
from pipeline.gl.framebuffer import Framebuffer
from pipeline.gl.program import Program
from pipeline.gl.state import Blend, RenderState
from pipeline.reference.diff import diff_draw
from pipeline.reference.draw import reference_draw

pytestmark = pytest.mark.usefixtures("pipeline_engine")   # every test on both engines

W, H = 64, 48
PACKAGE = os.path.dirname(pipeline.__file__)
COLOR_VS = ("in vec4 pos;\nin vec4 col;\nout vec4 v_col;\n"
            "void main() { gl_Position = pos; v_col = col; }")
COLOR_FS = "in vec4 v_col;\nout vec4 c;\nvoid main() { c = v_col; }"


def layers(rng, n=8):
    """Overlapping screen-filling triangles at random depths, some exactly equal (ties)."""
    xy = rng.uniform(-1.3, 1.3, (3 * n, 2))
    z = np.repeat(rng.choice([-0.5, 0.0, 0.25, 0.5], n), 3)[:, None]   # flat triangles, tied depths
    z = z + np.where(rng.random((3 * n, 1)) < 0.5, 0.0, rng.uniform(-0.3, 0.3, (3 * n, 1)))
    pos = np.concatenate([xy, z, np.ones((3 * n, 1))], axis=1).astype(np.float32)
    col = rng.uniform(0, 1, (3 * n, 4)).astype(np.float32)
    return {"pos": pos, "col": col}


def ours(program, attributes, state, clear=(0.1, 0.2, 0.3, 0.4), depth=0.75, **kw):
    fb = Framebuffer(W, H)
    fb.clear(clear, depth)
    draw(fb, program, attributes, state=state, **kw)
    return fb


@pytest.mark.parametrize("func", ["never", "less", "equal", "lequal", "greater", "notequal", "gequal", "always"])
@pytest.mark.parametrize("write", [True, False])
def test_depth_functions_and_mask_match_llvmpipe(func, write, rng):
    program = Program(COLOR_VS, COLOR_FS)
    attributes = layers(rng)
    state = RenderState(depth_test=func, depth_write=write, cull="none")
    fb = ours(program, attributes, state)
    ref = reference_draw((W, H), program, attributes, state=state, clear_color=(0.1, 0.2, 0.3, 0.4), clear_depth=0.75)
    assert np.abs(fb.color.astype(int) - ref.color).max() <= 1
    assert np.abs(fb.depth - ref.depth).max() <= 2.0 ** -22


BLENDS = [Blend(), Blend("one", "one", "one", "one"), Blend("dst_color", "zero", "one", "zero"),
          Blend("one_minus_dst_alpha", "src_color", "dst_alpha", "one_minus_src_color"),
          Blend("one", "one", "one", "one", "subtract", "reverse_subtract"),
          Blend("one", "one", "one", "one", "min", "max")]


@pytest.mark.parametrize("blend", BLENDS, ids=lambda b: f"{b.src_rgb}-{b.dst_rgb}-{b.equation_rgb}-{b.equation_alpha}")
@pytest.mark.parametrize("depth_test", [None, "lequal"])
def test_blending_matches_llvmpipe(blend, depth_test, rng):
    program = Program(COLOR_VS, COLOR_FS)
    attributes = layers(rng)
    state = RenderState(depth_test=depth_test, cull="none", blend=blend)
    fb = ours(program, attributes, state)
    ref = reference_draw((W, H), program, attributes, state=state, clear_color=(0.1, 0.2, 0.3, 0.4), clear_depth=0.75)
    assert np.abs(fb.color.astype(int) - ref.color).max() <= 1


def test_color_mask_and_viewport_and_depth_range(rng):
    program = Program(COLOR_VS, COLOR_FS)
    attributes = layers(rng)
    state = RenderState(depth_test="less", cull="none", color_mask=(True, False, True, False),
                        viewport=(5, 3, 40, 30), depth_range=(0.2, 0.9))
    fb = ours(program, attributes, state)
    ref = reference_draw((W, H), program, attributes, state=state, clear_color=(0.1, 0.2, 0.3, 0.4), clear_depth=0.75)
    assert np.abs(fb.color.astype(int) - ref.color).max() <= 1
    assert np.abs(fb.depth - ref.depth).max() <= 2.0 ** -22
    assert np.all(fb.color[..., 1] == round(0.2 * 255)) and np.all(fb.color[..., 3] == round(0.4 * 255))


@pytest.mark.parametrize("cull", ["none", "back", "front", "both"])
@pytest.mark.parametrize("front_face", ["ccw", "cw"])
def test_culling_matches_llvmpipe(cull, front_face, rng):
    program = Program(COLOR_VS, COLOR_FS)
    attributes = layers(rng, 12)
    state = RenderState(depth_test=None, cull=cull, front_face=front_face)
    report = diff_draw((W, H), program, attributes, state=state)
    assert report.stage("coverage").differing == 0
    assert report.stage("colour").differing == 0


def test_facing_and_primitive_id_reach_the_fragment_shader(rng):
    fs = ("out vec4 c;\nvoid main() {\n"
          "    c = vec4(gl_FrontFacing ? 1.0 : 0.0, float(gl_PrimitiveID % 7) / 7.0, gl_FragCoord.z, 1.0);\n}")
    program = Program("in vec4 pos;\nvoid main() { gl_Position = pos; }", fs)
    attributes = {"pos": layers(rng, 10)["pos"]}
    state = RenderState(depth_test="less", cull="none")
    report = diff_draw((W, H), program, attributes, state=state)
    assert report.stage("colour").differing == 0, str(report)


@pytest.mark.parametrize("reads_z", [True, False], ids=["frag-coord", "no-depth-read"])
def test_window_z_is_interpolated_when_read_and_only_then(monkeypatch, rng, reads_z):
    """Without a depth test a draw interpolates window z only for a shader that reads gl_FragCoord (in
    many chunks, so in the worker threads): the image is llvmpipe's either way."""
    monkeypatch.setattr(pipeline.gl.draw, "CHUNK_FRAGMENTS", 500)
    made = []
    interpolate = pipeline.gl.draw.interpolate
    monkeypatch.setattr(pipeline.gl.draw, "interpolate", lambda *a: made.append(a[3]) or interpolate(*a))
    if compiled.available():                  # the compiled engine's draws fused by bands: its kernel's need_z
        from pipeline.gl.compiled import bands
        fragments = bands.band_fragments
        monkeypatch.setattr(bands, "band_fragments", lambda *a: made.append(a[8]) or fragments(*a))
    z = "gl_FragCoord.z" if reads_z else "0.5"
    program = Program(COLOR_VS, f"in vec4 v_col;\nout vec4 c;\nvoid main() {{ c = vec4(v_col.rg, {z}, 1.0); }}")
    attributes = layers(rng, 12)
    state = RenderState(depth_test=None, cull="none")
    fb = ours(program, attributes, state)
    assert len(made) > 4 and set(made) == {reads_z}
    ref = reference_draw((W, H), program, attributes, state=state, clear_color=(0.1, 0.2, 0.3, 0.4), clear_depth=0.75)
    assert np.array_equal(fb.color, ref.color)


def test_flat_and_noperspective_interpolation_match_llvmpipe(rng):
    vs = ("in vec4 pos;\nin vec3 a;\nflat out vec3 f;\nnoperspective out vec3 l;\nout vec3 s;\n"
          "void main() { gl_Position = pos; f = a; l = a; s = a; }")
    fs = "flat in vec3 f;\nnoperspective in vec3 l;\nin vec3 s;\nout vec4 c;\nvoid main() { c = vec4(f + l - s, 1.0); }"
    program = Program(vs, fs)
    n = 10
    w = rng.uniform(0.5, 3.0, (3 * n, 1))
    xy = rng.uniform(-1, 1, (3 * n, 2))
    pos = np.concatenate([xy * w, rng.uniform(-0.5, 0.5, (3 * n, 1)) * w, w], 1).astype(np.float32)
    attributes = {"pos": pos, "a": rng.uniform(0, 1, (3 * n, 3)).astype(np.float32)}
    report = diff_draw((W, H), program, attributes, state=RenderState(depth_test="less", cull="none"))
    assert report.stage("coverage").differing == 0
    # Interpolation follows llvmpipe's float32 setup and evaluation order, so every
    # varying and every depth value is llvmpipe's to the bit.
    for name in ("f", "l", "s", "depth"):
        stage = report.stage(name if name == "depth" else f"interpolated {name}")
        assert stage.compared > 100
        assert stage.differing == 0 and stage.max_error == 0, str(stage)


def test_clipped_interpolation_matches_llvmpipe_to_the_bit(rng):
    """Triangles crossing every plane: the clipper's new vertices and their varyings are llvmpipe's.

    Except where llvmpipe is wrong: Mesa's clipper gives a noperspective varying
    NaN on edges that run along a side plane; ours is finite there, and the
    report leaves those pixels out and says how many there were.
    """
    vs = ("in vec4 pos;\nin vec3 a;\nflat out vec3 f;\nnoperspective out vec3 l;\nout vec3 s;\n"
          "void main() { gl_Position = pos; f = a; l = a; s = a; }")
    fs = "flat in vec3 f;\nnoperspective in vec3 l;\nin vec3 s;\nout vec4 c;\nvoid main() { c = vec4(f + l - s, 1.0); }"
    program = Program(vs, fs)
    n = 40
    w = rng.uniform(0.2, 3.0, (3 * n, 1))
    pos = np.concatenate([rng.uniform(-1.6, 1.6, (3 * n, 2)) * w, rng.uniform(-1.6, 1.6, (3 * n, 1)) * w, w], 1)
    attributes = {"pos": pos.astype(np.float32), "a": rng.uniform(0, 1, (3 * n, 3)).astype(np.float32)}
    state = RenderState(depth_test="less", cull="none")
    fb = Framebuffer(320, 240)
    trace = draw(fb, program, attributes, state=state, trace=True)
    assert trace.clipped.clipper_made.sum() > 20
    assert all(np.isfinite(f.varyings["l"]).all() for f in trace.fragments)
    report = diff_draw((320, 240), program, attributes, state=state)
    assert report.stage("coverage").differing == 0
    for name in ("depth", "interpolated f", "interpolated l", "interpolated s"):
        stage = report.stage(name)
        assert stage.compared > 10_000 and stage.differing == 0 and stage.max_error == 0, str(stage)
    assert any("llvmpipe gives NaN" in note for note in report.notes), report.notes


def test_discard_and_early_z(rng):
    fs = "in vec4 v_col;\nout vec4 c;\nvoid main() { if (v_col.r > 0.5) discard; c = v_col; }"
    program = Program(COLOR_VS, fs)
    attributes = layers(rng)
    state = RenderState(depth_test="less", cull="none")
    fb = ours(program, attributes, state)
    ref = reference_draw((W, H), program, attributes, state=state, clear_color=(0.1, 0.2, 0.3, 0.4), clear_depth=0.75)
    assert np.abs(fb.color.astype(int) - ref.color).max() <= 1
    assert np.abs(fb.depth - ref.depth).max() <= 2.0 ** -22
    # Without discard, occluded fragments are never shaded (early z).
    plain = Program(COLOR_VS, COLOR_FS)
    fb2 = Framebuffer(W, H)
    fb2.clear()
    near_first = {"pos": np.array([[-1, -1, -0.5, 1], [3, -1, -0.5, 1], [-1, 3, -0.5, 1]] * 2, np.float32),
                  "col": np.ones((6, 4), np.float32)}
    near_first["pos"][3:, 2] = 0.5
    t = draw(fb2, plain, near_first, state=state)
    assert t.counts["fragments"] == 2 * W * H and t.counts["shaded_fragments"] == W * H


def test_shader_set_renders_a_lit_sphere_like_llvmpipe():
    import pyvista as pv

    sphere = pv.Sphere(radius=1, theta_resolution=32, phi_resolution=20).triangulate()
    attributes = {"position": np.asarray(sphere.points, np.float32), "normal": np.asarray(sphere.point_normals, np.float32),
                  "color": np.asarray(sphere.point_normals * 0.5 + 0.5, np.float32)}
    faces = np.asarray(sphere.faces).reshape(-1, 4)[:, 1:].ravel()
    model = tf.rotate([0, 1, 0], 30)
    uniforms = dict(mM=model, mV=camera.look_at([0, 0.5, 3], [0, 0, 0]), mP=camera.perspective(50, W / H, 0.1, 10),
                    mN=tf.normal_matrix(model), eye_world=[0, 0.5, 3], light_direction=[-0.3, -1, -0.5],
                    light_color=[1, 1, 1], point_position=[1, 2, 1], point_color=[3, 3, 3], ambient=[0.1, 0.1, 0.1],
                    albedo=[0.8, 0.5, 0.3], specular=[0.5, 0.5, 0.5], shininess=32.0, cells_per_unit=3.0,
                    color_a=[1, 1, 1], color_b=[0.2, 0.2, 0.2])
    pairs = [("mesh.vert", f) for f in ("phong.frag", "normals.frag", "vertex_color.frag", "depth.frag", "checker.frag")]
    pairs.append(("gouraud.vert", "vertex_color.frag"))
    for vert, frag in pairs:
        program = Program(f"shaders/{vert}", f"shaders/{frag}")
        u = {k: v for k, v in uniforms.items() if k in program.uniforms}
        for blend in (None, Blend()):
            report = diff_draw((W, H), program, attributes, u, indices=faces,
                               state=RenderState(depth_test="less", cull="back", blend=blend))
            assert report.stage("coverage").differing == 0, (vert, frag, str(report))
            assert report.stage("depth").differing == 0, (vert, frag)
            assert report.stage("colour").differing == 0, (vert, frag, str(report))
        # Fed llvmpipe's own vertex outputs, every interpolated varying is llvmpipe's exactly.
        report = diff_draw((W, H), program, attributes, u, indices=faces, isolated=True,
                           state=RenderState(depth_test="less", cull="back"))
        interpolated = [s for s in report.stages if s.stage.startswith("interpolated") or s.stage == "depth"]
        assert len(interpolated) == 1 + len(program.interpolation), (vert, frag)
        assert all(s.differing == 0 and s.max_error == 0 for s in interpolated), (vert, frag, str(report))


@pytest.mark.parametrize("shader", ["early-z", "discard", "quads"])
def test_chunks_shaded_in_worker_threads_keep_primitive_order(monkeypatch, rng, shader):
    """Many chunks, rasterised and shaded side by side in worker threads (early depth tests and writes on
    the drawing thread): ties and blending still go in primitive order, helpers included."""
    monkeypatch.setattr(pipeline.gl.draw, "CHUNK_FRAGMENTS", 300)
    fs = {"early-z": COLOR_FS, "discard": COLOR_FS.replace("{ c", "{ if (v_col.g > 0.8) discard; c"),
          "quads": COLOR_FS.replace("c = v_col;", "c = v_col + vec4(fwidth(v_col.r) * 4.0);")}[shader]
    program = Program(COLOR_VS, fs)
    attributes = layers(rng, 24)
    state = RenderState(depth_test="lequal", cull="none", blend=Blend())
    fb = ours(program, attributes, state)                                 # trace=False: overlapped
    sequential = Framebuffer(W, H)
    sequential.clear((0.1, 0.2, 0.3, 0.4), 0.75)
    trace = draw(sequential, program, attributes, state=state, trace=True)
    assert len(trace.fragments) >= 10
    assert np.array_equal(fb.color, sequential.color) and np.array_equal(fb.depth, sequential.depth)
    ref = reference_draw((W, H), program, attributes, state=state, clear_color=(0.1, 0.2, 0.3, 0.4), clear_depth=0.75)
    assert np.abs(fb.color.astype(int) - ref.color).max() <= 1
    assert np.abs(fb.depth - ref.depth).max() <= 2.0 ** -22


@pytest.mark.parametrize("peeled", [0, 2, 8])
@pytest.mark.parametrize("depth_test", ["lequal", "greater", "notequal"])
def test_deep_stacks_resolve_in_primitive_order(monkeypatch, rng, peeled, depth_test):
    """40 layers per pixel, peeled off one by one or (past ``PEELED_LAYERS``) sorted: ties and blending in order."""
    monkeypatch.setattr(pipeline.gl.stages.per_fragment, "PEELED_LAYERS", peeled)
    program = Program(COLOR_VS, COLOR_FS)
    attributes = layers(rng, 40)
    for state in (RenderState(depth_test=depth_test, cull="none", blend=Blend()),
                  RenderState(depth_test=depth_test, cull="none", color_mask=(True, False, True, True))):
        fb = ours(program, attributes, state)
        ref = reference_draw((W, H), program, attributes, state=state, clear_color=(0.1, 0.2, 0.3, 0.4),
                             clear_depth=0.75)
        assert np.abs(fb.color.astype(int) - ref.color).max() <= 1
        assert np.abs(fb.depth - ref.depth).max() <= 2.0 ** -22


def test_nonfinite_positions_drop_the_primitive_and_the_trace_says_so():
    program = Program(COLOR_VS, COLOR_FS)
    pos = np.array([[-1, -1, 0, 1], [1, -1, 0, 1], [0, 1, 0, 1], [-1, -1, 0, 1], [np.nan, -1, 0, 1], [0, 1, 0, 1],
                    [-1, -1, 0, 1], [1, np.inf, 0, 1], [0, 1, 0, 1]], np.float32)
    fb = Framebuffer(W, H)
    t = draw(fb, program, {"pos": pos, "col": np.ones((9, 4), np.float32)}, state=RenderState(cull="none"), trace=True)
    assert t.clipped.dropped_nonfinite.tolist() == [1, 2]
    assert t.counts["dropped_nonfinite"] == 2
    assert t.clipped.primitive_id.tolist() == [0]


def test_bad_input_is_refused_clearly():
    program = Program(COLOR_VS, COLOR_FS)
    pos = np.zeros((3, 4), np.float32)
    col = np.zeros((3, 4), np.float32)
    fb = Framebuffer(8, 8)
    with pytest.raises(ValueError, match=r"attribute arrays must have the same number of vertices"):
        draw(fb, program, {"pos": pos, "col": col[:2]})
    with pytest.raises(ValueError, match=r"index 7 at position 2 is out of range for 3 vertices"):
        draw(fb, program, {"pos": pos, "col": col}, indices=np.array([0, 1, 7]))
    with pytest.raises(ValueError, match=r"mode must be one of"):
        draw(fb, program, {"pos": pos, "col": col}, mode="quads")
    with pytest.raises(ValueError, match=r"no uniform named 'mvp'"):
        draw(fb, program, {"pos": pos, "col": col}, {"mvp": np.eye(4)})
    with pytest.raises(ValueError, match=r"framebuffer width must be in \[1, 16384\], got 0"):
        Framebuffer(0, 10)
    with pytest.raises(ValueError, match=r"framebuffer height must be in \[1, 16384\], got 100000"):
        Framebuffer(10, 100000)
    with pytest.raises(ValueError, match=r"depth_test must be None or one of"):
        RenderState(depth_test="lesser")
    with pytest.raises(ValueError, match=r"blend src_rgb must be one of"):
        Blend("src_alpha_saturated")


def test_trace_keeps_every_stage_record(rng):
    program = Program(COLOR_VS, COLOR_FS)
    attributes = layers(rng, 4)
    t = draw(Framebuffer(W, H), program, attributes, state=RenderState(cull="none"), trace=True)
    assert t.shaded.pos_clip.shape == (12, 4)
    assert t.primitives.vertices.shape == (4, 3)
    assert t.ndc.pos_ndc.shape[1:] == (3, 3) and t.window.pos_window.shape[1:] == (3, 3)
    f = t.fragments[0]
    assert len(f.x) == len(f.depth) == len(f.frag_coord) == len(f.varyings["v_col"])
    np.testing.assert_allclose(f.frag_coord[:, 0], f.x + 0.5)


def test_framebuffer_image_is_top_down():
    fb = Framebuffer(4, 3)
    fb.color[0] = 255                                  # GL row 0: the bottom
    assert np.all(fb.image()[-1] == 255) and np.all(fb.image()[0] == 0)


def test_a_draw_hidden_entirely_behind_the_last_shades_nothing():
    program = Program(COLOR_VS, COLOR_FS)
    quad = {"pos": np.array([[-1, -1, 0, 1], [3, -1, 0, 1], [-1, 3, 0, 1]], np.float32), "col": np.ones((3, 4), np.float32)}
    fb = Framebuffer(16, 16)
    fb.clear()
    draw(fb, program, quad, state=RenderState(cull="none"))
    again = draw(fb, program, quad, state=RenderState(cull="none"))      # every fragment fails "less"
    assert again.counts["fragments"] == 256 and again.counts["shaded_fragments"] == 0


def test_unwritten_integer_inputs_read_zero(rng):
    """Unwritten flat integer inputs (ivec2, uint) read 0 as the float ones do: the picture of the same shader
    reading zeros."""
    from pipeline.gl.program import UnwrittenInputWarning

    fs = ("in vec4 v_col;\nflat in ivec2 v_i;\nflat in uint v_u;\nout vec4 c;\n"
          "void main() { c = v_col * 0.5 + vec4(vec2(v_i + 1) * 0.25, float(v_u) + 0.25, 0.25); }")
    with pytest.warns(UnwrittenInputWarning):
        program = Program(COLOR_VS, fs)
    zeros = Program(COLOR_VS, "in vec4 v_col;\nout vec4 c;\n"
                    "void main() { c = v_col * 0.5 + vec4(vec2(ivec2(0) + 1) * 0.25, float(0u) + 0.25, 0.25); }")
    attributes = layers(rng, 4)
    state = RenderState(cull="none")
    np.testing.assert_array_equal(ours(program, attributes, state).color, ours(zeros, attributes, state).color)


def test_a_vertex_shader_that_reads_no_input_runs_once_per_vertex():
    """A vertex shader reading no attribute and no built-in still runs for every vertex of the draw: six points
    on one pixel, added by blending, are six times one point's colour, as llvmpipe draws them."""
    program = Program("void main() { gl_Position = vec4(0.1, 0.1, 0.0, 1.0); }",
                      "out vec4 c;\nvoid main() { c = vec4(0.1, 0.05, 0.02, 0.01); }")
    state = RenderState(depth_test=None, blend=Blend("one", "one", "one", "one"))
    fb = Framebuffer(8, 8)
    fb.clear((0, 0, 0, 0))
    draw(fb, program, {}, mode="points", count=6, state=state)
    ref = reference_draw((8, 8), program, {}, mode="points", state=state, clear_color=(0, 0, 0, 0), count=6)
    np.testing.assert_array_equal(fb.color, ref.color)
    assert fb.color.max() > 100


def test_frag_depth_written_by_the_shader_is_what_the_depth_test_uses(rng):
    fs = ("in vec4 v_col;\nout vec4 c;\n"
          "void main() { c = v_col; gl_FragDepth = 0.3 + 0.05 * float(gl_PrimitiveID % 8); }")
    program = Program(COLOR_VS, fs)
    attributes = layers(rng)
    state = RenderState(depth_test="less", cull="none")
    fb = ours(program, attributes, state)
    ref = reference_draw((W, H), program, attributes, state=state, clear_color=(0.1, 0.2, 0.3, 0.4), clear_depth=0.75)
    assert np.abs(fb.depth - ref.depth).max() <= 2.0 ** -22
    assert np.abs(fb.color.astype(int) - ref.color).max() <= 1


def test_a_fragment_input_no_stage_writes_links_with_a_warning_and_reads_zero(rng):
    """GL links a fragment shader input that the vertex shader does not write and leaves it undefined (llvmpipe
    gives 0 for some shaders and another varying's values for others: no oracle). We link it with a warning that
    names it and read 0: the picture of the same shader with the input replaced by zeros."""
    from pipeline.gl.program import UnwrittenInputWarning

    vs = "in vec4 pos;\nin vec4 col;\nout vec4 v_col;\nvoid main() { gl_Position = pos; v_col = col; }"
    fs = "in vec4 v_col;\nin vec3 v_never;\nout vec4 c;\nvoid main() { c = v_col * 0.5 + vec4(v_never, 0.25); }"
    with pytest.warns(UnwrittenInputWarning, match=r"input 'v_never' \(vec3\) is written by no stage \(.* writes "
                      r"\['v_col'\]\): it reads 0") as warned:
        program = Program(vs, fs)
    assert not warned[0].filename.startswith(PACKAGE)          # the caller's line, not the package's
    zeros = Program(vs, "in vec4 v_col;\nout vec4 c;\nvoid main() { c = v_col * 0.5 + vec4(vec3(0.0), 0.25); }")
    attributes = layers(rng, 4)
    images = []
    for p in (program, zeros):
        fb = Framebuffer(W, H)
        fb.clear()
        draw(fb, p, attributes, state=RenderState(cull="none"))
        images.append(fb.color)
    np.testing.assert_array_equal(images[0], images[1])
    assert (images[0][..., :3] > 0).any()                    # drawn over the black clear

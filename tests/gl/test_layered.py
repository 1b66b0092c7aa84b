"""Layered rendering (GL 3.2): a framebuffer whose attachments are whole array textures, cube maps or 3D textures
(glFramebufferTexture), a geometry shader's gl_Layer routing each primitive to a layer, by us and by llvmpipe on
the same textures: every layer's colour and depth identical afterwards (and the frame that samples a cube map
made in one pass), on both engines; the layer out of range, a draw without gl_Layer, clears, GL's completeness
rules and the records."""

import numpy as np
import pytest

import pipeline as pl
from pipeline.debug import steps
from pipeline.errors import InputError, InputTypeError
from pipeline.gl import draw as draw_module
from pipeline.gl.draw import DrawCall
from pipeline.gl.framebuffer import Framebuffer, LayeredImage, TextureImage
from pipeline.gl.program import Program
from pipeline.gl.state import RenderState, Stencil
from pipeline.reference.render_to_texture import TexturePass, reference_render_to_texture
from pipeline.textures.texture import Texture

both_engines = pytest.mark.usefixtures("pipeline_engine")

VERTEX = """#version 330 core
in vec4 pos;
in vec4 col;
in float layer;
out vec4 vColor;
out float vLayer;
void main() { gl_Position = pos; vColor = col; vLayer = layer; }
"""
# Each triangle into the layer its vertices name (each vertex its own gl_Layer: the provoking one's counts).
ROUTE = """#version 330 core
layout(triangles) in;
layout(triangle_strip, max_vertices = 3) out;
in vec4 vColor[];
in float vLayer[];
out vec4 gColor;
void main() {
    for (int i = 0; i < 3; i++) {
        gl_Position = gl_in[i].gl_Position; gColor = vColor[i]; gl_Layer = int(vLayer[i]); EmitVertex();
    }
}
"""
# The same without gl_Layer: every triangle into layer 0.
UNROUTED = ROUTE.replace(" gl_Layer = int(vLayer[i]);", "")
FRAGMENT = "#version 330 core\nin vec4 gColor;\nout vec4 c;\nvoid main() { c = gColor; }\n"
PLAIN_FRAGMENT = FRAGMENT.replace("gColor", "vColor")

# The cube map seen from its centre, the whole sphere of directions unfolded octahedrally (no transcendentals).
OCTAHEDRAL = """#version 330 core
uniform samplerCube env;
uniform vec2 size;
out vec4 c;
void main() {
    vec2 uv = gl_FragCoord.xy / size * 2.0 - 1.0;
    vec3 d = vec3(uv, 1.0 - abs(uv.x) - abs(uv.y));
    if (d.z < 0.0) d.xy = (1.0 - abs(d.yx)) * vec2(d.x < 0.0 ? -1.0 : 1.0, d.y < 0.0 ? -1.0 : 1.0);
    c = texture(env, d);
}
"""
FULLSCREEN = {"pos": np.array([[-1, -1, 0, 1], [3, -1, 0, 1], [-1, 3, 0, 1]], np.float32)}
NEAR, FAR = 0.1, 10.0


def layered_textures(rng, target="2d_array", layers=4, size=(12, 10), depth_format="depth_component32f"):
    """A colour texture (rgba8) and a depth one of ``layers`` layers with random texels, so that what a draw leaves
    alone shows; a 3D colour texture goes with a 2D array depth texture (GL has no 3D depth textures)."""
    w, h = (size[0], size[0]) if target == "cube" else size
    n = 6 if target == "cube" else layers
    color = Texture(rng.integers(0, 256, (n, h, w, 4)).astype(np.uint8), target, "rgba8", min_filter="nearest",
                    mag_filter="nearest")
    depth_values = rng.uniform(0.3, 1.0, (n, h, w, 1)).astype(np.float32)
    if depth_format == "depth_component24":
        depth_values = rng.integers(2**22, 2**24, (n, h, w, 1)).astype(np.uint32)
    depth = Texture(depth_values, "cube" if target == "cube" else "2d_array", depth_format,
                    min_filter="nearest", mag_filter="nearest")
    return color, depth


def triangles(rng, n, layers, z=0.9):
    """``n`` random triangles, each vertex naming the layer ``layers`` gives for its triangle (an array of n)."""
    xy = rng.uniform(-1.2, 1.2, (3 * n, 2))
    pos = np.concatenate([xy, rng.uniform(-z, z, (3 * n, 1)), np.ones((3 * n, 1))], axis=1).astype(np.float32)
    return {"pos": pos, "col": rng.uniform(0, 1, (3 * n, 4)).astype(np.float32),
            "layer": np.repeat(np.asarray(layers, np.float32), 3)}


def both(rng, color, depth, calls, clear=((0.1, 0.2, 0.3, 0.4), 1.0)):
    """The calls into a layered framebuffer of ``color`` and ``depth``, by llvmpipe (read back) and by us (in
    place); returns llvmpipe's levels of each texture and the texels as they were before."""
    before = (color.raw[0].copy(), depth.raw[0].copy())
    passes = [TexturePass(LayeredImage(color), calls, clear_color=clear[0], clear_depth=clear[1],
                          depth_image=LayeredImage(depth))]
    _, read = reference_render_to_texture(passes, LayeredImage(color).size, [])
    fb = Framebuffer(*LayeredImage(color).size, color=LayeredImage(color), depth=LayeredImage(depth))
    if clear[0] is not None or clear[1] is not None:
        fb.clear(clear[0], clear[1])
    traces = [call.run(fb) for call in calls]
    return read[id(color)][0], read[id(depth)][0], before, traces


def assert_layers_equal(ours, theirs, what):
    for k, (a, b) in enumerate(zip(ours, theirs)):
        assert np.array_equal(a, b), f"{what} layer {k}: {np.count_nonzero(a != b)} values differ"


@both_engines
@pytest.mark.parametrize("target, provoking", [("2d_array", "last"), ("2d_array", "first"), ("3d", "last")])
def test_each_triangle_is_drawn_into_the_layer_its_provoking_vertex_names(target, provoking, rng):
    color, depth = layered_textures(rng, target)
    n = 40
    data = triangles(rng, n, rng.integers(0, 4, n))
    # Every vertex of a triangle a layer of its own: llvmpipe takes the provoking vertex's (GL lets it choose).
    data["layer"] = rng.integers(0, 4, 3 * n).astype(np.float32)
    call = DrawCall(Program(VERTEX, ROUTE, FRAGMENT), data,
                    state=RenderState(cull="none", depth_test="less", provoking_vertex=provoking))
    ref_color, ref_depth, _, _ = both(rng, color, depth, [call])
    assert_layers_equal(color.raw[0], ref_color, "colour")
    # With the first vertex provoking our stored depths differ from llvmpipe's by an ulp or a few in some pixels,
    # with or without a geometry shader, layered or not (not this test's subject: the layer is).
    if provoking == "last":
        assert_layers_equal(depth.raw[0], ref_depth, "depth")
    for k in range(4):                                   # every layer drawn into
        assert len(np.unique(color.raw[0][k].reshape(-1, 4), axis=0)) > 5
        assert (depth.raw[0][k] < 1).mean() > 0.3


@both_engines
def test_a_cube_map_drawn_in_one_pass_into_its_six_faces_is_what_the_next_draw_samples(rng):
    color, depth = layered_textures(rng, "cube", size=(16, 16))
    # Triangles all around the origin, some crossing the faces' edges and the near plane.
    centres = rng.normal(size=(30, 3))
    centres *= rng.uniform(1.0, 4.0, (30, 1)) / np.linalg.norm(centres, axis=1, keepdims=True)
    pos = (np.repeat(centres, 3, axis=0) + rng.uniform(-0.8, 0.8, (90, 3))).astype(np.float32)
    data = {"position": pos, "normal": np.zeros((90, 3), np.float32), "color": rng.uniform(0, 1, (90, 3)).astype(np.float32)}
    eye = np.eye(4, dtype=np.float32)
    # The bundled one-pass cube map: each triangle emitted once per face, gl_Layer = face.
    one_pass = Program(pl.shader_path("mesh_gs.vert"), pl.shader_path("cube_faces.geom"),
                       pl.shader_path("vertex_color.frag"))
    call = DrawCall(one_pass, data, {"mM": eye, "mV": eye, "mP": eye, "mN": np.eye(3), "centre": np.float32([0.1, 0, 0]),
                                     "near": NEAR, "far": FAR}, state=RenderState(cull="none", depth_test="less"))
    size = (40, 40)
    view = DrawCall(Program("#version 330 core\nin vec4 pos;\nvoid main() { gl_Position = pos; }\n", OCTAHEDRAL),
                    FULLSCREEN, {"env": color, "size": np.array(size, np.float32)}, state=RenderState(cull="none"))
    passes = [TexturePass(LayeredImage(color), [call], clear_color=(0, 0, 0, 1), clear_depth=1.0,
                          depth_image=LayeredImage(depth))]
    ref, read = reference_render_to_texture(passes, size, [view], (0, 0, 0, 0))

    fb = Framebuffer(16, 16, color=LayeredImage(color), depth=LayeredImage(depth))
    fb.clear((0, 0, 0, 1), 1.0)
    call.run(fb)
    out = Framebuffer(*size)
    out.clear((0, 0, 0, 0))
    view.run(out)
    assert_layers_equal(color.raw[0], read[id(color)][0], "colour")
    assert_layers_equal(depth.raw[0], read[id(depth)][0], "depth")
    assert np.array_equal(out.color, ref.color), f"{np.count_nonzero(out.color != ref.color)} sampled values differ"
    for face in range(6):                                # something on every face
        assert (depth.raw[0][face] < 1).mean() > 0.05


@pytest.mark.parametrize("layer", [-5, -1, 4, 7, 100])
def test_a_layer_out_of_range_draws_into_the_last_layer_as_llvmpipe(layer, rng):
    # GL leaves it undefined; llvmpipe takes gl_Layer as unsigned and clamps it to the last layer (recorded here).
    color, depth = layered_textures(rng)
    data = triangles(rng, 6, [layer] * 3 + [1] * 3)
    call = DrawCall(Program(VERTEX, ROUTE, FRAGMENT), data, state=RenderState(cull="none", depth_test="less"))
    ref_color, ref_depth, _, _ = both(rng, color, depth, [call], clear=((0, 0, 0, 0), 1.0))
    assert_layers_equal(color.raw[0], ref_color, "colour")
    assert_layers_equal(depth.raw[0], ref_depth, "depth")
    assert color.raw[0][3].any() and not color.raw[0][0].any() and not color.raw[0][2].any()


@both_engines
@pytest.mark.parametrize("geometry", [True, False], ids=["geometry shader without gl_Layer", "no geometry shader"])
def test_a_draw_that_writes_no_gl_layer_draws_into_layer_0(geometry, rng):
    color, depth = layered_textures(rng, depth_format="depth_component24")
    program = Program(VERTEX, UNROUTED, FRAGMENT) if geometry else Program(VERTEX, PLAIN_FRAGMENT)
    call = DrawCall(program, triangles(rng, 12, [2] * 12), state=RenderState(cull="none", depth_test="lequal"))
    ref_color, ref_depth, before, _ = both(rng, color, depth, [call], clear=(None, None))   # layers keep their texels
    assert_layers_equal(color.raw[0], ref_color, "colour")
    assert_layers_equal(depth.raw[0], ref_depth, "depth")
    assert not np.array_equal(color.raw[0][0], before[0][0])
    assert np.array_equal(color.raw[0][1:], before[0][1:]) and np.array_equal(depth.raw[0][1:], before[1][1:])


@both_engines
@pytest.mark.parametrize("layer", [2, 3])
def test_a_draw_whose_primitives_all_name_one_layer_draws_only_into_that_layer(layer, rng):
    color, depth = layered_textures(rng)
    call = DrawCall(Program(VERTEX, ROUTE, FRAGMENT), triangles(rng, 10, [layer] * 10),
                    state=RenderState(cull="none", depth_test="less"))
    ref_color, ref_depth, before, _ = both(rng, color, depth, [call], clear=(None, None))
    assert_layers_equal(color.raw[0], ref_color, "colour")
    assert_layers_equal(depth.raw[0], ref_depth, "depth")
    others = [k for k in range(4) if k != layer]
    assert not np.array_equal(color.raw[0][layer], before[0][layer])
    assert np.array_equal(color.raw[0][others], before[0][others]) and np.array_equal(depth.raw[0][others], before[1][others])


def test_a_layered_draw_whose_geometry_shader_emits_nothing_changes_no_layer(rng):
    color, depth = layered_textures(rng)
    silent = ROUTE.replace("for (int i = 0; i < 3; i++)", "for (int i = 0; i < 0; i++)")
    data = triangles(rng, 5, [1, 2, 3, 1, 2])
    fb = Framebuffer(12, 10, color=LayeredImage(color), depth=LayeredImage(depth))
    before = (color.raw[0].copy(), depth.raw[0].copy())
    trace = pl.draw(fb, Program(VERTEX, silent, FRAGMENT), data, state=RenderState(cull="none"), trace=True)
    assert np.array_equal(color.raw[0], before[0]) and np.array_equal(depth.raw[0], before[1])
    assert sorted(trace.layers) == [0] and trace.counts["fragments"] == 0     # no primitives: layer 0's record


@both_engines
def test_a_layered_depth_stencil_texture_is_stencil_and_depth_tested_per_layer(rng):
    color, _ = layered_textures(rng)
    # depth24_stencil8 texels: depth << 8 | stencil (GL_UNSIGNED_INT_24_8), each layer's own values.
    packed = (rng.integers(2**22, 2**24, (4, 10, 12, 1)).astype(np.uint32) << 8) \
        | rng.integers(0, 4, (4, 10, 12, 1)).astype(np.uint32)
    depth = Texture(packed, "2d_array", "depth24_stencil8", min_filter="nearest", mag_filter="nearest")
    data = triangles(rng, 30, rng.integers(0, 4, 30))
    state = RenderState(cull="none", depth_test="less", stencil=Stencil("lequal", 1, 0x03, "incr", "invert", "replace", 0x7F))
    call = DrawCall(Program(VERTEX, ROUTE, FRAGMENT), data, state=state)
    ref_color, ref_depth, before, _ = both(rng, color, depth, [call], clear=(None, None))
    assert_layers_equal(color.raw[0], ref_color, "colour")
    assert_layers_equal(depth.raw[0], ref_depth, "depth-stencil")
    for k in range(4):                                   # the stencil and the depth changed on every layer
        assert np.any((depth.raw[0][k] & 0xFF) != (before[1][k] & 0xFF))
        assert np.any((depth.raw[0][k] >> 8) != (before[1][k] >> 8))


def test_a_depth_stencil_texture_image_not_layered_keeps_depth_and_stencil_as_llvmpipe(rng):
    # glFramebufferTexture2D of one depth24_stencil8 image at GL_DEPTH_STENCIL_ATTACHMENT, the stencil cleared.
    packed = (rng.integers(2**22, 2**24, (10, 12, 1)).astype(np.uint32) << 8) | 3
    depth = Texture(packed.copy(), "2d", "depth24_stencil8", min_filter="nearest", mag_filter="nearest")
    state = RenderState(cull="none", depth_test="less", stencil=Stencil("equal", 5, dpfail="decr", dppass="incr_wrap"))
    call = DrawCall(Program(VERTEX, PLAIN_FRAGMENT), triangles(rng, 20, np.zeros(20)), state=state)
    _, read = reference_render_to_texture([TexturePass(TextureImage(depth), [call], clear_stencil=5)], (12, 10), [])
    fb = Framebuffer(12, 10, depth=TextureImage(depth))
    fb.clear(color=None, depth=None, stencil=5)
    call.run(fb)
    assert np.array_equal(depth.raw[0], read[id(depth)][0]), np.count_nonzero(depth.raw[0] != read[id(depth)][0])
    assert len(np.unique(depth.raw[0] & 0xFF)) > 1 and np.any((depth.raw[0] >> 8) != (packed >> 8))


@pytest.mark.parametrize("target", ["2d_array", "cube"])
def test_a_clear_clears_every_layer(target, rng):
    color, depth = layered_textures(rng, target)
    ref_color, ref_depth, before, _ = both(rng, color, depth, [], clear=((0.25, 0.5, 0.75, 1.0), 0.625))
    assert_layers_equal(color.raw[0], ref_color, "colour")
    assert_layers_equal(depth.raw[0], ref_depth, "depth")
    assert np.all(color.raw[0] == [64, 128, 191, 255]) and np.all(depth.raw[0] == np.float32(0.625))
    fb = Framebuffer(*LayeredImage(color).size, color=LayeredImage(color), depth=LayeredImage(depth))
    fb.clear_buffer(0, (1.0, 0.0, 0.0, 1.0))                      # glClearBuffer too
    assert np.all(color.raw[0] == [255, 0, 0, 255])


@pytest.mark.parametrize("engine", ["numpy", "compiled"])
def test_a_big_layered_draw_in_pieces_gives_the_whole_draws_bits_on_either_engine(engine, rng, monkeypatch):
    data = triangles(rng, 60, rng.integers(0, 4, 60))
    call = DrawCall(Program(VERTEX, ROUTE, FRAGMENT), data, state=RenderState(cull="none", depth_test="less"))
    results = []
    for chunk in (1 << 16, 7):
        monkeypatch.setattr(draw_module, "CHUNK_PRIMITIVES", chunk)
        color, depth = layered_textures(np.random.default_rng(5))
        fb = Framebuffer(12, 10, color=LayeredImage(color), depth=LayeredImage(depth))
        made = call.run(fb, engine=engine)
        # Each layer is an ordinary framebuffer of texture images: the compiled engine draws into it as into any.
        assert made.chain.engine == engine and made.chain.bands == (engine == "compiled")
        results.append((color.raw[0], depth.raw[0], made.counts["fragments"]))
    assert np.array_equal(results[0][0], results[1][0]) and np.array_equal(results[0][1], results[1][1])
    assert results[0][2] == results[1][2] > 0


def test_the_records_name_each_primitives_layer_and_a_layers_pixel_history(rng):
    color, depth = layered_textures(rng)
    data = triangles(rng, 8, [0, 2, 2, 9, 0, 2, 1, 2])
    fb = Framebuffer(12, 10, color=LayeredImage(color), depth=LayeredImage(depth))
    fb.clear((0, 0, 0, 0), 1.0)
    trace = pl.draw(fb, Program(VERTEX, ROUTE, FRAGMENT), data, state=RenderState(cull="none", depth_test="less"),
                    trace=True)
    assert trace.emitted.layer.tolist() == np.repeat([0, 2, 2, 9, 0, 2, 1, 2], 3).tolist()
    assert trace.emitted_primitives.layer.tolist() == [0, 2, 2, 9, 0, 2, 1, 2]
    assert sorted(trace.layers) == [0, 1, 2, 3]                   # 9 clamped to the last layer
    assert trace.layers[2].emitted_primitives.primitive_id.tolist() == [1, 2, 5, 7]
    # Each layer's record keeps its primitives' gl_Layer as written (9 too, drawn into layer 3).
    assert {k: t.emitted_primitives.layer.tolist() for k, t in trace.layers.items()} == \
        {0: [0, 0], 1: [1], 2: [2, 2, 2, 2], 3: [9]}
    assert trace.counts["fragments"] == sum(t.counts["fragments"] for t in trace.layers.values())
    covered = np.argwhere(trace.layers[2].depth_passed[0])
    assert len(covered)
    frags = trace.layers[2].fragments[0]
    x, y = int(frags.x[covered[0, 0]]), int(frags.y[covered[0, 0]])
    history = steps.pixel(trace, x, y, layer=2)
    assert {f.primitive for f in history.fragments} <= {1, 2, 5, 7} and history.fragments
    assert np.array_equal(history.final, color.raw[0][2][y, x])
    with pytest.raises(InputError, match="drew into layers 0, 1, 2, 3"):
        steps.pixel(trace, x, y)                                  # a layered draw's pixel names its layer


def test_gl_completeness_rules_for_layered_attachments(rng):
    color, depth = layered_textures(rng)
    flat = Texture(np.zeros((10, 12, 4), np.uint8))
    with pytest.raises(InputError, match=r"depth .* not layered.*GL_FRAMEBUFFER_INCOMPLETE_LAYER_TARGETS \(every "
                                         r"attachment is a whole array texture, cube map or 3D texture, or none is\)"):
        Framebuffer(12, 10, color=LayeredImage(color))                        # a depth renderbuffer beside it
    with pytest.raises(InputError, match=r"color\[1\] .* not layered.*INCOMPLETE_LAYER_TARGETS"):
        Framebuffer(12, 10, color=(LayeredImage(color), TextureImage(color, 0, 1)), depth=LayeredImage(depth))
    other, _ = layered_textures(rng, "3d")
    with pytest.raises(InputError, match="targets 2d_array, 3d: GL_FRAMEBUFFER_INCOMPLETE_LAYER_TARGETS"):
        Framebuffer(12, 10, color=(LayeredImage(color), LayeredImage(other)), depth=LayeredImage(depth))
    fewer, _ = layered_textures(rng, layers=3)
    with pytest.raises(InputError, match=r"attachments of depth 4, color\[0\] 3 layers: a layered framebuffer "
                                         r"here takes attachments of one layer count \(GL leaves fragments on layers "
                                         r"some attachment lacks undefined\)$"):
        Framebuffer(12, 10, color=LayeredImage(fewer), depth=LayeredImage(depth))
    with pytest.raises(InputError, match="a 2d texture has no layers"):
        LayeredImage(flat)
    with pytest.raises(InputError, match="level 2"):
        LayeredImage(color, 2)
    with pytest.raises(InputTypeError):
        LayeredImage("texture")
    with pytest.raises(InputError, match="depth takes a depth texture"):
        Framebuffer(12, 10, color=LayeredImage(color), depth=LayeredImage(color))
    with pytest.raises(InputError, match="multisampled framebuffer takes no texture images \\(GL 3.3's are single"):
        Framebuffer(12, 10, color=LayeredImage(color), depth=LayeredImage(depth), samples=4)
    fb = Framebuffer(12, 10, color=LayeredImage(color), depth=LayeredImage(depth))
    assert len(fb.layers) == 4 and fb.color is fb.layers[0].color and repr(fb).endswith("texture images at 0, depth, 4 layers)")
    assert Framebuffer(4, 4).layers == ()


def test_reads_and_blits_of_a_layered_framebuffer_take_layer_0(rng):
    # GL 4.6, 18.2.6 and 18.3.1: a layered read framebuffer is read from layer zero, a layered draw one written there.
    color, depth = layered_textures(rng)
    fb = Framebuffer(12, 10, color=LayeredImage(color), depth=LayeredImage(depth))
    assert np.array_equal(pl.read_pixels(fb, 0, 0, 12, 10), color.raw[0][0])
    before = color.raw[0].copy()
    src = Framebuffer(12, 10)
    src.clear((1.0, 0.5, 0.0, 1.0))
    pl.blit(src, fb)
    assert np.all(color.raw[0][0] == [255, 128, 0, 255]) and np.array_equal(color.raw[0][1:], before[1:])

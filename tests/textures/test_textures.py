"""pipeline.Texture and the quad machinery around texture lookups: GL's state, what glGenerateMipmap
makes (read back from llvmpipe), helper invocations, image files, and bad input."""

from __future__ import annotations

import ctypes
import os
import warnings

import numpy as np
import pytest

import pipeline as pl
from pipeline.errors import InputError, InputTypeError
from pipeline.images.files import ImageFileError, write_image
from pipeline.reference.draw import reference_draw
from pipeline.textures.texture import IncompleteTextureWarning

pytestmark = pytest.mark.usefixtures("pipeline_engine")   # every test on both engines

VERTEX = """#version 330 core
in vec4 position;
in vec2 uv_in;
out vec2 uv;
void main() { gl_Position = position; uv = uv_in; }
"""
FRAGMENT = """#version 330 core
uniform sampler2D tex;
in vec2 uv;
out vec4 color;
void main() { color = texture(tex, uv); }
"""
QUAD = np.array([[-1, -1, 0, 1], [1, -1, 0, 1], [-1, 1, 0, 1], [1, 1, 0, 1]], np.float32)
QUAD_INDICES = np.array([0, 1, 2, 2, 1, 3], np.uint32)
STATE = pl.RenderState(depth_test=None, cull="none")


def _generated_levels_from_llvmpipe(tex: pl.Texture) -> list[np.ndarray]:
    """glGenerateMipmap on llvmpipe, each level read back with glGetTexImage."""
    from pipeline.reference import textures
    from pipeline.reference.context import gl_function, reference_context

    ctx = reference_context()
    target = {"2d": 0x0DE1, "3d": 0x806F}[tex.target]
    get = gl_function(ctx, "glGetTexImage", None, ctypes.c_uint, ctypes.c_int, ctypes.c_uint, ctypes.c_uint,
                      ctypes.c_void_p)
    name = textures.bind_texture(ctx, tex, 0)
    gl_function(ctx, "glActiveTexture", None, ctypes.c_uint)(0x84C0)
    gl_function(ctx, "glBindTexture", None, ctypes.c_uint, ctypes.c_uint)(target, name)
    pixel_type = {"u1": 0x1401, "f4": 0x1406, "f2": 0x140B}[tex.fmt.dtype.str[1:]]
    try:
        out = []
        for level in range(1, tex.levels):
            buffer = np.zeros(tex.raw[level].shape[:3] + (4,), tex.fmt.dtype)
            get(target, level, 0x1908, pixel_type, buffer.ctypes.data)
            out.append(buffer[..., :tex.fmt.components])
        return out
    finally:
        textures.delete(ctx, name)


@pytest.mark.parametrize("fmt, shape, target", [
    ("rgba8", (16, 16, 4), "2d"), ("rgba8", (7, 13, 4), "2d"), ("rg8", (10, 6, 2), "2d"),
    ("rgba32f", (8, 16, 4), "2d"), ("rgba16f", (16, 8, 4), "2d"), ("rgba8", (4, 8, 8, 4), "3d"),
    ("srgb8_alpha8", (16, 32, 4), "2d"),
    pytest.param("rgba32f", (9, 12, 4), "2d", marks=pytest.mark.xfail(
        strict=True, reason="a non-power-of-two float level: llvmpipe's blit interpolates its texture "
        "coordinates across a rectangle, ours are (i + 0.5) / size; within float rounding"))])
def test_generated_mipmaps_are_llvmpipes(fmt, shape, target):
    rng = np.random.default_rng(7)
    data = (rng.integers(0, 256, shape, dtype=np.uint8) if fmt.endswith("8") else
            rng.uniform(-2, 2, shape).astype(np.float16 if fmt == "rgba16f" else np.float32))
    tex = pl.Texture(data, target, fmt, mipmaps="generate")
    ours = [level.reshape(level.shape if target == "3d" else level.shape[1:]) for level in tex.raw[1:]]
    theirs = [level if target == "3d" else level[0] for level in _generated_levels_from_llvmpipe(tex)]
    assert len(ours) == len(theirs) == int(np.log2(max(shape[:-1]))) > 0
    for level, (a, b) in enumerate(zip(ours, theirs), start=1):
        assert a.shape == b.shape, level
        assert np.array_equal(a, b), f"level {level}: {np.sum(a != b)} components differ"


def test_sizes_levels_and_completeness_follow_gl():
    tex = pl.Texture(np.zeros((5, 12, 4), np.uint8), min_filter="linear_mipmap_linear", mipmaps="generate")
    assert [tex.size(level) for level in range(tex.levels)] == [(12, 5), (6, 2), (3, 1), (1, 1)]
    assert tex.incomplete() is None
    assert "mipmaps" in pl.Texture(np.zeros((4, 4), np.uint8)).incomplete()      # GL's default min filter
    assert pl.Texture(np.zeros((4, 4), np.uint8), min_filter="linear").incomplete() is None
    assert "integer" in pl.Texture(np.zeros((4, 4), np.int32), min_filter="linear").incomplete()
    assert pl.Texture(np.zeros((4, 4), np.int32), min_filter="nearest", mag_filter="nearest").incomplete() is None
    assert pl.Texture(np.zeros((8, 8), np.uint8), max_level=1, mipmaps=[np.zeros((4, 4), np.uint8)],
                      min_filter="nearest_mipmap_nearest").incomplete() is None
    assert "base_level" in pl.Texture(np.zeros((4, 4), np.uint8), min_filter="linear", base_level=2).incomplete()



def test_why_a_texture_is_incomplete_is_said_in_full():
    """GL 4.6, 8.17: the base level must be one the texture has, a mipmapped filter needs every level up to q,
    and a cube map's faces must be square."""
    one = pl.Texture(np.zeros((4, 4), np.uint8), min_filter="linear", base_level=1)
    assert one.incomplete() == "base_level 1 is not a level the texture has (1 level)"
    two = pl.Texture(np.zeros((4, 4), np.uint8), min_filter="linear", base_level=2,
                     mipmaps=[np.zeros((2, 2), np.uint8)])
    assert two.incomplete() == "base_level 2 is not a level the texture has (2 levels)"
    assert pl.Texture(np.zeros((4, 4), np.uint8)).incomplete() == (
        "min_filter 'nearest_mipmap_linear' reads mip levels 0-2, but the texture has 1 level: pass "
        "mipmaps='generate', the levels, or min_filter='linear' (GL's default min filter needs mipmaps)")
    assert "2 levels:" in pl.Texture(np.zeros((4, 4), np.uint8), mipmaps=[np.zeros((2, 2), np.uint8)]).incomplete()
    faces = np.zeros((6, 4, 8, 4), np.uint8)                 # 8 wide, 4 high
    assert pl.Texture(faces, target="cube", min_filter="linear").incomplete() == "cube map faces must be square"
    assert pl.Texture(np.zeros((6, 8, 8, 4), np.uint8), target="cube", min_filter="linear").incomplete() is None


@pytest.mark.parametrize("min_filter", ["linear", "nearest_mipmap_nearest"])
def test_the_check_finds_every_texel_fetch_of_a_base_level_the_texture_lacks(min_filter):
    """A base level past the levels given (here 4 of levels 0-3) is no level to fetch from: each fetch, whatever
    its lod, is outside the texture's levels, and Shader.check says so for all of them."""
    from pipeline.glsl import compile_shader

    source = ("#version 330 core\nuniform sampler2D tex;\nflat in int i;\nout vec4 c;\nvoid main() {\n"
              "    c = texelFetch(tex, ivec2(0), i);\n}\n")
    levels = [np.zeros((n, n, 4), np.uint8) for n in (4, 2, 1)]
    tex = pl.Texture(np.zeros((8, 8, 4), np.uint8), min_filter=min_filter, mipmaps=levels, base_level=4)
    findings = compile_shader(source, "fragment").check({"i": np.arange(-2, 6, dtype=np.int32)}, {"tex": tex})
    assert [(f.line, f.rule, f.count) for f in findings] == [(6, "texelFetch outside the texture's levels or size", 8)]

def test_incomplete_texture_samples_black_and_draw_warns_naming_the_uniform():
    program = pl.Program(VERTEX, FRAGMENT)
    tex = pl.Texture(np.full((4, 4, 4), 200, np.uint8))               # no mipmaps, default min filter
    uv = np.array([[0, 0], [4, 0], [0, 4], [4, 4]], np.float32)      # minified: the min filter decides
    fb = pl.Framebuffer(8, 8)
    with pytest.warns(IncompleteTextureWarning, match=r"uniform 'tex'.*\(0, 0, 0, 1\).*mipmaps='generate'") as warned:
        pl.draw(fb, program, {"position": QUAD, "uv_in": uv}, {"tex": tex}, QUAD_INDICES, state=STATE)
    assert not warned[0].filename.startswith(os.path.dirname(pl.__file__))   # the draw call's line, not the package's
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", IncompleteTextureWarning)
        ref = reference_draw((8, 8), program, {"position": QUAD, "uv_in": uv}, {"tex": tex}, QUAD_INDICES,
                             "triangles", STATE).color
    assert (fb.color == [0, 0, 0, 255]).all() and (ref == fb.color).all()


def test_helper_invocations_never_write_and_know_they_are_helpers():
    """A small triangle's quads hold uncovered pixels; they run (gl_HelperInvocation true) but write
    neither colour nor depth, as in llvmpipe."""
    fragment = """#version 450 core
    in vec2 uv;
    out vec4 color;
    void main() { color = vec4(gl_HelperInvocation ? 1.0 : 0.5, dFdx(uv.x) * 8.0, dFdy(uv.y) * 8.0, 1.0); }
    """
    program = pl.Program(VERTEX, fragment)
    triangle = np.array([[-0.9, -0.8, 0.2, 1], [0.1, -0.9, 0.2, 1], [-0.6, 0.3, 0.2, 1]], np.float32)
    uv = np.array([[0, 0], [1, 0.2], [0.3, 1]], np.float32)
    state = pl.RenderState(cull="none")
    fb = pl.Framebuffer(16, 12)
    fb.clear()
    trace = pl.draw(fb, program, {"position": triangle, "uv_in": uv}, {}, state=state, trace=True)
    shaded = trace.shaded_fragments[0]
    helper = shaded.fragments.helper
    assert helper.any() and not helper.all()
    assert (shaded.color[helper, 0] == 1.0).all() and (shaded.color[~helper, 0] == 0.5).all()
    covered = np.zeros((12, 16), bool)
    covered[trace.coverage[0].y, trace.coverage[0].x] = True
    assert (fb.depth[~covered] == 1.0).all() and (fb.color[~covered] == [0, 0, 0, 255]).all()
    ref = reference_draw((16, 12), program, {"position": triangle, "uv_in": uv}, {}, None, "triangles", state)
    assert np.array_equal(fb.color, ref.color) and np.array_equal(fb.depth, ref.depth)


def _brute_force_quads(coverage):
    """The quads of ``coverage`` the long way: every (triangle, quad row, quad column) touched, sorted."""
    keys = sorted({(int(t), int(y) >> 1, int(x) >> 1) for t, x, y in zip(coverage.triangle, coverage.x, coverage.y)})
    pixels = set(zip(coverage.triangle.tolist(), coverage.x.tolist(), coverage.y.tolist()))
    lanes = [(t, 2 * qx + dx, 2 * qy + dy) for t, qy, qx in keys for dx, dy in ((0, 0), (1, 0), (0, 1), (1, 1))]
    return lanes, [lane not in pixels for lane in lanes]


def test_quads_from_spans_are_every_quad_the_coverage_touches():
    """Slivers whose spans on a pair of rows lie far apart give two runs of quads; each quad's lanes in
    llvmpipe's order, helpers where the pixel is not covered: checked against the coverage, pixel by pixel."""
    from pipeline.gl.stages.quads import quad_coverage
    from pipeline.gl.stages.raster import covered, snap, spans
    from pipeline.gl.stages.records import WindowPrimitives

    rng = np.random.default_rng(7)
    slivers = np.array([[[0.2, 0.1], [60.7, 2.9], [61.3, 3.4]], [[3.1, 9.2], [40.2, 10.1], [3.3, 9.9]]], np.float32)
    window = np.concatenate([rng.uniform(0, 48, (40, 3, 2)).astype(np.float32), slivers])
    pos = np.concatenate([window, np.zeros(window.shape[:2] + (1,), np.float32)], axis=2)
    n = len(pos)
    fixed = np.stack([snap(pos[..., 0]), snap(pos[..., 1])], axis=-1)
    tris = WindowPrimitives(pos, np.ones((n, 3), np.float32), np.ones(n, bool), {}, {}, np.arange(n),
                            pos_fixed=fixed)
    rows = spans(tris, (0, 0, 64, 48))
    grown, helper = quad_coverage(rows)
    lanes, expected_helper = _brute_force_quads(covered(rows))
    assert list(zip(grown.triangle.tolist(), grown.x.tolist(), grown.y.tolist())) == lanes
    assert helper.tolist() == expected_helper
    assert len(lanes) > 4 * len({(t, y >> 1) for t, _, y in lanes})     # some pairs of rows hold many quads


def test_derivatives_on_slivers_match_llvmpipe():
    """Thin triangles, whose quads come in two runs on some pairs of rows, difference like llvmpipe's."""
    fragment = """#version 450 core
    in vec2 uv;
    out vec4 color;
    void main() { color = vec4(dFdx(uv.x) * 4.0, dFdy(uv.y) * 4.0, fwidth(uv.x + uv.y), 1.0); }
    """
    program = pl.Program(VERTEX, fragment)
    triangles = np.array([[-0.95, -0.9, 0.1, 1], [0.95, -0.75, 0.1, 1], [0.97, -0.72, 0.1, 1],
                          [-0.8, 0.2, 0.3, 1], [0.9, 0.35, 0.3, 1], [-0.78, 0.3, 0.3, 1]], np.float32)
    uv = np.array([[0, 0], [1, 0.2], [0.3, 1], [0.5, 0.1], [0.2, 0.9], [1, 1]], np.float32)
    state = pl.RenderState(cull="none")
    fb = pl.Framebuffer(64, 48)
    fb.clear()
    pl.draw(fb, program, {"position": triangles, "uv_in": uv}, {}, state=state)
    ref = reference_draw((64, 48), program, {"position": triangles, "uv_in": uv}, {}, None, "triangles", state)
    assert (fb.color != [0, 0, 0, 255]).any(axis=-1).sum() > 50
    assert np.array_equal(fb.color, ref.color)


def test_vertex_shader_lookups_read_the_base_level():
    vertex = """#version 330 core
    in vec4 position;
    in vec2 uv_in;
    uniform sampler2D tex;
    out vec4 shade;
    void main() { gl_Position = position; shade = texture(tex, uv_in) + textureLod(tex, uv_in, 1.0); }
    """
    fragment = "#version 330 core\nin vec4 shade;\nout vec4 color;\nvoid main() { color = shade * 0.5; }\n"
    program = pl.Program(vertex, fragment)
    rng = np.random.default_rng(3)
    tex = pl.Texture(rng.integers(0, 256, (8, 8, 4), dtype=np.uint8), min_filter="linear_mipmap_linear",
                     mipmaps="generate")
    uv = rng.uniform(-1, 2, (4, 2)).astype(np.float32)
    fb = pl.Framebuffer(8, 8)
    pl.draw(fb, program, {"position": QUAD, "uv_in": uv}, {"tex": tex}, QUAD_INDICES, state=STATE)
    ref = reference_draw((8, 8), program, {"position": QUAD, "uv_in": uv}, {"tex": tex}, QUAD_INDICES,
                         "triangles", STATE).color
    assert np.array_equal(fb.color, ref)


def test_textured_cube_from_an_image_file_matches_llvmpipe(tmp_path):
    """A cube with a texture read from a PNG by OpenImageIO (its top row becomes t = 1)."""
    from tests.meshes_for_tests import textured_cube

    rng = np.random.default_rng(11)
    picture = rng.integers(0, 256, (32, 32, 3), dtype=np.uint8)
    picture[:4] = [255, 0, 0]                                    # a red band at the top of the file
    write_image(tmp_path / "crate.png", picture)
    tex = pl.Texture.from_file(tmp_path / "crate.png", min_filter="linear_mipmap_linear", mipmaps="generate")
    assert tex.format == "rgb8" and (tex.raw[0][0, -1] == [255, 0, 0]).all()   # the file's top row is t = 1
    program = pl.Program(pl.shader_path("better.vert"), pl.shader_path("textured.frag"))
    attributes, indices, uniforms = textured_cube()
    uniforms = {**uniforms, "tex": tex}
    fb = pl.Framebuffer(96, 72)
    fb.clear()
    state = pl.RenderState()
    pl.draw(fb, program, attributes, uniforms, indices, state=state)
    ref = reference_draw((96, 72), program, attributes, uniforms, indices, "triangles", state)
    assert (fb.color != [0, 0, 0, 255]).any(-1).mean() > 0.2
    assert np.array_equal(fb.color, ref.color) and np.array_equal(fb.depth, ref.depth)


# --- bad input ----------------------------------------------------------------

def test_a_sampler_given_no_texture_or_the_wrong_kind_is_named():
    program = pl.Program(VERTEX, FRAGMENT)
    attributes = {"position": QUAD, "uv_in": np.zeros((4, 2), np.float32)}
    fb = pl.Framebuffer(4, 4)
    with pytest.raises(InputError, match=r"uniform 'tex' \(sampler2D\) is not given"):
        pl.draw(fb, program, attributes, {}, QUAD_INDICES)
    with pytest.raises(InputTypeError, match=r"uniform 'tex' is a sampler2D and takes a pipeline.Texture, got int"):
        pl.draw(fb, program, attributes, {"tex": 0}, QUAD_INDICES)
    cube = pl.Texture(np.zeros((6, 4, 4, 4), np.uint8), "cube", min_filter="linear")
    with pytest.raises(InputError, match=r"'tex' is a sampler2D, which samples 2d textures; it was given a cube"):
        pl.draw(fb, program, attributes, {"tex": cube}, QUAD_INDICES)
    cube_program = pl.Program(VERTEX, FRAGMENT.replace("sampler2D", "samplerCube").replace("texture(tex, uv)",
                                                                                          "texture(tex, uv.xyx)"))
    flat = pl.Texture(np.zeros((4, 4, 4), np.uint8), min_filter="linear")
    with pytest.raises(InputError, match=r"'tex' is a samplerCube, which samples cube textures; it was given a 2d"):
        pl.draw(fb, cube_program, attributes, {"tex": flat}, QUAD_INDICES)
    integer = pl.Texture(np.zeros((4, 4), np.int32), min_filter="nearest", mag_filter="nearest")
    with pytest.raises(InputError, match=r"r32i \(use isampler/usampler"):
        pl.draw(fb, program, attributes, {"tex": integer}, QUAD_INDICES)


def test_arrays_of_samplers_name_the_element_given_wrongly():
    fragment = """#version 430 core
uniform sampler2D tex[2][3];
in vec2 uv;
out vec4 color;
void main() { color = texture(tex[1][2], uv); }
"""
    program = pl.Program(VERTEX, fragment)
    attributes = {"position": QUAD, "uv_in": np.zeros((4, 2), np.float32)}
    fb = pl.Framebuffer(4, 4)
    flat = pl.Texture(np.zeros((4, 4, 4), np.uint8), min_filter="linear")
    with pytest.raises(InputError, match=r"uniform 'tex' \(sampler2D\[2\]\[3\]\) is not given"):
        pl.draw(fb, program, attributes, {}, QUAD_INDICES)
    with pytest.raises(InputError, match=r"uniform 'tex\[1\]' is sampler2D\[3\] and takes a sequence of 3, got 2"):
        pl.draw(fb, program, attributes, {"tex": [[flat] * 3, [flat] * 2]}, QUAD_INDICES)
    with pytest.raises(InputTypeError, match=r"uniform 'tex\[0\]\[1\]' is a sampler2D and takes a pipeline.Texture"):
        pl.draw(fb, program, attributes, {"tex": [[flat, 1, flat], [flat] * 3]}, QUAD_INDICES)
    black = pl.Texture(np.zeros((4, 4, 4), np.uint8))            # GL's default min filter, no mipmaps
    with pytest.warns(IncompleteTextureWarning, match=r"uniform 'tex\[1\]\[2\]'"):
        pl.draw(fb, program, attributes, {"tex": [[flat] * 3, [flat, flat, black]]}, QUAD_INDICES)


def test_a_texture_given_to_a_non_sampler_uniform_is_named():
    fragment = "#version 330 core\nuniform vec4 tint;\nout vec4 color;\nvoid main() { color = tint; }\n"
    program = pl.Program(VERTEX, fragment)
    tex = pl.Texture(np.zeros((4, 4), np.uint8), min_filter="linear")
    with pytest.raises(InputTypeError, match=r"uniform 'tint' is a vec4, not a sampler"):
        pl.draw(pl.Framebuffer(4, 4), program, {"position": QUAD, "uv_in": np.zeros((4, 2), np.float32)},
                {"tint": tex}, QUAD_INDICES)


def test_unreadable_image_files_are_named(tmp_path):
    with pytest.raises(ImageFileError, match="no such image file"):
        pl.Texture.from_file(tmp_path / "missing.png")
    broken = tmp_path / "broken.png"
    broken.write_bytes(b"\x89PNG\r\n\x1a\n not really")
    with pytest.raises(ImageFileError, match="broken.png: cannot read image"):
        pl.Texture.from_file(broken)


@pytest.mark.parametrize("kwargs, message", [
    (dict(mipmaps=[np.zeros((3, 4), np.uint8)]), r"mipmaps\[0\] \(level 1\) is 4x3; level 1 of a 8x8 texture must be 4x4"),
    (dict(lod_bias=float("nan")), r"lod_bias must be finite, got nan"),
    (dict(min_lod=float("inf")), r"min_lod must be finite"),
    (dict(min_filter="trilinear"), r"min_filter must be one of nearest, linear, .*got 'trilinear'"),
    (dict(wrap_t="clamp"), r"wrap_t must be one of repeat, mirrored_repeat, clamp_to_edge, clamp_to_border; "
     r"got 'clamp'"),
    (dict(compare_func="less_than"), r"^compare_func must be one of never, less, .*; got 'less_than'"),
    (dict(format="rgba8"), r"data: a 2d texture of format rgba8 takes \(height, width, 4\), got shape \(8, 8\)"),
    (dict(border_color=(1, 2)), r"border_color must be 4 numbers"),
    (dict(target="2D"), None),
    (dict(target="4d"), r"target must be one of 1d, 2d, 3d, cube, 2d_array"),
    (dict(mipmaps="auto"), r"mipmaps must be 'generate', None or a list of levels"),
    (dict(swizzle="rgba"), r"swizzle must be 4 of red, green, blue, alpha, zero, one"),
    (dict(target="rect", wrap_s="repeat"), r"wrap_s must be one of clamp_to_edge, clamp_to_border for a rectangle "
     r"texture; got 'repeat'"),
    (dict(target="rect", min_filter="linear_mipmap_linear"), r"min_filter must be one of nearest, linear for a "
     r"rectangle texture"),
    (dict(target="rect", mipmaps="generate"), r"a rectangle texture has one level: no mipmaps, base_level 0"),
    (dict(swizzle=("red", "green", "blue", "w")), r"swizzle\[3\] must be one of red, .*got 'w'"),
])
def test_bad_texture_state_is_refused_by_name(kwargs, message):
    data = np.zeros((8, 8), np.uint8)
    if message is None:
        assert pl.Texture(data, **kwargs).target == "2d"       # GL's names in any case
        return
    with pytest.raises(InputError, match=message):
        pl.Texture(data, **kwargs)


def test_texel_values_must_fit_the_format():
    with pytest.raises(InputTypeError, match=r"format rgba8 takes integers \(uint8\); got float32"):
        pl.Texture(np.zeros((4, 4, 4), np.float32), format="rgba8")
    with pytest.raises(InputError, match=r"format r8 holds 0..255, got values 0 to 300"):
        pl.Texture(np.array([[0, 300]], np.int64), format="r8")
    with pytest.raises(InputError, match=r"no format for float64 data"):
        pl.Texture(np.zeros((4, 4)))
    with pytest.raises(InputError, match=r"a cube map has 6 faces"):
        pl.Texture(np.zeros((5, 4, 4), np.uint8), "cube")
    with pytest.raises(InputTypeError, match=r"format r16 takes integers \(uint16\); got float32 \(convert "
                       r"normalised floats with \(x \* 65535\)"):
        pl.Texture(np.zeros((4, 4), np.float32), format="r16")
    with pytest.raises(InputError, match=r"format depth_component24 holds 0..16777215, got values 0 to 16777216"):
        pl.Texture(np.array([[0, 2**24]], np.uint32), format="depth_component24")
    with pytest.raises(InputTypeError, match=r"rgb9_e5 takes integers.*GL_UNSIGNED_INT_5_9_9_9_REV"):
        pl.Texture(np.zeros((4, 4), np.float32), format="rgb9_e5")
    with pytest.raises(InputError, match=r"a buffer texture takes one of r8, rg8, rgba8, .*; got rgb8"):
        pl.Texture(np.zeros((4, 3), np.uint8), "buffer")
    with pytest.raises(InputError, match=r"a buffer texture has one level"):
        pl.Texture(np.zeros(8, np.float32), "buffer", mipmaps="generate")
    with pytest.raises(InputError, match=r"mipmaps='generate' is offered for the 8-bit, sRGB and float formats, "
                       r"not rgba16: give the levels"):
        pl.Texture(np.zeros((4, 4, 4), np.uint16), format="rgba16", mipmaps="generate")


def test_the_debugger_follows_a_textured_pixel_through_its_quad():
    """pixel() lists fragments, not helpers; shader_trace runs the pixel's quad, so its texture lookup
    (level chosen from the quad's derivatives) gives the framebuffer's colour."""
    from pipeline.debug.steps import check_draw, pixel, shader_trace
    from pipeline.gl.draw import DrawCall
    from pipeline.gl.framebuffer import to_unorm8
    from tests.meshes_for_tests import textured_cube

    attributes, indices, uniforms = textured_cube()
    rng = np.random.default_rng(5)
    tex = pl.Texture(rng.integers(0, 256, (64, 64, 4), dtype=np.uint8), mipmaps="generate")
    call = DrawCall(pl.Program(pl.shader_path("better.vert"), pl.shader_path("textured.frag")), attributes,
                    {**uniforms, "tex": tex}, indices)
    fb = pl.Framebuffer(96, 72)
    fb.clear()
    trace = call.run(fb, trace=True)
    checked = 0
    for x, y in ((48, 36), (30, 40), (61, 20)):
        history = pixel(trace, x, y)
        if not history.fragments:
            continue
        assert all(step.shaded and step.primitive >= 0 for step in history.fragments)
        assert np.array_equal(history.final, fb.color[y, x])
        traced = shader_trace(call, trace, pixel=(x, y))
        color = np.array(traced[-1].variables["frag_color"], np.float32)
        assert np.array_equal(to_unorm8(color[None])[0], fb.color[y, x])
        checked += 1
    assert checked >= 2
    assert check_draw(call, trace) == []


def test_diff_draw_compares_a_textured_draw_stage_by_stage():
    from pipeline.reference.diff import diff_draw
    from tests.meshes_for_tests import textured_cube

    attributes, indices, uniforms = textured_cube()
    rng = np.random.default_rng(9)
    tex = pl.Texture(rng.integers(0, 256, (16, 16, 4), dtype=np.uint8), mipmaps="generate", wrap_s="mirrored_repeat")
    program = pl.Program(pl.shader_path("better.vert"), pl.shader_path("textured.frag"))
    report = diff_draw((96, 72), program, attributes, {**uniforms, "tex": tex, "uv_scale": [3.0, 2.0]}, indices)
    assert report.passed, str(report)
    assert any(row.stage == "colour" and row.compared == 96 * 72 for row in report.stages)


def test_glsl_1_texture_functions_run_as_their_core_replacements():
    """texture2D, texture2DProj, textureCube... (GLSL 1.x) are compiled as texture, textureProj...; llvmpipe
    compiles the original 1.20 source, and the pictures are the same."""
    vertex = ("#version 120\nattribute vec4 position;\nattribute vec2 uv_in;\nvarying vec2 uv;\n"
              "void main() { gl_Position = position; uv = uv_in; }\n")
    fragment = ("#version 120\nuniform sampler2D tex;\nuniform samplerCube sky;\nvarying vec2 uv;\nvoid main() {\n"
                "    gl_FragColor = texture2D(tex, uv) * 0.5 + texture2DProj(tex, vec3(uv, 2.0)) * 0.25\n"
                "                 + textureCube(sky, vec3(uv, 1.0)) * 0.25;\n}\n")
    program = pl.Program(vertex, fragment)
    rng = np.random.default_rng(12)
    uniforms = {"tex": pl.Texture(rng.integers(0, 256, (16, 16, 4), dtype=np.uint8), mipmaps="generate"),
                "sky": pl.Texture(rng.integers(0, 256, (6, 8, 8, 4), dtype=np.uint8), "cube", min_filter="linear")}
    attributes = {"position": QUAD, "uv_in": np.array([[0, 0], [3, 0], [0, 2], [3, 2]], np.float32)}
    fb = pl.Framebuffer(32, 24)
    fb.clear()
    pl.draw(fb, program, attributes, uniforms, QUAD_INDICES, state=STATE)
    ref = reference_draw((32, 24), program, attributes, uniforms, QUAD_INDICES, "triangles", STATE).color
    assert np.array_equal(fb.color, ref)
    with pytest.raises(pl.PipelineError, match=r"'shadow2D' \(GLSL 1.x\).*write vec4\(texture\(sampler, coord\)\)"):
        pl.Program(vertex, fragment.replace("texture2D(tex, uv)", "shadow2D(tex, vec3(uv, 0.5))"))


@pytest.mark.parametrize("kind", ["png16", "exr"])
def test_a_three_channel_file_of_more_than_8_bits_becomes_rgba32f_with_alpha_one(tmp_path, kind):
    """A 16-bit RGB PNG and a float RGB EXR: float texels (the 16-bit ones over 65535), alpha 1 added, rows
    flipped so the file's top row is t = 1: OpenImageIO's own read of the file, by hand."""
    import OpenImageIO as oiio

    rng = np.random.default_rng(5)
    values = rng.random((6, 5, 3)).astype(np.float32)
    path = tmp_path / ("a.png" if kind == "png16" else "a.exr")
    buf = oiio.ImageBuf(values)
    buf.set_write_format(oiio.UINT16 if kind == "png16" else oiio.FLOAT)
    assert buf.write(str(path))
    stored = oiio.ImageBuf(str(path)).get_pixels(oiio.FLOAT)          # OpenImageIO's values, in [0, 1]
    tex = pl.Texture.from_file(path, min_filter="nearest")
    assert tex.format == "rgba32f"
    (texels,) = tex.raw[0]                                           # one layer
    np.testing.assert_allclose(texels[..., :3], stored[::-1], rtol=0, atol=1e-7)
    assert (texels[..., 3] == 1).all()


@pytest.mark.parametrize("target, limit", [("2d", "GL_MAX_TEXTURE_SIZE"), ("3d", "GL_MAX_3D_TEXTURE_SIZE")])
def test_mip_levels_past_log2_of_llvmpipes_largest_size_are_refused_naming_it(target, limit):
    """llvmpipe's own limit (its GL_MAX_..._SIZE): levels 0 to log2 of it exist, one more is refused, named."""
    from pipeline.reference.context import reference_context

    largest = reference_context().info[limit]
    top = int(np.log2(largest))
    one = np.zeros((1,) * (2 if target == "2d" else 3) + (4,), np.uint8)
    pl.Texture(one, target, mipmaps=[one] * top)                         # levels 0 to top
    with pytest.raises(InputError, match=rf"^mipmaps\[{top}\] \(level {top + 1}\): a {target} texture has levels "
                                         rf"0 to {top} \(log2 of {limit}, {largest}\)"):
        pl.Texture(one, target, mipmaps=[one] * (top + 1))


@pytest.mark.parametrize("target, shape, noun", [("2d", (1, 1, 1), "height"), ("3d", (1, 1, 1, 1), "depth"),
                                                 ("2d_array", (1, 1, 1, 1), "layers")])
def test_a_level_past_llvmpipes_limit_on_its_last_axis_is_refused_naming_the_axis(target, shape, noun):
    """One texel wide, one past llvmpipe's limit on the last axis (a broadcast view: no memory): refused with the
    axis and llvmpipe's limit named."""
    from pipeline.reference.context import reference_context

    name = {"2d": "GL_MAX_TEXTURE_SIZE", "3d": "GL_MAX_3D_TEXTURE_SIZE", "2d_array": "GL_MAX_ARRAY_TEXTURE_LAYERS"}
    limit = reference_context().info[name[target]]
    axis = 0                                                          # (depth or layers, height, width, C) or (h, w, C)
    big = list(shape)
    big[axis] = limit + 1
    data = np.broadcast_to(np.zeros(shape, np.float32), big)
    with pytest.raises(InputError, match=rf"{noun} {limit + 1} is more than {name[target]} \({limit}\)"):
        pl.Texture(data, target, "r32f")


def test_a_level_of_more_texels_than_the_limit_is_refused_with_its_size(monkeypatch):
    import pipeline.textures.texture as texture

    monkeypatch.setattr(texture, "MAX_TEXELS", 6 * 5 - 1)
    with pytest.raises(InputError, match=r"^data: 6x5 is 30 texels, more than the 29 \(2\^28\)"):
        pl.Texture(np.zeros((5, 6, 4), np.uint8))
    pl.Texture(np.zeros((5, 5, 4), np.uint8))                        # 25: within it


def test_mipmaps_of_a_3d_texture_one_texel_wide_halve_its_depth():
    """GL's level count floor(log2(max(w, h, d))) + 1 (8.14.3), and each level the mean of its slices (a box
    filter, exact on this data)."""
    depth = np.arange(8, dtype=np.float32).reshape(8, 1, 1, 1) * 0.125
    tex = pl.Texture(depth, "3d", "r32f", min_filter="linear_mipmap_linear", mipmaps="generate")
    assert tex.levels == 4
    for k, level in enumerate(tex.raw):
        np.testing.assert_allclose(level.reshape(-1), depth.reshape(-1, 2 ** k).mean(axis=1), rtol=1e-6)


@pytest.mark.parametrize("fmt", ["r32i", "r32ui"])
def test_an_integer_border_colour_takes_its_formats_range_and_no_more(fmt):
    """glTexParameterIiv for a signed format, glTexParameterIuiv for an unsigned one: NumPy's int32 / uint32."""
    info = np.iinfo(np.int32 if fmt == "r32i" else np.uint32)
    data = np.zeros((2, 2), np.int32 if fmt == "r32i" else np.uint32)
    edge = pl.Texture(data, format=fmt, min_filter="nearest", mag_filter="nearest",
                      border_color=(info.min, info.max, 0, 1))
    assert edge.border_color.tolist() == [info.min, info.max, 0, 1]
    for bad in (info.min - 1, info.max + 1):
        with pytest.raises(InputError, match=rf"whole numbers in \[{info.min}, {info.max}\]"):
            pl.Texture(data, format=fmt, min_filter="nearest", mag_filter="nearest", border_color=(bad, 0, 0, 1))


def test_array_data_without_a_component_axis_is_one_component_layer_by_layer():
    """(layers, height, width) uint8 data of a 2d_array texture, width 2: three 4 x 2 layers of r8, not rg8."""
    tex = pl.Texture(np.zeros((3, 4, 2), np.uint8), "2d_array", min_filter="nearest")
    assert tex.format == "r8" and tex.layers == 3 and tuple(tex.size(0)[:2]) == (2, 4)


def test_a_vertex_shaders_implicit_lookup_reads_the_base_level_as_llvmpipe_does():
    """texture() in a vertex shader has no derivatives: level of detail 0, the base level (GL 4.6 8.14.1), even
    with mipmaps whose levels differ; each vertex's colour, passed flat, is llvmpipe's."""
    rng = np.random.default_rng(9)
    levels = [rng.integers(0, 256, (8 >> k, 8 >> k, 4), dtype=np.uint8) for k in range(4)]
    tex = pl.Texture(levels[0], min_filter="nearest_mipmap_nearest", mag_filter="nearest", mipmaps=levels[1:],
                     base_level=1)
    vs = ("in vec4 pos;\nuniform sampler2D tex;\nflat out vec4 v_col;\n"
          "void main() { gl_Position = pos; v_col = texture(tex, pos.xy * 0.5 + 0.5); }")
    fs = "flat in vec4 v_col;\nout vec4 c;\nvoid main() { c = v_col; }"
    program = pl.Program(vs, fs)
    pos = np.array([[-0.9, -0.9, 0, 1], [0.9, -0.7, 0, 1], [0.1, 0.9, 0, 1],
                    [-0.2, 0.3, 0, 1], [0.8, 0.8, 0, 1], [-0.9, 0.95, 0, 1]], np.float32)
    state = pl.RenderState(cull="none", depth_test=None)
    fb = pl.Framebuffer(16, 16)
    fb.clear((0, 0, 0, 1))
    pl.draw(fb, program, {"pos": pos}, {"tex": tex}, state=state)
    ref = reference_draw((16, 16), program, {"pos": pos}, {"tex": tex}, state=state)
    assert len(np.unique(fb.color.reshape(-1, 4), axis=0)) > 2 and np.array_equal(fb.color, ref.color)


def test_a_fragment_shader_run_without_quads_reads_the_base_level():
    """Shader.run without quads has no derivatives: texture() takes level of detail 0, the base level, however far
    apart neighbouring invocations' coordinates are; each invocation reads the texel it names (worked out by hand)."""
    rng = np.random.default_rng(12)
    levels = [rng.integers(0, 256, (8 >> k, 8 >> k, 4), dtype=np.uint8) for k in range(4)]
    tex = pl.Texture(levels[0], min_filter="nearest_mipmap_nearest", mag_filter="nearest", mipmaps=levels[1:],
                     base_level=1)
    row, column = rng.integers(0, 4, 16), rng.integers(0, 4, 16)      # texel centres of level 1 (4x4), scattered
    uv = np.stack([(column + 0.5) / 4, (row + 0.5) / 4], axis=1).astype(np.float32)
    out = pl.Program(VERTEX, FRAGMENT).fragment.run({"uv": uv}, {"tex": tex})
    assert np.array_equal(np.rint(out["color"] * 255), levels[1][row, column])

"""Texture instructions in compiled shaders (pipeline.glsl.compiled.images): the executor's bits.

The texture corpus's fragment shaders run on the draw's own fragments
(``shade_fragments``, quads, llvmpipe's SIMD vectors) once on the executor and
once as kernels: colours, depths and discards identical bit for bit. Each
kernel is a Numba compile of seconds on a fresh machine, so the suite runs
a slice (2D RGBA8 and sRGB8 with mipmaps and every filter, a cube map, a
shadow lookup, texelFetch, gathers, offsets, queries, explicit and
gradient LOD); ``PIPELINE_ENGINE_CORPUS=all`` runs every case. How many
corpus shaders compile is asserted (generating a kernel's source is quick),
so a regression in coverage fails here.
"""

from __future__ import annotations

import collections
import os
import warnings
import zlib

import numpy as np
import pytest

from pipeline import Framebuffer, Program, RenderState, Texture, draw
from pipeline.gl.stages.fragment import shade_fragments
from pipeline.glsl.compiled import kernels
from pipeline.glsl.shader import compile_shader
from pipeline.textures.texture import IncompleteTextureWarning
from tests.textures.test_texture_corpus import CASES, SIZE, grid
from tests.textures.texture_corpus import VERTEX

pytestmark = pytest.mark.skipif(not kernels.available(), reason="Numba is not installed")

ALL = os.environ.get("PIPELINE_ENGINE_CORPUS") == "all"
# The corpus shaders that fall back, by reason: what the kernel cannot do yet (each reason's test below).
FALLBACKS: dict[str, int] = {}
SAMPLE = ("wrap-repeat-linear-16x8-rgba8", "filter-srgb8_alpha8-linear_mipmap_linear", "filter-rg8-linear_mipmap_linear",
          "cube-rgba8-linear_mipmap_linear", "function-offset-rgba8", "function-fetch-offset-rgba8",
          "function-grad-rgba8", "function-gather-rgba8", "shadow-less", "function-size-rgba8", "sampler-array-per-quad",
          "sampler-struct-array-member")


def _bits(a: np.ndarray) -> np.ndarray:
    return a.view(np.uint32) if a.dtype == np.float32 else a


def test_corpus_coverage():
    """Every corpus shader but the named fallbacks compiles (its kernel's source is generated)."""
    reasons = collections.Counter(Program(VERTEX, case.fragment).fragment.engine_reason for case in CASES)
    compiled = reasons.pop("compiled to native code (Numba)", 0)
    print(f"texture corpus: {compiled} of {len(CASES)} fragment shaders compiled; fall back: {dict(reasons)}")
    assert dict(reasons) == FALLBACKS
    assert compiled == len(CASES) - sum(FALLBACKS.values())


def _cases() -> list:
    return CASES if ALL else [c for c in CASES if c.id in SAMPLE]


def test_sample_names_exist():
    assert set(SAMPLE) <= {c.id for c in CASES}


@pytest.mark.parametrize("case", _cases(), ids=lambda c: c.id)
def test_corpus_draws_on_both_shader_engines(case):
    rng = np.random.default_rng(zlib.crc32(case.id.encode()))
    program = Program(VERTEX, case.fragment)
    fs = program.fragment
    if fs.engine != "compiled":
        pytest.skip(fs.engine_reason)                  # counted by test_corpus_coverage
    attributes, indices = grid(rng, case.scale)
    uniforms = case.make_uniforms()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", IncompleteTextureWarning)
        trace = draw(Framebuffer(*SIZE), program, attributes, uniforms, indices,
                     state=RenderState(depth_test=None, cull="none"), trace=True)
    assert trace.fragments
    for fragments in trace.fragments:
        a = shade_fragments(fragments, fs, uniforms)
        b = shade_fragments(fragments, fs, uniforms, engine="compiled")
        np.testing.assert_array_equal(a.discarded, b.discarded)
        np.testing.assert_array_equal(_bits(a.color), _bits(b.color))
        np.testing.assert_array_equal(_bits(np.asarray(a.depth)), _bits(np.asarray(b.depth)))
    assert fs.engine == "compiled", fs.engine_reason          # its kernel ran: a refused one gives the executor's bits


QUAD_VERTEX = """#version 330 core
in vec2 position;
out vec2 uv;
void main() { gl_Position = vec4(position, 0.0, 1.0); uv = (position * 0.5 + 0.5) * vec2(3.0, 2.5); }
"""
QUAD_FRAGMENT = """#version 330 core
uniform sampler2D tex;
in vec2 uv;
out vec4 color;
void main() {
    vec2 c = uv * 1.25;
    vec4 t = texture(tex, c);
    float edge = fwidth(t.g + c.x);          // a derivative of a looked-up value: taken at a split
    color = vec4(t.rgb * 0.75 + edge, t.a);
}
"""


def test_a_compiled_draw_gives_the_executors_frame(monkeypatch):
    """A textured quad drawn by the compiled chain with kernels (PIPELINE_SHADER_ENGINE=compiled): the
    framebuffer of the executor's draw, bit for bit."""
    monkeypatch.setenv("PIPELINE_SHADER_ENGINE", "compiled")
    rng = np.random.default_rng(1)
    tex = Texture(rng.integers(0, 256, (32, 32, 4), dtype=np.uint8), min_filter="linear_mipmap_linear",
                  mipmaps="generate")
    program = Program(QUAD_VERTEX, QUAD_FRAGMENT)
    assert program.fragment.engine == "compiled", program.fragment.engine_reason
    quad = {"position": np.array([[-1, -1], [1, -1], [-1, 1], [1, 1]], np.float32)}
    indices = np.array([0, 1, 2, 2, 1, 3], np.uint32)
    state = RenderState(depth_test=None, cull="none")
    frames = []
    for engine in ("numpy", "compiled"):
        fb = Framebuffer(40, 24)
        draw(fb, program, quad, {"tex": tex}, indices, state=state, engine=engine)
        frames.append(fb.color.copy())
    np.testing.assert_array_equal(frames[0], frames[1])
    assert frames[0].any()
    assert program.fragment.engine == "compiled", program.fragment.engine_reason        # and it did not fall back


SELECTIONS = """#version 330 core
in vec2 uv;
uniform sampler2D t;
uniform bool use_it;
out vec4 o;
void main() {
    vec2 c = uv * 2.0;
    float k = 0.5;
    if (use_it) { o = texture(t, c); o.x += c.y; }          // implicit LOD: a selection on a uniform
    else o = vec4(c, 1.0, 0.0);
    if (uv.x > 0.0) { k = 2.0; o += textureLod(t, c, 1.5); }  // explicit: any selection
    else o += texelFetch(t, ivec2(3, 4), 1) * k;
    o.z += k;
}
"""


def test_lookups_in_selections_give_the_executors_bits():
    """Splits inside selections: a uniform one for implicit LOD, a varying one for explicit lookups (the
    invocations that skip it are not the executor's lanes, which a texture whose lookups depend on llvmpipe's
    vectors notices: that one runs on the executor)."""
    shader = compile_shader(SELECTIONS, "fragment")
    assert shader.engine == "compiled", shader.engine_reason
    assert [s.conditional for s in shader.kernel.plan.splits] == [False, True, True]
    rng = np.random.default_rng(3)
    uv = rng.uniform(-2, 2, (256, 2)).astype(np.float32)
    for state in ({}, {"min_filter": "nearest_mipmap_linear", "mag_filter": "linear"}):
        tex = Texture(rng.integers(0, 256, (16, 16, 4), dtype=np.uint8), mipmaps="generate", **state)
        for use in (True, False):
            a = shader.run({"uv": uv}, {"t": tex, "use_it": use}, quads=True)
            b = shader.run({"uv": uv}, {"t": tex, "use_it": use}, quads=True, engine="compiled")
            np.testing.assert_array_equal(a["o"].view(np.uint32), b["o"].view(np.uint32))
    assert shader.engine == "compiled", shader.engine_reason              # the kernel ran, each time


PASSED_THROUGH = """#version 330 core
in vec2 st;
in vec2 uv;
in vec3 w;
uniform sampler2D t;
out vec4 o;
out vec4 p;
out vec4 q;
void main() {
    o = texture(t, uv);                   // an input as it is: the lookup reads its rows, no copy
    vec4 a = texture(t, st.yx);           // not as it is: copied
    o += textureLod(t, w.xy, 1.0);        // part of one: copied
    if (w.z > 0.0) p = a * w.x;           // p set after the lookups only, on some invocations
    LAST
}
"""


@pytest.mark.parametrize("last, results", [
    ("q = texture(t, uv * 0.5);", [2]),                                        # q is the last lookup's result
    ("vec4 r = texture(t, uv * 0.5); if (w.y > 0.5) return; q = r;", []),    # not where a return comes between
    ("vec4 r = texture(t, uv * 0.5); q = r * 2.0;", []),
])
def test_lookups_of_inputs_as_they_are_and_outputs_set_after_them_give_the_executors_bits(last, results):
    """A lookup whose coordinates are an input unchanged reads the input's own rows; an output not yet
    written at a lookup starts again from its initial value after it rather than being kept across (the
    kernel's segments); an output that is the last lookup's result is that result's array. The executor's
    bits, discarded invocations included, on the compiled engine throughout."""
    shader = compile_shader(PASSED_THROUGH.replace("LAST", last), "fragment")
    assert shader.engine == "compiled", shader.engine_reason
    assert [bool(s.from_inputs) for s in shader.kernel.plan.splits] == [True, False, False, False]
    assert shader.kernel.plan.results == results
    rng = np.random.default_rng(5)
    inputs = {"st": rng.uniform(-2, 2, (256, 2)).astype(np.float32), "uv": rng.uniform(-2, 2, (256, 2)).astype(np.float32),
              "w": rng.uniform(-2, 2, (256, 3)).astype(np.float32)}
    tex = Texture(rng.integers(0, 256, (16, 16, 4), dtype=np.uint8), mipmaps="generate", min_filter="linear_mipmap_linear")
    a = shader.run(inputs, {"t": tex}, quads=True)
    b = shader.run(inputs, {"t": tex}, quads=True, engine="compiled")
    np.testing.assert_array_equal(a.discarded, b.discarded)
    for name in ("o", "p", "q"):
        np.testing.assert_array_equal(a[name].view(np.uint32), b[name].view(np.uint32), err_msg=name)
    assert shader.engine == "compiled", shader.engine_reason


@pytest.mark.parametrize("fmt", ["rgba8", "rgba32f"])
def test_an_explicit_lookup_in_a_varying_selection_of_a_texture_reading_vectors_gives_the_executors_bits(fmt):
    """textureLod alone in a selection on varying values, its lod on both sides of magnification, of a texture
    whose filters differ (min nearest, mag linear): in llvmpipe's vector the lanes that skip the selection still
    count, so the executor runs it; the kernel's zeros for those lanes would make vectors mixed that are not."""
    shader = compile_shader("#version 330 core\nin vec2 uv;\nuniform sampler2D t;\nout vec4 o;\n"
                            "void main() { o = vec4(0.25); if (uv.x > 0.0) o = textureLod(t, uv, uv.y * 2.0); }\n",
                            "fragment")
    rng = np.random.default_rng(47)
    uv = rng.uniform(-2, 2, (1024, 2)).astype(np.float32)
    uv[:, 1] = np.abs(uv[:, 1]) + np.float32(0.01)          # every lane minified: its vector is not mixed
    data = (rng.integers(0, 256, (16, 16, 4), dtype=np.uint8) if fmt == "rgba8"
            else rng.uniform(0, 1, (16, 16, 4)).astype(np.float32))
    for min_filter in ("nearest_mipmap_linear", "nearest_mipmap_nearest"):
        tex = Texture(data, mipmaps="generate", min_filter=min_filter, mag_filter="linear", wrap_s="mirrored_repeat")
        a = shader.run({"uv": uv}, {"t": tex}, quads=True)
        b = shader.run({"uv": uv}, {"t": tex}, quads=True, engine="compiled")
        np.testing.assert_array_equal(a["o"].view(np.uint32), b["o"].view(np.uint32))
    assert shader.engine == "compiled", shader.engine_reason


# --- what falls back, and why --------------------------------------------------------------------

@pytest.mark.parametrize("declarations, body, reason", [
    ("uniform sampler2D t;", "if (uv.x > 0.5) o = texture(t, uv);",
     "a texture instruction inside a selection on varying values not compiled"),
    ("uniform sampler2D t;", "if (uv.x > 0.5) o.xy = textureQueryLod(t, uv);",      # implicit LOD too (GLSL 4.00)
     "a texture instruction inside a selection on varying values not compiled"),
    ("uniform sampler2D t;", "for (int k = 0; k < 2; k++) o += textureLod(t, uv, float(k));",
     "a texture instruction inside a loop or switch not compiled"),
    ("uniform sampler2D t;\nvec4 g(vec2 p) { if (p.x > 1.0) return vec4(0.5); return textureLod(t, p, 0.0); }",
     "o = g(uv);", "a texture instruction after a discard or return not compiled"),
    ("uniform sampler2D t;", "if (uv.x > 0.5) discard; o = texture(t, uv);",
     "a texture instruction after a discard or return not compiled"),
    ("struct L { sampler2D map; float k; };\nuniform L l[2];\nvec4 f(L x) { return texture(x.map, uv); }",
     "o = f(l[1]) * l[0].k;", "a sampler reached through a pointer to part of a struct not compiled"),
])
def test_fallback_reasons(declarations, body, reason):
    version = "400" if "textureQueryLod" in body else "330"
    source = (f"#version {version} core\nin vec2 uv;\n{declarations}\nout vec4 o;\n"
              f"void main() {{ o = vec4(0.0); {body} }}\n")
    shader = compile_shader(source, "fragment")
    assert shader.engine == "numpy"
    assert shader.engine_reason == reason


# --- the native 8-bit sampler against the executor's ----------------------------------------------

def _quads(rng: np.random.Generator, n: int) -> np.ndarray:
    """n quads of coordinates: each a random place, scale (magnified to minified by 2^6) and rotation."""
    centre = rng.uniform(-3, 3, (n, 1, 2))
    scale = 2.0 ** rng.uniform(-9, 1, (n, 1, 1))
    angle = rng.uniform(0, 2 * np.pi, (n, 1))
    x = np.stack([np.cos(angle), np.sin(angle)], -1) * scale
    y = np.stack([-np.sin(angle), np.cos(angle)], -1) * scale * rng.uniform(0.5, 2, (n, 1, 1))
    corner = np.array([[0, 0], [1, 0], [0, 1], [1, 1]], np.float64)[None]
    coords = centre + corner[..., :1] * x + corner[..., 1:] * y
    coords[: n // 8] = np.round(coords[: n // 8] * 64) / 64           # texel centres and edges exactly
    return coords.reshape(-1, 2).astype(np.float32)


@pytest.mark.parametrize("min_filter", ["nearest", "linear", "nearest_mipmap_nearest", "linear_mipmap_nearest",
                                        "nearest_mipmap_linear", "linear_mipmap_linear"])
def test_native_8_bit_sampler_gives_the_executors_bits(min_filter):
    """pipeline.glsl.compiled.sampler8 against pipeline.textures.sampling.sample: every mag filter, wrap
    mode pair, size a power of two or not, format, LOD state (llvmpipe's three level paths) and swizzle."""
    from pipeline.glsl.compiled import sampler8

    rng = np.random.default_rng(len(min_filter))
    coords = _quads(rng, 1024)
    states = [{}, {"lod_bias": 0.7}, {"min_lod": 0.5, "max_lod": 2.25}, {"min_lod": 1.5, "max_lod": 1.5},
              {"base_level": 1, "max_lod": 3.0}, {"lod_bias": -1.3, "swizzle": ("blue", "one", "red", "zero")}]
    for k, (size, fmt) in enumerate([((16, 16), "rgba8"), ((13, 7), "rg8"), ((32, 8), "r8"), ((9, 16), "rgba8")]):
        components = {"r8": 1, "rg8": 2, "rgba8": 4}[fmt]
        data = rng.integers(0, 256, (size[1], size[0], components), dtype=np.uint8)
        for mag in ("nearest", "linear"):
            for wraps in (("repeat", "repeat"), ("clamp_to_edge", "repeat"), ("repeat", "clamp_to_edge"),
                          ("clamp_to_edge", "clamp_to_edge")):
                state = states[(k + len(mag) + len(wraps[0])) % len(states)]
                tex = Texture(data if components > 1 else data[..., 0], format=fmt, min_filter=min_filter,
                              mag_filter=mag, wrap_s=wraps[0], wrap_t=wraps[1], mipmaps="generate", **state)
                assert sampler8.handles(tex, len(coords))
                ours = sampler8.sample(tex, coords)
                assert ours is not None
                np.testing.assert_array_equal(ours.view(np.uint32), sampler8.numpy_sample(tex, coords).view(np.uint32),
                                              err_msg=f"{size} {fmt} {mag} {wraps} {state}")


def test_native_8_bit_sampler_leaves_nan_and_huge_coordinates_to_numpy():
    from pipeline.glsl.compiled import sampler8

    tex = Texture(np.zeros((8, 8, 4), np.uint8), min_filter="linear")
    for bad in (np.nan, np.inf, 1e9):
        for lanes, at in ((8, 5), (3 * sampler8.BLOCK + 8, 3 * sampler8.BLOCK + 6)):   # in the first block, a later one
            coords = np.full((lanes, 2), 0.5, np.float32)
            coords[at, at % 2] = bad
            assert sampler8.sample(tex, coords) is None, (bad, at)


def _screen(width: int, height: int, scale: float, slant: float) -> np.ndarray:
    """The quads (TL, TR, BL, BR) of a width x height screen mapped onto the texture: a flat quad (slant 0:
    every quad the same level, whole blocks of lanes alike, the sampler's fast case) or a floor seen at a
    slant (runs of quads sharing a level, which changes down the screen and within some blocks)."""
    x, y = np.meshgrid(np.arange(width) + 0.5, np.arange(height) + 0.5)
    depth = 1 + slant * y / height
    coords = np.stack([x / width * scale / depth, y / height * scale / depth], -1)
    quads = coords.reshape(height // 2, 2, width // 2, 2, 2).transpose(0, 2, 1, 3, 4)
    return np.ascontiguousarray(quads.reshape(-1, 2), np.float32)


@pytest.mark.parametrize("min_filter", ["nearest", "linear", "linear_mipmap_nearest", "nearest_mipmap_linear",
                                        "linear_mipmap_linear"])
def test_native_8_bit_sampler_on_blocks_of_quads_sharing_their_level(min_filter):
    """Screens whose quads share their level over whole blocks of lanes, or over runs that change within a
    block, minified and magnified, with the lanes ending part-way through a block: the executor's bits."""
    from pipeline.glsl.compiled import sampler8

    rng = np.random.default_rng(7)
    tex = Texture(rng.integers(0, 256, (64, 64, 4), dtype=np.uint8), min_filter=min_filter, mipmaps="generate")
    for width, height, scale, slant in ((200, 36, 6.0, 0.0), (200, 36, 3.0, 4.0), (132, 18, 0.4, 0.0),
                                        (132, 18, 0.4, 9.0), (64, 64, 1.0, 0.0)):
        coords = _screen(width, height, scale, slant)
        ours = sampler8.sample(tex, coords)
        assert ours is not None
        np.testing.assert_array_equal(ours.view(np.uint32), sampler8.numpy_sample(tex, coords).view(np.uint32),
                                      err_msg=f"{width}x{height} scale {scale} slant {slant}")


def test_native_8_bit_sampler_where_a_magnified_quad_starts_a_block_of_minified_ones():
    """Blocks of minified quads, the second and third block led by one magnified quad (mag linear, min nearest:
    the one quad filtered linearly, the others nearest, both on the base level): the lanes of a block are set
    again where its quads differ from those of the block before, however alike the other quads are."""
    from pipeline.glsl.compiled import sampler8

    rng = np.random.default_rng(282)
    corner = np.array([[0, 0], [1, 0], [0, 1], [1, 1]], np.float32)
    quads = 3 * sampler8.BLOCK // 4
    scales = np.full(quads, 0.3, np.float32)            # texture coordinates a pixel: 4.8 texels, minified
    scales[sampler8.BLOCK // 4] = scales[sampler8.BLOCK // 2] = 0.01     # magnified
    centres = rng.uniform(0, 1, (quads, 1, 2)).astype(np.float32)
    coords = np.ascontiguousarray((centres + corner[None] * scales[:, None, None]).reshape(-1, 2), np.float32)
    tex = Texture(rng.integers(0, 256, (16, 16, 4), dtype=np.uint8), min_filter="nearest", mag_filter="linear")
    ours = sampler8.sample(tex, coords)
    assert ours is not None
    np.testing.assert_array_equal(ours.view(np.uint32), sampler8.numpy_sample(tex, coords).view(np.uint32))

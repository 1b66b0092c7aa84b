"""The compiled engine (pipeline.gl.compiled) against the NumPy stages: random draws, the same bits.

Every draw runs twice, ``engine="numpy"`` and ``engine="compiled"``, into
framebuffers cleared alike: colour and depth must be identical bit for bit,
and the counts equal. Modes, interpolation qualifiers, depth tests and
blending, gl_FragCoord, NaN/inf and huge coordinates and many chunks are
drawn by hypothesis (``PIPELINE_FUZZ_EXAMPLES`` cases; ``make fuzz`` runs
thousands).
"""

from __future__ import annotations

import os
import warnings
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import pipeline.gl.draw
from pipeline import Blend, Framebuffer, Program, RenderState, draw
from pipeline.errors import InputError
from pipeline.gl.compiled import available, engine
from pipeline.gl.stages import interpolate as numpy_stage
from pipeline.gl.stages.quads import needs_quads
from tests.textures.test_texture_corpus import CASES as CORPUS_CASES
from tests.textures.test_texture_corpus import SIZE as CORPUS_SIZE
from tests.textures.test_texture_corpus import grid as corpus_grid
from tests.textures.texture_corpus import VERTEX as CORPUS_VERTEX

pytestmark = pytest.mark.skipif(not available(), reason="Numba is not installed")

EXAMPLES = int(os.environ.get("PIPELINE_FUZZ_EXAMPLES", "40"))
fuzz = settings(max_examples=EXAMPLES, deadline=None, derandomize="PIPELINE_FUZZ_EXAMPLES" not in os.environ)

VERTEX = """#version 330 core
in vec4 p;
in vec3 a;
out vec3 smooth_v;
noperspective out vec2 screen_v;
flat out vec3 flat_v;
out float single;
void main() {
    gl_Position = p;
    gl_PointSize = 3.0;
    smooth_v = a;
    screen_v = a.yz * 2.0;
    flat_v = a.zxy;
    single = a.x - a.y;
}
"""
FRAGMENT = """#version 330 core
in vec3 smooth_v;
noperspective in vec2 screen_v;
flat in vec3 flat_v;
in float single;
out vec4 o;
void main() {
    o = vec4(smooth_v.x + flat_v.y, screen_v.y * single, {z}, 0.5 + 0.25 * smooth_v.z);
}
"""
PROGRAMS = {z: Program(VERTEX, FRAGMENT.replace("{z}", z)) for z in ("gl_FragCoord.z", "gl_FragCoord.x / 64.0", "0.5")}
MODES = ("triangles", "triangle_strip", "lines", "line_strip", "points")

coordinate = st.one_of(st.floats(-1.5, 1.5, width=32), st.floats(-40, 40, width=32),
                       st.sampled_from([0.0, -0.0, 1e-30, 1e30, float("inf"), float("nan")]))


@st.composite
def draws(draw_from):
    n = draw_from(st.integers(3, 30))
    xyz = np.array(draw_from(st.lists(coordinate, min_size=3 * n, max_size=3 * n)), np.float32).reshape(n, 3)
    w = np.array(draw_from(st.lists(st.one_of(st.floats(0.0625, 4, width=32), st.sampled_from([1.0, -1.0, 0.0])),
                                    min_size=n, max_size=n)), np.float32)[:, None]
    values = np.array(draw_from(st.lists(st.floats(-4, 4, width=32), min_size=3 * n, max_size=3 * n)),
                      np.float32).reshape(n, 3)
    state = RenderState(depth_test=draw_from(st.sampled_from([None, "less", "lequal", "greater"])),
                        cull=draw_from(st.sampled_from(["none", "back", "front"])),
                        blend=draw_from(st.sampled_from([None, Blend(), Blend("one", "one", equation_rgb="max")])),
                        color_mask=draw_from(st.sampled_from([(True,) * 4, (True, False, True, False)])),
                        depth_write=draw_from(st.booleans()), line_width=draw_from(st.sampled_from([1.0, 3.0])))
    with np.errstate(invalid="ignore", over="ignore"):                  # inf * 0: a NaN coordinate, as meant
        p = np.concatenate([xyz * np.abs(w), w], 1)
    return (draw_from(st.sampled_from(sorted(PROGRAMS))), {"p": p, "a": values},
            draw_from(st.sampled_from(MODES)), state, draw_from(st.sampled_from([200_000, 37])))


def _both(program, attributes, mode, state, size=(64, 48), **kwargs):
    images = []
    for name in ("numpy", "compiled"):
        fb = Framebuffer(*size)
        fb.clear((0.1, 0.2, 0.3, 1.0))
        out = draw(fb, program, attributes, mode=mode, state=state, engine=name, **kwargs)
        images.append((fb.color.copy(), fb.depth.copy(), dict(out.counts)))
    return images


@fuzz
@given(draws())
def test_random_draws_are_the_same_bits_on_both_engines(case):
    z, attributes, mode, state, chunk = case
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(pipeline.gl.draw, "CHUNK_FRAGMENTS", chunk)        # one chunk, or many in worker threads
        (color_a, depth_a, counts_a), (color_b, depth_b, counts_b) = _both(PROGRAMS[z], attributes, mode, state)
    assert np.array_equal(color_a, color_b)
    assert np.array_equal(depth_a.view(np.uint32), depth_b.view(np.uint32))
    assert counts_a == counts_b


def test_scenes_render_the_same_bits_on_both_engines(monkeypatch):
    """Lit and textured meshes, perspective, many triangles, through PIPELINE_ENGINE as a user would set it."""
    import pipeline as pl

    for name in ("default.toml", "textured.toml"):
        scene = pl.load_scene(pl.scene_path(name))
        frames = []
        for chosen in ("numpy", "compiled"):
            monkeypatch.setenv("PIPELINE_ENGINE", chosen)
            frame = pl.render(scene, size=(240, 180))
            frames.append((frame.framebuffer.color.copy(), frame.framebuffer.depth.view(np.uint32).copy()))
        assert np.array_equal(frames[0][0], frames[1][0]) and np.array_equal(frames[0][1], frames[1][1]), name
        assert len(np.unique(frames[0][0].reshape(-1, 4), axis=0)) > 100


def test_the_evaluator_alone_is_the_numpy_one_bit_for_bit(rng):
    """Plane evaluation over planes of every magnitude, zero 1/w planes (inf) and both depth settings."""
    from pipeline.gl.compiled import interpolate as compiled_stage

    planes = (rng.normal(size=(3, 9, 40)) * rng.choice([1e-30, 1e-3, 1.0, 1e3, 1e30], size=(3, 9, 40))).astype(np.float32)
    planes[:, 1, 7] = 0
    t = np.sort(rng.integers(0, 40, 5000))
    x, y = rng.integers(0, 4096, 5000).astype(np.int32), rng.integers(0, 4096, 5000).astype(np.int32)
    layout = [numpy_stage.Column("a", 2, 3, True, (3,), np.dtype(np.float32)),
              numpy_stage.Column("b", 5, 2, False, (2,), np.dtype(np.float32)),
              numpy_stage.Column("m", 7, 2, True, (2,), np.dtype(np.float32))]
    for depth in (True, False):
        ours, twin = (module.plane_values(planes, t, x, y, layout, depth) for module in (numpy_stage, compiled_stage))
        for a, b in [(ours.oow, twin.oow), (ours.w, twin.w), *[(ours.varyings[k], twin.varyings[k]) for k in "abm"]]:
            assert a.shape == b.shape and np.array_equal(a.view(np.uint32), b.view(np.uint32))
        assert (ours.z is None) == (twin.z is None) and (ours.z is None or np.array_equal(ours.z, twin.z))


def test_the_engine_is_chosen_once_and_says_why(monkeypatch):
    assert engine("numpy") == ("numpy", "asked for (engine=numpy)")
    monkeypatch.setattr("pipeline.gl.compiled.loaded", lambda: False)
    assert engine("auto", pixels=1920 * 1080) == ("compiled", "a big draw")
    assert engine("auto", primitives=100_000) == ("compiled", "a big draw")
    assert engine("auto", pixels=64 * 48, primitives=12)[0] == "numpy"
    monkeypatch.setattr("pipeline.gl.compiled.loaded", lambda: True)
    assert engine("auto", pixels=64 * 48, primitives=12) == ("compiled", "the compiled kernels are loaded")
    monkeypatch.setenv("PIPELINE_ENGINE", "numpy")
    assert engine() == ("numpy", "asked for (PIPELINE_ENGINE=numpy)")
    monkeypatch.setenv("PIPELINE_ENGINE", "fast")
    with pytest.raises(ValueError, match="PIPELINE_ENGINE must be one of auto, numpy, compiled, got 'fast'"):
        engine()
    monkeypatch.setattr("pipeline.gl.compiled.available", lambda: False)
    assert engine("auto") == ("numpy", "Numba is not installed")
    with pytest.raises(ValueError, match="engine=compiled needs Numba"):
        engine("compiled")


def test_colour_conversion_and_writes_are_the_numpy_ones_bit_for_bit(rng):
    """8-bit conversion of colours of every kind (NaN, negative, over 1, exact halves of a step) and the
    writes through masks and blending, fragment by fragment against the NumPy stage's layers."""
    from pipeline.gl.compiled import per_fragment as compiled_stage
    from pipeline.gl.stages import per_fragment as numpy_stage

    n = 4000
    color = rng.choice(np.array([np.nan, -1.0, -0.0, 0.0, 0.5 / 255, 1.5 / 255, 0.5, 254.5 / 255, 1.0, 2.0,
                                 np.inf], np.float32), size=(n, 4))
    color[: n // 2] = rng.random((n // 2, 4)).astype(np.float32)
    x, y = rng.integers(0, 16, n).astype(np.int32), rng.integers(0, 8, n).astype(np.int32)   # many per pixel
    keep = rng.random(n) < 0.7
    for state in (RenderState(), RenderState(blend=Blend()), RenderState(color_mask=(False, True, True, False)),
                  RenderState(blend=Blend("dst_color", "one_minus_src_alpha", equation_rgb="reverse_subtract"))):
        fbs = []
        for module in (numpy_stage, compiled_stage):
            fb = Framebuffer(16, 8)
            fb.clear((0.2, 0.4, 0.6, 0.8))
            writes = module.color_writes(fb, x, y, color, keep)
            module.write_colors(fb, writes, state)
            fbs.append((writes, fb.color))
        (a, color_a), (b, color_b) = fbs
        assert np.array_equal(a.pixel, b.pixel) and np.array_equal(a.src, b.src)
        assert np.array_equal(color_a, color_b), state


def test_the_depth_test_is_the_numpy_one_bit_for_bit(rng):
    """Fragments many to a pixel, depths in and out of the depth range (NaN, signed zeros), every function,
    writes on and off: which pass and the depth buffer after, fragment by fragment against the NumPy stage's."""
    from pipeline.gl.compiled import per_fragment as compiled_stage
    from pipeline.gl.stages import per_fragment as numpy_stage
    from pipeline.gl.state import DEPTH_FUNCS

    n = 3000
    z = rng.choice(np.array([np.nan, -0.0, 0.0, 0.25, 0.5, 1.0, 1.5, -0.5], np.float32), n)
    z[: n // 2] = rng.uniform(-0.2, 1.2, n // 2).astype(np.float32)
    x, y = rng.integers(0, 16, n).astype(np.int32), rng.integers(0, 8, n).astype(np.int32)
    for func in DEPTH_FUNCS:
        for write in (True, False):
            for depth_range in ((0.0, 1.0), (0.75, 0.25)):
                state = RenderState(depth_test=func, depth_write=write, depth_range=depth_range)
                start = rng.uniform(0, 1, (8, 16)).astype(np.float32)
                results = []
                for module in (numpy_stage, compiled_stage):
                    fb = Framebuffer(16, 8)
                    fb.depth[:] = start
                    results.append((module.depth_test(fb, x, y, z, state), fb.depth.view(np.uint32).copy()))
                (passed_a, depth_a), (passed_b, depth_b) = results
                assert np.array_equal(passed_a, passed_b) and np.array_equal(depth_a, depth_b), (func, write)


def test_the_viewport_transform_is_the_numpy_one_bit_for_bit(rng):
    """Vertices from the vertex shader (one rounding) and vertices the clipper made (two), any viewport."""
    from pipeline.gl.compiled import viewport as compiled_stage
    from pipeline.gl.stages import viewport as numpy_stage

    pos = np.concatenate([rng.uniform(-3, 3, (300, 3)), rng.uniform(0.2, 2, (300, 1))], 1).astype(np.float32)
    program = Program("in vec4 p;\nvoid main() { gl_Position = p; }", "out vec4 o;\nvoid main() { o = vec4(1.0); }")
    trace = draw(Framebuffer(40, 30), program, {"p": pos}, state=RenderState(cull="none"), trace=True)
    assert trace.ndc.source.clipper_made is not None and trace.ndc.source.clipper_made.any()
    # One triangle with two corners past x = w: the clipper makes one triangle, two of its vertices new.
    corners = np.float32([[0.3, -0.7, 0.1, 1], [1.9, 0.2, 0.3, 1], [1.7, 0.9, -0.2, 1]])
    one = draw(Framebuffer(40, 30), program, {"p": corners}, state=RenderState(cull="none"), trace=True)
    assert sorted(one.ndc.source.clipper_made.reshape(-1).tolist()) == [False, True, True]
    for viewport, depth_range in (((0, 0, 40, 30), (0.0, 1.0)), ((-7, 3, 123, 77), (0.9, 0.1)), ((5, 5, 1, 1), (2, -1))):
        for ndc in (trace.ndc, one.ndc):
            a = numpy_stage.viewport_transform(ndc, viewport, depth_range).pos_window
            b = compiled_stage.viewport_transform(ndc, viewport, depth_range).pos_window
            assert np.array_equal(a.view(np.uint32), b.view(np.uint32)), viewport


def test_rasterisation_is_the_numpy_one_bit_for_bit(rng):
    """Spans and covered pixels (their values and types) of triangles of every size and winding, on the pixel
    centres (the tie rule), with horizontal edges, degenerate and far outside, in whole and partial bounds."""
    from pipeline.gl.compiled import raster as compiled_stage
    from pipeline.gl.stages import raster as numpy_stage
    from pipeline.gl.stages.records import WindowPrimitives

    n = 3000
    pos = (rng.uniform(-10, 70, (n, 1, 3)) + rng.normal(size=(n, 3, 3)) * rng.choice([0.5, 4, 30, 1e4], size=(n, 1, 1)))
    pos = pos.astype(np.float32)
    pos[::3, :, :2] = np.round(pos[::3, :, :2]) + np.float32(0.5)      # vertices on pixel centres
    pos[::5, 1, 1] = pos[::5, 0, 1]                                    # a horizontal edge
    pos[::17, 2] = pos[::17, 1]                                        # no area
    tris = WindowPrimitives(pos, np.ones((n, 3), np.float32), np.ones(n, bool), {}, {}, np.arange(n))
    for bounds in ((0, 0, 64, 48), (5, 3, 40, 30)):
        e = numpy_stage.edges(tris, bounds)
        ours, twin = numpy_stage.row_spans(e), compiled_stage.row_spans(e)
        mine, theirs = numpy_stage.covered(ours), compiled_stage.covered(twin)
        for a, b in [(getattr(ours, k), getattr(twin, k)) for k in ("triangle", "y", "lo", "hi")] + \
                [(getattr(mine, k), getattr(theirs, k)) for k in ("triangle", "x", "y")]:
            assert a.dtype == b.dtype and np.array_equal(a, b)
        assert len(mine.x) > 1000 and (ours.hi < ours.lo).any()          # some rows cover nothing


def test_culling_measures_the_numpy_way_bit_for_bit(rng):
    """Snapping to the 1/256 grid (halves to even, NaN and inf) and the int64 signed area, as the NumPy stage."""
    from pipeline.gl.compiled import cull as compiled_stage
    from pipeline.gl.stages import cull as numpy_stage
    from pipeline.gl.stages.records import WindowPrimitives

    n = 20_000
    pos = (rng.normal(size=(n, 3, 3)) * rng.choice([1, 100, 1e5, 1e12], size=(n, 1, 1))).astype(np.float32)
    pos[::7] = np.round(pos[::7] * 512) / 512 + np.float32(0.5 / 256)      # exactly half a grid step off
    pos[::97, 1, 0], pos[::89, 2, 1], pos[::83, 0, 0] = np.nan, np.inf, -np.inf
    tris = WindowPrimitives(pos, np.ones((n, 3), np.float32), np.ones(n, bool), {}, {}, np.arange(n))
    with np.errstate(all="ignore"):
        (fixed_a, area_a), (fixed_b, area_b) = numpy_stage.snapped_area(tris), compiled_stage.snapped_area(tris)
    assert np.array_equal(fixed_a, fixed_b) and np.array_equal(area_a, area_b)


def test_the_shaders_engine_follows_the_stages_and_compiles_only_where_it_pays(monkeypatch):
    from pipeline.gl.chain import choose_shader_engine

    big = 1 << 22
    monkeypatch.delenv("PIPELINE_SHADER_ENGINE", raising=False)
    assert choose_shader_engine("compiled", False, big, 0)[0] == "compiled"
    assert choose_shader_engine("compiled", False, 64 * 48, 3) == (
        "numpy", "a small draw: compiling its shaders would cost more than it saves")
    assert choose_shader_engine("numpy", False, big, 0) == ("numpy", "the draw runs on the NumPy engine")
    assert choose_shader_engine("compiled", True, big, 0) == ("numpy", "a traced draw runs the shader executor")
    monkeypatch.setenv("PIPELINE_SHADER_ENGINE", "compiled")
    assert choose_shader_engine("compiled", False, 64 * 48, 3) == (
        "compiled", "asked for (PIPELINE_SHADER_ENGINE=compiled)")
    monkeypatch.setenv("PIPELINE_SHADER_ENGINE", "numpy")
    assert choose_shader_engine("compiled", False, big, 0)[0] == "numpy"
    monkeypatch.setenv("PIPELINE_SHADER_ENGINE", "jit")
    with pytest.raises(InputError, match="PIPELINE_SHADER_ENGINE must be one of auto, numpy, compiled, got 'jit'"):
        choose_shader_engine("compiled", False, big, 0)


# The fused per-fragment path (pipeline.gl.compiled.bands): untraced filled triangles, every depth function,
# blend factor and equation, colour mask, the depth test before the shader and after it (discard, gl_FragDepth),
# polygon offset, reversed depth ranges, a framebuffer with another origin, bands of two rows and resumed
# buffers, tiny and screen-filling triangles.
LATE = {
    "early": FRAGMENT.replace("{z}", "gl_FragCoord.z"),
    "discard": FRAGMENT.replace("{z}", "0.25").replace("void main() {",
                                                       "void main() {\n    if (smooth_v.y > 0.5) discard;"),
    "frag-depth": FRAGMENT.replace("{z}", "gl_FragCoord.z").replace(
        "void main() {", "void main() {\n    gl_FragDepth = smooth_v.x * 0.4 + 0.5;"),
}
FUSED_PROGRAMS = {name: Program(VERTEX, source) for name, source in LATE.items()}
FACTORS = ("zero", "one", "src_color", "one_minus_src_color", "dst_color", "one_minus_dst_color", "src_alpha",
           "one_minus_src_alpha", "dst_alpha", "one_minus_dst_alpha")
EQUATIONS = ("add", "subtract", "reverse_subtract", "min", "max")


@st.composite
def fused_draws(draw_from):
    rng = np.random.default_rng(draw_from(st.integers(0, 2**32 - 1)))      # dense data; the states drawn
    n = 3 * draw_from(st.integers(4, 16))
    scale = draw_from(st.sampled_from([1.0, 0.01, 30.0]))              # screen-sized, tiny, clipped huge
    centre = rng.uniform(-1, 1, (n // 3, 1, 3)) * [1, 1, 0]
    xyz = (np.repeat(centre, 3, axis=1) + rng.uniform(-1.25, 1.25, (n // 3, 3, 3)) * [scale, scale, 1]).reshape(n, 3)
    w = rng.uniform(0.25, 3.0, (n, 1))
    grid = slice(0, 3 * draw_from(st.integers(0, n // 3)))   # these on pixel centres (of 32 x 32): edges through
    xyz[grid, :2], w[grid] = np.round(xyz[grid, :2] * 2) / 2 + 1 / 32, 1       # them, shared ones
    values = rng.uniform(-1, 2, (n, 3)).astype(np.float32)
    blend = draw_from(st.one_of(st.none(), st.builds(Blend, *[st.sampled_from(FACTORS)] * 4,
                                                     *[st.sampled_from(EQUATIONS)] * 2)))
    state = RenderState(depth_test=draw_from(st.sampled_from(
                            [None, "never", "less", "equal", "lequal", "greater", "notequal", "gequal", "always"])),
                        depth_write=draw_from(st.booleans()), cull=draw_from(st.sampled_from(["none", "back"])),
                        blend=blend, color_mask=tuple(draw_from(st.lists(st.booleans(), min_size=4, max_size=4))),
                        depth_range=draw_from(st.sampled_from([(0.0, 1.0), (0.8, 0.3)])),
                        polygon_offset=draw_from(st.sampled_from([None, (1.5, 2.0)])))
    return (draw_from(st.sampled_from(sorted(FUSED_PROGRAMS))),
            {"p": np.concatenate([xyz * w, w], 1).astype(np.float32), "a": values},
            state, draw_from(st.sampled_from([200_000, 50])), draw_from(st.sampled_from([(0, 0), (13, 7)])))


@fuzz
@given(fused_draws())
def test_draws_fused_by_bands_are_the_same_bits_as_the_numpy_stages(case):
    name, attributes, state, chunk, origin = case
    assert_engines_agree(FUSED_PROGRAMS[name], attributes, state, chunk, origin)


def assert_engines_agree(program, attributes, state, chunk, origin, samples=0, uniforms=None, shaders="auto"):
    """One draw into a 32x32 framebuffer (cleared, a depth ramp) by each stage engine, the compiled one through
    the screen bands (its fragment shader on the ``shaders`` engine, PIPELINE_SHADER_ENGINE): colour, depth
    bits and counts equal."""
    images = []
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(pipeline.gl.draw, "CHUNK_FRAGMENTS", chunk)        # one band, or bands of two rows
        patch.setenv("PIPELINE_SHADER_ENGINE", shaders)
        for engine_name in ("numpy", "compiled"):
            fb = Framebuffer(32, 32, origin=origin, samples=samples)
            fb.clear((0.1, 0.2, 0.3, 0.6))
            fb.depth[:] = np.linspace(0, 1, fb.depth.size, dtype=np.float32).reshape(fb.depth.shape)
            out = draw(fb, program, attributes, mode="triangles", uniforms=uniforms or {}, state=state,
                       engine=engine_name)
            images.append((fb.color.copy(), fb.depth.view(np.uint32).copy(), dict(out.counts)))
            assert (engine_name == "compiled") == out.chain.bands
    (color_a, depth_a, counts_a), (color_b, depth_b, counts_b) = images
    assert np.array_equal(color_a, color_b)
    assert np.array_equal(depth_a, depth_b)
    assert counts_a == counts_b


COLOR_PROGRAM = Program("in vec4 pos;\nin vec4 col;\nout vec4 v_col;\nvoid main() { gl_Position = pos; v_col = col; }",
                        "in vec4 v_col;\nout vec4 c;\nvoid main() { c = v_col; }")
MASKS = [(True,) * 4] + [tuple(c != k for c in range(4)) for k in range(4)]


@pytest.mark.parametrize("blend", [None, Blend()], ids=["replace", "blend"])
@pytest.mark.parametrize("mask", MASKS, ids=lambda m: "".join("rgba"[c] if on else "-" for c, on in enumerate(m)))
def test_each_colour_mask_with_and_without_blending_through_the_bands(mask, blend):
    """Overlapping triangles on the band path under every mask with one channel off, and none: both engines'
    bits equal, each within one step of llvmpipe, a masked channel left at its cleared value."""
    from pipeline.reference.draw import reference_draw

    rng = np.random.default_rng(31)
    n = 6
    pos = np.concatenate([rng.uniform(-1.2, 1.2, (3 * n, 2)), np.repeat(rng.uniform(-0.5, 0.5, n), 3)[:, None],
                          np.ones((3 * n, 1))], 1).astype(np.float32)
    attributes = {"pos": pos, "col": rng.uniform(0, 1, (3 * n, 4)).astype(np.float32)}
    state = RenderState(depth_test=None, cull="none", blend=blend, color_mask=mask)
    clear = (0.1, 0.2, 0.3, 0.4)
    frames = []
    for name in ("numpy", "compiled"):
        fb = Framebuffer(32, 24)
        fb.clear(clear)
        out = draw(fb, COLOR_PROGRAM, attributes, state=state, engine=name)
        assert out.chain.bands == (name == "compiled")
        frames.append(fb.color.copy())
    assert np.array_equal(frames[0], frames[1])
    ref = reference_draw((32, 24), COLOR_PROGRAM, attributes, state=state, clear_color=clear)
    assert np.abs(frames[1].astype(int) - ref.color).max() <= 1
    for c in range(4):
        assert np.all(frames[1][..., c] == round(clear[c] * 255)) != mask[c]


@pytest.mark.parametrize("sliver_first", [False, True])
def test_a_draw_with_one_triangle_in_the_bands_draws_it(sliver_first):
    """One triangle reaching the bands: alone, or after a sliver that crosses no pixel centre's row (kept by
    culling, binned nowhere): both engines' bits equal and within one step of llvmpipe."""
    from pipeline.reference.draw import reference_draw

    big = [[-0.8, -0.7, 0.1, 1], [0.7, -0.6, 0.2, 1], [0.1, 0.8, 0.3, 1]]
    sliver = [[-0.9, 0.01, 0.0, 1], [0.9, 0.02, 0.0, 1], [0.0, 0.03, 0.0, 1]]     # rows 12.1 to 12.4 of 24
    pos = np.array((sliver + big) if sliver_first else big, np.float32)
    attributes = {"pos": pos, "col": np.linspace(0.1, 0.9, 4 * len(pos), dtype=np.float32).reshape(-1, 4)}
    state = RenderState(depth_test=None, cull="none")
    frames = []
    for name in ("numpy", "compiled"):
        fb = Framebuffer(32, 24)
        fb.clear((0.1, 0.2, 0.3, 0.4))
        out = draw(fb, COLOR_PROGRAM, attributes, state=state, engine=name)
        assert out.chain.bands == (name == "compiled")
        frames.append(fb.color.copy())
    assert np.array_equal(frames[0], frames[1])
    ref = reference_draw((32, 24), COLOR_PROGRAM, attributes, state=state, clear_color=(0.1, 0.2, 0.3, 0.4))
    assert np.abs(frames[1].astype(int) - ref.color).max() <= 1
    assert (frames[1] != frames[1][0, 0]).any(axis=-1).sum() > 100       # the big triangle is there


# The same into a multisampled framebuffer (pipeline.gl.compiled.bands_ms): the fused draws above with centroid
# inputs (perspective-correct and noperspective), gl_SampleMaskIn read and gl_SampleMask written, the sample
# mask, sample coverage, alpha-to-coverage and alpha-to-one, and GL_MULTISAMPLE off.
MS_FRAGMENT = FRAGMENT.replace("#version 330 core", "#version 400")
MS_SOURCES = {
    "early": (VERTEX, LATE["early"]),
    "discard": (VERTEX, LATE["discard"]),
    "frag-depth": (VERTEX, LATE["frag-depth"]),
    "centroid": (VERTEX.replace("out vec3 smooth_v;", "centroid out vec3 smooth_v;").replace(
                     "noperspective out", "noperspective centroid out"),
                 LATE["early"].replace("in vec3 smooth_v;", "centroid in vec3 smooth_v;").replace(
                     "noperspective in", "noperspective centroid in")),
    "sample-mask": (VERTEX.replace("#version 330 core", "#version 400"), MS_FRAGMENT.replace("{z}", "gl_FragCoord.z").replace(
        "void main() {", "void main() {\n    gl_SampleMask[0] = int(smooth_v.y * 16.0) ^ gl_SampleMaskIn[0];")),
}
MS_PROGRAMS = {name: Program(*sources) for name, sources in MS_SOURCES.items()}


@fuzz
@given(fused_draws(), st.sampled_from(sorted(MS_PROGRAMS)), st.one_of(st.none(), st.integers(0, 15)),
       st.one_of(st.none(), st.tuples(st.floats(0, 1), st.booleans())), st.booleans(), st.booleans(),
       st.sampled_from([True, True, True, False]))
def test_multisampled_draws_fused_by_bands_are_the_same_bits_as_the_numpy_stages(case, name, sample_mask, coverage,
                                                                                 to_coverage, to_one, multisample):
    _, attributes, state, chunk, origin = case
    state = replace(state, sample_mask=sample_mask, sample_coverage=coverage, alpha_to_coverage=to_coverage,
                    alpha_to_one=to_one, multisample=multisample)
    assert_engines_agree(MS_PROGRAMS[name], attributes, state, chunk, origin, samples=4)


# The same with fragment shaders that take derivatives: the bands in 2x2 quads with helper invocations
# (bands.band_quads), dFdx, dFdy, fwidth (of varyings, of gl_FragCoord.z), texture()'s implicit level of
# detail, discard in a quad, gl_FragDepth, on the executor and as native kernels; bands of two rows (so
# triangles on band edges) and a framebuffer whose first row is odd (origin (13, 7)).
QUAD_FRAGMENT = """#version 330 core
in vec3 smooth_v;
noperspective in vec2 screen_v;
flat in vec3 flat_v;
in float single;
{uniforms}out vec4 o;
void main() {{
    {before}o = vec4(dFdx(smooth_v.x) * 8.0 + flat_v.y, dFdy(screen_v.y) * 8.0, fwidth(single) + {z}, 0.5){extra};
}}
"""
QUAD_SOURCES = {
    "derivatives": {"z": "fwidth(gl_FragCoord.z) * 64.0"},
    "texture": {"uniforms": "uniform sampler2D tex;\n", "z": "gl_FragCoord.z",
                "extra": " + texture(tex, smooth_v.xy * 4.0)"},
    "discard": {"before": "if (smooth_v.y > 0.5) discard;\n    ", "z": "0.25"},
    "frag-depth": {"before": "gl_FragDepth = smooth_v.x * 0.4 + dFdx(screen_v.x) + 0.5;\n    ", "z": "0.5"},
}
QUAD_PROGRAMS = {name: Program(VERTEX, QUAD_FRAGMENT.format_map({"uniforms": "", "before": "", "extra": "", **parts}))
                 for name, parts in QUAD_SOURCES.items()}


def _mipmapped_texture():
    from pipeline import Texture

    texels = np.random.default_rng(26).integers(0, 256, (16, 16, 4), dtype=np.uint8)
    return Texture(texels, min_filter="linear_mipmap_linear", mipmaps="generate")


@fuzz
@given(fused_draws(), st.sampled_from(sorted(QUAD_PROGRAMS)), st.sampled_from(["numpy", "compiled"]))
def test_draws_with_derivatives_fused_by_bands_in_quads_are_the_same_bits_as_the_numpy_stages(case, name, shaders):
    _, attributes, state, chunk, origin = case
    uniforms = {"tex": _mipmapped_texture()} if name == "texture" else None
    assert_engines_agree(QUAD_PROGRAMS[name], attributes, state, chunk, origin, uniforms=uniforms, shaders=shaders)


@pytest.mark.parametrize("chunk", [200_000, 50])
@pytest.mark.parametrize("first_row", [0, 1], ids=["even", "odd"])
def test_a_triangle_in_quads_shades_each_quad_once_however_it_is_cut(first_row, chunk):
    """A big triangle from an odd or an even row, in 2x2 quads, whole or cut into chunks (NumPy) and bands of
    two rows (compiled): both engines shade the same lanes, as many as when it is drawn in one piece (the
    chunk path cut a triangle starting on an odd row at odd rows, shading the quads across each cut twice),
    their pixels identical, and the colour is llvmpipe's (fwidth of a varying that grows by 1/8 a pixel)."""
    from pipeline.reference.draw import reference_draw

    program = Program("in vec4 pos;\nout float u;\nvoid main() { gl_Position = pos; u = pos.x * 2.0; }",
                      "in float u;\nout vec4 c;\nvoid main() { c = vec4(fwidth(u) * 4.0, u * 0.5 + 0.5, 0.0, 1.0); }")
    bottom = (first_row + 0.25) / 16 - 1                    # a quarter pixel below the first row's centres
    pos = np.array([[-0.9, bottom, 0, 1], [0.95, bottom, 0, 1], [0.0, 0.95, 0, 1]], np.float32)
    state = RenderState(depth_test=None, cull="none")
    results = []
    for engine_name in ("numpy", "compiled"):
        with pytest.MonkeyPatch.context() as patch:
            patch.setattr(pipeline.gl.draw, "CHUNK_FRAGMENTS", chunk)
            fb = Framebuffer(32, 32)
            fb.clear((0.1, 0.2, 0.3, 0.4))
            out = draw(fb, program, {"pos": pos}, state=state, engine=engine_name)
        assert out.chain.bands == (engine_name == "compiled")
        results.append((fb.color.copy(), dict(out.counts)))
    whole = Framebuffer(32, 32)
    counts = draw(whole, program, {"pos": pos}, state=state, engine="numpy").counts
    assert results[0][1] == results[1][1]
    assert results[0][1]["shaded_fragments"] == counts["shaded_fragments"]
    assert np.array_equal(results[0][0], results[1][0])
    ref = reference_draw((32, 32), program, {"pos": pos}, state=state, clear_color=(0.1, 0.2, 0.3, 0.4))
    assert np.array_equal(results[1][0], ref.color)


def test_many_small_triangles_in_quads_fill_the_band_buffers_and_flush_them_on_either_engine(rng, monkeypatch):
    """Hundreds of triangles of a few quads each in every band, buffers at their least (CHUNK_FRAGMENTS small):
    the band kernel hands its lanes over each time the next triangle's would not fit, so none is lost; the same
    bits and counts as the NumPy stages, and llvmpipe's picture."""
    from pipeline.reference.draw import reference_draw

    program = Program("in vec4 pos;\nout float u;\nvoid main() { gl_Position = pos; u = pos.x * 2.0 + pos.y; }",
                      "in float u;\nout vec4 c;\nvoid main() { c = vec4(fwidth(u) * 4.0, u * 0.25 + 0.5, 0.0, 1.0); }")
    n = 1000
    centre = rng.uniform(-1, 1, (n, 1, 2))
    xy = (centre + rng.uniform(-0.15, 0.15, (n, 3, 2))).reshape(-1, 2)
    pos = np.concatenate([xy, np.zeros((3 * n, 1)), np.ones((3 * n, 1))], axis=1).astype(np.float32)
    state = RenderState(depth_test=None, cull="none")
    results = []
    for engine_name in ("numpy", "compiled"):
        if engine_name == "compiled":                # the NumPy stages' chunks that small would take minutes
            monkeypatch.setattr(pipeline.gl.draw, "CHUNK_FRAGMENTS", 50)
        fb = Framebuffer(32, 32)
        fb.clear((0.1, 0.2, 0.3, 0.4))
        out = draw(fb, program, {"pos": pos}, state=state, engine=engine_name)
        assert out.chain.bands == (engine_name == "compiled")
        results.append((fb.color.copy(), dict(out.counts)))
    assert results[0][1] == results[1][1] and results[1][1]["shaded_fragments"] > 32 * 32
    assert np.array_equal(results[0][0], results[1][0])
    ref = reference_draw((32, 32), program, {"pos": pos}, state=state, clear_color=(0.1, 0.2, 0.3, 0.4))
    assert np.array_equal(results[1][0], ref.color)


WIDE_VERTEX = """#version 330 core
in vec4 p;
in vec3 a;
out mat3 m;
noperspective out vec4 q;
void main() { gl_Position = p; m = mat3(a, a.yzx * 2.0, a.zxy - 1.0); q = vec4(a, a.x * a.y); }
"""
WIDE_FRAGMENT = """#version 330 core
in mat3 m;
noperspective in vec4 q;
out vec4 o;
void main() {{ o = vec4(m[0].x + m[2].z, m[1].y * q.w, {derivative} + q.x, m[2].x * 0.25 + q.z); }}
"""
WIDE_PROGRAMS = {"pixels": Program(WIDE_VERTEX, WIDE_FRAGMENT.format(derivative="m[1].z")),
                 "quads": Program(WIDE_VERTEX, WIDE_FRAGMENT.format(derivative="dFdx(m[2].y) * 8.0"))}


@pytest.mark.parametrize("chunk", [200_000, 50])
@pytest.mark.parametrize("name", sorted(WIDE_PROGRAMS))
def test_varyings_wider_than_a_vec4_through_the_bands_are_the_same_bits_as_the_numpy_stages(name, chunk):
    """A mat3 (9 columns, perspective-correct) and a noperspective vec4 interpolated by the band kernels, pixel
    by pixel and in 2x2 quads (where each varying's columns are interleaved into its block of the table, a
    width of 1 to 4 as a constant and any other as a count): colour, depth and counts as the NumPy stages'."""
    rng = np.random.default_rng(27)
    n = 8
    xyz = (rng.uniform(-1, 1, (n, 1, 3)) + rng.uniform(-0.9, 0.9, (n, 3, 3))) * [1, 1, 0.5]
    w = rng.uniform(0.5, 2.0, (n, 3, 1))
    attributes = {"p": np.concatenate([xyz * w, w], 2).reshape(-1, 4).astype(np.float32),
                  "a": rng.uniform(-1, 2, (3 * n, 3)).astype(np.float32)}
    state = RenderState(depth_test="less", cull="none")
    assert_engines_agree(WIDE_PROGRAMS[name], attributes, state, chunk, (0, 0))


def test_a_band_filled_to_its_capacity_keeps_each_varying_in_its_own_block():
    """A screen-filling quad whose 1024 fragments fill one band's buffers (capacity 1024) to the last lane: the
    band kernel's passes run up to SPARE lanes past a triangle's last (bands._interpolate), which must land in
    the spare lanes after each varying's block, not in the next varying's first lanes; the same bits as the
    NumPy stages."""
    corners = np.array([[-1, -1, 0.2, 1], [1, -1, 0.4, 1], [-1, 1, 0.6, 1], [1, 1, 0.8, 1]], np.float32)
    values = np.array([[0.1, 0.9, 0.3], [0.7, 0.2, 0.5], [0.4, 0.6, 0.8], [0.95, 0.05, 0.25]], np.float32)
    order = [0, 1, 2, 2, 1, 3]
    attributes = {"p": corners[order], "a": values[order]}
    assert_engines_agree(PROGRAMS["0.5"], attributes, RenderState(depth_test=None, cull="none"), 1024, (0, 0))


FRAG_DEPTH = Program("in vec4 pos;\nvoid main() { gl_Position = pos; }",
                     "uniform float z;\nout vec4 c;\nvoid main() { c = vec4(1.0); gl_FragDepth = z; }")
WHITE = Program("in vec4 pos;\nvoid main() { gl_Position = pos; }", "out vec4 c;\nvoid main() { c = vec4(1.0); }")
# The same with a derivative: 2x2 quads, on the bands single-sampled, on the chunk path multisampled.
QUAD_FRAG_DEPTH = Program("in vec4 pos;\nvoid main() { gl_Position = pos; }",
                          "uniform float z;\nout vec4 c;\n"
                          "void main() { c = vec4(dFdx(gl_FragCoord.x)); gl_FragDepth = z; }")
QUAD_WHITE = Program("in vec4 pos;\nvoid main() { gl_Position = pos; }",
                     "out vec4 c;\nvoid main() { c = vec4(dFdx(gl_FragCoord.x)); }")


@pytest.mark.parametrize(("depth_range", "z"), [((0.0, 1.0), -0.0), ((0.0, 0.0), -0.0), ((-0.0, 0.0), 0.0),
                                                 ((-0.0, 0.0), None)],
                         ids=["full", "zero", "signed_zeros", "signed_zeros_early"])
@pytest.mark.parametrize("samples, quads", [(0, False), (4, False), (0, True), (4, True)],
                         ids=["bands", "multisampled-bands", "quad-bands", "chunks"])
def test_a_fragment_depth_of_a_zero_is_clamped_to_the_numpy_bits_on_the_bands(depth_range, z, samples, quads):
    """gl_FragDepth a zero that ties a bound of the depth range: the NumPy stages' clamp (np.maximum(z, near),
    then np.minimum(.., far)) stores the bits of the bound it ties last (+0.0 in each case here; with the range
    (-0.0, 0.0), z = 0.0 ties both), and the compiled band kernels, single- and multisampled and in quads, must
    store the same bits, and so must the compiled depth test of the chunk path (a multisampled shader with a
    derivative). z None: no gl_FragDepth, the early test's clamp of the interpolated z (+0.0 in the range
    (-0.0, 0.0))."""
    pos = np.array([[-1, -1, 0, 1], [3, -1, 0, 1], [-1, 3, 0, 1]], np.float32)
    state = RenderState(depth_test="always", depth_range=depth_range, cull="none")
    stored = []
    for engine_name in ("numpy", "compiled"):
        fb = Framebuffer(8, 8, depth="depth32f", samples=samples)
        fb.depth[:] = 0.5
        program, uniforms = ((QUAD_FRAG_DEPTH if quads else FRAG_DEPTH), {"z": z}) if z is not None else \
            (QUAD_WHITE if quads else WHITE, {})
        out = draw(fb, program, {"pos": pos}, mode="triangles", uniforms=uniforms, state=state, engine=engine_name)
        assert (engine_name == "compiled" and not (quads and samples)) == out.chain.bands
        assert out.chain.engine == engine_name
        stored.append(fb.depth.view(np.uint32).copy())
    assert np.all(stored[0] == 0)                       # every sample drawn, +0.0
    assert np.array_equal(stored[0], stored[1])



# The texture corpus's draws whose shaders take derivatives (implicit-LOD lookups, dFdx/dFdy, textureQueryLod),
# untraced into RGBA8: through the quad bands on the compiled engine, the chunk path on the NumPy one.
CORPUS_QUADS = [c for c in CORPUS_CASES if needs_quads(Program(CORPUS_VERTEX, c.fragment).fragment)]


@pytest.mark.parametrize("case", CORPUS_QUADS, ids=lambda c: c.id)
def test_texture_corpus_draws_with_derivatives_take_the_quad_bands_with_the_numpy_bits(case):
    """Each corpus draw with derivatives, untraced on both engines (the compiled one through the bands in
    quads): colour bits and counts equal; where the corpus holds the case identical to llvmpipe, the RGBA8
    image is llvmpipe's too."""
    import zlib

    from pipeline.reference.draw import reference_draw
    from pipeline.textures.texture import IncompleteTextureWarning

    rng = np.random.default_rng(zlib.crc32(case.id.encode()))
    program = Program(CORPUS_VERTEX, case.fragment)
    attributes, indices = corpus_grid(rng, case.scale)
    uniforms = case.make_uniforms()
    state = RenderState(depth_test=None, cull="none")
    results = []
    for engine_name in ("numpy", "compiled"):
        fb = Framebuffer(*CORPUS_SIZE)
        fb.clear((0.1, 0.2, 0.3, 0.4))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", IncompleteTextureWarning)
            out = draw(fb, program, attributes, uniforms, indices, state=state, engine=engine_name)
        assert out.chain.bands == (engine_name == "compiled")
        results.append((fb.color.copy(), dict(out.counts)))
    assert results[0][1] == results[1][1]
    assert np.array_equal(results[0][0], results[1][0])
    if case.tolerance == 0 and not case.known:
        ref = reference_draw(CORPUS_SIZE, program, attributes, uniforms, indices, "triangles", state,
                             clear_color=(0.1, 0.2, 0.3, 0.4))
        assert np.array_equal(results[1][0], ref.color)

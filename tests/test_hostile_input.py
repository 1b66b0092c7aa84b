"""Hostile input: no hang, bounded memory, no silent difference from GL, a named error instead of a traceback."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import threading
import time
import tracemalloc

import numpy as np
import pytest

import pipeline as pl
from pipeline import Framebuffer, Program, RenderState, camera, draw
from pipeline import draw as draw_module
from pipeline import transforms as tf
from pipeline.debug import steps
from pipeline.errors import InputError, InputTypeError, PipelineError
from pipeline.gl.stages.fetch import fetch
from pipeline.glsl import compile_shader
from pipeline.glsl.executor.watchdog import ShaderTimeout, Watchdog
from pipeline.glsl.frontend.compiler import ShaderCompileError
from pipeline.glsl.observers.watch import WatchError, parse_watch
from pipeline.images.files import ImageFileError, ImageWriteError
from pipeline.math.quaternion import Quat
from pipeline.reference import context as ref
from pipeline.reference.draw import reference_coverage, reference_draw

PASS_VS = "#version 330 core\nin vec4 p;\nvoid main() { gl_Position = p; }\n"
WHITE_FS = "#version 330 core\nout vec4 o;\nvoid main() { o = vec4(1.0); }\n"
BIG = np.array([[-1, -1, 0, 1], [3, -1, 0, 1], [-1, 3, 0, 1]], np.float32)     # covers the whole viewport


@pytest.fixture(scope="module")
def white():
    return Program(PASS_VS, WHITE_FS)


# --- the watchdog ---------------------------------------------------------------------------------------

LOOPS_FS = """#version 330 core
uniform int n;
out vec4 o;
void main() {
    float s = 0.0;
    for (int i = 0; i < n; i++) {
        s += 1.0;
    }
    o = vec4(s);
}
"""


@pytest.mark.parametrize("size", [8, 128], ids=["one-chunk", "many-chunks"])
def test_a_loop_bounded_by_a_huge_uniform_stops_with_a_named_error(monkeypatch, size):
    """One chunk, or many shaded side by side in the draw's worker threads: they all count against the
    draw's one budget, and the error names a pixel of the first chunk, where it would stop if run in turn."""
    monkeypatch.setattr(draw_module, "CHUNK_FRAGMENTS", 1_000)
    program = Program(PASS_VS, LOOPS_FS)
    t0 = time.perf_counter()
    with pytest.raises(ShaderTimeout) as err:
        draw(Framebuffer(size, size), program, {"p": BIG}, {"n": 2**31 - 1}, state=RenderState(cull="none"),
             watchdog=Watchdog(iterations=2000))
    assert time.perf_counter() - t0 < 10
    assert err.value.line == 6 and err.value.pixel[1] < 16
    if size == 8:
        assert err.value.pixel == (0, 0)
        assert str(err.value).startswith("<string>:6: this loop was still running in the fragment at pixel (0, 0) "
                                         "after 2,000 loop passes")
    assert isinstance(err.value, PipelineError) and isinstance(err.value, TimeoutError)


def test_an_endless_loop_stops_by_the_clock():
    shader = compile_shader("#version 330 core\nin float a;\nout float r;\nvoid main() {\n    r = a;\n"
                            "    while (true) { r += 1.0; if (r < -1.0) break; }\n}\n", "vertex")
    t0 = time.perf_counter()
    with pytest.raises(ShaderTimeout, match=r"<string>:6: .* invocation 0 after 0.5 s"):
        shader.run({"a": np.zeros(4, np.float32)}, watchdog=Watchdog(seconds=0.5))
    assert time.perf_counter() - t0 < 5


def test_the_default_budget_lets_ordinary_loops_run(white):
    program = Program(PASS_VS, LOOPS_FS)
    fb = Framebuffer(8, 8)
    draw(fb, program, {"p": BIG}, {"n": 300}, state=RenderState(cull="none"))
    assert fb.color[0, 0].tolist() == [255, 255, 255, 255]
    for bad in [dict(iterations=0), dict(iterations=1.5), dict(seconds=-1), dict(seconds="1")]:
        with pytest.raises(InputError, match="Watchdog"):
            Watchdog(**bad)


# --- bounded memory ---------------------------------------------------------------------------------------

# A right triangle in the lower left half: its rows narrow from the full width to nothing.
HALF = np.array([[-1, -1, 0, 1], [1, -1, 0, 1], [-1, 1, 0, 1]], np.float32)


@pytest.mark.parametrize("corners", [BIG, HALF], ids=["full", "half"])
def test_one_big_triangle_is_cut_into_bands_of_rows(monkeypatch, white, corners):
    monkeypatch.setattr(draw_module, "CHUNK_FRAGMENTS", 50_000)      # 640 x 480 in several bands
    fb_size = (640, 480)
    trace = draw(Framebuffer(*fb_size), white, {"p": corners}, state=RenderState(cull="none"), trace=True)
    chunks = draw_module._chunks(trace.rasterised, (0, 0, *fb_size))
    assert all(hi - lo == 1 for lo, hi, _, _ in chunks)                 # one triangle, in bands of rows
    assert all(row_lo % 2 == 0 for _, _, row_lo, _ in chunks)           # that split no 2x2 quad
    covered = sum(len(c.x) for c in trace.coverage)
    assert len(chunks) >= covered / draw_module.CHUNK_FRAGMENTS
    sizes = [len(c.x) for c in trace.coverage]
    assert max(sizes) <= draw_module.CHUNK_FRAGMENTS and min(sizes) >= 0.9 * max(sizes)   # about equal
    # The same picture as in one piece.
    monkeypatch.setattr(draw_module, "CHUNK_FRAGMENTS", 10**9)
    whole = draw(Framebuffer(*fb_size), white, {"p": corners}, state=RenderState(cull="none"), trace=True)
    assert len(whole.coverage) == 1 and len(whole.coverage[0].x) == covered
    assert np.array_equal(np.sort(whole.coverage[0].y * 1000 + whole.coverage[0].x),
                          np.sort(np.concatenate([c.y * 1000 + c.x for c in trace.coverage])))


def test_peak_memory_of_a_full_screen_triangle_is_set_by_the_chunk(white):
    """2048 x 2048: 4M fragments in one triangle; the draw's own peak stays near the worth of the few
    chunks in flight in the worker threads.

    Measured on the second draw: the first also makes the framebuffer's one-int-per-pixel scratch
    array (16 MiB here), which belongs with the framebuffer, as its colour and depth do."""
    program = Program(PASS_VS.replace("void main() { gl_Position = p; }",
                                      "out vec4 v;\nvoid main() { v = p; gl_Position = p; }"),
                      "#version 330 core\nin vec4 v;\nout vec4 o;\nvoid main() { o = v; }\n")
    fb = Framebuffer(2048, 2048)
    draw(fb, program, {"p": BIG}, state=RenderState(cull="none"))
    tracemalloc.start()
    draw(fb, program, {"p": BIG}, state=RenderState(cull="none"))
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert peak < 96 * 2**20, f"peak {peak / 2**20:.0f} MiB"        # 64 MiB; in one piece, 800 MiB


# --- the viewport, the depth range and coordinates at the limits, against llvmpipe --------------------------

CORNER = np.array([[-1, -1, 0.5, 1], [-0.999, -1, 0.5, 1], [-1, -0.999, 0.5, 1]], np.float32)


@pytest.mark.parametrize("viewport", [(-50000, -50000, 100000, 100000), (-20000, -20000, 40000, 40000),
                                      (0, 0, 30000, 40000), (-32768, -32768, 16384, 16384), (2**40, 0, 10, 10),
                                      (-3, -3, 16384, 16384)])
def test_huge_viewports_are_clamped_as_llvmpipe_clamps_them(white, viewport):
    state = RenderState(cull="none", depth_test=None, viewport=viewport)
    attributes = {"p": np.concatenate([CORNER, BIG])}
    trace = draw(Framebuffer(48, 40), white, attributes, state=state, trace=True)
    ours = np.zeros((40, 48), np.int64)
    for f in trace.fragments:
        np.add.at(ours, (f.y, f.x), 1)
    assert np.array_equal(ours, reference_coverage((48, 40), white, attributes, state=state).count)
    x, y, w, h = state.viewport
    assert -32768 <= x <= 32767 and -32768 <= y <= 32767 and w <= 16384 and h <= 16384


@pytest.mark.parametrize("scale", [1e5, 1e15, 1e30, 1e38, 3.4e38])
def test_far_flung_triangles_cover_what_llvmpipe_covers(white, rng, scale):
    p = rng.uniform(-1, 1, (90, 4)) * scale
    p[:, 3] = np.abs(p[:, 3])
    attributes = {"p": p.astype(np.float32)}
    state = RenderState(cull="none", depth_test=None)
    trace = draw(Framebuffer(48, 40), white, attributes, state=state, trace=True)
    ours = np.zeros((40, 48), np.int64)
    for f in trace.fragments:
        np.add.at(ours, (f.y, f.x), 1)
    ref_count = reference_coverage((48, 40), white, attributes, state=state).count
    assert (ref_count.sum() > 100 or scale > 1e38) and np.array_equal(ours, ref_count)


@pytest.mark.parametrize("scales", [(1, 1, 1e38), (1, 1e38, 1e38), (1e38, 1, 1), (1, 1, 8.4e37), (1, 1, 8.6e37)])
@pytest.mark.parametrize("stretch", [1, 3])
def test_a_vertex_with_w_above_2_126_lands_on_the_centre_as_in_llvmpipe(white, scales, stretch):
    """Scaling a vertex by s leaves its place on the screen alone, unless 1/w is a denormal: llvmpipe flushes
    it (its whole draw runs with FTZ and DAZ), and so do we."""
    base = np.array([[-0.5, -0.5, 0, 1], [0.5, -0.5, 0, 1], [0, 0.5, 0, 1]], np.float32) * [stretch, 1, 1, 1]
    attributes = {"p": (base * np.array(scales, np.float32)[:, None]).astype(np.float32)}
    state = RenderState(cull="none", depth_test=None)
    trace = draw(Framebuffer(32, 32), white, attributes, state=state, trace=True)
    ours = np.zeros((32, 32), np.int64)
    for f in trace.fragments:
        np.add.at(ours, (f.y, f.x), 1)
    assert np.array_equal(ours, reference_coverage((32, 32), white, attributes, state=state).count)


@pytest.mark.parametrize("depth_range", [(0.0, 0.0), (1.0, 1.0), (1.0, 0.0), (-5.0, 7.0), (0.25, 0.25)])
def test_depth_ranges_at_the_edges_match_llvmpipe(rng, depth_range):
    program = Program(PASS_VS, WHITE_FS)
    p = np.concatenate([rng.uniform(-1, 1, (30, 3)), np.ones((30, 1))], 1).astype(np.float32)
    state = RenderState(cull="none", depth_test="always", depth_range=depth_range)
    fb = Framebuffer(32, 32)
    fb.clear()
    draw(fb, program, {"p": p}, state=state)
    ref_depth = reference_draw((32, 32), program, {"p": p}, state=state).depth
    assert np.array_equal(fb.depth, ref_depth)


# --- strict, early validation --------------------------------------------------------------------------------

@pytest.mark.parametrize("fields, message", [
    (dict(viewport=(0.5, 0, 10, 10)), "viewport must be .* four whole numbers"),
    (dict(viewport=(float("nan"), 0, 10, 10)), "viewport must be"),
    (dict(viewport=(0, 0, -1, 10)), "width and height must be >= 0"),
    (dict(depth_range=(float("nan"), 1)), "depth_range must be .* two finite numbers"),
    (dict(depth_range=(0, 1, 2)), "depth_range must be"),
    (dict(color_mask="rgba"), "color_mask must be 4 booleans"),
    (dict(color_mask=(1, 1, 1, 1)), "color_mask must be 4 booleans"),
    (dict(depth_write="yes"), "depth_write must be True or False"),
    (dict(program_point_size=1), "program_point_size must be True or False"),
    (dict(blend="add"), "blend must be None or a Blend"),
    (dict(cull="sideways"), "cull must be one of"),
    (dict(point_size=float("inf")), "point_size must be in"),
])
def test_render_state_names_the_bad_field_when_made(fields, message):
    with pytest.raises(PipelineError, match=message) as err:
        RenderState(**fields)
    assert isinstance(err.value, (ValueError, TypeError))


@pytest.mark.parametrize("kwargs, error, message", [
    (dict(first=0.5), InputTypeError, "first must be an integer, got 0.5"),
    (dict(count=2.5), InputTypeError, "count must be an integer, got 2.5"),
    (dict(uniforms={"k": 2.7}), InputError, r"uniform 'k': an int takes whole numbers .*, got 2.7"),
    (dict(uniforms={"k": 2**31}), InputError, r"uniform 'k': an int takes whole numbers .*, got 2147483648"),
    (dict(uniforms={"m": np.zeros((3, 4, 4))}), InputError, r"uniform 'm' is mat4 and must have shape \(4, 4\)"),
    (dict(uniforms={"w": [1.0, 2.0]}), InputError, r"uniform 'w' is float\[3\] and must have shape \(3,\)"),
    (dict(state="cull none"), InputTypeError, "state must be a RenderState"),
])
def test_draw_checks_every_argument(kwargs, error, message):
    program = Program("#version 330 core\nin vec4 p;\nuniform int k;\nuniform mat4 m;\nuniform float w[3];\n"
                      "void main() { gl_Position = m * p * float(k) * w[0]; }", WHITE_FS)
    args = dict(kwargs)
    args["uniforms"] = {"k": 1, "m": np.eye(4), "w": [1.0, 2.0, 3.0], **kwargs.get("uniforms", {})}
    with pytest.raises(error, match=message):
        draw(Framebuffer(4, 4), program, {"p": BIG}, **args)


def test_a_path_and_glsl_text_cannot_be_confused(tmp_path):
    with pytest.raises(ShaderCompileError, match=r"^shaders/nope.vert: cannot read shader: no such file"):
        compile_shader("shaders/nope.vert", "vertex")
    raw = tmp_path / "latin1.frag"
    raw.write_bytes(b"#version 330 core\n// caf\xe9\nout vec4 o;\nvoid main() { o = vec4(1.0); }\n")
    with pytest.raises(ShaderCompileError, match=r"latin1.frag:2: not UTF-8 text: byte 0xe9 at offset 24"):
        compile_shader(raw, "fragment")
    with pytest.raises(InputError, match="stage must be 'vertex', 'geometry' or 'fragment'"):
        compile_shader(PASS_VS, "tessellation")
    assert compile_shader("void main() { gl_Position = vec4(0.0); }", "vertex").source.name == "<string>"


# --- the reference context from any thread -------------------------------------------------------------------

def test_the_reference_context_works_from_other_threads(white):
    expected = reference_draw((8, 8), white, {"p": BIG}, state=RenderState(cull="none")).color
    results, errors = [], []

    def work():
        try:
            results.append(reference_draw((8, 8), white, {"p": BIG}, state=RenderState(cull="none")).color)
        except Exception as exc:       # report it in the main thread
            errors.append(exc)

    threads = [threading.Thread(target=work) for _ in range(3)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert errors == [] and len(results) == 3
    assert all(np.array_equal(r, expected) for r in results)
    contexts = {id(c) for key, c in ref._contexts.items()}
    assert len(contexts) == len(ref._contexts) >= 2          # one per thread, each made once


def test_a_bogus_backend_is_a_named_error(monkeypatch):
    monkeypatch.setenv("PIPELINE_GL_BACKEND", "vulkan")
    with pytest.raises(PipelineError, match="PIPELINE_GL_BACKEND must be 'osmesa' or 'egl', got 'vulkan'"):
        ref.reference_context(version=(3, 2))


# --- math at the edges ------------------------------------------------------------------------------------

def test_math_helpers_stay_right_at_extreme_magnitudes():
    np.testing.assert_allclose(tf.rotate([1e200, 1e200, 0], 90), tf.rotate([1, 1, 0], 90), atol=1e-15)
    np.testing.assert_allclose(tf.rotate([1e-200, 0, 0], 90), tf.rotate_x(90), atol=1e-15)
    np.testing.assert_allclose(Quat(1e200, 0, 0, 1e200).normalized().xyzw, [2**-0.5, 0, 0, 2**-0.5])
    np.testing.assert_allclose(tf.inverse_affine(tf.scale(1e-150)) @ tf.scale(1e-150), np.eye(4))
    view = camera.look_at([1e200, 0, 0], [0, 0, 0])
    np.testing.assert_allclose(view[:3, :3], camera.look_at([1, 0, 0], [0, 0, 0])[:3, :3], atol=1e-15)
    with pytest.raises(InputError, match="singular"):
        tf.inverse_affine(np.diag([1.0, 1e-3, 1.0, 1.0]) @ tf.rotate_z(0) @ np.array(
            [[1, 1, 0, 0], [1, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]], float))


def test_the_top_level_names_the_watchdog():
    assert pl.Watchdog is Watchdog and pl.ShaderTimeout is ShaderTimeout


# --- untrusted textures: GL's limits and glTexParameter's checks ------------------------------------------------

TEXTURES_PAST_THE_LIMITS = """
import itertools, time
import numpy as np
import pipeline as pl
from pipeline.errors import InputError

one = np.zeros((1, 1), np.uint8)
for data, target, kwargs in [(np.broadcast_to(np.uint8(0), (16384,) * 3), "3d", {}),   # 4.4e12 texels, 1 byte
                             (np.broadcast_to(np.uint8(0), (2048,) * 3), "3d", {}),    # GL's limit, 8.6e9 texels
                             (one, "2d", {"mipmaps": itertools.repeat(one)})]:        # levels without end
    start = time.perf_counter()
    try:
        pl.Texture(data, target, **kwargs)
    except InputError as exc:
        print(f"{time.perf_counter() - start:.3f} {exc}")
"""


def test_textures_past_gls_limits_are_refused_before_their_data_is_read():
    """In a process of its own, with a time limit: before these checks the first computed min and max over 4e12
    texels for hours, the second then tried to allocate 137 GB, and the third never ended."""
    proc = subprocess.run([sys.executable, "-c", TEXTURES_PAST_THE_LIMITS], capture_output=True, text=True,
                          timeout=120)
    times, messages = zip(*(line.split(" ", 1) for line in proc.stdout.splitlines()))
    assert list(messages) == [
        "data: width 16384 is more than GL_MAX_3D_TEXTURE_SIZE (2048)",
        "data: 2048x2048x2048 is 8,589,934,592 texels, more than the 268,435,456 (2^28) a level may hold here "
        "(GL_OUT_OF_MEMORY)",
        "mipmaps[14] (level 15): a 2d texture has levels 0 to 14 (log2 of GL_MAX_TEXTURE_SIZE, 16384), as "
        "glTexImage takes them"], proc.stderr
    # Hours before, so a bound far from any machine's load (it took 2.3 s on a loaded machine, under 0.1 s quiet).
    assert max(map(float, times)) < 60


@pytest.mark.parametrize("data, kwargs, message", [
    (np.zeros((4096, 1, 1), np.uint8), dict(target="3d"), r"^data: depth 4096 is more than GL_MAX_3D_TEXTURE_SIZE"),
    (np.zeros((4096, 1, 1), np.uint8), dict(target="2d_array"),
     r"^data: layers 4096 is more than GL_MAX_ARRAY_TEXTURE_LAYERS \(2048\)$"),
    (np.zeros((1, 1), np.uint8), dict(mipmaps=[np.zeros((1, 1), np.uint8)] * 15),
     r"^mipmaps\[14\] \(level 15\): a 2d texture has levels 0 to 14"),
    (np.zeros((8, 8), np.uint8), dict(border_color=[[1, 0], [0, 1]]),
     r"^border_color must be 4 numbers \(r, g, b, a\), got \(\(1, 0\), \(0, 1\)\)$"),
    (np.zeros((8, 8), np.uint8), dict(border_color=[1e39, 0, 0, 1]),
     r"^border_color must be finite float32 numbers, got \(1e\+39, 0.0, 0.0, 1.0\)$"),
    (np.zeros((8, 8), np.int32), dict(format="r32i", min_filter="nearest", border_color=(0.5, 0, 0, 1)),
     r"^border_color of an r32i texture must be whole numbers in \[-2147483648, 2147483647\], got \(0.5, 0.0, "),
    (np.zeros((8, 8), np.uint32), dict(format="r32ui", min_filter="nearest", border_color=(-1, 0, 0, 1)),
     r"^border_color of an r32ui texture must be whole numbers in \[0, 4294967295\]"),
    (np.zeros((8, 8), np.uint8), dict(lod_bias=1e39),
     r"^lod_bias must be a float32 \(at most 3.4028235e\+38 in magnitude\), got 1e\+39$"),
    (np.zeros((8, 8), np.uint8), dict(min_lod=-1e300), r"^min_lod must be a float32 .*, got -1e\+300$"),
    (np.array([[0.5, np.nan]], np.float32), dict(format="depth_component32f"),
     r"^data: depth values must be in \[0, 1\], got nan \(1 of 2 outside\)$"),
    (np.array([[np.inf, 1.0]], np.float32), dict(format="depth_component32f"),
     r"^data: depth values must be in \[0, 1\], got inf \(1 of 2 outside\)$"),
])
def test_texture_state_is_checked_as_gl_checks_it(data, kwargs, message):
    """GL_INVALID_VALUE for a size past GL's limits and for a level past log2 of the largest size; glTexParameter
    takes float32 (or, for integer formats' border, whole numbers of the format's type); and depth values must lie
    in [0, 1], NaN included, as they must for every other value."""
    with pytest.raises(InputError, match=message):
        pl.Texture(data, **kwargs)


def test_min_lod_above_max_lod_is_kept_as_gl_keeps_it(rng):
    """GL 4.6, 8.14.1 leaves lambda undefined when min_lod > max_lod and glTexParameter takes both as given (no
    error): the texture keeps them, and a draw that samples it runs to the end."""
    tex = pl.Texture(rng.integers(0, 256, (16, 16, 4), dtype=np.uint8), min_filter="linear_mipmap_linear",
                     mipmaps="generate", min_lod=3, max_lod=1, lod_bias=1e30)
    assert (tex.min_lod, tex.max_lod, tex.lod_bias) == (3.0, 1.0, float(np.float32(1e30)))
    program = Program("#version 330 core\nin vec4 p;\nout vec2 uv;\nvoid main() { gl_Position = p; uv = p.xy * 4.0; }\n",
                      "#version 330 core\nuniform sampler2D tex;\nin vec2 uv;\nout vec4 o;\n"
                      "void main() { o = texture(tex, uv); }\n")
    fb = Framebuffer(16, 16)
    draw(fb, program, {"p": BIG}, {"tex": tex}, state=RenderState(cull="none"))
    assert fb.color.any()


# --- the Python API: named errors, not IndexError, TypeError, OverflowError or UnicodeEncodeError -------------

@pytest.fixture(scope="module")
def traced(white):
    return draw(Framebuffer(8, 8), white, {"p": BIG}, state=RenderState(cull="none"), trace=True)


@pytest.mark.parametrize("call, error, message", [
    (lambda t: steps.pixel(t, 1.5, 2), InputTypeError, r"^pixel x must be an integer, got 1.5$"),
    (lambda t: steps.pixel(t, "3", "4"), InputTypeError, r"^pixel x must be an integer, got '3'$"),
    (lambda t: steps.pixel(t, 2, True), InputTypeError, r"^pixel y must be an integer, got True$"),
    (lambda t: steps.pixel(t, 2**70, 1), InputError, r"^pixel \(1180591620717411303424, 1\) is outside the 8 x 8"),
    (lambda t: steps.primitive(t, 1.5), InputTypeError, r"^primitive must be an integer, got 1.5$"),
    (lambda t: steps.primitive(t, None), InputTypeError, r"^primitive must be an integer, got None$"),
    (lambda t: steps.vertex(t, "0"), InputTypeError, r"^vertex must be an integer, got '0'$"),
    (lambda t: Framebuffer(2, 2).clear(depth="far"), InputTypeError, r"^clear depth must be a number .*'far'$"),
    (lambda t: Framebuffer(2, 2).clear(depth=[0.5]), InputTypeError, r"^clear depth must be a number"),
    (lambda t: tf.compose(np.eye(4), np.eye(3)), InputError,
     r"^compose takes matrices of one size: matrices\[0\] is 4x4, matrices\[1\] is 3x3"),
    (lambda t: tf.compose(np.zeros((2, 4, 4)), np.zeros((3, 4, 4))), InputError, r"do not broadcast together"),
    # The integer checks of framebuffers, textures and vertex fetch are pipeline.math.checks.integer: bools are
    # not integers (True was attachment 1 and instances=True one instance), and the message names key and value.
    (lambda t: Framebuffer(2.5, 2), InputTypeError, r"^framebuffer width must be an integer, got 2.5$"),
    (lambda t: Framebuffer(2, 2, origin=(0, True)), InputTypeError, r"^framebuffer origin y must be an integer, "
                                                                    r"got True$"),
    (lambda t: Framebuffer(2, 2).clear_buffer(True, [0, 0, 0, 1]), InputTypeError,
     r"^clear_buffer attachment must be an integer, got True$"),
    (lambda t: Framebuffer(2, 2).texture(1), InputError, r"^texture attachment \(or 'depth'\) must be in \[0, 0\], "
                                                         r"got 1$"),
    (lambda t: Framebuffer(2, 2).clear(scissor=(0, 0, -1, 2)), InputError,
     r"^clear scissor width must be at least 0, got -1$"),
    (lambda t: Framebuffer(2, 2).clear(scissor=(0, 0.5, 1, 2)), InputTypeError,
     r"^clear scissor y must be an integer, got 0.5$"),
    (lambda t: pl.Texture(np.zeros((2, 2, 4), np.uint8), max_level=np.int64(5000)), InputError,
     r"^max_level must be in \[0, 1000\], got 5000$"),
    (lambda t: pl.Texture(np.zeros((2, 2, 4), np.uint8), base_level=True), InputTypeError,
     r"^base_level must be an integer, got True$"),
    (lambda t: fetch({"p": np.zeros((3, 2))}, instances=True), InputTypeError,
     r"^instances must be an integer, got True$"),
    (lambda t: fetch({"p": np.zeros((3, 2))}, divisors={"p": 0.5}), InputTypeError,
     r"^divisor of 'p' \(glVertexAttribDivisor\) must be an integer, got 0.5$"),
    (lambda t: fetch({"p": np.zeros((3, 2))}, first=np.float32(1)), InputTypeError,
     r"^first must be an integer, got 1.0$"),
], ids=["pixel float", "pixel strings", "pixel bool", "pixel huge", "primitive float", "primitive None",
        "vertex string", "clear depth string", "clear depth list", "compose 4 and 3", "compose stacks",
        "framebuffer width float", "framebuffer origin bool", "clear_buffer attachment bool",
        "texture attachment range", "scissor negative width", "scissor float", "texture max_level",
        "texture base_level bool", "instances bool", "divisor float", "first float"])
def test_api_arguments_of_the_wrong_kind_are_named_errors(traced, call, error, message):
    with pytest.raises(error, match=message):
        call(traced)


@pytest.mark.parametrize("count, error, message", [
    (-5, InputError, r"^count must be in \[0, 2147483647\], got -5$"),
    (2**70, InputError, r"^count must be in \[0, 2147483647\], got 1180591620717411303424$"),
    (1.5, InputTypeError, r"^count must be an integer, got 1.5$"),
    ("3", InputTypeError, r"^count must be an integer, got '3'$"),
])
@pytest.mark.parametrize("method", ["run", "check"])
def test_a_shader_count_is_a_glsizei(count, error, message, method):
    shader = compile_shader("#version 330 core\nin float a;\nout float r;\nvoid main() { r = a; }\n", "vertex")
    with pytest.raises(error, match=message):
        getattr(shader, method)({}, count=count)


def test_lone_surrogates_in_glsl_text_and_file_names_are_named_errors(tmp_path):
    with pytest.raises(ShaderCompileError, match=r"^<string>:4: '\\ud800' at column 4 is a lone surrogate"):
        compile_shader("#version 330 core\nin float a;\nout float r;\n// \ud800\nvoid main() { r = a; }\n", "vertex")
    odd = os.fsdecode(bytes(tmp_path) + b"/\xff.png")         # a name that is not UTF-8, as Python holds it
    with pytest.raises(ImageWriteError, match=r"\\xff.png: the file name is not UTF-8"):
        Framebuffer(2, 2).save(odd)
    (tmp_path / os.fsdecode(b"\xff.png")).write_bytes(b"\x89PNG")
    with pytest.raises(ImageFileError, match=r"\\xff.png: the file name is not UTF-8"):
        pl.Texture.from_file(odd)
    assert os.listdir(tmp_path) == [os.fsdecode(b"\xff.png")]


@pytest.mark.parametrize("text, message", [
    ("(" * 120 + "x" + ")" * 120, "nested more than 32 deep at column 33"),
    ("-" * 1500 + "x", "nested more than 32 deep at column 33"),
    ("abs(" * 200 + "x" + ")" * 200, "nested more than 32 deep at column 129"),
    ("+".join(["x"] * 1500), "more than 256 operations deep"),
    ("x" + ".x" * 1500, "more than 256 operations deep"),
    ("x" + "[0]" * 1500, "more than 256 operations deep"),
])
def test_watches_too_deep_for_the_stack_are_named_errors(text, message):
    """Before, 105 parentheses or a sum of 1000 terms ran out of Python's stack (RecursionError)."""
    with pytest.raises(WatchError, match=re.escape(message)):
        parse_watch(text)
    assert parse_watch("(" * 32 + "+".join(["x.x"] * 200) + ")" * 32).evaluate({"x": np.ones((2, 3))}).tolist() == [200.0] * 2


def test_the_debug_session_goes_on_after_a_watch_too_deep(tmp_path, capsys):
    from pipeline.cli import main

    (tmp_path / "scene.toml").write_text("[output]\nwidth = 16\nheight = 12\n[camera]\neye = [0, 0, 5]\n"
                                         "target = [0, 0, 0]\n[[objects]]\nmesh = 'cube'\n")
    (tmp_path / "script").write_text("view " + "(" * 150 + "n" + ")" * 150 + " at 20\n"
                                     "view " + " + ".join(["n.x"] * 1200) + " at 20\nobjects\nquit\n")
    assert main(["debug", str(tmp_path / "scene.toml"), "--script", str(tmp_path / "script")]) == 0
    out = capsys.readouterr().out
    errors = [line for line in out.splitlines() if line.startswith("error: ")]
    assert len(errors) == 2 and "nested more than 32 deep" in errors[0] and "256 operations deep" in errors[1]
    assert "\n* 0: " in out            # the command after them ran


# --- non-finite varyings: only the position decides what is dropped ------------------------------------------

NONFINITE_VS = """#version 330 core
in vec4 p;
in float v;
in int k;
{qual} out float o;
flat out int ko;
void main() {{ gl_Position = p; gl_PointSize = 3.0; o = v; ko = k; }}
"""
NONFINITE_FS = """#version 330 core
{qual} in float o;
flat in int ko;
out vec4 c;
void main() {{ c = vec4(isnan(o) ? 0.25 : (isinf(o) ? 0.5 : 0.75), float(ko & 1), clamp(o, 0.0, 1.0), 1.0); }}
"""
INSIDE = np.array([[-0.8, -0.8, 0, 1], [0.8, -0.7, 0, 1], [0, 0.8, 0, 1]], np.float32)
CLIPPED = np.array([[-1.8, -0.8, 0, 1], [0.8, -0.7, 0, 1], [0, 0.8, 0, 1]], np.float32)       # x and z planes
PERSPECTIVE = np.array([[-0.8, -0.8, -2, 1], [1.6, -1.4, 0, 2], [0, 0.8, 0, 1]], np.float32)


@pytest.mark.parametrize("qual", ["smooth", "flat", "noperspective"])
@pytest.mark.parametrize("mode", ["triangles", "line_loop", "points"])
def test_a_nan_or_inf_varying_is_interpolated_not_dropped_as_llvmpipe_does(qual, mode):
    """A primitive with finite positions and a NaN or infinite varying at one vertex: llvmpipe draws it, and
    the value reaches the fragments as its arithmetic makes it (NaN from inf - inf across a triangle, inf
    itself on a point). We dropped such triangles before; now the pictures are llvmpipe's, bit for bit."""
    program = Program(NONFINITE_VS.format(qual=qual), NONFINITE_FS.format(qual=qual))
    state = RenderState(cull="none", depth_test=None, point_size=3.0)
    for pos in (INSIDE, CLIPPED, PERSPECTIVE):
        for bad in (np.nan, np.inf, -np.inf):
            for vertex in (0, 2):                                  # 2 is the provoking vertex
                v = np.array([0.5, 0.25, 0.75], np.float32)
                v[vertex] = bad
                attributes = {"p": pos, "v": v, "k": np.array([1, 2, 3], np.int32)}
                fb = Framebuffer(16, 16)
                fb.clear()
                draw(fb, program, attributes, state=state, mode=mode)
                ref = reference_draw((16, 16), program, attributes, state=state, mode=mode)
                assert fb.color[..., 3].any() and np.array_equal(fb.color, ref.color), (pos, bad, vertex)


# --- one line of ours on stderr, no C library's noise beside it -------------------------------------------

def _png(width: int, height: int, data: bytes) -> bytes:
    import struct
    import zlib

    def chunk(kind: bytes, body: bytes) -> bytes:
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body) & 0xFFFFFFFF)

    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0))
            + chunk(b"IDAT", data) + chunk(b"IEND", b""))


NOISY_FILES = {
    "corrupt.png": b"\x89PNG\r\n\x1a\n garbage garbage",
    "empty.png": _png(0, 0, __import__("zlib").compress(b"")),
    "truncated.png": _png(2, 2, __import__("zlib").compress(b"\0" + b"\xff" * 6 + b"\0" + b"\x10" * 6)[:-4]),
    "bad.vtp": b'<?xml version="1.0"?>\n<VTKFile type="PolyData"><PolyData><Piece NumberOfPoints="3"',
    "random.vtu": bytes(np.random.default_rng(5).integers(0, 256, 500, dtype=np.uint8)),
}


@pytest.mark.parametrize("name", NOISY_FILES)
def test_libpng_and_vtk_print_nothing_beside_our_one_line(tmp_path, capfd, name):
    """libpng ("libpng error: ...") and VTK's output window wrote to the process's stderr, beside our message;
    now only ours is there, at the file-descriptor level, and it carries the library's reason."""
    from pipeline.cli import main

    (tmp_path / name).write_bytes(NOISY_FILES[name])
    scene = ("[camera]\neye = [0, 0, 5]\ntarget = [0, 0, 0]\n[[objects]]\n" +
             (f"mesh = '{name}'\n" if name.endswith(("vtp", "vtu")) else
              f"mesh = 'cube'\nfragment_shader = 'textured.frag'\nuniforms = {{ tex = '{name}' }}\n"))
    (tmp_path / "scene.toml").write_text(scene)
    runs = [(["render", str(tmp_path / "scene.toml"), "-o", str(tmp_path / "out.png")], 2, "pipeline render: ")]
    if name.endswith(".png"):
        runs.append((["compare", str(tmp_path / name), str(tmp_path / name)], 4, "pipeline compare: "))
    for argv, status, start in runs:
        assert main(argv) == status
        err = capfd.readouterr().err
        assert len(err.splitlines()) == 1 and err.startswith(start) and name in err, err
        assert any(word in err for word in ("PNG", "XML", "IHDR")), err


@pytest.mark.parametrize("dtype", [np.int8, np.uint8, np.int16, np.uint16, np.int32, np.uint32, np.int64, np.uint64])
def test_integer_arrays_of_any_width_are_refused_exactly_where_a_value_does_not_fit(dtype):
    # An input of a type the leaf's holds every value of is taken unchecked (a draw's int32 gl_VertexID); any
    # other is checked value by value: the ends of each integer type against an int's and a uint's range.
    shader = compile_shader("#version 330 core\nin int i;\nin uint u;\nflat out int o;\nflat out uint q;\n"
                            "void main() { o = i; q = u; gl_Position = vec4(0.0); }", "vertex")
    info = np.iinfo(dtype)
    for name, target in (("i", np.int32), ("u", np.uint32)):
        fits = np.iinfo(target)
        for value in (info.min, info.max):
            given = {"i": np.zeros(2, np.int32), "u": np.zeros(2, np.uint32), name: np.array([0, value], dtype)}
            if fits.min <= value <= fits.max:
                out = shader.run(given)
                assert out["o" if name == "i" else "q"][1] == value
            else:
                with pytest.raises(InputError, match=rf"input '{name}': an? u?int takes whole numbers .*, got {value}$"):
                    shader.run(given)

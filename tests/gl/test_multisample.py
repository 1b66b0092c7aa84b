"""Multisampling, the resolve, glBlitFramebuffer and glReadPixels against llvmpipe.

Every draw is made by us into ``Framebuffer(..., samples=4)`` and by llvmpipe
into 4-sample textures whose samples are read back one by one
(pipeline.reference.multisample): coverage per sample, colour (RGBA8), depth
(the stored integers of the unsigned normalised formats) and stencil
identical, sample by sample, and the resolve by glBlitFramebuffer identical.
"""

import ctypes

import moderngl
import numpy as np
import pytest

import pipeline as pl
import pipeline.gl.draw
from pipeline.errors import InputError, InputTypeError
from pipeline.gl.draw import DrawCall
from pipeline.gl.framebuffer import DEPTH_FORMATS, MAX_SAMPLES, Framebuffer, to_unorm8, unorm_depth_value
from pipeline.gl.pixels import read_pixels
from pipeline.gl.program import Program
from pipeline.gl.stages.multisample import SAMPLE_POSITIONS, SAMPLES
from pipeline.gl.state import RenderState, Stencil
from pipeline.reference.context import gl_calls, gl_function, offscreen, reference_context
from pipeline.reference.multisample import (
    multisampled,
    reference_color_resolve,
    reference_depth_resolve,
    reference_samples,
    stored_depth,
)
from pipeline.reference.pixels import reference_blit, reference_depth_stencil_blit, reference_read_pixels
from tests.gl.test_per_fragment_state import assert_identical as same_attachments

pytestmark = pytest.mark.usefixtures("pipeline_engine")

W, H = 28, 20
CLEAR = (0.1, 0.2, 0.3, 0.4)
VS = "in vec4 pos;\nin vec4 col;\nout vec4 v_col;\nvoid main() { gl_Position = pos; v_col = col; }"
FS = "in vec4 v_col;\nout vec4 c;\nvoid main() { c = v_col; }"
DISCARD_FS = "in vec4 v_col;\nout vec4 c;\nvoid main() { if (v_col.g > 0.8) discard; c = v_col; }"
DEPTH_FS = "in vec4 v_col;\nout vec4 c;\nvoid main() { c = v_col; gl_FragDepth = v_col.b; }"
CENTROID_FS = ("centroid in vec4 v_col;\nin vec4 v_plain;\nout vec4 c;\n"
               "void main() { c = vec4(v_col.rg, v_plain.ba) + 16.0 * (v_col - v_plain); }")
CENTROID_VS = ("in vec4 pos;\nin vec4 col;\ncentroid out vec4 v_col;\nout vec4 v_plain;\n"
               "void main() { gl_Position = pos; v_col = col; v_plain = col; }")
DERIVATIVE_FS = "in vec4 v_col;\nout vec4 c;\nvoid main() { c = v_col + 8.0 * vec4(dFdx(v_col.r), dFdy(v_col.g), 0, 0); }"


@pytest.fixture(scope="module")
def programs():
    return {"plain": Program(VS, FS), "discard": Program(VS, DISCARD_FS), "depth": Program(VS, DEPTH_FS),
            "derivative": Program(VS, DERIVATIVE_FS), "centroid": Program(CENTROID_VS, CENTROID_FS)}


def layers(rng, n=12):
    """Overlapping triangles of all sizes (slivers too), both windings, sloped and at tied depths."""
    centre = rng.uniform(-1.0, 1.0, (n, 1, 2))
    xy = (centre + rng.uniform(-1, 1, (n, 3, 2)) * rng.choice([0.05, 0.3, 1.2], (n, 1, 1))).reshape(-1, 2)
    z = np.repeat(rng.choice([-0.5, 0.0, 0.25], n), 3)[:, None] + rng.uniform(-0.4, 0.4, (3 * n, 1))
    pos = np.concatenate([xy, z, np.ones((3 * n, 1))], axis=1).astype(np.float32)
    return {"pos": pos, "col": rng.uniform(0, 1, (3 * n, 4)).astype(np.float32)}


def both(calls, depth_format="depth32f", clear_stencil=0, clear_depth=0.75):
    """Ours and llvmpipe's samples and resolves of ``calls``, and whether each of our draws went through the
    screen-band kernels (pipeline.gl.compiled.bands_ms)."""
    fb = Framebuffer(W, H, depth=depth_format, samples=4)
    fb.clear(CLEAR, clear_depth, stencil=clear_stencil)
    fused = [call.run(fb).chain.bands for call in calls]
    ref, resolved = reference_samples((W, H), calls, CLEAR, clear_depth, depth_format, clear_stencil, resolve=True)
    return fb, ref, resolved, fused


def assert_identical(fb, ref, resolved):
    clear = to_unorm8(np.array(CLEAR))
    assert np.array_equal(np.any(fb.color != clear, -1), np.any(ref.color != clear, -1)), "coverage per sample differs"
    same_attachments(fb, ref)                       # every sample's colour, depth and stencil
    single = Framebuffer(W, H)
    pl.blit(fb, single)
    assert np.array_equal(single.color, resolved), f"{np.count_nonzero(single.color != resolved)} resolved differ"


def test_llvmpipe_reports_our_sample_count_and_positions():
    """GL_MAX_SAMPLES and GL_SAMPLE_POSITION, queried (the positions the coverage tests below measure too)."""
    ctx = reference_context()
    get = gl_function(ctx, "glGetIntegerv", None, ctypes.c_uint, ctypes.POINTER(ctypes.c_int))
    value = ctypes.c_int()
    get(0x8D57, ctypes.byref(value))                                  # GL_MAX_SAMPLES
    assert value.value == MAX_SAMPLES == SAMPLES
    position = gl_function(ctx, "glGetMultisamplefv", None, ctypes.c_uint, ctypes.c_uint,
                           ctypes.POINTER(ctypes.c_float))
    with multisampled(ctx, (4, 4)):
        get(0x80A9, ctypes.byref(value))                              # GL_SAMPLES
        assert value.value == Framebuffer(4, 4, samples=2).samples == 4
        for s in range(SAMPLES):
            xy = (ctypes.c_float * 2)()
            position(0x8E50, s, xy)                                   # GL_SAMPLE_POSITION
            assert tuple(xy) == SAMPLE_POSITIONS[s]


STATES = {
    "plain": RenderState(cull="none"),
    "blend": RenderState(cull="none", blend=pl.Blend()),
    "sample_mask": RenderState(cull="none", sample_mask=0b1010),
    "sample_coverage": RenderState(cull="none", sample_coverage=(0.6, False)),
    "sample_coverage_invert": RenderState(cull="none", sample_coverage=(0.3, True)),
    "alpha_to_coverage": RenderState(cull="none", alpha_to_coverage=True, blend=pl.Blend()),
    "alpha_to_one": RenderState(cull="none", alpha_to_coverage=True, alpha_to_one=True),
    "multisample_off": RenderState(cull="none", multisample=False),
    "no_depth_test": RenderState(cull="none", depth_test=None),
}


@pytest.mark.parametrize("name", STATES)
def test_multisampled_draw_matches_llvmpipe_sample_by_sample(name, programs, rng, pipeline_engine):
    calls = [DrawCall(programs["plain"], layers(rng), state=STATES[name])]
    fb, ref, resolved, fused = both(calls)
    assert_identical(fb, ref, resolved)
    assert fused == [pipeline_engine == "compiled"]           # the compiled engine's through the band kernels
    drawn = np.any(fb.color != to_unorm8(np.array(CLEAR)), -1)
    partly = np.count_nonzero(drawn.any(-1) & ~drawn.all(-1))
    assert partly > 20 or name == "multisample_off"      # edges: pixels with some samples covered, not all


def test_triangles_cut_into_bands_keep_the_rows_only_their_samples_cover(programs, rng, monkeypatch, pipeline_engine):
    """A triangle bigger than a chunk (or a band) is cut into rows: those its samples cover, which reach a row
    past those of its pixel centres at the top and the bottom, not only the latter."""
    monkeypatch.setattr(pipeline.gl.draw, "CHUNK_FRAGMENTS", 50)
    # Window y 3.8 and 16.2: row 3's samples at y + 0.875 and row 16's at y + 0.125 covered, not their centres.
    window = np.array([[1, 3.8], [27, 3.8], [14, 19], [1, 16.2], [14, 1], [27, 16.2]], np.float32)
    pos = np.concatenate([window / [W / 2, H / 2] - 1, np.zeros((6, 1)), np.ones((6, 1))], 1).astype(np.float32)
    wide = {"pos": pos, "col": rng.uniform(0, 1, (6, 4)).astype(np.float32)}
    calls = [DrawCall(programs["plain"], data, state=RenderState(cull="none")) for data in (wide, layers(rng))]
    fb, ref, resolved, fused = both(calls)
    assert_identical(fb, ref, resolved)
    assert fused == [pipeline_engine == "compiled"] * 2


@pytest.mark.parametrize("program", ["discard", "depth", "derivative"])
@pytest.mark.parametrize("depth_format", ["depth16", "depth24_stencil8", "depth32f", "depth32f_stencil8"])
def test_late_tests_frag_depth_and_quads_match_llvmpipe(program, depth_format, programs, rng, pipeline_engine):
    """A discarding shader, one writing gl_FragDepth (every sample takes it) and one with derivatives (2x2
    quads, helpers where a pixel of the quad has no sample covered), into float and integer depth formats,
    with the stencil test and polygon offset on the last (the compiled engine's band kernels take the
    first two into depth32f; the others run its NumPy stages)."""
    stencil = Stencil("notequal", 2, dppass="incr", dpfail="invert") if depth_format.endswith("stencil8") else None
    calls = [DrawCall(programs[program], layers(rng), state=RenderState(cull="none", stencil=stencil)),
             DrawCall(programs[program], layers(rng, 4),
                      state=RenderState(cull="none", stencil=stencil, polygon_offset=(1.0, 2.0)))]
    fb, ref, resolved, fused = both(calls, depth_format, clear_stencil=1)
    assert_identical(fb, ref, resolved)
    assert fused == [pipeline_engine == "compiled" and depth_format == "depth32f" and program != "derivative"] * 2
    if fb.stencil is not None:
        assert len(np.unique(fb.stencil)) > 2


@pytest.mark.parametrize("depth_test", ["always", "less"])
def test_depth24_samples_match_llvmpipe(depth_test, programs, rng):
    """Every sample's stored 24-bit depth, including z in [0.25, 0.5), where the float32 product z * (2^24 - 1)
    rounds twice (and llvmpipe's texelFetch of the stored k is up to a step off k / (2^24 - 1))."""
    data = layers(rng, 16)
    data["pos"][:, 2] = rng.uniform(-0.6, 0.1, len(data["pos"]))
    fb, ref, resolved, _ = both([DrawCall(programs["plain"], data, state=RenderState(cull="none",
                                                                                     depth_test=depth_test))], "depth24")
    assert_identical(fb, ref, resolved)
    z = fb.depth[fb.depth != 0.75]
    assert np.count_nonzero((z >= 0.25) & (z < 0.5)) > 300


def test_stored_depth_finds_each_24_bit_value_back_from_llvmpipes_fetch(rng):
    """float32(k) * float32(1 / (2^24 - 1)) (what texelFetch gives) back to k / (2^24 - 1), for every k near the
    ends and of a sample of the rest (but 2^24 - 2, which gives 1.0 as 2^24 - 1 does); rounding the product
    times 2^24 - 1 misses some."""
    top = (1 << 24) - 1
    k = np.unique(np.concatenate([np.arange(0, 1 << 12), np.arange(top - (1 << 12), top + 1),
                                  rng.integers(0, top + 1, 1 << 16)]))
    k = k[k != top - 1]
    fetched = k.astype(np.float32) * np.float32(1 / top)
    assert np.array_equal(stored_depth(fetched, 24), unorm_depth_value(k, 24))
    assert np.count_nonzero(np.rint(fetched.astype(np.float64) * top) != k) > 100
    assert np.array_equal(stored_depth(fetched, 0), fetched)


def test_quads_of_a_draw_whose_rows_start_above_row_0_match_llvmpipe(programs, rng):
    """Derivatives (2x2 quads, each pixel's samples found by its row) where the draw's rows start at the
    viewport's, row 5, not at 0 (not a scissor box's: see the next test)."""
    calls = [DrawCall(programs["derivative"], layers(rng), state=RenderState(cull="none", viewport=(3, 5, 22, 13)))]
    fb, ref, resolved, _ = both(calls)
    assert_identical(fb, ref, resolved)


def test_the_scissor_test_keeps_every_sample_of_a_pixel_outside_its_box(programs, rng):
    """GL's scissor test is of the fragment's pixel: no sample outside the box is written, and inside it every
    sample is llvmpipe's. llvmpipe 22.3 also writes, in the row below the box and the column left of it, the
    samples whose positions are past the pixel's middle (as if its box reached half a pixel further left and
    down): those alone differ."""
    sx, sy, sw, sh = 2, 5, 22, 12
    calls = [DrawCall(programs["plain"], layers(rng, 30), state=RenderState(cull="none", scissor=(sx, sy, sw, sh)))]
    fb, ref, _, _ = both(calls)
    y, x = np.mgrid[0:H, 0:W]
    inside = (sx <= x) & (x < sx + sw) & (sy <= y) & (y < sy + sh)
    clear = to_unorm8(np.array(CLEAR))
    assert np.all(fb.color[~inside] == clear)
    assert np.array_equal(fb.color[inside], ref.color[inside])
    written = np.any(ref.color != clear, -1) & ~inside[..., None]                # (H, W, S) llvmpipe's, outside
    px = x[..., None] + np.array(SAMPLE_POSITIONS)[:, 0]                        # (H, W, S) sample positions
    py = y[..., None] + np.array(SAMPLE_POSITIONS)[:, 1]
    grown = (sx - 0.5 <= px) & (px < sx + sw) & (sy - 0.5 <= py) & (py < sy + sh)
    assert written.any() and not np.any(written & ~grown)


@pytest.mark.parametrize("state", [RenderState(cull="none"), RenderState(cull="none", sample_mask=0b0110),
                                   RenderState(cull="none", alpha_to_coverage=True, sample_mask=0b1101)],
                         ids=["early_tests", "sample_mask", "late_tests"])
def test_centroid_inputs_match_llvmpipe(state, programs, rng, pipeline_engine):
    """A ``centroid`` varying is interpolated at the first covered sample of a partly covered pixel (its
    difference from the same varying at the centre is drawn, scaled up), perspective-correct; covered
    means passing the sample mask, and an early depth test where there is one."""
    data = layers(rng)
    data["pos"] = data["pos"] * rng.uniform(0.5, 2.0, (len(data["pos"]), 1)).astype(np.float32)
    fb, ref, resolved, fused = both([DrawCall(programs["centroid"], data, state=state)])
    assert_identical(fb, ref, resolved)
    assert fused == [pipeline_engine == "compiled"]


PER_SAMPLE_FS = {
    "sample_id": ("#version 400\nin vec4 v_col;\nout vec4 c;\n"
                  "void main() { c = vec4(v_col.rg, float(gl_SampleID) / 4.0, gl_SamplePosition.x); }"),
    "sample_input": ("#version 400\nsample in vec4 v_col;\nout vec4 c;\n"
                     "void main() { c = vec4(v_col.rgb, gl_FragCoord.x - floor(gl_FragCoord.x)); }"),
    "frag_coord": ("#version 400\nin vec4 v_col;\nout vec4 c;\n"
                   "void main() { c = vec4(fract(gl_FragCoord.xy), gl_FragCoord.z, float(gl_SampleMaskIn[0]) / 16.0); }"),
    "sample_mask_out": ("#version 400\nin vec4 v_col;\nout vec4 c;\n"
                        "void main() { c = v_col; gl_SampleMask[0] = int(v_col.r * 16.0); }"),
    "mask_in": ("#version 400\nin vec4 v_col;\nout vec4 c;\n"
                "void main() { c = vec4(v_col.rgb, float(gl_SampleMaskIn[0]) / 16.0); }"),
    # A sample input after one that is not (declared and named first): only the sample one moves.
    "sample_input_second": ("#version 400\nin vec4 a_centre;\nsample in vec4 v_col;\nout vec4 c;\n"
                            "void main() { c = vec4(v_col.rg, a_centre.b, v_col.a); }"),
}
SAMPLE_VS = "#version 400\nin vec4 pos;\nin vec4 col;\nout vec4 v_col;\nvoid main() { gl_Position = pos; v_col = col; }"
SAMPLE_VS_OF = {
    "sample_input": SAMPLE_VS.replace("out vec4", "sample out vec4"),
    "sample_input_second": ("#version 400\nin vec4 pos;\nin vec4 col;\nout vec4 a_centre;\nsample out vec4 v_col;\n"
                            "void main() { gl_Position = pos; a_centre = col.abgr; v_col = col; }"),
}


@pytest.mark.parametrize("shading", [None, 0.25, 0.5, 1.0], ids=lambda v: f"min_sample_shading={v}")
@pytest.mark.parametrize("shader", PER_SAMPLE_FS)
def test_per_sample_shading_and_sample_masks_match_llvmpipe(shader, shading, rng, pipeline_engine):
    """The shader once per sample where GL says (gl_SampleID, gl_SamplePosition, sample inputs,
    glMinSampleShading), with gl_FragCoord at the sample, gl_SampleMaskIn, and gl_SampleMask written (once
    per pixel, the compiled engine's band kernels; per sample, its NumPy stages)."""
    data = layers(rng)
    data["pos"] = data["pos"] * rng.uniform(0.5, 2.0, (len(data["pos"]), 1)).astype(np.float32)
    state = RenderState(cull="none", min_sample_shading=shading)
    vs = SAMPLE_VS_OF.get(shader, SAMPLE_VS)
    fb, ref, resolved, fused = both([DrawCall(Program(vs, PER_SAMPLE_FS[shader]), data, state=state)])
    assert_identical(fb, ref, resolved)
    per_pixel = shader not in ("sample_id", "sample_input", "sample_input_second") and shading in (None, 0.25)
    assert fused == [pipeline_engine == "compiled" and per_pixel]


@pytest.mark.parametrize("rects", [((0, 0, W, H), (W, H, 0, 0)), ((3, 2, 20, 15), (5, 1, 22, 14)),
                                   ((3, 2, 20, 15), (22, 14, 5, 1))], ids=["flipped", "moved", "moved_flipped"])
def test_resolves_of_part_of_the_framebuffer_match_llvmpipe(rects, programs, rng):
    calls = [DrawCall(programs["plain"], layers(rng), state=RenderState(cull="none"))]
    fb = Framebuffer(W, H, samples=4)
    fb.clear(CLEAR, 0.75)
    calls[0].run(fb)
    _, theirs = reference_samples((W, H), calls, CLEAR, 0.75, resolve=True, rects=rects)
    out = Framebuffer(W, H)
    out.clear((0.0, 0.0, 0.0, 0.0))
    pl.blit(fb, out, *rects)
    assert np.array_equal(out.color, theirs)


@pytest.mark.parametrize("fmt", ["rgba16f", "rgba32f"])
def test_a_resolve_of_a_float_colour_buffer_into_an_rgba8_one_is_the_mean_of_the_samples_on_either_engine(
        fmt, programs, monkeypatch):
    # The compiled resolve reads 8-bit samples: a float source into an 8-bit destination stays on the NumPy one.
    results = []
    for engine in ("numpy", "compiled"):
        monkeypatch.setenv("PIPELINE_ENGINE", engine)
        fb = Framebuffer(W, H, color=(fmt,), samples=4)
        fb.clear(CLEAR, 0.75)
        DrawCall(programs["plain"], layers(np.random.default_rng(3)), state=RenderState(cull="none")).run(fb)
        out = Framebuffer(W, H)
        out.clear((0.0, 0.0, 0.0, 0.0))
        pl.blit(fb, out)
        results.append(out.color.copy())
    mean = to_unorm8(fb.color.astype(np.float64).mean(axis=2))    # by hand: to within the rounding of the sum
    assert np.array_equal(results[0], results[1])
    assert np.abs(results[1].astype(int) - mean).max() <= 1 and len(np.unique(results[1])) > 20



@pytest.mark.parametrize("fmt", ["r8", "rg8"])
def test_a_resolve_of_a_buffer_of_fewer_channels_into_an_rgba32f_one_matches_llvmpipe(fmt, programs, rng):
    """The mean of the samples in the channels the source has, green and blue 0 and alpha 1 in the others."""
    calls = [DrawCall(programs["plain"], layers(rng), state=RenderState(cull="none"))]
    fb = Framebuffer(W, H, color=(fmt,), samples=4)
    fb.clear(CLEAR)
    calls[0].run(fb)
    out = Framebuffer(W, H, color=("rgba32f",))
    out.clear((0.0, 0.0, 0.0, 0.0))
    pl.blit(fb, out)
    theirs = reference_color_resolve((W, H), calls, fmt, "rgba32f", CLEAR)
    assert np.array_equal(out.color.view(np.uint32), theirs.view(np.uint32))
    assert len(np.unique(theirs[..., 0])) > 20 and (theirs[..., 3] == 1).all()

def test_sample_state_is_checked_when_made():
    with pytest.raises(InputError, match="sample_mask"):
        RenderState(sample_mask=-1)
    with pytest.raises(InputError, match="sample_mask"):
        RenderState(sample_mask=2**32)
    with pytest.raises(InputError, match="sample_coverage"):
        RenderState(sample_coverage=(0.5,))
    with pytest.raises(InputError, match="sample_coverage"):
        RenderState(sample_coverage=(float("nan"), False))
    assert RenderState(sample_coverage=(1.5, True)).sample_coverage == (1.0, True)    # clamped as GL clamps
    for name in ("multisample", "alpha_to_coverage", "alpha_to_one"):
        with pytest.raises(InputTypeError, match=name):
            RenderState(**{name: 1})
    with pytest.raises(InputError, match="GL_MAX_SAMPLES"):
        Framebuffer(4, 4, samples=8)
    with pytest.raises(InputTypeError, match="samples"):
        Framebuffer(4, 4, samples=True)
    assert Framebuffer(4, 4, samples=0).samples == 0 and Framebuffer(4, 4, samples=1).samples == 4


def test_a_multisampled_framebuffer_is_read_through_a_resolve():
    fb = Framebuffer(4, 3, samples=4)
    assert fb.color.shape == (3, 4, 4, 4) and fb.depth.shape == (3, 4, 4)
    for read in (fb.image, fb.depth_image, fb.texture, lambda: read_pixels(fb, 0, 0, 1, 1)):
        with pytest.raises(InputError, match="multisampled"):
            read()
    with pytest.raises(InputError, match="single-sample"):
        pl.blit(Framebuffer(4, 3), fb)
    with pytest.raises(InputError, match="one size"):
        pl.blit(fb, Framebuffer(8, 6), dst_rect=(0, 0, 8, 6))


BLITS = [((0, 0, 17, 13), (17, 13, 0, 0)),          # flipped both ways
         ((0, 0, 16, 12), (0, 0, 8, 6)),            # down by 2: the texel edges fall on the pixel centres
         ((2, 3, 10, 9), (1, 1, 17, 13)),           # scaled up by 2 and 2
         ((0, 0, 17, 13), (0, 0, 8, 6)),            # down by 17/8 and 13/6
         ((1, 2, 15, 12), (20, 2, 3, 22)),          # flipped in x, scaled by 17/14 and 2
         ((0, 0, 17, 13), (0, 0, 7, 29)),
         # Reaching outside the source or the destination: Mesa clips both rectangles (each cut taken from the
         # other, rounded), draws the whole quad and scissors it to the clipped destination.
         ((-3, -2, 20, 15), (0, 0, 30, 20)),
         ((5, 4, 25, 19), (0, 0, 30, 30)),
         ((20, 15, -4, -3), (2, 3, 40, 35)),
         ((-10, 3, 30, 9), (28, 1, 1, 29)),
         ((1, 1, 16, 12), (-20, -3, 50, 33)),
         ((3, -6, 12, 25), (0, 30, 30, 0)),
         ((40, 0, 50, 13), (0, 0, 10, 10))]          # wholly outside the source: nothing written


@pytest.mark.parametrize("filter", ["nearest", "linear"])
@pytest.mark.parametrize("rects", BLITS, ids=lambda r: f"{r[0]}->{r[1]}")
def test_blits_match_llvmpipe(rects, filter, rng):
    texels = rng.integers(0, 256, (13, 17, 4), dtype=np.uint8)
    src, dst = Framebuffer(17, 13), Framebuffer(30, 30)
    src.color[...] = texels
    dst.clear((0.0, 0.0, 0.0, 0.0))
    pl.blit(src, dst, *rects, mask=("color",), filter=filter)
    theirs = reference_blit(texels, (30, 30), *rects, filter)
    assert np.array_equal(dst.color, theirs)
    assert theirs.any() or rects[0][0] >= 17


@pytest.mark.parametrize("rects", BLITS[::2], ids=lambda r: f"{r[0]}->{r[1]}")
def test_integer_blits_match_llvmpipe(rects, rng):
    """rgba32i, nearest: the same draw, the source sampled by an isampler2D."""
    texels = rng.integers(-2**31, 2**31, (13, 17, 4), dtype=np.int64).astype(np.int32)
    src, dst = Framebuffer(17, 13, color=("rgba32i",)), Framebuffer(30, 30, color=("rgba32i",))
    src.attachments[0][...] = texels
    dst.attachments[0][...] = 0
    pl.blit(src, dst, *rects)
    assert np.array_equal(dst.attachments[0], reference_blit(texels, (30, 30), *rects))


DEPTH_BLITS = [(fmt, mask) for fmt in ("depth16", "depth24", "depth32f") for mask in (("depth",),)] + \
    [(fmt, mask) for fmt in ("depth24_stencil8", "depth32f_stencil8")
     for mask in (("depth",), ("stencil",), ("depth", "stencil"))]


def _depth_content(fb: Framebuffer, rng) -> None:
    """Random stored depths (k / (2^n - 1) for the unsigned normalised formats) and stencil values."""
    bits = fb.depth_unorm_bits
    if bits:
        fb.depth[...] = (rng.integers(0, 1 << bits, fb.depth.shape) / ((1 << bits) - 1)).astype(np.float32)
    else:
        fb.depth[...] = rng.uniform(0, 1, fb.depth.shape).astype(np.float32)
    if fb.stencil is not None:
        fb.stencil[...] = rng.integers(0, 256, fb.stencil.shape)


@pytest.mark.parametrize("depth_format, mask", DEPTH_BLITS, ids=lambda v: v if isinstance(v, str) else "+".join(v))
def test_depth_and_stencil_blits_match_llvmpipe(depth_format, mask, rng):
    """Every rectangle of BLITS (scaled, flipped, reaching outside either framebuffer), nearest: llvmpipe draws
    them as colour blits, its shader writing the sampled depth (16 and 24 bits through a float and back) and
    exporting the sampled texel's stencil; the destination's other pixels keep what they held."""
    for rects in BLITS:
        src, dst = Framebuffer(17, 13, depth=depth_format), Framebuffer(30, 30, depth=depth_format)
        _depth_content(src, rng)
        _depth_content(dst, rng)
        theirs = reference_depth_stencil_blit((src.depth, src.stencil), (dst.depth.copy(), None if dst.stencil is None
                                                                         else dst.stencil.copy()),
                                              depth_format, *rects, mask)
        pl.blit(src, dst, *rects, mask=mask)
        assert np.array_equal(dst.depth.view(np.uint32), theirs[0].view(np.uint32)), rects
        assert dst.stencil is None or np.array_equal(dst.stencil, theirs[1]), rects


@pytest.mark.parametrize("depth_format", DEPTH_FORMATS)
def test_depth_and_stencil_resolves_match_llvmpipe(depth_format, programs, rng):
    """The resolve's depth and stencil: sample 0, a 16- or 24-bit depth through the float its fetch gives (a
    24-bit one may move a step: 1-4 of 560 pixels here did)."""
    stencil = Stencil(func="always", ref=77, dppass="replace") if DEPTH_FORMATS[depth_format][1] else None
    calls = [DrawCall(programs["plain"], layers(rng, 24), state=RenderState(cull="none", stencil=stencil))]
    fb = Framebuffer(W, H, depth=depth_format, samples=4)
    fb.clear(CLEAR, 0.75, stencil=0 if stencil else None)
    calls[0].run(fb)
    out = Framebuffer(W, H, depth=depth_format)
    pl.blit(fb, out, mask=("depth", "stencil") if stencil else ("depth",))
    depth, stencil_values = reference_depth_resolve((W, H), calls, 0.75, depth_format)
    assert np.array_equal(out.depth.view(np.uint32), depth.view(np.uint32))
    assert stencil is None or (np.array_equal(out.stencil, stencil_values) and (out.stencil == 77).any())
    assert (out.depth != 0.75).any()


def test_depth_and_stencil_blits_write_only_the_buffers_masked_and_check_gl_errors(rng):
    src = Framebuffer(6, 5, depth="depth24_stencil8", samples=4)
    _depth_content(src, rng)
    dst = Framebuffer(6, 5, depth="depth24_stencil8")
    pl.blit(src, dst, mask="stencil")
    assert np.array_equal(dst.stencil, src.stencil[..., 0]) and (dst.depth == 1).all()
    flipped = Framebuffer(6, 5, depth="depth24_stencil8")
    pl.blit(dst, flipped, (0, 0, 6, 5), (6, 5, 0, 0), mask="depth")
    assert not flipped.stencil.any()
    with pytest.raises(InputError, match="nearest"):
        pl.blit(dst, flipped, mask="depth", filter="linear")
    with pytest.raises(InputError, match="same depth formats"):
        pl.blit(dst, Framebuffer(6, 5), mask="stencil")
    with pytest.raises(InputError, match="mask"):
        pl.blit(dst, flipped, mask="colour")


READS = [(fmt, kind) for fmt in ("rgba", "rgb", "rg", "red", "green", "blue", "alpha")
         for kind in ("unsigned_byte", "float")]


def test_read_pixels_matches_llvmpipe(rng):
    """Every format and type of glReadPixels this models, of RGBA8, rgba32f, integer, depth and stencil buffers,
    against llvmpipe's glReadPixels of the same content; a rectangle partly outside reads 0 there."""
    size, rect = (7, 5), (2, 1, 3, 2)
    texels = rng.integers(0, 256, (5, 7, 4), dtype=np.uint8)
    floats = rng.uniform(-0.5, 1.5, (5, 7, 4)).astype(np.float32)
    ints = rng.integers(-2**31, 2**31, (5, 7, 4), dtype=np.int64).astype(np.int32)
    fb = Framebuffer(*size, color=("rgba8", "rgba32f", "rgba32i", "r32ui"), depth="depth32f_stencil8")
    fb.attachments[0][...], fb.attachments[1][...], fb.attachments[2][...] = texels, floats, ints
    fb.attachments[3][...] = ints[..., :1].view(np.uint32)
    fb.depth[...] = rng.uniform(0, 1, fb.depth.shape)
    fb.stencil[...] = rng.integers(0, 256, fb.stencil.shape)
    ctx = reference_context()
    colors = [(4, "f1"), (4, "f4"), (4, "i4"), (1, "u4")]
    with offscreen(ctx, size, colors, depth=True, depth_format="depth32f_stencil8") as fbo:
        fbo.use()
        _upload_depth_stencil(ctx, fb.depth, fb.stencil)           # before the colours, which it draws over
        for texture, data in zip(fbo.color_attachments, (texels, floats, ints, fb.attachments[3])):
            texture.write(np.ascontiguousarray(data).tobytes())
        fbo.use()
        reads = [(0, f, k) for f, k in READS] + [(1, f, k) for f, k in READS]
        reads += [(2, "rgba_integer", "int"), (2, "red_integer", "int"), (3, "red_integer", "unsigned_int"),
                  (0, "depth_component", "float"), (0, "stencil_index", "unsigned_byte")]
        for attachment, fmt, kind in reads:
            ours = read_pixels(fb, *rect, fmt, kind, attachment)
            theirs = reference_read_pixels(ctx, rect, fmt, kind, ours.shape[-1], attachment)
            assert np.array_equal(ours, theirs), (attachment, fmt, kind)
    outside = read_pixels(fb, 5, 3, 4, 4)
    assert outside.shape == (4, 4, 4) and np.array_equal(outside[:2, :2], texels[3:, 5:]) and not outside[2:].any()
    with pytest.raises(InputError, match="format"):
        read_pixels(fb, 0, 0, 1, 1, "bgr")
    with pytest.raises(InputError, match="integer"):
        read_pixels(fb, 0, 0, 1, 1, "rgba_integer", "int")
    with pytest.raises(InputError, match="stencil"):
        read_pixels(Framebuffer(2, 2), 0, 0, 1, 1, "stencil_index")


def _upload_depth_stencil(ctx, depth, stencil):
    """Write ``depth`` and ``stencil`` into the bound framebuffer's depth-stencil buffer (glDrawPixels is not in
    the core profile): a full-screen draw per stencil value, of its pixels alone, depth by gl_FragDepth."""
    program = ctx.program(vertex_shader="#version 330 core\nin vec2 p;\nvoid main() { gl_Position = vec4(p, 0, 1); }",
                          fragment_shader="#version 330 core\nuniform sampler2D d;\nout vec4 c;\nvoid main() {"
                          " float v = texelFetch(d, ivec2(gl_FragCoord.xy), 0).r; if (v < 0.0) discard;"
                          " gl_FragDepth = v; c = vec4(0); }")
    h, w = depth.shape
    tex = ctx.texture((w, h), 1, depth.astype(np.float32).tobytes(), dtype="f4")
    tex.filter = (0x2600, 0x2600)
    tex.use(0)
    vbo = ctx.buffer(np.array([-1, -1, 3, -1, -1, 3], np.float32).tobytes())
    vao = ctx.vertex_array(program, [(vbo, "2f", "p")])
    gl = gl_calls(ctx)
    ctx.enable_only(moderngl.DEPTH_TEST)
    ctx.depth_func = "1"
    gl.enable(0x0B90)                                             # GL_STENCIL_TEST
    gl.stencil_mask(0x0408, 0xFF)
    gl.stencil_op(0x0408, 0x1E01, 0x1E01, 0x1E01)                 # GL_REPLACE
    for value in np.unique(stencil):
        gl.stencil_func(0x0408, 0x0207, int(value), 0xFF)         # GL_ALWAYS
        sub = np.where(stencil == value, depth, -1.0).astype(np.float32)
        tex.write(sub.tobytes())
        vao.render(moderngl.TRIANGLES, vertices=3)
    gl.disable(0x0B90)
    ctx.enable_only(0)
    vao.release()
    vbo.release()
    tex.release()
    program.release()

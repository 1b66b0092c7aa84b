"""Lines and points into a multisampled framebuffer against llvmpipe, sample by sample.

Multisampling, Mesa draws lines as rectangles (``line_rectangular``, the
width unrounded), not by the diamond-exit rule; every sample's coverage,
depth and colour is compared with llvmpipe's over the line corpus (angles,
sub-pixel ends, clipped and perspective lines, strips and loops), widths
from under one pixel to several, polygon mode line and point, and points of
many sizes at sub-pixel positions.
"""

import numpy as np
import pytest

from pipeline.gl.draw import DrawCall
from pipeline.gl.framebuffer import Framebuffer, to_unorm8
from pipeline.gl.program import Program
from pipeline.gl.state import RenderState
from pipeline.reference.multisample import reference_samples
from tests.gl.coverage_corpus import H, W
from tests.gl.line_corpus import GENERATORS
from tests.gl.test_per_fragment_state import assert_identical

pytestmark = pytest.mark.usefixtures("pipeline_engine")

CLEAR = (0.1, 0.2, 0.3, 0.4)
VS = ("in vec4 pos;\nin vec4 col;\nout vec4 v_col;\nflat out vec4 f_col;\nnoperspective out vec2 n;\n"
      "void main() { gl_Position = pos; v_col = col; f_col = col.wzyx; n = pos.xy; }")
FS = ("in vec4 v_col;\nflat in vec4 f_col;\nnoperspective in vec2 n;\nout vec4 c;\n"
      "void main() { c = v_col * 0.5 + f_col * 0.25 + vec4(n, float(gl_PrimitiveID % 5) * 0.2, 0.0) * 0.25; }")
WIDTHS = (1.0, 0.4, 1.5, 2.0, 3.3, 7.25)


@pytest.fixture(scope="module")
def program():
    return Program(VS, FS)


def compare(calls, depth_format="depth32f", size=(W, H)):
    """Draw ``calls`` into a 4-sample framebuffer by us and by llvmpipe; every sample identical. The
    number of covered samples."""
    fb = Framebuffer(*size, depth=depth_format, samples=4)
    fb.clear(CLEAR, 0.75)
    for call in calls:
        call.run(fb)
    ref, _ = reference_samples(size, calls, CLEAR, 0.75, depth_format)
    clear = to_unorm8(np.array(CLEAR))
    ours, theirs = np.any(fb.color != clear, -1), np.any(ref.color != clear, -1)
    assert np.array_equal(ours, theirs), f"coverage of {np.count_nonzero(ours != theirs)} samples differs"
    assert_identical(fb, ref)
    return int(np.count_nonzero(theirs))


def with_depth(pos, rng):
    """Clip positions with z spread over the depth range (the corpus has z = 0 mostly), w kept."""
    out = pos.copy()
    out[:, 2] = rng.uniform(-0.9, 0.9, len(pos)).astype(np.float32) * pos[:, 3]
    return out


@pytest.mark.parametrize("generator", GENERATORS, ids=[g.__name__ for g in GENERATORS])
def test_multisampled_lines_match_llvmpipe_sample_by_sample(generator, program):
    rng = np.random.default_rng(sum(map(ord, generator.__name__)))
    covered = 0
    for k in range(2):
        pos, mode = generator(rng)
        pos = with_depth(pos, rng)
        data = {"pos": pos, "col": rng.uniform(0, 1, (len(pos), 4)).astype(np.float32)}
        state = RenderState(cull="none", depth_test="less", line_width=WIDTHS[(2 * k + len(pos)) % len(WIDTHS)])
        covered += compare([DrawCall(program, data, mode=mode, state=state)])
    assert covered > 0 or generator.__name__ in ("near_plane", "leaving", "short")


def line_data(ends, size):
    """Lines between window positions ``ends`` (2L, 2) in a framebuffer of ``size``, z 0, colours alternating."""
    xy = np.asarray(ends, float) / [size[0] / 2, size[1] / 2] - 1
    pos = np.concatenate([xy, np.zeros((len(xy), 1)), np.ones((len(xy), 1))], 1).astype(np.float32)
    return {"pos": pos, "col": np.tile([[0.2, 0.4, 0.6, 0.8], [0.9, 0.1, 0.5, 0.3]], (len(xy) // 2, 1)).astype(np.float32)}


# llvmpipe's box of a line rounds for pixel centres, multisampled too: lines along a 64-pixel tile's edge lose
# the samples on the tile their box misses, lines shorter than the box's rounding are dropped, and a box
# outside the scissor drops the line though samples inside it are covered.
TILE_EDGES = {
    "across_x": ([[63.6, 21.5], [64.95, 21.5], [62.6, 30.5], [63.95, 30.5], [20.5, 40], [20.5, 66.2]], 1.0, None),
    "along_y": ([[10.5, 63.8], [30.5, 63.8], [40.5, 63.5], [60.5, 63.5], [70, 10.3], [90, 12.7]], 1.5, None),
    "short": ([[12, 21.5], [12, 21.25], [12.2, 25.5], [12.45, 25.5], [63.6, 11.5], [63.95, 11.5]], 1.0, None),
    "scissor_edge": ([[29.9, 5], [29.9, 20], [40, 5.2], [50, 5.2], [35, 30], [45, 34]], 1.5, (0, 6, 30, 50)),
}


@pytest.mark.parametrize("case", TILE_EDGES)
def test_multisampled_lines_are_binned_as_llvmpipe_bins_them(case, program):
    ends, width, scissor = TILE_EDGES[case]
    size = (130, 70)
    state = RenderState(cull="none", depth_test="always", line_width=width, scissor=scissor)
    compare([DrawCall(program, line_data(ends, size), mode="lines", state=state)], size=size)


def test_lines_with_multisample_off_into_a_multisampled_framebuffer_match_llvmpipe(program, rng):
    """GL_MULTISAMPLE off: the diamond-exit lines, each pixel's coverage written to all its samples."""
    pos, mode = GENERATORS[0](rng)
    data = {"pos": with_depth(pos, rng), "col": rng.uniform(0, 1, (len(pos), 4)).astype(np.float32)}
    assert compare([DrawCall(program, data, mode=mode, state=RenderState(cull="none", multisample=False,
                                                                         line_width=2.0))]) > 100


@pytest.mark.parametrize("polygon_mode", ["line", "point"])
def test_multisampled_polygon_modes_match_llvmpipe(polygon_mode, program, rng):
    n = 8
    xy = rng.uniform(-1, 1, (n, 1, 2)) + rng.uniform(-0.5, 0.5, (n, 3, 2))
    pos = np.concatenate([xy.reshape(-1, 2), rng.uniform(-0.8, 0.8, (3 * n, 1)), np.ones((3 * n, 1))], 1)
    data = {"pos": pos.astype(np.float32), "col": rng.uniform(0, 1, (3 * n, 4)).astype(np.float32)}
    calls = [DrawCall(program, data, state=RenderState(cull="none", polygon_mode=polygon_mode, line_width=w,
                                                       point_size=w + 1.0, polygon_offset=(1.0, 1.0)))
             for w in (1.0, 2.5)]
    assert compare(calls, "depth24_stencil8") > 100


def test_multisampled_points_match_llvmpipe_sample_by_sample(program, rng):
    """Points of sizes from one pixel to many, at sub-pixel positions, on the 1/256 grid and half-way between
    its steps (where the snap to it ties)."""
    n = 60
    ties = [0, 1 / 256, 0.5, 1 / 512, -1 / 512, 0.5 + 1 / 512, 3 / 512]
    px = np.where(rng.random((n, 1)) < 0.4, rng.uniform(0, [W, H], (n, 2)),
                  rng.integers(0, 4 * np.array([W, H]), (n, 2)) / 4.0 + rng.choice(ties, (n, 2)))
    xy = px / [W / 2, H / 2] - 1
    pos = np.concatenate([xy, rng.uniform(-0.9, 0.9, (n, 1)), np.ones((n, 1))], 1).astype(np.float32)
    col = rng.uniform(0, 1, (n, 4)).astype(np.float32)
    calls = [DrawCall(program, {"pos": pos[k::4], "col": col[k::4]}, mode="points",
                      state=RenderState(cull="none", depth_test="less", point_size=size))
             for k, size in enumerate((1.0, 1.7, 3.0, 5.5))]
    assert compare(calls) > 200

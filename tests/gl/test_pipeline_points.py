"""Points against llvmpipe: which pixels each covers, its values there and gl_PointCoord, bit for bit."""

import numpy as np
import pytest

from pipeline.errors import InputError
from pipeline.gl.draw import draw
from pipeline.gl.framebuffer import Framebuffer
from pipeline.gl.program import Program
from pipeline.gl.state import RenderState
from pipeline.reference.diff import diff_draw
from pipeline.reference.draw import reference_draw

pytestmark = pytest.mark.usefixtures("pipeline_engine")   # every test on both engines

W, H = 96, 64
VS = ("in vec4 pos;\nin vec4 col;\nin float size;\n"
      "out vec4 v_col;\nflat out vec4 f_col;\nnoperspective out vec2 n;\n"
      "void main() { gl_Position = pos; v_col = col; f_col = col.wzyx; n = pos.xy; gl_PointSize = size; }")
FS = ("in vec4 v_col;\nflat in vec4 f_col;\nnoperspective in vec2 n;\nout vec4 c;\n"
      "void main() { c = v_col * 0.5 + f_col * 0.25 + vec4(n, 0.0, 0.0) * 0.25; }")
# Sizes below a pixel, fractional, even and odd, and above GL's largest (255, clamped).
SIZES = np.array([0.3, 1, 1.5, 2, 2.5, 3, 4, 6.7, 12, 40, 300], np.float32)
VIEWPORTS = [None, (10, 5, 60, 40), (-20, -10, 100, 90), (7, 9, 33, 21)]


def point_cloud(rng, n=300, on_grid=False):
    """Points in and around the view volume (some behind the eye), with sizes and colours."""
    w = rng.uniform(0.3, 3, n)
    pos = np.stack([rng.uniform(-1.1, 1.1, n) * w, rng.uniform(-1.1, 1.1, n) * w,
                    rng.uniform(-1.1, 1.1, n) * w, w], 1).astype(np.float32)
    pos[::23, 3] *= -1
    if on_grid:      # centres on pixel centres and corners for the full-window viewport
        pos[:, :2] = (np.round(pos[:, :2] / pos[:, 3:] * 48) / 48 * pos[:, 3:]).astype(np.float32)
    return {"pos": pos, "col": rng.uniform(0, 1, (n, 4)).astype(np.float32), "size": rng.choice(SIZES, n)}


@pytest.mark.parametrize("case", range(12))
def test_points_match_llvmpipe_to_the_bit(case, rng):
    attributes = point_cloud(rng, on_grid=bool(case % 2))
    state = RenderState(depth_test=["less", None, "lequal"][case % 3], cull="none",
                        point_size=float(rng.choice([1, 2.5, 7, 100])), program_point_size=case % 3 == 1,
                        viewport=VIEWPORTS[case % 4])
    report = diff_draw((W, H), Program(VS, FS), attributes, mode="points", state=state, isolated=bool(case % 2))
    assert report.stage("coverage").compared == W * H
    for stage in report.stages:
        assert stage.differing == 0, str(report)
        if stage.stage == "depth" or stage.stage.startswith("interpolated"):
            assert stage.max_error == 0, str(report)
    assert report.stage("interpolated v_col").compared > 500


def test_point_coord_matches_llvmpipe_to_the_bit(rng):
    program = Program("in vec4 pos;\nin float size;\nvoid main() { gl_Position = pos; gl_PointSize = size; }",
                      "out vec4 c;\nvoid main() { c = vec4(gl_PointCoord, gl_FragCoord.z, 1.0); }")
    gx, gy = np.meshgrid(np.arange(8, 128, 16), np.arange(8, 96, 16))      # apart, so none overlaps another
    n = gx.size
    w = rng.uniform(0.3, 3, n)
    x, y = gx.ravel() + rng.uniform(-1, 1, n), gy.ravel() + rng.uniform(-1, 1, n)
    pos = np.stack([(x / 128 * 2 - 1) * w, (y / 96 * 2 - 1) * w, rng.uniform(-0.9, 0.9, n) * w, w], 1)
    attributes = {"pos": pos.astype(np.float32), "size": rng.uniform(0.5, 13, n).astype(np.float32)}
    state = RenderState(depth_test=None, program_point_size=True)
    trace = draw(Framebuffer(128, 96), program, attributes, mode="points", state=state, trace=True)
    ours = np.zeros((96, 128, 4), np.float32)
    for f, shaded in zip(trace.fragments, trace.shaded_fragments):
        ours[f.y, f.x] = shaded.color
    ref = reference_draw((128, 96), program, attributes, mode="points", state=state, float_color=True,
                         clear_color=(0, 0, 0, 0))
    assert (ref.color[..., 3] > 0).sum() > 1000
    assert np.array_equal(ours, ref.color)
    # gl_PointCoord runs left to right and top to bottom across each point.
    f, c = trace.fragments[0], trace.shaded_fragments[0].color
    big = f.primitive_id == np.argmax(attributes["size"])
    assert np.corrcoef(f.x[big], c[big, 0])[0, 1] > 0.99 and np.corrcoef(f.y[big], c[big, 1])[0, 1] < -0.99


def test_a_point_covers_its_square_of_pixel_centres():
    program = Program("in vec4 pos;\nvoid main() { gl_Position = pos; }", "out vec4 c;\nvoid main() { c = vec4(1.0); }")

    def covered(window_xy, size):
        pos = np.array([[window_xy[0] / 16 - 1, window_xy[1] / 16 - 1, 0, 1]], np.float32)   # 32x32 window
        fb = Framebuffer(32, 32)
        fb.clear((0, 0, 0, 0))
        draw(fb, program, {"pos": pos}, mode="points", state=RenderState(point_size=size))
        ys, xs = np.nonzero(fb.color[..., 0])
        return sorted(set(xs.tolist())), sorted(set(ys.tolist())), len(xs)

    assert covered((10.5, 20.5), 3) == ([9, 10, 11], [19, 20, 21], 9)      # centred on a pixel centre
    assert covered((10, 20), 2) == ([9, 10], [19, 20], 4)                  # centred on a pixel corner
    assert covered((10, 20), 1) == ([9], [19], 1)                          # square [9.5, 10.5): centre 9.5 in
    assert covered((10.5, 20.5), 0.25) == ([10], [20], 1)                  # never under one pixel


def test_points_outside_the_view_volume_or_not_finite_are_dropped():
    program = Program("in vec4 pos;\nvoid main() { gl_Position = pos; }", "out vec4 c;\nvoid main() { c = vec4(1.0); }")
    pos = np.array([[0, 0, 0, 1], [1.5, 0, 0, 1], [0, 0, 2, 1], [0, 0, 0, -1], [np.nan, 0, 0, 1], [0, 0, 0, 0],
                    [0.5, 0.5, 0.5, 1]], np.float32)
    t = draw(Framebuffer(16, 16), program, {"pos": pos}, mode="points", state=RenderState(point_size=3), trace=True)
    assert t.clipped.primitive_id.tolist() == [0, 6]
    assert t.clipped.dropped_nonfinite.tolist() == [4]
    assert t.counts["fragments"] == 18 and t.rasterised.primitive_id.tolist() == [0, 0, 6, 6]


def test_point_size_is_checked():
    for bad in (0, -1, 256, float("nan")):
        with pytest.raises(InputError, match=r"point_size must be in \(0, 255\] pixels, got"):
            RenderState(point_size=bad)

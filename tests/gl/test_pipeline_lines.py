"""Lines against llvmpipe: the diamond-exit rule's coverage, pixel for pixel, and values along them, bit for bit."""

import numpy as np
import pytest

from pipeline.errors import InputError
from pipeline.gl.draw import draw
from pipeline.gl.framebuffer import Framebuffer
from pipeline.gl.program import Program
from pipeline.gl.state import RenderState
from pipeline.reference.diff import diff_draw
from pipeline.reference.draw import reference_coverage
from tests.gl.line_corpus import GENERATORS
from tests.gl.test_pipeline_coverage import compare_coverage

pytestmark = pytest.mark.usefixtures("pipeline_engine")   # every test on both engines

DRAWS_PER_GENERATOR = 40
VS = ("in vec4 pos;\nin vec4 col;\nout vec4 v_col;\nflat out vec4 f_col;\nnoperspective out vec2 n;\n"
      "void main() { gl_Position = pos; v_col = col; f_col = col.wzyx; n = pos.xy; }")
FS = ("in vec4 v_col;\nflat in vec4 f_col;\nnoperspective in vec2 n;\nout vec4 c;\n"
      "void main() { c = v_col * 0.5 + f_col * 0.25 + vec4(n, float(gl_PrimitiveID % 5) * 0.2, 0.0) * 0.25; }")


@pytest.mark.parametrize("generator", GENERATORS, ids=[g.__name__ for g in GENERATORS])
def test_line_coverage_identical_to_llvmpipe(generator):
    rng = np.random.default_rng(sum(map(ord, generator.__name__)))
    m = np.eye(4, dtype=np.float32)
    for k in range(DRAWS_PER_GENERATOR):
        pos, mode = generator(rng)
        state = RenderState(depth_test=None, cull="none", line_width=(1, 1, 2, 3)[k % 4])
        ref, failure = compare_coverage(pos, m, mode, state)
        assert ref.count.sum() > 0 or generator.__name__ in ("near_plane", "leaving", "short")
        if failure:
            pytest.fail(f"{generator.__name__} draw {k} ({mode}, width {state.line_width}), {failure}")


@pytest.mark.parametrize("mode", ["lines", "line_strip", "line_loop"])
@pytest.mark.parametrize("isolated", [False, True], ids=["end-to-end", "isolated"])
def test_lines_match_llvmpipe_to_the_bit(mode, isolated, rng):
    """Smooth, flat and noperspective varyings and depth along lines that are clipped, in perspective."""
    n = 120
    w = rng.uniform(0.3, 3, n)
    pos = np.stack([rng.uniform(-1.6, 1.6, n) * w, rng.uniform(-1.6, 1.6, n) * w,
                    rng.uniform(-1.2, 1.2, n) * w, w], 1).astype(np.float32)
    attributes = {"pos": pos, "col": rng.uniform(0, 1, (n, 4)).astype(np.float32)}
    state = RenderState(depth_test="less", cull="back")          # culling leaves lines alone
    report = diff_draw((96, 64), Program(VS, FS), attributes, mode=mode, state=state, isolated=isolated)
    for stage in report.stages:
        assert stage.differing == 0, str(report)
        if stage.stage == "depth" or stage.stage.startswith("interpolated"):
            assert stage.max_error == 0, str(report)
    assert report.stage("interpolated v_col").compared > 1000


def test_diamond_exit_draws_a_strip_joint_once():
    """A strip through pixel centres: each segment draws its first pixel, not its last (GL 4.6, 14.5.1)."""
    program = Program("in vec4 pos;\nvoid main() { gl_Position = pos; }", "out vec4 c;\nvoid main() { c = vec4(1.0); }")
    centres = np.array([[2.5, 5.5], [10.5, 5.5], [10.5, 12.5], [3.5, 19.5]])      # along x, y, then a diagonal
    pos = np.concatenate([centres / 16 - 1, np.zeros((4, 1)), np.ones((4, 1))], axis=1).astype(np.float32)
    trace = draw(Framebuffer(32, 32), program, {"pos": pos}, mode="line_strip",
                 state=RenderState(depth_test=None), trace=True)
    f = trace.fragments[0]
    hits = {}
    for x, y, p in zip(f.x.tolist(), f.y.tolist(), f.primitive_id.tolist()):
        hits.setdefault((x, y), []).append(p)
    assert hits[(2, 5)] == [0] and hits[(10, 5)] == [1] and hits[(10, 12)] == [2]      # joints: once each
    assert (3, 19) not in hits                                                         # the strip's last end
    assert sorted(x for (x, y), p in hits.items() if p == [0]) == list(range(2, 10))
    assert all(len(p) == 1 for p in hits.values())
    ref = reference_coverage((32, 32), program, {"pos": pos}, mode="line_strip", state=RenderState(depth_test=None))
    assert {(int(x), int(y)) for y, x in np.argwhere(ref.count)} == set(hits)


def test_line_width_is_checked():
    for bad in (0, -2, 300, float("nan")):
        with pytest.raises(InputError, match=r"line_width must be in \(0, 255\] pixels, got"):
            RenderState(line_width=bad)


def test_non_finite_lines_are_dropped_and_the_trace_says_so():
    program = Program("in vec4 pos;\nvoid main() { gl_Position = pos; }", "out vec4 c;\nvoid main() { c = vec4(1.0); }")
    pos = np.array([[-0.5, 0, 0, 1], [0.5, 0, 0, 1], [np.inf, 0, 0, 1], [0, 0.5, 0, 1], [0, 0, 0, 1], [0, 0, 0, 1],
                    [-0.5, -0.5, 0, 1], [0.5, np.nan, 0, 1]], np.float32)
    t = draw(Framebuffer(32, 32), program, {"pos": pos}, mode="lines", state=RenderState(depth_test=None), trace=True)
    assert t.clipped.dropped_nonfinite.tolist() == [1, 3]
    assert t.clipped.primitive_id.tolist() == [0, 2]          # line 2 has no length: set up, then dropped
    assert set(t.rasterised.primitive_id.tolist()) == {0} and t.counts["fragments"] == 16

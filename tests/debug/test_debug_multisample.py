"""The pixel history of a multisampled draw: each sample's coverage, depth and colour, as the draw made them."""

import numpy as np
import pytest

import pipeline as pl
from pipeline.debug.steps import pixel

VS = "in vec4 pos;\nin vec4 col;\nout vec4 v_col;\nvoid main() { gl_Position = pos; v_col = col; }"
FS = "in vec4 v_col;\nout vec4 c;\nvoid main() { c = v_col; }"


@pytest.mark.parametrize("state", [pl.RenderState(cull="none"), pl.RenderState(cull="none", blend=pl.Blend(),
                                                                                 sample_mask=0b1011)])
def test_every_sample_of_an_edge_pixel_is_replayed_to_the_draws_own_values(state):
    pos = np.array([[-1, -1, 0.2, 1], [1, -0.7, 0.2, 1], [-1, 1, 0.2, 1],          # two overlapping triangles,
                    [-0.8, -1, -0.5, 1], [1, 1, 0.6, 1], [-1, 0.5, 0.6, 1]], np.float32)   # one sloped in depth
    col = np.array([[1, 0, 0, 0.6]] * 3 + [[0, 1, 0, 0.7]] * 3, np.float32)
    fb = pl.Framebuffer(12, 12, samples=4)
    fb.clear((0, 0, 0.5, 1))
    trace = pl.draw(fb, pl.Program(VS, FS), {"pos": pos, "col": col}, state=state, trace=True)
    resolved = pl.Framebuffer(12, 12)
    pl.blit(fb, resolved)
    partly = [(x, y) for y in range(12) for x in range(12) if len({tuple(c) for c in fb.color[y, x]}) > 1]
    assert partly
    for x, y in partly[:6]:
        history = pixel(trace, x, y)
        assert [f.tolist() for f in history.sample_finals] == fb.color[y, x].tolist()
        assert history.final.tolist() == resolved.color[y, x].tolist()
        for s, steps in enumerate(history.samples):
            written = [st for st in steps if st.result is not None]
            assert all(st.covered for st in written)
            if written:
                assert fb.depth[y, x, s] == np.float32(written[-1].depth) or state.depth_test is None
        text = str(history)
        assert "sample 3 at (0.625, 0.875)" in text and "resolved" in text


def test_a_draw_with_multisample_off_tests_sample_0_and_writes_all():
    fb = pl.Framebuffer(6, 6, samples=4)
    fb.clear((0, 0, 0, 1))
    tri = np.array([[-1, -1, 0, 1], [1, -1, 0, 1], [-1, 1, 0, 1]], np.float32)
    trace = pl.draw(fb, pl.Program(VS, FS), {"pos": tri, "col": np.ones((3, 4), np.float32)},
                    state=pl.RenderState(multisample=False), trace=True)
    history = pixel(trace, 1, 1)
    assert [f.tolist() for f in history.sample_finals] == fb.color[1, 1].tolist() == [[255, 255, 255, 255]] * 4
    assert all(steps[0].depth_passed for steps in history.samples)

"""A clipped primitive whose fan of triangles folds over itself: the depth test takes its fragments in order.

A vertex with w = 1e-30 lands far outside the window; the user clip plane cuts
the strip's first triangle into a fan of four whose window positions, rounded,
fold back over each other, so the one primitive covers some pixels twice. GL
tests the fan's triangles one after another (llvmpipe sets each up and bins it
in order); the NumPy stages once took one primitive's fragments as on distinct
pixels, all tested against (and blended with) the buffer as it was before
the primitive. The
oracle is GL's order itself: the traced fragments folded one by one through
the ``less`` test. (llvmpipe's clipper places the fan's new vertex otherwise
here and does not fold, so its image is no oracle for this case.)
"""

from __future__ import annotations

import numpy as np
import pytest

from pipeline import Blend, Framebuffer, Program, RenderState, draw

pytestmark = pytest.mark.usefixtures("pipeline_engine")   # every test on both engines

VS = ("#version 330 core\nin vec4 p;\nin vec2 d;\n"
      "void main() { gl_Position = p; gl_ClipDistance[0] = d.x; gl_ClipDistance[1] = d.y; }")
FS = "#version 330 core\nout vec4 o;\nvoid main() { o = vec4(gl_FragCoord.z, 0.5, 0.25, 1.0); }"
STATE = RenderState(depth_test="less", cull="none", clip_distances=(1,))


def _attributes() -> dict[str, np.ndarray]:
    p = np.zeros((4, 4), np.float32)
    p[:, 3] = [1.6233699, 0.0625, 1e-30, 0.0625]
    p[0, 2], p[1, 1], p[2, 0] = 2.4350548, 5.7238284e-02, 1.0507087e-30
    d = np.zeros((4, 2), np.float32)
    d[3, 1] = -0.8303557
    return {"p": p, "d": d}


def _draw(trace: bool, fs: str = FS, state: RenderState = STATE):
    fb = Framebuffer(37, 23)
    fb.clear((0.1, 0.2, 0.3, 1.0))
    out = draw(fb, Program(VS, fs), _attributes(), mode="triangle_strip", state=state, trace=trace)
    return fb, out


def test_a_folded_clipped_fan_is_depth_tested_fragment_after_fragment():
    fb, out = _draw(trace=True)
    x = np.concatenate([f.x for f in out.fragments])
    y = np.concatenate([f.y for f in out.fragments])
    z = np.concatenate([f.depth for f in out.fragments])
    primitive = np.concatenate([f.primitive_id for f in out.fragments])
    pixel = y.astype(np.int64) * fb.width + x
    # The case folds: one primitive cut into several triangles covers some pixel twice.
    assert out.counts["rasterised_triangles"] > 1 and len(np.unique(primitive)) == 1
    assert len(np.unique(pixel)) < len(pixel)
    expected = np.ones(fb.width * fb.height, np.float32)
    passed = 0
    for p, zi in zip(pixel.tolist(), np.clip(z, 0, 1).astype(np.float32)):
        if zi < expected[p]:
            expected[p] = zi
            passed += 1
    assert np.array_equal(fb.depth.reshape(-1).view(np.uint32), expected.view(np.uint32))
    assert out.counts["shaded_fragments"] == passed < len(pixel)
    untraced, _ = _draw(trace=False)
    assert np.array_equal(untraced.depth.view(np.uint32), fb.depth.view(np.uint32))
    assert np.array_equal(untraced.color, fb.color)


def test_a_folded_clipped_fan_blends_each_of_its_fragments():
    """Additive blending (one, one) of a constant colour: a pixel gets the clear colour plus its fragments'
    colour once per fragment, saturated (8 bits)."""
    fs = "#version 330 core\nout vec4 o;\nvoid main() { o = vec4(0.25, 0.125, 0.0625, 0.5); }"
    state = RenderState(depth_test=None, cull="none", clip_distances=(1,), blend=Blend("one", "one", "one", "one"))
    fb, out = _draw(trace=True, fs=fs, state=state)
    cleared = Framebuffer(37, 23)
    cleared.clear((0.1, 0.2, 0.3, 1.0))
    count = np.zeros(fb.width * fb.height, np.int64)
    for f in out.fragments:
        np.add.at(count, f.y.astype(np.int64) * fb.width + f.x, 1)
    assert count.max() > 1                              # the fan covers some pixel twice
    src = np.array([64, 32, 16, 128])                   # round(255 * colour)
    expected = np.minimum(cleared.color.reshape(-1, 4) + count[:, None] * src, 255).astype(np.uint8)
    assert np.array_equal(fb.color.reshape(-1, 4), expected)
    untraced, _ = _draw(trace=False, fs=fs, state=state)
    assert np.array_equal(untraced.color, fb.color)

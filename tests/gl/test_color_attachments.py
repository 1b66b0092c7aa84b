"""Several colour attachments of GL's formats against llvmpipe: located outputs, glDrawBuffers, glColorMaski,
glBlendFunci, GL's conversion on write (unorm rounding, half floats, sRGB encoding, integers untouched),
glClear and glClearBuffer. Every attachment identical to llvmpipe's."""

import os
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from pipeline.errors import InputError
from pipeline.gl.draw import DrawCall
from pipeline.gl.framebuffer import COLOR_FORMATS, Framebuffer
from pipeline.gl.program import Program
from pipeline.gl.state import Blend, RenderState
from pipeline.reference.draw import reference_frame

W, H = 32, 24
CLEAR = (0.1, 0.2, 0.3, 0.4)
VS = "in vec4 pos;\nin vec4 col;\nout vec4 v_col;\nvoid main() { gl_Position = pos; v_col = col; }"
# Five outputs: an 8-bit colour, floats out of [0, 1] and large, unsigned and signed integers past 2^24.
FS = """in vec4 v_col;
layout(location = 0) out vec4 c0;
layout(location = 1) out vec4 c1;
layout(location = 2) out vec4 c2;
layout(location = 3) out uvec4 c3;
layout(location = 4) out ivec4 c4;
void main() {
    c0 = v_col; c1 = v_col * 3.0 - 1.0; c2 = v_col.bgra * 1000.5;
    c3 = uvec4(v_col * 4e9); c4 = ivec4((v_col - 0.5) * 4e9);
}"""
# Each format at each attachment kind it can take: locations 0-2 float, 3 unsigned, 4 signed. rgba16f is drawn
# by llvmpipe in a process of its own (test_half_float_attachments_in_a_process_of_their_own, below).
SETS = [("rgba8", "rgba32f", "rgba32f", "rgba32ui", "rgba32i"),
        ("srgb8_alpha8", "r8", "rg32f", "r32ui", "r32i"),
        ("rg8", "r32f", "rgba32f", "r32ui", "rgba32i")]
HALF_SETS = [("rgba8", "rgba16f", "rgba32f", "rgba32ui", "rgba32i"), ("rg8", "r32f", "rgba16f", "r32ui", "rgba32i")]


@pytest.fixture(scope="module")
def program():
    return Program(VS, FS)


def triangles(rng, n=8):
    xy = rng.uniform(-1.3, 1.3, (3 * n, 2))
    pos = np.concatenate([xy, rng.uniform(-0.9, 0.9, (3 * n, 1)), np.ones((3 * n, 1))], axis=1).astype(np.float32)
    return {"pos": pos, "col": rng.uniform(0, 1, (3 * n, 4)).astype(np.float32)}


def both(call, formats):
    fb = Framebuffer(W, H, color=formats)
    fb.clear(CLEAR, 0.75)
    call.run(fb)
    return fb, reference_frame((W, H), [call], CLEAR, 0.75, color_formats=formats)


def assert_identical(fb, ref):
    for i, (ours, theirs) in enumerate(zip(fb.attachments, ref.attachments)):
        assert ours.dtype == theirs.dtype and np.array_equal(ours, theirs), \
            f"attachment {i} ({fb.color_formats[i]}): {np.count_nonzero(ours != theirs)} values differ"


STATES = {
    "default": RenderState(cull="none"),
    "srgb and masks": RenderState(cull="none", framebuffer_srgb=True,
                                  color_masks=((True, False, True, True), (False, True, True, True))),
    "draw buffers": RenderState(cull="none", draw_buffers=(1, 0, None, 3, 4)),
    "logic op": RenderState(cull="none", logic_op="xor"),
}


@pytest.mark.parametrize("formats", SETS, ids=lambda f: "-".join(f))
@pytest.mark.parametrize("name", list(STATES))
def test_attachments_match_llvmpipe(formats, name, program, rng):
    fb, ref = both(DrawCall(program, triangles(rng), state=STATES[name]), formats)
    assert_identical(fb, ref)
    covered = fb.depth != np.float32(0.75)
    written = [len(np.unique(a[covered])) > 10 for a in fb.attachments]   # (a mask or GL_NONE leaves some alone)
    assert covered.mean() > 0.2 and sum(written) >= 3


def test_every_colour_format_is_drawn():
    assert {f for s in SETS + HALF_SETS for f in s} == set(COLOR_FORMATS)


def test_half_float_attachments_in_a_process_of_their_own():
    """rgba16f attachments (half floats rounded toward zero) against llvmpipe, with every state above and float
    blending. In a process of its own: once llvmpipe has drawn into a half-float target after a draw of ours,
    it no longer flushes denormals in later shaders of the process (measured; the GLSL corpus's denormal
    cases then fail), so the draw must not share the test run's process."""
    import subprocess
    import sys

    script = Path(__file__).with_name("half_float_check.py")
    done = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=300,
                          env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)})
    assert done.returncode == 0, done.stdout + done.stderr
    assert "identical" in done.stdout


def test_per_buffer_blending_on_8_bit_attachments(program, rng):
    state = RenderState(cull="none", draw_buffers=(1, 0, None, 3, 4),
                        blends=(Blend(), Blend("one", "one", "one", "one", "reverse_subtract"), None))
    for formats in (SETS[0][:1] + ("rgba8",) + SETS[0][2:], ("srgb8_alpha8", "rgba8", "r32f", "r32ui", "r32i")):
        fb, ref = both(DrawCall(program, triangles(rng), state=state), formats)
        assert_identical(fb, ref)


def test_clear_and_clear_buffer():
    fb = Framebuffer(4, 3, color=("rgba16f", "r32ui", "rg8"))
    fb.clear((0.5, -2.0, 3.0, 1.0))
    assert fb.attachments[0][0, 0].tolist() == [0.5, -2.0, 3.0, 1.0]        # float targets: not clamped
    assert fb.attachments[1][0, 0, 0] == np.float32(0.5).view(np.uint32)    # llvmpipe's bits for an integer one
    assert fb.attachments[2][0, 0].tolist() == [128, 0]
    fb.clear_buffer(1, np.array([7, 8, 9, 10]))
    fb.clear_buffer(0, [1.0, 2.0, 3.0, 4.0])
    assert fb.attachments[1][..., 0].tolist() == [[7] * 4] * 3 and fb.attachments[0][2, 3].tolist() == [1, 2, 3, 4]
    with pytest.raises(InputError, match=r"clear_buffer value for a r32ui attachment must be 4 whole numbers"):
        fb.clear_buffer(1, [0.5, 0, 0, 0])
    with pytest.raises(InputError, match=r"clear_buffer attachment must be in \[0, 2\], got 3"):
        fb.clear_buffer(3, [0, 0, 0, 0])


def test_bad_attachment_state_is_refused_by_name(program, rng):
    with pytest.raises(InputError, match=r"framebuffer color must be a format or a tuple of 1 to 8 formats"):
        Framebuffer(4, 4, color=("rgba8", "rgb8"))
    with pytest.raises(InputError, match=r"draw_buffers may name each attachment once"):
        RenderState(draw_buffers=(0, 0))
    with pytest.raises(InputError, match=r"draw_buffers must be 1 to 8 colour attachments"):
        RenderState(draw_buffers=(9,))
    with pytest.raises(InputError, match=r"color_masks must be one colour mask"):
        RenderState(color_masks=((True, True),))
    with pytest.raises(InputError, match=r"blends must be a Blend or None"):
        RenderState(blends=("one",))
    fb = Framebuffer(W, H, color=("rgba8", "r8"))
    with pytest.raises(InputError, match=r"blending a r8 attachment \(attachment 1\) is not modelled yet"):
        DrawCall(program, triangles(rng), state=RenderState(cull="none", blend=Blend())).run(fb)
    with pytest.raises(InputError, match=r"one-channel float attachment with src_alpha, one_minus_src_alpha and "
                                         r"subtract is not modelled"):
        DrawCall(program, triangles(rng), state=RenderState(cull="none", blend=Blend(
            equation_rgb="subtract"))).run(Framebuffer(W, H, color=("rgba8", "r32f")))
    fb = Framebuffer(W, H, color=("rgba8", "rgba32f"))
    with pytest.raises(InputError, match=r"sends location 0 to colour attachment 5, but the framebuffer has 2"):
        DrawCall(program, triangles(rng), state=RenderState(cull="none", draw_buffers=(5,))).run(fb)


@pytest.mark.parametrize("fmt", ["rgba32f", "srgb8_alpha8", "rg8"])
def test_one_output_into_one_attachment_of_another_format(fmt, rng):
    one = Program(VS, "in vec4 v_col;\nout vec4 c;\nvoid main() { c = v_col * 1.5 - 0.25; }")
    fb, ref = both(DrawCall(one, triangles(rng), state=RenderState(cull="none", framebuffer_srgb=True)), (fmt,))
    assert_identical(fb, ref)


def test_render_to_texture_feeds_the_next_draw(program, rng):
    """Pass 1 writes a G-buffer (its attachments as llvmpipe writes them: above); pass 2 samples a float
    attachment and the depth buffer (a shadow map's compare) of it: the second pass as llvmpipe draws it."""
    first = Framebuffer(W, H, color=("rgba8", "rgba32f", "rgba32f", "rgba32ui", "rgba32i"))
    first.clear(CLEAR, 1.0)
    DrawCall(program, triangles(rng), state=RenderState(cull="none")).run(first)
    albedo, depth = first.texture(1, mag_filter="nearest"), first.texture("depth", compare_mode="compare_ref_to_texture")
    second = Program(VS, """in vec4 v_col;
uniform sampler2D albedo;
uniform sampler2DShadow depth;
out vec4 c;
void main() {
    vec2 uv = gl_FragCoord.xy / vec2(32.0, 24.0);
    c = vec4(texture(albedo, uv).rgb * 0.25, texture(depth, vec3(uv, 0.5)));
}""")
    quad = {"pos": np.array([[-1, -1, 0, 1], [3, -1, 0, 1], [-1, 3, 0, 1]], np.float32), "col": np.ones((3, 4), np.float32)}
    call = DrawCall(second, quad, {"albedo": albedo, "depth": depth}, state=RenderState(cull="none"))
    fb, ref = both(call, ("rgba8",))
    assert_identical(fb, ref)
    assert len(np.unique(fb.color[..., 3])) == 2 and len(np.unique(fb.color[..., :3].reshape(-1, 3), axis=0)) > 8


FLOAT_BLENDS = [Blend(), Blend("one_minus_src_alpha", "src_alpha"), Blend("one", "one", "one", "one"),
                Blend("dst_color", "one_minus_src_alpha", "constant_alpha", "src_alpha_saturate", "subtract",
                      "reverse_subtract"),
                Blend("one", "one", "one", "one", "min", "max"), Blend("constant_color", "one_minus_dst_alpha")]


@pytest.mark.parametrize("b", FLOAT_BLENDS, ids=lambda b: f"{b.src_rgb}-{b.dst_rgb}-{b.equation_rgb}")
def test_float_attachments_blend_as_llvmpipe_does(b, program, rng):
    """In float32, unclamped, stored back as the format takes it (half floats toward zero); a one-channel
    target blends a factor and its complement as lerps (llvmpipe's, measured)."""
    state = RenderState(cull="none", depth_test=None, blend=b, blend_color=(0.3, 0.6, 0.9, 0.45))
    for formats in (("rgba8", "rgba32f", "rgba32f", "r32ui", "r32i"), ("rgba8", "r32f", "rg32f", "r32ui", "r32i")):
        fb, ref = both(DrawCall(program, triangles(rng), state=state), formats)
        assert_identical(fb, ref)


COMPLEMENTS = [(x, "one_minus_" + x) for x in ("src_color", "dst_alpha", "constant_color", "constant_alpha")] \
    + [("one_minus_dst_color", "dst_color"), ("one_minus_constant_alpha", "constant_alpha")]


@pytest.mark.parametrize("pair", COMPLEMENTS, ids="-".join)
def test_blend_color_is_unclamped_for_float_targets_and_clamped_for_8_bit_ones(pair, program, rng):
    """glBlendColor out of [0, 1]: a float target blends the constant as given, an 8-bit one clamps it (GL 3.0 on,
    llvmpipe); a one-channel float target blends a factor and its complement as llvmpipe's lerp."""
    state = RenderState(cull="none", depth_test=None, blend=Blend(*pair, "constant_alpha", "one_minus_constant_alpha"),
                        blend_color=(2.0, -1.0, 0.5, 1.5))
    assert state.blend_color == (2.0, -1.0, 0.5, 1.5)
    formats = ("rgba8", "r32f", "rgba32f", "r32ui", "r32i")
    call = DrawCall(program, triangles(rng), state=state)
    fb, ref = both(call, formats)
    assert_identical(fb, ref)
    clamped = Framebuffer(W, H, color=formats)       # the constant clamped: another float picture, the same 8-bit one
    clamped.clear(CLEAR, 0.75)
    DrawCall(program, call.attributes, state=replace(state, blend_color=(1.0, 0.0, 0.5, 1.0))).run(clamped)
    assert np.array_equal(clamped.color, fb.color) and not np.array_equal(clamped.attachments[2], fb.attachments[2])

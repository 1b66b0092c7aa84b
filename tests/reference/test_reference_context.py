"""The reference GL context (OSMesa, or EGL/llvmpipe) renders."""

import ctypes.util

import numpy as np
import pytest

from pipeline.reference import context as ref

HAS_OSMESA = ctypes.util.find_library("OSMesa") is not None


def read_clear(ctx, rgba):
    with ref.offscreen(ctx, (8, 4)) as fbo:
        ctx.clear(*rgba)
        return np.frombuffer(fbo.read(components=4), np.uint8).reshape(4, 8, 4)


def draw_triangle(ctx):
    """A red triangle over the lower-left half of a 16x16 target, via a 3.30 core shader pair."""
    prog = ctx.program(
        vertex_shader="#version 330 core\nin vec2 p; void main() { gl_Position = vec4(p, 0.0, 1.0); }",
        fragment_shader="#version 330 core\nout vec4 c; void main() { c = vec4(1.0, 0.0, 0.0, 1.0); }",
    )
    vbo = ctx.buffer(np.array([-1, -1, 1, -1, -1, 1], dtype="f4").tobytes())
    vao = ctx.vertex_array(prog, [(vbo, "2f", "p")])
    with ref.offscreen(ctx, (16, 16)) as fbo:
        ctx.clear(0, 0, 0, 1)
        vao.render()
        img = np.frombuffer(fbo.read(components=4), np.uint8).reshape(16, 16, 4)
    for obj in (vao, vbo, prog):
        obj.release()
    return img


@pytest.mark.parametrize("backend", [
    pytest.param("osmesa", marks=pytest.mark.skipif(not HAS_OSMESA, reason="no libOSMesa (Mesa >= 25.1)")),
    "egl",
])
def test_backend_clears_and_draws(backend):
    ctx = ref.reference_context(backend)
    assert ctx.extra["backend"] == backend
    assert ctx.version_code >= 330
    assert "llvmpipe" in ctx.info["GL_RENDERER"]
    np.testing.assert_array_equal(read_clear(ctx, (0.25, 0.5, 0.75, 1.0))[0, 0], [64, 128, 191, 255])
    img = draw_triangle(ctx)
    # Row 0 is the bottom (glReadPixels order): pixel (0, 0) is inside, (15, 15) is not.
    np.testing.assert_array_equal(img[0, 0], [255, 0, 0, 255])
    np.testing.assert_array_equal(img[15, 15], [0, 0, 0, 255])
    covered = (img[..., 0] == 255).sum()
    assert 16 * 15 / 2 <= covered <= 16 * 17 / 2
    assert ctx.error == "GL_NO_ERROR"


def test_offscreen_targets_can_follow_each_other():
    ctx = ref.reference_context()
    for value in (0.0, 1.0, 0.5):
        with ref.offscreen(ctx, (4, 4), colors=[(4, "f4"), (1, "f4")]) as fbo:
            ctx.clear(value, value, value, value)
            data = np.frombuffer(fbo.read(components=4, dtype="f4"), np.float32)
            assert np.all(data == np.float32(value))
    assert ctx.error == "GL_NO_ERROR"


def test_default_backend_prefers_osmesa():
    ctx = ref.reference_context()
    assert ctx.extra["backend"] == ("osmesa" if HAS_OSMESA else "egl")
    assert ref.describe(ctx).startswith(ctx.extra["backend"] + ": llvmpipe")


def test_unknown_backend_is_an_error():
    with pytest.raises(ValueError, match=r"backend must be 'osmesa' or 'egl', got 'vulkan'"):
        ref.reference_context("vulkan")


SECOND_CONTEXT = """
import numpy as np
from pipeline.glsl import compile_shader
from pipeline.reference.context import reference_context
from pipeline.reference.shaders import run_vertex_shader

reference_context()                      # the default context
reference_context("{other}")             # a second one, made current when it is created
shader = compile_shader("in vec4 p;\\nvoid main() {{ gl_Position = p * 2.0; }}", "vertex")
p = np.arange(12, dtype=np.float32).reshape(3, 4)
assert np.array_equal(run_vertex_shader(shader, {{"p": p}}, {{}})["gl_Position"], p * 2)
"""


@pytest.mark.parametrize("other", [
    pytest.param("osmesa", marks=pytest.mark.skipif(not HAS_OSMESA, reason="no libOSMesa (Mesa >= 25.1)")),
    "egl",
])
def test_default_context_still_works_after_another_was_made_current(other):
    """Mesa has one current-context slot per thread: the cached context must take it back on every use."""
    import subprocess
    import sys

    proc = subprocess.run([sys.executable, "-c", SECOND_CONTEXT.format(other=other)], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr

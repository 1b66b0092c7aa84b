"""No state a caller leaves in the shared reference context changes the next reference draw (reference.defaults).

Each case sets one piece of GL state with a raw GL call, as another test or a
user's own moderngl code might, and the reference draw (textured in both
stages, generated mipmaps, a flat varying, indexed) must be the one made on a
clean context, bit for bit, and the same as ours.
"""

import ctypes

import numpy as np
import pytest

import pipeline as pl
from pipeline.reference.context import gl_function, reference_context
from pipeline.reference.defaults import reset_state
from pipeline.reference.draw import reference_draw
from pipeline.reference.shaders import run_fragment_shader

U, I, F = ctypes.c_uint, ctypes.c_int, ctypes.c_float
VERTEX = """#version 330 core
in vec4 position;
in vec2 uv_in;
uniform sampler2D tex;
out vec2 uv;
out vec4 shade;
flat out vec4 tint;
void main() {
    gl_Position = position;
    uv = uv_in;
    shade = texture(tex, uv_in) + textureLod(tex, uv_in, 1.0);
    tint = vec4(float(gl_VertexID) / 4.0, 0.5, 0.25, 1.0);
}
"""
FRAGMENT = """#version 330 core
in vec2 uv;
in vec4 shade;
flat in vec4 tint;
uniform sampler2D tex;
out vec4 color;
void main() { color = shade * 0.25 + texture(tex, uv) * 0.25 + tint * 0.5; }
"""
# A quad as two triangles whose indices hold 1, the restart index a case sets; the last vertex provokes.
QUAD = np.array([[-1, -1, 0, 1], [1, -1, 0, 1], [-1, 1, 0, 1], [1, 1, 0, 1]], np.float32)
INDICES = np.array([0, 1, 2, 2, 1, 3], np.uint32)


def _gl(name: str, *args):
    return gl_function(reference_context(), name, None, *args)


def _sampler_object() -> None:
    """A sampler object on unit 0 (it overrides the texture's own filters)."""
    name = U()
    _gl("glGenSamplers", I, ctypes.POINTER(U))(1, ctypes.byref(name))
    _gl("glSamplerParameteri", U, U, I)(name.value, 0x2801, 0x2600)       # GL_TEXTURE_MIN_FILTER, GL_NEAREST
    _gl("glBindSampler", U, U)(0, name.value)


def _pixel_unpack_buffer() -> None:
    """A buffer bound for uploads: glTexImage would read from it instead of from our memory."""
    buffer = reference_context().buffer(reserve=1 << 16)
    _gl("glBindBuffer", U, U)(0x88EC, buffer.glo)


DIRTY = {
    "rasterizer discard": lambda: _gl("glEnable", U)(0x8C89),
    "unpack row length": lambda: _gl("glPixelStorei", U, I)(0x0CF2, 3),
    "unpack skip pixels": lambda: _gl("glPixelStorei", U, I)(0x0CF4, 2),
    "unpack skip rows": lambda: _gl("glPixelStorei", U, I)(0x0CF3, 2),
    "pack row length": lambda: _gl("glPixelStorei", U, I)(0x0D02, 5),
    "primitive restart": lambda: (_gl("glEnable", U)(0x8F9D), _gl("glPrimitiveRestartIndex", U)(1)),
    "polygon mode line": lambda: _gl("glPolygonMode", U, U)(0x0408, 0x1B01),
    "logic op": lambda: (_gl("glEnable", U)(0x0BF2), _gl("glLogicOp", U)(0x1500)),
    "first-vertex convention": lambda: _gl("glProvokingVertex", U)(0x8E4D),
    "active texture unit 5": lambda: _gl("glActiveTexture", U)(0x84C0 + 5),
    "sampler object": _sampler_object,
    "pixel unpack buffer": _pixel_unpack_buffer,
}


@pytest.fixture(autouse=True)
def _clean_afterwards():
    """Other tests on this worker use the context directly too: leave it as GL's defaults."""
    yield
    reset_state(reference_context())


@pytest.fixture(scope="module")
def textured():
    rng = np.random.default_rng(3)
    tex = pl.Texture(rng.integers(0, 256, (8, 8, 4), dtype=np.uint8), min_filter="linear_mipmap_linear",
                     mipmaps="generate")
    attributes = {"position": QUAD, "uv_in": rng.uniform(-1, 2, (4, 2)).astype(np.float32)}
    return pl.Program(VERTEX, FRAGMENT), attributes, {"tex": tex}


def _reference(textured) -> np.ndarray:
    program, attributes, uniforms = textured
    return reference_draw((8, 8), program, attributes, uniforms, INDICES, "triangles",
                          pl.RenderState(depth_test=None, cull="none")).color


@pytest.mark.parametrize("what", list(DIRTY))
def test_state_left_in_the_context_does_not_change_the_next_draw(textured, what):
    program, attributes, uniforms = textured
    ours = pl.Framebuffer(8, 8)
    pl.draw(ours, program, attributes, uniforms, INDICES, state=pl.RenderState(depth_test=None, cull="none"))
    clean = _reference(textured)
    assert np.array_equal(clean, ours.color)
    DIRTY[what]()
    assert np.array_equal(_reference(textured), clean), f"{what} left in the context changed the draw"


@pytest.mark.parametrize("what", ["rasterizer discard", "unpack row length", "sampler object", "pack row length"])
def test_state_left_in_the_context_does_not_change_a_fragment_shader_run(textured, what):
    program, _, uniforms = textured
    inputs = {"uv": np.linspace(-1, 2, 32, dtype=np.float32).reshape(16, 2),
              "shade": np.full((16, 4), 0.5, np.float32), "tint": np.full((16, 4), 0.25, np.float32)}
    clean, _, _ = run_fragment_shader(program.fragment, inputs, uniforms)
    DIRTY[what]()
    dirty, _, _ = run_fragment_shader(program.fragment, inputs, uniforms)
    assert np.array_equal(dirty["color"], clean["color"]), what

"""A full-screen textured quad at 1080p with trilinear filtering: our draw against llvmpipe, same run.

The target is within 2x llvmpipe (issue 27: the texture lookup in the shader kernel). The quad's texture coordinates repeat a
512x512 RGBA8 texture 6 times across the screen, so every quad of pixels
reads two mip levels (lod about 0.6); the texture has generated mipmaps
and min filter linear_mipmap_linear. llvmpipe renders into RGBA8 with the
same shaders; both are checked to agree before timing.
"""

import sys
from pathlib import Path

import moderngl
import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from timing import best_of, cpu_of

from pipeline import Framebuffer, Program, RenderState, Texture, draw
from pipeline.reference import describe, reference_context
from pipeline.reference.context import glsl_source, offscreen
from pipeline.reference.draw import _apply_state, reference_draw
from pipeline.reference.shaders import set_uniforms

VERTEX = """#version 330 core
in vec2 position;
out vec2 uv;
void main() { gl_Position = vec4(position, 0.0, 1.0); uv = (position * 0.5 + 0.5) * vec2(6.0 * 1920.0 / 1080.0, 6.0); }
"""
FRAGMENT = """#version 330 core
uniform sampler2D tex;
in vec2 uv;
out vec4 color;
void main() { color = texture(tex, uv); }
"""
QUAD = np.array([[-1, -1], [1, -1], [-1, 1], [1, 1]], np.float32)
INDICES = np.array([0, 1, 2, 2, 1, 3], np.uint32)


def main() -> None:
    size = (1920, 1080)
    ctx = reference_context()
    print(f"reference: {describe(ctx)}")
    rng = np.random.default_rng(0)
    texture = Texture(rng.integers(0, 256, (512, 512, 4), dtype=np.uint8), min_filter="linear_mipmap_linear",
                      mipmaps="generate")
    program = Program(VERTEX, FRAGMENT)
    state = RenderState(depth_test=None, cull="none")
    attributes, uniforms = {"position": QUAD}, {"tex": texture}

    fb = Framebuffer(*size)
    draw(fb, program, attributes, uniforms, INDICES, state=state)
    ref = reference_draw(size, program, attributes, uniforms, INDICES, "triangles", state).color
    same = np.all(fb.color == ref, axis=-1).mean()
    print(f"1080p trilinear quad: {same * 100:.3f}% of pixels identical to llvmpipe's")

    def frame():                                # as llvmpipe's frame: clear the colour (it has no depth), draw
        fb.clear(depth=None)
        draw(fb, program, attributes, uniforms, INDICES, state=state)
    ours, ours_cpu = best_of(frame, repeat=3), cpu_of(frame, repeat=3)
    theirs, theirs_cpu = _llvmpipe(ctx, program, attributes, uniforms, state, size)
    print(f"  fragment shader: {program.fragment.engine} ({program.fragment.engine_reason})")
    print(f"  ours {ours * 1e3:8.1f} ms   llvmpipe {theirs * 1e3:8.1f} ms   ratio {ours / theirs:6.2f}x "
          f"(target <= 2x)")
    print(f"  CPU per frame, all threads: ours {ours_cpu * 1e3:8.1f} ms   llvmpipe {theirs_cpu * 1e3:8.1f} ms   "
          f"ratio {ours_cpu / theirs_cpu:6.2f}x")


def _llvmpipe(ctx, program, attributes, uniforms, state, size) -> tuple[float, float]:
    """llvmpipe's frame: (best wall time, median CPU time of all threads), seconds."""
    gl = ctx.program(vertex_shader=glsl_source(ctx, program.vertex), fragment_shader=glsl_source(ctx, program.fragment))
    textures = set_uniforms(gl, program.fragment, uniforms)
    vbo = ctx.buffer(attributes["position"].tobytes())
    ibo = ctx.buffer(INDICES.tobytes())
    vao = ctx.vertex_array(gl, [(vbo, "2f", "position")], index_buffer=ibo, index_element_size=4)
    with offscreen(ctx, size) as fbo:
        _apply_state(ctx, state, size)

        def frame():
            fbo.clear(0, 0, 0, 1)
            vao.render(moderngl.TRIANGLES)
            ctx.finish()
        seconds = best_of(frame, repeat=5), cpu_of(frame, repeat=5)
    ctx.enable_only(0)
    for obj in (vao, ibo, vbo, gl, *textures):
        obj.release()
    return seconds


if __name__ == "__main__":
    main()

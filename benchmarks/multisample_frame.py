"""4x multisampling against one sample, ours and llvmpipe's, in the same run.

The 100k-triangle sphere of ``pipeline_frame.py`` at 1920x1080 (normals shader, depth test, back faces
culled): our draw into ``Framebuffer(..., samples=4)`` and the resolve (``pl.blit``) against our
single-sample frame on each engine, and llvmpipe's 4-sample frame (a 4-sample colour and depth texture,
glBlitFramebuffer to one sample, glFinish) against its single-sample one. Prints each time and the
ratios: the issue's bound is 4x MSAA at most 4x the single-sample frame.

Run: ``.venv/bin/python benchmarks/multisample_frame.py``.
"""

from __future__ import annotations

import sys
from pathlib import Path

import moderngl

sys.path.insert(0, str(Path(__file__).resolve().parent))
from pipeline_frame import ROOT, gl_frame, gl_mesh, sphere, uniforms
from timing import best_of

import pipeline as pl
from pipeline.gl.draw import draw
from pipeline.gl.framebuffer import Framebuffer
from pipeline.gl.program import Program
from pipeline.gl.state import RenderState
from pipeline.reference import describe, reference_context
from pipeline.reference.context import offscreen
from pipeline.reference.draw import _apply_state
from pipeline.reference.multisample import clear_depth_buffer, multisampled
from pipeline.reference.pixels import BLIT_BITS, FILTERS, blit_framebuffer

SIZE = (1920, 1080)


def gl_msaa_frame(ctx, program: Program, attributes, faces, u, repeat: int) -> float:
    """llvmpipe's 4-sample frame and its resolve, best of ``repeat``."""
    with gl_mesh(ctx, program, attributes, faces, u) as vao, offscreen(ctx, SIZE) as single, \
            multisampled(ctx, SIZE) as (fbo, _, _):
        def frame():
            fbo.use()
            _apply_state(ctx, RenderState(), SIZE)
            fbo.clear(0, 0, 0, 1)
            clear_depth_buffer(ctx, 1.0)
            vao.render(moderngl.TRIANGLES)
            blit_framebuffer(ctx, fbo, single, (0, 0, *SIZE), (0, 0, *SIZE), BLIT_BITS["color"], FILTERS["nearest"])
            ctx.finish()
        seconds = best_of(frame, repeat)
        ctx.enable_only(0)
    return seconds


def our_frames(program, attributes, faces, u, engine: str, repeat: int) -> tuple[float, float]:
    """Our single-sample frame and our 4-sample frame with its resolve, best of ``repeat`` each."""
    single, msaa, resolved = Framebuffer(*SIZE), Framebuffer(*SIZE, samples=4), Framebuffer(*SIZE)

    def one():
        single.clear()
        draw(single, program, attributes, u, indices=faces, engine=engine)

    def four():
        msaa.clear()
        draw(msaa, program, attributes, u, indices=faces, engine=engine)
        pl.blit(msaa, resolved)
    return best_of(one, repeat), best_of(four, repeat)


def main() -> None:
    ctx = reference_context()
    program = Program(ROOT / "shaders" / "mesh.vert", ROOT / "shaders" / "normals.frag")
    print(f"reference: {describe(ctx)}")
    attributes, faces = sphere(100_000)
    u = uniforms(SIZE[0] / SIZE[1])
    gl_one = gl_frame(ctx, program, attributes, faces, u, SIZE, 3)
    gl_four = gl_msaa_frame(ctx, program, attributes, faces, u, 3)
    print(f"{len(faces) // 3} triangles at {SIZE[0]}x{SIZE[1]}: llvmpipe 1 sample {gl_one * 1e3:.0f} ms, "
          f"4 samples + resolve {gl_four * 1e3:.0f} ms ({gl_four / gl_one:.2f}x)")
    for engine in ("numpy", "compiled"):
        one, four = our_frames(program, attributes, faces, u, engine, 2)
        print(f"  ours ({engine:<8}) 1 sample {one * 1e3:8.0f} ms   4 samples + resolve {four * 1e3:8.0f} ms "
              f"({four / one:.2f}x; bound 4x)   4 samples against llvmpipe's 4: {four / gl_four:.1f}x")


if __name__ == "__main__":
    main()

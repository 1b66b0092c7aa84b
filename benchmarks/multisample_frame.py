"""4x multisampling against one sample, ours and llvmpipe's, in the same run.

The 100k-triangle sphere of ``pipeline_frame.py`` at 1920x1080 (normals shader, depth test, back faces
culled): our draw into ``Framebuffer(..., samples=4)`` and the resolve (``pl.blit``) against our
single-sample frame on each engine, and llvmpipe's 4-sample frame (a 4-sample colour and depth texture,
glBlitFramebuffer to one sample, glFinish) against its single-sample one. Prints each time, as wall time
(best of a few) and CPU time (the median, every thread of the process, llvmpipe's too: less inflated on a
machine shared with other work), and the ratios: the issue's bound is 4x MSAA at most 4x the single-sample
frame; and ours against llvmpipe's, one sample and four.

Run: ``.venv/bin/python benchmarks/multisample_frame.py [ENGINE ...]`` (default: numpy compiled).
"""

from __future__ import annotations

import sys
from pathlib import Path

import moderngl

sys.path.insert(0, str(Path(__file__).resolve().parent))
from pipeline_frame import ROOT, gl_frame, gl_mesh, sphere, uniforms
from timing import best_of, cpu_of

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


def gl_msaa_frame(ctx, program: Program, attributes, faces, u, repeat: int, timer=best_of) -> float:
    """llvmpipe's 4-sample frame and its resolve: ``timer`` (best_of or cpu_of) of ``repeat``."""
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
        seconds = timer(frame, repeat)
        ctx.enable_only(0)
    return seconds


def our_frames(program, attributes, faces, u, engine: str, repeat: int, timer=best_of) -> tuple[float, float]:
    """Our single-sample frame and our 4-sample frame with its resolve, ``timer`` of ``repeat`` each."""
    single, msaa, resolved = Framebuffer(*SIZE), Framebuffer(*SIZE, samples=4), Framebuffer(*SIZE)

    def one():
        single.clear()
        draw(single, program, attributes, u, indices=faces, engine=engine)

    def four():
        msaa.clear()
        draw(msaa, program, attributes, u, indices=faces, engine=engine)
        pl.blit(msaa, resolved)
    return timer(one, repeat), timer(four, repeat)


def main() -> None:
    ctx = reference_context()
    program = Program(ROOT / "shaders" / "mesh.vert", ROOT / "shaders" / "normals.frag")
    print(f"reference: {describe(ctx)}")
    attributes, faces = sphere(100_000)
    u = uniforms(SIZE[0] / SIZE[1])
    timers = {"wall": best_of, "cpu": cpu_of}
    gl = {k: (gl_frame(ctx, program, attributes, faces, u, SIZE, 3, timer=timer),
              gl_msaa_frame(ctx, program, attributes, faces, u, 3, timer)) for k, timer in timers.items()}
    print(f"{len(faces) // 3} triangles at {SIZE[0]}x{SIZE[1]}")
    for k, (one, four) in gl.items():
        print(f"  llvmpipe   {k:<4} 1 sample {one * 1e3:8.0f} ms   4 samples + resolve {four * 1e3:8.0f} ms "
              f"({four / one:.2f}x)")
    for engine in sys.argv[1:] or ("numpy", "compiled"):
        for k, timer in timers.items():
            one, four = our_frames(program, attributes, faces, u, engine, 2 if k == "wall" else 3, timer)
            gl_one, gl_four = gl[k]
            print(f"  {engine:<10} {k:<4} 1 sample {one * 1e3:8.0f} ms   4 samples + resolve {four * 1e3:8.0f} ms "
                  f"({four / one:.2f}x; bound 4x)   against llvmpipe: 1 sample {one / gl_one:.1f}x, "
                  f"4 samples {four / gl_four:.1f}x")


if __name__ == "__main__":
    main()

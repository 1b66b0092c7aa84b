"""Peak memory of one big triangle, against the many-small-triangles frame: the target is within 2x.

The rasteriser cuts a triangle that covers more than a chunk (about 200k
fragments) into bands of rows, so a draw's peak is set by the chunk, not by
the triangle. Printed for one full-screen triangle at 1080p and 4K, and
for a 4K full-screen quad with four vec4 varyings, beside the 100k-triangle
sphere at 4K; ``--huge`` adds 16384 x 16384 (GL_MAX_VIEWPORT_DIMS: two draws
of 268M fragments, about 7 minutes on this machine). Peaks are measured (tracemalloc) on a second draw into the
same framebuffer, so that the framebuffer's own arrays (colour, depth, a
scratch index per pixel) are not counted: they scale with the framebuffer
for any draw.
"""

import sys
import time
import tracemalloc

import numpy as np
from pipeline_frame import ROOT, sphere, uniforms

from pipeline.gl.draw import draw
from pipeline.gl.framebuffer import Framebuffer
from pipeline.gl.program import Program
from pipeline.gl.state import RenderState

TRIANGLE = np.array([[-1, -1, 0, 1], [3, -1, 0, 1], [-1, 3, 0, 1]], np.float32)
QUAD = np.array([[-1, -1, 0, 1], [1, -1, 0, 1], [1, 1, 0, 1], [-1, 1, 0, 1]], np.float32)
FOUR_VARYINGS = Program(
    "#version 330 core\nin vec4 p;\nout vec4 a; out vec4 b; out vec4 c; out vec4 d;\n"
    "void main() { a = p; b = p.yxzw; c = p * 2.0; d = p.wzyx; gl_Position = p; }",
    "#version 330 core\nin vec4 a; in vec4 b; in vec4 c; in vec4 d;\nout vec4 o;\nvoid main() { o = a + b + c + d; }")


def peak(fb: Framebuffer, *args, **kwargs) -> tuple[float, float]:
    """(peak MiB, seconds) of the second of two identical draws."""
    draw(fb, *args, **kwargs)
    tracemalloc.start()
    t0 = time.perf_counter()
    draw(fb, *args, **kwargs)
    seconds = time.perf_counter() - t0
    value = tracemalloc.get_traced_memory()[1] / 2**20
    tracemalloc.stop()
    return value, seconds


def main() -> None:
    huge = "--huge" in sys.argv
    size = (3840, 2160)
    program = Program(ROOT / "shaders" / "mesh.vert", ROOT / "shaders" / "normals.frag")
    attributes, faces = sphere(100_000)
    reference, _ = peak(Framebuffer(*size), program, attributes, uniforms(size[0] / size[1]), indices=faces)
    print(f"100k-triangle sphere at 4K: {reference:.0f} MiB (the many-small-triangles figure)")
    state = RenderState(cull="none")
    cases = [("full-screen triangle, 1080p", (1920, 1080), FOUR_VARYINGS, TRIANGLE, None),
             ("full-screen triangle, 4K", size, FOUR_VARYINGS, TRIANGLE, None),
             ("4K quad, four vec4 varyings", size, FOUR_VARYINGS, QUAD, np.array([0, 1, 2, 0, 2, 3]))]
    if huge:
        cases.append(("full-screen triangle, 16384 x 16384", (16384, 16384), FOUR_VARYINGS, TRIANGLE, None))
    for name, fb_size, prog, p, indices in cases:
        mib, seconds = peak(Framebuffer(*fb_size), prog, {"p": p}, indices=indices, state=state)
        print(f"{name}: {mib:.0f} MiB ({mib / reference:.2f}x the sphere's; target < 2x), {seconds:.1f} s")


if __name__ == "__main__":
    main()

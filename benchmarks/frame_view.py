"""A whole-frame view of one fragment shader variable on a 1080p frame of the 100k-triangle sphere,
against the plain draw: the target is at most 3x.

The frame is drawn once with trace=True (what a view reads); then
``frame_view`` of normals.frag's colour output, after line 7, is timed
beside the plain draw (trace=False) of the same frame.
"""

import time

from pipeline_frame import ROOT, sphere, uniforms
from timing import best_of

from pipeline.debug.frame_views import frame_view
from pipeline.gl.draw import DrawCall, draw
from pipeline.gl.framebuffer import Framebuffer
from pipeline.gl.program import Program


def main() -> None:
    size = (1920, 1080)
    program = Program(ROOT / "shaders" / "mesh.vert", ROOT / "shaders" / "normals.frag")
    attributes, faces = sphere(100_000)
    call = DrawCall(program, attributes, uniforms(size[0] / size[1]), faces)
    fb = Framebuffer(*size)
    plain = best_of(lambda: draw(fb, program, attributes, call.uniforms, indices=faces), repeat=3)
    trace = call.run(Framebuffer(*size), trace=True)
    t0 = time.perf_counter()
    view = frame_view(call, trace, "frag_color", line=7)
    seconds = time.perf_counter() - t0
    print(f"frame view of frag_color at line 7: {view.count} fragments in {seconds * 1e3:.0f} ms; plain draw "
          f"{plain * 1e3:.0f} ms; ratio {seconds / plain:.2f}x (target <= 3x)")


if __name__ == "__main__":
    main()

"""The debugger's ``pixel X Y`` on a 1080p frame of the 100k-triangle sphere: the target is under a second.

The frame is drawn once with trace=True; then the history of the centre
pixel (about three fragments deep) and of a background pixel are timed.
"""

import time

from pipeline_frame import ROOT, sphere, uniforms

from pipeline.debug.steps import pixel
from pipeline.gl.draw import draw
from pipeline.gl.framebuffer import Framebuffer
from pipeline.gl.program import Program


def main() -> None:
    size = (1920, 1080)
    program = Program(ROOT / "shaders" / "mesh.vert", ROOT / "shaders" / "normals.frag")
    attributes, faces = sphere(100_000)
    fb = Framebuffer(*size)
    fb.clear()
    t0 = time.perf_counter()
    trace = draw(fb, program, attributes, uniforms(size[0] / size[1]), indices=faces, trace=True)
    traced = time.perf_counter() - t0
    for x, y in ((960, 540), (5, 5)):
        t0 = time.perf_counter()
        history = pixel(trace, x, y)
        seconds = time.perf_counter() - t0
        print(f"pixel ({x}, {y}): {len(history.fragments)} fragments, answered in {seconds * 1e3:.0f} ms "
              f"(target < 1000 ms; the traced frame took {traced:.2f} s)")


if __name__ == "__main__":
    main()

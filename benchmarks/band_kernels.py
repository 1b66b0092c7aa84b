"""The band kernels of the textured 1080p quad (or of the 100k sphere) one at a time, on the inputs its frame gives them.

One frame of benchmarks/texture_quad.py (one thread) is drawn with the
kernels' calls recorded: ``bands.band_quads`` (rasterise and interpolate in
2x2 quads), ``sampler8._sample`` (the trilinear 8-bit lookup) and
``bands.band_writes`` (the colour writes); with ``sphere``, one frame of
benchmarks/pipeline_frame.py's culled 100k-triangle sphere at 1080p
(mesh.vert + normals.frag, the first row of benchmarks/peers.py):
``bands.band_fragments`` (rasterise, early depth test and interpolate pixel
by pixel) and ``bands.band_writes``. Each kernel then runs again over
its recorded calls, the framebuffer put back before each run: CPU time of
one thread per frame (best of several runs) and per lane. Run it on two
checkouts back to back to compare kernels (the NumPy stages stay the
reference: the engine-equality tests check the bits).
Run: ``.venv/bin/python benchmarks/band_kernels.py [sphere]``.
"""

import copy
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path

os.environ["PIPELINE_THREADS"] = "1"

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from pipeline_frame import sphere, uniforms
from texture_quad import FRAGMENT, INDICES, QUAD, VERTEX

from pipeline import Framebuffer, Program, RenderState, Texture, draw
from pipeline.gl.compiled import bands
from pipeline.glsl.compiled import sampler8

QUAD_KERNELS = ((bands, "band_quads"), (sampler8, "_sample"), (bands, "band_writes"))
SPHERE_KERNELS = ((bands, "band_fragments"), (bands, "band_writes"))
LANES = {"band_quads": lambda a, r: r[1], "band_fragments": lambda a, r: r[1], "_sample": lambda a, r: len(a[0]),
         "band_writes": lambda a, r: len(a[0])}


def quad_frame() -> Callable[[], object]:
    """A frame of the textured 1080p quad (benchmarks/texture_quad.py)."""
    rng = np.random.default_rng(0)
    texture = Texture(rng.integers(0, 256, (512, 512, 4), dtype=np.uint8), min_filter="linear_mipmap_linear",
                      mipmaps="generate")
    program = Program(VERTEX, FRAGMENT)
    fb = Framebuffer(1920, 1080)
    return lambda: draw(fb, program, {"position": QUAD}, {"tex": texture}, INDICES,
                        state=RenderState(depth_test=None, cull="none"))


def sphere_frame() -> Callable[[], object]:
    """A frame of the culled 100k-triangle sphere at 1080p, mesh.vert + normals.frag (benchmarks/peers.py's first
    row), the framebuffer cleared first."""
    program = Program(ROOT / "shaders" / "mesh.vert", ROOT / "shaders" / "normals.frag")
    attributes, faces = sphere(100_000)
    u = uniforms(1920 / 1080)
    fb = Framebuffer(1920, 1080)

    def frame():
        fb.clear()
        return draw(fb, program, attributes, u, indices=faces, state=RenderState(cull="back"), engine="compiled")
    return frame


def recorded_calls(frame: Callable[[], object], kernels: tuple) -> dict[str, list[tuple]]:
    """Each kernel's calls in one ``frame()``, their arguments as they were at the call."""
    frame()                                         # kernels loaded
    calls: dict[str, list[tuple]] = {name: [] for _, name in kernels}
    originals = {name: getattr(module, name) for module, name in kernels}
    # One memo per kernel: the buffers the draw passes again (framebuffer, depth, scratch) are one copy, as
    # they were at the frame's first call, so that the runs below meet them warm as the draw does.
    memos: dict[str, dict] = {name: {} for _, name in kernels}

    def recording(name):
        def call(*args):
            calls[name].append(copy.deepcopy(args, memos[name]))
            return originals[name](*args)
        return call
    try:
        for module, name in kernels:
            setattr(module, name, recording(name))
        frame()
    finally:
        for module, name in kernels:
            setattr(module, name, originals[name])
    return calls


def main() -> None:
    scene = sys.argv[1] if len(sys.argv) > 1 else "quad"
    if scene not in ("quad", "sphere"):
        sys.exit(f"usage: band_kernels.py [quad|sphere], got {scene!r}")
    kernels = SPHERE_KERNELS if scene == "sphere" else QUAD_KERNELS
    calls = recorded_calls(sphere_frame() if scene == "sphere" else quad_frame(), kernels)
    title = "the culled 100k sphere's (1080p)" if scene == "sphere" else "the textured 1080p quad's"
    print(f"{title} band kernels, one thread, CPU time per frame (best of 7)")
    for module, name in kernels:
        kernel = getattr(module, name)
        runs = calls[name]
        framebuffer = list({id(a): a for args in runs for a in args       # depth, colour: each piece's own copy
                            if isinstance(a, np.ndarray) and a.size >= 1920 * 1080}.values())
        before = [a.copy() for a in framebuffer]
        lanes = sum(LANES[name](a, kernel(*a)) for a in runs)
        best = float("inf")
        for _ in range(7):
            for array, kept in zip(framebuffer, before):
                array[...] = kept
            start = time.thread_time()
            for args in runs:
                kernel(*args)
            best = min(best, time.thread_time() - start)
        print(f"  {name:<12} {len(runs):3d} calls {lanes:9d} lanes {best * 1e3:7.2f} ms  {best / lanes * 1e9:5.1f} ns a lane")


if __name__ == "__main__":
    main()

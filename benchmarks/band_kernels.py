"""The band kernels of the textured 1080p quad one at a time, on the inputs its frame gives them.

One frame of benchmarks/texture_quad.py (one thread) is drawn with the
kernels' calls recorded: ``bands.band_quads`` (rasterise and interpolate in
2x2 quads), ``sampler8._sample`` (the trilinear 8-bit lookup) and
``bands.band_writes`` (the colour writes). Each kernel then runs again over
its recorded calls, the framebuffer put back before each run: CPU time of
one thread per frame (best of several runs) and per lane. Run it on two
checkouts back to back to compare kernels (the NumPy stages stay the
reference: the engine-equality tests check the bits).
"""

import copy
import os
import sys
import time
from pathlib import Path

os.environ["PIPELINE_THREADS"] = "1"

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from texture_quad import FRAGMENT, INDICES, QUAD, VERTEX

from pipeline import Framebuffer, Program, RenderState, Texture, draw
from pipeline.gl.compiled import bands
from pipeline.glsl.compiled import sampler8

KERNELS = ((bands, "band_quads"), (sampler8, "_sample"), (bands, "band_writes"))
LANES = {"band_quads": lambda a, r: r[1], "_sample": lambda a, r: len(a[0]), "band_writes": lambda a, r: len(a[0])}


def recorded_calls() -> dict[str, list[tuple]]:
    """Each kernel's calls in one frame of the textured quad, their arguments as they were at the call."""
    rng = np.random.default_rng(0)
    texture = Texture(rng.integers(0, 256, (512, 512, 4), dtype=np.uint8), min_filter="linear_mipmap_linear",
                      mipmaps="generate")
    program = Program(VERTEX, FRAGMENT)
    fb = Framebuffer(1920, 1080)
    frame = lambda: draw(fb, program, {"position": QUAD}, {"tex": texture}, INDICES,
                         state=RenderState(depth_test=None, cull="none"))
    frame()                                         # kernels loaded
    calls: dict[str, list[tuple]] = {name: [] for _, name in KERNELS}
    originals = {name: getattr(module, name) for module, name in KERNELS}
    # One memo per kernel: the buffers the draw passes again (framebuffer, depth, scratch) are one copy, as
    # they were at the frame's first call, so that the runs below meet them warm as the draw does.
    memos: dict[str, dict] = {name: {} for _, name in KERNELS}

    def recording(name):
        def call(*args):
            calls[name].append(copy.deepcopy(args, memos[name]))
            return originals[name](*args)
        return call
    try:
        for module, name in KERNELS:
            setattr(module, name, recording(name))
        frame()
    finally:
        for module, name in KERNELS:
            setattr(module, name, originals[name])
    return calls


def main() -> None:
    calls = recorded_calls()
    print("the textured 1080p quad's band kernels, one thread, CPU time per frame (best of 7)")
    for module, name in KERNELS:
        kernel = getattr(module, name)
        runs = calls[name]
        framebuffer = [a for a in runs[0] if isinstance(a, np.ndarray) and a.size >= 1920 * 1080]   # depth, colour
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

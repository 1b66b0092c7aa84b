"""Frame time of our pipeline against llvmpipe, measured in the same run.

A sphere with the normals shader (mesh.vert + normals.frag), depth test and
back-face culling on: our draw() against llvmpipe rendering the same
buffers (render + glFinish; buffers uploaded once, as a real application
does). Prints the ratio for each of our engines (the NumPy stages, and their
compiled twins, pipeline.gl.compiled), where our time goes per stage, peak
memory, and the scaling with triangle count and resolution.

Run: ``.venv/bin/python benchmarks/pipeline_frame.py [--quick]``; ``--threads`` prints only the scaling with
the worker threads (the culled 100k sphere at 1080p and the 1M sphere at 4K, wall and CPU time, llvmpipe in
the same run).
"""

from __future__ import annotations

import os
import sys
import tracemalloc
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import moderngl
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from timing import best_of, cpu_of

from pipeline import camera
from pipeline import transforms as tf
from pipeline.gl.draw import draw
from pipeline.gl.framebuffer import Framebuffer
from pipeline.gl.program import Program
from pipeline.gl.state import RenderState
from pipeline.gl.threads import THREADS_VARIABLE, cores
from pipeline.reference import describe, reference_context
from pipeline.reference.context import glsl_source, offscreen
from pipeline.reference.draw import _apply_state
from pipeline.reference.shaders import set_uniforms

ROOT = Path(__file__).resolve().parent.parent


def sphere(triangles: int) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """A UV sphere of about ``triangles`` triangles, wound counter-clockwise seen from outside."""
    n_theta = max(int(np.sqrt(triangles / 2)), 3)
    n_phi = max(triangles // (2 * n_theta), 2)
    theta = np.linspace(0, 2 * np.pi, n_theta + 1)
    phi = np.linspace(0, np.pi, n_phi + 1)
    t, p = np.meshgrid(theta, phi)
    pos = np.stack([np.sin(p) * np.cos(t), np.cos(p), np.sin(p) * np.sin(t)], -1).reshape(-1, 3).astype(np.float32)
    i, j = np.meshgrid(np.arange(n_phi), np.arange(n_theta), indexing="ij")
    a = (i * (n_theta + 1) + j).ravel()
    b, c, d = a + 1, a + n_theta + 1, a + n_theta + 2
    faces = np.concatenate([np.stack([a, b, c], 1), np.stack([b, d, c], 1)]).ravel().astype(np.int64)
    return {"position": pos, "normal": pos.copy(), "color": np.abs(pos)}, faces


def uniforms(aspect: float) -> dict:
    model = tf.rotate([0, 1, 0], 25)
    return {"mM": model, "mV": camera.look_at([0, 0.4, 2.6], [0, 0, 0]), "mP": camera.perspective(50, aspect, 0.1, 10),
            "mN": tf.normal_matrix(model)}


@contextmanager
def gl_mesh(ctx, program: Program, attributes, faces, u) -> Iterator[moderngl.VertexArray]:
    """The mesh and ``program`` with uniforms ``u`` as llvmpipe's vertex array, released afterwards."""
    prog = ctx.program(vertex_shader=glsl_source(ctx, program.vertex), fragment_shader=glsl_source(ctx, program.fragment))
    set_uniforms(prog, program.vertex, u)
    bufs = [ctx.buffer(attributes[k].tobytes()) for k in ("position", "normal", "color")]
    content = [(b, "3f", k) for b, k in zip(bufs, ("position", "normal", "color")) if k in prog]
    ibo = ctx.buffer(faces.astype(np.uint32).tobytes())
    vao = ctx.vertex_array(prog, content, index_buffer=ibo, index_element_size=4)
    try:
        yield vao
    finally:
        for obj in (vao, ibo, *bufs, prog):
            obj.release()


def gl_frame(ctx, program: Program, attributes, faces, u, size, repeat: int, state: RenderState | None = None,
             timer=best_of) -> float:
    """llvmpipe's frame of the mesh (clear, draw, glFinish): ``timer`` (timing.best_of or cpu_of) of ``repeat``."""
    with gl_mesh(ctx, program, attributes, faces, u) as vao, offscreen(ctx, size, depth=True) as fbo:
        _apply_state(ctx, state or RenderState(), size)

        def frame():
            fbo.clear(0, 0, 0, 1, depth=1.0)
            vao.render(moderngl.TRIANGLES)
            ctx.finish()
        seconds = timer(frame, repeat)
        ctx.enable_only(0)
    return seconds


ENGINES = ("numpy", "compiled")


def our_frame(program, attributes, faces, u, size, repeat: int, engine: str = "compiled",
              state: RenderState | None = None):
    """Best frame time, the trace of that fastest frame (per-stage seconds), and peak traced memory."""
    fb = Framebuffer(*size)
    traces = []

    def frame():
        fb.clear()
        traces.append(draw(fb, program, attributes, u, indices=faces, state=state, engine=engine))
    seconds = best_of(frame, repeat)
    fastest = min(traces, key=lambda t: sum(t.seconds.values()))
    tracemalloc.start()
    frame()
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return seconds, fastest, peak


def stage_profile(program, attributes, faces, u, size, repeat: int = 3):
    """The trace of the fastest of ``repeat`` sequential draws (trace=True: no stage overlaps another)."""
    fb = Framebuffer(*size)
    traces = []
    for _ in range(repeat):
        fb.clear()
        traces.append(draw(fb, program, attributes, u, indices=faces, trace=True))
    return min(traces, key=lambda t: sum(t.seconds.values()))


def thread_scaling(program, attributes, faces, u, size, theirs: float, repeat: int) -> None:
    """The compiled frame on 1, 2 (and, where the machine has more, one per core) threads at work on its
    fragments (``PIPELINE_THREADS``: the calling thread, which takes band tasks whenever it waits, and one pool
    thread fewer): best wall time and median CPU time of all threads, against llvmpipe's ``theirs``."""
    print(f"  threads ({THREADS_VARIABLE}; this process may use {cores()} cores, the default):")
    default = os.environ.get(THREADS_VARIABLE)
    fb = Framebuffer(*size)

    def frame():
        fb.clear()
        draw(fb, program, attributes, u, indices=faces, engine="compiled")
    try:
        for workers in sorted({1, 2, cores()}):
            os.environ[THREADS_VARIABLE] = str(workers)
            ours, cpu = best_of(frame, repeat), cpu_of(frame, repeat)
            print(f"    {workers:>2} thread{'s' if workers != 1 else ' '} {ours * 1e3:8.1f} ms   ratio {ours / theirs:6.2f}x"
                  f"   CPU {cpu * 1e3:8.1f} ms")
    finally:
        if default is None:
            os.environ.pop(THREADS_VARIABLE, None)
        else:
            os.environ[THREADS_VARIABLE] = default


def threads_only(ctx, program: Program) -> None:
    """``--threads``: the scaling with worker threads of the culled 100k sphere at 1080p and 1M sphere at 4K."""
    for triangles, size, repeat in ((100_000, (1920, 1080), 5), (1_000_000, (3840, 2160), 2)):
        attributes, faces = sphere(triangles)
        u = uniforms(size[0] / size[1])
        theirs = gl_frame(ctx, program, attributes, faces, u, size, repeat)
        print(f"\n{len(faces) // 3} triangles at {size[0]}x{size[1]}, back faces culled: llvmpipe {theirs * 1e3:.1f} ms")
        our_frame(program, attributes, faces, u, size, 1)                 # kernels loaded
        thread_scaling(program, attributes, faces, u, size, theirs, repeat)


def main() -> None:
    quick = "--quick" in sys.argv
    ctx = reference_context()
    program = Program(ROOT / "shaders" / "mesh.vert", ROOT / "shaders" / "normals.frag")
    print(f"reference: {describe(ctx)}")
    if "--threads" in sys.argv:
        threads_only(ctx, program)
        return

    size = (1920, 1080)
    attributes, faces = sphere(100_000)
    u = uniforms(size[0] / size[1])
    theirs = gl_frame(ctx, program, attributes, faces, u, size, 5)
    print(f"\n{len(faces) // 3} triangles at {size[0]}x{size[1]}, normals shader:")
    for engine in ENGINES:
        our_frame(program, attributes, faces, u, size, 1, engine)             # compiled: kernels loaded
        ours, fastest, peak = our_frame(program, attributes, faces, u, size, 3, engine)
        print(f"  ours ({engine:<8}) {ours * 1e3:8.1f} ms   llvmpipe {theirs * 1e3:8.1f} ms   "
              f"ratio {ours / theirs:6.2f}x   peak memory {peak / 2**20:.0f} MiB")
        stages = sorted(fastest.seconds.items(), key=lambda kv: -kv[1])
        print("    where the time goes per stage, summed over threads: "
              + ", ".join(f"{s} {v * 1e3:.1f} ms" for s, v in stages))
    thread_scaling(program, attributes, faces, u, size, theirs, 3)
    trace = stage_profile(program, attributes, faces, u, size)
    total = sum(trace.seconds.values())
    print(f"  where our time goes, every stage in turn on one thread (trace=True): {total * 1e3:.1f} ms")
    for stage, seconds in sorted(trace.seconds.items(), key=lambda kv: -kv[1]):
        print(f"    {stage:<18} {seconds * 1e3:8.1f} ms  {seconds / total:6.1%}")
    print(f"  {trace}")

    print("\nscaling with triangle count (1920x1080):")
    counts = (1_000, 10_000, 100_000) if quick else (1_000, 10_000, 100_000, 1_000_000)
    for n in counts:
        attributes, faces = sphere(n)
        theirs = gl_frame(ctx, program, attributes, faces, u, size, 3)
        for engine in ENGINES:
            ours, _, peak = our_frame(program, attributes, faces, u, size, 1 if n >= 1_000_000 else 3, engine)
            print(f"  {len(faces) // 3:>9} triangles, {engine:<8}: ours {ours * 1e3:9.1f} ms  llvmpipe "
                  f"{theirs * 1e3:8.1f} ms  ratio {ours / theirs:6.2f}x  peak {peak / 2**20:6.0f} MiB")

    print("\nscaling with resolution (100,000 triangles):")
    attributes, faces = sphere(100_000)
    sizes = ((256, 256), (1024, 1024), (1920, 1080)) if quick else ((256, 256), (1024, 1024), (1920, 1080), (3840, 2160))
    for size in sizes:
        u = uniforms(size[0] / size[1])
        theirs = gl_frame(ctx, program, attributes, faces, u, size, 3)
        for engine in ENGINES:
            ours, trace, peak = our_frame(program, attributes, faces, u, size, 1 if size[0] > 2000 else 3, engine)
            print(f"  {size[0]:>5}x{size[1]:<5} {engine:<8}: ours {ours * 1e3:9.1f} ms  llvmpipe {theirs * 1e3:8.1f} ms"
                  f"  ratio {ours / theirs:6.2f}x  fragments {trace.counts['fragments']:>9}  peak {peak / 2**20:6.0f} MiB")


if __name__ == "__main__":
    main()

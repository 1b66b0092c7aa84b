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

``--meshes`` prints instead the peak of one draw of a 1M- and a 5M-triangle
sphere (mesh.vert + normals.frag, depth test, back faces culled, 1280 x 720)
on each engine, beside llvmpipe's time for the same draw: a draw past
``CHUNK_PRIMITIVES`` runs from the vertex shader on in pieces of primitives,
so its peak above the mesh's own arrays is set by the piece, not the mesh.
Each case runs in a fresh process: the peak resident set (VmHWM, reset with
/proc/self/clear_refs before the draw) is the draw's alone; the traced peak
is split into fetch's and that of the stages after it (which hold fetch's
record throughout). Run it with another checkout on PYTHONPATH for the
figures before.
"""

import json
import os
import subprocess
import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np
from pipeline_frame import ROOT, gl_frame, sphere, uniforms

import pipeline.gl.draw as draw_module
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


MESH_SIZE = (1280, 720)
MESH_TRIANGLES = (1_000_000, 5_000_000)


def _rss_mib(field: str) -> float:
    """VmRSS or VmHWM (the peak since the last reset) of this process, in MiB."""
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith(field + ":"):
            return int(line.split()[1]) / 1024
    raise RuntimeError(f"no {field} in /proc/self/status")


def mesh_case(triangles: int, engine: str) -> dict[str, float]:
    """One sphere draw on ``engine``, in this (fresh) process: seconds, and peaks above the mesh's arrays."""
    program = Program(ROOT / "shaders" / "mesh.vert", ROOT / "shaders" / "normals.frag")
    state = RenderState(cull="back")
    u = uniforms(MESH_SIZE[0] / MESH_SIZE[1])
    small, small_faces = sphere(20_000)          # the same shaders and stages run once: kernels loaded
    draw(Framebuffer(*MESH_SIZE), program, small, u, indices=small_faces, state=state, engine=engine)
    attributes, faces = sphere(triangles)
    fb = Framebuffer(*MESH_SIZE)
    fb.clear()
    before = _rss_mib("VmRSS")
    Path("/proc/self/clear_refs").write_text("5")          # VmHWM := VmRSS
    t0 = time.perf_counter()
    trace = draw(fb, program, attributes, u, indices=faces, state=state, engine=engine)
    seconds = time.perf_counter() - t0
    rss = _rss_mib("VmHWM") - before
    fb.clear()
    fetched: dict[str, float] = {}
    fetch = draw_module.fetch

    def fetch_then_mark(*args, **kwargs):              # the peak of fetch, then a fresh peak for what follows
        vertices = fetch(*args, **kwargs)
        fetched["peak"] = tracemalloc.get_traced_memory()[1] / 2**20
        fetched["record"] = (sum(a.nbytes for a in vertices.attributes.values()) + vertices.elements.nbytes
                             + vertices.vertex_id.nbytes) / 2**20
        tracemalloc.reset_peak()
        return vertices

    draw_module.fetch = fetch_then_mark
    tracemalloc.start()
    draw(fb, program, attributes, u, indices=faces, state=state, engine=engine)
    after_fetch = tracemalloc.get_traced_memory()[1] / 2**20
    tracemalloc.stop()
    draw_module.fetch = fetch
    mesh = (sum(a.nbytes for a in attributes.values()) + faces.nbytes) / 2**20
    return {"seconds": seconds, "rss": rss, "traced": max(fetched["peak"], after_fetch), "mesh": mesh,
            "fetch": fetched["peak"], "record": fetched["record"], "after_fetch": after_fetch,
            "triangles": len(faces) // 3, "fragments": trace.counts["fragments"]}


def meshes() -> None:
    from pipeline.reference import reference_context

    ctx = reference_context()
    program = Program(ROOT / "shaders" / "mesh.vert", ROOT / "shaders" / "normals.frag")
    u = uniforms(MESH_SIZE[0] / MESH_SIZE[1])
    chunk = getattr(draw_module, "CHUNK_PRIMITIVES", None)
    print(f"sphere draws at {MESH_SIZE[0]}x{MESH_SIZE[1]}, pieces of {chunk or 'all'} primitives; peaks are "
          f"above the mesh's own arrays")
    for triangles in MESH_TRIANGLES:
        attributes, faces = sphere(triangles)
        theirs = gl_frame(ctx, program, attributes, faces, u, MESH_SIZE, 1, RenderState(cull="back"))
        del attributes, faces
        for engine in ("numpy", "compiled"):
            run = subprocess.run([sys.executable, __file__, "--mesh-case", str(triangles), engine],
                                 capture_output=True, text=True, env=os.environ)
            if run.returncode:
                print(f"  {triangles:,} triangles, {engine}: failed\n{run.stderr[-2000:]}")
                continue
            c = json.loads(run.stdout.splitlines()[-1])
            print(f"  {c['triangles']:>9,} triangles ({c['mesh']:.0f} MiB of arrays), {engine:<8}: "
                  f"peak traced {c['traced']:5.0f} MiB (fetch {c['fetch']:4.0f}, after it {c['after_fetch']:4.0f} "
                  f"with fetch's {c['record']:3.0f} held), peak RSS +{c['rss']:5.0f} MiB; "
                  f"ours {c['seconds']:5.1f} s, llvmpipe {theirs:5.2f} s ({c['seconds'] / theirs:.0f}x)")


def main() -> None:
    if "--mesh-case" in sys.argv:
        at = sys.argv.index("--mesh-case")
        print(json.dumps(mesh_case(int(sys.argv[at + 1]), sys.argv[at + 2])))
        return
    if "--meshes" in sys.argv:
        meshes()
        return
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

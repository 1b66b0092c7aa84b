"""Shaders as native kernels (pipeline.glsl.compiled) against the executor and llvmpipe, same run.

A phong-lit 100k-triangle sphere at 1920x1080 (better.vert + phong.frag, depth test, back faces
culled): our draw on the compiled engine with the shaders on the executor, then as kernels, and
llvmpipe rendering the same buffers; then each bundled shader alone over 1080p's worth of
fragments or a million vertices, executor against kernel (the same bits, checked); then the time to
compile the lit shader's kernel cold (an empty cache, a fresh process) and from the cache.

Run: ``.venv/bin/python benchmarks/shader_kernels.py``.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from pathlib import Path

import moderngl
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from pipeline_frame import sphere, uniforms
from timing import best_of

from pipeline import Framebuffer, Program, RenderState, Texture, draw, shader_path
from pipeline.glsl import compile_shader
from pipeline.reference import describe, reference_context
from pipeline.reference.context import glsl_source, offscreen
from pipeline.reference.draw import _apply_state
from pipeline.reference.shaders import set_uniforms

ROOT = Path(__file__).resolve().parent.parent
SIZE = (1920, 1080)
LIGHTS = {"eye_world": [0, 0.4, 2.6], "light_direction": [-0.4, -1, -0.6], "light_color": [0.9, 0.85, 0.8],
          "point_position": [1.5, 1.5, 2], "point_color": [0.6, 0.6, 0.9], "ambient": [0.08, 0.08, 0.1],
          "albedo": [0.7, 0.3, 0.2], "specular": [0.5, 0.5, 0.5], "shininess": 32.0}


def on_executor(program: Program) -> Program:
    """The same program with its shaders' kernels turned off (what the draw ran before them)."""
    for shader in (program.vertex, program.fragment):
        shader._kernel, shader._kernel_reason = None, "kernels off for the comparison"
    return program


def lit_frame(ctx, attributes, faces, u) -> None:
    names = {"position": "vPosition", "normal": "vNormal", "color": "vColor"}
    attrs = {names[k]: v for k, v in attributes.items()}
    attrs["vPosition"] = np.c_[attrs["vPosition"], np.ones(len(attrs["vPosition"]), np.float32)]
    attrs["vTexCoord"] = np.zeros((len(attrs["vPosition"]), 2), np.float32)
    state = RenderState()
    times = {}
    for label, program in (("shaders on the executor", on_executor(Program(shader_path("better.vert"),
                                                                          shader_path("phong.frag")))),
                           ("shaders as kernels", Program(shader_path("better.vert"), shader_path("phong.frag")))):
        fb = Framebuffer(*SIZE)

        def frame(program=program, fb=fb):      # as llvmpipe's frame below: clear, draw
            fb.clear()
            draw(fb, program, attrs, u, indices=faces, state=state, engine="compiled")
        times[label] = best_of(frame, 3)
    program = Program(shader_path("better.vert"), shader_path("phong.frag"))
    prog = ctx.program(vertex_shader=glsl_source(ctx, program.vertex), fragment_shader=glsl_source(ctx, program.fragment))
    vs_u, fs_u = program.stage_uniforms(u, state.depth_range)
    set_uniforms(prog, program.vertex, vs_u)
    set_uniforms(prog, program.fragment, fs_u)
    bufs = {k: ctx.buffer(np.ascontiguousarray(v, np.float32).tobytes()) for k, v in attrs.items() if k in prog}
    fmt = {"vPosition": "4f", "vNormal": "3f", "vColor": "3f", "vTexCoord": "2f"}
    ibo = ctx.buffer(faces.astype(np.uint32).tobytes())
    vao = ctx.vertex_array(prog, [(b, fmt[k], k) for k, b in bufs.items()], index_buffer=ibo, index_element_size=4)
    with offscreen(ctx, SIZE, depth=True) as fbo:
        _apply_state(ctx, state, SIZE)

        def gl():
            fbo.clear(0, 0, 0, 1, depth=1.0)
            vao.render(moderngl.TRIANGLES)
            ctx.finish()
        theirs = best_of(gl, 3)
    print(f"phong-lit {len(faces) // 3} triangles at {SIZE[0]}x{SIZE[1]} (compiled engine), llvmpipe "
          f"{theirs * 1e3:.1f} ms:")
    for label, ours in times.items():
        print(f"  {label:<24} {ours * 1e3:8.1f} ms   ratio {ours / theirs:6.2f}x")


def shaders_alone() -> None:
    print("each bundled shader alone, executor against kernel (same bits):")
    rng = np.random.default_rng(0)
    for path in sorted((ROOT / "shaders").glob("*.*[tg]")):
        stage = "vertex" if path.suffix == ".vert" else "fragment"
        shader = compile_shader(path, stage)
        if shader.engine != "compiled":
            print(f"  {path.name:<20} on the executor: {shader.engine_reason}")
            continue
        n = 1_000_000 if stage == "vertex" else SIZE[0] * SIZE[1]
        inputs = {k: rng.uniform(-1, 1, (n,) + s.shape).astype(s.dtype)
                  for k, s in shader.interface.inputs.items() if not s.builtin}
        given = {k: _texture(s.glsl_type, rng) if s.dtype.kind == "O" else rng.uniform(0.1, 1, s.shape).astype(s.dtype)
                 for k, s in shader.interface.uniforms.items()}
        builtins = {"gl_FragCoord": rng.uniform(0, 1000, (n, 4)).astype(np.float32)} \
            if "gl_FragCoord" in shader.interface.inputs else {}
        run = {e: (lambda e=e, s=shader, i=inputs, u=given, b=builtins, n=n: s.run(i, u, builtins=b, count=n, engine=e))
               for e in ("numpy", "compiled")}
        a, b = run["numpy"](), run["compiled"]()
        same = all(np.array_equal(np.asarray(a[k]).view(np.uint8), np.asarray(b[k]).view(np.uint8)) for k in a)
        ours = {e: best_of(f, 2) for e, f in run.items()}
        print(f"  {path.name:<20} {n:>9} invocations: executor {ours['numpy'] * 1e3:7.1f} ms, kernel "
              f"{ours['compiled'] * 1e3:6.1f} ms ({ours['numpy'] / ours['compiled']:4.1f}x), same bits: {same}")


def _texture(glsl_type: str, rng: np.random.Generator) -> Texture:
    """A mipmapped 256x256 texture for a bundled shader's sampler: RGBA8, or depth for a shadow sampler."""
    if glsl_type.endswith("Shadow"):
        return Texture(rng.uniform(0, 1, (256, 256)).astype(np.float32), format="depth_component32f",
                       min_filter="linear", compare_mode="compare_ref_to_texture")
    return Texture(rng.integers(0, 256, (256, 256, 4), dtype=np.uint8), min_filter="linear_mipmap_linear",
                   mipmaps="generate")


COMPILE = """import sys, time, numpy as np
from pipeline import shader_path
from pipeline.glsl import compile_shader
import numba
s = compile_shader(shader_path("phong.frag"), "fragment")
t = time.perf_counter()
if sys.argv[1] == "split":          # Numba's own first-use set-up: a trivial function from its disk cache
    import pipeline.numba_start        # (Numba as the kernels' modules import it, prepared as a kernel's load has it)
    sys.path.insert(0, sys.argv[2])
    import trivial
    trivial.one()
print(time.perf_counter() - t)
t = time.perf_counter()
s.run({"v_position_world": np.ones((4, 3), np.float32), "v_normal_world": np.ones((4, 3), np.float32)},
      {k: np.ones(v.shape, np.float32) for k, v in s.interface.uniforms.items()}, engine="compiled")
print(time.perf_counter() - t)
"""
TRIVIAL = "import numba\n\n\n@numba.njit(cache=True)\ndef one():\n    return 1\n"


def compile_times() -> None:
    """phong.frag's kernel in fresh processes: cold, from the disk cache, and from the cache again with Numba's
    own first-use set-up (its registries, imported on the first function it loads or compiles in a process:
    a cost of Numba, not of the kernel) timed apart."""
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "PIPELINE_KERNEL_CACHE": cache, "PYTHONPATH": str(ROOT)}
        Path(cache, "trivial.py").write_text(TRIVIAL)

        def fresh(mode: str) -> list[float]:
            out = subprocess.run([sys.executable, "-c", COMPILE, mode, cache], env=env, capture_output=True,
                                 text=True, check=True).stdout
            return [float(line) for line in out.split()]
        cold, cached = fresh("whole")[1], fresh("whole")[1]
        fresh("split")                          # the trivial function compiled into its cache
        numba_setup, kernel = fresh("split")
    print(f"phong.frag's kernel, Numba imported: cold {cold:.2f} s, from the disk cache {cached:.3f} s "
          f"(each in a fresh process); from the cache apart from Numba's first-use set-up {kernel:.3f} s "
          f"(the set-up, timed first: {numba_setup:.3f} s)")


def main() -> None:
    ctx = reference_context()
    print(f"reference: {describe(ctx)}")
    attributes, faces = sphere(100_000)
    u = {**uniforms(SIZE[0] / SIZE[1]), **LIGHTS}
    lit_frame(ctx, attributes, faces, u)
    shaders_alone()
    compile_times()


if __name__ == "__main__":
    main()

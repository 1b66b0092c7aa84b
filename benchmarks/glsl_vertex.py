"""The lecture's better vertex shader over N vertices: our executor and its native kernel against llvmpipe.

Both sides go from a NumPy array of positions to a NumPy array of clip
coordinates: llvmpipe's time includes the buffer upload, transform feedback
and read-back. Run: ``.venv/bin/python benchmarks/glsl_vertex.py``.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from timing import best_of

from pipeline import camera
from pipeline import transforms as tf
from pipeline.glsl import compile_shader
from pipeline.reference import describe, reference_context
from pipeline.reference.shaders import run_vertex_shader

SHADER = Path(__file__).resolve().parent.parent / "shaders" / "lecture_better.vert"


def main() -> None:
    shader = compile_shader(SHADER, "vertex")
    uniforms = {"mM": tf.rotate([0, 1, 0], 30), "mV": camera.look_at([0, 0, 5], [0, 0, 0]),
                "mP": camera.perspective(60, 1.5, 0.1, 100)}
    ctx = reference_context()
    print(f"reference: {describe(ctx)}")
    print(f"{'vertices':>10} {'engine':>9} {'ours (s)':>10} {'llvmpipe (s)':>13} {'ours/llvmpipe':>14} "
          f"{'ours per vertex':>16}")
    rng = np.random.default_rng(0)
    for n in (1_000, 100_000, 1_000_000):
        positions = np.concatenate([rng.normal(size=(n, 3)), np.ones((n, 1))], axis=1).astype(np.float32)
        inputs = {"vPosition": positions}
        theirs = best_of(lambda inputs=inputs: run_vertex_shader(shader, inputs, uniforms, ctx), repeat=5 if n < 1_000_000 else 3)
        for engine in ("numpy", "compiled"):       # the executor, then the shader's native kernel
            ours = best_of(lambda inputs=inputs, engine=engine: shader.run(inputs, uniforms, engine=engine),
                           repeat=5 if n < 1_000_000 else 3)
            print(f"{n:>10} {engine:>9} {ours:>10.4f} {theirs:>13.4f} {ours / theirs:>14.2f} {ours / n * 1e9:>13.1f} ns")


if __name__ == "__main__":
    main()

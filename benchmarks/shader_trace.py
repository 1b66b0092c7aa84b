"""Shader.trace of a long loop against Shader.run of the same invocation, and llvmpipe drawing it, same run.

The shader debugger's trace records every GLSL line one invocation runs, with the values it computed
and the named variables after it: for a loop of N passes that is 2N lines. Printed: the trace's time,
the run's (the executor alone) and their ratio, the trace's steps per second, and llvmpipe's time for
the same invocation (one fragment of a 1 x 1 draw), for scale.

Run: ``.venv/bin/python benchmarks/shader_trace.py [--quick]`` (200k passes; 20k with ``--quick``).
With another checkout's ``pipeline`` on PYTHONPATH it measures that one (a trace without ``watchdog=``
runs under the default 30 s).
"""

from __future__ import annotations

import sys
import time

import numpy as np

from pipeline import Program, RenderState
from pipeline.glsl import compile_shader
from pipeline.glsl.executor.watchdog import ShaderTimeout, Watchdog
from pipeline.reference.draw import reference_draw

LOOP = ("#version 330 core\nin float k;\nuniform int n;\nout vec4 c;\nvoid main() {\n    float s = 0.0;\n"
        "    for (int i = 0; i < n; i++) {\n        s += float(i) * k;\n    }\n    c = vec4(s * 1e-12);\n}\n")
POINT_VS = "#version 330 core\nin vec4 p;\nout float k;\nvoid main() { gl_Position = p; k = 0.5; gl_PointSize = 1.0; }"


def timed(fn) -> tuple[float, object]:
    t0 = time.perf_counter()
    result = fn()
    return time.perf_counter() - t0, result


def main() -> None:
    n = 20_000 if "--quick" in sys.argv else 200_000
    shader = compile_shader(LOOP, "fragment")
    inputs, uniforms = {"k": np.array([0.5], np.float32)}, {"n": n}
    watchdog = Watchdog(iterations=10 * n, seconds=600.0)
    run_s, _ = timed(lambda: shader.run(inputs, uniforms, watchdog=watchdog))
    try:
        trace_s, steps = timed(lambda: shader.trace(inputs, uniforms, watchdog=watchdog))
    except TypeError:                                     # a checkout whose trace takes no watchdog
        try:
            trace_s, steps = timed(lambda: shader.trace(inputs, uniforms))
        except ShaderTimeout as timeout:
            print(f"trace of {n:,} passes: {timeout}")
            print(f"run of the same invocation: {run_s:.2f} s")
            return
    program = Program(POINT_VS, LOOP)
    gl_s, _ = timed(lambda: reference_draw((1, 1), program, {"p": np.array([[0, 0, 0, 1]], np.float32)},
                                           {"n": n}, mode="points", state=RenderState()))
    print(f"a loop of {n:,} passes, one invocation ({len(steps):,} lines traced):")
    print(f"  trace {trace_s:6.2f} s ({len(steps) / trace_s:,.0f} lines/s)   run {run_s:6.2f} s   "
          f"trace / run {trace_s / run_s:4.2f}x   llvmpipe (a 1 x 1 draw, compile included) {gl_s:6.3f} s")


if __name__ == "__main__":
    main()

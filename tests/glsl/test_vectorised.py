"""The native kernels' loops over invocations are vectorised by LLVM: SIMD arithmetic, not one lane at a time.

Nothing else would notice a kernel that stopped vectorising (its bits are the same either way; it is
only two to four times slower), and small things stop it: a 2-D argument whose row stride is known only
at run time, or more run-time checks than LLVM's vectoriser makes by default
(:data:`pipeline.numba_start.SCEV_CHECKS`). A fresh process with empty caches compiles the kernels
(Numba shows the optimised LLVM IR only of code it compiled itself) and counts the float multiplies on
vectors (``fmul <8 x float>``) in each: the lit fragment shader, the better vertex shader (five inputs,
six outputs), the compiled front end's vertex pass.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from pipeline.glsl.compiled import kernels

pytestmark = pytest.mark.skipif(not kernels.available(), reason="Numba is not installed")

COUNT = """import json, re
import numpy as np
from pipeline import shader_path
from pipeline.glsl import compile_shader
from pipeline.gl.compiled import front_end

def vector_multiplies(function):
    ir = function.inspect_llvm(function.signatures[0])
    return len(re.findall(r"= fmul <\\d+ x float>", ir)), len(re.findall(r"= fmul float", ir))

out = {}
for name, stage in (("phong.frag", "fragment"), ("better.vert", "vertex")):
    shader = compile_shader(shader_path(name), stage)
    inputs = {k: np.ones((8,) + s.shape, s.dtype) for k, s in shader.interface.inputs.items() if not s.builtin}
    shader.run(inputs, {k: np.ones(s.shape, np.float32) for k, s in shader.interface.uniforms.items()},
               count=8, engine="compiled")
    out[name] = vector_multiplies(shader.kernel.functions()[0])
n = 8
pos = np.ones(4 * n, np.float32)
f32 = np.ones(3, np.float32)
front_end._vertices(pos, np.zeros((n, 1), np.float32), np.array([1, -1], np.int64), np.array([0, 0], np.int64),
                    np.zeros(0, np.int64), f32, f32, np.empty(n, np.int64), np.empty(n, np.bool_),
                    np.empty(n, np.float32), np.empty(3 * n, np.float32), np.empty(2 * n, np.int64))
out["front end"] = vector_multiplies(front_end._vertices)
print(json.dumps(out))
"""


def test_kernels_loops_run_on_simd_vectors(tmp_path):
    env = {**os.environ, "PIPELINE_KERNEL_CACHE": str(tmp_path / "kernels"), "NUMBA_CACHE_DIR": str(tmp_path / "numba"),
           "PYTHONPATH": str(Path(__file__).resolve().parents[2])}
    proc = subprocess.run([sys.executable, "-c", COUNT], capture_output=True, text=True, timeout=600, env=env)
    assert proc.returncode == 0, proc.stderr
    counts = json.loads(proc.stdout.splitlines()[-1])
    for name, (vector, scalar) in counts.items():
        assert scalar > 0, f"{name}: no float multiply at all in the IR (is this the kernel?)"
        assert vector > 0, f"{name}: its loop is not vectorised ({scalar} scalar float multiplies, no vector one)"

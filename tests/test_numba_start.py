"""Numba's set-up without scipy.linalg (pipeline.numba_start), in fresh processes: the workaround still works.

A process that loads a shader's kernel must not import ``scipy.linalg`` (Numba's BLAS check would, through
``import scipy.linalg.cython_blas``), while Numba's BLAS (``np.dot`` in a jitted function) still gives NumPy's
answer and a later ``import scipy.linalg`` still works. A Numba or SciPy release that changes the check or the
layout makes the first assertion fail: then :mod:`pipeline.numba_start` is to be mended or removed. Every module
that defines Numba functions must have prepared it when imported, and choosing an engine (every draw, the CLI)
must import neither Numba nor SciPy.
"""

from __future__ import annotations

import importlib.util
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.skipif(importlib.util.find_spec("numba") is None or importlib.util.find_spec("scipy") is None,
                                reason="needs Numba and SciPy")

ROOT = Path(__file__).resolve().parent.parent

FRESH = """import json, sys
import numpy as np
from pipeline.glsl import compile_shader
shader = compile_shader("#version 330 core\\nin vec2 uv;\\nout vec4 o;\\nvoid main() { o = vec4(uv * 2.0, 0.0, 1.0); }\\n",
                        "fragment")
out = shader.run({"uv": np.ones((4, 2), np.float32)}, engine="compiled")
report = {"engine": shader.engine, "o": out["o"][0].tolist(), "linalg": "scipy.linalg" in sys.modules}
import numba
from numba.np import arraymath
a = np.arange(12, dtype=np.float64).reshape(3, 4)
report["blas"] = arraymath._HAVE_BLAS
report["dot"] = bool(np.array_equal(numba.njit(lambda x: np.dot(x, x.T))(a), a @ a.T))
import scipy.linalg.cython_blas
report["same"] = scipy.linalg.cython_blas is sys.modules["scipy.linalg.cython_blas"]
report["solve"] = scipy.linalg.solve(np.eye(2), np.ones(2)).tolist()
print(json.dumps(report))
"""


def test_loading_a_kernel_leaves_scipy_linalg_unimported_and_numba_blas_working(tmp_path):
    env = {**os.environ, "PIPELINE_KERNEL_CACHE": str(tmp_path), "PYTHONPATH": str(ROOT)}
    proc = subprocess.run([sys.executable, "-c", FRESH], env=env, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    report = json.loads(proc.stdout.splitlines()[-1])
    assert report["engine"] == "compiled"
    assert report["o"] == [2.0, 2.0, 0.0, 1.0]
    assert not report["linalg"], "scipy.linalg was imported by Numba's set-up: pipeline.numba_start no longer works"
    assert report["blas"] and report["dot"]
    assert report["same"] and report["solve"] == [1.0, 1.0]


WITHOUT_SCIPY = """import importlib.abc, json, sys
class HideSciPy(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name == "scipy" or name.startswith("scipy."):
            raise ModuleNotFoundError(f"No module named {name!r}", name=name)
sys.meta_path.insert(0, HideSciPy())
import numpy as np
from pipeline.glsl import compile_shader
shader = compile_shader("#version 330 core\\nin vec2 uv;\\nout vec4 o;\\nvoid main() { o = vec4(uv * 2.0, 0.0, 1.0); }\\n",
                        "fragment")
out = shader.run({"uv": np.ones((4, 2), np.float32)}, engine="compiled")
from numba.np import arraymath
print(json.dumps({"engine": shader.engine, "o": out["o"][0].tolist(), "blas": arraymath._HAVE_BLAS,
                  "scipy": sorted(m for m in sys.modules if m.split(".")[0] == "scipy")}))
"""


def test_without_scipy_the_kernels_load_and_run_with_numbas_blas_off(tmp_path):
    """Where SciPy cannot be imported (hidden here from the import system), prepare does nothing and Numba
    sets itself up as it does without SciPy: the kernel loads and runs, Numba says it has no BLAS."""
    env = {**os.environ, "PIPELINE_KERNEL_CACHE": str(tmp_path), "PYTHONPATH": str(ROOT)}
    proc = subprocess.run([sys.executable, "-c", WITHOUT_SCIPY], env=env, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    report = json.loads(proc.stdout.splitlines()[-1])
    assert report == {"engine": "compiled", "o": [2.0, 2.0, 0.0, 1.0], "blas": False, "scipy": []}


def _kernel_modules() -> list[str]:
    """The package's modules that define Numba functions (a decorator at the start of a line)."""
    found = []
    for folder in ("gl", "glsl"):
        for path in sorted((ROOT / "pipeline" / folder / "compiled").glob("*.py")):
            if re.search(r"^@numba\.", path.read_text(), re.MULTILINE):
                found.append(f"pipeline.{folder}.compiled.{path.stem}")
    return found


def _fresh(code: str) -> list[str]:
    proc = subprocess.run([sys.executable, "-c", code], env={**os.environ, "PYTHONPATH": str(ROOT)},
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    return proc.stdout.split()


@pytest.mark.parametrize("module", _kernel_modules())
def test_each_module_of_kernels_prepares_numba_before_its_first_function(module):
    """Its import alone has run Numba's BLAS check without scipy.linalg (the test above shows what that saves),
    before any of its functions can run."""
    assert _fresh(f"import sys, {module}\nfrom numba.np import arraymath\nprint('scipy.linalg' in sys.modules, "
                  "'scipy.linalg.cython_blas' in sys.modules, arraymath._HAVE_BLAS)") == ["False", "False", "True"]


def test_choosing_an_engine_imports_neither_numba_nor_scipy():
    code = ("import sys, pipeline, pipeline.cli\nfrom pipeline.gl.compiled import engine\nengine('auto', 16, 1)\n"
            "print('numba' in sys.modules, 'scipy' in sys.modules)")
    assert _fresh(code) == ["False", "False"]

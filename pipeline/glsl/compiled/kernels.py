"""Compiling a shader's kernel once per machine, and running it on the executor's storage.

:func:`compile_shader_kernel` generates the kernel's source
(:mod:`~pipeline.glsl.compiled.codegen`), writes it to a file in the
kernel cache named by the SHA-256 of that source (a function of the SPIR-V's
instructions), the package version and the compiler's own source, and
imports it with Numba's on-disk cache on:
the first run on a machine compiles it (seconds), every later process
loads the machine code (milliseconds). :class:`CompiledShader` runs it on
the inputs and uniforms the shader prepared for the executor and returns the
outputs in the executor's form, or None where the executor must run instead
(a loop past the watchdog's budget: the executor then stops it, exactly).
"""

from __future__ import annotations

import hashlib
import importlib.util
import os
import sys
import tempfile
import threading
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

from pipeline.glsl.compiled import images
from pipeline.glsl.compiled.codegen import Generator, Kernel, NotCompiled, leaf_types
from pipeline.glsl.executor.values import leaves, tree_map, zeros
from pipeline.glsl.frontend.module import Module

_DTYPES = {"f": np.float32, "i": np.int32, "u": np.uint32, "b": np.bool_}
_HEADER = "# ruff: noqa\nfrom pipeline.glsl.compiled.prelude import *\n\n\n"


def available() -> bool:
    """Whether Numba can be imported here."""
    return importlib.util.find_spec("numba") is not None


def cache_folder() -> Path:
    """Where kernels' sources and machine code live: ``PIPELINE_KERNEL_CACHE``, else the user's cache."""
    given = os.environ.get("PIPELINE_KERNEL_CACHE")
    if given:
        return Path(given)
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return base / "pipeline" / "shaders"


@lru_cache(maxsize=1)
def compiler_version() -> str:
    """The package version and a hash of the compiler's sources: a kernel cached by another compiler is
    never loaded."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        package = version("pipeline")
    except PackageNotFoundError:
        package = "unknown"
    digest = hashlib.sha256(package.encode())
    for name in ("codegen.py", "instructions.py", "images.py", "runtime.py", "prelude.py", "kernels.py",
                 "../../numba_start.py"):
        digest.update((Path(__file__).parent / name).read_bytes())
    return digest.hexdigest()[:16]


def kernel_key(source: str) -> str:
    """The cache key of a kernel: its source and the compiler. The source is made from the SPIR-V's
    instructions, ids and types alone, so two shaders that differ only in names, file names or debug
    strings (glslang writes its temporary file's path into the SPIR-V) share one kernel."""
    return hashlib.sha256((source + compiler_version()).encode()).hexdigest()[:32]


class CompiledShader:
    """A shader's kernel: :meth:`run` computes the executor's outputs for prepared storage."""

    def __init__(self, plan: Kernel, key: str, module: Module):
        self.plan, self.key, self.module = plan, key, module
        self._function: Any = None

    @property
    def derivatives(self) -> bool:
        return self.plan.derivatives

    def functions(self) -> list:
        """The kernel's segments as Numba functions (one, or one more than its splits), from the disk cache or
        compiled now."""
        if self._function is None:
            self._function = _load(self.key, self.plan.source, len(self.plan.splits) + 1)
        return self._function

    def run(self, storage: dict[int, list], lanes: int, remaining: int,
            quads: bool = False, execution: Any = None) -> tuple[np.ndarray, int] | None:
        """Run every invocation (in 2x2 quads where ``quads``, for derivatives): the output variables of
        ``storage`` are replaced by their final values. ``execution`` (the executor's, for the same storage)
        answers the instructions at the kernel's splits (:mod:`pipeline.glsl.compiled.images`).
        Returns (discarded, loop passes the executor would have counted at most), or None where a loop ran
        past ``remaining`` passes (nothing written)."""
        from pipeline.glsl.compiled.runtime import loop_table

        plan = self.plan
        args = []
        for vid, k in plan.inputs:
            leaf = np.asarray(leaves(storage[vid][0])[k])
            rows = leaf.shape[0]
            if rows != lanes and self.module.variables[vid].storage == "Input":
                leaf = np.broadcast_to(leaf, (lanes,) + leaf.shape[1:])
                rows = lanes
            args.append(np.ascontiguousarray(leaf.reshape(rows, -1) if leaf.size else leaf.reshape(rows, 0)))
        outs = []
        for m, (vid, k) in enumerate(plan.outputs):
            t = leaf_types(self.module.variables[vid].type)[k]
            outs.append(np.empty((0 if m in plan.results else lanes, t.size), _DTYPES[t.kind]))
        discarded = np.zeros(lanes, np.bool_)
        trips = np.zeros(len(plan.loops) + 1, np.int64)
        table, _ = loop_table()
        c = plan.constants
        common = (lanes, c["f"], c["i"], c["u"], c["b"], table, trips, remaining, int(quads), discarded,
                  *_flat(args), *_flat(outs))
        kept: tuple = ()
        for k, function in enumerate(self.functions()):
            if k == len(plan.splits):
                status = function(*common, *kept)
                break
            split = plan.splits[k]
            spills = [np.empty((lanes, len(split.carried.get(kind, ()))), dtype) for kind, dtype in _DTYPES.items()]
            # Zeros for the invocations a selection keeps from the split (their lanes are computed, not used).
            operands = [args[split.from_inputs[m]] if m in split.from_inputs else np.zeros((lanes, size), _DTYPES[kind])
                        for m, (_, kind, size) in enumerate(split.operands)]
            status = function(*common, *kept, *_flat(spills), *_flat(operands))
            if status != 0:
                return None
            if execution is None:
                raise ValueError("a kernel with splits runs with the executor's Execution")
            result = images.run_split(split, self.module, execution, storage, operands, lanes)
            if result is None:
                return None
            kept = (*_flat(spills), result.reshape(-1))
        if status != 0:
            return None
        for m in plan.results:                   # outputs the last split's result is (kept[-1]: its array)
            outs[m] = kept[-1].reshape(lanes, outs[m].shape[1])
        passes = _passes(trips, plan.loops)
        if passes > remaining:
            return None
        by_var: dict[int, list[np.ndarray]] = {}
        for (vid, _), out in zip(plan.outputs, outs):
            by_var.setdefault(vid, []).append(out)
        for vid, arrays in by_var.items():
            var = self.module.variables[vid]
            shapes = [leaf.shape for leaf in leaf_types(var.type)]
            finals = iter([a.reshape((lanes,) + s) for a, s in zip(arrays, shapes)])
            storage[vid][0] = tree_map(lambda _, finals=finals: next(finals), zeros(var.type, 1))
        return discarded, passes


def _flat(arrays: list[np.ndarray]) -> list[np.ndarray]:
    """The (rows, size) arrays as the kernel reads them: flat, each row ``size`` elements on (views)."""
    return [a.reshape(-1) for a in arrays]


def _passes(trips: np.ndarray, parents: list[int]) -> int:
    """An upper bound of the loop passes the executor counts (:mod:`pipeline.glsl.executor.watchdog`):
    exact for loops in no other loop (its passes are the most any invocation made), and for a nested
    loop its most passes times the passes of the loops around it, plus one each."""
    total = 0
    for k, parent in enumerate(parents):
        bound = int(trips[k])
        while parent >= 0:
            bound *= int(trips[parent]) + 1
            parent = parents[parent]
        total += bound
    return total


def compile_shader_kernel(module: Module) -> CompiledShader:
    """The kernel of a shader (generated now, compiled on first use), or :class:`NotCompiled`."""
    if not available():
        raise NotCompiled("Numba is not installed")
    if module.execution_model == "Geometry":
        raise NotCompiled("geometry shaders are not compiled: the executor runs them (each invocation's "
                          "EmitVertex list, all invocations at once)")
    from pipeline.glsl.compiled.instructions import HANDLERS  # (imports Numba, through the runtime's tables)

    plan = Generator(module, {**HANDLERS, **images.HANDLERS}).generate()
    return CompiledShader(plan, kernel_key(plan.source), module)


_LOADED: dict[str, Any] = {}
_LOCK = threading.Lock()          # a draw's worker threads may ask for one kernel at once


def _load(key: str, source: str, segments: int) -> list:
    with _LOCK:
        return _LOADED[key] if key in _LOADED else _import(key, source, segments)


def _import(key: str, source: str, segments: int) -> list:
    folder = cache_folder()
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"kernel_{key}.py"
    text = _HEADER + source
    if not path.exists() or path.read_text() != text:
        fd, temporary = tempfile.mkstemp(dir=folder, suffix=".tmp")
        with os.fdopen(fd, "w") as f:
            f.write(text)
        os.replace(temporary, path)
    name = f"pipeline_kernel_{key}"
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)  # type: ignore[arg-type]
    sys.modules[name] = module
    spec.loader.exec_module(module)  # type: ignore[union-attr]
    _LOADED[key] = [getattr(module, f"kernel{k}") for k in range(segments)]
    return _LOADED[key]

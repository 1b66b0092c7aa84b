"""``compile_shader`` and :class:`Shader`: real GLSL, run on NumPy arrays.

>>> import numpy as np
>>> from pipeline import shader_path, transforms as tf
>>> vs = compile_shader(shader_path("lecture_better.vert"), "vertex")
>>> positions = np.array([[0, 0, 0, 1], [1, 0, 0, 1]], np.float32)
>>> out = vs.run({"vPosition": positions}, {"mM": tf.translate(0, 2, 0), "mV": np.eye(4), "mP": np.eye(4)})
>>> out["gl_Position"]            # (N, 4) float32, clip space
array([[0., 2., 0., 1.],
       [1., 2., 0., 1.]], dtype=float32)

Matrices are given and returned the way they are written, ``m[row, col]``;
the shader sees exactly that matrix.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from pipeline.errors import InputError, InputTypeError, user_stacklevel
from pipeline.glsl.executor.execution import Execution, Tracer
from pipeline.glsl.executor.geometry import Emissions, GeometryLayout, geometry_layout
from pipeline.glsl.executor.values import Columns, Value, gather, stack, tree_map, zeros
from pipeline.glsl.executor.watchdog import Budget, Watchdog, budget
from pipeline.glsl.frontend.adapt import depth_range_uniforms
from pipeline.glsl.frontend.compiler import GLSLSource, Stage, compile_to_spirv
from pipeline.glsl.frontend.grammar import decode
from pipeline.glsl.frontend.interface import (
    BUILTIN_NAMES,
    DEFAULT_CURRENT,
    Interface,
    Leaf,
    builtin_variable_name,
    contains_struct,
    is_builtin_block,
    read_interface,
    user_shape,
    variable_leaves,
)
from pipeline.glsl.frontend.module import Module, Type, UnsupportedInstruction, Variable
from pipeline.glsl.observers.check import Checker, Finding
from pipeline.glsl.observers.probe import LineProbe, Profiler
from pipeline.math.checks import integer
from pipeline.simd.fpstate import Denormals, check_denormals, denormal_mode

# Defaults for built-in inputs a caller does not give.
# Defaults for built-in inputs a caller does not give: one instance, a single-sampled framebuffer of one
# layer and viewport, a draw with no base vertex or instance.
_BUILTIN_DEFAULTS = {"gl_InstanceID": 0, "gl_FrontFacing": True, "gl_PrimitiveID": 0, "gl_SampleID": 0,
                     "gl_SamplePosition": (0.5, 0.5), "gl_SampleMaskIn": (1,), "gl_HelperInvocation": False,
                     "gl_Layer": 0, "gl_ViewportIndex": 0, "gl_BaseVertex": 0, "gl_BaseInstance": 0, "gl_DrawID": 0,
                     "gl_PrimitiveIDIn": 0, "gl_InvocationID": 0}


class Outputs(dict):
    """A shader's outputs by GLSL name; ``discarded`` marks invocations that ran ``discard``."""

    discarded: np.ndarray


class EmittedVertices(Outputs):
    """A geometry shader's outputs: one row per vertex it emitted (OpEmitVertex), invocation after
    invocation and each in the order it emitted them (at most max_vertices each).

    ``primitive`` (M,) is the input primitive whose invocation emitted each vertex, ``invocation`` (M,)
    its gl_InvocationID, ``strip`` (M,) how many EndPrimitive() that invocation had run before it (a
    new strip starts where ``primitive``, ``invocation`` or ``strip`` changes); ``emitted`` (N, K) the
    vertices each input primitive's K invocations emitted.
    """

    primitive: np.ndarray
    invocation: np.ndarray
    strip: np.ndarray
    emitted: np.ndarray

    @property
    def strip_starts(self) -> np.ndarray:
        """(S,) the row where each strip starts, in order."""
        n = len(self.strip)
        if n == 0:
            return np.zeros(0, np.int64)
        new = (np.diff(self.primitive) != 0) | (np.diff(self.invocation) != 0) | (np.diff(self.strip) != 0)
        return np.flatnonzero(np.r_[True, new]).astype(np.int64)


@dataclass(frozen=True)
class TraceStep:
    """One GLSL line one invocation executed: the values it computed, and its named variables just after it.

    ``computed`` holds (expression, value) for each value the line computed,
    the expression rebuilt from the SPIR-V (``mV * world``).
    """

    file: str
    line: int
    source: str
    variables: dict[str, Any]
    computed: tuple[tuple[str, Any], ...] = ()
    stack: tuple[str, ...] = ()          # the GLSL functions being run, outermost ("main") first

    def __str__(self) -> str:
        shown = ", ".join(f"{k}={_short(v)}" for k, v in self.variables.items())
        head = f"{self.file}:{self.line}: {self.source.strip()}    [{shown}]"
        return head + "".join(f"\n        {text} = {_short(v)}" for text, v in self.computed)


class ShaderTrace(list):
    """The steps of one invocation (a list of :class:`TraceStep`), with what it was given.

    ``str()`` shows the inputs and uniforms first, then each line.
    """

    def __init__(self, steps: list[TraceStep], invocation: int, inputs: dict[str, str], uniforms: dict[str, str],
                 given_values: dict[str, Any] | None = None):
        super().__init__(steps)
        self.invocation, self.inputs, self.uniforms = invocation, inputs, uniforms
        self.given_values = given_values or {}     # inputs and uniforms as Python values, for watches

    def __str__(self) -> str:
        lines = [f"invocation {self.invocation}"]
        lines += [f"  in      {k} = {v}" for k, v in self.inputs.items()]
        lines += [f"  uniform {k} = {v}" for k, v in self.uniforms.items()]
        return "\n".join(lines + [str(step) for step in self])


def _short(v: Any) -> str:
    if isinstance(v, float):
        return f"{v + 0.0:.6g}"                       # -0 shows as 0
    if isinstance(v, Columns):
        return "columns (" + ", ".join(_short(list(x)) for x in v) + ")"
    if isinstance(v, list):
        return "(" + ", ".join(_short(x) for x in v) + ")"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k}: {_short(x)}" for k, x in v.items()) + "}"
    return str(v)


class Shader:
    """A compiled vertex, geometry or fragment shader: its GLSL, SPIR-V module and interface.

    A geometry shader's :meth:`run` takes each input as an array over the input primitive's vertices,
    (N, V, ...) for N primitives of V vertices (``gl_Position`` and the other members of ``gl_in[]`` as
    built-ins), and returns :class:`EmittedVertices`.
    """

    def __init__(self, source: GLSLSource, stage: Stage, spirv: bytes, denormals: Denormals = "flush") -> None:
        check_denormals(denormals)
        self.source = source
        self.stage = stage
        self.spirv = spirv
        self.denormals: Denormals = denormals    # how float arithmetic treats denormals (pipeline.simd.fpstate)
        self.module: Module = _build(spirv, source.name)
        self.interface: Interface = read_interface(self.module, stage)
        self.uniform_defaults: dict[str, np.ndarray] = self._initializers()
        self._writes: dict[str, bool] = {}
        # layout(... ) in / out of a geometry shader; None for the other stages.
        self.layout: GeometryLayout | None = geometry_layout(self.module) if stage == "geometry" else None

    def __repr__(self) -> str:
        return f"Shader({self.source.name!r}, {self.stage!r})"

    @classmethod
    def from_spirv(cls, spirv: bytes, stage: Stage, name: str = "<spirv>") -> Shader:
        """A shader from a SPIR-V binary that has no GLSL source at hand (traces then show no text)."""
        return cls(GLSLSource("", name), stage, spirv)

    def writes(self, builtin: str) -> bool:
        """Whether the shader writes built-in output ``builtin`` (gl_ClipDistance...) anywhere: glslang
        declares the whole gl_PerVertex block, written or not."""
        if builtin not in self._writes:
            self._writes[builtin] = self._find_write(builtin)
        return self._writes[builtin]

    def _find_write(self, builtin: str) -> bool:
        from pipeline.glsl.executor.execution import constant_values

        for var in self.module.variables.values():
            if var.storage != "Output":
                continue
            if not is_builtin_block(var.type, self.module):
                if _variable_name(var, self.stage) == builtin:
                    return True
                continue
            members = [i for i in range(len(var.type.members)) if self._builtin_member(var, i) == builtin]
            for fn in self.module.functions.values():
                for block in fn.blocks.values():
                    for inst in block.body:
                        if inst.name in ("OpAccessChain", "OpInBoundsAccessChain") and inst.operands[0] == var.id:
                            first = constant_values(self.module).get(inst.operands[1])
                            if first is not None and int(first[0]) in members:
                                return True
                        elif inst.name == "OpStore" and inst.operands[0] == var.id:
                            return bool(members)
        return False

    def _initializers(self) -> dict[str, np.ndarray]:
        """The value of each uniform leaf that has an initializer (``uniform int u = 3;``), shaped as a
        caller gives it: GL uses it until the application sets the uniform."""
        from pipeline.glsl.executor.execution import constant_values

        out: dict[str, np.ndarray] = {}
        for var in self.module.variables.values():
            if var.storage == "UniformConstant" and var.initializer is not None:
                value = constant_values(self.module)[var.initializer]
                for name, t, leaf in _value_leaves(var.name, var.type, value, self.module):
                    out[name] = _to_user(leaf, t, 1)[0]
        # gl_DepthRange's stand-in (pipeline.glsl.frontend.adapt) starts as GL's default glDepthRange(0, 1).
        out.update({name: np.float32(v) for name, v in depth_range_uniforms((0.0, 1.0)).items()
                    if name in self.interface.uniforms})
        return out

    # --- running ---------------------------------------------------------
    def run(self, inputs: Mapping[str, ArrayLike] | None = None, uniforms: Mapping[str, Any] | None = None,
            builtins: Mapping[str, ArrayLike] | None = None, count: int | None = None,
            watchdog: Watchdog | None = None, quads: bool = False,
            vectors: np.ndarray | None = None, engine: str = "numpy") -> Outputs:
        """Run every invocation at once; inputs are (N, ...) arrays, one row per invocation.

        ``builtins`` gives built-in inputs (``gl_VertexID`` defaults to 0..N-1,
        ``gl_InstanceID`` to 0; a fragment shader reading ``gl_FragCoord``
        needs it). ``count`` sets N when no input array does. A loop that runs
        past ``watchdog`` (:mod:`pipeline.glsl.executor.watchdog`; inside a draw, the
        draw's) raises :class:`~pipeline.glsl.executor.watchdog.ShaderTimeout`.

        With ``quads`` (fragment shaders) the invocations are 2x2 quads, four
        consecutive rows each in the order of :mod:`pipeline.gl.stages.quads`,
        and dFdx, dFdy, fwidth and texture()'s level of detail difference
        them; without, derivatives are 0 and texture() reads the base level.
        ``vectors`` gives each invocation's SIMD vector in llvmpipe (two quads
        side by side in a draw; default: each quad, or 8 invocations in turn),
        which decides how texture lookups mixing magnification and
        minification round (:mod:`pipeline.textures.sampling`).
        ``engine="compiled"`` runs the shader's native kernel where it has one (:attr:`engine`; the same
        bits), the executor otherwise; "numpy" (the default) the executor.
        """
        check_engine(engine)
        with budget(watchdog) as b:
            execution = self._prepare(inputs or {}, uniforms or {}, builtins or {}, count, None, b, quads)
            if vectors is not None:
                execution.vectors = np.asarray(vectors)
            if engine == "compiled" and self.engine == "compiled":
                shaded = self._run_kernel(execution, b)
                if shaded is not None:
                    return shaded
                execution = self._prepare(inputs or {}, uniforms or {}, builtins or {}, count, None, b, quads)
            if vectors is not None:
                execution.vectors = np.asarray(vectors)
            return self._execute(execution)

    # --- the compiled engine ---------------------------------------------
    @property
    def engine(self) -> str:
        """The engine ``run(engine="compiled")`` runs this shader on: "compiled" (a native kernel,
        :mod:`pipeline.glsl.compiled`) or "numpy" (the executor), :attr:`engine_reason` says why."""
        self._plan_kernel()
        return "compiled" if self._kernel is not None else "numpy"

    @property
    def kernel(self):
        """The shader's :class:`~pipeline.glsl.compiled.kernels.CompiledShader` (its generated source is
        ``.plan.source``), or None where :attr:`engine` is "numpy"."""
        self._plan_kernel()
        return self._kernel

    @property
    def engine_reason(self) -> str:
        """Why :attr:`engine` is what it is: the first thing the kernel cannot do, where it falls back."""
        self._plan_kernel()
        return self._kernel_reason

    def _plan_kernel(self) -> None:
        if hasattr(self, "_kernel"):
            return
        from pipeline.glsl.compiled.codegen import NotCompiled
        from pipeline.glsl.compiled.kernels import compile_shader_kernel

        try:
            kernel = compile_shader_kernel(self.module)
        except NotCompiled as exc:
            self._kernel, self._kernel_reason = None, str(exc)
            return
        except Exception as exc:         # a fault of the compiler's: the executor runs the shader, and says why
            self._kernel, self._kernel_reason = None, f"the kernel could not be generated ({type(exc).__name__}: {exc})"
            return
        self._kernel, self._kernel_reason = kernel, "compiled to native code (Numba)"

    def _run_kernel(self, execution: Execution, run_budget: Budget) -> Outputs | None:
        """The outputs from the kernel, or None where the executor must run (a loop past the budget)."""
        kernel = self._kernel            # (another thread of the draw may have given up on it meanwhile)
        if kernel is None:
            return None
        remaining = run_budget.watchdog.iterations - run_budget.passes
        try:
            with denormal_mode(self.denormals):
                result = kernel.run(execution.globals, execution.lanes, remaining, execution.quads, execution)
        except Exception as exc:         # Numba refused the generated source: the executor from now on, saying why
            self._kernel, self._kernel_reason = None, f"the kernel did not compile ({type(exc).__name__}: " \
                f"{str(exc).splitlines()[0] if str(exc) else ''})"
            return None
        if result is None:
            return None
        discarded, passes = result
        run_budget.passes += passes
        execution.alive = ~discarded if discarded.any() else None
        return self._outputs(execution)

    def check(self, inputs: Mapping[str, ArrayLike] | None = None, uniforms: Mapping[str, Any] | None = None,
              builtins: Mapping[str, ArrayLike] | None = None, count: int | None = None,
              quads: bool = False) -> list[Finding]:
        """Run every invocation and report undefined behaviour and suspicious values per GLSL line
        (:mod:`pipeline.glsl.observers.check`): each :class:`~pipeline.glsl.observers.check.Finding` has ``.line``,
        ``.rule``, ``.count`` (invocations) and ``.examples`` (their indices)."""
        checker = Checker(self.source.text.splitlines())
        with budget() as b:
            execution = self._prepare(inputs or {}, uniforms or {}, builtins or {}, count, None, b, quads)
            execution.checker = checker
            self._execute(execution)
        return checker.results()

    def view(self, line: int, watch: str, inputs: Mapping[str, ArrayLike] | None = None,
             uniforms: Mapping[str, Any] | None = None, builtins: Mapping[str, ArrayLike] | None = None,
             count: int | None = None, quads: bool = False,
             vectors: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(values, reached): watch expression ``watch`` (GLSL names, :mod:`pipeline.glsl.observers.watch`) after GLSL
        line ``line`` for every invocation, and which invocations ran that line; one run, all at once.
        ``quads`` and ``vectors`` as for :meth:`run`."""
        probe = LineProbe(self.module, line, watch, self.source.name)
        execution = self._watched(probe, inputs, uniforms, builtins, count, quads, vectors)
        n = execution.lanes
        if probe.reached is None:
            return np.zeros(n), np.zeros(n, bool)
        return probe.values, probe.reached

    def profile(self, inputs: Mapping[str, ArrayLike] | None = None, uniforms: Mapping[str, Any] | None = None,
                builtins: Mapping[str, ArrayLike] | None = None, count: int | None = None,
                quads: bool = False, vectors: np.ndarray | None = None) -> Profiler:
        """How much of the shader each invocation ran: ``.instructions`` (N,) SPIR-V instructions executed,
        ``.lines`` {GLSL line: (N,) bool ran it}."""
        profiler = Profiler()
        execution = self._watched(profiler, inputs, uniforms, builtins, count, quads, vectors)
        if profiler.instructions is None:
            profiler.instructions = np.zeros(execution.lanes, np.int64)
        return profiler

    def _watched(self, hook: Any, inputs, uniforms, builtins, count, quads, vectors=None) -> Execution:
        """One run with ``hook`` called after every instruction."""
        with budget() as b:
            execution = self._prepare(inputs or {}, uniforms or {}, builtins or {}, count, None, b, quads)
            execution.checker = hook
            if vectors is not None:
                execution.vectors = np.asarray(vectors)
            self._execute(execution)
        return execution

    def trace(self, inputs: Mapping[str, ArrayLike] | None = None, uniforms: Mapping[str, Any] | None = None,
              invocation: int = 0, builtins: Mapping[str, ArrayLike] | None = None,
              quads: bool = False, watchdog: Watchdog | None = None) -> ShaderTrace:
        """The GLSL lines invocation ``invocation`` executes, in order: the values each computes and the
        named variables after it. ``print()`` of the result starts with the inputs and uniforms.

        With ``quads`` (as for :meth:`run`) the invocation's whole 2x2 quad runs, so that its
        derivatives and texture lookups are those of the draw; the trace follows the one invocation.
        A loop that runs past ``watchdog`` (as for :meth:`run`: default a million loop passes or 30 s)
        raises :class:`~pipeline.glsl.executor.watchdog.ShaderTimeout`.
        """
        inputs, builtins = dict(inputs or {}), dict(builtins or {})
        n = _count(self.interface, inputs, builtins, None)
        if not 0 <= invocation < n:
            raise InputError(f"invocation must be in [0, {n}), got {invocation}")
        first, count = (invocation - invocation % 4, 4) if quads else (invocation, 1)
        one = {k: np.asarray(v)[first:first + count] for k, v in inputs.items()}
        one_builtins = {k: (np.asarray(v)[first:first + count] if np.ndim(v) else v)
                        for k, v in builtins.items()}
        if "gl_VertexID" in self.interface.inputs and "gl_VertexID" not in one_builtins:
            one_builtins["gl_VertexID"] = np.array([invocation])
        tracer = Tracer()
        with budget(watchdog) as b:
            execution = self._prepare(one, uniforms or {}, one_builtins, count, tracer, b, quads)
            execution.traced_lane = invocation - first
            self._execute(execution)
        if tracer.last is not None:
            tracer.events.append((*tracer.last, execution.snapshot(), tracer.computed, tracer.stack))
        lines = self.source.text.splitlines()
        steps = [TraceStep(f, line, lines[line - 1] if 0 < line <= len(lines) else "", variables, tuple(computed),
                           stack) for f, line, variables, computed, stack in tracer.events]
        values = {name: np.asarray(v)[invocation - first].tolist() for name, v in {**one, **one_builtins}.items()
                  if np.ndim(v)}
        values.update({name: self._as_glsl(name, v) for name, v in (uniforms or {}).items()
                       if np.asarray(v).dtype != object})
        given = {name: _short(v) for name, v in values.items()}
        given.update({name: repr(v) for name, v in (uniforms or {}).items() if name not in given})
        return ShaderTrace(steps, invocation, {k: given[k] for k in one}, {k: given[k] for k in (uniforms or {})},
                           values)

    def _as_glsl(self, name: str, value: Any) -> Any:
        """A uniform's value as the shader indexes it: a matrix given as m[row, col] becomes its columns."""
        slot = self.interface.uniforms.get(name)
        a = np.asarray(value)
        if slot is None or "mat" not in slot.glsl_type or a.ndim < 2:
            return a.tolist()
        columns = np.swapaxes(a, -1, -2)
        return Columns(columns.tolist()) if columns.ndim == 2 else [Columns(m.tolist()) for m in columns]

    def check_uniforms(self, uniforms: Mapping[str, Any]) -> None:
        """Raise the error a run would raise for ``uniforms`` (a missing, misshapen or wrongly typed one,
        a sampler given no texture or the wrong kind), before anything is drawn."""
        unknown = set(uniforms) - set(self.interface.uniforms)
        if unknown:
            raise InputError(f"{self.source.name}: no uniform named {sorted(unknown)[0]!r}; "
                             f"the shader's uniforms are {sorted(self.interface.uniforms)}")
        for var in self.module.variables.values():
            if var.storage in ("UniformConstant", "Uniform"):
                self._initial(var, {}, uniforms, {}, 1)

    def _prepare(self, inputs, uniforms, builtins, count, tracer, run_budget: Budget,
                 quads: bool = False) -> Execution:
        n = _count(self.interface, inputs, builtins, count)
        if quads and (self.stage != "fragment" or n % 4):
            raise InputError(f"{self.source.name}: quads=True takes a fragment shader and whole 2x2 quads "
                             f"(a multiple of 4 invocations), got a {self.stage} shader and {n}")
        unknown = set(inputs) - {k for k, s in self.interface.inputs.items() if not s.builtin}
        if unknown:
            raise InputError(f"{self.source.name}: no input named {sorted(unknown)[0]!r}; "
                             f"the shader's inputs are {sorted(k for k, s in self.interface.inputs.items() if not s.builtin)}")
        unknown = set(uniforms) - set(self.interface.uniforms)
        if unknown:
            raise InputError(f"{self.source.name}: no uniform named {sorted(unknown)[0]!r}; "
                             f"the shader's uniforms are {sorted(self.interface.uniforms)}")
        unknown = set(builtins) - {k for k, s in self.interface.inputs.items() if s.builtin} - {"gl_VertexID"} \
            - ({"gl_InvocationID"} if self.layout is not None and self.layout.invocations > 1 else set())
        if unknown:
            raise InputError(f"{self.source.name}: the shader reads no built-in {sorted(unknown)[0]!r}")
        if self.layout is not None and self.layout.invocations > 1:
            inputs, builtins, n = _per_invocation(inputs, builtins, n, self.layout.invocations)
        storage: dict[int, list] = {}
        for var in self.module.variables.values():
            storage[var.id] = [self._initial(var, inputs, uniforms, builtins, n)]
        execution = Execution(self.module, n, storage, tracer, run_budget, quads=quads)
        if self.layout is not None:
            execution.emissions = Emissions(n, self.layout.max_vertices, tuple(
                vid for vid, var in self.module.variables.items() if var.storage == "Output"))
        return execution

    def _execute(self, execution: Execution) -> Outputs:
        # GLSL defines no exceptions: inf, NaN and wrap-around flow on.
        with np.errstate(all="ignore"), denormal_mode(self.denormals):
            execution.call(self.module.functions[self.module.entry_point], [], None)
        return self._outputs(execution)

    def _outputs(self, execution: Execution) -> Outputs:
        """The output variables' values after a run, by GLSL name, and which invocations discarded (a
        geometry shader's: those of each vertex it emitted)."""
        if execution.emissions is not None:
            return self._emitted(execution.emissions)
        out = self._output_values({vid: cell[0] for vid, cell in execution.globals.items()}, execution.lanes)
        alive = execution.alive
        n = execution.lanes
        out.discarded = np.zeros(n, dtype=bool) if alive is None else ~np.broadcast_to(alive, (n,))
        return out

    def _emitted(self, emissions: Emissions) -> EmittedVertices:
        """The vertices a geometry shader emitted, in GL's order (:class:`EmittedVertices`)."""
        k = self.layout.invocations          # type: ignore[union-attr]
        parts = []
        for lanes, outputs, strips in emissions.events:
            rows = np.flatnonzero(lanes)
            values = self._output_values(outputs, emissions.lanes)
            parts.append(({name: v[rows] for name, v in values.items()}, rows, strips[rows]))
        none = self._output_values({vid: zeros(self.module.variables[vid].type, 1) for vid in emissions.outputs}, 0)
        out = EmittedVertices()
        lane = np.concatenate([p[1] for p in parts]) if parts else np.zeros(0, np.int64)
        order = np.argsort(lane, kind="stable")          # invocation after invocation, each in emission order
        for name, empty in none.items():
            out[name] = np.concatenate([p[0][name] for p in parts])[order] if parts else empty
        lane = lane[order]
        out.primitive, out.invocation = lane // k, (lane % k).astype(np.int32)
        out.strip = np.concatenate([p[2] for p in parts])[order] if parts else np.zeros(0, np.int64)
        out.emitted = emissions.emitted.reshape(-1, k)
        out.discarded = np.zeros(len(lane), dtype=bool)
        return out

    def _output_values(self, cells: Mapping[int, Value], n: int) -> Outputs:
        """The output variables' values ``cells`` (by variable id), by GLSL name, ``n`` rows each."""
        out = Outputs()
        for var in self.module.variables.values():
            if var.storage != "Output":
                continue
            value = cells[var.id]
            if is_builtin_block(var.type, self.module):      # gl_PerVertex
                for i, member in enumerate(var.type.members):
                    name = self._builtin_member(var, i)
                    if name in self.interface.outputs:
                        out[name] = _to_user(value[i], member, n)
            elif "BuiltIn" in var.decorations:
                out[_variable_name(var, self.stage)] = _to_user(value, var.type, n)
            else:                            # one array per leaf of a struct or block: "s.a", "Blk.x"
                for leaf in variable_leaves(var, self.module):
                    out[leaf.name] = _to_user(_follow(value, leaf.path), leaf.type, n)
        return out

    def _builtin_member(self, var: Variable, i: int) -> str:
        builtin = self.module.member_decorations.get((var.type.id, i), {}).get("BuiltIn")
        fallback = self.module.member_names.get((var.type.id, i), "")
        return BUILTIN_NAMES.get(builtin[0][0], fallback) if builtin else fallback

    def _initial(self, var: Variable, inputs, uniforms, builtins, n) -> Value:
        if var.storage == "Input":
            if "BuiltIn" in var.decorations:
                return self._builtin_input(_variable_name(var, self.stage), var.type, builtins, n)
            if var.type.kind == "array" and is_builtin_block(var.type.element, self.module):   # gl_in[]
                return self._vertices_in(var.type, builtins, n)
            if contains_struct(var.type):    # a struct or block input: built from its leaves
                given = {leaf.path: self._leaf_input(leaf, inputs, n) for leaf in variable_leaves(var, self.module)}
                return _assemble(var.type, (), given)
            if var.name not in inputs and self.stage == "vertex" and var.type.kind in ("float", "int", "vector"):
                # As in GL: an attribute given no array reads the current value, (0, 0, 0, 1).
                comps = var.type.count if var.type.kind == "vector" else 1
                return _from_user(f"input {var.name!r}", np.array([DEFAULT_CURRENT[:comps]]).reshape((1,) + var.type.shape)
                                  .repeat(n, axis=0).astype(var.type.dtype), var.type, n)
            if var.name not in inputs:
                raise InputError(f"{self.source.name}: input {var.name!r} ({var.type.glsl}) is not given")
            return _from_user(f"input {var.name!r}", inputs[var.name], var.type, n)
        if var.storage == "UniformConstant":
            return self._uniform_value(var.name, var.type, uniforms)
        if var.storage == "Uniform":           # a uniform block, set member by member
            return _assemble(var.type, (), {leaf.path: self._uniform_value(leaf.name, leaf.type, uniforms)
                                            for leaf in variable_leaves(var, self.module)})
        if var.storage not in ("Private", "Output"):
            raise UnsupportedInstruction(f"{self.source.name}: {var.storage} variables ({var.name or var.type.glsl}) "
                                         "are not supported")
        if var.initializer is not None:
            from pipeline.glsl.executor.execution import constant_values

            return constant_values(self.module)[var.initializer]
        return zeros(var.type, 1)

    def _vertices_in(self, t: Type, builtins, n: int) -> Value:
        """gl_in[]: an array of gl_PerVertex blocks, stored as each member over the vertices, (n, V, ...)
        (:mod:`pipeline.glsl.executor.values`); a member not given is 0."""
        block = t.element
        out = []
        for i, member in enumerate(block.members):         # type: ignore[union-attr]
            builtin = self.module.member_decorations.get((block.id, i), {}).get("BuiltIn")  # type: ignore[union-attr]
            name = BUILTIN_NAMES.get(builtin[0][0], "") if builtin else ""
            array = Type(-1, "array", element=member, count=t.count)
            out.append(_from_user(f"built-in {name!r}", builtins[name], array, n) if name in builtins
                       else zeros(array, 1))
        return out

    def _leaf_input(self, leaf: Leaf, inputs, n: int) -> np.ndarray:
        if leaf.name not in inputs:
            raise InputError(f"{self.source.name}: input {leaf.name!r} ({leaf.type.glsl}) is not given")
        return _from_user(f"input {leaf.name!r}", inputs[leaf.name], leaf.type, n)

    def _builtin_input(self, name: str, t: Type, builtins, n: int) -> Value:
        if name in builtins:
            return _from_user(f"built-in {name!r}", builtins[name], t, n, allow_scalar=True)
        if name == "gl_VertexID":
            return np.arange(n, dtype=np.int32)
        if name in _BUILTIN_DEFAULTS:
            return np.asarray(_BUILTIN_DEFAULTS[name], dtype=t.dtype).reshape((1,) + t.shape)
        raise InputError(f"{self.source.name}: built-in {name!r} ({t.glsl}) is read by the shader but not given")

    def _uniform_value(self, name: str, t: Type, uniforms) -> Value:
        if t.kind == "struct":
            return [self._uniform_value(leaf, m, uniforms)
                    for leaf, m in zip(_member_names(name, t, self.module), t.members)]
        if t.kind == "array" and contains_struct(t):      # set element by element: "lights[2].color"
            return stack([tree_map(_sampler_leaf, self._uniform_value(f"{name}[{i}]", t.element, uniforms))
                          for i in range(t.count)])
        if t.image is not None:
            return _texture_value(f"{self.source.name}: uniform {name!r}", uniforms.get(name), t)
        if _sampler_of(t) is not None:                    # an array (of arrays) of samplers
            return _texture_array(f"{self.source.name}: uniform", name, uniforms.get(name), t)
        if name in uniforms:
            return _from_user(f"uniform {name!r}", uniforms[name], t, 1, uniform=True)
        if name in self.uniform_defaults:
            return _from_user(f"uniform {name!r}", self.uniform_defaults[name], t, 1, uniform=True)
        raise InputError(f"{self.source.name}: uniform {name!r} ({t.glsl}) is not given")


SHADER_ENGINES = ("numpy", "compiled")


def check_engine(engine: object) -> None:
    """Refuse a shader engine other than "numpy" or "compiled"."""
    if engine not in SHADER_ENGINES:
        raise InputError(f"engine must be one of {', '.join(SHADER_ENGINES)}, got {engine!r}")


def _texture_value(what: str, value: Any, t: Type) -> Any:
    """The :class:`~pipeline.textures.texture.Texture` given for a sampler uniform, checked against the sampler's kind."""
    from pipeline.textures.texture import Texture

    image = t.image
    if value is None:
        raise InputError(f"{what} ({image.glsl}) is not given: pass a pipeline.Texture as its value")  # type: ignore[union-attr]
    if not isinstance(value, Texture):
        raise InputTypeError(f"{what} is a {image.glsl} and takes a pipeline.Texture, got "  # type: ignore[union-attr]
                             f"{type(value).__name__}")
    if value.target != image.target:  # type: ignore[union-attr]
        raise InputError(f"{what} is a {image.glsl}, which samples {image.target} textures; "  # type: ignore[union-attr]
                         f"it was given a {value.target} texture ({value!r})")
    kind = {"int": "int", "uint": "uint"}.get(value.fmt.kind, "float")
    if kind != image.sampled_kind:  # type: ignore[union-attr]
        want = {"float": "a normalised or float", "int": "a signed integer", "uint": "an unsigned integer"}
        raise InputError(f"{what} is a {image.glsl}, which takes {want[image.sampled_kind]} format; "  # type: ignore[union-attr]
                         f"it was given {value.format}"
                         f"{' (use isampler/usampler for integer textures)' if kind != 'float' else ''}")
    if image.depth and value.fmt.kind != "depth":  # type: ignore[union-attr]
        raise InputError(f"{what} is a {image.glsl} (a shadow sampler): it takes a texture of a depth format "  # type: ignore[union-attr]
                         f"(depth_component16, depth_component24, depth24_stencil8, depth_component32f) "
                         f"with compare_mode='compare_ref_to_texture', got {value.format}")
    return value


def _sampler_of(t: Type) -> Type | None:
    """The sampler type of an array (of arrays) of samplers, or None."""
    while t.kind == "array":
        t = t.element  # type: ignore[assignment]
    return t if t.image is not None else None


def _sampler_leaf(value: Any) -> Any:
    """A texture as a leaf of an array of structs (an object array of one lane, stacked as other leaves are)."""
    if isinstance(value, np.ndarray) or isinstance(value, list):
        return value
    leaf = np.empty(1, object)
    leaf[0] = value
    return leaf


def _texture_array(what: str, name: str, value: Any, t: Type) -> np.ndarray:
    """The textures given for an array (of arrays) of samplers, one per element in GL's order, as an object
    leaf (1, count[, count...]): indexing it is indexing any array (:mod:`pipeline.glsl.executor.values`)."""
    shape = user_shape(t)
    sampler = _sampler_of(t)
    if value is None:
        raise InputError(f"{what} {name!r} ({t.glsl}) is not given: pass a sequence of {shape[0]} pipeline.Texture "
                         f"{'sequences ' if len(shape) > 1 else ''}(one per element, bound to units in order)")
    out = np.empty((1,) + shape, object)

    def fill(prefix: str, given: Any, index: tuple[int, ...], dims: tuple[int, ...]) -> None:
        if not dims:
            out[(0,) + index] = _texture_value(f"{what} {prefix!r}", given, sampler)  # type: ignore[arg-type]
            return
        if not isinstance(given, (list, tuple, np.ndarray)) or len(given) != dims[0]:
            count = f"{len(given)} items" if isinstance(given, (list, tuple, np.ndarray)) else type(given).__name__
            raise InputError(f"{what} {prefix!r} is {sampler.glsl}{''.join(f'[{d}]' for d in dims)} and "  # type: ignore[union-attr]
                             f"takes a sequence of {dims[0]}, got {count}")
        for k in range(dims[0]):
            fill(f"{prefix}[{k}]", given[k], index + (k,), dims[1:])

    fill(name, value, (), shape)
    return out


def _variable_name(var: Variable, stage: str = "") -> str:
    """GLSL's name of a variable: ``gl_...`` for built-ins."""
    builtin = var.decorations.get("BuiltIn")
    return builtin_variable_name(builtin[0][0], var.storage, var.name, stage) if builtin else var.name


def _value_leaves(name: str, t: Type, v: Value, module: Module) -> list[tuple[str, Type, np.ndarray]]:
    """A value's settable parts, named as :func:`pipeline.glsl.frontend.interface.uniform_leaves` names them."""
    if t.kind == "struct":
        return [leaf for member, (m, mv) in zip(_member_names(name, t, module), zip(t.members, v))
                for leaf in _value_leaves(member, m, mv, module)]
    if t.kind == "array" and contains_struct(t):
        return [leaf for i in range(t.count)
                for leaf in _value_leaves(f"{name}[{i}]", t.element, gather(v, (i,)), module)]  # type: ignore[arg-type]
    return [(name, t, v)]


def _follow(v: Value, path: tuple[tuple[str, int], ...]) -> np.ndarray:
    """The leaf of ``v`` at ``path`` (an array of structs is a struct of arrays: elements index axis 1)."""
    for step, i in path:
        v = v[i] if step == "member" else gather(v, (i,))
    return v  # type: ignore[return-value]


def _assemble(t: Type, path: tuple, given: dict[tuple, np.ndarray]) -> Value:
    """A struct (or array of structs) value from its leaves by path: the inverse of :func:`_follow`."""
    if t.kind == "struct":
        return [_assemble(m, path + (("member", i),), given) for i, m in enumerate(t.members)]
    if t.kind == "array" and contains_struct(t):
        return stack([_assemble(t.element, path + (("element", k),), given) for k in range(t.count)])  # type: ignore[arg-type]
    return given[path]


def _member_names(name: str, t: Type, module: Module) -> list[str]:
    return [f"{name}.{module.member_names.get((t.id, i), f'member{i}')}" for i in range(len(t.members))]


def _build(spirv: bytes, name: str) -> Module:
    from pipeline.glsl.frontend.module import build_module

    instructions = decode(np.frombuffer(spirv, dtype="<u4").tolist())
    for inst in instructions:        # glslang saw a temporary file: name the user's instead
        if inst.name == "OpString":
            inst.operands[0] = name
    return build_module(instructions)


def _per_invocation(inputs, builtins, n: int, k: int) -> tuple[dict, dict, int]:
    """The inputs of a geometry shader of ``layout(invocations = k)``: each primitive's row ``k`` times,
    gl_InvocationID 0 .. k-1 (its invocations side by side, as their vertices come out in that order)."""
    def rows(v: Any) -> Any:
        return np.repeat(np.asarray(v), k, axis=0) if np.ndim(v) > 0 and np.shape(v)[0] == n else v
    builtins = {name: rows(v) for name, v in builtins.items()}
    builtins["gl_InvocationID"] = np.tile(np.arange(k, dtype=np.int32), n)
    return {name: rows(v) for name, v in inputs.items()}, builtins, n * k


def _count(interface: Interface, inputs, builtins, count) -> int:
    sizes = {k: np.shape(v)[0] for k, v in inputs.items() if np.ndim(v) > 0}
    sizes.update({k: np.shape(v)[0] for k, v in builtins.items() if np.ndim(v) > 0})
    distinct = set(sizes.values())
    if len(distinct) > 1:
        raise InputError(f"inputs disagree on the number of invocations: {sizes}")
    if count is not None:
        count = integer("count", count, 0, 2**31 - 1)       # a GLsizei, as glDrawArrays takes it
        if distinct and distinct != {count}:
            raise InputError(f"count={count} but the inputs have {distinct.pop()} rows")
        return count
    if not distinct:
        raise InputError("no input array gives the number of invocations: pass count=")
    return distinct.pop()


def _from_user(what: str, value: ArrayLike, t: Type, n: int, allow_scalar: bool = False,
               uniform: bool = False) -> np.ndarray:
    """A caller's array (N, *user_shape), or one value (*user_shape) for all invocations where
    ``allow_scalar``, or exactly one for a ``uniform``, as a lane-major leaf of ``t``'s dtype.

    Integer types take whole numbers within their range only, booleans 0 and 1: GL's glUniform1i
    takes a GLint, and a silent truncation or wrap-around would draw a different picture.
    """
    from pipeline.textures.texture import Texture

    if isinstance(value, Texture):
        raise InputTypeError(f"{what} is a {t.glsl}, not a sampler: it cannot take a Texture")
    arr = np.asarray(value)
    want = user_shape(t)
    if arr.dtype.kind not in "biuf":
        raise InputError(f"{what} must be numeric, got {arr.dtype}")
    if uniform and arr.shape != want:
        expect = f"({', '.join(map(str, want))}{',' if len(want) == 1 else ''})" if want else "() (one number)"
        raise InputError(f"{what} is {t.glsl} and must have shape {expect}"
                         f"{' (m[row, col])' if t.kind == 'matrix' else ''}, got shape {np.shape(value)}")
    _check_representable(what, arr, t.dtype)
    if arr.shape == want and (allow_scalar or uniform):         # one value for all invocations
        arr = arr[None]
    elif want == () and arr.shape == (n, 1):
        arr = arr[:, 0]
    if arr.shape[1:] != want:
        if allow_scalar and n == 1:    # one value, shaped as GLSL's type
            expect = f"({', '.join(map(str, want))}{',' if len(want) == 1 else ''})" if want else "() (one number)"
        else:
            expect = f"({n}, {', '.join(map(str, want))})" if want else f"({n},)"
        raise InputError(f"{what} is {t.glsl} and must have shape {expect}"
                         f"{' (m[row, col])' if t.kind == 'matrix' else ''}, got shape {np.shape(value)}")
    if t.kind == "matrix" and want == (4, 4) and uniform:
        _warn_if_transposed(what, arr)
    if t.kind == "matrix" or (t.kind == "array" and t.element.kind == "matrix"):  # type: ignore[union-attr]
        arr = np.swapaxes(arr, -1, -2)
    return np.ascontiguousarray(arr, dtype=t.dtype)


def _check_representable(what: str, arr: np.ndarray, dtype: np.dtype) -> None:
    """Refuse values an integer or boolean type cannot hold exactly: 2.7 for an int, 2**31, -1 for a uint.
    An array of a type the leaf's holds every value of (int32 for an int: a draw's gl_VertexID) has none."""
    if dtype.kind not in "iub" or arr.size == 0 or arr.dtype.kind == "b" or np.can_cast(arr.dtype, dtype, "safe"):
        return
    if dtype.kind == "b":
        bad = (arr != 0) & (arr != 1)
        rule = "a bool takes True, False, 0 or 1"
    else:
        info = np.iinfo(dtype)
        if arr.dtype.kind == "f":
            wide = arr.astype(np.float64)
        else:                                     # uint64 is beyond int64: compare as Python integers
            wide = arr.astype(object if arr.dtype == np.uint64 else np.int64)
        with np.errstate(invalid="ignore"):
            bad = ~((wide >= info.min) & (wide <= info.max))
            if arr.dtype.kind == "f":
                bad |= ~np.isfinite(wide) | (np.floor(np.where(np.isfinite(wide), wide, 0)) != wide)
        rule = f"{'an int' if dtype.kind == 'i' else 'a uint'} takes whole numbers in [{info.min}, {info.max}]"
    bad = np.asarray(bad, dtype=bool)
    if bad.any():
        first = arr.reshape(-1)[int(np.argmax(bad.reshape(-1)))]
        raise InputError(f"{what}: {rule}, got {first.item()!r}")


class TransposedMatrixWarning(UserWarning):
    """A mat4 looks transposed: its last column is (0, 0, 0, 1) but its last row is not."""


def _warn_if_transposed(what: str, m: np.ndarray) -> None:
    """Warn about an affine matrix given column-major (translation in the last row), a common slip."""
    last_row, last_col = m[..., 3, :], m[..., :, 3]
    if np.any(last_row[..., :3] != 0) and np.all(last_col == (0, 0, 0, 1)):
        import warnings

        warnings.warn(f"{what}: its last row is {np.asarray(last_row).reshape(-1, 4)[0].tolist()} and its last "
                      "column (0, 0, 0, 1): it looks transposed (given column-major?). Matrices are given "
                      "m[row, col], as written on paper; pass m.T if it came from a column-major source",
                      TransposedMatrixWarning, stacklevel=user_stacklevel())


def _to_user(v: np.ndarray, t: Type, n: int) -> np.ndarray:
    arr = np.broadcast_to(v, (n,) + v.shape[1:])
    if t.kind == "matrix" or (t.kind == "array" and t.element.kind == "matrix"):  # type: ignore[union-attr]
        arr = np.swapaxes(arr, -1, -2)
    return np.ascontiguousarray(arr)


def compile_shader(source_or_path: str | os.PathLike[str], stage: Stage, denormals: Denormals = "flush") -> Shader:
    """Compile GLSL (text or a file path) for ``stage`` ("vertex", "geometry" or "fragment") with glslang.

    ``denormals="flush"`` makes float arithmetic flush denormals to zero as
    llvmpipe does; ``"preserve"`` keeps them, as IEEE 754 says.
    """
    check_denormals(denormals)
    source = GLSLSource.load(source_or_path)
    return Shader(source, stage, compile_to_spirv(source, stage), denormals)

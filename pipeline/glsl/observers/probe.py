"""Whole-run views of a shader: a watch's value after a GLSL line for every invocation, and how much of the
shader each invocation ran.

Both watch the executor as the undefined-behaviour checker does (a hook
called after each instruction with the lanes that ran it), so a view costs
a bounded factor over a plain run, whatever the number of invocations:

- :class:`LineProbe` evaluates a :mod:`~pipeline.glsl.observers.watch` expression
  after each instruction of one line, for the lanes running it: the last
  value is the one after the line's last execution (loops included), and
  ``reached`` says which invocations got there at all;
- :class:`Profiler` counts the instructions each invocation executed and
  which invocations ran each line (the heat map and its table).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from pipeline.glsl.frontend.interface import BUILTIN_NAMES, is_builtin_block
from pipeline.glsl.frontend.module import Module
from pipeline.glsl.observers.check import _running
from pipeline.glsl.observers.watch import Watch, WatchError, parse_watch


def code_lines(module: Module) -> dict[int, int]:
    """Line -> number of instructions, for every GLSL line of the entry file that has code."""
    counts: dict[int, int] = {}
    for fn in module.functions.values():
        for block in fn.blocks.values():
            for inst in block.body:
                if inst.line is not None:
                    counts[inst.line[1]] = counts.get(inst.line[1], 0) + 1
    return counts


def variable_names(module: Module) -> set[str]:
    """Every name a watch may use: the shader's named variables (inputs, outputs, uniforms, locals) and
    the built-ins it declares."""
    names = {n for vid, n in module.names.items() if n and (vid in module.variables or _is_local(module, vid))}
    for var in module.variables.values():
        builtin = var.decorations.get("BuiltIn")
        if builtin:
            names.add(BUILTIN_NAMES.get(builtin[0][0], var.name))
        elif is_builtin_block(var.type, module):
            for i in range(len(var.type.members)):
                b = module.member_decorations.get((var.type.id, i), {}).get("BuiltIn")
                if b and b[0][0] in BUILTIN_NAMES:
                    names.add(BUILTIN_NAMES[b[0][0]])
    return {n for n in names if not n.startswith("gl_PerVertex")}


def check_line(module: Module, line: int, source_name: str = "<shader>") -> None:
    """Refuse a GLSL line without code, naming the nearest lines with code."""
    lines = code_lines(module)
    if line not in lines:
        near = sorted(sorted(lines, key=lambda n: (abs(n - line), n))[:5])
        raise WatchError(f"{source_name}:{line} has no code; lines near it with code: {', '.join(map(str, near))}")


def check_names(module: Module, watch: Watch, source_name: str = "<shader>") -> Watch:
    """``watch``, if every name it reads is a variable of the shader; else a WatchError listing them."""
    known = variable_names(module)
    unknown = sorted(watch.names - known)
    if unknown:
        raise WatchError(f"{watch.text!r}: {source_name} has no variable {unknown[0]!r}; it has "
                         f"{', '.join(sorted(known))}")
    return watch


def _line_ends(module: Module, line: int) -> list[Any]:
    """The last instruction of ``line`` in each block that has one."""
    ends = []
    for fn in module.functions.values():
        for block in fn.blocks.values():
            last = None
            for inst in block.body:
                if inst.line is not None and inst.line[1] == line:
                    last = inst
            if last is not None:
                ends.append(last)
    return ends


def _is_local(module: Module, vid: int) -> bool:
    """A function's local variable or parameter."""
    return any(inst.result == vid for fn in module.functions.values() for inst in fn.local_vars) or \
        any(pid == vid for fn in module.functions.values() for pid, _ in fn.params)


class LineProbe:
    """The value of a watch after GLSL line ``line`` (a hook for :class:`~pipeline.glsl.executor.execution.Execution`)."""

    def __init__(self, module: Module, line: int, watch: str | Watch, source_name: str = "<shader>") -> None:
        check_line(module, line, source_name)
        self.watch = check_names(module, parse_watch(watch) if isinstance(watch, str) else watch, source_name)
        self.module, self.line = module, line
        # The watch is read after the line's last instruction in each block (the line is done there).
        self.ends = {id(last) for last in _line_ends(module, line)}
        self.values: np.ndarray | None = None       # (N, ...) the watch after the line, where reached
        self.reached: np.ndarray | None = None      # (N,) bool

    wants_locals = True

    def inspect(self, ex: Any, inst: Any, values: dict, result: Any, mask: Any) -> None:
        if id(inst) not in self.ends:
            return
        lanes = ex.lanes
        running = None if mask is None and ex.alive is None else _running(ex, mask)
        if self.reached is None:
            self.reached = np.zeros(lanes, bool)
        variables = {name: v for name in self.watch.names if (v := lookup(ex, name)) is not None}
        if len(variables) < len(self.watch.names):
            return                                   # a local not declared yet on this path
        value = np.asarray(self.watch.evaluate(variables, member))
        value = np.broadcast_to(value, (lanes,) + value.shape[1:]) if value.ndim else np.full(lanes, value)
        if self.values is None or self.values.shape[1:] != value.shape[1:]:
            self.values = np.zeros(value.shape, value.dtype)
        if running is None:                          # every lane: no masked copies
            self.values[...] = value
            self.reached[...] = True
        else:
            rows = np.flatnonzero(running)
            self.values[rows] = value[rows]
            self.reached[rows] = True


def lookup(ex: Any, name: str) -> Any:
    """Variable ``name``'s current value in a run (lanes on axis 0; structs as dicts of members)."""
    module = ex.module
    for local, cell, t in reversed(ex.named_locals):
        if local == name:
            return _python_tree(cell[0], t, module)
    for vid, cell in ex.globals.items():
        var = module.variables[vid]
        builtin = var.decorations.get("BuiltIn")
        if (builtin and BUILTIN_NAMES.get(builtin[0][0]) == name) or (not builtin and var.name == name):
            return _python_tree(cell[0], var.type, module)
        if is_builtin_block(var.type, module):
            for i, member in enumerate(var.type.members):
                b = module.member_decorations.get((var.type.id, i), {}).get("BuiltIn")
                if b and BUILTIN_NAMES.get(b[0][0]) == name:
                    return _python_tree(cell[0][i], member, module)
    return None


def _python_tree(v: Any, t: Any, module: Module) -> Any:
    """Structs as {member name: value}, matrices as (N, rows, cols) as a person reads them; leaves as arrays."""
    if t.kind == "struct":
        return {module.member_names.get((t.id, i), f"member{i}"): _python_tree(m, mt, module)
                for i, (m, mt) in enumerate(zip(v, t.members))}
    if t.kind == "matrix":
        return np.swapaxes(np.asarray(v), -1, -2)
    return v


def member(value: Any, name: str) -> Any:
    """Member ``name`` of a struct value (a dict), for watches."""
    if not isinstance(value, dict) or name not in value:
        raise WatchError(f"no member {name!r}; there are {', '.join(value) if isinstance(value, dict) else 'none'}")
    return value[name]


class Profiler:
    """Instructions executed per invocation, and which invocations ran each GLSL line (a hook)."""

    wants_locals = False

    def __init__(self) -> None:
        self.instructions: np.ndarray | None = None  # (N,) int64
        self.lines: dict[int, np.ndarray] = {}       # line -> (N,) bool: ran it

    def inspect(self, ex: Any, inst: Any, values: dict, result: Any, mask: Any) -> None:
        if self.instructions is None:
            self.instructions = np.zeros(ex.lanes, np.int64)
        running = None if mask is None and ex.alive is None else _running(ex, mask)
        if running is None:
            self.instructions += 1
        else:
            self.instructions += running
        if inst.line is not None:
            ran = self.lines.get(inst.line[1])
            if ran is None:
                ran = self.lines[inst.line[1]] = np.zeros(ex.lanes, bool)
            ran |= True if running is None else running

"""Undefined behaviour and suspicious values, found per GLSL line over every invocation of a shader run.

:meth:`pipeline.glsl.Shader.check` runs a shader with a :class:`Checker`
watching each instruction the executor runs: the operands of the invocations
that execute it are tested against each rule below, all invocations at once,
so a check costs a bounded factor over a plain run. Each rule cites the
section of the GLSL 4.60 specification that leaves the result undefined;
the last one is not undefined but rarely meant.

>>> from pipeline.glsl import compile_shader
>>> vs = compile_shader("#version 330 core\\nin int a;\\nflat out int r;\\n"
...                     "void main() {\\n    r = 100 / a;\\n    gl_Position = vec4(0.0);\\n}", "vertex")
>>> import numpy as np
>>> for finding in vs.check({"a": np.array([1, 0, 2, 0], np.int32)}):
...     print(finding)
<string>:5: integer division by zero (GLSL 4.60 5.9): 2 invocations, e.g. 1, 3: r = 100 / a;
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pipeline.glsl.frontend.grammar import Instruction

EXAMPLES = 4          # invocations kept per finding


@dataclass
class Finding:
    """One rule broken on one GLSL line: how many invocations broke it, and the first few of them."""

    rule: str
    section: str
    file: str
    line: int | None
    source: str
    count: int = 0
    examples: list[int] = field(default_factory=list)

    def __str__(self) -> str:
        where = f"{self.file}:{self.line}" if self.line is not None else self.file
        shown = ", ".join(map(str, self.examples))
        plural = "s" if self.count != 1 else ""
        return (f"{where}: {self.rule} ({self.section}): {self.count} invocation{plural}, e.g. {shown}: "
                f"{self.source.strip()}")


# name -> (section, test on the operands giving the lanes that break it)
Test = Callable[..., np.ndarray]
_INTEGER_OPERATIONS: dict[str, list[tuple[str, str, Test]]] = {
    "OpSDiv": [("integer division by zero", "5.9", lambda a, b: b == 0)],
    "OpUDiv": [("integer division by zero", "5.9", lambda a, b: b == 0)],
    "OpSMod": [("% by zero", "5.9", lambda a, b: b == 0),
               ("% with a negative operand", "5.9", lambda a, b: (a < 0) | (b < 0))],
    "OpSRem": [("% by zero", "5.9", lambda a, b: b == 0),
               ("% with a negative operand", "5.9", lambda a, b: (a < 0) | (b < 0))],
    "OpUMod": [("% by zero", "5.9", lambda a, b: b == 0)],
    **{op: [("shift by a negative amount or by 32 or more", "5.9",
             lambda a, b: (b.astype(np.int64) < 0) | (b.astype(np.int64) >= 32))]
       for op in ("OpShiftLeftLogical", "OpShiftRightLogical", "OpShiftRightArithmetic")},
}
_FUNCTIONS: dict[str, list[tuple[str, str, Test]]] = {
    "Pow": [("pow(x, y) with x < 0, or x = 0 and y <= 0", "8.2", lambda x, y: (x < 0) | ((x == 0) & (y <= 0)))],
    "Sqrt": [("sqrt of a negative number", "8.2", lambda x: x < 0)],
    "InverseSqrt": [("inversesqrt of a number <= 0", "8.2", lambda x: x <= 0)],
    "Log": [("log of a number <= 0", "8.2", lambda x: x <= 0)],
    "Log2": [("log2 of a number <= 0", "8.2", lambda x: x <= 0)],
    "Asin": [("asin of a number outside [-1, 1]", "8.1", lambda x: np.abs(x) > 1)],
    "Acos": [("acos of a number outside [-1, 1]", "8.1", lambda x: np.abs(x) > 1)],
    "Acosh": [("acosh of a number < 1", "8.1", lambda x: x < 1)],
    "Atanh": [("atanh of a number with |x| >= 1", "8.1", lambda x: np.abs(x) >= 1)],
    "Atan2": [("atan(y, x) with x = y = 0", "8.1", lambda y, x: (x == 0) & (y == 0))],
    "Normalize": [("normalize of a zero vector", "8.5", None)],
    "FClamp": [("clamp with minVal > maxVal", "8.3", lambda x, lo, hi: lo > hi)],
    "SClamp": [("clamp with minVal > maxVal", "8.3", lambda x, lo, hi: lo > hi)],
    "UClamp": [("clamp with minVal > maxVal", "8.3", lambda x, lo, hi: lo > hi)],
    "SmoothStep": [("smoothstep with edge0 >= edge1", "8.3", lambda e0, e1, x: e0 >= e1)],
}
_FLOAT_ARITHMETIC = {"OpFAdd", "OpFSub", "OpFMul", "OpFDiv", "OpFMod", "OpFRem", "OpFNegate",
                     "OpVectorTimesScalar", "OpMatrixTimesScalar", "OpVectorTimesMatrix", "OpMatrixTimesVector",
                     "OpMatrixTimesMatrix", "OpDot", "OpOuterProduct", "OpExtInst"}
NONFINITE = ("NaN or infinity from finite operands", "4.7.1")
OUT_OF_RANGE = ("index out of range", "5.7")
UNWRITTEN = ("a variable read before it is written", "4.3")
FETCH_OUTSIDE = ("texelFetch outside the texture's levels or size", "8.9.2")


class Checker:
    """Collects :class:`Finding` s while an :class:`~pipeline.glsl.executor.execution.Execution` runs."""

    def __init__(self, source_lines: list[str]) -> None:
        self.lines = source_lines
        self.findings: dict[tuple[str, str, int | None], Finding] = {}
        self.hits: dict[tuple[str, str, int | None], np.ndarray] = {}
        self.written: dict[int, np.ndarray] = {}   # id of a local variable's storage -> lanes that wrote it

    def declared(self, ex: Any, cell: list) -> None:
        """A function's local variable came into being without an initializer: no lane has written it."""
        self.written[id(cell)] = np.zeros(ex.lanes, bool)

    def inspect(self, ex: Any, inst: Instruction, values: dict[int, Any], result: Any, mask: Any) -> None:
        """Test the lanes running ``inst`` (``mask`` and alive) against the rules for its opcode."""
        op = inst.name
        flagged = np.zeros(ex.lanes, bool)       # lanes a specific rule caught here: no second, vaguer finding
        if op in _INTEGER_OPERATIONS:
            operands = [values[i] for i in inst.operands[:2]]
            for rule, section, test in _INTEGER_OPERATIONS[op]:
                flagged |= self._report(ex, inst, mask, rule, section, _lanes(test(*operands), ex.lanes))
        elif op == "OpExtInst":
            from pipeline.glsl.frontend.grammar import grammar

            name = grammar().glsl_std_450.get(inst.operands[1], "")
            operands = [values[i] for i in inst.operands[2:]]
            for rule, section, test in _FUNCTIONS.get(name, []):
                broken = (np.all(operands[0].reshape(len(operands[0]), -1) == 0, axis=1) if test is None
                          else test(*operands))
                flagged |= self._report(ex, inst, mask, rule, section, _lanes(broken, ex.lanes))
        elif op in ("OpAccessChain", "OpInBoundsAccessChain", "OpVectorExtractDynamic", "OpVectorInsertDynamic"):
            self._check_indices(ex, inst, values, mask)
        elif op in ("OpStore", "OpLoad"):
            self._check_written(ex, inst, values, mask)
        elif op == "OpImageFetch":
            self._check_fetch(ex, inst, values, mask)
        if op in _FLOAT_ARITHMETIC and isinstance(result, np.ndarray) and result.dtype.kind == "f":
            operands = [values[i] for i in inst.operands[2 if op == "OpExtInst" else 0:]
                        if isinstance(values.get(i), np.ndarray)]
            finite_in = np.ones(ex.lanes, bool)
            for a in operands:
                if a.dtype.kind == "f":
                    finite_in &= _lanes(np.isfinite(a), ex.lanes)
            self._report(ex, inst, mask, *NONFINITE, finite_in & ~flagged & ~_lanes(np.isfinite(result), ex.lanes))

    def _check_written(self, ex: Any, inst: Instruction, values: dict[int, Any], mask: Any) -> None:
        """Loads of a local variable by lanes that have not stored to it (any part of it counts as writing
        it, so that a partly written struct or vector is never a false alarm)."""
        pointer = values.get(inst.operands[0])
        written = self.written.get(id(getattr(pointer, "cell", None)))
        if written is None:
            return
        running = _running(ex, mask)
        if inst.name == "OpStore":
            written |= running
        else:
            self._report(ex, inst, mask, *UNWRITTEN, running & ~written)

    def _check_fetch(self, ex: Any, inst: Instruction, values: dict[int, Any], mask: Any) -> None:
        """texelFetch with a level outside the texture's levels or coordinates outside that level."""
        from pipeline.glsl.executor.images import fetch_arguments, textures_of
        from pipeline.textures.sampling import fetch_address

        coords, level, offset = fetch_arguments(inst, values)
        outside = np.zeros(ex.lanes, bool)
        for tex, lanes in textures_of(values[inst.operands[0]]):       # each texture for the lanes reading it
            missed = ~fetch_address(tex, coords, level, ex.lanes, offset)[0]
            outside |= missed if lanes is None else missed & np.broadcast_to(lanes, missed.shape)
        self._report(ex, inst, mask, *FETCH_OUTSIDE, outside)

    def _check_indices(self, ex: Any, inst: Instruction, values: dict[int, Any], mask: Any) -> None:
        """Dynamic indices past the end of the array or vector they index."""
        module = ex.module
        if inst.name.startswith("OpVector"):
            vector = module.value_types.get(inst.operands[0])
            index_ids = [inst.operands[-1]]
            sizes = [vector.count if vector is not None else 0]
        else:
            t = module.value_types.get(inst.operands[0])
            t = t.element if t is not None and t.kind == "pointer" else t
            index_ids, sizes = [], []
            for i in inst.operands[1:]:
                if t is None:
                    break
                if t.kind == "struct":
                    t = t.members[int(np.asarray(values[i]).reshape(-1)[0])]
                    continue
                index_ids.append(i)
                sizes.append(t.count if t.kind in ("array", "vector", "matrix") else 0)
                t = t.element
        for i, size in zip(index_ids, sizes):
            if i in ex.constants or size == 0:
                continue                 # a constant index is checked by the compiler
            index = np.asarray(values[i]).astype(np.int64)
            self._report(ex, inst, mask, *OUT_OF_RANGE, _lanes((index < 0) | (index >= size), ex.lanes))

    def _report(self, ex: Any, inst: Instruction, mask: Any, rule: str, section: str, broken: np.ndarray) -> np.ndarray:
        """Count the running lanes in ``broken`` against ``rule`` at ``inst``'s line; return them."""
        broken = broken & _running(ex, mask)
        if not broken.any():
            return broken
        file, line = inst.line if inst.line else ("<shader>", None)
        key = (rule, file, line)
        if key not in self.findings:
            text = self.lines[line - 1] if line is not None and 0 < line <= len(self.lines) else ""
            self.findings[key] = Finding(rule, f"GLSL 4.60 {section}", file, line, text)
            self.hits[key] = np.zeros(ex.lanes, bool)
        self.hits[key] |= broken          # an invocation counts once, however often it runs the line
        return broken

    def results(self) -> list[Finding]:
        """The findings, by line then rule, each counting the invocations that broke it."""
        for key, finding in self.findings.items():
            lanes = np.flatnonzero(self.hits[key])
            finding.count, finding.examples = len(lanes), lanes[:EXAMPLES].tolist()
        return sorted(self.findings.values(), key=lambda f: (f.file, f.line or 0, f.rule))


def _running(ex: Any, mask: Any) -> np.ndarray:
    """The lanes running the current instruction: in the block's mask and not discarded."""
    running = np.ones(ex.lanes, bool) if mask is None else np.broadcast_to(mask, (ex.lanes,)).copy()
    if ex.alive is not None:
        running &= np.broadcast_to(ex.alive, (ex.lanes,))
    return running


def _lanes(broken: np.ndarray, lanes: int) -> np.ndarray:
    """A per-component test reduced to one bool per invocation, broadcast over the lanes."""
    broken = np.asarray(broken, bool)
    if broken.ndim > 1:
        broken = broken.reshape(broken.shape[0], -1).any(axis=1)
    return np.broadcast_to(broken, (lanes,))

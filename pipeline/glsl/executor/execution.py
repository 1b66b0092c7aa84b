"""Runs a SPIR-V module over N invocations at once.

Every SSA value is an array with the invocations on axis 0 (see
``values.py``). Control flow is executed block by block in reverse
post-order with an execution mask per block: each branch sends the lanes
that take it along its edge, a block runs for the union of the lanes that
arrive, and OpPhi picks each lane's value by the edge it came along. Loops
repeat their body while any lane takes the back edge; a value redefined in
a later iteration keeps its old content for lanes that are no longer in the
loop. Lanes that return leave their function; lanes that discard (OpKill)
leave the invocation. So divergent ifs, loops with per-lane trip counts,
early returns and discard are all exact.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pipeline.glsl.executor import arith, derivatives, expressions, geometry, images, std450, transcendental
from pipeline.glsl.executor.values import (
    Mask,
    Value,
    broadcast_lanes,
    gather,
    scatter,
    stack,
    to_python,
    tree_map,
    where,
    zeros,
)
from pipeline.glsl.executor.watchdog import DEFAULT, Budget, ShaderTimeout
from pipeline.glsl.frontend.grammar import Instruction, grammar
from pipeline.glsl.frontend.interface import BUILTIN_NAMES
from pipeline.glsl.frontend.module import Function, Module, Type, UnsupportedInstruction
from pipeline.simd.float32 import fma


@dataclass
class Pointer:
    """Where a value lives: ``cell[key]`` of a storage list, then struct members, then indices."""

    cell: list
    key: int
    members: tuple[int, ...]
    indices: tuple[Any, ...]
    type: Type


def _m_and(a: Mask, b: Mask) -> Mask:
    if a is None:
        return b
    if b is None:
        return a
    return a & b


def _m_or(a: Mask, b: Mask) -> Mask:
    if a is None or b is None:
        return None
    return a | b


def where_line(inst: Instruction) -> str:
    """``file:line`` of an instruction's GLSL source, for messages."""
    return f"{inst.line[0]}:{inst.line[1]}" if inst.line else "<unknown line>"


def _short_value(v: Any, t: Type) -> str:
    """A constant as GLSL writes it: 1.0, vec3(0.5, 0.5, 0.5)."""
    def one(x: Any) -> str:
        return f"{x:.6g}" + (".0" if isinstance(x, float) and float(x).is_integer() and abs(x) < 1e16 else "") \
            if isinstance(x, float) else str(x).lower() if isinstance(x, bool) else str(x)
    return f"{t.glsl}({', '.join(one(x) for x in v)})" if isinstance(v, list) else one(v)


@dataclass
class Tracer:
    """Records, for one invocation, each GLSL line executed, the values it computed and the named variables after it.

    ``events`` holds (file, line, named variables, [(expression, value), ...], call stack);
    ``texts`` the GLSL-like text of every value so far, by SPIR-V id.
    """

    events: list[tuple[str, int, dict[str, Any], list[tuple[str, Any]], tuple[str, ...]]] = field(default_factory=list)
    last: tuple[str, int] | None = None
    stack: tuple[str, ...] = ()          # the GLSL call stack of the line ``last``
    texts: dict[int, str] = field(default_factory=dict)
    computed: list[tuple[str, Any]] = field(default_factory=list)
    listed: dict[int, tuple[str, Type] | None] = field(default_factory=dict)   # by result id: (text, type) of a
                                         # value the trace lists, None for one it does not (Execution._note)


class Execution:
    """One run of a module's entry point over ``lanes`` invocations."""

    def __init__(self, module: Module, lanes: int, globals_: dict[int, list], tracer: Tracer | None = None,
                 budget: Budget | None = None, quads: bool = False):
        self.module = module
        self.quads = quads               # lanes are 2x2 quads, four rows each (pipeline.gl.stages.quads)
        self.vectors: np.ndarray | None = None   # each lane's llvmpipe SIMD vector (see Shader.run)
        self.traced_lane = 0             # the lane a Tracer follows (another one of its quad's, in quads)
        self.stack: list[str] = []       # the GLSL functions being run, outermost first
        self.checker: Any = None         # a hook after each instruction (pipeline.glsl.observers.check, .probe), set by callers
        self.budget = budget or Budget(DEFAULT)
        self.lanes = lanes
        self.globals = globals_          # variable id -> [value] (a one-cell storage list)
        self.alive: Mask = None          # lanes not discarded
        self.emissions: geometry.Emissions | None = None   # a geometry shader's emitted vertices so far
        self.tracer = tracer
        self.constants = dict(constant_values(module))
        for vid, cell in globals_.items():      # module-scope variables are pointers to their storage
            self.constants[vid] = Pointer(cell, 0, (), (), module.variables[vid].type)
        self.named_locals: list[tuple[str, list, Type]] = []
        self._globals_shown: list[tuple[str, list, int | None, Type]] | None = None   # what snapshot() shows

    def vector_ids(self) -> np.ndarray:
        """Each lane's SIMD vector as llvmpipe would run it: given, or each quad, or 8 lanes in turn."""
        if self.vectors is not None:
            return self.vectors
        return np.arange(self.lanes) >> (2 if self.quads else 3)

    # --- masks -----------------------------------------------------------
    def _normal(self, mask: Mask) -> Mask | bool:
        """None for all lanes, False for none, else the bool array."""
        if mask is None:
            return None
        if mask.shape[0] != self.lanes:
            mask = np.broadcast_to(mask, (self.lanes,))
        if mask.all():
            return None
        if not mask.any():
            return False
        return mask

    def _branch_mask(self, mask: Mask, cond: np.ndarray) -> Mask | bool:
        if cond.shape[0] == 1 and self.lanes != 1:
            return mask if bool(cond[0]) else False
        return self._normal(_m_and(mask, cond))

    # --- functions -------------------------------------------------------
    def call(self, fn: Function, args: list[Any], mask: Mask) -> Value | None:
        values: dict[int, Any] = dict(self.constants)
        named = self.tracer is not None or getattr(self.checker, "wants_locals", False)
        if self.tracer is not None and self.tracer.last is not None:
            self._flush_trace()                  # the caller's line so far, before the callee's names exist
        outer = len(self.named_locals)           # the callee's names are live until it returns
        for (pid, _), arg in zip(fn.params, args):
            values[pid] = arg
            name = self.module.names.get(pid)
            # glslang passes each argument through a temporary of its own: the parameter is that variable.
            if named and name and isinstance(arg, Pointer) and not arg.members and not arg.indices:
                self.named_locals.append((name, arg.cell, arg.type))
        for var in fn.local_vars:
            t = self.module.types[var.result_type].element
            init = zeros(t, 1) if len(var.operands) < 2 else values[var.operands[1]]
            cell = [init]
            values[var.result] = Pointer(cell, 0, (), (), t)  # type: ignore[arg-type]
            if len(var.operands) < 2 and hasattr(self.checker, "declared"):
                self.checker.declared(self, cell)
            name = self.module.names.get(var.result)
            if name and named:
                self.named_locals.append((name, cell, t))  # type: ignore[arg-type]
        frame = _Frame(fn, values, {fn.order[0]: {None: mask}})
        self.stack.append(fn.name.split("(")[0])
        try:
            self._run_region(frame, fn.order, loop=None)
        finally:
            if self.tracer is not None and self.tracer.last is not None:
                self._flush_trace()              # the function's last line, with its variables still live
            self.stack.pop()
            del self.named_locals[outer:]
        return frame.returned

    def _run_region(self, frame: _Frame, labels: list[int], loop: int | None) -> None:
        done: set[int] = set()
        for label in labels:
            if label in done:
                continue
            if label != loop and label in frame.fn.loop_body:
                self._run_loop(frame, label)
                done.update(frame.fn.loop_body[label])
                continue
            self._run_block(frame, label, loop)

    def _run_loop(self, frame: _Frame, header: int) -> None:
        body = frame.fn.loop_body[header]
        while True:
            frame.back_edges[header] = {}
            self._run_region(frame, body, loop=header)
            back = frame.back_edges.pop(header)
            if not back:
                return
            reason = self.budget.spent()
            if reason is not None:
                raise self._timeout(frame.fn.blocks[header].merge, back, reason)
            for label in body:
                frame.incoming.pop(label, None)
            frame.incoming[header] = back

    def _timeout(self, merge: Instruction | None, back: dict[int, Mask], reason: str) -> ShaderTimeout:
        """The error for a loop (its OpLoopMerge) that ran out of budget, naming a lane still in it."""
        looping = np.zeros(self.lanes, dtype=bool)
        for mask in back.values():
            looping |= True if mask is None else np.broadcast_to(mask, (self.lanes,))
        file, line = merge.line if merge is not None and merge.line else ("<shader>", None)
        return ShaderTimeout(file, line, int(np.argmax(looping)), reason)

    def _run_block(self, frame: _Frame, label: int, loop: int | None) -> None:
        edges = frame.incoming.get(label)
        if not edges:
            return
        mask: Mask = None
        first = True
        for m in edges.values():
            mask = m if first else _m_or(mask, m)
            first = False
        mask = self._normal(_m_and(mask, self.alive))
        if mask is False:
            return
        block = frame.fn.blocks[label]
        values = frame.values
        phis = [inst for inst in block.body if inst.name == "OpPhi"]
        if phis:
            results = [(inst.result, self._phi(inst, edges, values)) for inst in phis]
            for rid, v in results:
                self._define(values, rid, v, mask)
        # A trace follows one lane: the blocks it does not run (others of its quad do) are not its lines.
        traced = self.tracer is not None and (mask is None or bool(np.broadcast_to(mask, (self.lanes,))[self.traced_lane]))
        for inst in block.body:
            if inst.name == "OpPhi":
                continue
            if traced:
                self._trace(inst)
            result = self._execute(inst, values, mask)
            if self.checker is not None:
                self.checker.inspect(self, inst, values, result, mask)
            if inst.result is not None and result is not None:
                self._define(values, inst.result, result, mask)
                if traced:
                    self._note(inst, values[inst.result])
            if inst.name == "OpFunctionCall" and self.alive is not None:
                mask = self._normal(_m_and(mask, self.alive))
                if mask is False:
                    return
        self._terminate(frame, block.terminator, label, mask, loop)

    def _phi(self, inst: Instruction, edges: dict[Any, Mask], values: dict[int, Any]) -> Value:
        result = None
        for value_id, parent in inst.operands:
            if parent not in edges:
                continue
            v = values[value_id]
            m = edges[parent]
            result = v if result is None or m is None else where(m, v, result)
        return result

    def _define(self, values: dict[int, Any], rid: int, v: Any, mask: Mask) -> None:
        if mask is None or rid not in values or not isinstance(v, (np.ndarray, list)):   # pointers, textures
            values[rid] = v
        else:
            values[rid] = where(mask, v, values[rid])

    def _terminate(self, frame: _Frame, term: Instruction, label: int, mask: Mask, loop: int | None) -> None:
        op = term.name
        values = frame.values
        targets: list[tuple[int, Mask | bool]] = []
        if op == "OpBranch":
            targets = [(term.operands[0], mask)]
        elif op == "OpBranchConditional":
            cond = values[term.operands[0]]
            targets = [(term.operands[1], self._branch_mask(mask, cond)),
                       (term.operands[2], self._branch_mask(mask, ~cond))]
        elif op == "OpSwitch":
            selector = values[term.operands[0]]
            taken = np.zeros(selector.shape[0], dtype=bool)
            for literal, target in term.operands[2:]:
                hit = selector == selector.dtype.type(literal)
                taken |= hit
                targets.append((target, self._branch_mask(mask, hit)))
            targets.append((term.operands[1], self._branch_mask(mask, ~taken)))
        elif op == "OpReturnValue":
            v = values[term.operands[0]]
            frame.returned = v if frame.returned is None or mask is None else where(mask, v, frame.returned)
        elif op in ("OpKill", "OpTerminateInvocation"):
            dead = np.ones(self.lanes, dtype=bool) if mask is None else mask
            self.alive = self._normal(~dead if self.alive is None else self.alive & ~dead)
            if self.alive is False:
                self.alive = np.zeros(self.lanes, dtype=bool)
        for target, m in targets:
            if m is False:
                continue
            if target == loop:
                store = frame.back_edges[loop]
            else:
                store = frame.incoming.setdefault(target, {})
            store[label] = m if label not in store else _m_or(store[label], m)  # type: ignore[arg-type]

    # --- instructions ----------------------------------------------------
    def _execute(self, inst: Instruction, values: dict[int, Any], mask: Mask) -> Any:
        op = inst.name
        ops = inst.operands
        rtype = self.module.types.get(inst.result_type) if inst.result_type is not None else None
        try:
            if op in arith.BINARY:
                a, b = values[ops[0]], values[ops[1]]
                if op in arith.SIGNED_OPERANDS:
                    a, b = a.view(np.int32) if a.dtype == np.uint32 else a, b.view(np.int32) if b.dtype == np.uint32 else b
                elif op in arith.UNSIGNED_OPERANDS:
                    a, b = a.view(np.uint32) if a.dtype == np.int32 else a, b.view(np.uint32) if b.dtype == np.int32 else b
                elif a.dtype != b.dtype and a.dtype.kind in "iu":
                    b = b.view(a.dtype)
                r = arith.BINARY[op](a, b)
                return _as(r, rtype)
            if op in arith.UNARY:
                return _as(arith.UNARY[op](values[ops[0]]), rtype)
            if op in arith.TERNARY:
                return _as(arith.TERNARY[op](*(values[i] for i in ops)), rtype)
            if op in arith.QUATERNARY:
                return _as(arith.QUATERNARY[op](*(values[i] for i in ops)), rtype)
            if op in arith.CONVERT:
                return arith.CONVERT[op](values[ops[0]], rtype.dtype)  # type: ignore[union-attr]
            handler = _HANDLERS.get(op)
            if handler is None:
                raise UnsupportedInstruction(f"{where_line(inst)}: SPIR-V instruction {op} is not supported")
            return handler(self, inst, values, mask, rtype)
        except UnsupportedInstruction:
            raise
        except (KeyError, IndexError, ValueError, TypeError) as exc:
            raise UnsupportedInstruction(
                f"{where_line(inst)}: executing {op} failed: {type(exc).__name__}: {exc}") from exc

    def _flush_trace(self) -> None:
        """Record the line being traced, with the variables as they are now."""
        tracer = self.tracer
        tracer.events.append((*tracer.last, self.snapshot(), tracer.computed, tracer.stack))  # type: ignore[union-attr,arg-type]
        tracer.last = None  # type: ignore[union-attr]

    def _trace(self, inst: Instruction) -> None:
        tracer = self.tracer
        if inst.line is None or inst.line == tracer.last:  # type: ignore[union-attr]
            return
        if tracer.last is not None:  # type: ignore[union-attr]
            self._flush_trace()
        tracer.last = inst.line  # type: ignore[union-attr]
        tracer.stack = tuple(self.stack)  # type: ignore[union-attr]
        tracer.computed = []  # type: ignore[union-attr]

    def _note(self, inst: Instruction, value: Any) -> None:
        """Record the GLSL-like text of a result and, unless it only moves a value, the value itself."""
        tracer = self.tracer
        listed = tracer.listed.get(inst.result, False)  # type: ignore[union-attr]
        if listed is False:                          # the first time: its text and whether its value is listed
            listed = self._describe(inst)
            tracer.listed[inst.result] = listed  # type: ignore[union-attr]
        if listed is not None:
            text, t = listed
            tracer.computed.append((text, to_python(self._traced(value), t, self._member)))  # type: ignore[union-attr]

    def _describe(self, inst: Instruction) -> tuple[str, Type] | None:
        """The text of ``inst``'s result, kept in the tracer's texts, and its type where a trace lists its value.

        An instruction's text is made of its operands' (names, constants and the texts of the instructions
        that dominate it), so it is the same every time the instruction runs: made once per trace."""
        text = expressions.describe(inst, self._text, self.module, grammar().glsl_std_450)
        if text is None:
            return None
        self.tracer.texts[inst.result] = text  # type: ignore[union-attr]
        t = self.module.value_types.get(inst.result)
        if inst.name in expressions.QUIET or t is None or t.kind in ("pointer", "struct", "void", "image", "sampled_image"):
            return None
        return text, t

    def _member(self, struct: Type, i: int) -> str:
        """A struct member's name for a trace (``member<i>`` where the module names none)."""
        return self.module.member_names.get((struct.id, i), f"member{i}")

    def _text(self, value_id: int) -> str:
        """An operand's text: an expression seen before, a variable's name, or a constant's value."""
        known = self.tracer.texts.get(value_id)  # type: ignore[union-attr]
        if known is not None:
            return known
        if value_id in self.module.variables:
            var = self.module.variables[value_id]
            return var.name or ("gl_PerVertex" if var.type.kind == "struct" else f"%{value_id}")
        name = self.module.names.get(value_id)
        if name:
            return name
        t = self.module.value_types.get(value_id)
        if value_id in self.constants and t is not None and t.kind in ("bool", "int", "float", "vector"):
            v = to_python(self.constants[value_id], t, lambda st, i: "")
            return _short_value(v, t)
        return f"%{value_id}"

    def _traced(self, v: Value) -> Value:
        """The traced invocation's lane of ``v`` (lane ``traced_lane``; values the same for all lanes as they are)."""
        lane = self.traced_lane
        return v if lane == 0 else tree_map(lambda leaf: leaf[lane:lane + 1] if leaf.shape[0] > 1 else leaf, v)

    def snapshot(self) -> dict[str, Any]:
        """The named local and output variables of the traced invocation, as Python values."""
        out = {name: to_python(self._traced(cell[0]), t, self._member) for name, cell, t in self.named_locals}
        for name, cell, member, t in self._shown_globals():
            value = cell[0] if member is None else cell[0][member]
            out[name] = to_python(self._traced(value), t, self._member)
        return out

    def _shown_globals(self) -> list[tuple[str, list, int | None, Type]]:
        """(name, storage cell, member or None, type) of the output and private variables a snapshot shows,
        gl_PerVertex's gl_Position and gl_PointSize by their GLSL names: found once per run."""
        if self._globals_shown is not None:
            return self._globals_shown
        shown: list[tuple[str, list, int | None, Type]] = []
        for vid, cell in self.globals.items():
            var = self.module.variables[vid]
            if var.storage not in ("Output", "Private"):
                continue
            if var.type.kind == "struct" and not var.name:      # gl_PerVertex: its members by GLSL name
                for i, member_type in enumerate(var.type.members):
                    builtin = self.module.member_decorations.get((var.type.id, i), {}).get("BuiltIn")
                    if builtin and builtin[0][0] in ("Position", "PointSize"):
                        shown.append((BUILTIN_NAMES[builtin[0][0]], cell, i, member_type))
            elif var.name:
                shown.append((var.name, cell, None, var.type))
        self._globals_shown = shown
        return shown


@dataclass
class _Frame:
    fn: Function
    values: dict[int, Any]
    incoming: dict[int, dict[Any, Mask]]
    back_edges: dict[int, dict[int, Mask]] = field(default_factory=dict)
    returned: Value | None = None


def _as(r: Any, rtype: Type | None) -> np.ndarray:
    r = np.asarray(r)
    if rtype is not None and r.dtype != rtype.dtype:
        r = r.astype(rtype.dtype)
    return r


# --- constants -----------------------------------------------------------

def constant_values(module: Module) -> dict[int, Any]:
    """Every constant of the module as a one-lane value, computed once per module."""
    cached = getattr(module, "_constant_values", None)
    if cached is not None:
        return cached
    out: dict[int, Any] = {}
    for cid, inst in module.constant_ops.items():
        t = module.types[inst.result_type]
        op = inst.name
        if op in ("OpConstant", "OpSpecConstant"):
            out[cid] = np.array(inst.operands[0][:1], dtype=np.uint32).view(t.dtype)
        elif op in ("OpConstantTrue", "OpSpecConstantTrue"):
            out[cid] = np.array([True])
        elif op in ("OpConstantFalse", "OpSpecConstantFalse"):
            out[cid] = np.array([False])
        elif op in ("OpConstantComposite", "OpSpecConstantComposite"):
            out[cid] = construct(t, [out[i] for i in inst.operands])
        elif op in ("OpConstantNull", "OpUndef"):
            out[cid] = zeros(t, 1)
        else:
            raise UnsupportedInstruction(f"constant instruction {op} is not supported")
    module._constant_values = out  # type: ignore[attr-defined]
    return out


def constant_operands(module: Module, ids: list[int]) -> list[np.ndarray | None]:
    """Each operand's components (its one lane, flattened) where it is a constant scalar or vector, else None."""
    values = constant_values(module)
    return [value.reshape(-1) if isinstance(value := values.get(i), np.ndarray) else None for i in ids]


def construct(t: Type, parts: list[Any]) -> Value:
    """OpCompositeConstruct: a vector from scalars and vectors, a matrix from columns, an array, a struct."""
    if t.kind == "struct":
        return list(parts)
    if t.kind == "vector":
        arrays = broadcast_lanes(*[p if p.ndim == 2 else p[:, None] for p in parts])
        return np.concatenate(arrays, axis=1).astype(t.dtype, copy=False)
    if t.kind in ("matrix", "array"):
        return stack(parts)
    raise UnsupportedInstruction(f"cannot construct a {t.kind}")


def _member_path(t: Type, indices: list[Any]) -> tuple[tuple[int, ...], tuple[Any, ...], Type]:
    """Split composite indices into struct member steps and array/vector steps (see values.py)."""
    members, rest = [], []
    for index in indices:
        if t.kind == "struct":
            members.append(int(index))
            t = t.members[int(index)]
        else:
            rest.append(index)
            t = t.element  # type: ignore[assignment]
    return tuple(members), tuple(rest), t


def _subtree(v: Value, members: tuple[int, ...]) -> Value:
    for m in members:
        v = v[m]  # type: ignore[index]
    return v


def _index_value(x: np.ndarray) -> int | np.ndarray:
    """An index operand as a Python int when it is the same for all lanes."""
    if x.shape[0] == 1:
        return int(x[0])
    return x.astype(np.intp)


# --- instruction handlers ------------------------------------------------

def _load(ex: Execution, inst, values, mask, rtype):
    p: Pointer = values[inst.operands[0]]
    return gather(_subtree(p.cell[p.key], p.members), p.indices)


def store_through(ex: Execution, p: Pointer, value: Value, mask: Mask) -> None:
    """Write ``value`` where ``p`` points, for the lanes in ``mask``."""
    def rebuild(node: Value, path: tuple[int, ...]) -> Value:
        if path:
            copy = list(node)  # type: ignore[arg-type]
            copy[path[0]] = rebuild(node[path[0]], path[1:])  # type: ignore[index]
            return copy
        return _store_tree(node, value, p.indices, mask, ex.lanes)
    p.cell[p.key] = rebuild(p.cell[p.key], p.members)


def _store_tree(node: Value, value: Value, indices, mask: Mask, lanes: int) -> Value:
    if isinstance(node, list):
        return [_store_tree(n, v, indices, mask, lanes) for n, v in zip(node, value)]  # type: ignore[arg-type]
    return scatter(node, indices, value, mask, lanes)  # type: ignore[arg-type]


def _store(ex: Execution, inst, values, mask, rtype):
    store_through(ex, values[inst.operands[0]], values[inst.operands[1]], _m_and(mask, ex.alive))


def _access_chain(ex: Execution, inst, values, mask, rtype):
    base: Pointer = values[inst.operands[0]]
    idx = [_index_value(values[i]) for i in inst.operands[1:]]
    # Continue from the base pointer's type: members first, indices after (struct of arrays).
    members, rest, t = _member_path(base.type, idx)
    return Pointer(base.cell, base.key, base.members + members, base.indices + rest, t)


def _composite_construct(ex, inst, values, mask, rtype):
    return construct(rtype, [values[i] for i in inst.operands])


def _composite_extract(ex, inst, values, mask, rtype):
    composite = inst.operands[0]
    return _extract(values[composite], ex.module.value_types[composite], inst.operands[1:])


def _extract(v: Value, t: Type, path: list[int]) -> Value:
    """Literal-index extraction: struct members by position, everything else on axis 1."""
    for k in path:
        if t.kind == "struct":
            v, t = v[k], t.members[k]  # type: ignore[index]
        else:
            v, t = gather(v, (k,)), t.element  # type: ignore[assignment]
    return v


def _composite_insert(ex, inst, values, mask, rtype):
    obj, composite = values[inst.operands[0]], values[inst.operands[1]]
    members, rest, _ = _member_path(rtype, inst.operands[2:])
    cell = [composite]
    store_through(ex, Pointer(cell, 0, members, rest, rtype), obj, None)
    return cell[0]


def _vector_shuffle(ex, inst, values, mask, rtype):
    a, b = broadcast_lanes(values[inst.operands[0]], values[inst.operands[1]])
    both = np.concatenate([a, b], axis=1)
    picks = [0 if c == 0xFFFFFFFF else c for c in inst.operands[2:]]
    return both[:, picks]


def _vector_extract_dynamic(ex, inst, values, mask, rtype):
    return gather(values[inst.operands[0]], (_index_value(values[inst.operands[1]]),))


def _vector_insert_dynamic(ex, inst, values, mask, rtype):
    vec, comp, index = (values[i] for i in inst.operands)
    return scatter(vec, (_index_value(index),), comp, None, ex.lanes)


def _select(ex, inst, values, mask, rtype):
    cond, a, b = (values[i] for i in inst.operands)
    if cond.ndim > 1:                      # component-wise choice between two vectors
        return np.where(cond, a, b)
    if cond.shape[0] == 1:                 # the same choice for every lane
        return a if bool(cond[0]) else b
    return where(cond, a, b)


def _matrix_times_vector(m: np.ndarray, v: np.ndarray) -> np.ndarray:
    """(L, C, R) x (L, C) -> (L, R): the columns weighted by the vector's components, summed in order."""
    if m.shape[0] == 1 and v.shape[0] > 1:
        # A uniform matrix: one output component at a time, so NumPy's loops run
        # along the lanes (the same products and sums, in the same order).
        out = np.empty((v.shape[0], m.shape[2]), np.result_type(m, v))
        for r in range(m.shape[2]):
            row = m[0, 0, r] * v[:, 0]
            for c in range(1, m.shape[1]):
                row = row + m[0, c, r] * v[:, c]
            out[:, r] = row
        return out
    acc = m[:, 0] * v[:, 0:1]
    for c in range(1, m.shape[1]):
        acc = acc + m[:, c] * v[:, c:c + 1]
    return acc


def _op_vector_times_scalar(ex, inst, values, mask, rtype):
    v, s = values[inst.operands[0]], values[inst.operands[1]]
    return v * s[:, None]


def _op_matrix_times_scalar(ex, inst, values, mask, rtype):
    m, s = values[inst.operands[0]], values[inst.operands[1]]
    return m * s[:, None, None]


def _op_matrix_times_vector(ex, inst, values, mask, rtype):
    return _matrix_times_vector(values[inst.operands[0]], values[inst.operands[1]])


def _op_vector_times_matrix(ex, inst, values, mask, rtype):
    v, m = values[inst.operands[0]], values[inst.operands[1]]
    return np.stack([std450.dot(*broadcast_lanes(v, m[:, c])) for c in range(m.shape[1])], axis=1)


def _op_matrix_times_matrix(ex, inst, values, mask, rtype):
    a, b = values[inst.operands[0]], values[inst.operands[1]]
    return np.stack([_matrix_times_vector(a, b[:, j]) for j in range(b.shape[1])], axis=1)


def _op_outer_product(ex, inst, values, mask, rtype):
    a, b = values[inst.operands[0]], values[inst.operands[1]]
    return b[:, :, None] * a[:, None, :]      # column j = a * b[j]


def _op_dot(ex, inst, values, mask, rtype):
    return std450.dot(*broadcast_lanes(values[inst.operands[0]], values[inst.operands[1]]))


def _op_transpose(ex, inst, values, mask, rtype):
    return np.swapaxes(values[inst.operands[0]], 1, 2)


def _op_any(ex, inst, values, mask, rtype):
    return values[inst.operands[0]].any(axis=1)


def _wide_result(rtype: Type, low: np.ndarray, high: np.ndarray) -> list:
    """A {low word, high word} struct result, each word in the member's integer type."""
    return [low.astype(rtype.members[0].dtype), high.astype(rtype.members[1].dtype)]


def _op_iadd_carry(ex, inst, values, mask, rtype):
    """uaddCarry: the 32-bit sum and 1 where it wrapped."""
    a, b = (v.astype(np.uint64) for v in broadcast_lanes(values[inst.operands[0]], values[inst.operands[1]]))
    total = a + b
    return _wide_result(rtype, total & 0xFFFFFFFF, total >> 32)


def _op_isub_borrow(ex, inst, values, mask, rtype):
    """usubBorrow: the 32-bit difference and 1 where a < b."""
    a, b = (v.astype(np.uint64) for v in broadcast_lanes(values[inst.operands[0]], values[inst.operands[1]]))
    return _wide_result(rtype, (a - b) & 0xFFFFFFFF, (a < b).astype(np.uint64))


def _op_mul_extended(ex, inst, values, mask, rtype):
    """umulExtended / imulExtended: the 64-bit product's low and high words (exact in int64/uint64 arithmetic)."""
    a, b = broadcast_lanes(values[inst.operands[0]], values[inst.operands[1]])
    signed = inst.name == "OpSMulExtended"
    wide = np.int64 if signed else np.uint64
    product = a.astype(wide) * b.astype(wide)
    bits = product.view(np.uint64)
    return _wide_result(rtype, (bits & 0xFFFFFFFF).view(np.int64) if signed else bits & 0xFFFFFFFF,
                        (product >> 32) if signed else bits >> 32)


def _op_all(ex, inst, values, mask, rtype):
    return values[inst.operands[0]].all(axis=1)


def _op_ext_inst(ex, inst, values, mask, rtype):
    set_name = ex.module.ext_sets[inst.operands[0]]
    if set_name != "GLSL.std.450":
        raise UnsupportedInstruction(f"{where_line(inst)}: extended instruction set {set_name} is not supported")
    name = grammar().glsl_std_450.get(inst.operands[1], str(inst.operands[1]))
    args = [values[i] for i in inst.operands[2:]]
    if name == "Fma" and "NoContraction" in ex.module.decorations.get(inst.result, {}):
        return _as(fma(*broadcast_lanes(*args)), rtype)     # precise: one operation, one rounding (GLSL 4.60, 8.3)
    if name == "Pow":                                   # NIR's rewrites of a constant operand first
        rewrites = transcendental.pow_rewrites(*constant_operands(ex.module, inst.operands[2:4]), max(rtype.count, 1))
        return _as(transcendental.rewritten_power(*broadcast_lanes(*args), rewrites), rtype)
    if name in std450.FUNCTIONS:
        arrays = broadcast_lanes(*args)
        return _as(std450.FUNCTIONS[name](*arrays), rtype)
    if name in std450.WITH_OUTPUT:
        result, written = std450.WITH_OUTPUT[name](args[0])
        store_through(ex, args[1], written, _m_and(mask, ex.alive))
        return _as(result, rtype)
    if name in std450.STRUCT_RESULT:
        return list(std450.STRUCT_RESULT[name](args[0]))
    raise UnsupportedInstruction(f"{where_line(inst)}: GLSL.std.450 {name} is not supported")


def _op_function_call(ex, inst, values, mask, rtype):
    fn = ex.module.functions[inst.operands[0]]
    return ex.call(fn, [values[i] for i in inst.operands[1:]], _m_and(mask, ex.alive))


def _op_undef(ex, inst, values, mask, rtype):
    return zeros(rtype, 1)


_HANDLERS: dict[str, Any] = {
    "OpLoad": _load,
    "OpStore": _store,
    "OpAccessChain": _access_chain,
    "OpInBoundsAccessChain": _access_chain,
    "OpCompositeConstruct": _composite_construct,
    "OpCompositeExtract": _composite_extract,
    "OpCompositeInsert": _composite_insert,
    "OpVectorShuffle": _vector_shuffle,
    "OpVectorExtractDynamic": _vector_extract_dynamic,
    "OpVectorInsertDynamic": _vector_insert_dynamic,
    "OpSelect": _select,
    "OpVectorTimesScalar": _op_vector_times_scalar,
    "OpMatrixTimesScalar": _op_matrix_times_scalar,
    "OpMatrixTimesVector": _op_matrix_times_vector,
    "OpVectorTimesMatrix": _op_vector_times_matrix,
    "OpMatrixTimesMatrix": _op_matrix_times_matrix,
    "OpOuterProduct": _op_outer_product,
    "OpDot": _op_dot,
    "OpTranspose": _op_transpose,
    "OpAny": _op_any,
    "OpAll": _op_all,
    "OpIAddCarry": _op_iadd_carry, "OpISubBorrow": _op_isub_borrow,
    "OpUMulExtended": _op_mul_extended, "OpSMulExtended": _op_mul_extended,
    "OpExtInst": _op_ext_inst,
    "OpFunctionCall": _op_function_call,
    "OpUndef": _op_undef,
}
_HANDLERS.update(derivatives.HANDLERS)
_HANDLERS.update(images.HANDLERS)
_HANDLERS.update(geometry.HANDLERS)

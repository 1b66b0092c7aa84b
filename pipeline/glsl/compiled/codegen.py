"""A SPIR-V :class:`~pipeline.glsl.frontend.module.Module` as the Python source of one Numba kernel.

The kernel loops over the invocations and runs each one's instructions in
scalar locals ("registers"), one per component: the structured control
flow becomes Python's (``if``/``else`` for selections, ``while True`` for
loops, switches and the bodies of functions, which are inlined; breaks
that leave more than one of those loops go through a jump code), OpPhi a
copy on each edge, discard and return a jump to the end of ``main`` or of
the inlined function. Each value is computed as the executor computes it for
that invocation (:mod:`pipeline.glsl.compiled.runtime`), so the outputs are
the executor's, bit for bit.

The source is made from the module's ids and types only: registers are
named by result id, constants are read from an array the kernel is given,
and no name, string or number of the shader's text reaches it (a ``#line``
file name or an identifier cannot inject code). Whatever the kernel cannot
compute as the executor does raises :class:`NotCompiled` with the reason;
the shader then runs on the executor.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from math import prod

import numpy as np

from pipeline.glsl.executor.execution import constant_values
from pipeline.glsl.executor.values import leaves
from pipeline.glsl.frontend.grammar import Instruction, grammar
from pipeline.glsl.frontend.module import Function, Module, Type


class NotCompiled(Exception):
    """The kernel cannot do what the executor does here; ``str()`` says what, for ``Shader.engine_reason``."""


_KINDS = {"float": "f", "bool": "b"}
_CAST = {"f": "F32", "i": "I32", "u": "U32", "b": "bool"}
_ZERO = {"f": "F32(0)", "i": "I32(0)", "u": "U32(0)", "b": "False", "x": "0"}   # x: an index (int64)
DYNAMIC_LIMIT = 256          # most components a dynamically indexed register variable may have
_SPLIT = "\0split"          # marks a split in the body's lines (no generated line starts with NUL)
_SPILLS = {"f": "SF", "i": "SI", "u": "SU", "b": "SB"}   # the arrays registers are kept in across a split
_NAME = re.compile(r"[A-Za-z_]\w*")
_ASSIGNED = re.compile(r"\s*([A-Za-z_]\w*)\s*(?:[-+*/&|^]|<<|>>)?=(?!=)")
_PER_INVOCATION = {"i", "disc", "qb", "qp", "jmp"}     # set again by every segment
_TRIPS = re.compile(r"tc\d+")


def scalar_kind(t: Type) -> str:
    """'f', 'i', 'u' or 'b': the scalar type of ``t``'s components."""
    while t.kind in ("vector", "matrix", "array"):
        t = t.element  # type: ignore[assignment]
    if t.kind == "int":
        return "i" if t.signed else "u"
    if t.kind in _KINDS:
        return _KINDS[t.kind]
    if t.image is not None or t.kind in ("image", "sampled_image", "sampler"):
        raise NotCompiled("sampler values not compiled")
    raise NotCompiled(f"{t.kind} values not compiled")


@dataclass(frozen=True)
class LeafType:
    """One leaf of a value as the executor stores it: its per-invocation shape and scalar kind."""

    shape: tuple[int, ...]
    kind: str

    @property
    def size(self) -> int:
        return prod(self.shape)


def leaf_types(t: Type) -> list[LeafType]:
    """The leaves of a value of type ``t`` in the executor's order (structs member by member, arrays of
    structs as structs of arrays: :mod:`pipeline.glsl.executor.values`)."""
    if t.kind == "struct":
        return [leaf for m in t.members for leaf in leaf_types(m)]
    if t.kind == "array" and _has_struct(t):
        return [LeafType((t.count,) + leaf.shape, leaf.kind) for leaf in leaf_types(t.element)]  # type: ignore[arg-type]
    return [LeafType(t.shape, "s" if _is_sampler(t) else scalar_kind(t))]    # s: a sampler, read at splits


def _has_struct(t: Type) -> bool:
    while t.kind == "array":
        t = t.element  # type: ignore[assignment]
    return t.kind == "struct"


@dataclass
class Value:
    """A value in registers: per leaf, the expression of each element (flat, C order)."""

    type: Type
    leaves: list[list[str]]


def flat(array: str, row: str, width: int, column: int | str) -> str:
    """Element (``row``, ``column``) of a (rows, ``width``) argument, which the kernel is given flat: the
    row's stride a constant of the source, so that LLVM vectorises the invocations' loop (a 2-D array's
    row stride is known only at run time, and a loop reading through one stays scalar)."""
    if row == "0":
        return f"{array}[{column}]"
    return f"{array}[{row}]" if width == 1 and column in (0, "0") else f"{array}[{width} * {row} + {column}]"


@dataclass
class Storage:
    """Where a variable lives: registers (``prefix_leaf_j``), or a read-only argument array per leaf."""

    type: Type
    prefix: str = ""                     # registers
    arrays: list[str] = field(default_factory=list)   # argument arrays, one (rows, size) per leaf
    row: str = "i"                       # the row arrays are read at: the invocation, or 0 (uniforms)

    def element(self, leaf: int, j: int | str) -> str:
        if self.arrays:
            return flat(self.arrays[leaf], self.row, leaf_types(self.type)[leaf].size, j)
        return f"{self.prefix}_{leaf}_{j}"


@dataclass
class Pointer:
    """An OpVariable or access chain: a storage, its first leaf, the indices into the leaves' leading axes."""

    storage: Storage
    leaf: int
    indices: tuple[int | str, ...]       # constants, or the register of a clamped dynamic index
    type: Type


@dataclass
class _Loop:
    """A Python ``while True`` being emitted: what leaving it reaches (its exit) and, for a loop, what
    ``continue`` reaches (the header)."""

    exit: object                         # a block label, or ("return", instance)
    header: int | None = None
    number: int = -1                     # a loop's number (its trip counter tc<number>)
    codes: set = field(default_factory=set)   # jump codes that must be handled after it closes
    left: bool = False                   # a jump out of it has been emitted (a return, a discard)


@dataclass
class _Branch:
    """One side of a Python ``if`` being emitted for a selection: its condition (an expression, and the id it
    is the value of, in ``inst``) and which side."""

    condition: str
    taken: bool
    id: int
    inst: object

    def reopen(self) -> str:
        return f"if {self.condition}:" if self.taken else f"if not {self.condition}:"


@dataclass
class Split:
    """Where the kernel stops for an instruction that needs every invocation at once (a texture lookup, a
    derivative of a general value): the executor's handler runs it on the operands the segment before
    wrote (one array ``P<m>`` per operand id, (lanes, size); or, for an operand that is an input's value
    unchanged, that input's argument, which the segment then need not copy), and the next segment reads its
    result (``R``). A register that holds its initial value at the split (an output not written yet) is set
    to it again by the next segment rather than kept in the arrays between them."""

    instruction: Instruction
    operands: list[tuple[int, str, int]]  # (id, kind, size) of each operand the segment writes
    sampler: SamplerVariable | None       # the sampler (element) the instruction reads, if any
    result: tuple[str, int]               # (kind, size) of the result
    depth: int = 0                        # the Python indentation of the split point
    carried: dict[str, list[str]] = field(default_factory=dict)   # kind -> registers kept across it
    restarted: list[str] = field(default_factory=list)  # lines setting registers that hold their first value
    from_inputs: dict[int, int] = field(default_factory=dict)   # operand -> the input argument it is, row by row
    reopen: list[str] = field(default_factory=list)   # the headers of the blocks around it, outermost first
    conditional: bool = False             # some invocations may not reach it (a selection on varying values)


@dataclass(frozen=True)
class SamplerVariable:
    """A sampler uniform, an element of an array of them, or a value loaded from one: the texture is read at
    the split, not in the kernel. ``indices`` into the arrays: constants, or the ids of dynamic indices."""

    variable: int
    indices: tuple[tuple[str, int], ...] = ()   # ("constant", k) or ("dynamic", id)
    members: tuple[int, ...] = ()               # the struct members to it, as the executor's pointers keep them


@dataclass
class Kernel:
    """A generated kernel and what its arguments are."""

    source: str
    inputs: list[tuple[int, int]]        # (variable id, leaf) of each input/uniform argument, in order
    outputs: list[tuple[int, int]]       # (variable id, leaf) of each output argument, in order
    constants: dict[str, np.ndarray]     # "f", "i", "u", "b": the constant arrays
    loops: list[int]                     # per loop, the index of its enclosing loop, or -1
    derivatives: bool                    # the shader takes derivatives (zero outside quads, Q = 0)
    splits: list[Split] = field(default_factory=list)   # the kernel's segments are kernel0 .. kernel<len>
    results: list[int] = field(default_factory=list)    # the outputs that are the last split's result itself


class Instance:
    """One inlined call of a function: its registers' prefix, values, and return registers."""

    def __init__(self, number: int, fn: Function, values: dict[int, object]):
        self.number, self.fn, self.values = number, fn, values
        self.returned: Value | None = None
        self.definitions = {ins.result: ins for block in fn.blocks.values() for ins in block.body
                            if ins.result is not None}


class Generator:
    """Emits the kernel of one module (:func:`pipeline.glsl.compiled.kernels.compile_shader_kernel`)."""

    def __init__(self, module: Module, handlers: dict):
        self.module = module
        self.handlers = handlers             # opcode name -> emitter (pipeline.glsl.compiled.instructions)
        self.lines: list[str] = []
        self.depth = 0
        self.instances = 0
        self.loops: list[_Loop] = []
        self.codes: dict[object, int] = {}
        self.loop_parents: list[int] = []
        self.open_loops: list[int] = []       # the loops being emitted, by number, outermost first
        self.const_arrays: dict[str, list] = {"f": [], "i": [], "u": [], "b": []}
        self.constants: dict[int, Value] = {}
        self.inputs: list[tuple[int, int]] = []
        self.outputs: list[tuple[int, int]] = []
        self.globals: dict[int, Pointer] = {}
        self.registers: list[tuple[str, str]] = []   # (name, kind) of registers to zero before the loop
        self.uniform_loads: set[tuple[str, int]] = set()   # (argument, element) read before the loop
        self.derivatives = False
        self.emitted: set[tuple[int, int]] = set()
        self.follow: list[object] = []
        self.std450 = grammar().glsl_std_450
        self.temp = 0
        self.kinds: dict[str, str] = {}      # every register's scalar kind (for keeping it across a split)
        self.splits: list[Split] = []
        self.samplers: dict[int, SamplerVariable] = {}
        self.blocks: list[_Loop | _Branch] = []   # the Python blocks being emitted, outermost first
        self.loaded: dict[str, tuple[int, int, int]] = {}   # register -> (input argument, width, column) read
        self.named: set[int] | None = None   # the ids the instructions name (_used)

    # --- output ------------------------------------------------------------
    def emit(self, line: str) -> None:
        self.lines.append("    " * self.depth + line)

    def name(self, stem: str) -> str:
        self.temp += 1
        return f"{stem}{self.temp}"

    # --- registers ---------------------------------------------------------
    def fresh(self, t: Type, stem: str, zeroed: bool = True) -> Value:
        """New registers for a value of type ``t``; ``zeroed`` where a path may read them before it
        writes them (variables, phis, returns), so that Numba sees one type on every path."""
        out = []
        for k, leaf in enumerate(leaf_types(t)):
            if leaf.kind == "s":         # GLSL keeps samplers out of locals, and glslang passes them by pointer
                raise RuntimeError("a sampler in registers")
            names = [f"{stem}_{k}_{j}" for j in range(leaf.size)]
            self.kinds.update((n, leaf.kind) for n in names)
            if zeroed:
                self.registers += [(n, leaf.kind) for n in names]
            out.append(names)
        return Value(t, out)

    def assign(self, target: Value, source: Value) -> None:
        for tl, sl in zip(target.leaves, source.leaves):
            for t, s in zip(tl, sl):
                if t != s:
                    self.emit(f"{t} = {s}")

    def define(self, inst: Instance, rid: int, t: Type, elements: list[list[str]]) -> None:
        """Give result ``rid`` registers holding ``elements`` (copied)."""
        reg = self.fresh(t, f"s{inst.number}x{rid}", zeroed=False)
        self.assign(reg, Value(t, elements))
        inst.values[rid] = reg

    # --- the kernel -------------------------------------------------------
    def generate(self) -> Kernel:
        m = self.module
        self._constants()
        for var in m.variables.values():
            self._global(var)
        entry = m.functions[m.entry_point]
        body_start = len(self.lines)
        self.depth = 2
        self.emit("disc = False")
        self.emit("qb = i - (i & 3)")          # the invocation's 2x2 quad: its first row, and its place in it
        self.emit("qp = i & 3")
        for vid, p in self.globals.items():
            if p.storage.prefix:
                self._initialise(p.storage, m.variables[vid].initializer)
        starts = len(self.lines) - body_start      # the body's first lines: per invocation, before any other
        self.inline(entry, [])
        for k, (vid, leaf) in enumerate(self.outputs):
            store = self.globals[vid].storage
            size = leaf_types(store.type)[leaf].size
            for j in range(size):
                self.emit(f"{flat(f'o{k}', 'i', size, j)} = {store.element(leaf, j)}")
        self.emit("D[i] = disc")
        pieces: list[list[str]] = [[]]
        for line in self.lines[body_start:]:
            if line == _SPLIT:
                pieces.append([])
            else:
                pieces[-1].append(line)
        self.lines = self.lines[:body_start]
        results = self._results_as_outputs(pieces[-1]) if self.splits else []
        self._carry(pieces, starts)
        base = (["n", "KF", "KI", "KU", "KB", "FP", "T", "limit", "Q", "D"]
                + [f"a{k}" for k in range(len(self.inputs))] + [f"o{k}" for k in range(len(self.outputs))])
        for k, piece in enumerate(pieces):
            self._segment(k, piece, base)
        constants = {k: np.array(v, dtype={"f": np.float32, "i": np.int32, "u": np.uint32, "b": np.bool_}[k])
                     for k, v in self.const_arrays.items()}
        for k, v in constants.items():
            if v.size == 0:
                constants[k] = np.zeros(1, v.dtype)
        return Kernel("\n".join(self.lines) + "\n", self.inputs, self.outputs, constants, self.loop_parents,
                      self.derivatives, self.splits, results)

    def _segment(self, k: int, piece: list[str], base: list[str]) -> None:
        """Emit ``kernel<k>``: the invocations' loop over piece ``k`` of the body, reading the registers kept
        across split ``k - 1`` and the split's result, writing those kept across split ``k`` and its operands."""
        before = self.splits[k - 1] if k else None
        after = self.splits[k] if k < len(self.splits) else None
        args = base + (["LF", "LI", "LU", "LB", "R"] if before else []) + \
            ([*_SPILLS.values()] + [f"P{m}" for m in range(len(after.operands))] if after else [])
        self.depth = 0
        self.emit("@numba.njit(cache=True, nogil=True, error_model='numpy')")
        self.emit(f"def kernel{k}({', '.join(args)}):")
        self.depth = 1
        self.emit("scratch = np.zeros(4, np.uint32)")
        self.emit("pointers = np.empty(4, np.uint64)")
        self.emit("for w in range(4):")
        self.emit("    pointers[w] = scratch.ctypes.data + 4 * w")
        self.emit("sizes = np.array([1, 4, 4, 4, 4], np.int64)")
        self.emit("jmp = 0")
        for kind, array in (("f", "KF"), ("i", "KI"), ("u", "KU"), ("b", "KB")):
            for j in range(len(self.const_arrays[kind])):
                self.emit(f"k{kind}{j} = {array}[{j}]")
        for array, j in sorted(self.uniform_loads):
            self.emit(f"{array}_{j} = {array}[{j}]")
        zeroed = {n for n, _ in self.registers}
        for n, kind in self.registers:
            self.emit(f"{n} = {_ZERO[kind]}")
        for names in (after.carried.values() if after else ()):     # stored where a branch may not set them
            for n in names:
                if n not in zeroed:
                    self.emit(f"{n} = {_ZERO[self.kinds[n]]}")
        for j in range(len(self.loop_parents)):
            self.emit(f"tc{j} = 0")
        self.emit("for i in range(n):")
        self.depth = 2
        if before is not None:
            self.emit("disc = False")
            self.emit("qb = i - (i & 3)")
            self.emit("qp = i & 3")
            for kind, names in before.carried.items():
                for c, name in enumerate(names):
                    self.emit(f"{name} = {flat(_SPILLS[kind].replace('S', 'L', 1), 'i', len(names), c)}")
            for line in before.restarted:
                self.emit(line)
            for d, header in enumerate(before.reopen, start=2):
                self.lines.append("    " * d + header)
        self.lines += piece
        if after is not None:
            for d in range(len(after.reopen) + 1, 1, -1):      # leave the blocks around the split
                if after.reopen[d - 2] == "while True:":
                    self.lines.append("    " * (d + 1) + "break")
            for kind, names in after.carried.items():
                for c, name in enumerate(names):
                    self.emit(f"{flat(_SPILLS[kind], 'i', len(names), c)} = {name}")
        self.depth = 1
        self.emit("return 0")
        self.lines.append("")

    def _carry(self, pieces: list[list[str]], starts: int) -> None:
        """The registers each split keeps for the segments after it: those a later piece names that an
        earlier one assigns (each kernel is its own function; its registers end with it). Those the first
        ``starts`` lines alone assign (each invocation's initial values) the next segment sets again."""
        initial = {m.group(1): line.strip() for line in pieces[0][:starts]
                   if (m := _ASSIGNED.match(line)) and m.group(1) not in _PER_INVOCATION}
        assigned: set[str] = set()
        for k, split in enumerate(self.splits):
            for line in pieces[k][starts if k == 0 else 0:]:
                match = _ASSIGNED.match(line)
                if match:
                    assigned.add(match.group(1))
            later = {name for piece in pieces[k + 1:] for line in piece for name in _NAME.findall(line)}
            later |= {name for s in self.splits[k:] for line in s.reopen for name in _NAME.findall(line)}
            by_kind: dict[str, list[str]] = {}
            for name in sorted(assigned & later):
                if name in _PER_INVOCATION or _TRIPS.fullmatch(name):
                    continue
                if name not in self.kinds:
                    raise RuntimeError(f"{name} is kept across a split but its type is not known")
                kind = self.kinds[name]
                by_kind.setdefault("i" if kind == "x" else kind, []).append(name)   # indices fit int32
            split.carried = by_kind
            split.restarted = [initial[name] for name in sorted((later & initial.keys()) - assigned)]

    def _results_as_outputs(self, piece: list[str]) -> list[int]:
        """The outputs whose final value is the last split's result for every invocation (``o = texture(t, uv)``
        at the top of main, nothing that can jump between), whose stores ``piece`` then drops: the kernel
        gives the result's own array instead of copying it."""
        split = self.splits[-1]
        kind, size = split.result
        if split.conditional or split.reopen != ["while True:"] or len(piece) < size:
            return []
        indent = piece[0][:len(piece[0]) - len(piece[0].lstrip())]
        results = [line.split(" = ")[0].strip() for line in piece[:size]]
        assigned = [m.group(1) if (m := _ASSIGNED.match(line)) else None for line in piece]
        out = []
        for k, (vid, leaf) in enumerate(self.outputs):
            storage = self.globals[vid].storage
            t = leaf_types(storage.type)[leaf]
            registers = [storage.element(leaf, j) for j in range(t.size)]
            if (t.kind, t.size) != (kind, size) or any(assigned.count(r) != 1 for r in registers):
                continue
            at = [assigned.index(r) for r in registers]
            straight = all(piece[n] == f"{indent}{r} = {results[j]}" for j, (n, r) in enumerate(zip(at, registers)))
            between = piece[size:max(at)]
            if straight and all(line.startswith(indent) and not line[len(indent)].isspace() and a is not None
                                and a not in results for line, a in zip(between, assigned[size:max(at)])):
                out.append(k)
        stores = {f"o{k}" for k in out}
        piece[:] = [line for line in piece if line.strip().split("[")[0] not in stores]
        return out

    def _uniform(self, branch: _Branch) -> bool:
        """Whether a selection's condition is made from uniforms and constants alone."""
        try:
            return not quad_tree(self, branch.inst, branch.id, {})
        except NotCompiled:
            return False

    def split(self, inst: Instance, ins: Instruction, operands: list[int], sampler: SamplerVariable | None,
              what: str, quads: bool) -> None:
        """End the segment here for ``ins``, which the executor's handler runs on every invocation at once
        between two kernels (:mod:`pipeline.glsl.compiled.images`). Not in loops or switches, nor after a
        return or discard; in selections on uniform values (every invocation takes the same side, as every
        lane of the executor's does). ``quads``: the instruction reads its quad's other invocations (implicit
        LOD, derivatives), whose values the kernel has only where each of them reaches it; others may also
        be in selections on varying values (the invocations that do not reach the split give it zeros)."""
        straight = self.depth == 2 + len(self.blocks) and all(
            isinstance(b, _Branch) or (isinstance(b.exit, tuple) and b.exit[0] == "return" and b.header is None)
            for b in self.blocks)
        if not straight:
            raise NotCompiled(f"{what} inside a loop or switch not compiled")
        if any(loop.left for loop in self.loops):
            raise NotCompiled(f"{what} after a discard or return not compiled")
        conditional = any(isinstance(b, _Branch) and not self._uniform(b) for b in self.blocks)
        if conditional and quads:
            raise NotCompiled(f"{what} inside a selection on varying values not compiled")
        spilled, from_inputs = [], {}
        for m, vid in enumerate(operands):
            v = self.value(inst, vid)
            if len(v.leaves) != 1:
                raise NotCompiled(f"{what} of a composite operand not compiled")
            kind = scalar_kind(v.type)
            size = len(v.leaves[0])
            spilled.append((vid, kind, size))
            loads = [self.loaded.get(e) for e in v.leaves[0]]
            if not conditional and loads[0] is not None and loads == [(loads[0][0], size, j) for j in range(size)]:
                from_inputs[m] = loads[0][0]     # every invocation's row of that input, as it is
                continue
            for j, e in enumerate(v.leaves[0]):
                self.emit(f"{flat(f'P{m}', 'i', size, j)} = {e}")
        rtype = self.module.types[ins.result_type]
        result = self.fresh(rtype, f"s{inst.number}x{ins.result}", zeroed=False)
        if len(result.leaves) != 1:
            raise NotCompiled(f"{what} with a composite result not compiled")
        self.splits.append(Split(ins, spilled, sampler, (leaf_types(rtype)[0].kind, len(result.leaves[0])),
                                 self.depth, reopen=[b.reopen() if isinstance(b, _Branch) else "while True:"
                                                     for b in self.blocks], conditional=conditional,
                                 from_inputs=from_inputs))
        self.lines.append(_SPLIT)
        for j, r in enumerate(result.leaves[0]):
            self.emit(f"{r} = {flat('R', 'i', len(result.leaves[0]), j)}")
        inst.values[ins.result] = result

    def _constants(self) -> None:
        values = constant_values(self.module)
        for cid, inst in self.module.constant_ops.items():
            t = self.module.types[inst.result_type]
            try:
                kinds = leaf_types(t)
            except NotCompiled:
                continue
            out = []
            for leaf, array in zip(kinds, leaves(values[cid])):
                flat = np.asarray(array).reshape(-1)
                names = []
                for x in flat:
                    pool = self.const_arrays[leaf.kind]
                    names.append(f"k{leaf.kind}{len(pool)}")
                    pool.append(x)
                out.append(names)
            self.constants[cid] = Value(t, out)

    def _global(self, var) -> None:
        t = var.type
        if var.storage in ("Input", "Uniform", "UniformConstant"):
            if not self._used(var.id):       # (glslang declares gl_VertexID and gl_InstanceID unread): no argument
                return
            if var.storage == "UniformConstant" and _is_sampler(t):
                self.samplers[var.id] = SamplerVariable(var.id)
                return
            kinds = leaf_types(t)
            names = []
            for k, leaf in enumerate(kinds):
                if leaf.kind == "s":             # a struct's sampler: no argument (the split reads it)
                    names.append("")
                    continue
                names.append(f"a{len(self.inputs)}")
                self.inputs.append((var.id, k))
            row = "i" if var.storage == "Input" else "0"
            self.globals[var.id] = Pointer(Storage(t, arrays=names, row=row), 0, (), t)
        elif var.storage in ("Output", "Private"):
            storage = Storage(t, prefix=f"g{var.id}")
            self.fresh(t, storage.prefix)
            self.globals[var.id] = Pointer(storage, 0, (), t)
            if var.storage == "Output":
                self.outputs += [(var.id, k) for k in range(len(leaf_types(t)))]
        else:
            raise NotCompiled(f"{var.storage} variables not compiled")

    def _used(self, vid: int) -> bool:
        """Whether an instruction of the module names ``vid``."""
        if self.named is None:
            self.named = {op for fn in self.module.functions.values() for b in fn.blocks.values() for inst in b.body
                          if isinstance(inst.operands, list) for op in inst.operands if isinstance(op, int)}
        return vid in self.named

    def _initialise(self, storage: Storage, initializer: int | None) -> None:
        if initializer is not None:
            source = self.constants[initializer]
        else:
            source = Value(storage.type, [[_ZERO[leaf.kind]] * leaf.size for leaf in leaf_types(storage.type)])
        for k, leaf in enumerate(source.leaves):
            for j, s in enumerate(leaf):
                self.emit(f"{storage.element(k, j)} = {s}")

    # --- functions --------------------------------------------------------
    def inline(self, fn: Function, args: list[object]) -> Value | None:
        """Emit ``fn``'s body in place, for arguments ``args``; its result (registers) or None."""
        inst = Instance(self.instances, fn, {})
        self.instances += 1
        inst.values.update(self.constants)
        inst.values.update(self.globals)
        inst.values.update(self.samplers)
        for (pid, _), arg in zip(fn.params, args):
            inst.values[pid] = arg
        if fn.return_type.kind != "void":
            inst.returned = self.fresh(fn.return_type, f"r{inst.number}")
        for var in fn.local_vars:
            t = self.module.types[var.result_type].element
            storage = Storage(t, prefix=f"v{inst.number}x{var.result}")
            self.fresh(t, storage.prefix)
            self._initialise(storage, var.operands[1] if len(var.operands) > 1 else None)
            inst.values[var.result] = Pointer(storage, 0, (), t)  # type: ignore[arg-type]
        follow, self.follow = self.follow, []
        self._python_loop(("return", inst.number), None, lambda: self.block(inst, fn.order[0]))
        self.follow = follow
        return inst.returned

    # --- control flow ------------------------------------------------------
    def _code(self, target: object) -> int:
        return self.codes.setdefault(target, len(self.codes) + 1)

    def _python_loop(self, exit: object, header: int | None, body, number: int = -1) -> None:
        loop = _Loop(exit, header, number=number)
        self.emit("while True:")
        self.depth += 1
        self.loops.append(loop)
        self.blocks.append(loop)
        body()
        self.emit("break")
        self.loops.pop()
        self.blocks.pop()
        self.depth -= 1
        if loop.codes:
            self.emit("if jmp != 0:")
            self.depth += 1
            self._handle_codes(loop.codes)
            self.depth -= 1

    def _handle_codes(self, codes: set) -> None:
        """After a Python loop closes: the jumps it passed on, to the loop now innermost or further out."""
        top = self.loops[-1] if self.loops else None
        for code in sorted(codes):
            target = next(t for t, c in self.codes.items() if c == code)
            kind, label = target
            self.emit(f"if jmp == {code}:")
            self.depth += 1
            if top is not None and kind == "exit" and top.exit == label:
                self.emit("jmp = 0")
                self.emit("break")
            elif top is not None and kind == "continue" and top.header == label:
                self.emit("jmp = 0")
                self.emit("continue")
            elif top is None:
                raise NotCompiled("unstructured control flow")
            else:
                top.codes.add(code)
                self.emit("break")
            self.depth -= 1

    def jump(self, inst: Instance, source: int, target: int | object, phis: bool = True) -> None:
        """Control passes from block ``source`` to ``target``: the phi copies of that edge, then the transfer."""
        if phis and isinstance(target, int):
            self._phi_copies(inst, source, target)
        if self.follow and self.follow[-1] == target:
            return                               # falls out of the selection being emitted
        for depth in range(len(self.loops) - 1, -1, -1):
            loop = self.loops[depth]
            kind = "exit" if loop.exit == target else "continue" if loop.header == target else None
            if kind is None:
                continue
            if kind == "continue":
                self._count_back_edge(loop.number)
            else:
                for passed in self.loops[depth:]:
                    passed.left = True
            if depth == len(self.loops) - 1:
                self.emit("break" if kind == "exit" else "continue")
            else:
                code = self._code((kind, target))
                self.emit(f"jmp = {code}")
                for inner in self.loops[depth + 1:]:
                    inner.codes.add(code)
                self.emit("break")
            return
        if not isinstance(target, int):
            raise NotCompiled("unstructured control flow")
        self.block(inst, target)

    def _count_back_edge(self, k: int) -> None:
        """One more pass of loop ``k``; past the watchdog's budget the kernel stops (the executor then runs
        the shader and raises the timeout)."""
        self.emit(f"tc{k} += 1")
        self.emit(f"if tc{k} > limit:")
        self.emit("    return 1")

    def _phi_copies(self, inst: Instance, source: int, target: int) -> None:
        block = inst.fn.blocks.get(target)
        if block is None:
            return
        copies = []
        for phi in block.body:
            if phi.name != "OpPhi":
                continue
            for value_id, parent in phi.operands:
                if parent == source:
                    copies.append((self._phi_register(inst, phi), self.value(inst, value_id)))
        if len(copies) == 1:
            self.assign(*copies[0])
        elif copies:
            temps = []
            for reg, v in copies:
                temp = self.fresh(reg.type, self.name("t"), zeroed=False)
                self.assign(temp, v)
                temps.append((reg, temp))
            for reg, temp in temps:
                self.assign(reg, temp)

    def _phi_register(self, inst: Instance, phi: Instruction) -> Value:
        reg = inst.values.get(phi.result)
        if reg is None:
            reg = self.fresh(self.module.types[phi.result_type], f"s{inst.number}x{phi.result}")
            inst.values[phi.result] = reg
        return reg  # type: ignore[return-value]

    def block(self, inst: Instance, label: int) -> None:
        """Emit block ``label`` and what follows it in structured order."""
        key = (inst.number, label)
        if key in self.emitted:
            raise NotCompiled("unstructured control flow")
        self.emitted.add(key)
        block = inst.fn.blocks[label]
        merge = block.merge
        if merge is not None and merge.name == "OpLoopMerge":
            self._loop(inst, label, merge.operands[0], merge.operands[1])
            return
        self._body(inst, block)
        self._terminator(inst, label)

    def _body(self, inst: Instance, block) -> None:
        for ins in block.body:
            if ins.name == "OpPhi":
                self._phi_register(inst, ins)
                continue
            self.instruction(inst, ins)

    def _loop(self, inst: Instance, header: int, merge: int, cont: int) -> None:
        number = len(self.loop_parents)
        self.loop_parents.append(self.open_loops[-1] if self.open_loops else -1)
        self.emit(f"tc{number} = 0")

        def body() -> None:
            self.open_loops.append(number)
            block = inst.fn.blocks[header]
            self._body(inst, block)
            if cont == header:
                self._terminator(inst, header)
            else:
                self._python_loop(cont, None, lambda: self._terminator(inst, header))
                self.follow.append(None)
                self.block(inst, cont)
                self.follow.pop()
            self.open_loops.pop()

        self._python_loop(merge, header, body, number)
        self.emit(f"if tc{number} > T[{number}]:")
        self.emit(f"    T[{number}] = tc{number}")
        self.jump(inst, header, merge, phis=False)

    def _terminator(self, inst: Instance, label: int) -> None:
        block = inst.fn.blocks[label]
        term = block.terminator
        op = term.name
        merge = block.merge
        if op == "OpBranch":
            self.jump(inst, label, term.operands[0])
        elif op == "OpBranchConditional":
            cond = self.value(inst, term.operands[0]).leaves[0][0]
            yes, no = term.operands[1], term.operands[2]
            selection = merge.operands[0] if merge is not None and merge.name == "OpSelectionMerge" else None
            if selection is not None:
                self.follow.append(selection)
            self.emit(f"if {cond}:")
            self.depth += 1
            self.emit("pass")
            self.blocks.append(_Branch(cond, True, term.operands[0], inst))
            self.jump(inst, label, yes)
            self.blocks.pop()
            self.depth -= 1
            self.emit("else:")
            self.depth += 1
            self.emit("pass")
            self.blocks.append(_Branch(cond, False, term.operands[0], inst))
            self.jump(inst, label, no)
            self.blocks.pop()
            self.depth -= 1
            if selection is not None:
                self.follow.pop()
                self.jump(inst, label, selection, phis=False)
        elif op == "OpSwitch":
            self._switch(inst, label, term, merge)
        elif op == "OpReturn":
            self.jump(inst, label, ("return", inst.number))
        elif op == "OpReturnValue":
            self.assign(inst.returned, self.value(inst, term.operands[0]))  # type: ignore[arg-type]
            self.jump(inst, label, ("return", inst.number))
        elif op in ("OpKill", "OpTerminateInvocation"):
            self.emit("disc = True")
            self.jump(inst, label, ("return", 0))
        elif op == "OpUnreachable":
            self.emit("pass")
        else:
            raise NotCompiled(f"{op} not compiled")

    def _switch(self, inst: Instance, label: int, term: Instruction, merge: Instruction | None) -> None:
        if merge is None:
            raise NotCompiled("unstructured control flow")
        end = merge.operands[0]
        selector = self.value(inst, term.operands[0]).leaves[0][0]
        position = {b: k for k, b in enumerate(inst.fn.order)}
        targets = sorted({t for _, t in term.operands[2:]} | {term.operands[1]}, key=lambda b: position.get(b, 1 << 30))
        targets = [t for t in targets if t != end]
        if any(any(i.name == "OpPhi" for i in inst.fn.blocks[t].body) for t in targets):
            raise NotCompiled("a switch case with OpPhi not compiled")
        case = self.name("case")
        index = {t: k for k, t in enumerate(targets)}
        self.emit(f"{case} = {len(targets)}")
        first = True
        kind = scalar_kind(self.module.value_types[term.operands[0]])
        for literal, target in term.operands[2:]:
            lit = int(literal[0]) if isinstance(literal, list) else int(literal)
            if kind == "i" and lit >= 1 << 31:
                lit -= 1 << 32
            self.emit(f"{'if' if first else 'elif'} {selector} == {lit}:")
            self.emit(f"    {case} = {index.get(target, len(targets))}")
            first = False
        default = index.get(term.operands[1], len(targets))
        self.emit(("else:" if not first else "if True:"))
        self.emit(f"    {case} = {default}")
        if any(i.name == "OpPhi" and any(parent == label for _, parent in i.operands)
               for i in inst.fn.blocks[end].body):
            raise NotCompiled("a switch merge with OpPhi not compiled")

        def body() -> None:
            for k, target in enumerate(targets):
                self.emit(f"if {case} <= {k}:")
                self.depth += 1
                self.emit("pass")
                self.follow.append(targets[k + 1] if k + 1 < len(targets) else end)
                self.block(inst, target)
                self.follow.pop()
                self.depth -= 1

        follow, self.follow = self.follow, []
        self._python_loop(end, None, body)
        self.follow = follow
        self.jump(inst, label, end, phis=False)

    # --- values ------------------------------------------------------------
    def value(self, inst: Instance, vid: int) -> Value:
        v = inst.values.get(vid)
        if v is None:
            raise NotCompiled("a value used before its definition (unstructured control flow)")
        if not isinstance(v, Value):
            raise NotCompiled("a pointer used as a value")
        return v

    def scalars(self, inst: Instance, vid: int) -> list[str]:
        """The components of a scalar or vector operand."""
        return self.value(inst, vid).leaves[0]

    def kind_of(self, vid: int) -> str:
        return scalar_kind(self.module.value_types[vid])

    def instruction(self, inst: Instance, ins: Instruction) -> None:
        handler = self.handlers.get(ins.name)
        if handler is None:
            raise NotCompiled(f"{ins.name} not compiled")
        handler(self, inst, ins)


def _is_sampler(t: Type) -> bool:
    while t.kind == "array":
        t = t.element  # type: ignore[assignment]
    return t.image is not None or t.kind in ("image", "sampled_image", "sampler")


# The operands of these that are ids (the others are literals); every operand of the rest is an id.
_ID_OPERANDS = {"OpCompositeExtract": slice(0, 1), "OpVectorShuffle": slice(0, 2), "OpCompositeInsert": slice(0, 2),
                "OpExtInst": slice(2, None)}
_IMPURE = {"OpPhi", "OpFunctionCall", "OpStore"}


def quad_tree(g: Generator, inst: Instance, vid: int, seen: dict[int, object]) -> bool:
    """Collect into ``seen`` (in dependency order) the instructions ``vid`` is computed by, where they read
    inputs, uniforms and constants only; whether any reads an input (else the value is the same for the
    whole quad). Anything else (a variable, a phi, a call, a parameter) is NotCompiled."""
    if vid in g.constants or vid in seen:
        return vid in seen and seen[vid] is not None
    ins = inst.definitions.get(vid)
    if ins is None:
        p = g.globals.get(vid)
        if isinstance(p, Pointer) and p.storage.arrays:
            seen[vid] = None
            return p.storage.row == "i"
        raise NotCompiled("a derivative of a value not computed from inputs and uniforms alone not compiled")
    if ins.name in _IMPURE or ins.name.startswith(("OpDP", "OpFwidth", "OpImage")):
        raise NotCompiled("a derivative of a value not computed from inputs and uniforms alone not compiled")
    varying = False
    for op in ins.operands[_ID_OPERANDS.get(ins.name, slice(None))]:
        if isinstance(op, int) and not isinstance(op, bool):
            varying |= quad_tree(g, inst, op, seen)
    seen[vid] = ins
    return varying

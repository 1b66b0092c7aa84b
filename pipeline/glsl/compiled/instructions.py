"""The kernel's code for each SPIR-V instruction: per component, the expression the executor's NumPy
arithmetic computes for one invocation (:mod:`pipeline.glsl.executor.arith`, ``std450``, ``execution``).

Each handler takes the :class:`~pipeline.glsl.compiled.codegen.Generator`, the inlined call
(``inst``) and the instruction, and defines the result's registers.
"""

from __future__ import annotations

from itertools import product

from pipeline.glsl.compiled.codegen import (
    _CAST,
    DYNAMIC_LIMIT,
    Generator,
    Instance,
    NotCompiled,
    Pointer,
    SamplerVariable,
    Storage,
    Value,
    _is_sampler,
    leaf_types,
    quad_tree,
    scalar_kind,
)
from pipeline.glsl.compiled.runtime import LOOP_INDEX, LOOPS
from pipeline.glsl.executor.execution import constant_operands
from pipeline.glsl.executor.transcendental import pow_rewrites
from pipeline.glsl.frontend.module import Type


def _rtype(g: Generator, ins) -> Type:
    return g.module.types[ins.result_type]


def _elementwise(g: Generator, inst, ins, make, operands=None) -> None:
    """A result whose component c is ``make(kind, operand components c...)`` cast to the result's kind."""
    t = _rtype(g, ins)
    ids = operands if operands is not None else ins.operands
    parts = [g.scalars(inst, i) for i in ids]
    width = max(len(p) for p in parts)
    parts = [p * width if len(p) == 1 else p for p in parts]
    kind = scalar_kind(t)
    out = [make(kind, *(p[c] for p in parts)) for c in range(width)]
    g.define(inst, ins.result, t, [out])


def _int(expr: str):
    """An integer operation on the operands' 32 bits, wrapped into the result's type."""
    return lambda kind, a, b: f"{_CAST[kind]}({expr.format(a=f'I64({a})', b=f'I64({b})')})"


def _call(fn: str, cast_a: str = "", cast_b: str = ""):
    return lambda kind, a, b: f"{_CAST[kind]}({fn}({cast_a}({a}), {cast_b}({b})))"


_NAN_EITHER = "(np.isnan({a}) or np.isnan({b}))"

BINARY = {
    "OpFAdd": lambda k, a, b: f"{a} + {b}", "OpFSub": lambda k, a, b: f"{a} - {b}",
    "OpFMul": lambda k, a, b: f"{a} * {b}", "OpFDiv": lambda k, a, b: f"{a} / {b}",
    "OpFMod": lambda k, a, b: f"fmod({a}, {b})",
    "OpIAdd": _int("{a} + {b}"), "OpISub": _int("{a} - {b}"), "OpIMul": _int("{a} * {b}"),
    "OpSDiv": _call("sdiv", "I32", "I32"), "OpSRem": _call("srem", "I32", "I32"), "OpSMod": _call("smod", "I32", "I32"),
    "OpUDiv": _call("udiv", "U32", "U32"), "OpUMod": _call("umod", "U32", "U32"),
    "OpShiftLeftLogical": _call("shl"), "OpShiftRightLogical": _call("shr"), "OpShiftRightArithmetic": _call("sar"),
    "OpBitwiseOr": _int("{a} | {b}"), "OpBitwiseXor": _int("{a} ^ {b}"), "OpBitwiseAnd": _int("{a} & {b}"),
    "OpLogicalAnd": lambda k, a, b: f"({a} and {b})", "OpLogicalOr": lambda k, a, b: f"({a} or {b})",
    "OpLogicalEqual": lambda k, a, b: f"({a} == {b})", "OpLogicalNotEqual": lambda k, a, b: f"({a} != {b})",
    "OpIEqual": lambda k, a, b: f"(U32({a}) == U32({b}))", "OpINotEqual": lambda k, a, b: f"(U32({a}) != U32({b}))",
    "OpSGreaterThan": lambda k, a, b: f"(I32({a}) > I32({b}))",
    "OpSGreaterThanEqual": lambda k, a, b: f"(I32({a}) >= I32({b}))",
    "OpSLessThan": lambda k, a, b: f"(I32({a}) < I32({b}))", "OpSLessThanEqual": lambda k, a, b: f"(I32({a}) <= I32({b}))",
    "OpUGreaterThan": lambda k, a, b: f"(U32({a}) > U32({b}))",
    "OpUGreaterThanEqual": lambda k, a, b: f"(U32({a}) >= U32({b}))",
    "OpULessThan": lambda k, a, b: f"(U32({a}) < U32({b}))", "OpULessThanEqual": lambda k, a, b: f"(U32({a}) <= U32({b}))",
    "OpFOrdEqual": lambda k, a, b: f"({a} == {b})", "OpFOrdLessThan": lambda k, a, b: f"({a} < {b})",
    "OpFOrdGreaterThan": lambda k, a, b: f"({a} > {b})", "OpFOrdLessThanEqual": lambda k, a, b: f"({a} <= {b})",
    "OpFOrdGreaterThanEqual": lambda k, a, b: f"({a} >= {b})",
    "OpFOrdNotEqual": lambda k, a, b: f"(({a} != {b}) and not {_NAN_EITHER.format(a=a, b=b)})",
    "OpFUnordEqual": lambda k, a, b: f"(({a} == {b}) or {_NAN_EITHER.format(a=a, b=b)})",
    "OpFUnordNotEqual": lambda k, a, b: f"({a} != {b})",
    "OpFUnordLessThan": lambda k, a, b: f"(({a} < {b}) or {_NAN_EITHER.format(a=a, b=b)})",
    "OpFUnordGreaterThan": lambda k, a, b: f"(({a} > {b}) or {_NAN_EITHER.format(a=a, b=b)})",
    "OpFUnordLessThanEqual": lambda k, a, b: f"(({a} <= {b}) or {_NAN_EITHER.format(a=a, b=b)})",
    "OpFUnordGreaterThanEqual": lambda k, a, b: f"(({a} >= {b}) or {_NAN_EITHER.format(a=a, b=b)})",
}

UNARY = {
    "OpFNegate": lambda k, a: f"-{a}", "OpSNegate": lambda k, a: f"{_CAST[k]}(-I64({a}))",
    "OpNot": lambda k, a: f"{_CAST[k]}(~I64({a}))", "OpLogicalNot": lambda k, a: f"(not {a})",
    "OpIsNan": lambda k, a: f"np.isnan({a})", "OpIsInf": lambda k, a: f"np.isinf({a})",
    "OpBitReverse": lambda k, a: f"{_CAST[k]}(bit_reverse({a}))",
    "OpBitCount": lambda k, a: f"{_CAST[k]}(bit_count({a}))",
}


def _convert(g: Generator, inst, ins) -> None:
    src = g.kind_of(ins.operands[0])
    op = ins.name

    def make(kind, a):
        if op == "OpConvertFToS":
            return f"{_CAST[kind]}(to_int({a}))"
        if op == "OpConvertFToU":
            return f"{_CAST[kind]}(to_uint({a}))"
        if op == "OpConvertSToF":
            return f"F32(I32({a}))"
        if op == "OpConvertUToF":
            return f"F32(U32({a}))"
        if src == kind:
            return a
        if src == "f":
            return f"f2{kind}({a})"
        if kind == "f":
            return f"u2f(U32({a}))"
        return f"{_CAST[kind]}({a})"
    _elementwise(g, inst, ins, make)


def _binary(g: Generator, inst, ins) -> None:
    _elementwise(g, inst, ins, BINARY[ins.name])


def _unary(g: Generator, inst, ins) -> None:
    _elementwise(g, inst, ins, UNARY[ins.name])


def _frem(g: Generator, inst, ins) -> None:
    _elementwise(g, inst, ins, lambda k, a, b: _loop(g, "FRem", [a, b])[0])


def _loop(g: Generator, name: str, args: list[str], outs: str = "f") -> list[str]:
    """Emit a call of NumPy's own loop for ``name`` (runtime.LOOPS) and return its results' registers."""
    k = LOOP_INDEX[name]
    for w, (a, kind) in enumerate(zip(args, LOOPS[k][2])):
        g.emit(f"scratch[{w}] = {'f2u(' + a + ')' if kind == 'f' else 'U32(' + a + ')'}")
    g.emit(f"call_loop(FP, {k}, scratch, pointers, sizes)")
    out = []
    for w, kind in enumerate(outs):
        reg = g.name("q")
        g.kinds[reg] = kind
        word = f"scratch[{len(args) + w}]"
        g.emit(f"{reg} = {'u2f(' + word + ')' if kind == 'f' else 'I32(' + word + ')'}")
        out.append(reg)
    return out


def _ternary(fn: str):
    def run(g: Generator, inst, ins) -> None:
        _elementwise(g, inst, ins, lambda k, *a: f"{_CAST[k]}({fn}({', '.join(a)}))")
    return run


# --- memory ---------------------------------------------------------------

def _elements(g: Generator, p: Pointer) -> list[tuple[int, list[int | str], int]]:
    """For each leaf of the pointee: the storage leaf, its axes' strides for the pointer's indices, and the
    size of the part it points to."""
    out = []
    shapes = leaf_types(p.storage.type)
    for k in range(len(leaf_types(p.type))):
        shape = shapes[p.leaf + k].shape
        n = len(p.indices)
        strides = [_stride(shape, a) for a in range(n)]
        out.append((p.leaf + k, strides, _stride(shape, n - 1) if n else _size(shape)))
    return out


def _stride(shape: tuple[int, ...], axis: int) -> int:
    size = 1
    for s in shape[axis + 1:]:
        size *= s
    return size


def _size(shape: tuple[int, ...]) -> int:
    return _stride(shape, -1)


def _offsets(p: Pointer, strides: list[int]) -> tuple[int, list[tuple[str, int, int]]]:
    """The static offset and the dynamic terms (register, stride, count) of a pointer's indices."""
    static, dynamic = 0, []
    shapes = leaf_types(p.storage.type)[p.leaf].shape
    for idx, stride, count in zip(p.indices, strides, shapes):
        if isinstance(idx, int):
            static += idx * stride
        else:
            dynamic.append((idx, stride, count))
    return static, dynamic


def _read(g: Generator, p: Pointer) -> list[list[str]]:
    """Registers holding the pointee's current value (copied: the variable may change later)."""
    out = []
    for leaf, strides, size in _elements(g, p):
        static, dynamic = _offsets(Pointer(p.storage, leaf, p.indices, p.type), strides)
        regs = []
        kind = leaf_types(p.storage.type)[leaf].kind
        if p.storage.arrays and p.storage.row == "0" and not dynamic:
            # A uniform read at a constant place: a register loaded once, before the invocations' loop, so
            # that LLVM hoists what is computed from uniforms alone (mP * mV * mM) out of it.
            for j in range(size):
                regs.append(f"{p.storage.arrays[leaf]}_{static + j}")
                g.uniform_loads.add((p.storage.arrays[leaf], static + j))
        elif p.storage.arrays or not dynamic:
            offset = " + ".join([str(static)] + [f"{r} * {s}" for r, s, _ in dynamic])
            for j in range(size):
                reg = g.name("l")
                g.kinds[reg] = kind
                g.emit(f"{reg} = {p.storage.element(leaf, f'{offset} + {j}' if dynamic else static + j)}")
                if p.storage.arrays and p.storage.row == "i" and not dynamic:
                    g.loaded[reg] = (int(p.storage.arrays[leaf][1:]), leaf_types(p.storage.type)[leaf].size,
                                     static + j)
                regs.append(reg)
        else:
            regs = [g.name("l") for _ in range(size)]
            g.registers += [(r, kind) for r in regs]
            g.kinds.update((r, kind) for r in regs)
            _dynamic(g, p.storage, leaf, static, dynamic, size,
                     lambda base, leaf=leaf, regs=regs: [f"{r} = {p.storage.element(leaf, base + j)}"
                                                          for j, r in enumerate(regs)])
        out.append(regs)
    return out


def _dynamic(g: Generator, storage, leaf: int, static: int, dynamic, size: int, lines) -> None:
    """An if-chain over every value the dynamic indices can take (register storage has no addresses)."""
    choices = list(product(*[range(count) for _, _, count in dynamic]))
    if len(choices) * size > DYNAMIC_LIMIT:
        raise NotCompiled(f"dynamic indexing into a local array of {len(choices) * size} components not compiled")
    for n, choice in enumerate(choices):
        cond = " and ".join(f"{r} == {c}" for (r, _, _), c in zip(dynamic, choice))
        g.emit(f"{'if' if n == 0 else 'elif'} {cond}:")
        base = static + sum(c * s for (_, s, _), c in zip(dynamic, choice))
        for line in lines(base):
            g.emit(f"    {line}")


def _write(g: Generator, p: Pointer, value: Value) -> None:
    if p.storage.arrays:
        raise NotCompiled("a store to an input or uniform not compiled")
    for (leaf, strides, size), source in zip(_elements(g, p), value.leaves):
        static, dynamic = _offsets(Pointer(p.storage, leaf, p.indices, p.type), strides)
        if not dynamic:
            for j in range(size):
                g.emit(f"{p.storage.element(leaf, static + j)} = {source[j]}")
        else:
            _dynamic(g, p.storage, leaf, static, dynamic, size,
                     lambda base, leaf=leaf, source=source, size=size: [
                         f"{p.storage.element(leaf, base + j)} = {source[j]}" for j in range(size)])


def _pointer(g: Generator, inst, vid: int) -> Pointer:
    p = inst.values.get(vid)
    if not isinstance(p, Pointer):
        raise NotCompiled("a pointer the kernel does not know (unstructured control flow)")
    return p


def _load(g: Generator, inst, ins) -> None:
    sampler = inst.values.get(ins.operands[0])
    if isinstance(sampler, SamplerVariable):          # its texture is read where the kernel splits
        inst.values[ins.result] = sampler
        return
    p = _pointer(g, inst, ins.operands[0])
    inst.values[ins.result] = Value(p.type, _read(g, p))


def _store(g: Generator, inst, ins) -> None:
    _write(g, _pointer(g, inst, ins.operands[0]), g.value(inst, ins.operands[1]))


def _access_chain(g: Generator, inst, ins) -> None:
    sampler = inst.values.get(ins.operands[0])
    if isinstance(sampler, SamplerVariable):         # an element of an array of samplers
        steps = tuple(("constant", _constant_index(g, vid)) if vid in g.module.constant_ops else ("dynamic", vid)
                      for vid in ins.operands[1:])
        inst.values[ins.result] = SamplerVariable(sampler.variable, sampler.indices + steps)
        return
    base = _pointer(g, inst, ins.operands[0])
    if _struct_sampler(g, inst, ins, base):
        return
    t, leaf, indices = base.type, base.leaf, list(base.indices)
    for vid in ins.operands[1:]:
        if t.kind == "struct":
            member = _constant_index(g, vid)
            leaf += sum(len(leaf_types(m)) for m in t.members[:member])
            t = t.members[member]
        else:
            count = t.count
            indices.append(_index(g, inst, vid, count))
            t = t.element  # type: ignore[assignment]
    inst.values[ins.result] = Pointer(base.storage, leaf, tuple(indices), t)


def _struct_sampler(g: Generator, inst, ins, base: Pointer) -> bool:
    """An access chain to a sampler in a struct uniform: a SamplerVariable with its member path and array
    indices (the executor's Pointer split, members and the rest), for the split to read. Whether it was."""
    t, members, steps = base.type, [], []
    for vid in ins.operands[1:]:
        if t.kind == "struct":
            members.append(_constant_index(g, vid))
            t = t.members[members[-1]]
        else:
            steps.append(("constant", _constant_index(g, vid)) if vid in g.module.constant_ops else ("dynamic", vid))
            t = t.element  # type: ignore[assignment]
    if not _is_sampler(t):
        return False
    variable = next((v for v, p in g.globals.items() if p.storage is base.storage), None)
    if variable is None or base.indices or base.leaf or base.type is not g.module.variables[variable].type:
        raise NotCompiled("a sampler reached through a pointer to part of a struct not compiled")
    inst.values[ins.result] = SamplerVariable(variable, tuple(steps), tuple(members))
    return True


def _constant_index(g: Generator, vid: int) -> int:
    from pipeline.glsl.executor.execution import constant_values

    value = constant_values(g.module).get(vid)
    if value is None:
        raise NotCompiled("a struct member chosen at run time")
    return int(value[0])


def _index(g: Generator, inst, vid: int, count: int) -> int | str:
    """A constant index (checked in range), or a register holding the clamped dynamic one."""
    from pipeline.glsl.executor.execution import constant_values

    if vid in g.module.constant_ops:
        k = int(constant_values(g.module)[vid][0])
        if not 0 <= k < count:
            raise NotCompiled("a constant index out of range")
        return k
    reg = g.name("x")
    g.kinds[reg] = "x"
    g.emit(f"{reg} = index({g.scalars(inst, vid)[0]}, {count})")
    return reg


def _extract_path(t: Type, value: Value, path: list[int]) -> Value:
    """CompositeExtract with literal indices: struct steps pick leaves, others index the leaves' axes."""
    first, count = 0, len(value.leaves)
    indices: list[int] = []
    for k in path:
        if t.kind == "struct":
            first += sum(len(leaf_types(m)) for m in t.members[:k])
            count = len(leaf_types(t.members[k]))
            t = t.members[k]
        else:
            indices.append(k)
            t = t.element  # type: ignore[assignment]
    out = []
    whole = leaf_types(value.type)
    for leaf in range(first, first + count):
        shape = whole[leaf].shape
        static = sum(i * _stride(shape, a) for a, i in enumerate(indices))
        size = _stride(shape, len(indices) - 1) if indices else _size(shape)
        out.append(value.leaves[leaf][static:static + size])
    return Value(t, out)


def _composite_extract(g: Generator, inst, ins) -> None:
    v = g.value(inst, ins.operands[0])
    inst.values[ins.result] = _extract_path(v.type, v, list(ins.operands[1:]))


def _composite_insert(g: Generator, inst, ins) -> None:
    obj, composite = g.value(inst, ins.operands[0]), g.value(inst, ins.operands[1])
    reg = g.fresh(composite.type, f"s{inst.number}x{ins.result}")
    g.assign(reg, composite)
    part = _extract_path(reg.type, reg, list(ins.operands[2:]))
    g.assign(part, obj)
    inst.values[ins.result] = reg


def _composite_construct(g: Generator, inst, ins) -> None:
    t = _rtype(g, ins)
    parts = [g.value(inst, i) for i in ins.operands]
    if t.kind == "struct":
        inst.values[ins.result] = Value(t, [leaf for p in parts for leaf in p.leaves])
    elif t.kind in ("vector", "matrix") or (t.kind == "array" and not any(m.type.kind == "struct" for m in parts)
                                            and len(leaf_types(t)) == 1):
        inst.values[ins.result] = Value(t, [[e for p in parts for e in p.leaves[0]]])
    else:      # an array of structs: leaf by leaf, the elements' leaves stacked
        inst.values[ins.result] = Value(t, [[e for p in parts for e in p.leaves[k]]
                                            for k in range(len(parts[0].leaves))])


def _copy(g: Generator, inst, ins) -> None:
    inst.values[ins.result] = g.value(inst, ins.operands[0])


def _shuffle(g: Generator, inst, ins) -> None:
    both = g.scalars(inst, ins.operands[0]) + g.scalars(inst, ins.operands[1])
    picks = [0 if c == 0xFFFFFFFF else int(c) for c in ins.operands[2:]]
    inst.values[ins.result] = Value(_rtype(g, ins), [[both[c] for c in picks]])


def _extract_dynamic(g: Generator, inst, ins) -> None:
    v = g.scalars(inst, ins.operands[0])
    idx = _index(g, inst, ins.operands[1], len(v))
    t = _rtype(g, ins)
    if isinstance(idx, int):
        inst.values[ins.result] = Value(t, [[v[idx]]])
        return
    reg = g.fresh(t, f"s{inst.number}x{ins.result}")
    for c, comp in enumerate(v):
        g.emit(f"{'if' if c == 0 else 'elif'} {idx} == {c}:")
        g.emit(f"    {reg.leaves[0][0]} = {comp}")
    inst.values[ins.result] = reg


def _insert_dynamic(g: Generator, inst, ins) -> None:
    vec, comp = g.value(inst, ins.operands[0]), g.scalars(inst, ins.operands[1])[0]
    idx = _index(g, inst, ins.operands[2], len(vec.leaves[0]))
    reg = g.fresh(vec.type, f"s{inst.number}x{ins.result}")
    g.assign(reg, vec)
    if isinstance(idx, int):
        g.emit(f"{reg.leaves[0][idx]} = {comp}")
    else:
        for c, r in enumerate(reg.leaves[0]):
            g.emit(f"{'if' if c == 0 else 'elif'} {idx} == {c}:")
            g.emit(f"    {r} = {comp}")
    inst.values[ins.result] = reg


def _select(g: Generator, inst, ins) -> None:
    cond = g.value(inst, ins.operands[0]).leaves[0]
    a, b = g.value(inst, ins.operands[1]), g.value(inst, ins.operands[2])
    t = _rtype(g, ins)
    if len(cond) > 1:
        out = [[f"({x} if {c} else {y})" for c, x, y in zip(cond, a.leaves[0], b.leaves[0])]]
    else:
        out = [[f"({x} if {cond[0]} else {y})" for x, y in zip(la, lb)] for la, lb in zip(a.leaves, b.leaves)]
    g.define(inst, ins.result, t, out)


# --- matrices and vectors -------------------------------------------------

def _sum(terms: list[str]) -> str:
    """Products summed left to right, as the executor's accumulations round."""
    acc = terms[0]
    for term in terms[1:]:
        acc = f"({acc} + {term})"
    return acc


def _columns(v: Value) -> list[list[str]]:
    t = v.type
    rows = t.element.count  # type: ignore[union-attr]
    flat = v.leaves[0]
    return [flat[c * rows:(c + 1) * rows] for c in range(t.count)]


def _vector_times_scalar(g: Generator, inst, ins) -> None:
    v, s = g.scalars(inst, ins.operands[0]), g.scalars(inst, ins.operands[1])[0]
    g.define(inst, ins.result, _rtype(g, ins), [[f"{x} * {s}" for x in v]])


def _matrix_times_scalar(g: Generator, inst, ins) -> None:
    m, s = g.value(inst, ins.operands[0]).leaves[0], g.scalars(inst, ins.operands[1])[0]
    g.define(inst, ins.result, _rtype(g, ins), [[f"{x} * {s}" for x in m]])


def _mat_vec(cols: list[list[str]], v: list[str]) -> list[str]:
    return [_sum([f"{cols[c][r]} * {v[c]}" for c in range(len(cols))]) for r in range(len(cols[0]))]


def _dot(a: list[str], b: list[str]) -> str:
    return _sum([f"{x} * {y}" for x, y in zip(a, b)])


def _matrix_times_vector(g: Generator, inst, ins) -> None:
    cols = _columns(g.value(inst, ins.operands[0]))
    g.define(inst, ins.result, _rtype(g, ins), [_mat_vec(cols, g.scalars(inst, ins.operands[1]))])


def _vector_times_matrix(g: Generator, inst, ins) -> None:
    v, cols = g.scalars(inst, ins.operands[0]), _columns(g.value(inst, ins.operands[1]))
    g.define(inst, ins.result, _rtype(g, ins), [[_dot(v, col) for col in cols]])


def _matrix_times_matrix(g: Generator, inst, ins) -> None:
    a, b = _columns(g.value(inst, ins.operands[0])), _columns(g.value(inst, ins.operands[1]))
    g.define(inst, ins.result, _rtype(g, ins), [[e for col in b for e in _mat_vec(a, col)]])


def _outer_product(g: Generator, inst, ins) -> None:
    a, b = g.scalars(inst, ins.operands[0]), g.scalars(inst, ins.operands[1])
    g.define(inst, ins.result, _rtype(g, ins), [[f"{bj} * {ai}" for bj in b for ai in a]])


def _op_dot(g: Generator, inst, ins) -> None:
    g.define(inst, ins.result, _rtype(g, ins), [[_dot(g.scalars(inst, ins.operands[0]),
                                                      g.scalars(inst, ins.operands[1]))]])


def _transpose(g: Generator, inst, ins) -> None:
    cols = _columns(g.value(inst, ins.operands[0]))
    inst.values[ins.result] = Value(_rtype(g, ins), [[cols[c][r] for r in range(len(cols[0]))
                                                      for c in range(len(cols))]])


def _any(g: Generator, inst, ins) -> None:
    g.define(inst, ins.result, _rtype(g, ins), [["(" + " or ".join(g.scalars(inst, ins.operands[0])) + ")"]])


def _all(g: Generator, inst, ins) -> None:
    g.define(inst, ins.result, _rtype(g, ins), [["(" + " and ".join(g.scalars(inst, ins.operands[0])) + ")"]])


def _wide(g: Generator, inst, ins) -> None:
    """uaddCarry, usubBorrow, umulExtended, imulExtended: {low word, high word} structs."""
    t = _rtype(g, ins)
    a, b = g.scalars(inst, ins.operands[0]), g.scalars(inst, ins.operands[1])
    k0, k1 = scalar_kind(t.members[0]), scalar_kind(t.members[1])
    low, high = [], []
    for x, y in zip(a, b):
        if ins.name == "OpIAddCarry":
            s = f"(U64(U32({x})) + U64(U32({y})))"
            low.append(f"{_CAST[k0]}({s} & U64(0xFFFFFFFF))")
            high.append(f"{_CAST[k1]}({s} >> U64(32))")
        elif ins.name == "OpISubBorrow":
            low.append(f"{_CAST[k0]}(I64(U32({x})) - I64(U32({y})))")
            high.append(f"{_CAST[k1]}(U32({x}) < U32({y}))")
        elif ins.name == "OpUMulExtended":
            p = f"(U64(U32({x})) * U64(U32({y})))"
            low.append(f"{_CAST[k0]}({p} & U64(0xFFFFFFFF))")
            high.append(f"{_CAST[k1]}({p} >> U64(32))")
        else:
            p = f"(I64(I32({x})) * I64(I32({y})))"
            low.append(f"{_CAST[k0]}({p} & I64(0xFFFFFFFF))")
            high.append(f"{_CAST[k1]}({p} >> I64(32))")
    g.define(inst, ins.result, t, [low, high])


# --- GLSL.std.450 ---------------------------------------------------------

def _expand(v: list[str], n: int) -> list[str]:
    return v * n if len(v) == 1 else v


def _std450(g: Generator, inst, ins) -> None:
    set_name = g.module.ext_sets[ins.operands[0]]
    if set_name != "GLSL.std.450":
        raise NotCompiled(f"extended instruction set {set_name} not compiled")
    name = g.std450.get(ins.operands[1], str(ins.operands[1]))
    ids = ins.operands[2:]
    t = _rtype(g, ins)
    kind = scalar_kind(t) if t.kind != "struct" else "f"
    args = [g.value(inst, i) for i in ids] if name not in ("Modf", "Frexp") else [g.value(inst, ids[0])]
    comps = [a.leaves[0] for a in args]
    width = max(len(c) for c in comps)
    comps = [_expand(c, width) for c in comps]
    cast = _CAST[kind]
    if name == "Pow":                     # NIR's rewrites of a constant operand (transcendental.pow_rewrites)
        rewrites = pow_rewrites(*constant_operands(g.module, ids), width)
        g.define(inst, ins.result, t, [[_POW[r](x, y) for r, x, y in zip(rewrites, *comps)]])
        return
    precise = name == "Fma" and "NoContraction" in g.module.decorations.get(ins.result, {})
    simple = _fma_once if precise else _SIMPLE.get(name)   # precise: one rounding (GLSL 4.60, 8.3)
    if simple is not None:
        g.define(inst, ins.result, t, [[simple(*(c[i] for c in comps)) if kind == "f" else
                                        f"{cast}({simple(*(c[i] for c in comps))})" for i in range(width)]])
        return
    if name in LOOP_INDEX and name not in ("Modf", "Frexp"):
        out = [_loop(g, name, [c[i] for c in comps])[0] for i in range(width)]
        g.define(inst, ins.result, t, [out])
        return
    if name in ("Modf", "Frexp", "ModfStruct", "FrexpStruct"):
        loop = name.replace("Struct", "")
        pairs = [_loop(g, loop, [x], "ff" if loop == "Modf" else "fi") for x in comps[0]]
        first, second = [p[0] for p in pairs], [p[1] for p in pairs]
        if name.endswith("Struct"):
            g.define(inst, ins.result, t, [first, second])
        else:
            p = _pointer(g, inst, ids[1])
            _write(g, p, Value(p.type, [second]))
            g.define(inst, ins.result, t, [first])
        return
    vector = _VECTOR.get(name)
    if vector is not None:
        g.define(inst, ins.result, t, [vector(g, *[a.leaves[0] for a in args])])
        return
    raise NotCompiled(f"GLSL.std.450 {name} not compiled")


_SIMPLE = {
    "Round": lambda x: f"np.rint({x})", "RoundEven": lambda x: f"np.rint({x})", "Trunc": lambda x: f"np.trunc({x})",
    "FAbs": lambda x: f"abs({x})", "SAbs": lambda x: f"abs(I64({x}))", "FSign": lambda x: f"fsign({x})",
    "SSign": lambda x: f"ssign({x})", "Floor": lambda x: f"np.floor({x})", "Ceil": lambda x: f"np.ceil({x})",
    "Fract": lambda x: f"({x} - np.floor({x}))",
    "Radians": lambda x: f"({x} * RADIANS)", "Degrees": lambda x: f"({x} * DEGREES)",
    "Sqrt": lambda x: f"np.sqrt({x})", "InverseSqrt": lambda x: f"(ONE / np.sqrt({x}))",
    "FMin": lambda a, b: f"fmin({a}, {b})", "FMax": lambda a, b: f"fmax({a}, {b})",
    "UMin": lambda a, b: f"min(U32({a}), U32({b}))", "UMax": lambda a, b: f"max(U32({a}), U32({b}))",
    "SMin": lambda a, b: f"min(I32({a}), I32({b}))", "SMax": lambda a, b: f"max(I32({a}), I32({b}))",
    "FClamp": lambda x, lo, hi: f"fmin(fmax({x}, {lo}), {hi})",
    "UClamp": lambda x, lo, hi: f"min(max(U32({x}), U32({lo})), U32({hi}))",
    "SClamp": lambda x, lo, hi: f"min(max(I32({x}), I32({lo})), I32({hi}))",
    "FMix": lambda x, y, a: f"({x} * (ONE - {a}) + {y} * {a})",
    "Step": lambda e, x: f"(ZERO if {x} < {e} else ONE)",
    "SmoothStep": lambda e0, e1, x: f"smoothstep({e0}, {e1}, {x})",
    "Fma": lambda a, b, c: f"({a} * {b} + {c})",
    "FindILsb": lambda x: f"find_lsb({x})", "FindUMsb": lambda x: f"find_umsb({x})",
    "FindSMsb": lambda x: f"find_smsb({x})",
    "Exp2": lambda x: f"fexp2({x})", "Log2": lambda x: f"flog2({x})", "Exp": lambda x: f"fexp({x})",
    "Log": lambda x: f"flog({x})",
}
# pow(x, y) per component as transcendental.pow_rewrites decides it.
_POW = {"pow": lambda x, y: f"fpow({x}, {y})", "x": lambda x, y: x, "x * x": lambda x, y: f"({x} * {x})",
        "(x * x) * (x * x)": lambda x, y: f"(({x} * {x}) * ({x} * {x}))", "exp2(y)": lambda x, y: f"fexp2({y})"}


def _fma_once(a: str, b: str, c: str) -> str:
    return f"fma_once({a}, {b}, {c})"


def _length(v: list[str]) -> str:
    return f"abs({v[0]})" if len(v) == 1 else f"np.sqrt({_dot(v, v)})"


def _v_length(g, x):
    return [_length(x)]


def _v_distance(g, a, b):
    d = [g.name("d") for _ in a]
    for r, x, y in zip(d, a, b):
        g.emit(f"{r} = {x} - {y}")
    return [_length(d)]


def _v_cross(g, a, b):
    return [f"({a[1]} * {b[2]} - {b[1]} * {a[2]})", f"({a[2]} * {b[0]} - {b[2]} * {a[0]})",
            f"({a[0]} * {b[1]} - {b[0]} * {a[1]})"]


def _v_normalize(g, x):
    if len(x) == 1:
        return [f"fsign({x[0]})"]
    r = g.name("n")
    g.emit(f"{r} = ONE / {_length(x)}")
    return [f"{c} * {r}" for c in x]


def _v_faceforward(g, n, i, nref):
    d = _dot(nref, i)
    return [f"({c} if {d} < ZERO else -{c})" for c in n]


def _v_reflect(g, i, n):
    r = g.name("d")
    g.emit(f"{r} = TWO * {_dot(n, i)}")
    return [f"{x} - {r} * {y}" for x, y in zip(i, n)]


def _v_refract(g, i, n, eta):
    e = eta[0]
    d, k, s = g.name("d"), g.name("k"), g.name("s")
    g.emit(f"{d} = {_dot(n, i)}")
    g.emit(f"{k} = ONE - {e} * {e} * (ONE - {d} * {d})")
    g.emit(f"{s} = {e} * {d} + np.sqrt(max({k}, ZERO) if not np.isnan({k}) else {k})")
    return [f"(ZERO if {k} < ZERO else {e} * {x} - {s} * {y})" for x, y in zip(i, n)]


def _pack(g, x, kind: str, bits: int):
    count = 32 // bits
    if kind == "unorm":
        parts = [f"pack_unorm({c}, {(1 << bits) - 1})" for c in x[:count]]
    else:
        parts = [f"pack_snorm({c}, {(1 << (bits - 1)) - 1}, {bits})" for c in x[:count]]
    acc = "U32(0)"
    for k, p in enumerate(parts):
        acc = f"({acc} | shl({p}, {bits * k}))"
    return [acc]


def _unpack(g, p, kind: str, bits: int):
    fn = "unpack_unorm" if kind == "unorm" else "unpack_snorm"
    return [f"{fn}({p[0]}, {bits * k}, {bits})" for k in range(32 // bits)]


_VECTOR = {
    "Length": _v_length, "Distance": _v_distance, "Cross": _v_cross, "Normalize": _v_normalize,
    "FaceForward": _v_faceforward, "Reflect": _v_reflect, "Refract": _v_refract,
    "PackUnorm4x8": lambda g, x: _pack(g, x, "unorm", 8), "PackSnorm4x8": lambda g, x: _pack(g, x, "snorm", 8),
    "PackUnorm2x16": lambda g, x: _pack(g, x, "unorm", 16), "PackSnorm2x16": lambda g, x: _pack(g, x, "snorm", 16),
    "UnpackUnorm4x8": lambda g, p: _unpack(g, p, "unorm", 8), "UnpackSnorm4x8": lambda g, p: _unpack(g, p, "snorm", 8),
    "UnpackUnorm2x16": lambda g, p: _unpack(g, p, "unorm", 16),
    "UnpackSnorm2x16": lambda g, p: _unpack(g, p, "snorm", 16),
}


# --- calls, derivatives ---------------------------------------------------

def _function_call(g: Generator, inst, ins) -> None:
    fn = g.module.functions[ins.operands[0]]
    args = [inst.values[i] for i in ins.operands[1:]]
    result = g.inline(fn, args)
    if result is not None:
        inst.values[ins.result] = result


def _derivative(g: Generator, inst, ins) -> None:
    """dFdx, dFdy, fwidth as the executor takes them (pipeline.simd.quads): in quads (Q), the value's
    difference across the invocation's row (x) or column (y) of its 2x2 quad, each of the four computed
    again from that invocation's inputs; 0 outside quads. Only values made from inputs and uniforms alone
    are recomputed, which do not depend on control flow, as the executor's do not (it computes every lane)."""
    g.derivatives = True
    t = _rtype(g, ins)
    width = len(g.scalars(inst, ins.operands[0]))
    seen: dict[int, object] = {}
    try:
        varying = quad_tree(g, inst, ins.operands[0], seen)
    except NotCompiled:                        # taken by the executor, where every invocation reaches it
        g.split(inst, ins, [ins.operands[0]], None,
                "a derivative of a value not computed from inputs and uniforms alone", True)
        return
    out = g.fresh(t, f"s{inst.number}x{ins.result}")
    if not varying:                      # the same for the whole quad: the executor's zeros
        g.assign(out, Value(t, [["ZERO"] * width]))
        inst.values[ins.result] = out
        return
    g.emit("if Q:")
    g.depth += 1
    lanes = []
    for j in range(4):
        lane = Instance(g.instances, inst.fn, dict(g.constants))
        g.instances += 1
        for vid, p in g.globals.items():
            if p.storage.arrays and p.storage.row == "i":
                p = Pointer(Storage(p.storage.type, arrays=p.storage.arrays, row=f"(qb + {j})"), p.leaf, p.indices,
                            p.type)
            lane.values[vid] = p
        for definition in seen.values():
            if definition is not None:
                g.instruction(lane, definition)
        lanes.append(lane.values[ins.operands[0]].leaves[0])
    kind = ins.name[2:].replace("Fine", "").replace("Coarse", "")
    for c, r in enumerate(out.leaves[0]):
        v = [lane[c] for lane in lanes]
        dx = f"(({v[1]} - {v[0]}) if qp < 2 else ({v[3]} - {v[2]}))"
        dy = f"(({v[2]} - {v[0]}) if (qp & 1) == 0 else ({v[3]} - {v[1]}))"
        g.emit(f"{r} = {dx if kind == 'DPdx' else dy if kind == 'DPdy' else f'abs({dx}) + abs({dy})'}")
    g.depth -= 1
    g.emit("else:")
    for r in out.leaves[0]:
        g.emit(f"    {r} = ZERO")
    inst.values[ins.result] = out


def _undef(g: Generator, inst, ins) -> None:
    t = _rtype(g, ins)
    g.define(inst, ins.result, t, [["ZERO" if leaf.kind == "f" else f"{_CAST[leaf.kind]}(0)"] * leaf.size
                                   for leaf in leaf_types(t)])


HANDLERS = {
    **{op: _binary for op in BINARY}, **{op: _unary for op in UNARY},
    **{op: _convert for op in ("OpConvertFToS", "OpConvertFToU", "OpConvertSToF", "OpConvertUToF", "OpBitcast")},
    "OpFRem": _frem,
    "OpBitFieldSExtract": _ternary("bitfield_sextract"), "OpBitFieldUExtract": _ternary("bitfield_uextract"),
    "OpBitFieldInsert": _ternary("bitfield_insert"),
    "OpCopyObject": _copy, "OpCopyLogical": _copy,
    "OpLoad": _load, "OpStore": _store, "OpAccessChain": _access_chain, "OpInBoundsAccessChain": _access_chain,
    "OpCompositeConstruct": _composite_construct, "OpCompositeExtract": _composite_extract,
    "OpCompositeInsert": _composite_insert, "OpVectorShuffle": _shuffle,
    "OpVectorExtractDynamic": _extract_dynamic, "OpVectorInsertDynamic": _insert_dynamic, "OpSelect": _select,
    "OpVectorTimesScalar": _vector_times_scalar, "OpMatrixTimesScalar": _matrix_times_scalar,
    "OpMatrixTimesVector": _matrix_times_vector, "OpVectorTimesMatrix": _vector_times_matrix,
    "OpMatrixTimesMatrix": _matrix_times_matrix, "OpOuterProduct": _outer_product, "OpDot": _op_dot,
    "OpTranspose": _transpose, "OpAny": _any, "OpAll": _all,
    "OpIAddCarry": _wide, "OpISubBorrow": _wide, "OpUMulExtended": _wide, "OpSMulExtended": _wide,
    "OpExtInst": _std450, "OpFunctionCall": _function_call, "OpUndef": _undef,
    **{f"Op{name}{form}": _derivative for name in ("DPdx", "DPdy", "Fwidth") for form in ("", "Fine", "Coarse")},
}

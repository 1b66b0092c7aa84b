"""A SPIR-V module as plain records: types, constants, variables, functions.

Built once per shader from the decoded instructions. Every value has a type
here; the executor (``executor.py``) gives each type its NumPy shape.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pipeline.errors import PipelineError
from pipeline.glsl.frontend.grammar import Instruction


class UnsupportedInstruction(PipelineError, NotImplementedError):
    """The shader uses an instruction the executor does not implement; names it and the GLSL line."""


@dataclass(frozen=True)
class ImageType:
    """OpTypeImage's operands: the GLSL sampler it is (sampler2D, isampler3D, sampler2DShadow...)."""

    dim: str                             # "1D", "2D", "3D", "Cube", "Rect", "Buffer"
    depth: bool                          # a shadow sampler
    arrayed: bool
    multisampled: bool
    sampled_kind: str                    # "float", "int", "uint"

    @property
    def target(self) -> str:
        """The pipeline.Texture target this image reads."""
        return {"1D": "1d", "2D": "2d", "3D": "3d", "Cube": "cube", "Rect": "rect", "Buffer": "buffer"}[self.dim] + (
            "_array" if self.arrayed else "")

    @property
    def glsl(self) -> str:
        prefix = {"float": "", "int": "i", "uint": "u"}[self.sampled_kind]
        dim = "2DRect" if self.dim == "Rect" else self.dim
        return (f"{prefix}sampler{dim}{'MS' if self.multisampled else ''}{'Array' if self.arrayed else ''}"
                f"{'Shadow' if self.depth else ''}")


@dataclass(frozen=True, eq=False)
class Type:
    """A SPIR-V type. ``kind`` is one of void, bool, int, float, vector, matrix, array, struct, pointer, function."""

    id: int
    kind: str
    width: int = 0
    signed: bool = False
    element: Type | None = None          # vector component, matrix column, array element, pointee
    count: int = 0                       # vector size, matrix columns, array length
    members: tuple[Type, ...] = ()
    storage: str = ""                    # pointer storage class
    name: str = ""
    image: ImageType | None = None       # kind "image" or "sampled_image": what the image is

    @property
    def dtype(self) -> np.dtype:
        """The NumPy dtype of this type's scalars."""
        t = self
        while t.kind in ("vector", "matrix", "array"):
            t = t.element  # type: ignore[assignment]
        if t.kind == "float":
            return np.dtype(np.float32)
        if t.kind == "int":
            return np.dtype(np.int32 if t.signed else np.uint32)
        if t.kind == "bool":
            return np.dtype(np.bool_)
        if t.image is not None:              # a sampler's value is the Texture bound to it
            return np.dtype(object)
        raise PipelineError(f"type {t.kind} has no scalar dtype")

    @property
    def shape(self) -> tuple[int, ...]:
        """Per-invocation shape of a non-struct value: () scalar, (n,) vector, (cols, rows) matrix."""
        if self.kind in ("bool", "int", "float") or self.image is not None:
            return ()
        if self.kind == "vector":
            return (self.count,)
        if self.kind == "matrix":
            return (self.count,) + self.element.shape  # type: ignore[union-attr]
        if self.kind == "array":
            return (self.count,) + self.element.shape  # type: ignore[union-attr]
        raise PipelineError(f"type {self.kind} has no array shape")

    @property
    def glsl(self) -> str:
        """The GLSL spelling of the type, for messages and interfaces."""
        scalar = {"float": "float", "bool": "bool"}
        if self.kind in scalar:
            return scalar[self.kind]
        if self.kind == "int":
            return "int" if self.signed else "uint"
        if self.kind == "vector":
            prefix = {"float": "", "bool": "b", "int": "i" if self.element.signed else "u"}[self.element.kind]  # type: ignore[union-attr]
            return f"{prefix}vec{self.count}"
        if self.kind == "matrix":
            rows = self.element.count  # type: ignore[union-attr]
            return f"mat{self.count}" if rows == self.count else f"mat{self.count}x{rows}"
        if self.kind == "array":                # outermost first: float a[2][3] is float[2][3]
            counts, t = [], self
            while t.kind == "array":
                counts.append(t.count)
                t = t.element  # type: ignore[assignment]
            return t.glsl + "".join(f"[{c}]" for c in counts)
        if self.kind == "struct":
            return self.name or "struct"
        if self.image is not None:
            return self.image.glsl
        return self.kind


@dataclass
class Variable:
    """A module-scope OpVariable: its pointee type, storage class, name and decorations."""

    id: int
    type: Type
    storage: str
    name: str
    decorations: dict[str, list[Any]]
    initializer: int | None = None


@dataclass
class Block:
    """A basic block: its phis and body, its merge instruction (if a header) and terminator."""

    label: int
    body: list[Instruction] = field(default_factory=list)
    merge: Instruction | None = None
    terminator: Instruction | None = None

    @property
    def successors(self) -> list[int]:
        t = self.terminator
        if t is None:
            return []
        if t.name == "OpBranch":
            return [t.operands[0]]
        if t.name == "OpBranchConditional":
            return [t.operands[1], t.operands[2]]
        if t.name == "OpSwitch":
            return [t.operands[1]] + [target for _, target in t.operands[2:]]
        return []


@dataclass
class Function:
    """A function: parameters, blocks in reverse post-order, and its loops' bodies."""

    id: int
    name: str
    return_type: Type
    params: list[tuple[int, Type]]
    blocks: dict[int, Block]
    order: list[int] = field(default_factory=list)
    loop_body: dict[int, list[int]] = field(default_factory=dict)   # header -> blocks of the loop, in order
    local_vars: list[Instruction] = field(default_factory=list)

    def analyse(self) -> None:
        """Compute the reverse post-order and, for each loop header, the blocks of its loop."""
        entry = next(iter(self.blocks))
        seen: set[int] = set()
        post: list[int] = []
        stack = [(entry, iter(self.blocks[entry].successors))]
        seen.add(entry)
        while stack:
            label, it = stack[-1]
            nxt = next((s for s in it if s not in seen), None)
            if nxt is None:
                post.append(label)
                stack.pop()
            else:
                seen.add(nxt)
                stack.append((nxt, iter(self.blocks[nxt].successors)))
        self.order = post[::-1]
        position = {label: i for i, label in enumerate(self.order)}
        for label in self.order:
            merge = self.blocks[label].merge
            if merge is None or merge.name != "OpLoopMerge":
                continue
            merge_block = merge.operands[0]
            body = {label}
            todo = [s for s in self.blocks[label].successors if s != merge_block]
            while todo:
                b = todo.pop()
                if b in body or b == merge_block:
                    continue
                body.add(b)
                todo.extend(s for s in self.blocks[b].successors if s != label)
            self.loop_body[label] = sorted(body, key=position.__getitem__)


@dataclass
class Module:
    """Everything the executor needs from one SPIR-V module."""

    types: dict[int, Type]
    constant_ops: dict[int, Instruction]      # id -> the instruction that defines the constant
    variables: dict[int, Variable]
    functions: dict[int, Function]
    names: dict[int, str]
    member_names: dict[tuple[int, int], str]
    decorations: dict[int, dict[str, list[Any]]]
    member_decorations: dict[tuple[int, int], dict[str, list[Any]]]
    entry_point: int
    execution_model: str
    interface: list[int]
    execution_modes: dict[str, list[Any]]
    ext_sets: dict[int, str]
    sources: dict[int, str]                   # OpString id -> file name
    value_types: dict[int, Type] = field(default_factory=dict)   # every result id -> its type


_TYPE_OPS = {"OpTypeVoid", "OpTypeBool", "OpTypeInt", "OpTypeFloat", "OpTypeVector", "OpTypeMatrix",
             "OpTypeArray", "OpTypeStruct", "OpTypePointer", "OpTypeFunction", "OpTypeRuntimeArray",
             "OpTypeImage", "OpTypeSampler", "OpTypeSampledImage"}
_CONSTANT_OPS = {"OpConstant", "OpConstantTrue", "OpConstantFalse", "OpConstantComposite", "OpConstantNull",
                 "OpSpecConstant", "OpSpecConstantTrue", "OpSpecConstantFalse", "OpSpecConstantComposite",
                 "OpSpecConstantOp", "OpUndef"}
_IGNORED = {"OpCapability", "OpExtension", "OpMemoryModel", "OpSource", "OpSourceContinued",
            "OpSourceExtension", "OpModuleProcessed", "OpNop", "OpDecorationGroup"}


def build_module(instructions: list[Instruction]) -> Module:
    """Group decoded instructions into a :class:`Module`, attaching each GLSL line to its instructions."""
    types: dict[int, Type] = {}
    m = Module(types, {}, {}, {}, {}, {}, {}, {}, 0, "", [], {}, {}, {})
    current: Function | None = None
    block: Block | None = None
    line: tuple[str, int] | None = None
    for inst in instructions:
        op = inst.name
        if op == "OpLine":
            line = (m.sources.get(inst.operands[0], "?"), inst.operands[1])
            continue
        if op == "OpNoLine":
            line = None
            continue
        inst.line = line
        if inst.result is not None and inst.result_type is not None and inst.result_type in types:
            m.value_types[inst.result] = types[inst.result_type]
        if op in _IGNORED:
            continue
        if op == "OpString":
            m.sources[inst.result] = inst.operands[0]
        elif op == "OpExtInstImport":
            m.ext_sets[inst.result] = inst.operands[0]
        elif op == "OpEntryPoint":
            m.execution_model = inst.operands[0][0]
            m.entry_point = inst.operands[1]
            m.interface = list(inst.operands[3:])
        elif op == "OpExecutionMode":
            mode, params = inst.operands[1]
            m.execution_modes[mode] = params
        elif op == "OpName":
            m.names[inst.operands[0]] = inst.operands[1]
        elif op == "OpMemberName":
            m.member_names[(inst.operands[0], inst.operands[1])] = inst.operands[2]
        elif op == "OpDecorate":
            name, params = inst.operands[1]
            m.decorations.setdefault(inst.operands[0], {})[name] = params
        elif op == "OpMemberDecorate":
            name, params = inst.operands[2]
            m.member_decorations.setdefault((inst.operands[0], inst.operands[1]), {})[name] = params
        elif op in _TYPE_OPS:
            types[inst.result] = _make_type(inst, types, m.names, m.constant_ops)
        elif op in _CONSTANT_OPS:
            m.constant_ops[inst.result] = inst
        elif op == "OpVariable" and current is None:
            ptr = types[inst.result_type]
            m.variables[inst.result] = Variable(
                inst.result, ptr.element, inst.operands[0][0], m.names.get(inst.result, ""),  # type: ignore[arg-type]
                m.decorations.get(inst.result, {}), inst.operands[1] if len(inst.operands) > 1 else None)
        elif op == "OpFunction":
            ftype = types[inst.operands[1]]
            current = Function(inst.result, m.names.get(inst.result, f"%{inst.result}"),
                               ftype.element, [], {})  # type: ignore[arg-type]
        elif op == "OpFunctionParameter":
            current.params.append((inst.result, types[inst.result_type]))  # type: ignore[union-attr]
        elif op == "OpFunctionEnd":
            current.analyse()  # type: ignore[union-attr]
            m.functions[current.id] = current  # type: ignore[union-attr]
            current = block = None
        elif op == "OpLabel":
            block = Block(inst.result)
            current.blocks[inst.result] = block  # type: ignore[union-attr]
        elif op == "OpVariable":
            current.local_vars.append(inst)  # type: ignore[union-attr]
        elif op in ("OpSelectionMerge", "OpLoopMerge"):
            block.merge = inst  # type: ignore[union-attr]
        elif op in ("OpBranch", "OpBranchConditional", "OpSwitch", "OpReturn", "OpReturnValue",
                    "OpKill", "OpUnreachable", "OpTerminateInvocation"):
            block.terminator = inst  # type: ignore[union-attr]
            line = None
        elif block is not None:
            block.body.append(inst)
        else:
            raise UnsupportedInstruction(f"SPIR-V instruction {op} at module scope is not supported")
    return m


def _make_type(inst: Instruction, types: dict[int, Type], names: dict[int, str],
               constants: dict[int, Instruction]) -> Type:
    op, ops, rid = inst.name, inst.operands, inst.result
    if op == "OpTypeVoid":
        return Type(rid, "void")
    if op == "OpTypeBool":
        return Type(rid, "bool")
    if op == "OpTypeInt":
        if ops[0] != 32:
            raise UnsupportedInstruction(f"{ops[0]}-bit integers are not supported")
        return Type(rid, "int", width=32, signed=bool(ops[1]))
    if op == "OpTypeFloat":
        if ops[0] != 32:
            raise UnsupportedInstruction(f"{ops[0]}-bit floats (GLSL 4.00's double, dvec, dmat) are not supported: "
                                         "use float")
        return Type(rid, "float", width=32)
    if op == "OpTypeVector":
        return Type(rid, "vector", element=types[ops[0]], count=ops[1])
    if op == "OpTypeMatrix":
        return Type(rid, "matrix", element=types[ops[0]], count=ops[1])
    if op == "OpTypeArray":
        length = constants[ops[1]].operands[0][0]   # an OpConstant (or spec constant's default)
        return Type(rid, "array", element=types[ops[0]], count=length)
    if op == "OpTypeStruct":
        return Type(rid, "struct", members=tuple(types[i] for i in ops), name=names.get(rid, ""))
    if op == "OpTypePointer":
        return Type(rid, "pointer", storage=ops[0][0], element=types[ops[1]])
    if op == "OpTypeFunction":
        return Type(rid, "function", element=types[ops[0]], members=tuple(types[i] for i in ops[1:]))
    if op == "OpTypeRuntimeArray":
        raise UnsupportedInstruction("shader storage blocks (buffer { ... }) and runtime-sized arrays are not supported")
    if op == "OpTypeImage":
        dim = ops[1][0]
        sampled = types[ops[0]]
        kind = "float" if sampled.kind == "float" else "int" if sampled.signed else "uint"
        supported = "samplers 1D, 2D, 3D, Cube, 2DRect, Buffer, 1DArray and 2DArray are"
        if dim not in ("1D", "2D", "3D", "Cube", "Rect", "Buffer") or ops[5] == 2:
            raise UnsupportedInstruction(f"images of dimension {dim}{' (image load/store)' if ops[5] == 2 else ''} "
                                         f"are not supported: {supported}")
        image = ImageType(dim, ops[2] == 1, bool(ops[3]), bool(ops[4]), kind)
        if image.multisampled or (image.arrayed and dim not in ("1D", "2D")):
            raise UnsupportedInstruction(f"{image.glsl} is not supported: {supported}")
        return Type(rid, "image", element=sampled, image=image)
    if op == "OpTypeSampledImage":
        return Type(rid, "sampled_image", element=types[ops[0]], image=types[ops[0]].image)
    raise UnsupportedInstruction(f"{op}: separate samplers (Vulkan GLSL) are not supported: use combined "
                                 "sampler uniforms (uniform sampler2D tex)")

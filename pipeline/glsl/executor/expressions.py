"""GLSL-like text for the unnamed values a shader computes, rebuilt from the SPIR-V that computes them.

glslang's debug information names variables and lines, not expressions, so
a trace would otherwise show ``mP * (mV * world)`` only by its result. Each
instruction's text is made from its operands' texts (a variable's name, a
constant's value, an earlier expression): OpMatrixTimesVector of ``mV`` and
``world`` reads ``mV * world``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

from pipeline.glsl.frontend.grammar import Instruction
from pipeline.glsl.frontend.module import Module

INFIX = {
    **dict.fromkeys(("OpFAdd", "OpIAdd"), "+"), **dict.fromkeys(("OpFSub", "OpISub"), "-"),
    **dict.fromkeys(("OpFMul", "OpIMul", "OpVectorTimesScalar", "OpMatrixTimesScalar", "OpMatrixTimesVector",
                     "OpVectorTimesMatrix", "OpMatrixTimesMatrix"), "*"),
    **dict.fromkeys(("OpFDiv", "OpSDiv", "OpUDiv"), "/"), **dict.fromkeys(("OpSMod", "OpUMod", "OpSRem"), "%"),
    **dict.fromkeys(("OpFOrdLessThan", "OpFUnordLessThan", "OpSLessThan", "OpULessThan"), "<"),
    **dict.fromkeys(("OpFOrdGreaterThan", "OpFUnordGreaterThan", "OpSGreaterThan", "OpUGreaterThan"), ">"),
    **dict.fromkeys(("OpFOrdLessThanEqual", "OpFUnordLessThanEqual", "OpSLessThanEqual", "OpULessThanEqual"), "<="),
    **dict.fromkeys(("OpFOrdGreaterThanEqual", "OpFUnordGreaterThanEqual", "OpSGreaterThanEqual",
                     "OpUGreaterThanEqual"), ">="),
    **dict.fromkeys(("OpFOrdEqual", "OpFUnordEqual", "OpIEqual", "OpLogicalEqual"), "=="),
    **dict.fromkeys(("OpFOrdNotEqual", "OpFUnordNotEqual", "OpINotEqual", "OpLogicalNotEqual"), "!="),
    "OpLogicalAnd": "&&", "OpLogicalOr": "||", "OpBitwiseAnd": "&", "OpBitwiseOr": "|", "OpBitwiseXor": "^",
    "OpShiftLeftLogical": "<<", "OpShiftRightLogical": ">>", "OpShiftRightArithmetic": ">>",
}
PREFIX = {"OpFNegate": "-", "OpSNegate": "-", "OpLogicalNot": "!", "OpNot": "~"}
CALLS = {"OpDot": "dot", "OpTranspose": "transpose", "OpFMod": "mod", "OpOuterProduct": "outerProduct",
         "OpConvertSToF": "float", "OpConvertUToF": "float", "OpConvertFToS": "int", "OpConvertFToU": "uint",
         "OpAny": "any", "OpAll": "all", "OpIsNan": "isnan", "OpIsInf": "isinf", "OpDPdx": "dFdx", "OpDPdy": "dFdy"}
# GLSL.std.450's instruction names that are not GLSL's function names lower-cased.
STD450 = {"FAbs": "abs", "SAbs": "abs", "FSign": "sign", "SSign": "sign", "FMin": "min", "UMin": "min",
          "SMin": "min", "FMax": "max", "UMax": "max", "SMax": "max", "FClamp": "clamp", "UClamp": "clamp",
          "SClamp": "clamp", "FMix": "mix", "InverseSqrt": "inversesqrt", "RoundEven": "roundEven",
          "SmoothStep": "smoothstep", "FaceForward": "faceforward", "MatrixInverse": "inverse"}
# Instructions that only move a value about: their text is recorded, their value not listed.
QUIET = {"OpLoad", "OpAccessChain", "OpInBoundsAccessChain", "OpCopyObject", "OpPhi", "OpVariable", "OpUndef"}
_SWIZZLE = "xyzw"


def describe(inst: Instruction, text: Callable[[int], str], module: Module,
             std450: Mapping[int, str]) -> str | None:
    """GLSL-like text of ``inst``'s result, given ``text(id)`` of its operands; None for what has no text."""
    op, ops = inst.name, inst.operands
    if op in INFIX:
        return f"{_operand(text(ops[0]))} {INFIX[op]} {_operand(text(ops[1]))}"
    if op in PREFIX:
        return f"{PREFIX[op]}{_operand(text(ops[0]))}"
    if op in CALLS:
        return f"{CALLS[op]}({', '.join(text(i) for i in ops)})"
    if op in ("OpLoad", "OpCopyObject"):
        return text(ops[0])
    if op in ("OpAccessChain", "OpInBoundsAccessChain"):
        return text(ops[0]) + "".join(f"[{text(i)}]" for i in ops[1:])
    if op == "OpCompositeExtract":
        source = module.value_types.get(ops[0])
        if source is not None and source.kind == "vector" and len(ops) == 2:
            return f"{text(ops[0])}.{_SWIZZLE[ops[1]]}"
        return text(ops[0]) + "".join(f"[{i}]" for i in ops[1:])
    if op == "OpVectorShuffle":
        a, b, lanes = ops[0], ops[1], ops[2:]
        width = getattr(module.value_types.get(a), "count", 4)
        if a == b or all(k < width for k in lanes):
            return f"{text(a)}.{''.join(_SWIZZLE[k] for k in lanes)}"
        return None
    if op == "OpCompositeConstruct":
        t = module.types.get(inst.result_type)
        return f"{t.glsl if t is not None else 'construct'}({', '.join(text(i) for i in ops)})"
    if op == "OpSelect":
        return f"{_operand(text(ops[0]))} ? {_operand(text(ops[1]))} : {_operand(text(ops[2]))}"
    if op == "OpExtInst":
        name = std450.get(ops[1], str(ops[1]))
        name = STD450.get(name, name[:1].lower() + name[1:])
        return f"{name}({', '.join(text(i) for i in ops[2:])})"
    if op == "OpFunctionCall":
        fn = module.functions.get(ops[0])
        name = fn.name if fn is not None else module.names.get(ops[0], "function")
        return f"{name.split('(')[0]}({', '.join(text(i) for i in ops[1:])})"
    return None


def _operand(text: str) -> str:
    """``text`` in parentheses when it is itself an operator expression, so precedence reads right."""
    depth = 0
    for ch in text:
        depth += ch in "(["
        depth -= ch in ")]"
        if ch == " " and depth == 0:
            return f"({text})"
    return text

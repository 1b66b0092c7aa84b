"""The arithmetic, logical, bit and conversion instructions, as NumPy functions.

Each maps operand arrays to the result array, in the result type's dtype:
float32 rounding as in GL, integers wrapping modulo 2^32 as GLSL says.
Keys are SPIR-V opcode names (the grammar's ``opname``).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

Op = Callable[..., np.ndarray]


def _isnan_any(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.isnan(a) | np.isnan(b)


def _sdiv(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Signed division rounding towards zero (C and GLSL), not towards -inf (NumPy)."""
    safe = np.where(b == 0, 1, b)
    q = np.abs(a.astype(np.int64)) // np.abs(safe.astype(np.int64))
    q = np.where((a < 0) != (safe < 0), -q, q)
    return np.where(b == 0, 0, q).astype(np.int32)


def _srem(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Remainder with the sign of the dividend (OpSRem)."""
    return (a.astype(np.int64) - _sdiv(a, b).astype(np.int64) * b).astype(np.int32)


def _smod(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Remainder with the sign of the divisor (OpSMod), NumPy's %."""
    safe = np.where(b == 0, 1, b)
    return np.where(b == 0, 0, np.mod(a, safe)).astype(np.int32)


def _udiv(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    safe = np.where(b == 0, 1, b)
    return np.where(b == 0, 0, a // safe).astype(np.uint32)


def _umod(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    safe = np.where(b == 0, 1, b)
    return np.where(b == 0, 0, a % safe).astype(np.uint32)


def _frem(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Remainder with the sign of the dividend (OpFRem): C's fmod."""
    return np.fmod(a, b)


def _fmod(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """GLSL mod(): x - y * floor(x / y), the sign of the divisor (OpFMod)."""
    return (a - b * np.floor(a / b)).astype(np.float32)


def _shift_amount(base: np.ndarray, shift: np.ndarray) -> np.ndarray:
    return (shift.astype(np.uint32) & np.uint32(31)).astype(base.dtype)


def _shl(base: np.ndarray, shift: np.ndarray) -> np.ndarray:
    return np.left_shift(base, _shift_amount(base, shift))


def _shr_logical(base: np.ndarray, shift: np.ndarray) -> np.ndarray:
    u = base.view(np.uint32) if base.dtype == np.int32 else base
    return np.right_shift(u, _shift_amount(u, shift)).view(base.dtype)


def _shr_arithmetic(base: np.ndarray, shift: np.ndarray) -> np.ndarray:
    s = base.view(np.int32) if base.dtype == np.uint32 else base
    return np.right_shift(s, _shift_amount(s, shift)).view(base.dtype)


def _bit_reverse(x: np.ndarray) -> np.ndarray:
    u = x.view(np.uint32).copy()
    for shift, m in ((1, 0x55555555), (2, 0x33333333), (4, 0x0F0F0F0F), (8, 0x00FF00FF)):
        u = ((u >> np.uint32(shift)) & np.uint32(m)) | ((u & np.uint32(m)) << np.uint32(shift))
    u = (u >> np.uint32(16)) | (u << np.uint32(16))
    return u.view(x.dtype)


def _field_mask(count: np.ndarray) -> np.ndarray:
    c = count.astype(np.uint64)
    return ((np.uint64(1) << c) - np.uint64(1)).astype(np.uint32)


def _bitfield_insert(base: np.ndarray, insert: np.ndarray, offset: np.ndarray, count: np.ndarray) -> np.ndarray:
    m = _field_mask(count) << offset.astype(np.uint32)
    b, i = base.view(np.uint32), insert.view(np.uint32)
    return ((b & ~m) | ((i << offset.astype(np.uint32)) & m)).view(base.dtype)


def _bitfield_uextract(base: np.ndarray, offset: np.ndarray, count: np.ndarray) -> np.ndarray:
    b = base.view(np.uint32)
    return ((b >> offset.astype(np.uint32)) & _field_mask(count)).view(base.dtype)


def _bitfield_sextract(base: np.ndarray, offset: np.ndarray, count: np.ndarray) -> np.ndarray:
    field = _bitfield_uextract(base, offset, count).view(np.uint32).astype(np.int64)
    c = count.astype(np.int64)
    sign = np.where(c > 0, (field >> np.maximum(c - 1, 0)) & 1, 0)
    extended = np.where(sign == 1, field - (np.int64(1) << c), field)
    return extended.astype(np.int64).astype(np.uint32).view(np.uint32).view(base.dtype) \
        if base.dtype == np.uint32 else extended.astype(np.int32)


BINARY: dict[str, Op] = {
    "OpFAdd": np.add, "OpFSub": np.subtract, "OpFMul": np.multiply, "OpFDiv": np.divide,
    "OpFRem": _frem, "OpFMod": _fmod,
    "OpIAdd": np.add, "OpISub": np.subtract, "OpIMul": np.multiply,
    "OpSDiv": _sdiv, "OpUDiv": _udiv, "OpSRem": _srem, "OpSMod": _smod, "OpUMod": _umod,
    "OpShiftLeftLogical": _shl, "OpShiftRightLogical": _shr_logical, "OpShiftRightArithmetic": _shr_arithmetic,
    "OpBitwiseOr": np.bitwise_or, "OpBitwiseXor": np.bitwise_xor, "OpBitwiseAnd": np.bitwise_and,
    "OpLogicalAnd": np.logical_and, "OpLogicalOr": np.logical_or,
    "OpLogicalEqual": np.equal, "OpLogicalNotEqual": np.not_equal,
    "OpIEqual": np.equal, "OpINotEqual": np.not_equal,
    "OpSGreaterThan": np.greater, "OpSGreaterThanEqual": np.greater_equal,
    "OpSLessThan": np.less, "OpSLessThanEqual": np.less_equal,
    "OpUGreaterThan": np.greater, "OpUGreaterThanEqual": np.greater_equal,
    "OpULessThan": np.less, "OpULessThanEqual": np.less_equal,
    # Ordered comparisons are false when either side is NaN; unordered ones true.
    "OpFOrdEqual": np.equal, "OpFOrdLessThan": np.less, "OpFOrdGreaterThan": np.greater,
    "OpFOrdLessThanEqual": np.less_equal, "OpFOrdGreaterThanEqual": np.greater_equal,
    "OpFOrdNotEqual": lambda a, b: (a != b) & ~_isnan_any(a, b),
    "OpFUnordEqual": lambda a, b: (a == b) | _isnan_any(a, b),
    "OpFUnordNotEqual": np.not_equal,
    "OpFUnordLessThan": lambda a, b: (a < b) | _isnan_any(a, b),
    "OpFUnordGreaterThan": lambda a, b: (a > b) | _isnan_any(a, b),
    "OpFUnordLessThanEqual": lambda a, b: (a <= b) | _isnan_any(a, b),
    "OpFUnordGreaterThanEqual": lambda a, b: (a >= b) | _isnan_any(a, b),
}

# Signed/unsigned integer operations read both operands in the result's
# signedness (SPIR-V lets them differ); comparisons read them as the opcode says.
SIGNED_OPERANDS = {"OpSDiv", "OpSRem", "OpSMod", "OpSGreaterThan", "OpSGreaterThanEqual",
                   "OpSLessThan", "OpSLessThanEqual", "OpShiftRightArithmetic"}
UNSIGNED_OPERANDS = {"OpUDiv", "OpUMod", "OpUGreaterThan", "OpUGreaterThanEqual",
                     "OpULessThan", "OpULessThanEqual"}

UNARY: dict[str, Op] = {
    "OpFNegate": np.negative, "OpSNegate": np.negative, "OpNot": np.invert, "OpLogicalNot": np.logical_not,
    "OpIsNan": np.isnan, "OpIsInf": np.isinf,
    "OpBitReverse": _bit_reverse,
    "OpBitCount": lambda x: np.bitwise_count(x.view(np.uint32)),
}

TERNARY: dict[str, Op] = {
    "OpBitFieldSExtract": _bitfield_sextract,
    "OpBitFieldUExtract": _bitfield_uextract,
}
QUATERNARY: dict[str, Op] = {"OpBitFieldInsert": _bitfield_insert}

# Conversions name their target by the result type: the function gets the dtype.
CONVERT: dict[str, Callable[[np.ndarray, np.dtype], np.ndarray]] = {
    "OpConvertFToS": lambda x, dt: _float_to_int(x, np.int32),
    "OpConvertFToU": lambda x, dt: _float_to_int(x, np.uint32),
    "OpConvertSToF": lambda x, dt: x.view(np.int32).astype(np.float32),
    "OpConvertUToF": lambda x, dt: x.view(np.uint32).astype(np.float32),
    "OpBitcast": lambda x, dt: x.view(dt),
    "OpCopyObject": lambda x, dt: x,
}


def _float_to_int(x: np.ndarray, dtype: type) -> np.ndarray:
    """Truncation towards zero; NaN and out-of-range values (undefined in GLSL) give 0 or saturate."""
    info = np.iinfo(dtype)
    clipped = np.clip(np.nan_to_num(x, nan=0.0), float(info.min), float(info.max))
    return np.trunc(clipped).astype(np.int64).astype(dtype)

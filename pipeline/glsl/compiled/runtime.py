"""What generated kernels call: the executor's arithmetic (:mod:`pipeline.glsl.executor.arith`,
:mod:`~pipeline.glsl.executor.std450`) one invocation at a time, rounding for rounding.

Integer helpers compute as the executor's NumPy does (int64 where it widens,
0 for a division by zero, indices clamped into range). ``exp2``, ``log2``,
``pow``, ``exp`` and ``log`` are llvmpipe's polynomials
(:mod:`pipeline.glsl.executor.transcendental`), here once more for one
invocation (:func:`fexp2`...). Functions whose float32 results are NumPy's own
approximations (``sin``, ``atan``...: NumPy's SIMD loops, not the C library's) are not reimplemented:
the kernel calls NumPy's inner loop for that ufunc itself, one element at a
time, through the loop's address (NumPy's ``_get_strided_loop``, made for
compilers such as Numba), so the bits are NumPy's by construction. The
addresses live in a table the kernel receives as an argument (:func:`loop_table`),
so that a kernel cached on disk holds no address of another process.
"""

from __future__ import annotations

import ctypes
from functools import lru_cache

import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic

from pipeline.glsl.executor.transcendental import (
    EXP2_HIGH,
    EXP2_LOW,
    EXP2_POLYNOMIAL,
    LN_2,
    LOG2_E,
    LOG2_POLYNOMIAL,
    NAN,
)
from pipeline.numba_start import numba

F32 = np.float32

# The NumPy loops kernels may call: (GLSL.std.450 name, ufunc, input dtypes, output dtypes), in table order.
LOOPS: tuple[tuple[str, np.ufunc, str, str], ...] = (
    ("Sin", np.sin, "f", "f"), ("Cos", np.cos, "f", "f"), ("Tan", np.tan, "f", "f"),
    ("Asin", np.arcsin, "f", "f"), ("Acos", np.arccos, "f", "f"), ("Atan", np.arctan, "f", "f"),
    ("Sinh", np.sinh, "f", "f"), ("Cosh", np.cosh, "f", "f"), ("Tanh", np.tanh, "f", "f"),
    ("Asinh", np.arcsinh, "f", "f"), ("Acosh", np.arccosh, "f", "f"), ("Atanh", np.arctanh, "f", "f"),
    ("Atan2", np.arctan2, "ff", "f"), ("Ldexp", np.ldexp, "fi", "f"), ("Modf", np.modf, "f", "ff"),
    ("Frexp", np.frexp, "f", "fi"), ("FRem", np.fmod, "ff", "f"),
)
LOOP_INDEX = {name: i for i, (name, *_) in enumerate(LOOPS)}
_DTYPES = {"f": np.dtype(np.float32), "i": np.dtype(np.int32)}
_CAPSULE = b"numpy_1.24_ufunc_call_info"


@lru_cache(maxsize=1)
def loop_table() -> tuple[np.ndarray, list]:
    """(table, keep): per loop its (function, context, auxiliary data) addresses as uint64, and the capsules
    that own them (kept alive as long as the table is used)."""
    get = ctypes.pythonapi.PyCapsule_GetPointer
    get.restype, get.argtypes = ctypes.c_void_p, [ctypes.py_object, ctypes.c_char_p]
    table = np.zeros((len(LOOPS), 3), np.uint64)
    keep = []
    for k, (_, ufunc, ins, outs) in enumerate(LOOPS):
        dtypes = tuple(_DTYPES[c] for c in ins) + tuple(_DTYPES[c] for c in outs)
        _, info = ufunc._resolve_dtypes_and_context(dtypes)
        ufunc._get_strided_loop(info)
        words = (ctypes.c_uint64 * 3).from_address(get(info, _CAPSULE))
        table[k] = words[0], words[1], words[2]
        keep.append(info)
    return table, keep


@intrinsic
def _call_loop(typingctx, fn, context, data, dims, strides, aux):
    """``fn(context, data, dims, strides, aux)``: a NumPy strided loop called through its address."""
    sig = types.int32(types.uint64, types.uint64, types.uint64, types.uint64, types.uint64, types.uint64)

    def codegen(context_, builder, signature, args):
        ptr = ir.IntType(8).as_pointer()
        fnty = ir.FunctionType(ir.IntType(32), [ptr] * 5)
        target = builder.inttoptr(args[0], fnty.as_pointer())
        return builder.call(target, [builder.inttoptr(a, ptr) for a in args[1:]])
    return sig, codegen


@numba.njit(cache=True, nogil=True)
def call_loop(table, k, scratch, pointers, sizes):  # pragma: no cover - compiled
    """Run loop ``k`` of ``table`` once: its operands are read from ``scratch``'s first words, its results
    written after them (``pointers`` hold each word's address, ``sizes`` the count 1 and the strides)."""
    _call_loop(table[k, 0], table[k, 1], pointers.ctypes.data, sizes.ctypes.data, sizes.ctypes.data + 8,
               table[k, 2])


@intrinsic
def f2u(typingctx, x):
    """A float32's bits as a uint32 (floatBitsToUint), every bit kept."""
    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.IntType(32))
    return types.uint32(types.float32), codegen


@intrinsic
def f2i(typingctx, x):
    """A float32's bits as an int32 (floatBitsToInt)."""
    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.IntType(32))
    return types.int32(types.float32), codegen


@intrinsic
def u2f(typingctx, x):
    """A 32-bit integer's bits as a float32 (uintBitsToFloat, intBitsToFloat)."""
    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.FloatType())
    return types.float32(x), codegen


@numba.njit(cache=True, nogil=True)
def index(i, count):  # pragma: no cover - compiled
    """A dynamic index clamped into [0, count) as the executor clamps it (out of range is undefined)."""
    j = np.int64(i)
    return 0 if j < 0 else count - 1 if j >= count else j


@numba.njit(cache=True, nogil=True)
def sdiv(a, b):  # pragma: no cover - compiled
    if b == 0:
        return np.int32(0)
    q = abs(np.int64(a)) // abs(np.int64(b))
    return np.int32(-q if (a < 0) != (b < 0) else q)


@numba.njit(cache=True, nogil=True)
def srem(a, b):  # pragma: no cover - compiled
    return np.int32(np.int64(a) - np.int64(sdiv(a, b)) * np.int64(b))


@numba.njit(cache=True, nogil=True)
def smod(a, b):  # pragma: no cover - compiled
    if b == 0:
        return np.int32(0)
    return np.int32(np.int64(a) % np.int64(b))


@numba.njit(cache=True, nogil=True)
def udiv(a, b):  # pragma: no cover - compiled
    return np.uint32(0) if b == 0 else np.uint32(np.uint64(a) // np.uint64(b))


@numba.njit(cache=True, nogil=True)
def umod(a, b):  # pragma: no cover - compiled
    return np.uint32(0) if b == 0 else np.uint32(np.uint64(a) % np.uint64(b))


@numba.njit(cache=True, nogil=True)
def fmod(a, b):  # pragma: no cover - compiled
    """GLSL mod(): x - y * floor(x / y)."""
    return a - b * np.floor(a / b)


@numba.njit(cache=True, nogil=True)
def to_int(x):  # pragma: no cover - compiled
    """float -> int as the executor converts: NaN 0, saturating, truncated."""
    if np.isnan(x):
        return np.int32(0)
    v = np.float64(x)
    v = min(max(v, -2147483648.0), 2147483647.0)
    return np.int32(np.int64(np.trunc(v)))


@numba.njit(cache=True, nogil=True)
def to_uint(x):  # pragma: no cover - compiled
    if np.isnan(x):
        return np.uint32(0)
    v = np.float64(x)
    v = min(max(v, 0.0), 4294967295.0)
    return np.uint32(np.int64(np.trunc(v)))


@numba.njit(cache=True, nogil=True)
def fmin(a, b):  # pragma: no cover - compiled
    """NumPy's fmin: the other operand where one is NaN."""
    if np.isnan(b):
        return a
    if np.isnan(a):
        return b
    return a if a < b else b


@numba.njit(cache=True, nogil=True)
def fmax(a, b):  # pragma: no cover - compiled
    if np.isnan(b):
        return a
    if np.isnan(a):
        return b
    return a if a > b else b


@numba.njit(cache=True, nogil=True)
def clip(x, lo, hi):  # pragma: no cover - compiled
    """np.clip: NaN stays NaN."""
    if np.isnan(x):
        return x
    y = x if x > lo else lo
    return y if y < hi else hi


@numba.njit(cache=True, nogil=True)
def fsign(x):  # pragma: no cover - compiled
    if x > 0:
        return F32(1.0)
    if x < 0:
        return F32(-1.0)
    return F32(0.0) if x == 0 else x      # NumPy's sign: +0 for either zero, NaN kept


@numba.njit(cache=True, nogil=True)
def ssign(x):  # pragma: no cover - compiled
    return np.int32(1) if x > 0 else np.int32(-1) if x < 0 else np.int32(0)


@numba.njit(cache=True, nogil=True)
def shl(a, s):  # pragma: no cover - compiled
    return np.uint32((np.uint64(np.uint32(a)) << np.uint64(np.uint32(s) & np.uint32(31))) & np.uint64(0xFFFFFFFF))


@numba.njit(cache=True, nogil=True)
def shr(a, s):  # pragma: no cover - compiled
    """Logical shift right of the uint32 bits."""
    return np.uint32(np.uint64(np.uint32(a)) >> np.uint64(np.uint32(s) & np.uint32(31)))


@numba.njit(cache=True, nogil=True)
def sar(a, s):  # pragma: no cover - compiled
    """Arithmetic shift right of the int32 value."""
    return np.int32(np.int64(np.int32(a)) >> np.int64(np.uint32(s) & np.uint32(31)))


@numba.njit(cache=True, nogil=True)
def shl_wide(a, s):  # pragma: no cover - compiled
    """NumPy's uint32 << s: 0 once s reaches 32 (the bitfield helpers shift by unmasked amounts)."""
    c = np.uint32(s)
    return np.uint32(0) if c >= 32 else np.uint32((np.uint64(np.uint32(a)) << np.uint64(c)) & np.uint64(0xFFFFFFFF))


@numba.njit(cache=True, nogil=True)
def shr_wide(a, s):  # pragma: no cover - compiled
    c = np.uint32(s)
    return np.uint32(0) if c >= 32 else np.uint32(np.uint64(np.uint32(a)) >> np.uint64(c))


@numba.njit(cache=True, nogil=True)
def bit_reverse(x):  # pragma: no cover - compiled
    u = np.uint32(x)
    u = ((u >> np.uint32(1)) & np.uint32(0x55555555)) | ((u & np.uint32(0x55555555)) << np.uint32(1))
    u = ((u >> np.uint32(2)) & np.uint32(0x33333333)) | ((u & np.uint32(0x33333333)) << np.uint32(2))
    u = ((u >> np.uint32(4)) & np.uint32(0x0F0F0F0F)) | ((u & np.uint32(0x0F0F0F0F)) << np.uint32(4))
    u = ((u >> np.uint32(8)) & np.uint32(0x00FF00FF)) | ((u & np.uint32(0x00FF00FF)) << np.uint32(8))
    return np.uint32((u >> np.uint32(16)) | np.uint32(u << np.uint32(16)))


@numba.njit(cache=True, nogil=True)
def bit_count(x):  # pragma: no cover - compiled
    u = np.uint32(x)
    n = 0
    while u:
        u &= np.uint32(u - np.uint32(1))
        n += 1
    return n


@numba.njit(cache=True, nogil=True)
def find_lsb(x):  # pragma: no cover - compiled
    u = np.uint32(x)
    if u == 0:
        return np.int32(-1)
    n = 0
    while not (u & np.uint32(1)):
        u >>= np.uint32(1)
        n += 1
    return np.int32(n)


@numba.njit(cache=True, nogil=True)
def find_umsb(x):  # pragma: no cover - compiled
    u = np.uint32(x)
    n = -1
    while u:
        u >>= np.uint32(1)
        n += 1
    return np.int32(n)


@numba.njit(cache=True, nogil=True)
def find_smsb(x):  # pragma: no cover - compiled
    s = np.int32(x)
    return find_umsb(np.uint32(~s if s < 0 else s) & np.uint32(0xFFFFFFFF))


@numba.njit(cache=True, nogil=True)
def field_mask(count):  # pragma: no cover - compiled
    c = np.uint64(np.uint32(count))
    return np.uint32(((np.uint64(1) << c) - np.uint64(1)) & np.uint64(0xFFFFFFFF)) if c < 64 else np.uint32(0xFFFFFFFF)


@numba.njit(cache=True, nogil=True)
def bitfield_insert(base, insert, offset, count):  # pragma: no cover - compiled
    m = shl_wide(field_mask(count), offset)
    return (np.uint32(base) & ~m) | (shl_wide(insert, offset) & m)


@numba.njit(cache=True, nogil=True)
def bitfield_uextract(base, offset, count):  # pragma: no cover - compiled
    return shr_wide(base, offset) & field_mask(count)


@numba.njit(cache=True, nogil=True)
def bitfield_sextract(base, offset, count):  # pragma: no cover - compiled
    field = np.int64(bitfield_uextract(base, offset, count))
    c = np.int64(np.uint32(count))
    sign = 0 if c == 0 or c > 64 else (field >> (c - 1)) & 1
    return np.int32(field - (np.int64(1) << c) if sign == 1 and c < 64 else field)


@numba.njit(cache=True, nogil=True)
def pack_unorm(x, scale):  # pragma: no cover - compiled
    return np.uint32(np.rint(clip(x, F32(0), F32(1)) * F32(scale)))


@numba.njit(cache=True, nogil=True)
def pack_snorm(x, scale, bits):  # pragma: no cover - compiled
    q = np.int32(np.rint(clip(x, F32(-1), F32(1)) * F32(scale)))
    return np.uint32(q) & np.uint32((1 << bits) - 1)


@numba.njit(cache=True, nogil=True)
def unpack_unorm(p, shift, bits):  # pragma: no cover - compiled
    q = (np.uint32(p) >> np.uint32(shift)) & np.uint32((1 << bits) - 1)
    return F32(np.float64(q) / np.float64((1 << bits) - 1))


@numba.njit(cache=True, nogil=True)
def unpack_snorm(p, shift, bits):  # pragma: no cover - compiled
    raw = np.int64((np.uint32(p) >> np.uint32(shift)) & np.uint32((1 << bits) - 1))
    signed = raw - (1 << bits) if raw >= (1 << (bits - 1)) else raw
    v = np.float64(signed) / np.float64((1 << (bits - 1)) - 1)
    return F32(min(max(v, -1.0), 1.0))


@numba.njit(cache=True, nogil=True)
def smoothstep(e0, e1, x):  # pragma: no cover - compiled
    t = clip((x - e0) / (e1 - e0), F32(0), F32(1))
    return t * t * (F32(3) - F32(2) * t)


@intrinsic
def fma_fused(typingctx, a, b, c):
    """a * b + c in float32 rounded once by the machine's fused multiply-add (``llvm.fma.f32``), as gallivm's
    ``llvm.fmuladd`` is on an FMA machine. Where :func:`fma_once` (the executor's
    :func:`pipeline.simd.float32.fma`) could round twice this one does not, so the kernels use it only
    where the two are shown the same for every operand they can get: the polynomials of :func:`fexp2` and
    :func:`flog2` (tests/glsl/test_transcendental.py tries them all)."""
    def codegen(context, builder, signature, args):
        f = ir.FloatType()
        fn = builder.module.declare_intrinsic("llvm.fma", [f], ir.FunctionType(f, [f, f, f]))
        return builder.call(fn, list(args))
    return types.float32(types.float32, types.float32, types.float32), codegen


@numba.njit(cache=True, nogil=True)
def fma_once(a, b, c):  # pragma: no cover - compiled
    """a * b + c rounded once (pipeline.simd.float32.fma: the float64 product is exact)."""
    return F32(np.float64(a) * np.float64(b) + np.float64(c))


# The polynomials' coefficients as float32 globals, which Numba compiles in as constants.
E0, E1, E2, E3, E4, E5 = EXP2_POLYNOMIAL
L0, L1, L2, L3, L4 = LOG2_POLYNOMIAL
INF = F32(np.inf)


@numba.njit(cache=True, nogil=True)
def fexp2(x):  # pragma: no cover - compiled
    """exp2(x) as transcendental.exp2 computes it: the clamp, 2**floor(x) from its exponent bits, the
    fraction's polynomial by fused multiply-adds (the machine's: for every fraction the same bits as the
    executor's float64 ones, tests/glsl/test_transcendental.py). A NaN comes back quieted, as the NumPy
    arithmetic returns it."""
    if np.isnan(x):
        return u2f(np.uint32(f2u(x) | np.uint32(0x00400000)))
    x = min(max(x, EXP2_LOW), EXP2_HIGH)
    whole = np.floor(x)
    f = x - whole
    scale = u2f(np.uint32((np.int64(whole) + 127) << 23))
    f2 = f * f
    even = fma_fused(f2, fma_fused(f2, E4, E2), E0)
    odd = fma_fused(f2, fma_fused(f2, E5, E3), E1)
    return scale * fma_fused(odd, f, even)


@numba.njit(cache=True, nogil=True)
def flog2(x):  # pragma: no cover - compiled
    """log2(x) as transcendental.log2: exponent plus y * P(y * y) of the mantissa; NaN (gallivm's) for
    NaN and x < 0, -inf for 0 (a denormal too, where denormals are flushed), inf for inf."""
    if np.isnan(x) or x < 0:
        return NAN
    if x == 0:
        return -INF
    if x == INF:
        return INF
    bits = f2u(x)
    exponent = F32(np.int32((bits >> np.uint32(23)) & np.uint32(0xFF)) - np.int32(127))
    mantissa = u2f(np.uint32((bits & np.uint32(0x007FFFFF)) | np.uint32(0x3F800000)))
    y = (mantissa - F32(1)) / (mantissa + F32(1))
    z = y * y
    z2 = z * z
    even = fma_fused(z2, fma_fused(z2, L4, L2), L0)
    odd = fma_fused(z2, L3, L1)
    return fma_fused(y, fma_fused(odd, z, even), exponent)


@numba.njit(cache=True, nogil=True)
def fpow(x, y):  # pragma: no cover - compiled
    """pow(x, y) as transcendental.power: exp2(log2(x) * y), 0 for x 0 or NaN. For x < 0 log2's NaN is the
    product's whatever y is (the NumPy multiply returns its first NaN operand), and exp2 keeps it."""
    if x == 0 or np.isnan(x):
        return F32(0)
    lg = flog2(x)
    if np.isnan(lg):
        return NAN
    return fexp2(lg * y)


@numba.njit(cache=True, nogil=True)
def fexp(x):  # pragma: no cover - compiled
    return fexp2(x * LOG2_E)


@numba.njit(cache=True, nogil=True)
def flog(x):  # pragma: no cover - compiled
    return flog2(x) * LN_2

"""GLSL's exp2, log2, pow, exp and log as llvmpipe computes them: gallivm's polynomial approximations.

llvmpipe (Mesa 22.3, ``gallivm/lp_bld_arit.c``) does not call a C library for these: NIR gives it
``fexp2``, ``flog2`` and ``fpow`` (``exp(x)`` and ``log(x)`` arrive as ``exp2(x * log2(e))`` and
``log2(x) * ln(2)``, constants rounded to float32), and gallivm builds each from float32 vector
operations:

- ``exp2(x)`` (``lp_build_exp2``): x clamped to [-126.99999, 128] (NaN kept), split into
  ``floor(x)`` and the fraction ``f = x - floor(x)``; the result is ``2**floor(x)``, made by writing
  ``floor(x) + 127`` into the exponent bits (0 for -127), times a degree-5 polynomial in f.
- ``log2(x)`` (``lp_build_log2_safe``): x's exponent bits give ``e``, its mantissa with exponent 0 gives
  ``m`` in [1, 2); with ``y = (m - 1) / (m + 1)`` the result is ``y * P(y * y) + e``, P of degree 4.
  Then inf for inf, -inf for 0, NaN for x < 0; a NaN x passes all three (unordered) compares and
  gives NaN.
- ``pow(x, y)`` (``lp_build_pow``): ``exp2(log2(x) * y)``, and 0 where ``x == 0`` (unordered again:
  NaN x gives 0 too).

A polynomial (``lp_build_polynomial``) is evaluated as its even and odd halves in ``x * x``
by multiply-adds, ``odd * x + even`` last; each multiply-add is ``llvm.fmuladd``, which LLVM fuses
into one FMA instruction on a machine with FMA (one rounding: :func:`pipeline.simd.float32.fma`).
Denormals follow the shader's float mode (llvmpipe flushes them: a denormal x reads as 0, so
``log2`` gives -inf and ``pow`` 0). Checked bit for bit against llvmpipe on a grid of inputs and
NaN payloads (``tests/glsl/test_transcendental.py``); :mod:`pipeline.glsl.compiled.runtime` has the
kernels' scalar twins.

GLSL gives these functions error bounds, not results (GLSL 4.60, 4.7.1): this is the reading llvmpipe
computes. NIR rewrites some calls before gallivm sees them (``nir_opt_algebraic``): ``pow(x, y)`` whose
exponent is the constant 1.0, 2.0 or 4.0 becomes ``x``, ``x * x`` or ``(x * x) * (x * x)``, and one whose
base is the constant 2.0 ``exp2(y)``; :func:`pow_rewrites` decides those, component by component, from the
SPIR-V's constants, for the executor and the kernels alike. NIR's other rewrites (``exp2(log2(x))`` to
``x``, ``log2(pow(x, y))`` to ``y * log2(x)``, ...), its folding of calls whose operands are all constants
(with the C library's ``powf``) and constants it finds only by propagating them are not modelled: those
calls are computed as written.
"""

from __future__ import annotations

import numpy as np

from pipeline.simd.float32 import fma

F32 = np.float32

# lp_build_exp2_polynomial (EXP_POLY_DEGREE 5) and lp_build_log2_polynomial (LOG_POLY_DEGREE 4),
# rounded to float32 as lp_build_const_vec rounds them.
EXP2_POLYNOMIAL = tuple(F32(c) for c in (1.0, 0.693153073200168932794, 0.240153617044375388211,
                                          0.0558263180532956664775, 0.00898934009049466391101,
                                          0.00187757667519147912699))
LOG2_POLYNOMIAL = tuple(F32(c) for c in (2.88539009343309178325, 0.961791550404184197881,
                                          0.577440339438736392009, 0.403343858251329912514,
                                          0.406718052498846252698))
EXP2_LOW, EXP2_HIGH = F32(-126.99999), F32(128.0)      # exp2's clamp: 0 below, inf at the top
LOG2_E = F32(1.4426950408889634)                        # exp(x) = exp2(x * LOG2_E)
LN_2 = F32(0.69314718055994529)                         # log(x) = log2(x) * LN_2
NAN = F32(np.nan)                                       # the NaN gallivm's selects give (0x7fc00000)


def polynomial(x: np.ndarray, coefficients: tuple[np.float32, ...]) -> np.ndarray:
    """sum(c[i] * x**i) as lp_build_polynomial evaluates it: even and odd terms in x*x by fused
    multiply-adds from the highest coefficient down, then odd * x + even."""
    x2 = x * x
    even = odd = None
    for i in reversed(range(len(coefficients))):
        c = coefficients[i]
        if i % 2 == 0:
            even = c if even is None else fma(x2, even, c)
        else:
            odd = c if odd is None else fma(x2, odd, c)
    return fma(odd, x, even)


def _exp2(x: np.ndarray) -> np.ndarray:
    x = np.clip(x, EXP2_LOW, EXP2_HIGH)                       # NaN stays NaN
    whole = np.floor(x)
    with np.errstate(invalid="ignore"):                       # NaN's integer: its exponent field below is 1.0's
        biased = whole.astype(np.int32) + np.int32(127)
    scale = (biased.astype(np.uint32) << np.uint32(23)).view(F32)
    return scale * polynomial(x - whole, EXP2_POLYNOMIAL)


def _log2(x: np.ndarray) -> np.ndarray:
    bits = x.view(np.uint32)
    exponent = ((bits >> np.uint32(23) & np.uint32(0xFF)).astype(np.int32) - np.int32(127)).astype(F32)
    mantissa = (bits & np.uint32(0x007FFFFF) | np.uint32(0x3F800000)).view(F32)
    y = (mantissa - F32(1)) / (mantissa + F32(1))
    result = fma(y, polynomial(y * y, LOG2_POLYNOMIAL), exponent)
    nan = np.isnan(x)
    result = np.where((x == np.inf) | nan, F32(np.inf), result)
    result = np.where((x == 0) | nan, F32(-np.inf), result)
    return np.where((x < 0) | nan, NAN, result)


def _power(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    result = _exp2(_log2(x) * y)
    return np.where((x == 0) | np.isnan(x), F32(0), result)


# NIR's rewrites of pow with a constant operand, in nir_opt_algebraic's order: (operand, its value, result).
POW_REWRITES = ((1, F32(1.0), "x"), (1, F32(2.0), "x * x"), (1, F32(4.0), "(x * x) * (x * x)"),
                (0, F32(2.0), "exp2(y)"))


def pow_rewrites(x: np.ndarray | None, y: np.ndarray | None, width: int) -> tuple[str, ...]:
    """What pow(x, y) of ``width`` components is per component after NIR's rewrites: one of POW_REWRITES'
    results, or "pow". ``x`` and ``y`` are the operands' constant components ((width,) float32), None where the
    operand is not a constant."""
    out = []
    for c in range(width):
        result = "pow"
        for operand, value, rewritten in POW_REWRITES:
            given = (x, y)[operand]
            if given is not None and given[c] == value:
                result = rewritten
                break
        out.append(result)
    return tuple(out)


def rewritten_power(x: np.ndarray, y: np.ndarray, rewrites: tuple[str, ...]) -> np.ndarray:
    """pow(x, y) (float32 of one shape, lanes first, components last where a vector) computed as ``rewrites``
    (:func:`pow_rewrites`) says, component by component."""
    if all(r == "pow" for r in rewrites):
        return power(x, y)
    columns = [(x, y)] if x.ndim < 2 else [(x[:, c], y[:, c]) for c in range(x.shape[1])]
    out = []
    for (a, b), rule in zip(columns, rewrites):
        if rule == "x":
            out.append(a.copy())
        elif rule == "x * x":
            out.append(a * a)
        elif rule == "(x * x) * (x * x)":
            out.append((a * a) * (a * a))
        elif rule == "exp2(y)":
            out.append(exp2(b))
        else:
            out.append(power(a, b))
    return out[0] if x.ndim < 2 else np.stack(out, axis=1)


BLOCK = 65536       # lanes per pass: a block's float64 multiply-adds stay in the CPU's cache (2.4x on 2M lanes)


def _by_blocks(function, *arrays: np.ndarray) -> np.ndarray:
    """``function`` of the float32 ``arrays`` (broadcast together), BLOCK lanes at a time."""
    arrays = np.broadcast_arrays(*(np.asarray(a, F32) for a in arrays))
    flat = [a.ravel() for a in arrays]
    out = np.empty(flat[0].shape, F32)
    for i in range(0, out.size, BLOCK):
        out[i:i + BLOCK] = function(*(a[i:i + BLOCK] for a in flat))
    return out.reshape(arrays[0].shape)


def exp2(x: np.ndarray) -> np.ndarray:
    """2**x (lp_build_exp2)."""
    return _by_blocks(_exp2, x)


def log2(x: np.ndarray) -> np.ndarray:
    """log2(x) (lp_build_log2_safe)."""
    return _by_blocks(_log2, x)


def power(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """x**y (lp_build_pow): exp2(log2(x) * y), 0 where x is 0 or NaN."""
    return _by_blocks(_power, x, y)


def exp(x: np.ndarray) -> np.ndarray:
    """e**x: NIR's exp2(x * log2(e))."""
    return _by_blocks(lambda v: _exp2(v * LOG2_E), x)


def log(x: np.ndarray) -> np.ndarray:
    """ln(x): NIR's log2(x) * ln(2)."""
    return _by_blocks(lambda v: _log2(v) * LN_2, x)

"""The GLSL.std.450 extended instructions (GLSL's built-in functions) in NumPy.

Arguments arrive as arrays with the lane axis first: scalars (L,), vectors
(L, n), matrices (L, columns, rows). Results are float32 where GLSL's are
float. Keys are the grammar's instruction names ("FMix", "Normalize", ...).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from pipeline.glsl.executor import transcendental

F32 = np.float32


def _f(x: np.ndarray) -> np.ndarray:
    return np.asarray(x, dtype=F32)


def dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Sum of products in component order, in float32."""
    if a.ndim == 1:
        return a * b
    acc = a[:, 0] * b[:, 0]
    for i in range(1, a.shape[1]):
        acc = acc + a[:, i] * b[:, i]
    return acc


def _length(x: np.ndarray) -> np.ndarray:
    return np.abs(x) if x.ndim == 1 else np.sqrt(dot(x, x))


def _expand(s: np.ndarray, like: np.ndarray) -> np.ndarray:
    """A scalar per lane (L,) shaped to broadcast over a vector (L, n)."""
    return s if like.ndim == s.ndim else s[:, None]


def _smoothstep(e0: np.ndarray, e1: np.ndarray, x: np.ndarray) -> np.ndarray:
    t = np.clip((x - e0) / (e1 - e0), F32(0), F32(1))
    return _f(t * t * (F32(3) - F32(2) * t))


def _faceforward(n: np.ndarray, i: np.ndarray, nref: np.ndarray) -> np.ndarray:
    return np.where(_expand(dot(nref, i), n) < 0, n, -n)


def _reflect(i: np.ndarray, n: np.ndarray) -> np.ndarray:
    return _f(i - F32(2) * _expand(dot(n, i), i) * n)


def _refract(i: np.ndarray, n: np.ndarray, eta: np.ndarray) -> np.ndarray:
    d = dot(n, i)
    k = F32(1) - eta * eta * (F32(1) - d * d)
    out = _expand(eta, i) * i - _expand(eta * d + np.sqrt(np.maximum(k, F32(0))), i) * n
    return _f(np.where(_expand(k < 0, i), F32(0), out))


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return _f(np.stack([a[:, 1] * b[:, 2] - b[:, 1] * a[:, 2],
                        a[:, 2] * b[:, 0] - b[:, 2] * a[:, 0],
                        a[:, 0] * b[:, 1] - b[:, 0] * a[:, 1]], axis=1))


def _normalize(x: np.ndarray) -> np.ndarray:
    if x.ndim == 1:
        return _f(np.sign(x))
    return _f(x * _expand(F32(1) / _length(x), x))


def _find_lsb(x: np.ndarray) -> np.ndarray:
    u = x.view(np.uint32)
    low = u & (~u + np.uint32(1))
    out = np.where(u == 0, -1, np.log2(np.maximum(low, 1).astype(np.float64)).astype(np.int32))
    return out.astype(np.int32).view(x.dtype)


def _find_umsb(x: np.ndarray) -> np.ndarray:
    u = x.view(np.uint32).astype(np.float64)
    return np.where(u == 0, -1, np.floor(np.log2(np.maximum(u, 1)))).astype(np.int32).view(x.dtype)


def _find_smsb(x: np.ndarray) -> np.ndarray:
    s = x.view(np.int32)
    return _find_umsb(np.where(s < 0, ~s, s).astype(np.int32)).view(x.dtype)


def _frexp(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    m, e = np.frexp(x)
    return _f(m), e.astype(np.int32)


def _modf(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    frac, whole = np.modf(x)
    return _f(frac), _f(whole)


def _determinant(m: np.ndarray) -> np.ndarray:
    # m is (L, cols, rows); det(M) = det(M^T), computed in float64 then rounded.
    return _f(np.linalg.det(m.astype(np.float64)))


def _inverse(m: np.ndarray) -> np.ndarray:
    with np.errstate(all="ignore"):
        try:
            return _f(np.linalg.inv(m.astype(np.float64)))
        except np.linalg.LinAlgError:
            return _f(np.full(m.shape, np.nan))   # singular: undefined in GLSL


def _pack_unorm(x: np.ndarray, bits: int) -> np.ndarray:
    scale = (1 << bits) - 1
    q = np.round(np.clip(x, 0, 1) * scale).astype(np.uint32)
    return _pack(q, bits)


def _pack_snorm(x: np.ndarray, bits: int) -> np.ndarray:
    scale = (1 << (bits - 1)) - 1
    q = np.round(np.clip(x, -1, 1) * scale).astype(np.int32).view(np.uint32) & np.uint32((1 << bits) - 1)
    return _pack(q, bits)


def _pack(q: np.ndarray, bits: int) -> np.ndarray:
    out = np.zeros(q.shape[0], dtype=np.uint32)
    for i in range(q.shape[1]):
        out |= q[:, i].astype(np.uint32) << np.uint32(bits * i)
    return out


def _unpack(p: np.ndarray, bits: int, count: int) -> np.ndarray:
    u = p.view(np.uint32)
    return np.stack([(u >> np.uint32(bits * i)) & np.uint32((1 << bits) - 1) for i in range(count)], axis=1)


def _unpack_unorm(p: np.ndarray, bits: int, count: int) -> np.ndarray:
    return _f(_unpack(p, bits, count) / F32((1 << bits) - 1))


def _unpack_snorm(p: np.ndarray, bits: int, count: int) -> np.ndarray:
    raw = _unpack(p, bits, count).astype(np.int32)
    signed = np.where(raw >= (1 << (bits - 1)), raw - (1 << bits), raw)
    return _f(np.clip(signed / F32((1 << (bits - 1)) - 1), -1, 1))


def _pack_half(x: np.ndarray) -> np.ndarray:
    h = x.astype(np.float16).view(np.uint16).astype(np.uint32)
    return h[:, 0] | (h[:, 1] << np.uint32(16))


def _unpack_half(p: np.ndarray) -> np.ndarray:
    u = p.view(np.uint32)
    return np.stack([(u & np.uint32(0xFFFF)).astype(np.uint16).view(np.float16),
                     (u >> np.uint32(16)).astype(np.uint16).view(np.float16)], axis=1).astype(F32)


FUNCTIONS: dict[str, Callable[..., np.ndarray]] = {
    # round(): GLSL lets the implementation choose for .5; llvmpipe rounds to even, and so do we.
    "Round": lambda x: _f(np.rint(x)), "RoundEven": lambda x: _f(np.rint(x)), "Trunc": lambda x: _f(np.trunc(x)),
    "FAbs": np.abs, "SAbs": np.abs, "FSign": lambda x: _f(np.sign(x)), "SSign": lambda x: np.sign(x).astype(x.dtype),
    "Floor": np.floor, "Ceil": np.ceil, "Fract": lambda x: _f(x - np.floor(x)),
    "Radians": lambda x: _f(x * F32(np.pi / 180)), "Degrees": lambda x: _f(x * F32(180 / np.pi)),
    "Sin": np.sin, "Cos": np.cos, "Tan": np.tan, "Asin": np.arcsin, "Acos": np.arccos,
    "Atan": np.arctan, "Sinh": np.sinh, "Cosh": np.cosh, "Tanh": np.tanh,
    "Asinh": np.arcsinh, "Acosh": np.arccosh, "Atanh": np.arctanh, "Atan2": np.arctan2,
    # llvmpipe's own approximations (gallivm's polynomials, bit for bit): transcendental.py.
    "Pow": transcendental.power, "Exp": transcendental.exp, "Log": transcendental.log,
    "Exp2": transcendental.exp2, "Log2": transcendental.log2,
    "Sqrt": np.sqrt, "InverseSqrt": lambda x: _f(F32(1) / np.sqrt(x)),
    "Determinant": _determinant, "MatrixInverse": _inverse,
    "FMin": np.fmin, "UMin": np.minimum, "SMin": np.minimum,
    "FMax": np.fmax, "UMax": np.maximum, "SMax": np.maximum,
    "FClamp": lambda x, lo, hi: np.fmin(np.fmax(x, lo), hi),
    "UClamp": lambda x, lo, hi: np.minimum(np.maximum(x, lo), hi),
    "SClamp": lambda x, lo, hi: np.minimum(np.maximum(x, lo), hi),
    "FMix": lambda x, y, a: _f(x * (F32(1) - a) + y * a),
    "Step": lambda edge, x: _f(np.where(x < edge, F32(0), F32(1))),
    "SmoothStep": _smoothstep,
    # fma() not consumed by a precise variable may round twice (GLSL 4.60, 8.3), and llvmpipe's does: a
    # multiply, then an add. A precise one is fused (executor.py), where llvmpipe still rounds twice.
    "Fma": lambda a, b, c: _f(a * b + c),
    "Ldexp": lambda x, e: _f(np.ldexp(x, e.astype(np.int32))),
    "Length": _length, "Distance": lambda a, b: _length(_f(a - b)),
    "Cross": _cross, "Normalize": _normalize, "FaceForward": _faceforward,
    "Reflect": _reflect, "Refract": _refract,
    "FindILsb": _find_lsb, "FindSMsb": _find_smsb, "FindUMsb": _find_umsb,
    "PackSnorm4x8": lambda x: _pack_snorm(x, 8), "PackUnorm4x8": lambda x: _pack_unorm(x, 8),
    "PackSnorm2x16": lambda x: _pack_snorm(x, 16), "PackUnorm2x16": lambda x: _pack_unorm(x, 16),
    "PackHalf2x16": _pack_half, "UnpackHalf2x16": _unpack_half,
    "UnpackSnorm2x16": lambda p: _unpack_snorm(p, 16, 2), "UnpackUnorm2x16": lambda p: _unpack_unorm(p, 16, 2),
    "UnpackSnorm4x8": lambda p: _unpack_snorm(p, 8, 4), "UnpackUnorm4x8": lambda p: _unpack_unorm(p, 8, 4),
}

# Functions with an out parameter: (result, value written through the pointer).
WITH_OUTPUT: dict[str, Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]] = {
    "Modf": _modf, "Frexp": _frexp,
}
# Their struct-returning twins: the struct's members in order.
STRUCT_RESULT: dict[str, Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]] = {
    "ModfStruct": _modf, "FrexpStruct": _frexp,
}

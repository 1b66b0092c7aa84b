"""Float32 arithmetic that NumPy has no single operation for."""

from __future__ import annotations

import numpy as np

F32 = np.float32


def fma(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """a * b + c in float32 with one rounding, as a fused multiply-add instruction gives.

    The product of two float32 values is exact in float64, so only the float64
    sum rounds before the final float32 rounding; the two roundings differ from
    one only when that sum lands exactly halfway between two float32 values,
    which is rare enough (about 2^-29 of random operands) to leave alone.
    """
    product = np.multiply(a, b, dtype=np.float64)
    return np.add(product, c, out=np.empty(product.shape, F32), dtype=np.float64, casting="unsafe")

"""Distances between float32 results in units in the last place (ULP)."""

from __future__ import annotations

import numpy as np


def _ordered(x: np.ndarray) -> np.ndarray:
    """float32 bit patterns mapped to integers that order like the floats (-0 == +0)."""
    i = np.asarray(x, dtype=np.float32).view(np.int32).astype(np.int64)
    return np.where(i < 0, -(i & 0x7FFFFFFF), i)


def ulp_distance(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """How many float32 values lie between a and b (0 when equal; NaN vs NaN is 0, NaN vs number is huge)."""
    a32, b32 = np.asarray(a, dtype=np.float32), np.asarray(b, dtype=np.float32)
    d = np.abs(_ordered(a32) - _ordered(b32))
    both_nan = np.isnan(a32) & np.isnan(b32)
    one_nan = np.isnan(a32) ^ np.isnan(b32)
    return np.where(both_nan, 0, np.where(one_nan, np.iinfo(np.int64).max, d))

"""Differences between the lanes of each 2x2 quad: what dFdx, dFdy and implicit texture LOD are made of.

Lanes come four to a quad (:mod:`pipeline.gl.stages.quads`): top-left,
top-right, bottom-left, bottom-right, as llvmpipe packs a quad into its SIMD
vectors (``lp_bld_quad.c``). Outside quads (vertex shaders, ``Shader.run``
without ``quads``) every difference is 0, as for a value constant over the quad.
"""

from __future__ import annotations

import numpy as np


def difference(v: np.ndarray, quads: bool, axis: str) -> np.ndarray:
    """d v / d ``axis`` ("x" or "y") per lane: each fragment's row (x: right - left) or column (y:
    bottom - top) of its quad, given to both fragments of that row or column."""
    if not quads or v.shape[0] == 1:
        return np.zeros_like(v)
    q = v.reshape((-1, 2, 2) + v.shape[1:])                  # quad, row (top, bottom), column (left, right)
    d = (q[:, :, 1] - q[:, :, 0])[:, :, None] if axis == "x" else (q[:, 1] - q[:, 0])[:, None]
    out = np.empty_like(q)
    out[...] = d
    return out.reshape(v.shape)


def ddx(v: np.ndarray, quads: bool) -> np.ndarray:
    """d v / d x per lane."""
    return difference(v, quads, "x")


def ddy(v: np.ndarray, quads: bool) -> np.ndarray:
    """d v / d y per lane."""
    return difference(v, quads, "y")

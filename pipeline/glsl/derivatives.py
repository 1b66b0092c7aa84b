"""dFdx, dFdy and fwidth: differences between the fragments of each 2x2 quad.

Lanes come four to a quad (:mod:`pipeline.stages.quads`): top-left,
top-right, bottom-left, bottom-right. llvmpipe (``lp_bld_quad.c``) takes
every derivative finely, the Coarse forms too (GL 4.6, 8.13.1 allows it):
dFdx differences each fragment's own row (TR - TL for the top pair, BR - BL
for the bottom one), dFdy its own column. Outside quads (vertex shaders,
``Shader.run`` without ``quads``) every derivative is 0, as for a value
constant over the quad.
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


def _op(kind: str):
    def run(ex, inst, values, mask, rtype):
        v = values[inst.operands[0]]
        if kind == "w":
            return np.abs(ddx(v, ex.quads)) + np.abs(ddy(v, ex.quads))
        return difference(v, ex.quads, kind)
    return run


# Every form is fine, as in llvmpipe.
HANDLERS = {f"Op{name}{form}": _op(kind) for name, kind in (("DPdx", "x"), ("DPdy", "y"), ("Fwidth", "w"))
            for form in ("", "Fine", "Coarse")}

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


def _quads(v: np.ndarray) -> np.ndarray:
    return v.reshape((-1, 4) + v.shape[1:])


def ddx(v: np.ndarray, quads: bool, fine: bool = True) -> np.ndarray:
    """d v / d x per lane."""
    if not quads or v.shape[0] == 1:
        return np.zeros_like(v)
    q = _quads(v)
    out = np.empty_like(q)
    if fine:
        out[:, 0] = out[:, 1] = q[:, 1] - q[:, 0]
        out[:, 2] = out[:, 3] = q[:, 3] - q[:, 2]
    else:
        out[:] = (q[:, 1] - q[:, 0])[:, None]
    return out.reshape(v.shape)


def ddy(v: np.ndarray, quads: bool, fine: bool = True) -> np.ndarray:
    """d v / d y per lane."""
    if not quads or v.shape[0] == 1:
        return np.zeros_like(v)
    q = _quads(v)
    out = np.empty_like(q)
    if fine:
        out[:, 0] = out[:, 2] = q[:, 2] - q[:, 0]
        out[:, 1] = out[:, 3] = q[:, 3] - q[:, 1]
    else:
        out[:] = (q[:, 2] - q[:, 0])[:, None]
    return out.reshape(v.shape)


def _op(kind: str, fine: bool):
    def run(ex, inst, values, mask, rtype):
        v = values[inst.operands[0]]
        if kind == "x":
            return ddx(v, ex.quads, fine)
        if kind == "y":
            return ddy(v, ex.quads, fine)
        return np.abs(ddx(v, ex.quads, fine)) + np.abs(ddy(v, ex.quads, fine))
    run.__doc__ = f"Op{'DPd' + kind if kind != 'w' else 'Fwidth'}{'Fine' if fine else ''}"
    return run


# Every form is fine, as in llvmpipe.
HANDLERS = {f"Op{name}{form}": _op(kind, True) for name, kind in (("DPdx", "x"), ("DPdy", "y"), ("Fwidth", "w"))
            for form in ("", "Fine", "Coarse")}

"""dFdx, dFdy and fwidth: differences between the fragments of each 2x2 quad.

Lanes come four to a quad (:mod:`pipeline.gl.stages.quads`): top-left,
top-right, bottom-left, bottom-right. llvmpipe (``lp_bld_quad.c``) takes
every derivative finely, the Coarse forms too (GL 4.6, 8.13.1 allows it):
dFdx differences each fragment's own row (TR - TL for the top pair, BR - BL
for the bottom one), dFdy its own column. Outside quads (vertex shaders,
``Shader.run`` without ``quads``) every derivative is 0, as for a value
constant over the quad.
"""

from __future__ import annotations

import numpy as np

from pipeline.simd.quads import ddx, ddy, difference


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

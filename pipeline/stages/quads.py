"""Stage 8b, 2x2 quads: the rasteriser's coverage grown to whole quads, with helper invocations.

GL shades fragments in 2x2 quads so that a fragment shader can difference
a value with its neighbours (dFdx, dFdy, fwidth, and texture()'s level of
detail); a quad's pixels that the triangle does not cover still run the
shader, as helper invocations that never write colour or depth (GL 4.6,
15.2.2 and 8.14.1). As in llvmpipe, a quad is the pixels (2i, 2j) to
(2i + 1, 2j + 1) of one triangle; its four fragments are consecutive rows,
in the order top-left, top-right, bottom-left, bottom-right of llvmpipe's
grid (y grows by one from the first pair to the second):

    row 4k + 0: (2i, 2j)      row 4k + 1: (2i + 1, 2j)
    row 4k + 2: (2i, 2j + 1)  row 4k + 3: (2i + 1, 2j + 1)

Only shaders that take derivatives get quads (``needs_quads``): the others
run one row per covered pixel, as before.
"""

from __future__ import annotations

import numpy as np

from pipeline.glsl import Shader
from pipeline.stages.records import Coverage

# The SPIR-V instructions that read a neighbour in the quad.
DERIVATIVE_OPS = frozenset({
    "OpDPdx", "OpDPdy", "OpFwidth", "OpDPdxFine", "OpDPdyFine", "OpFwidthFine", "OpDPdxCoarse",
    "OpDPdyCoarse", "OpFwidthCoarse", "OpImageSampleImplicitLod", "OpImageSampleDrefImplicitLod",
    "OpImageSampleProjImplicitLod", "OpImageSampleProjDrefImplicitLod", "OpImageQueryLod"})

_DX = np.array([0, 1, 0, 1], np.int32)
_DY = np.array([0, 0, 1, 1], np.int32)


def needs_quads(shader: Shader) -> bool:
    """Whether the fragment shader takes derivatives, explicitly or for a texture's level of detail."""
    return any(inst.name in DERIVATIVE_OPS for fn in shader.module.functions.values()
               for block in fn.blocks.values() for inst in block.body)


def quad_coverage(coverage: Coverage) -> tuple[Coverage, np.ndarray]:
    """(coverage of whole quads, helper (4Q,) bool): four rows per quad, triangles in their order."""
    if len(coverage.x) == 0:
        return coverage, np.zeros(0, bool)
    x, y = coverage.x.astype(np.int64), coverage.y.astype(np.int64)
    qx, qy = x >> 1, y >> 1
    width = int(qx.max()) + 1
    rows = int(qy.max()) + 1
    key = (coverage.triangle.astype(np.int64) * rows + qy) * width + qx
    keys, quad = np.unique(key, return_inverse=True)
    covered = np.zeros((len(keys), 4), bool)
    covered[quad.reshape(-1), (x & 1) + 2 * (y & 1)] = True
    triangle = keys // (rows * width)
    rest = keys % (rows * width)
    x0, y0 = (rest % width * 2).astype(np.int32), (rest // width * 2).astype(np.int32)
    grown = Coverage(np.repeat(triangle, 4).astype(coverage.triangle.dtype),
                     (x0[:, None] + _DX).reshape(-1), (y0[:, None] + _DY).reshape(-1))
    return grown, ~covered.reshape(-1)

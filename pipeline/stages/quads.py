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
    """(coverage of whole quads, helper (4Q,) bool): four rows per quad, triangles in their order, each
    triangle's quads by row, then column."""
    if len(coverage.x) == 0:
        return coverage, np.zeros(0, bool)
    tri = coverage.triangle.astype(np.int64)
    x, y = coverage.x.astype(np.int64), coverage.y.astype(np.int64)
    qx, qy = x >> 1, y >> 1
    position = (x & 1) + 2 * (y & 1)
    # The rasteriser gives each triangle's pixels together: a dense grid of quads over each one's
    # bounding box numbers them in order, without sorting (unless the boxes are mostly empty).
    starts = np.flatnonzero(np.r_[True, tri[1:] != tri[:-1]])
    if len(np.unique(tri[starts])) == len(starts):
        x0, x1 = np.minimum.reduceat(qx, starts), np.maximum.reduceat(qx, starts)
        y0 = np.minimum.reduceat(qy, starts)
        height = np.maximum.reduceat(qy, starts) - y0 + 1
        width = x1 - x0 + 1
        boxes = width * height
        if boxes.sum() <= 8 * len(x) + 4096:
            offset = np.r_[0, np.cumsum(boxes)[:-1]]
            run = np.repeat(np.arange(len(starts)), np.diff(np.r_[starts, len(x)]))
            cell = offset[run] + (qy - y0[run]) * width[run] + (qx - x0[run])
            covered = np.zeros((int(boxes.sum()), 4), bool)
            covered[cell, position] = True
            quads = np.flatnonzero(covered.any(1))
            owner = np.searchsorted(offset, quads, side="right") - 1
            local = quads - offset[owner]
            qx_quad, qy_quad = x0[owner] + local % width[owner], y0[owner] + local // width[owner]
            return _grown(tri[starts][owner], qx_quad, qy_quad, coverage), ~covered[quads].reshape(-1)
    width = int(qx.max()) + 1
    rows = int(qy.max()) + 1
    key = (tri * rows + qy) * width + qx
    keys, quad = np.unique(key, return_inverse=True)
    covered = np.zeros((len(keys), 4), bool)
    covered[quad.reshape(-1), position] = True
    rest = keys % (rows * width)
    return _grown(keys // (rows * width), rest % width, rest // width, coverage), ~covered.reshape(-1)


def _grown(triangle: np.ndarray, qx: np.ndarray, qy: np.ndarray, coverage: Coverage) -> Coverage:
    """The four pixels of each quad (triangle, qx, qy), in quad order."""
    x0, y0 = (qx * 2).astype(np.int32), (qy * 2).astype(np.int32)
    return Coverage(np.repeat(triangle, 4).astype(coverage.triangle.dtype),
                    (x0[:, None] + _DX).reshape(-1), (y0[:, None] + _DY).reshape(-1))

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

from pipeline.gl.stages.records import Coverage, Spans
from pipeline.glsl import Shader

# The SPIR-V instructions that read a neighbour in the quad.
DERIVATIVE_OPS = frozenset({
    "OpDPdx", "OpDPdy", "OpFwidth", "OpDPdxFine", "OpDPdyFine", "OpFwidthFine", "OpDPdxCoarse",
    "OpDPdyCoarse", "OpFwidthCoarse", "OpImageSampleImplicitLod", "OpImageSampleDrefImplicitLod",
    "OpImageSampleProjImplicitLod", "OpImageSampleProjDrefImplicitLod", "OpImageQueryLod"})

def needs_quads(shader: Shader) -> bool:
    """Whether the fragment shader takes derivatives, explicitly or for a texture's level of detail."""
    return any(inst.name in DERIVATIVE_OPS for fn in shader.module.functions.values()
               for block in fn.blocks.values() for inst in block.body)


def quad_coverage(spans: Spans) -> tuple[Coverage, np.ndarray]:
    """(coverage of whole quads, helper (4Q,) bool) from the rasteriser's spans: four rows per quad,
    triangles in their order, each triangle's quads by row, then column.

    A triangle's quads on a pair of rows (2j, 2j + 1) are those its two spans
    touch: one run of columns, or two where the spans are far apart (a thin
    sliver), taken left to right. Each lane's pixel is a helper where its row's
    span does not hold it.
    """
    none = np.zeros(0, np.int32)
    if len(spans.y) == 0:
        return Coverage(np.zeros(0, np.int64), none, none), np.zeros(0, bool)
    big = np.int64(1) << 40
    tri, qy, odd = spans.triangle, spans.y >> 1, (spans.y & 1).astype(bool)
    new_pair = np.r_[True, (tri[1:] != tri[:-1]) | (qy[1:] != qy[:-1])]
    pair = np.cumsum(new_pair) - 1
    n_pairs = int(pair[-1]) + 1
    row_lo, row_hi = np.full((2, n_pairs), big), np.full((2, n_pairs), -big)   # per parity; empty by default
    filled = spans.hi >= spans.lo
    row_lo[odd[filled].astype(np.int64), pair[filled]] = spans.lo[filled]
    row_hi[odd[filled].astype(np.int64), pair[filled]] = spans.hi[filled]
    qa, qb = row_lo >> 1, row_hi >> 1                                   # each row's run of quad columns
    apart = (qa.max(0) > qb.min(0) + 1) & (row_hi >= row_lo).all(0)     # two runs with a gap between them
    left = np.argmin(qa, axis=0)
    # Up to two runs of quads per pair of rows, left one first: (pair, 2) starts and ends.
    start = np.where(apart, qa[left, np.arange(n_pairs)], qa.min(0))
    end = np.where(apart, qb[left, np.arange(n_pairs)], qb.max(0))
    second_start = np.where(apart, qa[1 - left, np.arange(n_pairs)], 1)
    second_end = np.where(apart, qb[1 - left, np.arange(n_pairs)], 0)
    starts = np.stack([start, second_start], 1).reshape(-1)
    count = np.maximum(np.stack([end, second_end], 1).reshape(-1) - starts + 1, 0)
    keep = np.flatnonzero(count)
    owner = keep >> 1                                                   # each run's pair
    starts, count = starts[keep], count[keep]
    lanes = 4 * count
    first_quad = np.cumsum(count) - count
    # Window coordinates are below 2^16 (the viewport's limit) and spans are clamped to it: int32 lanes.
    lane = np.arange(int(lanes.sum()), dtype=np.int32)
    x = ((lane >> 2) << 1) + (lane & 1)
    x += np.repeat((2 * (starts - first_quad)).astype(np.int32), lanes)
    upper = (lane >> 1) & 1                                             # lanes 2 and 3: row 2j + 1
    pair_tri = tri[np.flatnonzero(new_pair)]
    y = np.repeat((2 * qy[np.flatnonzero(new_pair)][owner]).astype(np.int32), lanes) + upper
    helper = _helpers(row_lo[:, owner], row_hi[:, owner], starts, count, first_quad, len(lane))
    return Coverage(np.repeat(pair_tri[owner], lanes), x, y), helper


def _helpers(row_lo: np.ndarray, row_hi: np.ndarray, starts: np.ndarray, count: np.ndarray, first_quad: np.ndarray,
             lanes: int) -> np.ndarray:
    """(lanes,) bool: the lanes of runs of quads whose pixels their row's span does not hold.

    Per run, and per lane k of its quads (x offset k & 1, row k >> 1), the helpers are the quads
    before the span starts and those after it ends: ranges of quads worked out per run, so the
    marking costs what there are of helpers, not a pass over the lanes.
    """
    helper = np.zeros(lanes, bool)
    k = np.arange(4)
    b, p = k & 1, k >> 1                                                # (4,): x offset, row of each lane
    lo, hi = row_lo[p].T, row_hi[p].T                                   # (runs, 4) the lane's row's span
    s, c = starts[:, None], count[:, None]
    lead = np.clip(-((b - lo) // 2) - s, 0, c)                          # quads with 2 (s + q) + b < lo
    trail = np.clip((hi - b) // 2 + 1 - s, 0, c)                        # quads from there on: past hi
    first = np.stack([np.zeros_like(lead), trail], -1).reshape(-1)      # segments of quads [first, end)
    end = np.stack([lead, np.broadcast_to(c, trail.shape)], -1).reshape(-1)
    length = np.maximum(end - first, 0)
    if not length.any():
        return helper
    base = (4 * np.repeat(first_quad, 8) + np.repeat(k, 2)[None, :].repeat(len(starts), 0).reshape(-1) + 4 * first)
    total = int(length.sum())
    step = np.arange(total) - np.repeat(np.cumsum(length) - length, length)
    helper[np.repeat(base, length) + 4 * step] = True
    return helper

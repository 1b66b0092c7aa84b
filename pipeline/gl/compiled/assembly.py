"""Compiled twin of :func:`pipeline.gl.stages.assembly.assemble`: each run of the vertex sequence cut into
lines or triangles in one pass, in Mesa's vertex order, instead of NumPy's masks over every element."""

from __future__ import annotations

import numpy as np

from pipeline.gl.stages import assembly as numpy_stage
from pipeline.gl.stages.records import Primitives, ShadedVertices
from pipeline.numba_start import numba

# The modes cut here, and how many primitives a run of n vertices gives in each.
CUT_MODES = ("lines", "triangles", "line_strip", "line_loop", "triangle_strip", "triangle_fan")
SIZES = {"lines": 2, "line_strip": 2, "line_loop": 2, "triangles": 3, "triangle_strip": 3, "triangle_fan": 3}


@numba.njit(cache=True, nogil=True, inline="always")
def _count(mode, n):  # pragma: no cover - compiled
    if mode == 0:
        return n // 2
    if mode == 1:
        return n // 3
    if mode == 2:
        return max(n - 1, 0)
    if mode == 3:
        return n if n >= 2 else 0
    return max(n - 2, 0)


@numba.njit(cache=True, nogil=True)
def _cut(e, starts, mode, first):  # pragma: no cover - compiled
    """The vertices of each primitive of ``mode`` (CUT_MODES' index) over the runs that begin at ``starts``."""
    runs = starts.shape[0]
    total = 0
    for r in range(runs):
        end = starts[r + 1] if r + 1 < runs else e.shape[0]
        total += _count(mode, end - starts[r])
    out = np.empty((total, 2 if mode <= 3 and mode != 1 else 3), np.int64)
    p = 0
    for r in range(runs):
        s = starts[r]
        n = (starts[r + 1] if r + 1 < runs else e.shape[0]) - s
        for k in range(_count(mode, n)):
            if mode == 0:                                   # lines
                out[p, 0], out[p, 1] = e[s + 2 * k], e[s + 2 * k + 1]
            elif mode == 1:                                 # triangles
                out[p, 0], out[p, 1], out[p, 2] = e[s + 3 * k], e[s + 3 * k + 1], e[s + 3 * k + 2]
            elif mode == 2:                                 # line strip
                out[p, 0], out[p, 1] = e[s + k], e[s + k + 1]
            elif mode == 3:                                 # line loop: back to the run's first vertex at the end
                out[p, 0], out[p, 1] = e[s + k], e[s + k + 1] if k + 1 < n else e[s]
            elif mode == 4:                                 # triangle strip: odd ones keep the winding
                a, b, c = e[s + k], e[s + k + 1], e[s + k + 2]
                if k % 2 == 0:
                    out[p, 0], out[p, 1], out[p, 2] = a, b, c
                elif first:                                 # the provoking vertex i stays first
                    out[p, 0], out[p, 1], out[p, 2] = a, c, b
                else:                                       # i + 2 stays last
                    out[p, 0], out[p, 1], out[p, 2] = b, a, c
            else:                                           # triangle fan around the run's first vertex
                hub, b, c = e[s], e[s + k + 1], e[s + k + 2]
                if first:
                    out[p, 0], out[p, 1], out[p, 2] = b, c, hub
                else:
                    out[p, 0], out[p, 1], out[p, 2] = hub, b, c
            p += 1
    return out


def assemble(shaded: ShadedVertices, mode: str, provoking_vertex: str = "last") -> Primitives:
    """Bit for bit :func:`pipeline.gl.stages.assembly.assemble` (its view of one run of independent
    primitives, its points and its errors are the NumPy stage's own)."""
    e = shaded.elements
    if mode not in CUT_MODES or mode in ("triangles", "lines") and len(shaded.runs) <= 1 \
            and shaded.instance_id is None:
        return numpy_stage.assemble(shaded, mode, provoking_vertex)
    starts = np.asarray(shaded.runs, np.int64) if len(e) else np.zeros(0, np.int64)
    if len(starts) <= 1:
        starts = np.zeros(min(len(starts), 1), np.int64)
    v = _cut(np.ascontiguousarray(e, np.int64), starts, CUT_MODES.index(mode), provoking_vertex == "first")
    return numpy_stage._numbered(shaded, mode, v)

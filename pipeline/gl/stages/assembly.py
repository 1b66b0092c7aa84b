"""Stage 3, primitive assembly: the vertex sequence cut into points, lines or triangles, as GL does.

Each run of the sequence (an instance, a draw of a multi-draw, the vertices
between two primitive restarts) is cut on its own, and its incomplete
trailing primitive dropped. The vertices of each primitive are ordered as
Mesa's draw module orders them (``draw_decompose_tmp.h``), which keeps the
winding and puts the provoking vertex last, or first with
``provoking_vertex="first"`` (glProvokingVertex): a strip's odd triangle
(i, i+1, i+2) is (i+1, i, i+2), or (i, i+2, i+1); a fan's triangle is
(0, i+1, i+2), or (i+1, i+2, 0).

gl_PrimitiveID counts the primitives of each instance from 0, and, as in
llvmpipe, goes on counting across a restart and from one draw of a
multi-draw to the next.

The adjacency modes, which only a geometry shader reads, make primitives of
4 (``lines_adjacency``: each 4 vertices; ``line_strip_adjacency``: i .. i+3)
or 6 vertices (``triangles_adjacency``: each 6; ``triangle_strip_adjacency``:
triangle i from vertices 2i - 2 .. 2i + 6 as GL 4.6's table 10.1 orders them,
an odd last vertex unused), in the order the geometry shader reads them:
the line's or triangle's own vertices and their neighbours (each identical
to llvmpipe's, read back by transform feedback).
"""

from __future__ import annotations

import numpy as np

from pipeline.errors import InputError
from pipeline.gl.stages.records import Primitives, ShadedVertices, Vertices

MODES = ("points", "lines", "line_strip", "line_loop", "triangles", "triangle_strip", "triangle_fan",
         "lines_adjacency", "line_strip_adjacency", "triangles_adjacency", "triangle_strip_adjacency")
# The adjacency modes: the primitives they make, and each primitive's vertices.
ADJACENCY = {"lines_adjacency": ("lines_adjacency", 4), "line_strip_adjacency": ("lines_adjacency", 4),
             "triangles_adjacency": ("triangles_adjacency", 6),
             "triangle_strip_adjacency": ("triangles_adjacency", 6)}


def assemble(shaded: Vertices | ShadedVertices, mode: str, provoking_vertex: str = "last") -> Primitives:
    """Primitives of ``mode`` over the draw's vertex sequence, run by run (module docstring). It reads the
    sequence, its runs and instances only, which vertex fetch makes: a draw assembles before shading."""
    if mode not in MODES:
        raise InputError(f"mode must be one of {', '.join(MODES)}, got {mode!r}")
    e = shaded.elements
    n = len(e)
    if mode in ("triangles", "lines") and len(shaded.runs) <= 1 and shaded.instance_id is None:
        k = 3 if mode == "triangles" else 2       # one run of independent primitives (the usual mesh): a view
        v = e[: n - n % k].reshape(-1, k)
        return Primitives(mode, v.astype(np.int64, copy=False), np.arange(len(v), dtype=np.int64))
    starts = np.asarray(shaded.runs, np.int64) if n else np.zeros(0, np.int64)
    first = provoking_vertex == "first"
    if mode == "points":
        v = e[:, None]
    else:
        # Per element: its place j in its run, the run's length and the run's first element (scalars for one run).
        if len(starts) <= 1:
            j, length, run_start = np.arange(n, dtype=np.int64), n, np.zeros(n, np.int64)
        else:
            lengths = np.diff(np.r_[starts, n])
            run_start = np.repeat(starts, lengths)
            j = np.arange(n, dtype=np.int64) - run_start
            length = np.repeat(lengths, lengths)
        v = _cut(e, mode, j, length, run_start, first)
    return _numbered(shaded, mode, v)


def _cut(e: np.ndarray, mode: str, j: np.ndarray, length: np.ndarray | int, run_start: np.ndarray,
         first: bool) -> np.ndarray:
    """The vertices of each line or triangle of ``mode``: element ``p`` is at place ``j[p]`` of a run
    ``length[p]`` long that starts at element ``run_start[p]`` (one run: ``length`` is a number, and
    the primitives of a strip, loop or fan start at consecutive elements, read as slices)."""
    one = isinstance(length, int)
    if mode == "triangle_strip_adjacency":
        return _strip_adjacency(e, j, length)
    if mode in ADJACENCY:              # groups of 4 or 6, or a strip's windows of 4
        k = ADJACENCY[mode][1]
        p = np.flatnonzero(((j % k == 0) if mode != "line_strip_adjacency" else True) & (j + k - 1 < length))
        return np.stack([e[p + i] for i in range(k)], axis=1)
    if mode == "lines":
        p = np.flatnonzero((j % 2 == 0) & (j + 1 < length))
        return np.stack([e[p], e[p + 1]], axis=1)
    if mode == "triangles":
        p = np.flatnonzero((j % 3 == 0) & (j + 2 < length))
        return np.stack([e[p], e[p + 1], e[p + 2]], axis=1)
    start = {"line_strip": 0, "line_loop": 0, "triangle_strip": 0, "triangle_fan": 1}[mode]
    stop = {"line_strip": 1, "line_loop": 0, "triangle_strip": 2, "triangle_fan": 1}[mode]   # places left after
    if one:
        p = np.arange(start, max(length - stop, start), dtype=np.int64) if not (mode == "line_loop" and length < 2) \
            else np.zeros(0, np.int64)
    else:
        p = np.flatnonzero((j >= start) & (j + stop < length) & ((length >= 2) if mode == "line_loop" else True))

    def at(offset: int) -> np.ndarray:               # the element ``offset`` after each primitive's first
        return e[p[0] + offset: p[0] + offset + len(p)] if one and len(p) else e[p + offset]

    if mode == "line_strip":
        return np.stack([at(0), at(1)], axis=1)
    if mode == "line_loop":
        # Each run's segments, then the one from its last vertex back to its first.
        if one:
            return np.stack([at(0), np.roll(e, -1)[: len(p)]], axis=1)
        ends = length[p]        # type: ignore[index]
        return np.stack([at(0), e[np.where(j[p] + 1 < ends, p + 1, run_start[p])]], axis=1)
    if mode == "triangle_strip":
        odd = (j[p] % 2 == 1)
        a, b, c = at(0), at(1), at(2)
        if first:       # the provoking vertex i stays first
            return np.stack([a, np.where(odd, c, b), np.where(odd, b, c)], axis=1)
        return np.stack([np.where(odd, b, a), np.where(odd, a, b), c], axis=1)   # i + 2 stays last
    # triangle_fan
    hub, b, c = e[run_start[p]], at(0), at(1)
    return np.stack([b, c, hub] if first else [hub, b, c], axis=1)


def _strip_adjacency(e: np.ndarray, j: np.ndarray, length: np.ndarray | int) -> np.ndarray:
    """triangle_strip_adjacency's triangles, GL 4.6's table 10.1: triangle i of a run is read from its
    elements 2i - 2 .. 2i + 6, in an order that depends on whether it is the first, the last (or both)
    and on i's parity."""
    p = np.flatnonzero((j % 2 == 0) & (j + 5 < length))
    i = j[p] // 2
    count = (np.broadcast_to(length, j.shape)[p] - 4) // 2        # the run's triangles
    first, last = i == 0, i == count - 1
    case = np.where(first, np.where(last, 0, 1), np.where(i % 2 == 1, 2, 4) + last)
    return e[p[:, None] + _STRIP_ADJACENCY[case]]


# triangle_strip_adjacency's vertices of triangle i, from element 2i, by case: the only triangle, the first
# of several; a middle and a last one of odd i; a middle and a last one of even i.
_STRIP_ADJACENCY = np.array([[0, 1, 2, 5, 4, 3], [0, 1, 2, 6, 4, 3], [2, -2, 0, 3, 4, 6], [2, -2, 0, 3, 4, 5],
                             [0, -2, 2, 6, 4, 3], [0, -2, 2, 5, 4, 3]])


def _numbered(shaded: Vertices | ShadedVertices, mode: str, v: np.ndarray) -> Primitives:
    """The primitives with their numbers in the draw and, instanced, their instance and gl_PrimitiveID."""
    kind, k = ADJACENCY[mode] if mode in ADJACENCY else \
        ("points", 1) if mode == "points" else ("lines", 2) if mode.startswith("line") else ("triangles", 3)
    v = v.astype(np.int64, copy=False).reshape(-1, k)
    count = len(v)
    if shaded.instance_id is None or count == 0:
        return Primitives(kind, v, np.arange(count, dtype=np.int64))
    instance = np.asarray(shaded.instance_id)[v[:, 0]]
    # Primitives come instance after instance: each instance's first one is gl_PrimitiveID 0.
    begins = np.flatnonzero(np.r_[True, instance[1:] != instance[:-1]])
    local = np.arange(count, dtype=np.int64) - np.repeat(begins, np.diff(np.r_[begins, count]))
    return Primitives(kind, v, np.arange(count, dtype=np.int64), instance.astype(np.int32), local)

"""Compiled twin of vertex fetch's index reading (:class:`pipeline.gl.stages.fetch.Indexing`): one pass over
a draw's indices for the restart test, the base vertex and the range check (without a restart index that
any index can equal, one that vectorises: the range is checked on the least and greatest vertex), and one
over the vertex numbers to see whether every vertex is used, instead of a NumPy pass for each; and a piece
of a big draw's vertices renumbered in three compiled passes."""

from __future__ import annotations

import numpy as np

from pipeline.gl.stages import fetch as numpy_stage
from pipeline.gl.stages.fetch import Indexing, index_type
from pipeline.numba_start import numba


@numba.njit(cache=True, nogil=True)
def _elements(indices, base, n, restart, mask, sequence, runs):  # pragma: no cover - compiled
    """Vertex numbers into ``sequence`` and run starts into ``runs`` (``restart`` is one an index can
    equal); (-1, 0) at the first index out of range, else how many of each were written."""
    kept, cut = 0, 1
    runs[0] = 0
    for i in range(indices.shape[0]):
        raw = np.int64(indices[i])
        if (raw & mask) == restart:
            runs[cut] = kept
            cut += 1
            continue
        vertex = raw + base
        if vertex < 0 or vertex >= n:
            return -1, 0
        sequence[kept] = vertex
        kept += 1
    return kept, cut


@numba.njit(cache=True, nogil=True)
def _offset(indices, base, sequence):  # pragma: no cover - compiled
    """Vertex numbers (``base`` added) into ``sequence``, for a draw with no restart index; their least and
    greatest (no test in the loop, which vectorises)."""
    lo, hi = np.int64(np.iinfo(np.int64).max), np.int64(np.iinfo(np.int64).min)
    for i in range(indices.shape[0]):
        vertex = np.int64(indices[i]) + base
        sequence[i] = vertex
        lo, hi = min(lo, vertex), max(hi, vertex)
    return lo, hi


@numba.njit(cache=True, nogil=True)
def _every_vertex(sequence, n):  # pragma: no cover - compiled
    seen = np.zeros(n, np.bool_)
    for v in sequence:
        seen[v] = True
    missing = 0
    for i in range(n):
        missing += not seen[i]
    return missing == 0


def draw_elements(indices: np.ndarray, start: int, base: int, n: int,
                  restart_index: int | None) -> tuple[np.ndarray, np.ndarray]:
    """Bit for bit :func:`pipeline.gl.stages.fetch.draw_elements` (its error for an index out of range too)."""
    mask = int(np.iinfo(index_type(indices)).max)
    restart = -1 if restart_index is None or not 0 <= restart_index <= mask else restart_index
    if restart < 0:                    # no index can be the restart index: every one is a vertex
        sequence = np.empty(len(indices), np.int64)
        lo, hi = _offset(indices, np.int64(base), sequence)
        if len(indices) and (lo < 0 or hi >= n):
            return numpy_stage.draw_elements(indices, start, base, n, restart_index)     # which raises
        return sequence, np.zeros(1, np.int64)
    sequence, runs = np.empty(len(indices), np.int64), np.empty(len(indices) + 1, np.int64)
    kept, cuts = _elements(indices, np.int64(base), np.int64(n), np.int64(restart), np.int64(mask), sequence, runs)
    if kept < 0:
        return numpy_stage.draw_elements(indices, start, base, n, restart_index)     # which raises, as it words it
    return sequence[:kept], runs[:cuts if restart_index is not None else 1]


def uses_every_vertex(sequence: np.ndarray, n: int) -> bool:
    """Bit for bit :func:`pipeline.gl.stages.fetch.uses_every_vertex`."""
    return bool(len(sequence)) and bool(_every_vertex(sequence, n))


@numba.njit(cache=True, nogil=True)
def _piece_vertices(corners, used, rows):  # pragma: no cover - compiled
    """The corners' span marked, its marked vertices numbered in order into ``used`` (how many returned),
    each corner's number into ``rows``."""
    lo = hi = corners[0]
    for c in corners:
        lo, hi = min(lo, c), max(hi, c)
    marked = np.zeros(hi - lo + 1, np.bool_)
    for c in corners:
        marked[c - lo] = True
    rank = np.empty(hi - lo + 1, np.int64)
    count = 0
    for i in range(marked.shape[0]):
        if marked[i]:
            used[count] = lo + i
            rank[i] = count
            count += 1
    for j in range(corners.shape[0]):
        rows[j] = rank[corners[j] - lo]
    return count


def piece_vertices(corners: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Bit for bit :func:`pipeline.gl.stages.fetch.piece_vertices`."""
    if not len(corners):
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    corners = np.ascontiguousarray(corners, np.int64)
    used, rows = np.empty(len(corners), np.int64), np.empty(len(corners), np.int64)
    return used[:_piece_vertices(corners, used, rows)], rows


INDEXING = Indexing(draw_elements, uses_every_vertex, piece_vertices)

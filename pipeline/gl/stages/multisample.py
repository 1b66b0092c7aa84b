"""Multisampling: which of a pixel's samples each triangle covers, their depths, and the sample mask.

As llvmpipe does it with 4 samples a pixel (lp_rast.c, lp_setup_tri.c):
the vertices are snapped to the 1/256-pixel grid with the origin at the
pixel's corner (``round(c * 256)``, not at its centre as for one sample),
and sample s of pixel (i, j) is the grid point (256 i, 256 j) plus its
position :data:`SAMPLE_POSITIONS` (GL_SAMPLE_POSITION, measured: D3D's
standard pattern), tested with the same edge functions and tie rule as a
pixel centre (:mod:`pipeline.gl.stages.raster`). The fragment shader runs
once for each pixel with any sample covered, at the pixel centre; depth is
interpolated at each sample; the per-fragment operations then run for each
covered sample (:func:`sample_rows`), and a sample is covered when the
triangle covers it and the sample mask keeps it:

    mask = coverage & sample_mask & coverage_value(sample_coverage) & alpha_to_coverage(alpha)

``sample_coverage`` (value, invert) keeps the first floor(value * 4) samples
(inverted: the others), as Mesa's state tracker makes it (st_atom_msaa.c);
alpha-to-coverage keeps sample s where the fragment's alpha > s / 4, as
gallivm's lp_build_sample_alpha_to_coverage does.

Lines are llvmpipe's rectangles then (:func:`pipeline.gl.stages.setup.rectangular_quads`),
tested the same way, but only in the 64x64 tiles their bounding box, rounded
as for pixel centres, bins them into (:func:`binned_spans`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from typing import NamedTuple

import numpy as np

from pipeline.gl.stages.interpolate import Column, evaluate
from pipeline.gl.stages.raster import ONE, Edges, row_spans, spans
from pipeline.gl.stages.records import Coverage, Fragments, Spans, WindowPrimitives

F32 = np.float32
SAMPLES = 4
# GL_SAMPLE_POSITION of llvmpipe's 4 samples (lp_sample_pos_4x), from the pixel's bottom-left corner.
SAMPLE_POSITIONS = ((0.375, 0.125), (0.875, 0.375), (0.125, 0.625), (0.625, 0.875))
# The same on the 1/256 grid.
FIXED_POSITIONS = np.array([[round(x * ONE), round(y * ONE)] for x, y in SAMPLE_POSITIONS], np.int64)
TILE = 64                        # llvmpipe's tiles (TILE_SIZE), in pixels, from the window's origin
# How far (1/256 pixels) the rows a triangle's samples cover reach past those of its pixel centres, up or down.
ROW_REACH = int(np.abs(ONE // 2 - FIXED_POSITIONS[:, 1]).max())


class SampleSpans(NamedTuple):
    """Each (triangle, row) any sample covers: the union of the samples' spans, and each sample's own."""

    union: Spans                 # the pixels that run the fragment shader (may hold a pixel of no sample)
    lo: np.ndarray               # (S, R) each sample's first covered column on row r (> hi: none)
    hi: np.ndarray               # (S, R)
    key: np.ndarray              # (R,) sorted triangle * rows + (y - first row), to find a fragment's row
    first_row: int
    rows: int


def corner_grid(tris: WindowPrimitives) -> np.ndarray:
    """(T, 3, 2) int64 vertex positions on the 1/256 grid from the pixel corner, as llvmpipe snaps them when
    it multisamples (pixel offset 0): round(c * 256) in float32, ties to even. That is the grid culling
    (triangles) or setup (points and lines) put them on, from the pixel centre, plus 128: the two float32
    roundings, of (c - 0.5) * 256 and of c * 256, differ by exactly 128 wherever c - 0.5 is exact (abs(c) < 2^22)."""
    return tris.pos_fixed + ONE // 2                # type: ignore[operator]


def sample_spans(tris: WindowPrimitives, bounds: tuple[int, int, int, int],
                 of_rows: Callable[[Edges], Spans] = row_spans,
                 region: tuple[int, int, int, int] | None = None) -> SampleSpans:
    """The spans of each sample of ``tris`` inside ``bounds`` (x0, y0, x1, y1), and their union per row;
    ``of_rows`` walks the rows (:func:`pipeline.gl.stages.raster.row_spans` or its compiled twin);
    ``region`` is the draw's whole box (``bounds`` may be a band of its rows), where lines are binned."""
    grid = corner_grid(tris)
    per_sample = [spans(replace(tris, pos_fixed=grid - FIXED_POSITIONS[s]), bounds, of_rows) for s in range(SAMPLES)]
    if tris.bins is not None:
        per_sample = [binned_spans(part, tris.bins, region or bounds) for part in per_sample]
    first_row, rows = bounds[1], max(bounds[3] - bounds[1], 1)
    # Each triangle's rows of any sample, in order (a sample's spans come triangle by triangle, row by row).
    n_tris, big = len(tris.primitive_id), np.iinfo(np.int64).max // 2
    row_lo, row_hi = np.full(n_tris, big), np.full(n_tris, -big)
    for part in per_sample:
        count = np.bincount(part.triangle, minlength=n_tris)
        start, has = np.cumsum(count) - count, count > 0
        row_lo[has] = np.minimum(row_lo[has], part.y[start[has]])
        row_hi[has] = np.maximum(row_hi[has], part.y[start[has] + count[has] - 1])
    n_rows = np.maximum(row_hi - row_lo + 1, 0)
    offset = np.cumsum(n_rows) - n_rows
    n = int(n_rows.sum())
    triangle = np.repeat(np.arange(n_tris), n_rows)
    y = np.arange(n) - np.repeat(offset - row_lo, n_rows)
    key = triangle * rows + (y - first_row)
    lo = np.full((SAMPLES, n), big, np.int64)
    hi = np.full((SAMPLES, n), -big, np.int64)
    for s, part in enumerate(per_sample):
        at = offset[part.triangle] + part.y - row_lo[part.triangle]
        lo[s, at], hi[s, at] = part.lo, part.hi
    empty = lo > hi
    union_lo = np.where(empty, np.iinfo(np.int64).max // 2, lo).min(axis=0)
    union_hi = np.where(empty, np.iinfo(np.int64).min // 2, hi).max(axis=0)
    none = empty.all(axis=0)                           # rows where no sample's span has a pixel
    union_lo, union_hi = np.where(none, 0, union_lo), np.where(none, -1, union_hi)
    union = Spans(triangle, y, union_lo, union_hi)
    return SampleSpans(union, lo, hi, key, first_row, rows)


def binned_spans(part: Spans, bins: np.ndarray, region: tuple[int, int, int, int]) -> Spans:
    """``part`` cut to what llvmpipe rasterises of each multisampled line: the 64x64 tiles its bounding box
    ``bins`` (T, 4, inclusive pixels; :func:`pipeline.gl.stages.setup.line_bins`) meets (lp_setup_bin_triangle
    bins a primitive into those tiles only, and the tile's rasteriser tests every sample in it), nothing of a
    line whose box misses the draw's ``region`` (x0, y0, x1, y1 exclusive; u_rect_test_intersection)."""
    x0, y0, x1, y1 = (np.take(bins[:, k], part.triangle) for k in range(4))
    misses = (x0 > region[2] - 1) | (x1 < region[0]) | (y0 > region[3] - 1) | (y1 < region[1])
    rows = (part.y >= np.maximum(y0, 0) // TILE * TILE) & (part.y < (y1 // TILE + 1) * TILE) & ~misses
    lo = np.maximum(part.lo, np.maximum(x0, 0) // TILE * TILE)
    hi = np.minimum(part.hi, (x1 // TILE + 1) * TILE - 1)
    return Spans(part.triangle, part.y, np.where(rows, lo, 0), np.where(rows, hi, -1))


def coverage_masks(table: SampleSpans, coverage: Coverage, of_union: bool = False) -> np.ndarray:
    """(F,) uint8 the samples (bit s: sample s) of each fragment's pixel its triangle covers; ``of_union``:
    ``coverage`` is the pixels of ``table.union``, row by row (so each fragment's row is known)."""
    if of_union:
        widths = np.maximum(table.union.hi - table.union.lo + 1, 0)
        r = np.repeat(np.arange(len(widths)), widths)
        found = np.ones(len(r), bool)
    else:
        key = coverage.triangle.astype(np.int64) * table.rows + (coverage.y.astype(np.int64) - table.first_row)
        r = np.minimum(np.searchsorted(table.key, key), max(len(table.key) - 1, 0))
        found = table.key[r] == key if len(table.key) else np.zeros(len(key), bool)
    x = coverage.x.astype(np.int64)
    mask = np.zeros(len(r), np.uint8)
    for s in range(SAMPLES):
        inside = found & (x >= table.lo[s, r]) & (x <= table.hi[s, r]) if len(table.key) else found
        mask |= inside.astype(np.uint8) << s
    return mask


def sample_depths(z_plane: np.ndarray, t: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """(S, F) float32 window z at each sample of each fragment: the z plane (3, 1, T) of its triangle ``t``,
    set up from the pixel corner, evaluated at the sample's position."""
    coef = np.take(z_plane, t, axis=2)
    out = np.empty((SAMPLES, len(t)), F32)
    for s, (sx, sy) in enumerate(SAMPLE_POSITIONS):
        out[s] = evaluate(coef, x.astype(np.float64) + sx, y.astype(np.float64) + sy)[0]
    return out


def centroid_offsets(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(F,) float64 x and y in the pixel where a ``centroid`` input is interpolated, as llvmpipe picks it
    (calc_centroid_offsets): the centre where all samples or none are covered, else the first covered
    sample's position."""
    x, y = np.full(len(mask), 0.5), np.full(len(mask), 0.5)
    for s in range(SAMPLES - 1, -1, -1):
        hit = (mask >> s) & 1 == 1
        x, y = np.where(hit, SAMPLE_POSITIONS[s][0], x), np.where(hit, SAMPLE_POSITIONS[s][1], y)
    full = mask == (1 << SAMPLES) - 1
    return np.where(full, 0.5, x), np.where(full, 0.5, y)


def centroid_varyings(tri_planes: np.ndarray, layout: list[Column], names: frozenset[str], t: np.ndarray,
                      x: np.ndarray, y: np.ndarray, mask: np.ndarray, w: np.ndarray) -> dict[str, np.ndarray]:
    """The ``centroid`` varyings ``names`` of fragments at pixels (x, y) of triangles ``t``: their planes
    (3, P, T) evaluated at :func:`centroid_offsets`, perspective-correct ones times the centre's ``w``."""
    ox, oy = centroid_offsets(mask)
    out = {}
    for c in layout:
        if c.name not in names:
            continue
        coef = np.take(tri_planes[:, c.start:c.start + c.width], t, axis=2)
        v = evaluate(coef, x.astype(np.float64) + ox, y.astype(np.float64) + oy)
        if c.perspective:
            v *= w
        out[c.name] = np.ascontiguousarray(v.T).reshape((len(t),) + c.shape).astype(c.dtype, copy=False)
    return out


def per_sample_fragments(f: Fragments, t: np.ndarray, tri_planes: np.ndarray, layout: list[Column],
                         at_sample: frozenset[str]) -> tuple[Fragments, np.ndarray]:
    """Per-sample shading: one fragment for each covered sample of each of ``f`` (triangles ``t``), with its
    sample's mask, depth (gl_FragCoord.z too), gl_SampleID and position, and the varyings ``at_sample``
    interpolated there (times the pixel centre's w where perspective-correct, as llvmpipe does); the
    others keep the centre's values."""
    rows = sample_rows(f.x, f.sample_mask)
    i, s = rows.fragment, rows.sample

    def take(a: np.ndarray) -> np.ndarray:
        return np.take(a, i, axis=0)

    position = np.asarray(SAMPLE_POSITIONS, F32)[s]
    x, y, inv_w = take(f.x), take(f.y), take(f.inv_w)
    varyings = {k: take(v) for k, v in f.varyings.items()}
    with np.errstate(divide="ignore"):
        w = F32(1) / inv_w
    for c in layout:
        if c.name not in at_sample:
            continue
        coef = np.take(tri_planes[:, c.start:c.start + c.width], t[i], axis=2)
        v = evaluate(coef, x + position[:, 0].astype(np.float64), y + position[:, 1].astype(np.float64))
        if c.perspective:
            v *= w
        varyings[c.name] = np.ascontiguousarray(v.T).reshape((len(i),) + c.shape).astype(c.dtype, copy=False)
    out = Fragments(x, y, f.sample_depth[s, i], inv_w, take(f.front_facing), take(f.primitive_id), varyings,
                    None if f.point_coord is None else take(f.point_coord), None,
                    (1 << s).astype(np.uint8), f.sample_depth[:, i], s.astype(np.int32), position)
    return out, t[i]


def state_mask(sample_mask: int | None, sample_coverage: tuple[float, bool] | None) -> int:
    """The samples GL_SAMPLE_MASK and GL_SAMPLE_COVERAGE keep, as Mesa's state tracker combines them."""
    mask = (1 << SAMPLES) - 1
    if sample_coverage is not None:
        value, invert = sample_coverage
        kept = (1 << int(np.float32(value) * np.float32(SAMPLES))) - 1
        mask &= ~kept if invert else kept
    if sample_mask is not None:
        mask &= sample_mask
    return mask & ((1 << SAMPLES) - 1)


def alpha_coverage(alpha: np.ndarray) -> np.ndarray:
    """(F,) uint8 the samples GL_SAMPLE_ALPHA_TO_COVERAGE keeps: sample s where alpha > s / 4."""
    alpha = np.asarray(alpha, F32)
    mask = np.zeros(len(alpha), np.uint8)
    for s in range(SAMPLES):
        mask |= (alpha > F32(s / SAMPLES)).astype(np.uint8) << s
    return mask


class SampleRows(NamedTuple):
    """The covered samples of a chunk's fragments, one row each: the fragment, and the sample's column."""

    fragment: np.ndarray          # (N,) row of the fragments
    x: np.ndarray                 # (N,) column in the sample buffer: S x + s
    sample: np.ndarray            # (N,) s


def sample_rows(x: np.ndarray, mask: np.ndarray) -> SampleRows:
    """One row per set bit of each fragment's ``mask``, fragment by fragment, samples in order (so that the
    per-fragment stages see a pixel's samples in primitive order, as its fragments)."""
    count = np.take(_BITS, mask)
    fragment = np.repeat(np.arange(len(mask)), count)
    k = np.arange(len(fragment)) - np.repeat(np.cumsum(count) - count, count)     # which set bit of its mask
    sample = np.take(_NTH_BIT.reshape(-1), np.take(mask, fragment).astype(np.int64) * SAMPLES + k)
    column = np.take(x, fragment).astype(np.int64)
    column *= SAMPLES
    column += sample
    return SampleRows(fragment, column, sample)


_BITS = np.array([bin(m & 0xF).count("1") for m in range(256)], np.int64)
# _NTH_BIT[m, k]: the k-th set bit of mask m (of the low 4 bits).
_NTH_BIT = np.array([[([s for s in range(SAMPLES) if m >> s & 1] + [0] * SAMPLES)[k] for k in range(SAMPLES)]
                     for m in range(256)], np.int64)

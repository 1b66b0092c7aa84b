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
"""

from __future__ import annotations

from dataclasses import replace
from typing import NamedTuple

import numpy as np

from pipeline.gl.stages.interpolate import evaluate
from pipeline.gl.stages.raster import ONE, spans
from pipeline.gl.stages.records import Coverage, Spans, WindowPrimitives

F32 = np.float32
SAMPLES = 4
# GL_SAMPLE_POSITION of llvmpipe's 4 samples (lp_sample_pos_4x), from the pixel's bottom-left corner.
SAMPLE_POSITIONS = ((0.375, 0.125), (0.875, 0.375), (0.125, 0.625), (0.625, 0.875))
# The same on the 1/256 grid.
FIXED_POSITIONS = np.array([[round(x * ONE), round(y * ONE)] for x, y in SAMPLE_POSITIONS], np.int64)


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
    it multisamples (pixel offset 0): round(c * 256) in float32, ties to even; points and lines keep the
    grid positions their setup made (which are from the pixel centre: 128 more here)."""
    if tris.pos_fixed is not None:
        return tris.pos_fixed + ONE // 2
    with np.errstate(invalid="ignore", over="ignore"):
        grid = tris.pos_window[..., :2].astype(F32) * F32(ONE)
        return np.rint(grid).astype(np.int64)


def sample_spans(tris: WindowPrimitives, bounds: tuple[int, int, int, int], multisample: bool = True) -> SampleSpans:
    """The spans of each sample of ``tris`` inside ``bounds`` (x0, y0, x1, y1), and their union per row.

    Without ``multisample`` (GL_MULTISAMPLE off) every sample takes the
    pixel centre's coverage, as one sample would give it.
    """
    if multisample:
        grid = corner_grid(tris)
        per_sample = [spans(replace(tris, pos_fixed=grid - FIXED_POSITIONS[s]), bounds) for s in range(SAMPLES)]
    else:
        per_sample = [spans(tris, bounds)] * SAMPLES
    first_row, rows = bounds[1], max(bounds[3] - bounds[1], 1)
    keys = [s.triangle * rows + (s.y - first_row) for s in per_sample]
    key, inverse = np.unique(np.concatenate(keys), return_inverse=True)
    n = len(key)
    lo = np.full((SAMPLES, n), np.iinfo(np.int64).max // 2, np.int64)
    hi = np.full((SAMPLES, n), np.iinfo(np.int64).min // 2, np.int64)
    start = 0
    for s, part in enumerate(per_sample):
        at = inverse[start:start + len(part.y)]
        start += len(part.y)
        lo[s, at], hi[s, at] = part.lo, part.hi
    empty = lo > hi
    union_lo = np.where(empty, np.iinfo(np.int64).max // 2, lo).min(axis=0)
    union_hi = np.where(empty, np.iinfo(np.int64).min // 2, hi).max(axis=0)
    none = empty.all(axis=0)                           # rows where no sample's span has a pixel
    union_lo, union_hi = np.where(none, 0, union_lo), np.where(none, -1, union_hi)
    union = Spans(key // rows, key % rows + first_row, union_lo, union_hi)
    return SampleSpans(union, lo, hi, key, first_row, rows)


def coverage_masks(table: SampleSpans, coverage: Coverage) -> np.ndarray:
    """(F,) uint8 the samples (bit s: sample s) of each fragment's pixel its triangle covers."""
    key = coverage.triangle.astype(np.int64) * table.rows + (coverage.y.astype(np.int64) - table.first_row)
    r = np.minimum(np.searchsorted(table.key, key), max(len(table.key) - 1, 0))
    found = table.key[r] == key if len(table.key) else np.zeros(len(key), bool)
    x = coverage.x.astype(np.int64)
    mask = np.zeros(len(key), np.uint8)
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
    bits = (mask[:, None] >> np.arange(SAMPLES, dtype=np.uint8)) & 1          # (F, S)
    fragment, sample = np.nonzero(bits)
    return SampleRows(fragment, x[fragment].astype(np.int64) * SAMPLES + sample, sample)

"""The per-fragment stages of an untraced triangle draw fused by screen bands: rasterise, (early) depth test and
interpolate in one kernel, the fragment shader, then (late) depth test, blending and the colour write in another.

llvmpipe bins triangles into tiles and each thread takes a tile through
every stage, so no per-fragment array outlives its tile. So here: the
framebuffer's rows are cut into bands (:func:`bands`), each triangle is
binned into the bands its rows reach (:func:`bin_triangles`, in draw
order), and each band is one task: :func:`band_fragments` walks the band's
triangles row by row and pixel by pixel, with the NumPy stages' arithmetic
(:func:`pipeline.gl.stages.raster.edges` and ``row_spans`` for coverage,
``interpolate.evaluate`` for the planes, ``per_fragment.depth_test`` for the
test), testing depth before it interpolates when the test comes before the
shader, so that only the fragments that pass are interpolated and shaded;
:func:`band_writes` then tests (after the shader), converts, blends and
writes them. A band owns its pixels, so bands run side by side on any
thread while every pixel still sees its fragments in primitive order: the
same bits as the chunked stages. A band's fragments that would not fit the
buffers (``capacity``) are left for the next call, which resumes at that
triangle. A fragment shader that takes derivatives gets its fragments in 2x2
quads with helper invocations from :func:`band_quads` instead, the quads of
:mod:`pipeline.gl.stages.quads`; the bands' edges are even rows, so each quad
lies in one band.
"""

from __future__ import annotations

import numpy as np

from pipeline.gl.compiled.per_fragment import _EQUATION, _FACTOR, _FUNC, _equation, _factor, _passes, _unorm8
from pipeline.gl.stages.raster import ONE
from pipeline.numba_start import numba

# The state's names as the codes the kernels take.
DEPTH_FUNC_CODES, BLEND_FACTOR_CODES, BLEND_EQUATION_CODES = _FUNC, _FACTOR, _EQUATION


def bands(y0: int, y1: int, width: int, fragments: int) -> np.ndarray:
    """Row boundaries (B + 1,) cutting rows [y0, y1) into bands of about ``fragments`` pixels, an even
    number of rows each, cut at even rows (the first band one row short where y0 is odd), so that no 2x2
    quad, rows (2j, 2j + 1), straddles two bands."""
    rows = max(2, (fragments // max(width, 1)) & ~1)
    return np.r_[y0, np.arange((y0 & ~1) + rows, y1, rows), y1].astype(np.int64)


@numba.njit(cache=True, nogil=True)
def _row_range(fixed, window, t, y0, y1):  # pragma: no cover - compiled
    """The rows [lo, hi] of triangle t inside rows [y0, y1), as raster.edges bounds them (lo > hi: none)."""
    for v in range(3):
        for a in range(2):
            if not np.isfinite(window[t, v, a]):
                return 0, -1
    ymin = min(fixed[t, 0, 1], fixed[t, 1, 1], fixed[t, 2, 1])
    ymax = max(fixed[t, 0, 1], fixed[t, 1, 1], fixed[t, 2, 1])
    return max(-((-ymin) // ONE), y0), min(ymax // ONE, y1 - 1)


@numba.njit(cache=True, nogil=True)
def _bin(fixed, window, edges, start, order):  # pragma: no cover - compiled
    """With ``order`` empty, count each band's triangles into start[b + 1]; else fill order at start[b]..."""
    fill = order.shape[0] > 0
    n = edges.shape[0] - 1
    y0, y1 = edges[0], edges[n]
    base = y0 & ~1                                # the bands are cut every ``rows`` rows from here (bands())
    rows = edges[1] - base if n > 0 else 1
    for t in range(fixed.shape[0]):
        lo, hi = _row_range(fixed, window, t, y0, y1)
        if lo > hi:
            continue
        for b in range((lo - base) // rows, min((hi - base) // rows, n - 1) + 1):
            if fill:
                order[start[b]] = t
                start[b] += 1
            else:
                start[b + 1] += 1


def bin_triangles(fixed: np.ndarray, window: np.ndarray, edges: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each band's triangles, in draw order: (start (B + 1,), triangles) with band b's at start[b]:start[b + 1]."""
    start = np.zeros(len(edges), np.int64)
    _bin(fixed, window, edges, start, np.zeros(0, np.int64))
    start = np.cumsum(start)
    order = np.empty(int(start[-1]), np.int64)
    fill = start[:-1].copy()
    _bin(fixed, window, edges, fill, order)
    return start, order


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _setup(fixed, t, col_bounds, e):  # pragma: no cover - compiled
    """Triangle t's edge functions into e (9,) int64 as (dx, dy, c) per edge, as raster.edges makes them, and
    its columns' range inside col_bounds = (x0, x1): (its snapped area is not zero, it is wound
    counter-clockwise, first column, last column)."""
    x0, y0 = fixed[t, 0, 0], fixed[t, 0, 1]
    x1, y1 = fixed[t, 1, 0], fixed[t, 1, 1]
    x2, y2 = fixed[t, 2, 0], fixed[t, 2, 1]
    area = (x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0)
    if area == 0:
        return False, False, 0, -1
    if area > 0:                                  # wound clockwise (y up): vertices 1 and 2 swapped
        x1, x2 = x2, x1
        y1, y2 = y2, y1
    xs = (x0, x1, x2)
    ys = (y0, y1, y2)
    for k in range(3):
        xk, yk = xs[k], ys[k]
        dx = xk - xs[(k + 1) % 3]
        dy = yk - ys[(k + 1) % 3]
        e[3 * k] = dx
        e[3 * k + 1] = dy
        e[3 * k + 2] = dy * xk - dx * yk + (1 if dy < 0 or (dy == 0 and dx > 0) else 0)   # the tie rule
    col_lo = max(-((-min(x0, x1, x2)) // ONE), col_bounds[0])
    col_hi = min(max(x0, x1, x2) // ONE, col_bounds[1] - 1)
    return True, area > 0, col_lo, col_hi


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _span(e, y, col_lo, col_hi):  # pragma: no cover - compiled
    """Row y's covered columns [lo, hi] (hi < lo: none), as raster.row_spans finds them."""
    big_y = np.float64(y * ONE)
    lo = np.float64(col_lo)
    hi = np.float64(col_hi)
    for k in range(3):
        a = np.float64(e[3 * k + 2]) + np.float64(e[3 * k]) * big_y
        b = np.float64(e[3 * k + 1] * ONE)
        if b > 0:
            hi = min(hi, np.ceil(a / b) - 1)
        elif b < 0:
            lo = max(lo, np.floor(a / b) + 1)
        elif a <= 0:
            hi = -1.0
    first = np.int64(lo)
    return first, max(np.int64(hi), first - 1)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _planes(window, inv_w, vary, perspective, t, ccw, first, coef, pixel_offset):  # pragma: no cover - compiled
    """Triangle t's planes into coef (3, P) float64, as interpolate.triangle_planes sets them up in float32 (from
    ``pixel_offset``, float32): z, 1/w, then the varyings vary[t] (3, V) (times 1/w where perspective), the
    vertices in setup's order (interpolate.setup_order: one wound counter-clockwise turned over, as (v1, v0, v2),
    or under the ``first`` provoking-vertex convention as (v0, v2, v1))."""
    o0, o1, o2 = 0, 1, 2
    if ccw:
        if first:
            o1, o2 = 2, 1
        else:
            o0, o1 = 1, 0
    x0, y0 = window[t, o0, 0], window[t, o0, 1]
    x1, y1 = window[t, o1, 0], window[t, o1, 1]
    x2, y2 = window[t, o2, 0], window[t, o2, 1]
    dx01, dy01 = x0 - x1, y0 - y1
    dx20, dy20 = x2 - x0, y2 - y0
    ooa = np.float32(1) / (dx01 * dy20 - dy01 * dx20)
    dx20, dy20, dx01, dy01 = dx20 * ooa, dy20 * ooa, dx01 * ooa, dy01 * ooa
    xh, yh = x0 - pixel_offset, y0 - pixel_offset
    for p in range(coef.shape[1]):
        if p == 0:
            v0, v1, v2 = window[t, o0, 2], window[t, o1, 2], window[t, o2, 2]
        elif p == 1:
            v0, v1, v2 = inv_w[t, o0], inv_w[t, o1], inv_w[t, o2]
        else:
            v0, v1, v2 = vary[t, o0, p - 2], vary[t, o1, p - 2], vary[t, o2, p - 2]
            if perspective[p - 2]:
                v0, v1, v2 = v0 * inv_w[t, o0], v1 * inv_w[t, o1], v2 * inv_w[t, o2]
        da01, da20 = v0 - v1, v2 - v0
        c1 = da01 * dy20 - da20 * dy01
        c2 = da20 * dx01 - da01 * dx20
        coef[0, p] = np.float64(v0 - (c1 * xh + c2 * yh))
        coef[1, p] = np.float64(c1)
        coef[2, p] = np.float64(c2)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def band_fragments(order, position, fixed, window, inv_w, vary, perspective, first, need_z, offset, front_facing,
                   primitive_id, col_bounds, y0, y1, func, write, lo_z, hi_z, depth, width, ox, oy,
                   spans, e, coef, x_out, y_out, t_out, z_out, oow_out, table, at, ff_out,
                   pid_out):  # pragma: no cover - compiled
    """Fragments of triangles order[position:] on rows [y0, y1), in draw order, into the ``*_out`` buffers until
    the next triangle's would not fit: returns (where to resume, fragments made, fragments covered).

    window (T, 3, 3) float32 are the window positions, inv_w (T, 3) 1/w and vary (T, 3, V) the varyings'
    components, perspective (V,) marking those times w (interpolate.vertex_values, set up by _planes in setup's
    vertex order, ``first``: under the first provoking-vertex convention); need_z: interpolate z (plus
    offset[t], polygon offset, where offset is not empty); func >= 0 (a code of per_fragment._passes): the
    early depth test against depth (H * W,) float32, the framebuffer's from window pixel (ox, oy), writing the
    passing fragments' depth there if ``write``; only those are made.
    The varyings go into table (cap * V,) float32, each varying's columns a (cap, width) block of it so that a
    call's first n lanes of one are a contiguous (n, width) array: at (V, 2) int64 gives column c of lane i at
    table[at[c, 0] + i * at[c, 1]] (draw._band_buffers).
    spans (rows, 2), e (9,) and coef (3, P) float64 are scratch. Each plane is evaluated as
    interpolate.evaluate does it (:func:`_plane`); perspective-correct varyings times w = 1 / (1/w), in float32.
    A triangle's pixels are walked first (window z, the early test, each kept pixel a lane), then its lanes
    interpolated together by :func:`_interpolate`, whose passes LLVM vectorises.
    z_out is written only where ``need_z``.
    """
    cap = x_out.shape[0] - SPARE                # (the lanes past the capacity: _interpolate's)
    made = 0
    covered = 0
    has_offset = offset.shape[0] > 0
    w = np.empty(LANES, np.float32)
    values = np.empty(LANES * at.shape[0], np.float32)
    i = position
    while i < order.shape[0]:
        t = order[i]
        ok, ccw, col_lo, col_hi = _setup(fixed, t, col_bounds, e)
        count = 0
        first_row, last_row = _row_range(fixed, window, t, y0, y1)
        if ok:
            for y in range(first_row, last_row + 1):
                lo, hi = _span(e, y, col_lo, col_hi)
                spans[y - y0, 0] = lo
                spans[y - y0, 1] = hi
                count += hi - lo + 1
        if made + count > cap and made > 0:
            return i, made, covered
        i += 1
        if count == 0:
            continue
        covered += count
        _planes(window, inv_w, vary, perspective, t, ccw, first, coef, np.float32(0.5))
        z_off = offset[t] if has_offset else np.float32(0)
        za, zb, zd = coef[0, 0], coef[1, 0], coef[2, 0]
        f_t = front_facing[t]
        q_t = primitive_id[t]
        begin = made
        for y in range(first_row, last_row + 1):
            lo = spans[y - y0, 0]
            hi = spans[y - y0, 1]
            py = np.float64(y)
            row = (y - oy) * width - ox
            for x in range(lo, hi + 1):
                m = np.uint64(made)                   # (unsigned: no wraparound check on the index)
                z = np.float32(0)
                if need_z:
                    z = _plane(za, zb, zd, np.float64(x), py)
                    if has_offset:
                        z = z + z_off
                    z_out[m] = z
                x_out[m] = x
                y_out[m] = y
                t_out[m] = t
                ff_out[m] = f_t
                pid_out[m] = q_t
                if func >= 0:
                    zc = _clamp(z, lo_z, hi_z)
                    p = np.uint64(row + x)
                    if not _passes(func, zc, depth[p]):
                        continue                      # (a branch: made carried through the load would wait on it)
                    if write:
                        depth[p] = zc
                made += 1
        _interpolate(coef, perspective, x_out, y_out, begin, made, oow_out, table, at, w, values)
    return i, made, covered


@numba.njit(cache=True, nogil=True)
def _pair(spans, y0, first_row, last_row, j):  # pragma: no cover - compiled
    """Rows 2j and 2j + 1 of a triangle whose spans (rows first_row..last_row, from row y0) are in ``spans``:
    (lo0, hi0, lo1, hi1, its runs of quad columns (a0, b0) and (a1, b1)), as quads.quad_coverage finds them: one
    run over the columns either row touches, or two, left one first, where both rows hold pixels with a gap of
    a quad or more between them (a sliver); an empty run has b < a, a row without pixels hi < lo."""
    lo0, hi0, lo1, hi1 = np.int64(1), np.int64(0), np.int64(1), np.int64(0)
    if first_row <= 2 * j <= last_row:
        lo0, hi0 = spans[2 * j - y0, 0], spans[2 * j - y0, 1]
    if first_row <= 2 * j + 1 <= last_row:
        lo1, hi1 = spans[2 * j + 1 - y0, 0], spans[2 * j + 1 - y0, 1]
    qa0, qb0, qa1, qb1 = lo0 >> 1, hi0 >> 1, lo1 >> 1, hi1 >> 1
    if hi0 < lo0 and hi1 < lo1:
        return lo0, hi0, lo1, hi1, np.int64(1), np.int64(0), np.int64(1), np.int64(0)
    if hi1 < lo1:
        return lo0, hi0, lo1, hi1, qa0, qb0, np.int64(1), np.int64(0)
    if hi0 < lo0:
        return lo0, hi0, lo1, hi1, qa1, qb1, np.int64(1), np.int64(0)
    if max(qa0, qa1) > min(qb0, qb1) + 1:          # two runs with a gap between them
        if qa0 <= qa1:
            return lo0, hi0, lo1, hi1, qa0, qb0, qa1, qb1
        return lo0, hi0, lo1, hi1, qa1, qb1, qa0, qb0
    return lo0, hi0, lo1, hi1, min(qa0, qa1), max(qb0, qb1), np.int64(1), np.int64(0)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def band_quads(order, position, fixed, window, inv_w, vary, perspective, first, need_z, offset, front_facing,
               primitive_id, col_bounds, y0, y1, func, write, lo_z, hi_z, depth, width, ox, oy,
               spans, e, coef, x_out, y_out, t_out, z_out, oow_out, table, at, ff_out, pid_out,
               helper_out):  # pragma: no cover - compiled
    """:func:`band_fragments` in 2x2 quads with helper invocations, for a fragment shader that takes
    derivatives: each triangle's quads as quads.quad_coverage makes them (by pairs of rows (2j, 2j + 1), which
    the band's even edges hold whole, then columns), four lanes each, top-left, top-right, bottom-left,
    bottom-right, helper_out marking the lanes whose pixel the triangle does not cover. With the early depth
    test (func >= 0) each quad's covered lanes are tested in turn and the quad is made while any passed, the
    lanes that failed as helpers too, as draw._FragmentWork.early_tests does. Every lane is interpolated
    alike. Returns (where to resume, lanes made, fragments covered)."""
    cap = x_out.shape[0] - SPARE                # (the lanes past the capacity: _interpolate's)
    made = 0
    covered = 0
    has_offset = offset.shape[0] > 0
    w = np.empty(LANES, np.float32)
    values = np.empty(LANES * at.shape[0], np.float32)
    i = position
    while i < order.shape[0]:
        t = order[i]
        ok, ccw, col_lo, col_hi = _setup(fixed, t, col_bounds, e)
        count = 0
        lanes = 0
        first_row, last_row = _row_range(fixed, window, t, y0, y1)
        if ok:
            for y in range(first_row, last_row + 1):
                lo, hi = _span(e, y, col_lo, col_hi)
                spans[y - y0, 0] = lo
                spans[y - y0, 1] = hi
                count += hi - lo + 1
            if count > 0:
                for j in range(first_row >> 1, (last_row >> 1) + 1):
                    _, _, _, _, a0, b0, a1, b1 = _pair(spans, y0, first_row, last_row, j)
                    lanes += 4 * (max(b0 - a0 + 1, 0) + max(b1 - a1 + 1, 0))
        if made + lanes > cap and made > 0:
            return i, made, covered
        i += 1
        if count == 0:
            continue
        covered += count
        _planes(window, inv_w, vary, perspective, t, ccw, first, coef, np.float32(0.5))
        z_off = offset[t] if has_offset else np.float32(0)
        begin = made
        for j in range(first_row >> 1, (last_row >> 1) + 1):
            lo0, hi0, lo1, hi1, a0, b0, a1, b1 = _pair(spans, y0, first_row, last_row, j)
            for run in range(2):
                a, b = (a0, b0) if run == 0 else (a1, b1)
                end = _quad_run(coef, a, b, j, lo0, hi0, lo1, hi1, need_z, has_offset, z_off, made, x_out, y_out,
                                z_out, helper_out)
                if func >= 0:
                    end = _early_quads(made, end, func, write, lo_z, hi_z, depth, width, ox, oy, x_out, y_out, z_out,
                                       helper_out)
                made = end
        _interpolate(coef, perspective, x_out, y_out, begin, made, oow_out, table, at, w, values)
        _fill(t, front_facing[t], primitive_id[t], begin, made, t_out, ff_out, pid_out)
    return i, made, covered


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _quad_run(coef, a, b, j, lo0, hi0, lo1, hi1, need_z, has_offset, z_off, made, x_out, y_out, z_out,
              helper_out):  # pragma: no cover - compiled
    """The quads of columns a..b on rows (2j, 2j + 1), whose covered columns are [lo0, hi0] and [lo1, hi1], as
    lanes from ``made`` on: their pixels, window z (only where ``need_z``) and helper flags (the lanes the
    triangle does not cover). Lane k of the run is corner k & 3 of quad a + k // 4, worked out from k alone, so
    that the loop has no branch and no value carried from lane to lane, which LLVM vectorises. Returns the end
    of the lanes."""
    lanes = 4 * max(b - a + 1, 0)
    x_first, y_top = 2 * a, 2 * j
    za, zb, zd = coef[0, 0], coef[1, 0], coef[2, 0]
    for k in range(lanes):
        m = np.uint64(made + k)                   # (unsigned: no wraparound check on the index)
        bottom = (k >> 1) & 1
        x = x_first + ((k >> 2) << 1) + (k & 1)
        y = y_top + bottom
        lo = lo1 if bottom else lo0
        hi = hi1 if bottom else hi0
        x_out[m] = x
        y_out[m] = y
        helper_out[m] = (x < lo) | (x > hi)
        if need_z:
            z = _plane(za, zb, zd, np.float64(x), np.float64(y))
            z_out[m] = z + z_off if has_offset else z     # (adding a zero would turn -0.0 into 0.0)
    return made + lanes


@numba.njit(cache=True, nogil=True)
def _early_quads(begin, end, func, write, lo_z, hi_z, depth, width, ox, oy, x, y, z,
                 helper):  # pragma: no cover - compiled
    """The early depth test of the quads in lanes [begin, end): each quad's covered lanes tested in turn
    (writing depth if ``write``), those that fail made helpers, and the quads where none passed dropped, the
    others moved down over them in order. Returns the end of the quads kept."""
    kept = begin
    for m in range(begin, end, 4):
        passed = 0
        for k in range(m, m + 4):
            if helper[k]:
                continue
            zc = _clamp(z[k], lo_z, hi_z)
            p = (np.int64(y[k]) - oy) * width + np.int64(x[k]) - ox
            live = _passes(func, zc, depth[p])
            if live and write:
                depth[p] = zc
            helper[k] = not live
            passed += live
        if passed == 0:
            continue                    # no lane passed the early test: the quad is not shaded
        if kept != m:
            for k in range(4):
                x[kept + k] = x[m + k]
                y[kept + k] = y[m + k]
                z[kept + k] = z[m + k]
                helper[kept + k] = helper[m + k]
        kept += 4
    return kept


@numba.njit(cache=True, nogil=True, inline="always")
def _clamp(z, lo_z, hi_z):  # pragma: no cover - compiled
    """np.maximum(z, lo), then np.minimum(.., hi): NaN stays NaN, and a tie takes the bound's bits (-0.0
    against 0.0)."""
    if z <= lo_z:
        z = lo_z
    if z >= hi_z:
        z = hi_z
    return z


@numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _plane(a, b, d, px, py):  # pragma: no cover - compiled
    """The plane (a0, dadx, dady) = (a, b, d) at pixel (px, py) float64, as interpolate.evaluate gives it:
    fma(dady, Y, fma(dadx, X, a0)), each fma the float64 product (exact) and sum rounded once to float32."""
    return np.float32(d * py + np.float64(np.float32(b * px + a)))


# Lanes per block of _interpolate (a block's 1/w and values stay in L1 between its passes), and the lanes it may
# run past the last one, so that each pass runs whole vector iterations (LLVM's: 8 lanes, 4 at a time), never its
# scalar remainder, however few lanes a triangle has: every lane buffer and every varying's block of the table has
# SPARE lanes past the capacity the kernels fill (draw._band_buffers).
LANES = 512
SPARE = 32


@numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _interpolate(coef, perspective, x, y, begin, end, oow, table, at, w, values):  # pragma: no cover - compiled
    """Lanes [begin, end) at pixels (x, y): 1/w into oow and the varyings' columns into table (column c of lane
    i at table[at[c, 0] + i * at[c, 1]]) as interpolate.plane_values gives them (each plane :func:`_plane`,
    perspective-correct ones times w = 1 / (1/w)), a block of LANES lanes at a time: 1/w, then each column's
    values into values (LANES * V,) float32, one contiguous pass per column with its coefficients held, then
    each varying's columns interleaved into its block of the table (its width a constant where it is 1 to 4), so
    that LLVM vectorises every pass; w (LANES,) float32 is scratch."""
    a1, b1, c1 = coef[0, 1], coef[1, 1], coef[2, 1]
    columns = at.shape[0]
    for start in range(begin, end, LANES):
        n = (min(LANES, end - start) + SPARE - 1) & -SPARE    # the lanes past end are any values, never read
        for k in range(n):
            i = np.uint64(start + k)              # (unsigned: no wraparound check on the index)
            o = _plane(a1, b1, c1, np.float64(x[i]), np.float64(y[i]))
            oow[i] = o
            w[k] = np.float32(1.0) / o
        for c in range(columns):
            a, b, d = coef[0, c + 2], coef[1, c + 2], coef[2, c + 2]
            out = c * LANES
            if perspective[c]:
                for k in range(n):
                    i = np.uint64(start + k)
                    v = _plane(a, b, d, np.float64(x[i]), np.float64(y[i]))
                    values[np.uint64(out + k)] = v * w[k]
            else:
                for k in range(n):
                    i = np.uint64(start + k)
                    values[np.uint64(out + k)] = _plane(a, b, d, np.float64(x[i]), np.float64(y[i]))
        c = 0
        while c < columns:
            width = at[c, 1]
            base = at[c, 0] + start * width
            if width == 1:
                _interleave(values, c * LANES, table, base, n, 1)
            elif width == 2:
                _interleave(values, c * LANES, table, base, n, 2)
            elif width == 3:
                _interleave(values, c * LANES, table, base, n, 3)
            elif width == 4:
                _interleave(values, c * LANES, table, base, n, 4)
            else:
                _interleave(values, c * LANES, table, base, n, width)
            c += width


@numba.njit(cache=True, nogil=True, inline="always")
def _interleave(values, first, table, base, n, width):  # pragma: no cover - compiled
    """Columns j < width of n lanes, values[first + j * LANES + k], into table[base + k * width + j] (lane-major):
    inlined where width is a literal, so that the stores' stride is a constant."""
    for k in range(n):
        for j in range(width):
            table[np.uint64(base + k * width + j)] = values[np.uint64(first + j * LANES + k)]


@numba.njit(cache=True, nogil=True)
def _fill(t, facing, primitive, begin, end, t_out, ff_out, pid_out):  # pragma: no cover - compiled
    """Triangle t's lanes [begin, end): its index, facing and primitive id."""
    for i in range(begin, end):
        t_out[i] = t
        ff_out[i] = facing
        pid_out[i] = primitive


@numba.njit(cache=True, nogil=True)
def _unorm8_all(color, src):  # pragma: no cover - compiled
    """Every float32 channel of color (F, 4) in 8 bits into src (4 F,) uint8, as _unorm8: one pass, vectorised."""
    channels = color.reshape(-1)
    for k in range(channels.shape[0]):
        src[k] = _unorm8(channels[k])


@numba.njit(cache=True, nogil=True)
def band_writes(x, y, color, keep, z, func, write, lo_z, hi_z, depth, frame, width, ox, oy, mask, blending,
                factors, equations):  # pragma: no cover - compiled
    """The writes of a band's shaded fragments in draw order: those ``keep`` marks (empty: all), after the
    depth test ``func`` on z (func >= 0; writing depth if ``write``), as band_fragments does it, their colours (F, 4)
    float32 converted to 8 bits and blended into frame (H * W, 4) uint8 through the colour mask, as
    per_fragment's color_writes and write_colors do. Returns how many were written. The colours are converted
    in one pass first, and a fragment's four channels stored as one 32-bit word where no blending or colour
    mask needs the pixel's own."""
    any_keep = keep.shape[0] > 0
    whole = not blending and mask[0] and mask[1] and mask[2] and mask[3]
    src = np.empty(4 * x.shape[0], np.uint8)
    _unorm8_all(color, src)
    words = src.view(np.uint32)
    pixels = frame.reshape(-1).view(np.uint32)
    s = np.empty(4, np.int32)
    d = np.empty(4, np.int32)
    written = 0
    for i in range(x.shape[0]):
        if any_keep and not keep[i]:
            continue
        p = (np.int64(y[i]) - oy) * width + (np.int64(x[i]) - ox)
        if func >= 0:
            zc = _clamp(z[i], lo_z, hi_z)       # as band_fragments tests it
            if not _passes(func, zc, depth[p]):
                continue
            if write:
                depth[p] = zc
        written += 1
        if whole:
            pixels[p] = words[i]
            continue
        for c in range(4):
            s[c] = src[4 * i + c]
            d[c] = frame[p, c]
        for c in range(4):
            if not mask[c]:
                continue
            if not blending:
                frame[p, c] = np.uint8(s[c])
                continue
            k = 0 if c < 3 else 1
            out = _equation(equations[k], s[c], d[c], _factor(factors[2 * k], c, s, d),
                            _factor(factors[2 * k + 1], c, s, d))
            frame[p, c] = np.uint8(out)
    return written

"""The screen-band kernels (:mod:`pipeline.gl.compiled.bands`) of a triangle draw into a multisampled framebuffer,
the shader once per pixel: the same bits as the NumPy stages' multisampling (:mod:`pipeline.gl.stages.multisample`).

:func:`band_sample_fragments` walks a band's triangles as ``band_fragments``
does, with each of the 4 samples' edge functions (the triangle snapped from
the pixel corner and moved by the sample's position, as
``multisample.sample_spans`` tests it): a pixel with any sample covered is
a fragment, with its mask of covered samples and the window z at each
sample; with the depth test before the shader, each covered sample that
the sample mask keeps is tested (and its depth written) there, and only a
pixel with a sample that passed is made. Its inputs are interpolated at
the pixel centre from planes set up from the pixel corner, and its
``centroid`` ones at the first sample that is covered (and passed), as
``multisample.centroid_varyings`` puts them. :func:`band_sample_writes`
then takes each shaded fragment's samples, as ``draw``'s
``_write_samples`` does: the sample mask, alpha-to-coverage and
gl_SampleMask, the depth test after the shader at each sample's depth (or
gl_FragDepth), and the colour blended into each sample that passed; with
GL_MULTISAMPLE off, sample 0 is tested at the fragment's depth and the
colour goes to all 4 samples.
"""

from __future__ import annotations

import numpy as np

from pipeline.gl.compiled.bands import _planes, _setup, _span
from pipeline.gl.compiled.per_fragment import _equation, _factor, _passes, _unorm8
from pipeline.gl.stages.multisample import FIXED_POSITIONS, ROW_REACH, SAMPLE_POSITIONS, SAMPLES
from pipeline.gl.stages.raster import ONE
from pipeline.numba_start import numba

# What moves a vertex on the rasteriser's grid (from the pixel centre) to sample s's: to the pixel corner, then
# back by the sample's position (multisample.corner_grid, sample_spans).
SHIFT = (ONE // 2 - FIXED_POSITIONS).astype(np.int64)
POSITION = np.array(SAMPLE_POSITIONS, np.float64)
# Alpha-to-coverage keeps sample s where alpha > s / 4 (multisample.alpha_coverage).
COVERAGE_ALPHA = np.array([s / SAMPLES for s in range(SAMPLES)], np.float32)
_NONE = np.int64(1) << 62                        # a union of no span so far: [_NONE, -_NONE]


def reach_grid(fixed: np.ndarray) -> np.ndarray:
    """(T, 3, 2) ``fixed`` with its lowest vertex moved down and its highest up by ``ROW_REACH``: binned by
    these rows (``bands.bin_triangles``), a triangle is in every band that any of its samples' rows reaches."""
    grown = fixed.copy()
    t = np.arange(len(fixed))
    grown[t, fixed[..., 1].argmin(1), 1] -= ROW_REACH
    grown[t, fixed[..., 1].argmax(1), 1] += ROW_REACH    # the same vertex only where all three rows agree: no area
    return grown


@numba.njit(cache=True, nogil=True, error_model="numpy")
def band_sample_fragments(order, position, fixed, window, inv_w, vary, perspective, first, centroid, need_z, offset,
                          front_facing, primitive_id, col_bounds, y0, y1, func, write, lo_z, hi_z, state_mask,
                          depth, width, ox, oy, spans, e, grid, coef, x_out, y_out, t_out, z_out, oow_out, table,
                          at, ff_out, pid_out, cover_out, passed_out, sample_z_out):  # pragma: no cover - compiled
    """Fragments of triangles order[position:] on rows [y0, y1) into a multisampled framebuffer, in draw order,
    into the ``*_out`` buffers until the next triangle's would not fit: returns (where to resume, fragments
    made, fragments covered), as ``bands.band_fragments``.

    The arguments are band_fragments' but: ``centroid`` (V,) marks the columns of centroid inputs; the early
    depth test (func >= 0) runs at each covered sample the ``state_mask`` keeps, against ``depth`` (H * 4W,)
    float32, the sample buffer's (sample s of pixel (x, y) at (y - oy) * width + 4 (x - ox) + s); scratch
    spans (rows, 5, 2) and e (4, 9) int64, grid (1, 3, 2) int64. Each fragment gets cover_out, its covered
    samples (bit s: sample s), passed_out, those that passed the early test, and sample_z_out (cap, 4) the window
    z at each sample (with need_z and no early test, for the test after the shader).
    """
    cap = x_out.shape[0]
    columns = at.shape[0]
    made = 0
    covered = 0
    has_offset = offset.shape[0] > 0
    col_lo = np.empty(SAMPLES, np.int64)
    col_hi = np.empty(SAMPLES, np.int64)
    row_lo = np.empty(SAMPLES, np.int64)
    row_hi = np.empty(SAMPLES, np.int64)
    sample_z = np.zeros(SAMPLES, np.float32)
    z_row = np.empty(SAMPLES, np.float64)
    c_row = np.empty(coef.shape[1], np.float64)
    any_centroid = False
    for c in range(centroid.shape[0]):
        any_centroid = any_centroid or centroid[c]
    lo_s = np.empty(SAMPLES, np.int64)
    hi_s = np.empty(SAMPLES, np.int64)
    i = position
    while i < order.shape[0]:
        t = order[i]
        count = 0
        first_row, last_row = y1, y0 - 1
        ok, ccw, finite = False, False, True
        for v in range(3):
            for a in range(2):
                if not np.isfinite(window[t, v, a]):
                    finite = False
        if finite:
            for s in range(SAMPLES):
                for v in range(3):
                    grid[0, v, 0] = fixed[t, v, 0] + SHIFT[s, 0]
                    grid[0, v, 1] = fixed[t, v, 1] + SHIFT[s, 1]
                ok, ccw, lo, hi = _setup(grid, 0, col_bounds, e[s])
                col_lo[s], col_hi[s] = lo, hi
                ymin = min(grid[0, 0, 1], grid[0, 1, 1], grid[0, 2, 1])
                ymax = max(grid[0, 0, 1], grid[0, 1, 1], grid[0, 2, 1])
                row_lo[s] = max(-((-ymin) // ONE), y0)
                row_hi[s] = min(ymax // ONE, y1 - 1)
                first_row = min(first_row, row_lo[s])
                last_row = max(last_row, row_hi[s])
        if ok:
            for y in range(first_row, last_row + 1):
                lo_u, hi_u = _NONE, -_NONE
                for s in range(SAMPLES):
                    lo, hi = np.int64(0), np.int64(-1)
                    if row_lo[s] <= y <= row_hi[s]:
                        lo, hi = _span(e[s], y, col_lo[s], col_hi[s])
                    spans[y - y0, s, 0] = lo
                    spans[y - y0, s, 1] = hi
                    if lo <= hi:
                        lo_u = min(lo_u, lo)
                        hi_u = max(hi_u, hi)
                if lo_u > hi_u:
                    lo_u, hi_u = 0, -1
                spans[y - y0, SAMPLES, 0] = lo_u
                spans[y - y0, SAMPLES, 1] = hi_u
                count += hi_u - lo_u + 1
        if made + count > cap and made > 0:
            return i, made, covered
        i += 1
        if count == 0:
            continue
        _planes(window, inv_w, vary, perspective, t, ccw, first, coef, np.float32(0))   # from the pixel corner
        z_off = offset[t] if has_offset else np.float32(0)
        f_t = front_facing[t]
        q_t = primitive_id[t]
        za, zb = coef[0, 0], coef[1, 0]
        for y in range(first_row, last_row + 1):
            r = y - y0
            py = np.float64(y)
            row = (y - oy) * width - SAMPLES * ox
            all_lo, all_hi = spans[r, SAMPLES, 0], spans[r, SAMPLES, 1]     # the columns every sample covers
            for s in range(SAMPLES):                 # each row's part of each sample's z, and its span
                z_row[s] = coef[2, 0] * (py + POSITION[s, 1])
                lo_s[s] = spans[r, s, 0]
                hi_s[s] = spans[r, s, 1]
                all_lo = max(all_lo, lo_s[s])
                all_hi = min(all_hi, hi_s[s])
            cpy = py + 0.5
            for c in range(columns + 2):             # each row's part of the planes at the pixel centre
                c_row[c] = coef[2, c] * cpy
            for x in range(spans[r, SAMPLES, 0], spans[r, SAMPLES, 1] + 1):
                cover = (1 << SAMPLES) - 1
                if x < all_lo or x > all_hi:
                    cover = 0
                    for s in range(SAMPLES):
                        if lo_s[s] <= x <= hi_s[s]:
                            cover |= 1 << s
                    if cover == 0:
                        continue
                covered += 1
                px = np.float64(x)
                if need_z:
                    for s in range(SAMPLES):
                        zs = np.float32(z_row[s] + np.float64(np.float32(zb * (px + POSITION[s, 0]) + za)))
                        sample_z[s] = zs + z_off if has_offset else zs
                kept = cover & state_mask
                if func >= 0:
                    passed = 0
                    p = row + SAMPLES * x
                    for s in range(SAMPLES):
                        if not (kept >> s) & 1:
                            continue
                        zc = sample_z[s]
                        if zc <= lo_z:               # np.maximum(z, lo), then np.minimum(.., hi): NaN stays NaN,
                            zc = lo_z                # a tie (-0.0 at 0.0) takes the bound's bits, as NumPy's do
                        if zc >= hi_z:
                            zc = hi_z
                        if _passes(func, zc, depth[p + s]):
                            passed |= 1 << s
                            if write:
                                depth[p + s] = zc
                    if passed == 0:
                        continue
                    kept = passed
                # The centroid: the centre where all samples or none are kept, else the first kept sample.
                off_centre = any_centroid and kept != 0 and kept != (1 << SAMPLES) - 1
                cpx = px + 0.5
                cx, cy = cpx, cpy
                if off_centre:
                    for s in range(SAMPLES - 1, -1, -1):
                        if (kept >> s) & 1:
                            cx, cy = px + POSITION[s, 0], py + POSITION[s, 1]
                z = np.float32(0)
                if need_z:
                    z = np.float32(c_row[0] + np.float64(np.float32(coef[1, 0] * cpx + coef[0, 0])))
                    if has_offset:
                        z = z + z_off
                o = np.float32(c_row[1] + np.float64(np.float32(coef[1, 1] * cpx + coef[0, 1])))
                wf = np.float32(1.0) / o
                for c in range(columns):
                    if off_centre and centroid[c]:
                        v = np.float32(coef[2, c + 2] * cy + np.float64(np.float32(coef[1, c + 2] * cx
                                                                                   + coef[0, c + 2])))
                    else:
                        v = np.float32(c_row[c + 2] + np.float64(np.float32(coef[1, c + 2] * cpx + coef[0, c + 2])))
                    table[at[c, 0] + made * at[c, 1]] = v * wf if perspective[c] else v
                x_out[made] = x
                y_out[made] = y
                t_out[made] = t
                z_out[made] = z
                oow_out[made] = o
                ff_out[made] = f_t
                pid_out[made] = q_t
                cover_out[made] = cover
                passed_out[made] = kept if func >= 0 else 0
                if need_z and func < 0:
                    for s in range(SAMPLES):
                        sample_z_out[made, s] = sample_z[s]
                made += 1
    return i, made, covered


@numba.njit(cache=True, nogil=True)
def _write_sample(frame, p, s, d, mask, blending, factors, equations):  # pragma: no cover - compiled
    """The 8-bit colour s (4,) int32 into frame[p] through the colour mask, blended (d: scratch), as
    per_fragment's write_colors does."""
    for c in range(4):
        d[c] = frame[p, c]
    for c in range(4):
        if not mask[c]:
            continue
        if not blending:
            frame[p, c] = np.uint8(s[c])
            continue
        k = 0 if c < 3 else 1
        frame[p, c] = np.uint8(_equation(equations[k], s[c], d[c], _factor(factors[2 * k], c, s, d),
                                         _factor(factors[2 * k + 1], c, s, d)))


@numba.njit(cache=True, nogil=True)
def band_sample_writes(x, y, color, keep, z, sample_z, cover, passed, multisample, early, func, write, lo_z, hi_z,
                       frag_depth, depth, frame, width, ox, oy, state_mask, alpha_to_coverage, alpha_to_one,
                       shader_mask, mask, blending, factors, equations):  # pragma: no cover - compiled
    """The writes of a band's shaded fragments in draw order into the sample buffer (depth (H * 4W,) float32,
    frame (H * 4W, 4) uint8, pixel (x, y)'s sample s at (y - oy) * width + 4 (x - ox) + s): those ``keep``
    marks (empty: all), each at the samples that passed the early test (``early``) or else its covered ones
    the state mask, alpha-to-coverage and gl_SampleMask (``shader_mask``, empty: not written) keep, through
    the depth test ``func`` (func >= 0) at each sample's z (or z, gl_FragDepth, with ``frag_depth``), the
    colour (F, 4) float32 converted to 8 bits (alpha 1 with ``alpha_to_one``) and blended into each sample
    that passed. Not ``multisample`` (GL_MULTISAMPLE off): sample 0 tested at z, the colour to every sample of
    a pixel that passed. Returns how many fragments wrote a sample."""
    any_keep = keep.shape[0] > 0
    plain = not blending and mask[0] and mask[1] and mask[2] and mask[3]      # the colour as it is
    has_shader_mask = shader_mask.shape[0] > 0
    src = np.empty(4, np.int32)
    dst = np.empty(4, np.int32)
    written = 0
    for i in range(x.shape[0]):
        if any_keep and not keep[i]:
            continue
        if not multisample:
            samples = 1
        elif early:
            samples = passed[i]
        else:
            samples = cover[i] & state_mask
            if alpha_to_coverage:
                alpha = color[i, 3]
                for s in range(SAMPLES):
                    if not alpha > COVERAGE_ALPHA[s]:
                        samples &= ~(1 << s)
        if multisample and has_shader_mask:
            samples &= shader_mask[i] & 0xFF
        p = (np.int64(y[i]) - oy) * width + SAMPLES * (np.int64(x[i]) - ox)
        hit = 0
        for s in range(SAMPLES):
            if not (samples >> s) & 1:
                continue
            if func >= 0:
                zc = z[i] if frag_depth or not multisample else sample_z[i, s]
                if zc <= lo_z:                # a tie takes the bound's bits, as in the early test
                    zc = lo_z
                if zc >= hi_z:
                    zc = hi_z
                if not _passes(func, zc, depth[p + s]):
                    continue
                if write:
                    depth[p + s] = zc
            hit |= 1 << s
        if hit == 0:
            continue
        if not multisample:
            hit = (1 << SAMPLES) - 1
        written += 1
        for c in range(4):
            src[c] = _unorm8(color[i, c])
        if alpha_to_one and multisample:
            src[3] = 255
        for s in range(SAMPLES):
            if not (hit >> s) & 1:
                continue
            if plain:
                for c in range(4):
                    frame[p + s, c] = np.uint8(src[c])
            else:
                _write_sample(frame, p + s, src, dst, mask, blending, factors, equations)
    return written

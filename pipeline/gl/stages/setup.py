"""Stage 7 for points and lines: the square or parallelogram each covers, as two triangles for the rasteriser.

As llvmpipe sets a point up (lp_setup_point.c): the size becomes a width on
the 1/256-pixel grid, ``max(256, round(size * 256))``, and the square runs
from the snapped centre minus half that width (both rounded with halves
away from zero, as llvmpipe's C code rounds them), so pixel (i, j) is covered
when its centre (256 i, 256 j on the grid) lies in the square with its left
and bottom edges included and its right and top edges not. Split along a
diagonal into two triangles, the rasteriser's tie rule gives exactly that
square. Every vertex of the two triangles carries the point's own depth,
1/w and varyings, and their planes are set constant, as llvmpipe sets
them: each fragment gets the point's values (times w over w for
perspective-correct ones, as llvmpipe computes them). gl_PointCoord gets
planes of its own.

Lines (:func:`line_parallelograms`) become llvmpipe's diamond-exit
parallelograms, split the same way, and bring the planes llvmpipe sets up
along them, which the rasterised triangles' corners could not give;
multisampled, its rectangles (:func:`rectangular_quads`) with their bounding
boxes (:func:`line_bins`).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

import numpy as np

from pipeline.gl.stages.interpolate import vertex_values
from pipeline.gl.stages.raster import ONE, SUBPIXEL_BITS, subpixel_snap
from pipeline.gl.stages.records import WindowPrimitives
from pipeline.gl.state import MAX_POINT_SIZE

F32 = np.float32
# The square's corners (x, y) in units of its width, and the two triangles over any
# four corners, wound as the corners are.
_CORNERS = np.array([[0, 0], [1, 0], [1, 1], [0, 1]])
_TRIANGLES = np.array([[0, 1, 2], [0, 2, 3]])


def point_width(size: np.ndarray) -> np.ndarray:
    """(P,) int64 square widths on the 1/256 grid for point sizes in pixels (at least one pixel)."""
    size = np.nan_to_num(np.asarray(size, F32), nan=0.0, posinf=MAX_POINT_SIZE, neginf=0.0)
    return np.maximum(subpixel_snap(np.minimum(size, F32(MAX_POINT_SIZE))), ONE)


def point_squares(points: WindowPrimitives, size: np.ndarray, interpolation: Mapping[str, str],
                  geometry: Callable[..., tuple[np.ndarray, np.ndarray, np.ndarray]] | None = None) -> WindowPrimitives:
    """Two triangles per point (rows 2p and 2p + 1 for point p), with their grid positions set and their
    planes constant: a0 the point's value, dadx = dady = 0 (lp_setup_point.c's constant_coef), so that an
    infinite varying reaches the fragments as infinity (planes through three equal infinite corners would
    make NaN: inf - inf).

    ``size`` is (P,) in pixels: gl_PointSize per point, or glPointSize for all.
    ``geometry`` sets the squares up (:func:`point_geometry` or its compiled twin).
    """
    n = len(points.primitive_id)
    fixed, pos, coord = (geometry or point_geometry)(points.pos_window[:, 0], points.inv_w[:, 0],
                                                     np.broadcast_to(size, (n,)))

    def doubled(a: np.ndarray) -> np.ndarray:        # the point's value at all three corners of both triangles
        one = np.repeat(a[:, 0], 2, axis=0)
        return np.broadcast_to(one[:, None], (2 * n, 3) + one.shape[1:])

    values = np.repeat(vertex_values(points, interpolation)[0][0], 2, axis=1)         # (P values, 2 points)
    planes = np.stack([values, np.zeros_like(values), np.zeros_like(values)])
    return WindowPrimitives(pos, doubled(points.inv_w[..., None])[..., 0], np.repeat(points.front_facing, 2),
                            {k: doubled(a) for k, a in points.varyings.items()},
                            {k: np.repeat(a, 2, axis=0) for k, a in points.provoking.items()},
                            np.repeat(points.primitive_id, 2), pos_fixed=fixed,
                            point_coord=np.repeat(coord, 2, axis=0), planes=planes)


def point_geometry(pos_window: np.ndarray, inv_w: np.ndarray,
                   size: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The squares of points at ``pos_window`` (P, 3) with ``inv_w`` (P,) and sizes (P,) pixels: their two
    triangles' grid corners (2P, 3, 2) and window positions (2P, 3, 3), and gl_PointCoord's planes (P, 2, 3)."""
    width = point_width(size)
    centre = subpixel_snap(pos_window[:, :2] - F32(0.5))                          # (P, 2) on the grid
    corner = centre - (width // 2)[:, None]                                      # bottom left
    corners = corner[:, None] + _CORNERS[None] * width[:, None, None]           # (P, 4, 2)
    fixed = _split(corners)
    pos = _corner_positions(fixed, pos_window[:, 2])               # constant planes: any position will do
    return fixed, pos, point_coord_planes(pos_window, inv_w, width)


def _split(quads: np.ndarray) -> np.ndarray:
    """(N, 4, 2) corners to (2N, 3, 2) triangles (0, 1, 2) and (0, 2, 3), wound as the corners are."""
    out = np.empty((len(quads), 2, 3, 2), quads.dtype)
    for t, corners in enumerate(_TRIANGLES):          # six column copies: long loops for NumPy
        for slot, corner in enumerate(corners):
            out[:, t, slot] = quads[:, corner]
    return out.reshape(-1, 3, 2)


def _corner_positions(fixed: np.ndarray, z: np.ndarray) -> np.ndarray:
    """(2N, 3, 3) window positions of the triangles' grid corners ``fixed``, at each primitive's depth ``z`` (N,)."""
    pos = np.empty(fixed.shape[:2] + (3,), F32)
    pos[..., :2] = (fixed + ONE // 2) / F32(ONE)
    pos[..., 2] = np.repeat(z, 2)[:, None]
    return pos


def point_coord_planes(pos_window: np.ndarray, inv_w: np.ndarray, width: np.ndarray) -> np.ndarray:
    """(P, 2, 3) planes (a0, dadx, dady) of gl_PointCoord's s and t over the pixel index, times 1/w.

    s runs from 0 at the square's left to 1 at its right and t from 0 at its
    top to 1 at its bottom (GL's upper-left origin), 0.5 at the centre; set up
    in float32 as llvmpipe does (lp_setup_point.c), as a perspective-correct
    input, so each fragment divides the plane by its interpolated 1/w.
    """
    per_pixel = F32(ONE) / width.astype(F32)
    x0 = pos_window[:, 0].astype(F32) - F32(0.5)
    y0 = pos_window[:, 1].astype(F32) - F32(0.5)
    zero = np.zeros_like(per_pixel)
    planes = np.empty((len(width), 2, 3), F32)
    planes[:, 0] = np.stack([F32(0.5) - (per_pixel * x0 + zero * y0), per_pixel, zero], axis=-1)
    planes[:, 1] = np.stack([F32(0.5) - (zero * x0 + -per_pixel * y0), zero, -per_pixel], axis=-1)
    return planes * inv_w.astype(F32)[:, None, None]


def line_parallelograms(lines: WindowPrimitives, width: float, interpolation: Mapping[str, str],
                        geometry: Callable[..., tuple[np.ndarray, np.ndarray]] | None = None,
                        rectangular: bool = False) -> WindowPrimitives:
    """Two triangles per line (rows 2l and 2l + 1), covering llvmpipe's parallelogram for it, with its planes.

    llvmpipe (lp_setup_line.c, lines that are not "rectangular", as GL's
    aliased lines are) follows the diamond-exit rule: a line along x (``abs(dx) >=
    abs(dy)``) is a parallelogram one width tall, whose vertical ends are moved
    by half a pixel where the diamond test of each end point says the pixel
    there should (or should not) be drawn; a line along y likewise with the
    axes swapped. Zero-length lines, and those whose ends cross over when
    moved (empty), are dropped. The planes interpolate along the major
    axis only (dady = 0 along x), measured from the first vertex.
    ``geometry`` finds the parallelograms (:func:`line_quads` or its compiled twin).
    ``rectangular`` (multisampled): llvmpipe's rectangles instead, planes along the line,
    each with its bounding box (``bins``), and those whose box is empty dropped.
    """
    p1, p2 = lines.pos_window[:, 0].astype(F32), lines.pos_window[:, 1].astype(F32)
    dx, dy = p1[:, 0] - p2[:, 0], p1[:, 1] - p2[:, 1]
    bins = None
    if rectangular:
        quad, keep = rectangular_quads(p1, p2, width)
        bins = line_bins(quad)
        quad = quad - ONE // 2                # pos_fixed is from the pixel centre (multisample.corner_grid)
        keep &= (bins[:, 0] <= bins[:, 2]) & (bins[:, 1] <= bins[:, 3])     # an empty box: dropped
    else:
        half_width = int(np.floor(max(1.0, width) + 0.5)) * ONE // 2      # a whole number of pixels, halves up
        quad, keep = (geometry or line_quads)(p1, p2, half_width)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        x_major = np.abs(dx) >= np.abs(dy)
    planes = line_planes(lines, dx, dy, x_major, interpolation, rectangular)
    idx = np.nonzero(keep)[0]
    n = len(idx)
    tri = _split(quad[idx])                                                         # clockwise, as the quad
    pos = _corner_positions(tri, lines.pos_window[idx, 0, 2])      # to read: the planes are given
    pair = np.repeat(idx, 2)

    def first_end(a: np.ndarray) -> np.ndarray:      # placeholders: the planes above are what counts
        return np.broadcast_to(a[pair, :1], (2 * n, 3) + a.shape[2:])

    return WindowPrimitives(pos, first_end(lines.inv_w[..., None])[..., 0], lines.front_facing[pair],
                            {k: first_end(a) for k, a in lines.varyings.items()},
                            {k: a[pair] for k, a in lines.provoking.items()},
                            lines.primitive_id[pair], pos_fixed=tri, planes=np.take(planes, pair, axis=2),
                            bins=None if bins is None else bins[pair])


def line_quads(p1: np.ndarray, p2: np.ndarray, half_width: int) -> tuple[np.ndarray, np.ndarray]:
    """The parallelograms (L, 4, 2) on the grid of lines from ``p1`` to ``p2`` (L, 3) float32 window
    positions, ``half_width`` grid steps either side, and which lines cover anything (L,)."""
    dx, dy = p1[:, 0] - p2[:, 0], p1[:, 1] - p2[:, 1]
    keep = dx * dx + dy * dy != 0
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        x_major = np.abs(dx) >= np.abs(dy)
        ends = [_line_ends(p1, p2, dx, dy, x_major, axis) for axis in (0, 1)]
    # Each end, moved, on the grid (x, y) for the two kinds of line.
    fixed = np.where(x_major[:, None, None], ends[0], ends[1])                       # (L, 2, 2): end, axis
    across = np.where(x_major, 1, 0)                                                  # the minor axis
    quad = fixed[:, [0, 1, 1, 0]]                                                     # (L, 4, 2)
    rows = np.arange(len(quad))
    quad[rows, 0, across] -= half_width
    quad[rows, 1, across] -= half_width
    quad[rows, 2, across] += half_width
    quad[rows, 3, across] += half_width
    # llvmpipe's four edges hold inside only when the quad winds clockwise (y up); one wound
    # the other way (its ends crossed over) covers nothing.
    along = np.where(x_major, quad[:, 0, 0] - quad[:, 1, 0], quad[:, 1, 1] - quad[:, 0, 1])
    return quad, keep & (along > 0)


def rectangular_quads(p1: np.ndarray, p2: np.ndarray, width: float) -> tuple[np.ndarray, np.ndarray]:
    """The rectangles (L, 4, 2) on the grid from the pixel corner of lines from ``p1`` to ``p2`` (L, 3)
    float32 window positions, ``width`` pixels across (at least one, as Mesa clamps it), and which lines
    have a length (L,): llvmpipe's rectangular lines (lp_setup_line.c, ``rectangular_lines``, which
    Mesa's state tracker asks for when multisampling; pixel offset 0 then).

    Each end snapped to the grid, moved by (-dy, dx) * width / 2 / length snapped (tx, ty), the
    corners v1 - t, v2 - t, v2 + t, v1 + t: wound clockwise (y up), as llvmpipe's edges need them.
    """
    dx, dy = p1[:, 0] - p2[:, 0], p1[:, 1] - p2[:, 1]
    area = dx * dx + dy * dy
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        scale = F32(F32(max(width, 1.0)) * F32(0.5)) / np.sqrt(area)
        t = np.stack([subpixel_snap(-dy * scale), subpixel_snap(dx * scale)], axis=-1)       # (L, 2)
    ends = subpixel_snap(np.stack([p1[:, :2], p2[:, :2]], axis=1))                          # (L, 2, 2)
    quad = np.stack([ends[:, 0] - t, ends[:, 1] - t, ends[:, 1] + t, ends[:, 0] + t], axis=1)
    return quad, (area != 0) & np.isfinite(area)


def line_bins(quad: np.ndarray) -> np.ndarray:
    """(L, 4) llvmpipe's bounding box in pixels (x0, y0, x1, y1 inclusive) of lines' corners ``quad`` (L, 4, 2)
    on the grid, as lp_setup_line.c rounds it for pixel centres (the bottom-left rule's +1 on y) even when
    the grid is from the pixel corner: (min + 255) >> 8 to ((max + 255) >> 8) - 1. Multisampled, that box
    can miss pixels with covered samples, or be empty: llvmpipe then bins the line short
    (:func:`pipeline.gl.stages.multisample.binned_spans`) or drops it."""
    lo, hi = quad.min(axis=1), quad.max(axis=1)                                        # (L, 2)
    adj = np.array([0, 1])
    return np.concatenate([(lo + ONE - 1 + adj) >> SUBPIXEL_BITS, ((hi + ONE - 1 + adj) >> SUBPIXEL_BITS) - 1], axis=1)


def _line_ends(p1: np.ndarray, p2: np.ndarray, dx: np.ndarray, dy: np.ndarray, x_major: np.ndarray,
               axis: int) -> np.ndarray:
    """(L, 2, 2) grid positions of both ends of lines taken as running along ``axis`` (0: x, 1: y).

    The diamond-exit tests and end moves of lp_setup_line.c, in float32; the
    ends come out ordered as llvmpipe orders them (right to left along x,
    bottom to top along y).
    """
    a, b = axis, 1 - axis                                    # major and minor axes
    d_major, d_minor = (dx, dy) if axis == 0 else (dy, dx)
    slope = d_minor / d_major
    diff1 = p1[:, :2] - np.floor(p1[:, :2]) - F32(0.5)      # (L, 2): where each end lies in its pixel
    diff2 = p2[:, :2] - np.floor(p2[:, :2]) - F32(0.5)
    diff2[:, b] = np.where((diff2[:, b] == F32(-0.5)) & (d_minor < 0), F32(0.5), diff2[:, b])

    def sign(v: np.ndarray) -> np.ndarray:
        return v >= 0

    def crossing(p: np.ndarray, diff: np.ndarray) -> np.ndarray:
        return p[:, b] - np.floor(p[:, b]) + diff[:, a] * slope

    in_diamond1 = np.abs(diff1[:, 0]) + np.abs(diff1[:, 1]) < F32(0.5)
    in_diamond2 = np.abs(diff2[:, 0]) + np.abs(diff2[:, 1]) < F32(0.5)
    if axis == 0:
        c1, c2 = crossing(p1, diff1), crossing(p2, diff2)
        draw_start = np.where(in_diamond1, True, np.where(sign(diff1[:, 0]) == sign(-dx), False,
                              np.where(sign(-diff1[:, 1]) != sign(dy), True, (c1 < 1) & (c1 > 0))))
        draw_end = np.where(in_diamond2, False, np.where(sign(diff2[:, 0]) != sign(-dx), False,
                            np.where(sign(-diff2[:, 1]) == sign(dy), True, (c2 < 1) & (c2 > 0))))
        swap = dx < 0
        will_start = sign(-diff1[:, 0]) != sign(dx)          # would the parallelogram hold it as it is?
        will_end = (sign(diff2[:, 0]) == sign(-dx)) | (diff2[:, 0] == 0)
        shift1 = np.where(swap, -diff1[:, 0] - F32(0.5), -diff1[:, 0] + F32(0.5))
        shift2 = np.where(swap, -diff2[:, 0] - F32(0.5), -diff2[:, 0] + F32(0.5))
    else:
        c1, c2 = crossing(p1, diff1), crossing(p2, diff2)
        draw_start = np.where(in_diamond1, True, np.where(sign(-diff1[:, 1]) == sign(dy), False,
                              np.where(sign(diff1[:, 0]) != sign(-dx), True, (c1 < 1) & (c1 > 0))))
        draw_end = np.where(in_diamond2, False, np.where(sign(-diff2[:, 1]) != sign(dy), False,
                            np.where(sign(diff2[:, 0]) == sign(-dx), True, (c2 < 1) & (c2 >= 0))))
        swap = dy > 0
        will_start = sign(diff1[:, 1]) == sign(dy)
        will_end = (sign(-diff2[:, 1]) == sign(dy)) | (diff2[:, 1] == 0)
        shift1 = np.where(swap, -diff1[:, 1] + F32(0.5), -diff1[:, 1] - F32(0.5))
        shift2 = np.where(swap, -diff2[:, 1] + F32(0.5), -diff2[:, 1] - F32(0.5))
    # The move of each original end along the major axis (zero where its pixel is right already),
    # and across it by the slope.
    move = np.zeros((len(p1), 2, 2), F32)
    move[:, 0, a] = np.where(will_start != draw_start, shift1, F32(0))
    move[:, 1, a] = np.where(will_end != draw_end, shift2, F32(0))
    move[:, :, b] = move[:, :, a] * slope[:, None]
    moved = np.stack([p1[:, :2], p2[:, :2]], axis=1) + move - F32(0.5)           # (L, 2 ends, 2 axes)
    grid = subpixel_snap(moved)
    return np.where(swap[:, None, None], grid[:, ::-1], grid)


def line_planes(lines: WindowPrimitives, dx: np.ndarray, dy: np.ndarray, x_major: np.ndarray,
                interpolation: Mapping[str, str], rectangular: bool = False) -> np.ndarray:
    """(3, P, L) planes (a0, dadx, dady) of every interpolated value along each line, as llvmpipe sets them up.

    Along x, dadx = da (dx (1 + (dy/dx)^2)) / (dx^2 + dy^2) and dady = 0 (along y
    the same with the axes swapped), a0 taken back from the first vertex to
    the grid's origin; all in float32. ``rectangular`` lines: dadx = da dx / (dx^2 + dy^2),
    dady = da dy / (dx^2 + dy^2), still from the pixel centre (lp_setup_line.c keeps
    its pixel offset there), and evaluated at X + 0.5 as multisampled planes are.
    """
    values, _ = vertex_values(lines, interpolation)                                  # (2, P, L)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        one_over_area = F32(1) / (dx * dx + dy * dy)
        slope_x, slope_y = dy / dx, dx / dy
        if rectangular:                                   # along the line itself
            gx, gy = dx, dy
        else:
            gx = np.where(x_major, dx * (F32(1) + slope_x * slope_x), F32(0))
            gy = np.where(x_major, F32(0), dy * (F32(1) + slope_y * slope_y))
        da = values[0] - values[1]
        coef = np.empty((3,) + da.shape, F32)
        coef[1] = da * gx * one_over_area
        coef[2] = da * gy * one_over_area
        x0 = lines.pos_window[:, 0, 0].astype(F32) - F32(0.5)
        y0 = lines.pos_window[:, 0, 1].astype(F32) - F32(0.5)
        coef[0] = values[0] - (coef[1] * x0 + coef[2] * y0)
    return coef

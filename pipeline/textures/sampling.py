"""Texture sampling over all invocations at once: level of detail, wrapping, filtering, comparison.

GL 4.6's chapter 8 (8.13-8.14, 8.22-8.23) as llvmpipe computes it (gallivm's
``lp_bld_sample*.c``). Every lane may read its own levels and texels: the
levels of a texture are one flat table of texels and each lane's indices
point into it, so nothing loops over fragments.

A lookup goes: coordinates (projected, cube face chosen) -> level of detail
(:mod:`pipeline.textures.lod`) -> magnification or minification -> the level(s)
-> texel indices and weights per level (:mod:`pipeline.textures.wrap`) ->
texels fetched, compared (shadow samplers) and blended.

Like llvmpipe, two sets of arithmetic: 8-bit normalised formats under
repeat and clamp_to_edge are filtered in 8-bit fixed point (weights on a
1/256 grid, each lerp rounded to 8 bits), everything else in float32 with
fused lerps.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from pipeline.simd.float32 import fma
from pipeline.textures import lod, seamless, wrap

if TYPE_CHECKING:
    from pipeline.textures.texture import Texture

F32 = np.float32


@dataclass
class Request:
    """What one image instruction asks of a texture, per lane (L lanes, or 1 for all)."""

    coords: np.ndarray                  # (L, n) float32 (int32 for texelFetch): s[, t[, r]][, layer]
    lod: np.ndarray | None = None       # (L,) explicit level of detail (textureLod, texelFetch's level)
    bias: np.ndarray | None = None      # (L,) texture(..., bias)
    grad: tuple[np.ndarray, np.ndarray] | None = None  # dP/dx, dP/dy (L, m): textureGrad or the quad's
    offset: np.ndarray | None = None    # (L, m) int32 texel offset
    ref: np.ndarray | None = None       # (L,) depth reference of shadow lookups
    component: int = 0                  # textureGather's component


class Table:
    """Every level of a texture as one flat texel table, with each level's size and first row.

    ``texels`` are what the shader reads (float32, or integers); ``fixed``
    the 8-bit texels of 8-bit normalised formats, completed with 0 and 255,
    one uint64 per texel with a 16-bit lane per component, so that the 8-bit
    lerp runs on all four at once (:func:`lerp8`); :meth:`blocks` holds them
    again in 2x2 blocks for bilinear lookups.
    """

    def __init__(self, tex: Texture) -> None:
        self.texels = np.concatenate([t.reshape(-1, 4) for t in tex.texels])
        self.fixed = None
        if tex.fmt.fits_8unorm:
            fixed = np.zeros((len(self.texels), 4), np.uint64)
            fixed[:, 3] = 255
            fixed[:, :tex.fmt.components] = np.concatenate([r.reshape(-1, r.shape[-1]) for r in tex.raw])
            self.fixed = (fixed << np.array([0, 16, 32, 48], np.uint64)).sum(1, dtype=np.uint64)
        shapes = np.array([t.shape[:3] for t in tex.texels], np.int32)      # (levels, 3): layers, h, w
        self.layers, self.height, self.width = shapes[:, 0], shapes[:, 1], shapes[:, 2]
        sizes = shapes.prod(1, dtype=np.int64)
        self.start = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.int64 if sizes.sum() >= 2**31 else np.int32)
        self._blocks: dict[tuple[str, str], np.ndarray] = {}

    def blocks(self, wraps: tuple[str, str]) -> np.ndarray | None:
        """(4, N) uint64: each 8-bit texel, its neighbour to the right, above and above right under the
        wrap modes of s and t, so that a bilinear lookup reads its four texels in one gather.
        Made once per pair of modes; None for tables too big to hold four times over."""
        if len(self.fixed) > BLOCK_TEXELS:
            return None
        if wraps not in self._blocks:
            with _MAKING:
                if wraps not in self._blocks:
                    self._blocks[wraps] = self._make_blocks(wraps)
        return self._blocks[wraps]

    def _make_blocks(self, wraps: tuple[str, str]) -> np.ndarray:
        parts = []
        for start, layers, height, width in zip(self.start, self.layers, self.height, self.width):
            level = self.fixed[start:start + layers * height * width].reshape(layers, height, width)
            right = _neighbour(level, 2, wraps[0])
            parts.append(np.stack([level, right, _neighbour(level, 1, wraps[1]), _neighbour(right, 1, wraps[1])])
                         .reshape(4, -1))
        return np.concatenate(parts, axis=1)

    def fetch(self, level: np.ndarray, i: np.ndarray, j: np.ndarray, k: np.ndarray) -> np.ndarray:
        """Texels (L, 4) at column i, row j, layer (or depth slice, or cube face) k of each lane's level."""
        return self.at(self.origin(level), i, j, k)

    def origin(self, level: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Each lane's level as (first row, width, rows per layer), to address its texels with :meth:`at`."""
        width = self.width[level]
        return self.start[level], width, self.height[level] * width

    def at(self, origin: tuple[np.ndarray, np.ndarray, np.ndarray], i: np.ndarray, j: np.ndarray, k: np.ndarray,
           fixed: bool = False) -> np.ndarray:
        start, width, plane = origin
        row = start + i
        if not isinstance(j, int):
            row += j * width
        if k is not None:
            row += k * plane
        return (self.fixed if fixed else self.texels)[row]


# Tables of up to this many texels get 2x2 blocks (32 bytes a texel; 128 MiB at most).
BLOCK_TEXELS = 1 << 22


def _neighbour(level: np.ndarray, axis: int, mode: str) -> np.ndarray:
    """Each texel's next one along ``axis``: wrapped around (repeat) or the edge itself (clamp_to_edge)."""
    if mode == "repeat":
        return np.roll(level, -1, axis=axis)
    return np.take(level, np.minimum(np.arange(1, level.shape[axis] + 1), level.shape[axis] - 1), axis=axis)


def unpack8(packed: np.ndarray) -> np.ndarray:
    """(L,) texels of :attr:`Table.fixed` as (L, 4) float32 values, v * float32(1/255) as llvmpipe converts."""
    values = packed.view(np.uint16).reshape(-1, 4).astype(F32)   # little-endian: component c is lane c
    values *= F32(1 / 255)
    return values


def tables(tex: Texture) -> Table:
    """The texture's flat table, made once per texture (a draw's worker threads share it)."""
    table = getattr(tex, "_table", None)
    if table is None:
        with _MAKING:
            table = getattr(tex, "_table", None)
            if table is None:
                table = Table(tex)
                tex._table = table  # type: ignore[attr-defined]
    return table


_MAKING = threading.RLock()      # tables and their block tables are made by one thread at a time


# --- coordinates ------------------------------------------------------------

def cube_face(direction: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(face, sc, tc, ma) of each direction (L, 3): GL 4.6 Table 8.19, ties going to z, then y, as in
    llvmpipe's ``lp_build_cube_lookup``; ``ma`` is the major axis's signed value."""
    x, y, z = direction[:, 0], direction[:, 1], direction[:, 2]
    ax, ay, az = np.abs(x), np.abs(y), np.abs(z)
    use_z = az >= np.maximum(ax, ay)
    use_x = ~use_z & (ax > ay)
    use_y = ~use_z & ~use_x
    ma = np.where(use_x, x, np.where(use_y, y, z))
    negative = np.signbit(ma)
    face = np.where(use_x, 0, np.where(use_y, 2, 4)) + negative
    sc = np.select([use_x & ~negative, use_x, use_y, ~negative], [-z, z, x, x], -x)
    tc = np.select([use_x, use_y & ~negative, use_y], [-y, z, -z], -y)
    return face.astype(np.int64), sc, tc, ma


def cube_coords(sc: np.ndarray, tc: np.ndarray, ma: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """s, t on the face: sc * (0.5 / abs(ma)) + 0.5, unfused."""
    with np.errstate(divide="ignore"):
        scale = np.where(ma == 0, F32(0), F32(0.5) / np.abs(ma)).astype(F32)
    return ((sc * scale).astype(F32) + F32(0.5)).astype(F32), ((tc * scale).astype(F32) + F32(0.5)).astype(F32)


def cube_rho(direction: np.ndarray, face_size: int, quads: bool, grad) -> np.ndarray:
    """rho squared of a cube lookup, per pixel: the fine derivatives of the direction carried onto the
    face (d s = 0.5 (d sc - sc d ma / ma) / ma)."""
    from pipeline.simd.quads import ddx, ddy

    if grad is not None:
        dx, dy = (np.broadcast_to(g, direction.shape) for g in grad)
    else:
        dx, dy = ddx(direction, quads), ddy(direction, quads)
    face, sc, tc, ma = cube_face(direction)
    sums = []
    for d in (dx, dy):
        dsc, dtc, dma = _cube_select(face, d)
        inv = (F32(1) / ma).astype(F32)
        ds = (F32(0.5) * (dsc - (sc * (dma * inv)).astype(F32)) * inv).astype(F32) * F32(face_size)
        dt = (F32(0.5) * (dtc - (tc * (dma * inv)).astype(F32)) * inv).astype(F32) * F32(face_size)
        sums.append((ds * ds + dt * dt).astype(F32))
    return np.maximum(*sums)


def _cube_select(face: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """sc, tc and ma of vectors ``v`` by an already chosen face (for derivatives)."""
    x, y, z = v[:, 0], v[:, 1], v[:, 2]
    sc = np.choose(face, [-z, z, x, x, x, -x])
    tc = np.choose(face, [-y, -y, z, -z, -y, -y])
    ma = np.choose(face, [x, x, y, y, z, z])
    return sc, tc, ma


# --- filtering ----------------------------------------------------------------

@dataclass
class Lookup:
    """One texture read's coordinates after projection and face selection, per lane."""

    position: list[np.ndarray]          # s[, t[, r]] in normalised coordinates, float32
    layer: np.ndarray | None            # (L,) array layer or cube face; None: layer 0 (other targets)
    wraps: tuple[str, ...]              # the wrap mode of each axis (cube maps: clamp_to_edge)
    offset: np.ndarray | None           # (L, dims) texel offsets
    unnormalised: bool = False          # coordinates in texels (rectangle textures)


def _seamless(tex: Texture, table: Table, level: np.ndarray, look: Lookup, ref: np.ndarray | None,
              vectors: np.ndarray | None) -> np.ndarray:
    """Linear filtering of a cube map across its faces (:mod:`pipeline.textures.seamless`)."""
    level = np.broadcast_to(level, look.position[0].shape)
    origin = table.origin(level)

    def fetch(face: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        texel = table.at(origin, x, y, face)
        return texel if ref is None else compare(tex, ref, texel)

    return seamless.seamless_linear(fetch, look.layer, look.position[0], look.position[1],
                                    table.width[level], vectors, lerp)


def _rows_of(values: np.ndarray | np.integer | None, rows: np.ndarray | slice) -> np.ndarray | np.integer | None:
    """The lanes ``rows`` of per-lane values; None and one value for all lanes stay as they are."""
    return values if values is None or np.ndim(values) == 0 else values[rows]


def _rows(look: Lookup, rows: np.ndarray | slice) -> Lookup:
    if isinstance(rows, slice):
        return look
    return Lookup([p[rows] for p in look.position], None if look.layer is None else look.layer[rows], look.wraps,
                  None if look.offset is None else look.offset[rows], look.unnormalised)


def _lookup(tex: Texture, request: Request, coords: np.ndarray, lanes: int, dims: int, arrayed: bool,
            cube: bool) -> Lookup:
    """Where each lane reads: a cube map's face and face coordinates (clamped to its edges), or the
    coordinates, rounded array layer and offset of the other targets."""
    if cube:
        face, sc, tc, ma = cube_face(coords[:, :3])
        s, t = cube_coords(sc, tc, ma)
        return Lookup([s, t], face, ("clamp_to_edge",) * 2, None)
    layer = np.clip(np.rint(coords[:, dims]), 0, tex.layers - 1).astype(np.int32) if arrayed else None
    offset = None if request.offset is None else np.broadcast_to(request.offset, (lanes, dims))
    return Lookup([coords[:, a] for a in range(dims)], layer, tex.wrap[:dims], offset, tex.target == "rect")


def _select_rows(mask: np.ndarray) -> np.ndarray | slice:
    """The lanes ``mask`` marks: all of them as a slice (no copies), else their indices."""
    return slice(None) if mask.all() else np.flatnonzero(mask)


def _count(rows: np.ndarray | slice, lanes: int) -> int:
    return lanes if isinstance(rows, slice) else len(rows)


def _axis(tex: Texture, table: Table, level: np.ndarray | np.integer, look: Lookup, a: int) -> tuple:
    """What :mod:`pipeline.textures.wrap` takes for axis ``a`` at each lane's level: (coordinate, size, wrap
    mode, offset, whether the base level's size is not a power of two, whether the coordinate is in texels)."""
    size = (table.width, table.height, table.layers)[a][level]
    base = tex.size(0)
    npot = bool(base[a] & (base[a] - 1)) if a < len(base) else True
    return (look.position[a], size, look.wraps[a], None if look.offset is None else look.offset[:, a], npot,
            look.unnormalised)


def _axes(tex: Texture, table: Table, level: np.ndarray, look: Lookup, linear: bool):
    """Per axis: ([(index, border) per corner], weight) at each lane's level (the float path)."""
    axes = []
    for a in range(len(look.position)):
        s, size, mode, off, npot, unnormalised = _axis(tex, table, level, look, a)
        axes.append(wrap.float_axis(s, size, mode, linear, off, npot, unnormalised))
    while len(axes) < 2:
        axes.append(([(0, None)], None))
    if len(axes) < 3:
        axes.append(([(look.layer, None)], None))       # None: layer 0 of every lane
    return axes


def _texel(tex: Texture, table: Table, origin: tuple, corner: tuple, ref: np.ndarray | None) -> np.ndarray:
    (i, bi), (j, bj), (k, bk) = corner
    value = table.at(origin, i, j, k)
    border = None
    for b in (bi, bj, bk):
        if b is not None:
            border = b if border is None else border | b
    if border is not None:
        value = np.where(border[:, None], tex.border_texel.astype(value.dtype), value)
    return value if ref is None else compare(tex, ref, value)


def _filtered(tex: Texture, table: Table, level: np.ndarray, look: Lookup, linear: bool,
              ref: np.ndarray | None, snapped: bool = False) -> np.ndarray:
    """The float path's value at each lane's level: one texel (nearest) or 2, 4 or 8 blended (linear),
    s first.

    ``snapped`` is nearest filtering as llvmpipe's float path does it when lanes of one vector may be
    magnified and minified with different filters (``lp_build_sample_mipmap_both``): the linear
    filter's texels with weights 0 or 1 (frac > 0.5), so a texel can come back one ulp off as
    a + (b - a).
    """
    axes = _axes(tex, table, level, look, linear or snapped)
    if snapped:
        axes = [(corners, None if w is None else (w > F32(0.5)).astype(F32)) for corners, w in axes]

    origin = table.origin(level)

    def blend(axis: int, chosen: tuple) -> np.ndarray:
        if axis < 0:
            return _texel(tex, table, origin, chosen, ref)
        corners, weight = axes[axis]
        parts = [blend(axis - 1, (*chosen[:axis], c, *chosen[axis + 1:])) for c in corners]
        if weight is None:
            return parts[0]
        if ref is not None and axis == 0:           # shadow: the passing texels' weights, summed
            return ((F32(1) - weight)[:, None] * parts[0] + weight[:, None] * parts[1]).astype(F32)
        return lerp(weight, parts[0], parts[1])

    return blend(2, (None, None, None))


def _filtered8(tex: Texture, table: Table, level: np.ndarray | np.integer, look: Lookup, linear: bool) -> np.ndarray:
    """The 8-bit path's value at each lane's level, packed as :attr:`Table.fixed`: one texel (nearest)
    or 2, 4 or 8 blended by llvmpipe's 8-bit lerps, s first (a 3D texture's two slices last)."""
    sizes = (table.width[level], table.height[level], table.layers[level])
    dims = len(look.position)
    start, width, plane = origin = table.origin(level)
    if not linear:
        i, j, k = ([wrap.fixed_nearest(*_axis(tex, table, level, look, a)) for a in range(dims)]
                   + [0, look.layer][dims - 1:])
        return table.at(origin, i, j, k, fixed=True)
    pairs = [wrap.fixed_linear(*_axis(tex, table, level, look, a)) for a in range(dims)]
    (i0, wi), (j0, wj) = pairs[0], pairs[1] if dims > 1 else (0, None)
    wi, wj = weights8(wi), None if wj is None else weights8(wj)
    if dims > 1:
        row = j0 * width                  # int32 lanes, as the coordinates are
        row += i0
        row = row.astype(np.intp)
    else:
        row = i0.astype(np.intp)
    row += start
    slices = ([look.layer] if dims < 3 else
              [pairs[2][0], wrap.fixed_next(pairs[2][0], sizes[2], look.wraps[2])])
    values = []
    for k in slices:
        a00, a01, a10, a11 = _square8(table, row if k is None else row + k * plane, i0, j0, sizes, width,
                                      (look.wraps + ("repeat",))[:2])
        value = lerp8(wi, a00, a01)
        values.append(value if wj is None else lerp8(wj, value, lerp8(wi, a10, a11)))
    return values[0] if len(values) == 1 else lerp8(weights8(pairs[2][1]), values[0], values[1])


def _square8(table: Table, at: np.ndarray, i0: np.ndarray, j0: np.ndarray | int, sizes: tuple, width,
             wraps: tuple[str, str]) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The 8-bit texels at (i0, j0) (row ``at`` of the table), right of it, above it and above right."""
    blocks = table.blocks(wraps)
    if blocks is not None:          # "clip" spares the bounds check: the rows are the texture's
        return tuple(np.take(column, at, mode="clip") for column in blocks)
    right = wrap.fixed_next(i0, sizes[0], wraps[0]) - i0
    up = (wrap.fixed_next(j0, sizes[1], wraps[1]) - j0) * width
    texels = table.fixed
    return texels[at], texels[at + right], texels[at + up], texels[at + right + up]


def lerp(w: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a + w (b - a) with one rounding, per lane (``lp_build_lerp``: llvm.fmuladd, an FMA here)."""
    return fma(w[:, None], (b - a).astype(F32), a)


_LANES = np.uint64(0x0001_0001_0001_0001)


def weights8(w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(256 - w, w) in every 16-bit lane of a uint64, for :func:`lerp8`."""
    packed = w.astype(np.uint64)
    packed *= _LANES
    return np.subtract(np.uint64(256) * _LANES, packed), packed


def lerp8(weights: tuple[np.ndarray, np.ndarray], a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """llvmpipe's 8-bit lerp (pmulhrsw) with weight w in 0..255, a + floor((w (b - a) + 128) / 256), on
    packed texels: that is floor((a (256 - w) + b w + 128) / 256), at most 65408 in each 16-bit lane, so
    done lane by lane in uint16. ``weights`` is (256 - w, w) (:func:`weights8`).

    The lerp is worked out in place: ``a`` becomes the result and ``b`` is spent (both are fresh
    gathers or results of earlier lerps, so nothing else reads them), which spares two temporaries
    per lerp.
    """
    out, other = a.view(np.uint16), b.view(np.uint16)
    out *= weights[0].view(np.uint16)
    other *= weights[1].view(np.uint16)
    out += other
    out += np.uint16(128)
    out >>= np.uint16(8)
    return a


_COMPARE = {"never": lambda r, d: np.zeros(np.broadcast(r, d).shape, bool),
            "always": lambda r, d: np.ones(np.broadcast(r, d).shape, bool),
            "less": np.less, "lequal": np.less_equal, "greater": np.greater, "gequal": np.greater_equal,
            "equal": np.equal, "notequal": np.not_equal}


def compare(tex: Texture, ref: np.ndarray, texel: np.ndarray) -> np.ndarray:
    """Shadow comparison, texel by texel before filtering: 1.0 where ``ref FUNC depth`` holds (the reference
    is clamped to [0, 1] for fixed-point depth formats, as GL 4.6, 8.23.1 says, not for a float one);
    GL's result with compare_mode "none" is the depth itself."""
    if tex.compare_mode == "none":
        return texel
    if tex.fmt.fixed_depth:             # llvmpipe clamps the reference of fixed-point depth to [0, 1], NaN to 0
        ref = np.where(np.isnan(ref), F32(0), np.clip(ref, F32(0), F32(1))).astype(F32)
    passed = _COMPARE[tex.compare_func](ref, texel[:, 0]).astype(F32)
    return np.repeat(passed[:, None], 4, axis=1)


def incomplete_texels(dtype: np.dtype, lanes: int) -> np.ndarray:
    """What a lookup of an incomplete texture reads (GL 4.6, 8.17): (0, 0, 0, 1); for an integer texture
    (0, 0, 0, the bits of 1.0f = 1065353216), as llvmpipe samples one (its stand-in texel is float)."""
    w = F32(1).view(np.int32) if np.dtype(dtype).kind in "iu" else 1
    return np.broadcast_to(np.array([0, 0, 0, w], dtype), (lanes, 4)).copy()


def reads_vectors(tex: Texture) -> bool:
    """Whether lookups of ``tex`` depend on llvmpipe's SIMD vectors (``sample``'s ``vectors``): where
    its magnification and minification filters differ, and in seamless cube maps."""
    return tex.min_filter.split("_")[0] != tex.mag_filter or tex.cube_map_seamless


def _uses_fixed(tex: Texture, wraps: tuple[str, ...], ref, per_pixel_lod: bool) -> bool:
    """llvmpipe's choice of its 8-bit path (``use_aos`` in lp_build_sample_soa_code)."""
    if not tex.fmt.fits_8unorm or ref is not None:
        return False
    if any(w not in ("repeat", "clamp_to_edge") for w in wraps):
        return False
    min_image = tex.min_filter.split("_")[0]
    return not per_pixel_lod or min_image == tex.mag_filter


def lod_size(tex: Texture) -> tuple[int, ...]:
    """What the derivatives are scaled by for the level of detail: the base level's size, a rectangle
    texture's too, as llvmpipe scales them (GL 4.6, 8.14.1 takes a rectangle texture's derivatives in
    texels as they are; there the level of detail only chooses between the min and mag filters)."""
    return tex.size(tex.base_level)


def sample(tex: Texture, request: Request, lanes: int, quads: bool, dims: int, arrayed: bool,
           cube: bool, vectors: np.ndarray | None = None) -> np.ndarray:
    """texture(), textureLod(), textureGrad(), their offset, projective and shadow forms: (L, 4)."""
    dtype = tex.texels[0].dtype if request.ref is None else np.dtype(F32)
    if tex.incomplete() is not None:
        return incomplete_texels(dtype, lanes)
    coords = np.ascontiguousarray(np.broadcast_to(request.coords, (lanes,) + request.coords.shape[1:]), F32)
    table = tables(tex)
    state = lod.SamplerState.of(tex)
    grad = request.grad
    implicit = request.lod is None and grad is None
    if implicit and not quads:
        request = Request(request.coords, np.zeros(1, F32), request.bias, None, request.offset, request.ref)
        implicit = False
    look = _lookup(tex, request, coords, lanes, dims, arrayed, cube)
    rho_value = None
    bias = None if request.bias is None else np.broadcast_to(request.bias, (lanes,))
    # Implicit lookups without a bias have one lod per quad (its top-left's derivatives): chosen per quad.
    per_quad = implicit and bias is None and not cube
    if request.lod is None:
        if cube:
            rho_value = cube_rho(coords[:, :3], tex.size(tex.base_level)[0], quads, grad)
        else:
            if grad is None:
                dx, dy = lod.quad_derivatives(coords[:, :dims])
            else:
                dx, dy = (np.broadcast_to(g[:, :dims], (lanes, dims)).astype(F32) for g in grad)
            rho_value = lod.rho(dx, dy, lod_size(tex))
            if grad is None and not per_quad:
                rho_value = np.repeat(rho_value, 4)
    levels = lod.select(tex, state, lanes // 4 if per_quad else lanes, 1 if (dims == 1 and not cube) else 2,
                        rho_value, request.lod, bias)
    levels = levels.per_lane(4 if per_quad else 1)
    ref = None if request.ref is None else np.broadcast_to(request.ref.astype(F32), (lanes,))
    # Cube maps take their derivatives, and so their lod, per pixel.
    per_pixel = not implicit or bias is not None or (cube and state.mip_filter != "none")
    seamless_cube = cube and tex.cube_map_seamless
    min_image = tex.min_filter.split("_")[0]
    fixed = _uses_fixed(tex, look.wraps, ref, per_pixel and (state.mip_filter != "none" or min_image != tex.mag_filter))
    if seamless_cube and "linear" in (min_image, tex.mag_filter):
        fixed = False                                   # llvmpipe's 8-bit path has no seamless filtering
    # Where one SIMD vector holds magnified and minified lanes and their filters differ, llvmpipe's float
    # path filters them all linearly, nearest lanes with weights of 0 or 1 (lp_build_sample_mipmap_both).
    mixed = None
    if not fixed and min_image != tex.mag_filter and vectors is not None:
        count = np.bincount(vectors, minlength=vectors.max() + 1)
        minified_count = np.bincount(vectors, weights=levels.minified, minlength=len(count))
        mixed = ((minified_count > 0) & (minified_count < count))[vectors]
    out = np.empty(lanes, np.uint64) if fixed else np.empty((lanes, 4), dtype)
    for minified, snapped in ((False, False), (False, True), (True, False), (True, True)):
        if mixed is None and snapped:
            continue
        chosen = levels.minified == minified
        rows = _select_rows(chosen if mixed is None else chosen & (mixed == snapped))
        if _count(rows, lanes) == 0:
            continue
        image_filter = (tex.min_filter if minified else tex.mag_filter).split("_")[0]
        linear = image_filter == "linear"
        look_here = _rows(look, rows)
        ref_here = None if ref is None else ref[rows]
        n = _count(rows, lanes)
        at = _rows_of(levels.level, rows) if minified and state.mip_filter != "none" else np.int64(tex.base_level)
        across = seamless_cube and linear
        vectors_here = _rows_of(vectors, rows)

        def filtered(lv, lk, rf, vec, across=across, linear=linear, snapped=snapped):
            if across:
                return _seamless(tex, table, lv, lk, rf, vec)
            if fixed:
                return _filtered8(tex, table, lv, lk, linear)
            return _filtered(tex, table, lv, lk, linear, rf, snapped and not linear)
        first = filtered(at, look_here, ref_here, vectors_here)
        if minified and levels.level2 is not None:
            weight = levels.weight[rows]
            blend = _select_rows(weight > 0)                       # the mip blend, where it weighs anything
            if _count(blend, n):
                second = filtered(_rows_of(_rows_of(levels.level2, rows), blend), _rows(look_here, blend),
                                  _rows_of(ref_here, blend),
                                  _rows_of(vectors_here, blend))
                w = weight[blend]
                mixed_in = (lerp8(weights8(np.trunc(w * F32(256))), first[blend], second) if fixed
                            else lerp(w, first[blend], second))
                if isinstance(blend, slice):
                    first = mixed_in
                else:
                    first = first.copy()
                    first[blend] = mixed_in
        if isinstance(rows, slice) and first.dtype == out.dtype and first.shape == out.shape:
            out = first                                         # every lane's: no copy
        else:
            out[rows] = first
    return swizzled(tex, unpack8(out) if fixed else out)


def query_lod(tex: Texture, request: Request, lanes: int, quads: bool, cube: bool, dims: int) -> np.ndarray:
    """textureQueryLod: (the mipmap level read, relative to the base; lambda after the biases, before the
    min/max clamp), llvmpipe's log2 of rho squared always (its path C); (0, 0) outside quads."""
    out = np.zeros((lanes, 2), F32)
    if not quads or tex.incomplete() is not None:
        return out
    coords = np.ascontiguousarray(np.broadcast_to(request.coords, (lanes,) + request.coords.shape[1:]), F32)
    if cube:
        r = cube_rho(coords[:, :3], tex.size(tex.base_level)[0], True, None)
    else:
        dx, dy = lod.quad_derivatives(coords[:, :dims])
        r = np.repeat(lod.rho(dx, dy, lod_size(tex)), 4)
        if dims == 1:
            r = (r * r).astype(F32)
    state = lod.SamplerState.of(tex)
    raw = (F32(0.5) * lod.fast_log2(r) + state.bias).astype(F32)
    clamped = np.clip(raw, state.min_lod, state.max_lod).astype(F32)
    top = F32(tex.top_level - tex.base_level)
    if state.mip_filter == "none":
        level = np.zeros(lanes, F32)
    elif state.mip_filter == "nearest":
        level = np.clip(np.rint(clamped), F32(0), top)
    else:
        level = np.clip(clamped, F32(0), top)
    out[:, 0], out[:, 1] = level, raw
    return out


def gather(tex: Texture, request: Request, lanes: int, dims: int, arrayed: bool, cube: bool) -> np.ndarray:
    """textureGather: one component of the four texels a bilinear lookup of the base level would blend,
    in GL's order (i0, j1), (i1, j1), (i1, j0), (i0, j0); compared with the reference for shadow samplers."""
    dtype = tex.texels[0].dtype if request.ref is None else np.dtype(F32)
    if tex.incomplete() is not None:
        return np.zeros((lanes, 4), dtype)
    coords = np.ascontiguousarray(np.broadcast_to(request.coords, (lanes,) + request.coords.shape[1:]), F32)
    table = tables(tex)
    look = _lookup(tex, request, coords, lanes, dims, arrayed, cube)
    level = np.full(lanes, tex.base_level, np.int64)
    linear_axes = _axes(tex, table, level, look, True)
    axes = []
    for a in range(2):
        size = table.width[level] if a == 0 else table.height[level]
        off = None if look.offset is None else look.offset[:, a]
        if look.wraps[a] == "clamp_to_edge":
            axes.append(_gather_edge(look.position[a], size, off, look.unnormalised))
        elif look.wraps[a] == "mirrored_repeat":
            axes.append(_gather_mirror(look.position[a], size, off))
        else:
            axes.append(linear_axes[a][0])
    ref = None if request.ref is None else np.broadcast_to(request.ref.astype(F32), (lanes,))
    (i0, i1), (j0, j1) = axes
    third = (look.layer, None)           # the layer or face (None: layer 0), never off the texture
    out = np.empty((lanes, 4), dtype)
    origin = table.origin(level)
    source = tex.swizzle[request.component] if ref is None else "red"     # the swizzled component
    if source in ("zero", "one"):
        out[:] = 1 if source == "one" else 0
        return out
    for slot, (ci, cj) in enumerate(((i0, j1), (i1, j1), (i1, j0), (i0, j0))):
        texel = _texel(tex, table, origin, (ci, cj, third), ref)
        out[:, slot] = texel[:, "rgba".index(source[0])]
    return out


def _gather_edge(s: np.ndarray, size: np.ndarray, offset: np.ndarray | None, unnormalised: bool) -> list[tuple]:
    """clamp_to_edge in textureGather: c = clamp(s size, 0, size), i0 = trunc(c - 0.5), i1 = trunc(c + 0.5)."""
    u = wrap.in_texels(s, size.astype(F32), unnormalised)
    if offset is not None:
        u = (u + offset.astype(F32)).astype(F32)
    c = np.clip(u, F32(0), size.astype(F32))
    i0 = np.trunc((c - F32(0.5)).astype(F32)).astype(np.int64)
    i1 = np.minimum(np.trunc((c + F32(0.5)).astype(F32)).astype(np.int64), size - 1)
    return [(np.maximum(i0, 0), None), (i1, None)]


def _gather_mirror(s: np.ndarray, size: np.ndarray, offset: np.ndarray | None) -> list[tuple]:
    """mirrored_repeat in textureGather: GL's rule, each of floor(s size - 0.5) and the next index folded,
    so the texels keep their unmirrored order (llvmpipe's integer path)."""
    u = ((s * size.astype(F32)).astype(F32) - F32(0.5)).astype(F32)
    if offset is not None:
        u = (u + offset.astype(F32)).astype(F32)
    i0 = np.floor(u).astype(np.int64)

    def folded(i: np.ndarray) -> np.ndarray:
        k = np.mod(i, 2 * size)
        return np.where(k >= size, 2 * size - 1 - k, k)
    return [(folded(i0), None), (folded(i0 + 1), None)]


def fetch(tex: Texture, coords: np.ndarray, level: np.ndarray, lanes: int, offset: np.ndarray | None) -> np.ndarray:
    """texelFetch: the texel at integer coordinates of a level (from the base level), unfiltered; out of
    range, the format's zero texel (0, 0, 0, 1 for fewer than four components), as llvmpipe returns."""
    dtype = tex.texels[0].dtype
    zero = np.array([0, 0, 0, 1 if tex.fmt.channels < 4 else 0], dtype)
    if tex.incomplete() is not None:
        return incomplete_texels(dtype, lanes)
    valid, level, coords = fetch_address(tex, coords, level, lanes, offset)
    idx = [np.where(valid, coords[:, a], 0) if a < coords.shape[1] else 0 for a in _fetch_axes(tex)]
    texel = tables(tex).fetch(np.where(valid, level, 0), *idx)
    return swizzled(tex, np.where(valid[:, None], texel, zero))


def swizzled(tex: Texture, texels: np.ndarray) -> np.ndarray:
    """GL_TEXTURE_SWIZZLE_RGBA applied to filtered texels (L, 4): each component from another, or 0 or 1."""
    if tex.swizzle == ("red", "green", "blue", "alpha"):
        return texels
    out = np.empty_like(texels)
    for c, source in enumerate(tex.swizzle):
        out[:, c] = texels[:, "rgba".index(source[0])] if source in ("red", "green", "blue", "alpha") else \
            (1 if source == "one" else 0)
    return out


def fetch_address(tex: Texture, coords: np.ndarray, level: np.ndarray, lanes: int,
                  offset: np.ndarray | None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(inside (L,), absolute level (L,), texel coordinates (L, n)) of texelFetch arguments: inside where the
    level is one the texture reads and the coordinates lie in it (GL 4.6, 8.6; outside is undefined)."""
    coords = np.broadcast_to(coords, (lanes,) + coords.shape[1:]).astype(np.int64)
    level = np.broadcast_to(level, (lanes,)).astype(np.int64) + tex.base_level
    if offset is not None:
        coords = coords.copy()
        coords[:, :offset.shape[1]] += np.broadcast_to(offset, (lanes, offset.shape[1]))[:, :coords.shape[1]]
    table = tables(tex)
    inside = (level >= tex.base_level) & (level <= tex.top_level)
    safe = np.where(inside, level, 0)
    sizes = [table.width[safe], table.height[safe], table.layers[safe]]
    for a, axis in zip(range(coords.shape[1]), _fetch_axes(tex)):
        inside &= (coords[:, a] >= 0) & (coords[:, a] < sizes[axis])
    return inside, level, coords


def _fetch_axes(tex: Texture) -> tuple[int, ...]:
    """The table axis (column, row, layer) of each texelFetch coordinate: a 1D array's second is its layer."""
    return (0, 2, 1) if tex.target == "1d_array" else (0, 1, 2)



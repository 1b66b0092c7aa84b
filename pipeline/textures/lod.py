"""Level of detail: how far apart neighbouring fragments' texture coordinates are, and which mip levels
that reads (GL 4.6, 8.14), as llvmpipe's ``lp_build_rho`` and ``lp_build_lod_selector`` compute it.

- rho comes from the derivatives of the coordinates scaled by the base
  level's size; implicit ones are taken once per quad, from its top-left
  fragment (TR - TL, BL - TL). For 2D and 3D llvmpipe keeps rho squared:
  the larger squared length of dP/dx and dP/dy in texels, no square root.
- With GL's default sampler state and no bias (llvmpipe's "no post-adjust"
  case) a nearest-mipmap or non-mipmap lookup takes the level straight from
  the float exponent of rho^2; otherwise lambda = log2(rho^2) / 2 with
  gallivm's piecewise-linear log2 (Mesa 22.3's; up to 0.086 below the
  true log2, GL allows an approximation), then the shader's and the
  texture's biases and the min/max LOD clamps.
- Minified where lambda > 0 (rho > 1); mip levels from the base level, the
  nearest one by rounding half to even, two for linear mipmapping with
  the fraction as their blend weight.

Mesa's state tracker turns the texture's state into the sampler's first:
min LOD below 0 becomes 0, the LOD bias is rounded to 1/256 steps in [-16, 16], halves away from zero.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from pipeline.textures.texture import Texture

F32 = np.float32
@dataclass(frozen=True)
class SamplerState:
    """The LOD parts of the texture's state as Mesa's state tracker hands them to llvmpipe."""

    min_lod: F32
    max_lod: F32
    bias: F32
    mip_filter: str                      # "none", "nearest" or "linear"

    @classmethod
    def of(cls, tex: Texture) -> SamplerState:
        # Not swapped when min > max: llvmpipe clamps to max, then to min, so every lookup takes min_lod.
        lo, hi = max(tex.min_lod, 0.0), tex.max_lod
        # Mesa's st_convert_sampler: the float bias clamped to [-16, 16] and rounded to 1/256 steps with roundf
        # (halves away from zero). In float64 the scaled float32 and its half-away rounding are exact.
        scaled = np.float64(np.clip(F32(tex.lod_bias), F32(-16), F32(16))) * 256.0
        bias = np.trunc(scaled + np.copysign(0.5, scaled)) / 256.0
        mip = "none" if "mipmap" not in tex.min_filter else tex.min_filter.rsplit("_", 1)[1]
        return cls(F32(lo), F32(hi), F32(bias), mip)

    @property
    def apply_min(self) -> bool:
        return bool(self.min_lod > 0)

    @property
    def apply_max(self) -> bool:
        return bool(self.max_lod < 15)


@dataclass
class Levels:
    """Per lane: minified or not, the level(s) read and the blend weight between two."""

    minified: np.ndarray                 # (L,) bool
    level: np.ndarray | np.int64         # (L,) int64: the (first) level read when minified, or one for all
    level2: np.ndarray | np.int64 | None = None  # (L,) second level of linear mipmapping, or one for all
    weight: np.ndarray | None = None     # (L,) float32 in [0, 1): how much of level2

    def per_lane(self, lanes_per_value: int) -> Levels:
        """These levels, chosen per quad (``lanes_per_value`` 4) or per lane (1), given to every lane; a
        level that every lane reads becomes one integer, so that its size and address are worked out once."""
        def spread(a: np.ndarray | None) -> np.ndarray | None:
            return a if a is None or lanes_per_value == 1 else np.repeat(a, lanes_per_value)

        def one(level: np.ndarray | None) -> np.ndarray | np.int64 | None:
            if level is None or len(level) == 0 or level.min() != level.max():
                return spread(level)
            return np.int64(level[0])
        return Levels(spread(self.minified), one(self.level), one(self.level2), spread(self.weight))


def fast_log2(x: np.ndarray) -> np.ndarray:
    """gallivm's piecewise-linear log2 (``lp_build_fast_log2``): (exponent - 1) + mantissa in [1, 2),
    exact at powers of two."""
    bits = np.asarray(x, F32).view(np.uint32)
    exponent = ((bits >> 23) & 0xFF).astype(np.int32) - 127
    mantissa = ((bits & 0x007FFFFF) | 0x3F800000).view(F32)
    return ((exponent - 1).astype(F32) + mantissa).astype(F32)


def floor_log2(x: np.ndarray) -> np.ndarray:
    """The float exponent of x: floor(log2(x)) for normal floats (``lp_build_extract_exponent``)."""
    bits = np.asarray(x, F32).view(np.uint32)
    return ((bits >> 23) & 0xFF).astype(np.int64) - 127


def quad_derivatives(coords: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """dP/dx = TR - TL and dP/dy = BL - TL of each quad (Q, ...), for all four of its lanes."""
    q = np.ascontiguousarray(coords.T).reshape(coords.shape[1:] + (-1, 4))   # component-major: along quads
    return (q[..., 1] - q[..., 0]).T, (q[..., 2] - q[..., 0]).T


def rho(dx: np.ndarray, dy: np.ndarray, size: tuple[int, ...]) -> np.ndarray:
    """rho (1D) or rho squared (2D, 3D) per lane, from derivatives (L, dims) in normalised coordinates."""
    scale = [F32(s) for s in size]
    if len(size) == 1:
        return (np.maximum(np.abs(dx[:, 0]), np.abs(dy[:, 0])) * scale[0]).astype(F32)
    sums = []
    for d in (dx, dy):
        total = None
        for a, s in enumerate(scale):
            v = (d[:, a] * s).astype(F32)
            total = v * v if total is None else (total + v * v).astype(F32)
        sums.append(total)
    return np.maximum(sums[0], sums[1])


def select(tex: Texture, state: SamplerState, lanes: int, dims: int, rho_value: np.ndarray | None,
           explicit: np.ndarray | None, shader_bias: np.ndarray | None) -> Levels:
    """The levels each lane reads: from rho (implicit or textureGrad) or an explicit lod (textureLod)."""
    first = tex.base_level
    last = tex.top_level                                      # read only with a mip filter
    if state.min_lod == state.max_lod:                        # llvmpipe's path A: a constant lod
        lod = np.full(lanes, state.min_lod, F32)
    elif (explicit is None and shader_bias is None and not state.bias and not state.apply_min
          and not state.apply_max and state.mip_filter != "linear"):
        r = np.broadcast_to(rho_value, (lanes,))             # path B: straight from the exponent
        if dims == 1:
            ipart = floor_log2((r * F32(np.sqrt(2))).astype(F32))
        else:
            ipart = (floor_log2(r) + 1) >> 1
        minified = r > F32(1)
        level = np.clip(first + ipart, first, last) if state.mip_filter == "nearest" else np.full(lanes, first)
        return Levels(minified, level.astype(np.int64))
    else:                                                     # path C
        if explicit is not None:
            lod = np.broadcast_to(explicit.astype(F32), (lanes,)).copy()
        else:
            r = np.broadcast_to(rho_value, (lanes,))
            squared = (r * r).astype(F32) if dims == 1 else r
            lod = (F32(0.5) * fast_log2(squared)).astype(F32)
        lod = adjust(lod, state, shader_bias)
    minified = lod > F32(0)
    if state.mip_filter == "none":
        return Levels(minified, np.full(lanes, first, np.int64))
    if state.mip_filter == "nearest":
        level = np.clip(first + np.rint(lod).astype(np.int64), first, last)
        return Levels(minified, level)
    floor = np.floor(lod)
    weight = np.maximum((lod - floor).astype(F32), F32(0))
    l0 = first + floor.astype(np.int64)
    low, high = l0 < first, l0 >= last
    weight = np.where(low | high, F32(0), weight).astype(F32)
    l0 = np.where(low, first, np.where(high, last, l0))
    return Levels(minified, l0, np.where(low | high, l0, l0 + 1), weight)


def adjust(lod: np.ndarray, state: SamplerState, shader_bias: np.ndarray | None) -> np.ndarray:
    """lambda after the shader's bias, the texture's bias and the min/max LOD clamps, in llvmpipe's order."""
    if shader_bias is not None:
        lod = (lod + shader_bias.astype(F32)).astype(F32)
    if state.bias:
        lod = (lod + state.bias).astype(F32)
    if state.apply_max:
        lod = np.minimum(lod, state.max_lod)
    if state.apply_min:
        lod = np.maximum(lod, state.min_lod)
    return lod.astype(F32)

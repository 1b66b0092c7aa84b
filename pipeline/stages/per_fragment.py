"""Stage 11, per-fragment operations in GL order: depth test, blending, colour mask, write.

Blending is done as llvmpipe does it for RGBA8 targets: the fragment colour
is converted to 8 bits first and the blend equation runs in 8-bit fixed point.

The result is what GL's sequential primitive order gives. Fragments are
sorted by pixel, keeping draw order within a pixel; then the k-th fragment
of every pixel is handled together, for k = 0, 1, ..., so each one sees the
depth and colour that all earlier fragments on its pixel left behind.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pipeline.framebuffer import Framebuffer, to_unorm8
from pipeline.state import Blend, RenderState

_COMPARE = {
    "never": lambda z, d: np.zeros(z.shape, bool), "less": np.less, "equal": np.equal,
    "lequal": np.less_equal, "greater": np.greater, "notequal": np.not_equal,
    "gequal": np.greater_equal, "always": lambda z, d: np.ones(z.shape, bool),
}


@dataclass(frozen=True)
class PixelLayers:
    """Fragments grouped by pixel: which pixel each covers, and the order to visit them in.

    ``order`` is a stable order by pixel and ``rank`` each fragment's place among
    those on its pixel; both are None when no pixel has two fragments (a closed
    mesh after culling, say), so that the draw order serves as it is.
    """

    pixel: np.ndarray                   # (F,) int64 y * width + x
    order: np.ndarray | None
    rank: np.ndarray | None

    def select(self, keep: np.ndarray) -> PixelLayers | None:
        """The layers of the fragments ``keep`` marks, when that needs no new sort (else None)."""
        return PixelLayers(self.pixel[keep], None, None) if self.order is None else None


def pixel_layers(fb: Framebuffer, x: np.ndarray, y: np.ndarray) -> PixelLayers:
    """Group fragments by pixel (see :class:`PixelLayers`).

    Whether a pixel has two fragments is found by writing each fragment's index
    to its pixel in a scratch buffer and reading it back: a pixel written twice
    keeps only the later index. Only then is a sort needed.
    """
    pixel = y.astype(np.int64) * fb.width + x
    index = np.arange(len(pixel), dtype=np.int32)
    scratch = fb.scratch()
    scratch[pixel] = index
    if np.array_equal(scratch[pixel], index):
        return PixelLayers(pixel, None, None)
    order = np.argsort(pixel, kind="stable")
    sorted_pixels = pixel[order]
    starts = np.r_[0, np.nonzero(np.diff(sorted_pixels))[0] + 1]
    group = np.repeat(np.arange(len(starts)), np.diff(np.r_[starts, len(sorted_pixels)]))
    rank = np.arange(len(sorted_pixels)) - starts[group]
    return PixelLayers(pixel, order, rank)


def depth_test(fb: Framebuffer, x: np.ndarray, y: np.ndarray, z: np.ndarray, state: RenderState,
               layers: PixelLayers | None = None) -> np.ndarray:
    """Which fragments pass, in draw order; passing ones write their depth when depth writes are on.

    ``layers``, if given, is :func:`pixel_layers` of these same fragments.
    """
    if state.depth_test is None:
        return np.ones(len(x), dtype=bool)
    lo, hi = sorted(state.depth_range)
    z = np.minimum(np.maximum(z, np.float32(lo)), np.float32(hi)).astype(np.float32, copy=False)
    compare = _COMPARE[state.depth_test]
    flat_depth = fb.depth.reshape(-1)
    layers = layers or pixel_layers(fb, x, y)
    pixel = layers.pixel
    if layers.order is None:                          # one fragment per pixel: one pass, in draw order
        passed = compare(z, flat_depth[pixel])
        if state.depth_write:
            flat_depth[pixel[passed]] = z[passed]
        return passed
    order, rank = layers.order, layers.rank
    passed = np.zeros(len(x), dtype=bool)
    for k in range(int(rank.max()) + 1):
        idx = order[rank == k]                       # at most one fragment per pixel
        p = pixel[idx]
        ok = compare(z[idx], flat_depth[p])
        passed[idx] = ok
        if state.depth_write:
            flat_depth[p[ok]] = z[idx][ok]
    return passed


def _mul8(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a * b / 255 for 8-bit values, rounded as llvmpipe's normalised multiply: (t + (t >> 8) + 128) >> 8."""
    t = a.astype(np.int32) * b.astype(np.int32)
    return (t + (t >> 8) + 128) >> 8


def _factor(name: str, src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    """A blend factor per channel, in 8-bit units (0..255)."""
    one = np.full_like(src, 255)
    src_a = np.repeat(src[:, 3:4], 4, axis=1)
    dst_a = np.repeat(dst[:, 3:4], 4, axis=1)
    table = {
        "zero": np.zeros_like(src), "one": one, "src_color": src, "one_minus_src_color": one - src,
        "dst_color": dst, "one_minus_dst_color": one - dst,
        "src_alpha": src_a, "one_minus_src_alpha": one - src_a,
        "dst_alpha": dst_a, "one_minus_dst_alpha": one - dst_a,
    }
    return table[name]


def _equation(name: str, s: np.ndarray, d: np.ndarray, sf: np.ndarray, df: np.ndarray) -> np.ndarray:
    if name == "min":
        return np.minimum(s, d)
    if name == "max":
        return np.maximum(s, d)
    a, b = _mul8(s, sf), _mul8(d, df)
    if name == "add":
        return np.minimum(a + b, 255)
    if name == "subtract":
        return np.maximum(a - b, 0)
    return np.maximum(b - a, 0)                                  # reverse_subtract


def blend(src: np.ndarray, dst: np.ndarray, b: Blend) -> np.ndarray:
    """GL blending on an RGBA8 target, in 8-bit fixed point as llvmpipe does it.

    ``src`` and ``dst`` are (F, 4) integers 0..255 (the fragment colour already
    converted to 8 bits); RGB and alpha use their own factors and equations.
    """
    s, d = src.astype(np.int32), dst.astype(np.int32)
    rgb = _equation(b.equation_rgb, s, d, _factor(b.src_rgb, s, d), _factor(b.dst_rgb, s, d))
    alpha = _equation(b.equation_alpha, s, d, _factor(b.src_alpha, s, d), _factor(b.dst_alpha, s, d))
    return np.concatenate([rgb[:, :3], alpha[:, 3:]], axis=1).astype(np.uint8)


def write_colors(fb: Framebuffer, x: np.ndarray, y: np.ndarray, color: np.ndarray, state: RenderState,
                 layers: PixelLayers | None = None) -> None:
    """Blend (if on) and write colours of fragments given in draw order, honouring the colour mask.

    ``layers``, if given, is :func:`pixel_layers` of these same fragments.
    """
    if len(x) == 0:
        return
    mask = np.array(state.color_mask, dtype=bool)
    flat = fb.color.reshape(-1, 4)
    src = to_unorm8(color)                                 # clamped and converted before blending
    layers = layers or pixel_layers(fb, x, y)
    pixel = layers.pixel
    if layers.order is None and state.blend is None and mask.all():   # one fragment per pixel: write as they are
        fb.color.view(np.uint32).reshape(-1)[pixel] = src.view(np.uint32).reshape(-1)
        return
    if layers.order is None:
        order, rank = np.arange(len(pixel)), np.zeros(len(pixel), np.int64)
    else:
        order, rank = layers.order, layers.rank
    channels = np.nonzero(mask)[0][None, :]
    if state.blend is None:
        last = np.r_[rank[1:] == 0, True]                  # the last fragment on each pixel wins
        idx = order[last]
        flat[pixel[idx][:, None], channels] = src[idx][:, mask]
        return
    for k in range(int(rank.max()) + 1):
        idx = order[rank == k]
        p = pixel[idx]
        out = blend(src[idx], flat[p], state.blend)
        flat[p[:, None], channels] = out[:, mask]

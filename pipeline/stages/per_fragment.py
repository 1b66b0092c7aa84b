"""Stage 11, per-fragment operations in GL order: depth test, blending, colour mask, write.

The result is what GL's sequential primitive order gives. Fragments are
sorted by pixel, keeping draw order within a pixel; then the k-th fragment
of every pixel is handled together, for k = 0, 1, ..., so each one sees the
depth and colour that all earlier fragments on its pixel left behind.
"""

from __future__ import annotations

import numpy as np

from pipeline.framebuffer import Framebuffer, to_unorm8
from pipeline.state import Blend, RenderState

_COMPARE = {
    "never": lambda z, d: np.zeros(z.shape, bool), "less": np.less, "equal": np.equal,
    "lequal": np.less_equal, "greater": np.greater, "notequal": np.not_equal,
    "gequal": np.greater_equal, "always": lambda z, d: np.ones(z.shape, bool),
}


def _layers(pixel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A stable order by pixel, and each fragment's rank among those on its pixel (in that order)."""
    order = np.argsort(pixel, kind="stable")
    sorted_pixels = pixel[order]
    starts = np.r_[0, np.nonzero(np.diff(sorted_pixels))[0] + 1]
    group = np.repeat(np.arange(len(starts)), np.diff(np.r_[starts, len(sorted_pixels)]))
    rank = np.arange(len(sorted_pixels)) - starts[group]
    return order, rank


def depth_test(fb: Framebuffer, x: np.ndarray, y: np.ndarray, z: np.ndarray, state: RenderState) -> np.ndarray:
    """Which fragments pass, in draw order; passing ones write their depth when depth writes are on."""
    if state.depth_test is None:
        return np.ones(len(x), dtype=bool)
    lo, hi = sorted(state.depth_range)
    z = np.clip(z, np.float32(lo), np.float32(hi)).astype(np.float32)
    compare = _COMPARE[state.depth_test]
    flat_depth = fb.depth.reshape(-1)
    pixel = y.astype(np.int64) * fb.width + x
    order, rank = _layers(pixel)
    passed = np.zeros(len(x), dtype=bool)
    for k in range(int(rank.max()) + 1 if len(rank) else 0):
        idx = order[rank == k]                       # at most one fragment per pixel
        p = pixel[idx]
        ok = compare(z[idx], flat_depth[p])
        passed[idx] = ok
        if state.depth_write:
            flat_depth[p[ok]] = z[idx][ok]
    return passed


def _factor(name: str, src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    one = np.ones_like(src)
    table = {
        "zero": np.zeros_like(src), "one": one, "src_color": src, "one_minus_src_color": one - src,
        "dst_color": dst, "one_minus_dst_color": one - dst,
        "src_alpha": np.repeat(src[:, 3:4], 4, axis=1), "one_minus_src_alpha": one - src[:, 3:4],
        "dst_alpha": np.repeat(dst[:, 3:4], 4, axis=1), "one_minus_dst_alpha": one - dst[:, 3:4],
    }
    return table[name]


def _equation(name: str, s: np.ndarray, d: np.ndarray, sf: np.ndarray, df: np.ndarray) -> np.ndarray:
    if name == "add":
        return s * sf + d * df
    if name == "subtract":
        return s * sf - d * df
    if name == "reverse_subtract":
        return d * df - s * sf
    if name == "min":
        return np.minimum(s, d)
    return np.maximum(s, d)


def blend(src: np.ndarray, dst: np.ndarray, b: Blend) -> np.ndarray:
    """GL blending of float colours (F, 4) in [0, 1]: RGB and alpha with their own factors and equations."""
    rgb = _equation(b.equation_rgb, src, dst, _factor(b.src_rgb, src, dst), _factor(b.dst_rgb, src, dst))
    alpha = _equation(b.equation_alpha, src, dst, _factor(b.src_alpha, src, dst), _factor(b.dst_alpha, src, dst))
    return np.concatenate([rgb[:, :3], alpha[:, 3:]], axis=1)


def write_colors(fb: Framebuffer, x: np.ndarray, y: np.ndarray, color: np.ndarray, state: RenderState) -> None:
    """Blend (if on) and write colours of fragments given in draw order, honouring the colour mask."""
    if len(x) == 0:
        return
    mask = np.array(state.color_mask, dtype=bool)
    flat = fb.color.reshape(-1, 4)
    pixel = y.astype(np.int64) * fb.width + x
    src = np.clip(color.astype(np.float64), 0.0, 1.0)     # fixed-point targets clamp the source colour
    if state.blend is None:
        order, rank = _layers(pixel)
        last = np.r_[rank[1:] == 0, True]                  # the last fragment on each pixel wins
        idx = order[last]
        new = to_unorm8(src[idx])
        flat[pixel[idx][:, None], np.nonzero(mask)[0][None, :]] = new[:, mask]
        return
    order, rank = _layers(pixel)
    for k in range(int(rank.max()) + 1):
        idx = order[rank == k]
        p = pixel[idx]
        dst = flat[p].astype(np.float64) / 255.0
        out = to_unorm8(blend(src[idx], dst, state.blend))
        flat[p[:, None], np.nonzero(mask)[0][None, :]] = out[:, mask]

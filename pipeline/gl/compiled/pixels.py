"""Compiled twin of the resolve (:func:`pipeline.gl.pixels.blit` from a multisampled framebuffer) of an 8-bit
colour buffer into an 8-bit one: each channel's samples as floats (k * (1/255) in float32) added in order from
sample 0, times 1/S, converted to 8 bits as ``to_unorm8`` does it: the same bits, in one pass."""

from __future__ import annotations

import numba
import numpy as np

from pipeline.gl.compiled.per_fragment import _unorm8


@numba.njit(cache=True, nogil=True)
def _resolve(samples, out, scale, share):  # pragma: no cover - compiled
    for i in range(samples.shape[0]):
        for j in range(samples.shape[1]):
            for c in range(samples.shape[3]):
                total = np.float32(samples[i, j, 0, c]) * scale + np.float32(samples[i, j, 1, c]) * scale
                for s in range(2, samples.shape[2]):
                    total += np.float32(samples[i, j, s, c]) * scale
                out[i, j, c] = _unorm8(total * share)


def resolve_unorm8(samples: np.ndarray, out: np.ndarray) -> None:
    """``samples`` (h, w, S, 4) uint8, a multisampled buffer's (S >= 2), averaged into ``out`` (h, w, 4) uint8
    (views, flipped where the blit flips)."""
    _resolve(samples, out, np.float32(1 / 255), np.float32(1 / samples.shape[2]))

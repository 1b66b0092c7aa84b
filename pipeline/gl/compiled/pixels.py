"""Compiled twin of the resolve (:func:`pipeline.gl.pixels.blit` from a multisampled framebuffer) of an 8-bit
colour buffer into an 8-bit one: each channel's samples as floats (k * (1/255) in float32) added in order from
sample 0, times 1/S, converted to 8 bits as ``to_unorm8`` does it: the same bits, in one pass."""

from __future__ import annotations

import numpy as np

from pipeline.numba_start import numba

# Each 8-bit value as a float, as the NumPy resolve converts it.
UNORM8 = np.arange(256).astype(np.float32) * np.float32(1 / 255)


@numba.njit(cache=True, nogil=True)
def _resolve(samples, out, as_float, share):  # pragma: no cover - compiled
    for i in range(samples.shape[0]):
        for j in range(samples.shape[1]):
            for c in range(samples.shape[3]):
                total = as_float[samples[i, j, 0, c]] + as_float[samples[i, j, 1, c]]
                for s in range(2, samples.shape[2]):
                    total += as_float[samples[i, j, s, c]]
                # to_unorm8 of the mean, which lies in [0, 1]: v * 255/256 + 2^15 puts round(255 v) in the
                # mantissa's low 8 bits, which (v - 2^15) * 256 reads exactly.
                v = total * share * np.float32(255.0 / 256.0) + np.float32(32768.0)
                out[i, j, c] = np.uint8(np.int32((v - np.float32(32768.0)) * np.float32(256.0)))


def resolve_unorm8(samples: np.ndarray, out: np.ndarray) -> None:
    """``samples`` (h, w, S, 4) uint8, a multisampled buffer's (S >= 2), averaged into ``out`` (h, w, 4) uint8
    (views, flipped where the blit flips)."""
    _resolve(samples, out, UNORM8, np.float32(1 / samples.shape[2]))

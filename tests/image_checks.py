"""Image comparisons for the scene tests, done by OpenImageIO's ImageBufAlgo.compare."""

from __future__ import annotations

import numpy as np
import OpenImageIO as oiio


def image_buf(pixels: np.ndarray) -> oiio.ImageBuf:
    """An ImageBuf holding (H, W, C) pixels (uint8 or float)."""
    h, w, c = pixels.shape
    buf = oiio.ImageBuf(oiio.ImageSpec(w, h, c, "uint8" if pixels.dtype == np.uint8 else "float"))
    buf.set_pixels(oiio.ROI(), np.ascontiguousarray(pixels))
    return buf


def compare(a: np.ndarray, b: np.ndarray, fail: float) -> oiio.CompareResults:
    """OpenImageIO's comparison of two images of the same shape; values in [0, 1] units."""
    return oiio.ImageBufAlgo.compare(image_buf(a), image_buf(b), fail, fail)


def covered(color: np.ndarray, background: tuple[float, ...]) -> np.ndarray:
    """(H, W) True where a pixel is not exactly the cleared background."""
    bg = np.round(np.asarray(background[:color.shape[2]]) * 255).astype(np.uint8)
    return np.any(color != bg, axis=2)

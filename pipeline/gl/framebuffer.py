"""The framebuffer: RGBA8 colour and float32 depth, in GL window order (row 0 at the bottom)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from pipeline.errors import InputError, InputTypeError, shown

# Larger than any GL implementation's GL_MAX_RENDERBUFFER_SIZE of today; and a
# 16384^2 colour + depth buffer is already 2 GiB.
MAX_SIZE = 16384


class Framebuffer:
    """``fb.color`` (H, W, 4) uint8 and ``fb.depth`` (H, W) float32; ``fb.image()`` is top-down for files.

    ``origin`` is the window coordinates of pixel (0, 0): a framebuffer with another origin holds a window
    of a larger frame (a tile), and a draw into it with the larger frame's viewport rasterises and shades
    in the larger frame's window coordinates, only inside the window, so its pixels are the larger frame's
    bit for bit, with memory for the window alone.
    """

    def __init__(self, width: int, height: int, origin: tuple[int, int] = (0, 0)) -> None:
        for name, value in (("width", width), ("height", height), ("origin x", origin[0]), ("origin y", origin[1])):
            if not isinstance(value, (int, np.integer)) or isinstance(value, bool):
                raise InputError(f"framebuffer {name} must be an integer, got {shown(value)}")
            if not (1 if name in ("width", "height") else 0) <= value <= MAX_SIZE:
                raise InputError(f"framebuffer {name} must be in [{int(name in ('width', 'height'))}, {MAX_SIZE}], "
                                 f"got {value}")
        self.width, self.height = int(width), int(height)
        self.origin = (int(origin[0]), int(origin[1]))
        self.color = np.zeros((self.height, self.width, 4), dtype=np.uint8)
        self.depth = np.ones((self.height, self.width), dtype=np.float32)
        self._scratch: np.ndarray | None = None

    def __repr__(self) -> str:
        return f"Framebuffer({self.width}, {self.height}" + (f", origin={self.origin})" if any(self.origin) else ")")

    def clear(self, color: ArrayLike | None = (0.0, 0.0, 0.0, 1.0), depth: float | None = 1.0) -> None:
        """glClear: colour given as floats in [0, 1] (clamped), depth clamped to [0, 1]; None leaves it."""
        if color is not None:
            c = np.asarray(color, dtype=np.float64)
            if c.shape != (4,) or not np.all(np.isfinite(c)):
                raise InputError(f"clear color must be 4 finite floats, got {shown(color)}")
            self.color.view(np.uint32)[...] = to_unorm8(c).view(np.uint32)   # one 32-bit word per pixel
        if depth is not None:
            if isinstance(depth, (bool, np.bool_)) or not isinstance(depth, (int, float, np.integer, np.floating)):
                raise InputTypeError(f"clear depth must be a number (GL's glClearDepth takes a double), got "
                                     f"{shown(depth)}")
            if not np.isfinite(depth):
                raise InputError(f"clear depth must be finite, got {shown(depth)}")
            self.depth[...] = np.float32(min(max(float(depth), 0.0), 1.0))

    def scratch(self) -> np.ndarray:
        """A reusable int32 array of one entry per pixel, for the per-fragment stage's bookkeeping."""
        if self._scratch is None:
            self._scratch = np.empty(self.width * self.height, dtype=np.int32)
        return self._scratch

    def image(self) -> np.ndarray:
        """The colour buffer top row first, as image files store it."""
        return self.color[::-1].copy()

    def depth_image(self) -> np.ndarray:
        """The depth buffer (H, W, 1) float32, top row first."""
        return self.depth[::-1, :, None].copy()

    def save(self, path: str | os.PathLike[str], depth: bool = False) -> Path:
        """Write the colour buffer (or with ``depth`` the depth buffer, e.g. to EXR) to an image file."""
        from pipeline.images.files import write_image

        return write_image(path, self.depth_image() if depth else self.image())

    def _repr_png_(self) -> bytes:
        """The colour buffer as a PNG, so notebooks show the framebuffer as a picture."""
        from pipeline.images.files import png_bytes

        return png_bytes(self.image())


def to_unorm8(c: np.ndarray) -> np.ndarray:
    """Float colour to 8-bit unsigned normalised: clamp to [0, 1], scale by 255, round to nearest even.

    Done as Mesa (util_format, llvmpipe's blend code) does it, in float32:
    x * 255/256 + 2^15 puts round(255 x) in the low 8 bits of the mantissa.
    """
    x = np.fmax(np.asarray(c, dtype=np.float32), np.float32(0.0))    # fmax takes NaN to 0
    np.fmin(x, np.float32(1.0), out=x)
    x *= np.float32(255.0 / 256.0)
    x += np.float32(32768.0)
    return x.view(np.uint32).astype(np.uint8)                        # the low byte of each word

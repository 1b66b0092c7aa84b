"""One frame cut into tiles: rectangles of window coordinates, each rendered on its own, pasted into one image.

A tile is :func:`pipeline.scene.render`'s ``window``: the frame's draw calls,
with the frame's viewport, into a framebuffer of the tile's size whose origin
is the tile's corner, so its pixels are the whole frame's bit for bit and a
worker's memory is set by the tile, not the frame. Tile edges fall on even
pixels, so that no 2x2 quad (and so no derivative or mipmap level) is split
between two tiles.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from pipeline.errors import InputError


@dataclass(frozen=True)
class Tile:
    """A rectangle of the frame in window coordinates (row 0 at the bottom), as glViewport and glScissor take it."""

    x: int
    y: int
    width: int
    height: int

    @property
    def window(self) -> tuple[int, int, int, int]:
        """(x, y, width, height)."""
        return self.x, self.y, self.width, self.height


def parse_grid(text: str) -> tuple[int, int]:
    """``"RxC"`` as (rows, columns), e.g. ``"4x4"``."""
    m = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", text)
    if not m or int(m[1]) < 1 or int(m[2]) < 1:
        raise InputError(f"tiles must be ROWSxCOLUMNS, e.g. 4x4, got {text!r}")
    return int(m[1]), int(m[2])


def tile_grid(size: tuple[int, int], rows: int, columns: int) -> list[Tile]:
    """The frame of ``size`` (width, height) in ``rows`` x ``columns`` tiles of about equal size, edges on even
    pixels, listed row by row from the top left as the image reads.

    >>> [t.window for t in tile_grid((10, 6), 2, 2)]
    [(0, 4, 4, 2), (4, 4, 6, 2), (0, 0, 4, 4), (4, 0, 6, 4)]
    """
    width, height = size
    if columns > max(width // 2, 1) or rows > max(height // 2, 1):
        raise InputError(f"{rows}x{columns} tiles do not fit a {width}x{height} frame with tiles at least 2 "
                         "pixels on a side (edges fall on even pixels)")
    xs, ys = _edges(width, columns), _edges(height, rows)
    return [Tile(x0, y0, x1 - x0, y1 - y0) for y0, y1 in reversed(list(zip(ys, ys[1:])))
            for x0, x1 in zip(xs, xs[1:])]


def _edges(length: int, parts: int) -> list[int]:
    """0, the even cuts nearest to equal parts, ``length``."""
    cuts = [2 * round(length * k / parts / 2) for k in range(1, parts)]
    return [0, *cuts, length]


def paste(canvas: np.ndarray, tile: Tile, pixels: np.ndarray) -> None:
    """Put a tile's pixels (top row first, as images are) into the frame's ``canvas`` (top row first too)."""
    top = canvas.shape[0] - tile.y - tile.height
    canvas[top:top + tile.height, tile.x:tile.x + tile.width] = pixels

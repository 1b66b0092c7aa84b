"""Stage 3, primitive assembly: the vertex sequence cut into points, lines or triangles, as GL does."""

from __future__ import annotations

import numpy as np

from pipeline.errors import InputError
from pipeline.gl.stages.records import Primitives, ShadedVertices

MODES = ("points", "lines", "line_strip", "line_loop", "triangles", "triangle_strip", "triangle_fan")


def assemble(shaded: ShadedVertices, mode: str) -> Primitives:
    """Primitives of ``mode`` over the draw's vertex sequence; incomplete trailing primitives are dropped."""
    e = shaded.elements
    n = len(e)
    if mode == "points":
        v = e[:, None]
    elif mode == "lines":
        v = e[: n - n % 2].reshape(-1, 2)
    elif mode == "line_strip":
        v = np.stack([e[:-1], e[1:]], axis=1) if n >= 2 else np.zeros((0, 2), np.int64)
    elif mode == "line_loop":
        v = np.stack([e, np.roll(e, -1)], axis=1) if n >= 2 else np.zeros((0, 2), np.int64)
    elif mode == "triangles":
        v = e[: n - n % 3].reshape(-1, 3)
    elif mode == "triangle_strip":
        # GL keeps the winding: triangle i is (i, i+1, i+2) for even i, (i+1, i, i+2) for odd i,
        # so the provoking (last) vertex is always i + 2.
        i = np.arange(max(n - 2, 0))
        odd = (i % 2).astype(bool)
        v = np.stack([np.where(odd, e[i + 1], e[i]) if n >= 3 else i,
                      np.where(odd, e[i], e[i + 1]) if n >= 3 else i, e[i + 2] if n >= 3 else i], axis=1)
    elif mode == "triangle_fan":
        i = np.arange(1, max(n - 1, 1))
        v = np.stack([np.full(len(i), e[0] if n else 0), e[i], e[i + 1]], axis=1) if n >= 3 \
            else np.zeros((0, 3), np.int64)
    else:
        raise InputError(f"mode must be one of {', '.join(MODES)}, got {mode!r}")
    kind = "points" if mode == "points" else "lines" if mode.startswith("line") else "triangles"
    return Primitives(kind, v.astype(np.int64).reshape(-1, {"points": 1, "lines": 2, "triangles": 3}[kind]),
                      np.arange(len(v), dtype=np.int64))

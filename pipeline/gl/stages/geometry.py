"""The geometry stages in front of the vertex shader: model -> world -> view -> clip space.

A vertex shader computes these as ``mP * (mV * (mM * v))``; for a draw
whose matrices are known (a scene's object) this module does the same
products in NumPy, so every space has its own array to look at, next to
the shader's own gl_Position. The arithmetic is GL's: float32, each output
component the sum of the columns weighted by the vector's components in
order, as the executor and Mesa evaluate a matrix times a vector.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from pipeline.gl.stages.records import GeometryVertices


def transform_points(m: ArrayLike, v: np.ndarray) -> np.ndarray:
    """(4, 4) matrix times (N, 4) points, in float32: out[:, r] = sum over c, in order, of m[r, c] v[:, c]."""
    m = np.asarray(m, np.float32)
    out = np.empty((len(v), 4), np.float32)
    for r in range(4):
        row = m[r, 0] * v[:, 0]
        for c in range(1, 4):
            row = row + m[r, c] * v[:, c]
        out[:, r] = row
    return out


def model_to_clip(pos_model: ArrayLike, model: ArrayLike, view: ArrayLike,
                  projection: ArrayLike) -> GeometryVertices:
    """Positions (N, 3) or (N, 4) in model space through mM, mV and mP, one space after another."""
    p = np.asarray(pos_model, np.float32)
    if p.shape[-1] == 3:
        p = np.concatenate([p, np.ones((len(p), 1), np.float32)], axis=1)
    world = transform_points(model, p)
    view_space = transform_points(view, world)
    clip = transform_points(projection, view_space)
    return GeometryVertices(pos_model=p, pos_world=world, pos_view=view_space, pos_clip=clip,
                            model=np.asarray(model, np.float32), view=np.asarray(view, np.float32),
                            projection=np.asarray(projection, np.float32))

"""Each object's vertices in every coordinate space, with its primitives and the camera's frustum, for the page's
3D view.

The positions are the traced records' own arrays (``GeometryVertices`` for
model, world, view and clip space; NDC and window coordinates by the draw's
own float32 divide and viewport transform, per vertex, as
:func:`pipeline.debug.steps.vertex` shows them), rounded to :data:`DECIMALS`
decimals for the picture (a vertex's exact numbers are its journey's). A big
mesh sends at most :data:`MOST_PRIMITIVES` of its primitives (evenly spread)
and only the vertices they use, so a 100k-triangle sphere is a few
megabytes, not twenty.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from pipeline.debug.pictures import FRUSTUM_EDGES, frustum_corners
from pipeline.gl.stages.viewport import clip_to_window
from pipeline.scene.frame import Frame
from pipeline.serve.plain import plain

SPACES = ("model", "world", "view", "clip", "ndc", "window")
MOST_PRIMITIVES = 8000
DECIMALS = 5


def _positions(trace: Any, rows: np.ndarray) -> dict[str, np.ndarray]:
    g = trace.geometry
    clip = trace.shaded.pos_clip[rows].astype(np.float32)
    ndc = np.full((len(rows), 3), np.nan, np.float32)
    window = np.full((len(rows), 3), np.nan, np.float32)
    ahead = clip[:, 3] > 0                      # w <= 0: behind the eye, no NDC (only the clipper helps)
    if ahead.any():
        ndc[ahead], window[ahead] = clip_to_window(clip[ahead], trace.state.viewport, trace.state.depth_range)
    return {"model": g.pos_model[rows, :3], "world": g.pos_world[rows, :3], "view": g.pos_view[rows, :3],
            "clip": clip[:, :3], "ndc": ndc, "window": window}


def object_spaces(frame: Frame, index: int) -> dict[str, Any]:
    """Object ``index``'s vertices (rows of its traced records, with their gl_VertexID) in every space, its
    primitives as rows into them (with their gl_PrimitiveID), and whether some were left out."""
    trace = frame.objects[index].trace
    faces = trace.primitives.vertices
    ids = trace.primitives.primitive_id
    shown = np.arange(len(faces))
    if len(faces) > MOST_PRIMITIVES:
        shown = np.linspace(0, len(faces) - 1, MOST_PRIMITIVES).astype(np.int64)
    rows, local = np.unique(faces[shown], return_inverse=True)
    return {"object": index, "name": frame.objects[index].name, "mode": trace.primitives.mode,
            "vertex_id": plain(trace.vertices.vertex_id[rows]), "primitive_id": plain(ids[shown]),
            "faces": plain(local.reshape(len(shown), -1)), "primitives": len(faces), "left_out": len(faces) - len(shown),
            "positions": {space: plain(np.round(p.astype(np.float64), DECIMALS))
                          for space, p in _positions(trace, rows).items()}}


def camera(frame: Frame) -> dict[str, Any]:
    """The camera's frustum in world and view space (cut a little beyond the farthest vertex, as the stage
    pictures draw it), its edges, the viewport and the depth range."""
    g = frame.objects[0].trace.geometry
    depth = 1.2 * max(float((-o.trace.geometry.pos_view[:, 2]).max()) for o in frame.objects)
    state = frame.objects[0].trace.state
    return {"frustum": {"world": plain(frustum_corners(g.projection.astype(np.float64), depth, g.view.astype(np.float64))),
                        "view": plain(frustum_corners(g.projection.astype(np.float64), depth))},
            "edges": [list(e) for e in FRUSTUM_EDGES], "viewport": plain(state.viewport),
            "depth_range": plain(state.depth_range), "spaces": list(SPACES)}

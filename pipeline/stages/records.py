"""The typed records that flow from one pipeline stage to the next.

Every field is a NumPy array (or a dict of them) with its shape in the
comment; names carry their coordinate space. Stop in a debugger between two
stages and each record holds everything that stage produced.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

Varyings = dict[str, np.ndarray]


@dataclass(frozen=True)
class Vertices:
    """After vertex fetch: the attributes of each vertex the draw uses, once each."""

    attributes: dict[str, np.ndarray]   # name -> (N, ...) per fetched vertex
    vertex_id: np.ndarray               # (N,) gl_VertexID: the index the vertex was fetched with
    elements: np.ndarray                # (M,) the draw's vertex sequence, as rows of the arrays above


@dataclass(frozen=True)
class ShadedVertices:
    """After the vertex shader: clip-space position and output varyings per vertex."""

    pos_clip: np.ndarray                # (N, 4) float32
    varyings: Varyings                  # name -> (N, ...)
    elements: np.ndarray                # (M,) as in Vertices


@dataclass(frozen=True)
class Primitives:
    """After primitive assembly: each primitive's vertices (rows of ShadedVertices)."""

    mode: str                           # "triangles" for every triangle mode, "lines", "points"
    vertices: np.ndarray                # (P, k) with k = 3, 2 or 1
    primitive_id: np.ndarray            # (P,) gl_PrimitiveID, in draw order


@dataclass(frozen=True)
class ClipTriangles:
    """Triangles in homogeneous clip space, after clipping against the view volume."""

    pos_clip: np.ndarray                # (T, 3, 4) float32
    varyings: Varyings                  # name -> (T, 3, ...)
    primitive_id: np.ndarray            # (T,) the primitive each came from
    provoking: Varyings                 # name -> (T, ...) flat varyings: the provoking (last) vertex's value
    dropped_nonfinite: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))  # primitive ids
    clipper_made: np.ndarray | None = None  # (T, 3) bool: vertex made by the clipper (None: no such vertex)


@dataclass(frozen=True)
class NDCTriangles:
    """After the perspective divide: normalised device coordinates and 1/w."""

    pos_ndc: np.ndarray                 # (T, 3, 3) float32, in [-1, 1] inside the view volume
    inv_w: np.ndarray                   # (T, 3) float32, 1 / w_clip
    source: ClipTriangles


@dataclass(frozen=True)
class WindowTriangles:
    """After the viewport transform (and culling): window coordinates, facing, area."""

    pos_window: np.ndarray              # (T, 3, 3) float32: x, y in pixels (y up), z in the depth range
    inv_w: np.ndarray                   # (T, 3) float32
    front_facing: np.ndarray            # (T,) bool
    varyings: Varyings                  # name -> (T, 3, ...)
    provoking: Varyings                 # name -> (T, ...)
    primitive_id: np.ndarray            # (T,)
    culled: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))   # primitive ids culled here
    pos_fixed: np.ndarray | None = None  # (T, 3, 2) int64 x, y on the rasteriser's 1/256 grid (set by cull)


@dataclass(frozen=True)
class Coverage:
    """After rasterisation: one entry per covered pixel centre, grouped by triangle in draw order."""

    triangle: np.ndarray                # (F,) row of the WindowTriangles rasterised
    x: np.ndarray                       # (F,) int32 pixel column
    y: np.ndarray                       # (F,) int32 pixel row (0 at the bottom)


@dataclass(frozen=True)
class Fragments:
    """Interpolated fragment shader inputs, one row per covered pixel."""

    x: np.ndarray                       # (F,) int32
    y: np.ndarray                       # (F,) int32
    depth: np.ndarray                   # (F,) float32 window z
    inv_w: np.ndarray                   # (F,) float32 1/w_clip, interpolated linearly in window space
    front_facing: np.ndarray            # (F,) bool
    primitive_id: np.ndarray            # (F,)
    varyings: Varyings                  # name -> (F, ...)

    @property
    def frag_coord(self) -> np.ndarray:
        """(F, 4) float32 gl_FragCoord: x + 0.5, y + 0.5, z, 1/w (built when asked for)."""
        out = np.empty((len(self.x), 4), np.float32)
        out[:, 0] = self.x + np.float32(0.5)
        out[:, 1] = self.y + np.float32(0.5)
        out[:, 2] = self.depth
        out[:, 3] = self.inv_w
        return out


@dataclass(frozen=True)
class ShadedFragments:
    """After the fragment shader: colour outputs, depth, and which fragments were discarded."""

    fragments: Fragments
    color: np.ndarray                   # (F, 4) float32, output location 0
    depth: np.ndarray                   # (F,) float32, gl_FragDepth or the interpolated z
    discarded: np.ndarray               # (F,) bool

"""The typed records that flow from one pipeline stage to the next.

Every field is a NumPy array (or a dict of them) with its shape in the
comment; names carry their coordinate space. Stop in a debugger between two
stages and each record holds everything that stage produced.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields

import numpy as np

Varyings = dict[str, np.ndarray]


class Record:
    """Base of the records: ``repr()`` is one line per field with its shape and type, not the arrays."""

    def __repr__(self) -> str:
        parts = []
        for f in fields(self):  # type: ignore[arg-type]
            value = getattr(self, f.name)
            if isinstance(value, np.ndarray):
                parts.append(f"{f.name}={value.shape} {value.dtype}")
            elif isinstance(value, dict):
                parts.append(f"{f.name}={{{', '.join(f'{k}: {np.shape(v)}' for k, v in value.items())}}}")
            elif isinstance(value, Record):
                parts.append(f"{f.name}={type(value).__name__}(...)")
            elif value is not None:
                parts.append(f"{f.name}={value!r}")
        return f"{type(self).__name__}(" + ", ".join(parts) + ")"


@dataclass(frozen=True, repr=False)
class Vertices(Record):
    """After vertex fetch: the attributes of each vertex the draw uses, once each."""

    attributes: dict[str, np.ndarray]   # name -> (N, ...) per fetched vertex (of each instance)
    vertex_id: np.ndarray               # (N,) gl_VertexID: the index the vertex was fetched with (base vertex added)
    elements: np.ndarray                # (M,) the draw's vertex sequence, as rows of the arrays above
    runs: np.ndarray = field(default_factory=lambda: np.zeros(1, np.int64))   # (R,) where each run of elements
                                        # starts: an instance, a draw of a multi-draw, a primitive restart
    instance_id: np.ndarray | None = None   # (N,) gl_InstanceID of each row (None: all 0)


@dataclass(frozen=True, repr=False)
class GeometryVertices(Record):
    """Each fetched vertex in every space before clip space, where the draw's matrices are known.

    Rows line up with :class:`Vertices`; ``pos_clip`` is what the matrices
    give, to read next to the vertex shader's own gl_Position.
    """

    pos_model: np.ndarray               # (N, 4) float32, w = 1
    pos_world: np.ndarray               # (N, 4) float32, mM * model
    pos_view: np.ndarray                # (N, 4) float32, mV * world; the camera at the origin looking down -z
    pos_clip: np.ndarray                # (N, 4) float32, mP * view
    model: np.ndarray                   # (4, 4) float32 mM, m[row, col]
    view: np.ndarray                    # (4, 4) float32 mV
    projection: np.ndarray              # (4, 4) float32 mP


@dataclass(frozen=True, repr=False)
class ShadedVertices(Record):
    """After the vertex shader: clip-space position and output varyings per vertex."""

    pos_clip: np.ndarray                # (N, 4) float32
    varyings: Varyings                  # name -> (N, ...)
    elements: np.ndarray                # (M,) as in Vertices
    point_size: np.ndarray | None = None  # (N,) float32 gl_PointSize, where the shader writes it
    runs: np.ndarray = field(default_factory=lambda: np.zeros(1, np.int64))   # (R,) as in Vertices
    instance_id: np.ndarray | None = None   # (N,) as in Vertices


@dataclass(frozen=True, repr=False)
class Primitives(Record):
    """After primitive assembly: each primitive's vertices (rows of ShadedVertices)."""

    mode: str                           # "triangles" for every triangle mode, "lines", "points"
    vertices: np.ndarray                # (P, k) with k = 3, 2 or 1, the provoking vertex first or last
    primitive_id: np.ndarray            # (P,) the primitive's number in the draw, in draw order (every record
                                        # after this one names primitives by it)
    instance_id: np.ndarray | None = None   # (P,) gl_InstanceID of the primitive (None: all 0)
    gl_primitive_id: np.ndarray | None = None   # (P,) gl_PrimitiveID: counts from 0 in each instance (None:
                                        # primitive_id, a draw of one instance)
    layer: np.ndarray | None = None     # (P,) int32 the framebuffer layer each is drawn into, from a geometry
                                        # shader's gl_Layer (None: layer 0; pipeline.gl.stages.layers)


@dataclass(frozen=True, repr=False)
class GeometryShaded(Record):
    """After the geometry shader: the vertices each input primitive's invocations emitted, invocation after
    invocation and each in the order it emitted them, and the strips they make (a strip ends at
    EndPrimitive() and at the end of the invocation)."""

    output: str                         # the shader's output primitive: "points", "line_strip", "triangle_strip"
    pos_clip: np.ndarray                # (M, 4) float32 gl_Position of each emitted vertex
    varyings: Varyings                  # name -> (M, ...) the shader's outputs
    strip_starts: np.ndarray            # (S,) the row where each strip starts
    primitive: np.ndarray               # (M,) the input primitive (a row of ``source``) that emitted it
    invocation: np.ndarray              # (M,) int32 gl_InvocationID of the invocation that emitted it
    source: Primitives                  # the primitives the shader ran on, from primitive assembly
    emitted: np.ndarray                 # (P, K) the vertices each input primitive's K invocations emitted
    point_size: np.ndarray | None = None       # (M,) float32 gl_PointSize
    gl_primitive_id: np.ndarray | None = None  # (M,) int32 gl_PrimitiveID written (None: the shader does not)
    layer: np.ndarray | None = None            # (M,) int32 gl_Layer written (None: the shader does not)


@dataclass(frozen=True, repr=False)
class ClipPrimitives(Record):
    """Primitives in homogeneous clip space, after clipping against the view volume.

    ``k`` vertices each: 3 for triangles, 2 for lines, 1 for points.
    """

    pos_clip: np.ndarray                # (T, k, 4) float32
    varyings: Varyings                  # name -> (T, k, ...)
    primitive_id: np.ndarray            # (T,) the primitive each came from
    provoking: Varyings                 # name -> (T, ...) flat varyings: the provoking (last) vertex's value
    dropped_nonfinite: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))  # primitive ids
    clipper_made: np.ndarray | None = None  # (T, k) bool: vertex made by the clipper (None: no such vertex)
    point_size: np.ndarray | None = None  # (T,) points only: gl_PointSize, where the shader writes it
    edges: np.ndarray | None = None     # (T, 3) bool, triangles in polygon mode line or point: edge k (vertex k
                                        # to k + 1) is an edge of the primitive, and vertex k one of its vertices


@dataclass(frozen=True, repr=False)
class NDCPrimitives(Record):
    """After the perspective divide: normalised device coordinates and 1/w."""

    pos_ndc: np.ndarray                 # (T, k, 3) float32, in [-1, 1] inside the view volume
    inv_w: np.ndarray                   # (T, k) float32, 1 / w_clip
    source: ClipPrimitives


@dataclass(frozen=True, repr=False)
class WindowPrimitives(Record):
    """After the viewport transform: window coordinates and facing, k vertices per primitive.

    What the rasteriser takes is triangles (k = 3): after culling for
    triangles, and the two triangles covering each point's square or each
    line's parallelogram for those (``pipeline.gl.stages.setup``).
    """

    pos_window: np.ndarray              # (T, k, 3) float32: x, y in pixels (y up), z in the depth range
    inv_w: np.ndarray                   # (T, k) float32
    front_facing: np.ndarray            # (T,) bool
    varyings: Varyings                  # name -> (T, k, ...)
    provoking: Varyings                 # name -> (T, ...)
    primitive_id: np.ndarray            # (T,)
    culled: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))   # primitive ids culled here
    pos_fixed: np.ndarray | None = None  # (T, 3, 2) int64 x, y on the rasteriser's 1/256 grid (set by cull or setup)
    point_coord: np.ndarray | None = None  # (T, 2, 3) float32 planes (a0, dadx, dady) of gl_PointCoord, times 1/w
    planes: np.ndarray | None = None    # (3, P, T) float32 planes (a0, dadx, dady): lines', or set up once for a draw in pieces
    edges: np.ndarray | None = None     # (T, 3) bool: ClipPrimitives.edges, through culling (polygon mode)
    depth_offset: np.ndarray | None = None   # (T,) float32 glPolygonOffset's offset, added to each fragment's z
    bins: np.ndarray | None = None      # (T, 4) int64 a multisampled line's bounding box in pixels (x0, y0, x1, y1
    #                                     inclusive), by which llvmpipe bins it into tiles (pipeline.gl.stages.multisample)


@dataclass(frozen=True, repr=False)
class Spans(Record):
    """Inside rasterisation: what each triangle covers on each of its rows, the columns lo to hi
    (none where lo > hi), rows grouped by triangle in draw order and rising within each."""

    triangle: np.ndarray                # (R,) int64 row of the WindowPrimitives rasterised
    y: np.ndarray                       # (R,) int64 pixel row
    lo: np.ndarray                      # (R,) int64 first covered column
    hi: np.ndarray                      # (R,) int64 last covered column


@dataclass(frozen=True, repr=False)
class Coverage(Record):
    """After rasterisation: one entry per covered pixel centre, grouped by triangle in draw order."""

    triangle: np.ndarray                # (F,) row of the WindowPrimitives rasterised
    x: np.ndarray                       # (F,) int32 pixel column
    y: np.ndarray                       # (F,) int32 pixel row (0 at the bottom)


@dataclass(frozen=True, repr=False)
class Fragments(Record):
    """Interpolated fragment shader inputs, one row per covered pixel."""

    x: np.ndarray                       # (F,) int32
    y: np.ndarray                       # (F,) int32
    depth: np.ndarray | None            # (F,) float32 window z; None in a draw that reads none (trace=False,
                                        # no depth test, no gl_FragCoord)
    inv_w: np.ndarray                   # (F,) float32 1/w_clip, interpolated linearly in window space
    front_facing: np.ndarray            # (F,) bool
    primitive_id: np.ndarray            # (F,)
    varyings: Varyings                  # name -> (F, ...)
    point_coord: np.ndarray | None = None  # (F, 2) float32 gl_PointCoord, points only
    helper: np.ndarray | None = None    # (F,) bool, in 2x2 quads (pipeline.gl.stages.quads): not covered, never written
    # Into a multisampled framebuffer (pipeline.gl.stages.multisample): the samples the triangle covers (bit s:
    # sample s) and the window z at each sample.
    sample_mask: np.ndarray | None = None   # (F,) uint8
    sample_depth: np.ndarray | None = None  # (S, F) float32
    sample_id: np.ndarray | None = None     # (F,) int32 per-sample shading: the sample each fragment is,
    sample_position: np.ndarray | None = None   # (F, 2) float32 and its position in the pixel

    @property
    def frag_coord(self) -> np.ndarray:
        """(F, 4) float32 gl_FragCoord: x + 0.5, y + 0.5 (per-sample shading: the sample's position), z, 1/w
        (built when asked for)."""
        out = np.empty((len(self.x), 4), np.float32)
        at = np.float32(0.5) if self.sample_position is None else self.sample_position
        out[:, 0] = self.x + (at if self.sample_position is None else at[:, 0])
        out[:, 1] = self.y + (at if self.sample_position is None else at[:, 1])
        out[:, 2] = self.depth
        out[:, 3] = self.inv_w
        return out


@dataclass(frozen=True, repr=False)
class ShadedFragments(Record):
    """After the fragment shader: colour outputs, depth, and which fragments were discarded."""

    fragments: Fragments
    color: np.ndarray                   # (F, 4) float32, output location 0
    depth: np.ndarray | None            # (F,) float32, gl_FragDepth or the interpolated z (if made)
    discarded: np.ndarray               # (F,) bool
    source: np.ndarray | None = None    # (F,) rows of the chunk's Fragments these were shaded from (set in traces)
    # Location -> (F, 4) of every colour output, of its type (float32, int32, uint32), when the shader has several
    # or an integer one (for several colour attachments and integer formats); None otherwise.
    outputs: dict[int, np.ndarray] | None = None
    sample_mask: np.ndarray | None = None   # (F,) int64 gl_SampleMask[0], where the shader writes it

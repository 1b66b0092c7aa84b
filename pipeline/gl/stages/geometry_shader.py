"""The geometry shader, between primitive assembly and clipping (GL 3.2's optional stage).

The shader runs once per assembled primitive (``layout(invocations = K)``: K times), all of them at
once in the executor (:mod:`pipeline.glsl.executor.geometry`), reading each vertex shader output as
an array over the primitive's vertices, in the order assembly gives them (the provoking vertex last).
The vertices it emits are then assembled again, strip by strip, into points, lines or triangles with
the same rules as a draw's strips (:mod:`pipeline.gl.stages.assembly`: a triangle strip's odd
triangles keep the winding), an incomplete strip dropped. Each output primitive's gl_PrimitiveID is
the value the shader wrote at its provoking vertex, 0 where the shader writes none (as llvmpipe's
fragments read it), and so is its gl_Layer, the layer of a layered framebuffer it is drawn into
(:mod:`pipeline.gl.stages.layers`; GL lets the implementation pick the vertex, llvmpipe takes the
provoking one, measured); the records after this stage name the output primitives 0, 1, ... in order.

A draw's mode must give the primitives the shader takes, or GL refuses the draw
(GL_INVALID_OPERATION): points for ``points``; lines, line strips and loops for ``lines``;
triangles, strips and fans for ``triangles``; ``lines_adjacency`` and ``line_strip_adjacency``
for ``lines_adjacency``, ``triangles_adjacency`` and ``triangle_strip_adjacency`` for
``triangles_adjacency``. A draw of an
adjacency mode without a geometry shader is not modelled (GL draws its lines or triangles, the
neighbours unused): a named error.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from pipeline.errors import InputError
from pipeline.gl.stages.assembly import ADJACENCY, assemble
from pipeline.gl.stages.records import GeometryShaded, Primitives, ShadedVertices
from pipeline.glsl import Shader
from pipeline.glsl.frontend.interface import Slot

# The draw modes each input primitive of a geometry shader accepts (GL 4.6, 11.3.1).
ACCEPTED_MODES = {"points": ("points",), "lines": ("lines", "line_strip", "line_loop"),
                  "triangles": ("triangles", "triangle_strip", "triangle_fan"),
                  "lines_adjacency": ("lines_adjacency", "line_strip_adjacency"),
                  "triangles_adjacency": ("triangles_adjacency", "triangle_strip_adjacency")}


def check_draw_mode(shader: Shader | None, mode: str) -> None:
    """Refuse a draw whose mode does not make the geometry shader's input primitives (``shader`` None: the
    program has none, which an adjacency mode needs here)."""
    if shader is None:
        if mode in ADJACENCY:
            raise InputError(f"mode {mode!r} without a geometry shader is not modelled here (GL would draw its "
                             "lines or triangles, the neighbours unused): give the Program a geometry shader")
        return
    taken = shader.layout.input                       # type: ignore[union-attr]
    if mode not in ACCEPTED_MODES[taken]:
        modes = ", ".join(ACCEPTED_MODES[taken])
        raise InputError(f"{shader.source.name}: the geometry shader takes {taken} (layout({taken}) in), which "
                         f"a draw of mode {mode!r} does not make (GL_INVALID_OPERATION); it takes {modes}")


def shade_geometry(shaded: ShadedVertices, primitives: Primitives, shader: Shader, uniforms: Mapping[str, Any],
                   engine: str = "numpy", unwritten: Mapping[str, Slot] | None = None) -> GeometryShaded:
    """Run ``shader`` on every primitive (module docstring). ``unwritten`` are the fragment shader's inputs
    no stage writes: varyings of zeros, as for the vertex shader (:func:`pipeline.gl.stages.vertex.shade_vertices`)."""
    corners = primitives.vertices                     # (P, V) rows of ``shaded``
    reads = shader.interface.inputs
    inputs = {name: shaded.varyings[name][corners] for name, slot in reads.items() if not slot.builtin}
    builtins: dict[str, np.ndarray] = {"gl_Position": shaded.pos_clip[corners]} if "gl_Position" in reads else {}
    if "gl_PointSize" in reads and shaded.point_size is not None:
        builtins["gl_PointSize"] = shaded.point_size[corners]
    if "gl_ClipDistance" in reads and "gl_ClipDistance" in shaded.varyings:
        written = shaded.varyings["gl_ClipDistance"][corners]
        size = reads["gl_ClipDistance"].shape[-1]
        builtins["gl_ClipDistance"] = np.pad(written, ((0, 0), (0, 0), (0, max(size - written.shape[-1], 0))))
    if "gl_PrimitiveIDIn" in reads:
        ids = primitives.primitive_id if primitives.gl_primitive_id is None else primitives.gl_primitive_id
        builtins["gl_PrimitiveIDIn"] = np.asarray(ids, np.int32)
    out = shader.run(inputs, uniforms, builtins=builtins, count=len(corners), engine=engine)
    m = len(out["gl_Position"])
    varyings = {name: out[name] for name, slot in shader.interface.outputs.items() if slot.builtin is None}
    if shader.writes("gl_ClipDistance"):
        varyings["gl_ClipDistance"] = out["gl_ClipDistance"]
    for name, slot in (unwritten or {}).items():
        varyings[name] = np.zeros((m,) + slot.shape, slot.dtype)
    return GeometryShaded(shader.layout.output, np.asarray(out["gl_Position"], np.float32), varyings,  # type: ignore[union-attr]
                          out.strip_starts, out.primitive, out.invocation, primitives, out.emitted,
                          np.asarray(out["gl_PointSize"], np.float32).reshape(-1) if "gl_PointSize" in out else None,
                          out["gl_PrimitiveID"] if shader.writes("gl_PrimitiveID") else None,
                          np.asarray(out["gl_Layer"], np.int32) if shader.writes("gl_Layer") else None)


def geometry_primitives(emitted: GeometryShaded, provoking_vertex: str = "last") -> tuple[ShadedVertices, Primitives]:
    """The emitted vertices as vertices and primitives: each strip assembled on its own (module docstring);
    the output primitives numbered 0, 1, ... (each piece of a big draw from 0: the records after it are
    the piece's)."""
    m = len(emitted.pos_clip)
    vertices = ShadedVertices(emitted.pos_clip, emitted.varyings, np.arange(m, dtype=np.int64), emitted.point_size,
                              emitted.strip_starts if m else np.zeros(1, np.int64))
    primitives = assemble(vertices, emitted.output, provoking_vertex)
    corners = primitives.vertices
    provoking = corners[:, 0 if provoking_vertex == "first" else -1] if len(corners) else np.zeros(0, np.int64)
    ids = (np.zeros(len(corners), np.int32) if emitted.gl_primitive_id is None
           else np.asarray(emitted.gl_primitive_id, np.int32)[provoking])
    layer = None if emitted.layer is None else emitted.layer[provoking]
    return vertices, Primitives(primitives.mode, corners, primitives.primitive_id, gl_primitive_id=ids, layer=layer)

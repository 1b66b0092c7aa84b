"""Stage 2, the vertex shader: the GLSL executor over every fetched vertex (of every instance) at once, or over
those of one piece of a big draw (:data:`pipeline.gl.draw.CHUNK_PRIMITIVES`)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from pipeline.gl.stages.records import ShadedVertices, Vertices
from pipeline.glsl import Shader
from pipeline.glsl.frontend.interface import Slot


def shade_vertices(vertices: Vertices, shader: Shader, uniforms: Mapping[str, Any],
                   engine: str = "numpy", unwritten: Mapping[str, Slot] | None = None) -> ShadedVertices:
    """Run ``shader`` on every vertex (``engine`` "compiled": its native kernel where it has one); keep
    gl_Position, gl_PointSize, the user outputs and gl_ClipDistance (as a varying: the clipper reads it,
    and a fragment shader may). ``unwritten`` are the fragment shader's inputs no stage writes: varyings
    of zeros, which is what llvmpipe's fragments read."""
    inputs = {name: a for name, a in vertices.attributes.items()
              if name in shader.interface.inputs and not shader.interface.inputs[name].builtin}
    out = shader.run(inputs, uniforms, builtins=vertex_builtins(vertices, shader), count=len(vertices.vertex_id),
                     engine=engine)
    varyings = {name: out[name] for name, slot in shader.interface.outputs.items() if slot.builtin is None}
    if shader.writes("gl_ClipDistance"):
        varyings["gl_ClipDistance"] = out["gl_ClipDistance"]
    for name, slot in (unwritten or {}).items():
        varyings[name] = np.zeros((len(vertices.vertex_id),) + slot.shape, slot.dtype)
    point_size = np.asarray(out["gl_PointSize"], np.float32).reshape(-1) if "gl_PointSize" in out else None
    return ShadedVertices(np.asarray(out["gl_Position"], dtype=np.float32), varyings, vertices.elements, point_size,
                          vertices.runs, vertices.instance_id)


def vertex_builtins(vertices: Vertices, shader: Shader) -> dict[str, np.ndarray]:
    """gl_VertexID (the index, base vertex added) and gl_InstanceID (without the base instance, as GL has it)
    of each fetched row, for the built-ins the shader reads."""
    reads = shader.interface.inputs
    builtins = {"gl_VertexID": vertices.vertex_id} if "gl_VertexID" in reads else {}
    if "gl_InstanceID" in reads:
        builtins["gl_InstanceID"] = (vertices.instance_id if vertices.instance_id is not None
                                     else np.zeros(len(vertices.vertex_id), np.int32))
    return builtins

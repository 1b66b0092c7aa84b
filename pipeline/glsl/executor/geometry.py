"""A geometry shader's OpEmitVertex and OpEndPrimitive, over all its invocations at once.

Each invocation (one input primitive, or one of its ``layout(invocations = K)``) builds its own list of
output vertices. The executor runs every invocation side by side, so an OpEmitVertex is reached by the
lanes in its block's mask together: each time, those lanes' output variables are kept as they are then
(values are never changed in place, so keeping them costs no copy), with the lanes' strip numbers (how
many OpEndPrimitive each had run before). An invocation that has emitted ``OutputVertices`` (the
shader's ``max_vertices``) emits no more, as llvmpipe masks such emits off. The vertices are put in
order, invocation after invocation and each in the order it emitted them, by
:meth:`pipeline.glsl.shader.Shader.run`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pipeline.glsl.executor.values import Mask, Value
from pipeline.glsl.frontend.module import Module

# SPIR-V execution modes of a geometry shader: its input primitive and output primitive, by GLSL's names.
INPUT_PRIMITIVES = {"InputPoints": "points", "InputLines": "lines", "InputLinesAdjacency": "lines_adjacency",
                    "Triangles": "triangles", "InputTrianglesAdjacency": "triangles_adjacency"}
OUTPUT_PRIMITIVES = {"OutputPoints": "points", "OutputLineStrip": "line_strip",
                     "OutputTriangleStrip": "triangle_strip"}
# The vertices of each input primitive, which the shader's input arrays hold.
INPUT_VERTICES = {"points": 1, "lines": 2, "lines_adjacency": 4, "triangles": 3, "triangles_adjacency": 6}


@dataclass(frozen=True)
class GeometryLayout:
    """A geometry shader's layout qualifiers, from its execution modes."""

    input: str              # points, lines, lines_adjacency, triangles, triangles_adjacency
    output: str             # points, line_strip, triangle_strip
    max_vertices: int       # layout(max_vertices = N)
    invocations: int = 1    # layout(invocations = K)

    @property
    def input_vertices(self) -> int:
        """The length of the shader's input arrays: the vertices of one input primitive."""
        return INPUT_VERTICES[self.input]


def geometry_layout(module: Module) -> GeometryLayout:
    """The layout of a module whose execution model is Geometry."""
    modes = module.execution_modes
    given = [INPUT_PRIMITIVES[m] for m in modes if m in INPUT_PRIMITIVES]
    made = [OUTPUT_PRIMITIVES[m] for m in modes if m in OUTPUT_PRIMITIVES]
    return GeometryLayout(given[0] if given else "points", made[0] if made else "points",
                          int(modes.get("OutputVertices", [0])[0]), int(modes.get("Invocations", [1])[0]))


@dataclass
class Emissions:
    """What the lanes emitted so far: one event per OpEmitVertex reached, in execution order."""

    lanes: int
    max_vertices: int
    outputs: tuple[int, ...]                 # the ids of the module's Output variables
    emitted: np.ndarray = field(init=False)  # (lanes,) vertices emitted by each lane
    strip: np.ndarray = field(init=False)    # (lanes,) OpEndPrimitive run by each lane
    events: list[tuple[np.ndarray, dict[int, Value], np.ndarray]] = field(default_factory=list)
                                             # (lanes that emitted (lanes,) bool, outputs by id, their strips)

    def __post_init__(self) -> None:
        self.emitted = np.zeros(self.lanes, np.int64)
        self.strip = np.zeros(self.lanes, np.int64)

    def emit(self, globals_: dict[int, list], mask: Mask) -> None:
        """OpEmitVertex for the lanes in ``mask`` that have room left under max_vertices."""
        lanes = (np.ones(self.lanes, bool) if mask is None else np.broadcast_to(mask, (self.lanes,)).copy()) \
            & (self.emitted < self.max_vertices)
        if not lanes.any():
            return
        self.events.append((lanes, {vid: globals_[vid][0] for vid in self.outputs}, self.strip.copy()))
        self.emitted += lanes

    def end_primitive(self, mask: Mask) -> None:
        """OpEndPrimitive for the lanes in ``mask``: their next vertex starts a new strip."""
        self.strip += True if mask is None else np.broadcast_to(mask, (self.lanes,))


def _emit_vertex(ex: Any, inst, values, mask, rtype):
    ex.emissions.emit(ex.globals, _and_alive(mask, ex.alive))


def _end_primitive(ex: Any, inst, values, mask, rtype):
    ex.emissions.end_primitive(_and_alive(mask, ex.alive))


def _and_alive(mask: Mask, alive: Mask) -> Mask:
    if mask is None:
        return alive
    return mask if alive is None else mask & alive


HANDLERS = {"OpEmitVertex": _emit_vertex, "OpEndPrimitive": _end_primitive}

"""GL's drawing commands as the reference draw issues them, through raw GL calls moderngl does not wrap.

One draw call of :class:`~pipeline.gl.draw.DrawCall` becomes the one GL
command that takes all its parameters: glDrawArraysInstancedBaseInstance or
glDrawElementsInstancedBaseVertexBaseInstance (GL 4.2, which llvmpipe has;
with one instance and no bases they are glDrawArrays and glDrawElements),
or, for a multi-draw, glMultiDrawArrays or glMultiDrawElementsBaseVertex.
Around it: glVertexAttribDivisor for instanced arrays, glProvokingVertex, glPolygonMode,
and GL_PRIMITIVE_RESTART (glPrimitiveRestartIndex) or
GL_PRIMITIVE_RESTART_FIXED_INDEX.
"""

from __future__ import annotations

import ctypes
from collections.abc import Mapping, Sequence

import moderngl
import numpy as np

from pipeline.gl.stages.fetch import index_type
from pipeline.gl.state import RenderState
from pipeline.glsl import Shader
from pipeline.reference.context import gl_calls

_MODES = {"points": 0x0000, "lines": 0x0001, "line_loop": 0x0002, "line_strip": 0x0003, "triangles": 0x0004,
          "triangle_strip": 0x0005, "triangle_fan": 0x0006, "lines_adjacency": 0x000A, "line_strip_adjacency": 0x000B,
          "triangles_adjacency": 0x000C, "triangle_strip_adjacency": 0x000D}
_INDEX_TYPES = {np.dtype(np.uint8): 0x1401, np.dtype(np.uint16): 0x1403, np.dtype(np.uint32): 0x1405}
_PRIMITIVE_RESTART, _PRIMITIVE_RESTART_FIXED_INDEX = 0x8F9D, 0x8D69
_FIRST_VERTEX_CONVENTION, _LAST_VERTEX_CONVENTION = 0x8E4D, 0x8E4E
_FRONT_AND_BACK = 0x0408
_POLYGON_MODES = {"point": 0x1B00, "line": 0x1B01, "fill": 0x1B02}


def index_bytes(indices: np.ndarray) -> tuple[bytes, int]:
    """The index buffer's bytes and element size, in the GL type :func:`~pipeline.gl.stages.fetch.index_type`
    picks (a signed array's values as that unsigned type holds them)."""
    dtype = index_type(indices)
    return np.asarray(indices).reshape(-1).astype(dtype).tobytes(), dtype.itemsize


def set_divisors(ctx: moderngl.Context, vao: moderngl.VertexArray, program: moderngl.Program, shader: Shader,
                 divisors: Mapping[str, int]) -> None:
    """glVertexAttribDivisor of each instanced input the GL program kept (a matrix: each of its columns)."""
    gl = gl_calls(ctx)
    gl.bind_vertex_array(vao.glo)
    for name, d in divisors.items():
        if name in program and name in shader.interface.inputs:
            shape = shader.interface.inputs[name].shape
            for column in range(shape[1] if len(shape) == 2 else 1):
                gl.divisor(program[name].location + column, int(d))
    gl.bind_vertex_array(0)


def draw(ctx: moderngl.Context, program: moderngl.Program, vao: moderngl.VertexArray, mode: str,
         state: RenderState, indices: np.ndarray | None, vertices: int, first: int | Sequence[int],
         count: int | Sequence[int] | None, instances: int, base_instance: int,
         base_vertex: int | Sequence[int]) -> None:
    """Issue the draw (module docstring) with the program and vertex array bound; ``vertices`` is the
    number of vertices (or indices) the arrays hold, for a ``count`` of None."""
    gl = gl_calls(ctx)
    gl.use_program(program.glo)
    gl.bind_vertex_array(vao.glo)
    gl.provoking_vertex(_FIRST_VERTEX_CONVENTION if state.provoking_vertex == "first" else _LAST_VERTEX_CONVENTION)
    gl.polygon_mode(_FRONT_AND_BACK, _POLYGON_MODES[state.polygon_mode])
    if indices is not None and state.primitive_restart_fixed_index:
        gl.enable(_PRIMITIVE_RESTART_FIXED_INDEX)
    elif indices is not None and state.primitive_restart is not None:
        gl.enable(_PRIMITIVE_RESTART)
        gl.restart_index(int(state.primitive_restart))
    try:
        gl_mode = _MODES[mode]
        multi = not isinstance(first, (int, np.integer)) or not isinstance(count, (int, np.integer, type(None)))
        if indices is None and not multi:
            total = vertices - int(first) if count is None else int(count)
            gl.arrays(gl_mode, int(first), total, int(instances), int(base_instance))
        elif indices is None:
            firsts, counts, _ = _per_draw(first, count, 0)
            gl.multi_arrays(gl_mode, (ctypes.c_int * len(firsts))(*firsts), (ctypes.c_int * len(counts))(*counts),
                            len(firsts))
        else:
            kind = index_type(indices)
            size = kind.itemsize
            if not multi:
                total = vertices - int(first) if count is None else int(count)
                gl.elements(gl_mode, total, _INDEX_TYPES[kind], ctypes.c_void_p(int(first) * size), int(instances),
                            int(base_vertex), int(base_instance))
            else:
                firsts, counts, bases = _per_draw(first, count, base_vertex)
                k = len(firsts)
                offsets = (ctypes.c_void_p * k)(*[f * size for f in firsts])
                gl.multi_elements(gl_mode, (ctypes.c_int * k)(*counts), _INDEX_TYPES[kind], offsets, k,
                                  (ctypes.c_int * k)(*bases))
    finally:
        gl.disable(_PRIMITIVE_RESTART)
        gl.disable(_PRIMITIVE_RESTART_FIXED_INDEX)
        gl.provoking_vertex(_LAST_VERTEX_CONVENTION)
        gl.polygon_mode(_FRONT_AND_BACK, _POLYGON_MODES["fill"])
        gl.bind_vertex_array(0)


def _per_draw(first, count, base_vertex) -> tuple[list[int], list[int], list[int]]:
    size = len(count)
    def each(v):
        return [int(v)] * size if isinstance(v, (int, np.integer)) else [int(x) for x in v]
    return each(first), each(count), each(base_vertex)

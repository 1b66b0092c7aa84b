"""The same GLSL run on the reference GL, for comparison with our executor.

``run_vertex_shader`` captures gl_Position and every output varying per
vertex with transform feedback. ``run_fragment_shader`` draws one point per
fragment, each on its own pixel, with the given values as flat inputs, and
reads every colour output back from float32 (or integer) attachments.
Uniforms are given exactly as to :meth:`pipeline.glsl.Shader.run`.
"""

from __future__ import annotations

import ctypes
from collections.abc import Mapping
from typing import Any

import moderngl
import numpy as np

from pipeline.glsl.frontend.interface import Slot, variable_leaves
from pipeline.glsl.shader import Shader
from pipeline.reference import commands, textures
from pipeline.reference.context import gl_function, glsl_source, offscreen, reference_context
from pipeline.reference.defaults import reset_state
from pipeline.textures.texture import named_textures

_FORMAT = {"f": "f", "i": "i", "u": "u"}


def set_uniforms(program: moderngl.Program, shader: Shader, uniforms: Mapping[str, Any]) -> list[moderngl.Buffer]:
    """Upload uniforms given as to ``Shader.run``: matrices m[row, col], sent column-major; uniform blocks as
    buffers laid out as the SPIR-V says (std140 offsets and strides). Returns the buffers, to release after
    the draw."""
    buffers = _uniform_blocks(program, shader, uniforms)
    for name, slot in shader.interface.uniforms.items():
        if name not in uniforms:
            continue
        if slot.dtype.kind == "O":           # a sampler, or an array of them: each texture on a unit of its own
            for gl_name, texture in named_textures(name, uniforms[name]):
                buffers += _bind_sampler(program, gl_name, texture)
            continue
        key = name if name in program else f"{name}[0]"
        if key not in program:
            continue   # optimised away by the GL compiler: nothing to set
        value = np.asarray(uniforms[name])
        if slot.glsl_type.startswith("mat") or "mat" in slot.glsl_type:
            value = np.swapaxes(value, -1, -2)           # to column-major
        dtype = {"f": "f4", "i": "i4", "u": "u4", "b": "i4"}[slot.dtype.kind]
        program[key].write(np.ascontiguousarray(value, dtype=dtype).tobytes())
    return buffers


class _BoundTexture:
    """A texture made for one draw; released with the draw's buffers."""

    def __init__(self, ctx: moderngl.Context, name: int) -> None:
        self.ctx, self.name = ctx, name

    def release(self) -> None:
        textures.delete(self.ctx, self.name)


def _bind_sampler(program: moderngl.Program, gl_name: str, texture: Any) -> list[_BoundTexture]:
    """Make ``texture`` on the next free unit and point the sampler GL names ``gl_name`` (``tex``, ``s[2]``,
    ``lights[1].shadow``) at it, once per program (a sampler both stages declare is one uniform); nothing
    where the GL compiler optimised the sampler away."""
    ctx = program.ctx
    location = gl_function(ctx, "glGetUniformLocation", ctypes.c_int, ctypes.c_uint,
                           ctypes.c_char_p)(program.glo, gl_name.encode())
    units = program.extra if isinstance(program.extra, dict) else {}
    program.extra = units
    if location < 0 or gl_name in units:
        return []
    units[gl_name] = unit = len(units)
    gl_function(ctx, "glProgramUniform1i", None, ctypes.c_uint, ctypes.c_int, ctypes.c_int)(program.glo, location, unit)
    return [_BoundTexture(ctx, textures.bind_texture(ctx, texture, unit))]


_GL_INVALID_INDEX = 0xFFFFFFFF
_GL_UNIFORM_BLOCK_DATA_SIZE = 0x8A40
_GL_UNIFORM_OFFSET, _GL_UNIFORM_ARRAY_STRIDE, _GL_UNIFORM_MATRIX_STRIDE, _GL_UNIFORM_IS_ROW_MAJOR = (
    0x8A3B, 0x8A3C, 0x8A3D, 0x8A3E)


def _uniform_blocks(program: moderngl.Program, shader: Shader, uniforms: Mapping[str, Any]) -> list[moderngl.Buffer]:
    """One buffer per uniform block instance of ``shader`` that the GL program kept, laid out as that GL lays
    it out (offsets and strides queried, since a block without ``std140`` is laid out as the implementation
    likes), bound at binding point = the block's index in the program."""
    ctx = program.ctx
    c_uint, c_int = ctypes.c_uint, ctypes.c_int
    block_index = gl_function(ctx, "glGetUniformBlockIndex", c_uint, c_uint, ctypes.c_char_p)
    block_iv = gl_function(ctx, "glGetActiveUniformBlockiv", None, c_uint, c_uint, c_uint, ctypes.POINTER(c_int))
    block_binding = gl_function(ctx, "glUniformBlockBinding", None, c_uint, c_uint, c_uint)
    indices_of = gl_function(ctx, "glGetUniformIndices", None, c_uint, c_int, ctypes.POINTER(ctypes.c_char_p),
                             ctypes.POINTER(c_uint))
    uniform_iv = gl_function(ctx, "glGetActiveUniformsiv", None, c_uint, c_int, ctypes.POINTER(c_uint), c_uint,
                             ctypes.POINTER(c_int))

    def member(name: str, pname: int) -> int:
        index = c_uint()
        indices_of(program.glo, 1, (ctypes.c_char_p * 1)(name.encode()), ctypes.byref(index))
        if index.value == _GL_INVALID_INDEX:
            return -1
        value = c_int()
        uniform_iv(program.glo, 1, ctypes.byref(index), pname, ctypes.byref(value))
        return value.value

    buffers = []
    for var in shader.module.variables.values():
        if var.storage != "Uniform":
            continue
        block = var.type.element if var.type.kind == "array" else var.type
        instances = ([f"{block.name}[{k}]" for k in range(var.type.count)] if var.type.kind == "array"
                     else [block.name])
        leaves = variable_leaves(var, shader.module)          # named as the executor names them
        for k, gl_name in enumerate(instances):
            index = block_index(program.glo, gl_name.encode())
            if index == _GL_INVALID_INDEX:
                continue            # optimised away
            size = c_int()
            block_iv(program.glo, index, _GL_UNIFORM_BLOCK_DATA_SIZE, ctypes.byref(size))
            data = bytearray(size.value)
            for leaf_record in leaves:
                if var.type.kind == "array" and leaf_record.path[0] != ("element", k):
                    continue                       # another instance's member
                leaf, t = leaf_record.name, leaf_record.type
                if leaf not in uniforms:
                    continue
                gl_member = leaf.replace(gl_name, block.name, 1) if var.type.kind == "array" else leaf
                gl_member += "[0]" if t.kind == "array" else ""
                offset = member(gl_member, _GL_UNIFORM_OFFSET)
                if offset < 0:
                    continue        # optimised away
                layout = (member(gl_member, _GL_UNIFORM_ARRAY_STRIDE), member(gl_member, _GL_UNIFORM_MATRIX_STRIDE),
                          member(gl_member, _GL_UNIFORM_IS_ROW_MAJOR) == 1)
                _write(data, offset, t, np.asarray(uniforms[leaf]), layout)
            buffer = ctx.buffer(bytes(data))
            block_binding(program.glo, index, index)
            buffer.bind_to_uniform_block(index)
            buffers.append(buffer)
    return buffers


def _write(data: bytearray, offset: int, t, value: np.ndarray, layout: tuple[int, int, bool]) -> None:
    """Put one leaf's value (as a caller gives it: matrices m[row, col]) into a block's bytes, at GL's
    ``offset`` with its (array stride, matrix stride, row-major)."""
    array_stride, matrix_stride, row_major = layout
    if t.kind == "array":
        for k in range(t.count):
            _write(data, offset + k * array_stride, t.element, value[k], layout)
        return
    dtype = {"f": "<f4", "i": "<i4", "u": "<u4", "b": "<u4"}[t.dtype.kind]
    if t.kind == "matrix":
        for c, vector in enumerate(value if row_major else value.T):   # rows, or columns, one stride apart
            raw = np.ascontiguousarray(vector, dtype=dtype).tobytes()
            data[offset + c * matrix_stride: offset + c * matrix_stride + len(raw)] = raw
        return
    raw = np.ascontiguousarray(value, dtype=dtype).tobytes()
    data[offset:offset + len(raw)] = raw


def vertex_inputs(ctx: moderngl.Context, program: moderngl.Program, shader: Shader,
                  attributes: Mapping[str, np.ndarray], current: Mapping[str, Any] | None = None) -> tuple[list, list]:
    """Buffers and moderngl vertex-array content for a program's inputs, bound as GL binds them.

    Each array keeps its own component count (GL completes it from (0, 0, 0,
    1)); an input given no array gets its current value (glVertexAttrib4f or
    I4i), ``current[name]`` or (0, 0, 0, 1).
    """
    current = current or {}
    buffers, content = [], []
    for name, slot in shader.interface.inputs.items():
        if slot.builtin or name not in program:
            continue
        kind = {"f": "f", "i": "i", "u": "u"}[slot.dtype.kind]
        if name not in attributes:
            value = [*np.asarray(current.get(name, (0.0, 0.0, 0.0, 1.0)), np.float64).reshape(-1)]
            value += [0.0, 0.0, 0.0, 1.0][len(value):]
            c_type = ctypes.c_float if kind == "f" else (ctypes.c_int if kind == "i" else ctypes.c_uint)
            setter = gl_function(ctx, {"f": "glVertexAttrib4f", "i": "glVertexAttribI4i", "u": "glVertexAttribI4ui"}[kind],
                                 None, ctypes.c_uint, c_type, c_type, c_type, c_type)
            setter(program[name].location, *[c_type(v if kind == "f" else int(v)) for v in value])
            continue
        data = np.asarray(attributes[name])
        comps = int(np.prod(data.shape[1:])) if data.ndim > 1 else 1
        if len(slot.shape) == 1:
            comps = min(comps, 4)
            data = data.reshape(len(data), -1)[:, :comps]
        elif len(slot.shape) == 2:                     # a matrix m[row, col], sent column by column
            data = np.swapaxes(data, -1, -2)
        data = np.ascontiguousarray(data, dtype=slot.dtype.newbyteorder("<"))
        buffers.append(ctx.buffer(data.tobytes()))
        content.append((buffers[-1], f"{comps}{kind}", name))
    return buffers, content


def _components(slot: Slot) -> int:
    return int(np.prod(slot.shape)) if slot.shape else 1


def run_vertex_shader(shader: Shader, inputs: Mapping[str, np.ndarray], uniforms: Mapping[str, Any],
                      ctx: moderngl.Context | None = None, instances: int = 1,
                      divisors: Mapping[str, int] | None = None) -> dict[str, np.ndarray]:
    """gl_Position and the output varyings of every vertex, captured by transform feedback: of each of
    ``instances`` in turn (glDrawArraysInstanced), the inputs named in ``divisors`` instanced."""
    ctx = ctx or reference_context()
    divisors = divisors or {}
    reset_state(ctx)
    source = glsl_source(ctx, shader)
    outputs = [s for s in shader.interface.outputs.values()
               if s.builtin is None or s.name == "gl_Position"]
    names = [s.name for s in outputs]
    per_vertex = [a for name, a in inputs.items() if not divisors.get(name)]
    n = len(per_vertex[0]) if per_vertex else 1
    fragment = "#version 330 core\nout vec4 c;\nvoid main() { c = vec4(0.0); }\n"
    program = ctx.program(vertex_shader=source, fragment_shader=fragment, varyings=names,
                          varyings_capture_mode="interleaved")
    try:
        blocks = set_uniforms(program, shader, uniforms)
        buffers, content = vertex_inputs(ctx, program, shader, inputs)
        buffers += blocks
        sizes = [_components(s) for s in outputs]
        stride = 4 * sum(sizes)
        out = ctx.buffer(reserve=max(stride * n * instances, 4))
        vao = ctx.vertex_array(program, content) if content else ctx.vertex_array(program, [])
        commands.set_divisors(ctx, vao, program, shader, divisors)
        try:
            vao.transform(out, mode=moderngl.POINTS, vertices=n, instances=instances)
            n *= instances
            raw = np.frombuffer(out.read(), dtype=np.uint8).reshape(n, stride)
        finally:
            vao.release()
            out.release()
            for buf in buffers:
                buf.release()
        return _captured(raw, outputs, sizes)
    finally:
        program.release()


def _captured(raw: np.ndarray, outputs: list[Slot], sizes: list[int]) -> dict[str, np.ndarray]:
    """Interleaved transform feedback rows (n, stride) as one array per output."""
    n = len(raw)
    result, offset = {}, 0
    for slot, size in zip(outputs, sizes):
        chunk = raw[:, offset:offset + 4 * size].copy().view(slot.dtype if slot.dtype.kind != "b" else np.int32)
        shape = (n,) + slot.shape
        if slot.glsl_type.startswith("mat"):       # matrices (and arrays of them) come column-major
            chunk = np.swapaxes(chunk.reshape((n,) + slot.shape[:-2] + slot.shape[-2:][::-1]), -1, -2)
        result[slot.name] = chunk.reshape(shape)
        offset += 4 * size
    return result


_GL_TRANSFORM_FEEDBACK_PRIMITIVES_WRITTEN = 0x8C88
_PRIMITIVE_VERTICES = {"points": 1, "line_strip": 2, "triangle_strip": 3}


def run_geometry_stage(vertex: Shader, geometry: Shader, attributes: Mapping[str, np.ndarray],
                       uniforms: Mapping[str, Any], mode: str, ctx: moderngl.Context | None = None
                       ) -> dict[str, np.ndarray]:
    """The geometry shader's output primitives of a draw of ``mode`` (glDrawArrays over ``attributes``),
    captured by transform feedback: gl_Position and every user output of each vertex of each point, line
    or triangle in the order GL writes them (a strip's triangles one by one, k vertices each)."""
    ctx = ctx or reference_context()
    reset_state(ctx)
    outputs = [s for s in geometry.interface.outputs.values() if s.builtin is None or s.name == "gl_Position"]
    fragment = "#version 330 core\nout vec4 c;\nvoid main() { c = vec4(0.0); }\n"
    program = ctx.program(vertex_shader=glsl_source(ctx, vertex), geometry_shader=glsl_source(ctx, geometry),
                          fragment_shader=fragment, varyings=[s.name for s in outputs],
                          varyings_capture_mode="interleaved")
    query = ctypes.c_uint(0)
    try:
        buffers = set_uniforms(program, vertex, uniforms) + set_uniforms(program, geometry, uniforms)
        more, content = vertex_inputs(ctx, program, vertex, attributes)
        buffers += more
        n = len(next(iter(attributes.values())))
        sizes = [_components(s) for s in outputs]
        stride = 4 * sum(sizes)
        layout = geometry.layout
        most = n * layout.invocations * layout.max_vertices * _PRIMITIVE_VERTICES[layout.output]  # type: ignore[union-attr]
        out = ctx.buffer(reserve=max(stride * most, 4))
        buffers.append(out)
        vao = ctx.vertex_array(program, content) if content else ctx.vertex_array(program, [])
        gl_function(ctx, "glGenQueries", None, ctypes.c_int, ctypes.POINTER(ctypes.c_uint))(1, ctypes.byref(query))
        gl_function(ctx, "glBeginQuery", None, ctypes.c_uint, ctypes.c_uint)(
            _GL_TRANSFORM_FEEDBACK_PRIMITIVES_WRITTEN, query)
        try:
            vao.transform(out, mode=getattr(moderngl, mode.upper()), vertices=n)
        finally:
            gl_function(ctx, "glEndQuery", None, ctypes.c_uint)(_GL_TRANSFORM_FEEDBACK_PRIMITIVES_WRITTEN)
            vao.release()
        written = ctypes.c_uint(0)
        gl_function(ctx, "glGetQueryObjectuiv", None, ctypes.c_uint, ctypes.c_uint, ctypes.POINTER(ctypes.c_uint))(
            query, 0x8866, ctypes.byref(written))                                  # GL_QUERY_RESULT
        rows = written.value * _PRIMITIVE_VERTICES[layout.output]                   # type: ignore[union-attr]
        raw = np.frombuffer(out.read(), dtype=np.uint8)[:rows * stride].reshape(rows, stride)
        for buf in buffers:
            buf.release()
        return _captured(raw, outputs, sizes)
    finally:
        gl_function(ctx, "glDeleteQueries", None, ctypes.c_int, ctypes.POINTER(ctypes.c_uint))(1, ctypes.byref(query))
        program.release()


def run_fragment_shader(shader: Shader, inputs: Mapping[str, np.ndarray], uniforms: Mapping[str, Any],
                        ctx: moderngl.Context | None = None, width: int = 256) -> tuple[dict[str, np.ndarray], np.ndarray, np.ndarray]:
    """Each fragment's outputs, one point per pixel, inputs passed through flat.

    Returns (outputs by name, gl_FragCoord given to each fragment (N, 4),
    discarded (N,) bool, known from an alpha-channel sentinel).
    """
    ctx = ctx or reference_context()
    reset_state(ctx)
    n = len(next(iter(inputs.values()))) if inputs else 1
    height = (n + width - 1) // width
    frag_inputs = [s for s in shader.interface.inputs.values() if s.builtin is None]
    decl, copy = [], []
    for s in frag_inputs:
        glsl = s.glsl_type
        decl.append(f"in {glsl} a_{s.name};\nflat out {glsl} {s.name};")
        copy.append(f"    {s.name} = a_{s.name};")
    vertex = "\n".join(["#version 330 core", "in vec2 a_pixel;", *decl, "void main() {",
                        "    gl_Position = vec4(a_pixel, 0.5, 1.0);", "    gl_PointSize = 1.0;", *copy, "}"])
    # The fragment shader's own inputs must be flat to match the pass-through (GLSL 3.30 rule).
    frag_source = glsl_source(ctx, shader)
    for s in frag_inputs:
        if s.interpolation != "flat":
            frag_source = _make_flat(frag_source, s.name)
    program = ctx.program(vertex_shader=vertex, fragment_shader=frag_source)
    outputs = sorted((s for s in shader.interface.outputs.values() if s.builtin is None),
                     key=lambda s: s.location or 0)
    index = np.arange(n)
    px, py = index % width, index // width
    pixel = np.stack([(px + 0.5) / width * 2 - 1, (py + 0.5) / height * 2 - 1], axis=1).astype("f4")
    frag_coord = np.stack([px + 0.5, py + 0.5, np.full(n, 0.75), np.ones(n)], axis=1).astype("f4")
    try:
        blocks = set_uniforms(program, shader, uniforms)
        buffers = [ctx.buffer(pixel.tobytes()), *blocks]
        content = [(buffers[0], "2f", "a_pixel")]
        for s in frag_inputs:
            if f"a_{s.name}" not in program:
                continue
            data = np.ascontiguousarray(inputs[s.name], dtype=s.dtype)
            buffers.append(ctx.buffer(data.tobytes()))
            content.append((buffers[-1], f"{_components(s)}{_FORMAT[s.dtype.kind]}", f"a_{s.name}"))
        colors = [(4, {"f": "f4", "i": "i4", "u": "u4"}[s.dtype.kind]) for s in outputs]
        vao = ctx.vertex_array(program, content)
        result = {}
        with offscreen(ctx, (width, height), colors) as fbo:
            for i, s in enumerate(outputs):
                sentinel = {"f": np.float32(-12345.0), "i": -12345, "u": 12345}[s.dtype.kind]
                fbo.color_attachments[i].write(np.full((height, width, 4), sentinel,
                                                       dtype=colors[i][1]).tobytes())
            ctx.disable(moderngl.DEPTH_TEST | moderngl.BLEND)
            vao.render(moderngl.POINTS, vertices=n)
            discarded = np.ones(n, dtype=bool)
            for i, s in enumerate(outputs):
                raw = np.frombuffer(fbo.read(components=4, attachment=i, dtype=colors[i][1]),
                                    dtype=colors[i][1]).reshape(height * width, 4)[:n]
                sentinel = {"f": np.float32(-12345.0), "i": -12345, "u": 12345}[s.dtype.kind]
                discarded &= np.all(raw == sentinel, axis=1)
                comps = _components(s)
                result[s.name] = raw[:, :comps].reshape((n,) + s.shape)
        vao.release()
        for buf in buffers:
            buf.release()
        return result, frag_coord, discarded
    finally:
        program.release()


def _make_flat(source: str, name: str) -> str:
    """Declare input ``name`` flat: points give every fragment the vertex's value anyway."""
    import re

    pattern = re.compile(rf"^(\s*)((?:smooth\s+|noperspective\s+)?)(in\s+\w+\s+{re.escape(name)}\s*;)", re.MULTILINE)
    return pattern.sub(lambda m: f"{m.group(1)}flat {m.group(3)}", source, count=1)

"""Stage 10, the fragment shader: the GLSL executor over every fragment at once, discard honoured."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from pipeline.gl.stages.records import Fragments, ShadedFragments
from pipeline.glsl import Shader
from pipeline.glsl.executor.watchdog import ShaderTimeout
from pipeline.textures.sampling import reads_vectors
from pipeline.textures.texture import named_textures

_BUILTINS = {"gl_FragCoord": "frag_coord", "gl_FrontFacing": "front_facing", "gl_PrimitiveID": "primitive_id"}


def shade_fragments(fragments: Fragments, shader: Shader, uniforms: Mapping[str, Any],
                    gl_primitive_id: np.ndarray | None = None, engine: str = "numpy") -> ShadedFragments:
    """Colour (output location 0) and depth of every fragment; ``discarded`` marks those that ran discard.
    ``gl_primitive_id`` maps the draw's primitives to gl_PrimitiveID where the two differ (instances);
    ``engine`` "compiled" runs the shader's native kernel where it has one (:attr:`Shader.engine`)."""
    n = len(fragments.x)
    if n == 0:
        return ShadedFragments(fragments, np.zeros((0, 4), np.float32), fragments.depth, np.zeros(0, bool))
    inputs, builtins = shader_inputs(fragments, shader, gl_primitive_id)
    try:
        # Only lookups that mix magnification and minification with different filters, and seamless cube
        # maps, round by llvmpipe's vectors.
        mixed = any(reads_vectors(t) for name, v in uniforms.items() for _, t in named_textures(name, v))
        out = shader.run(inputs, uniforms, builtins=builtins, count=n, quads=fragments.helper is not None,
                         vectors=simd_vectors(fragments) if mixed else None, engine=engine)
    except ShaderTimeout as exc:
        raise exc.at_pixel(int(fragments.x[exc.invocation]), int(fragments.y[exc.invocation])) from None
    color_name = color_output(shader)
    if color_name is None:
        color = np.zeros((n, 4), np.float32)
    else:
        slot = shader.interface.outputs[color_name]
        value = np.asarray(out[color_name], dtype=np.float32)
        if len(slot.shape) == 2:            # an array (gl_FragData, out vec4 o[2]): element 0 is location 0
            value = value[:, 0]
        value = value.reshape(n, int(np.prod(value.shape[1:])))
        if value.shape[1] == 4 and value.flags.c_contiguous:
            color = value                   # a vec4: the colour as it is (the shader's outputs are its own)
        else:
            color = np.zeros((n, 4), np.float32)
            color[:, : value.shape[1]] = value
        if value.shape[1] < 4:
            color[:, 3] = 1.0            # a vec3 output leaves alpha at 1, as Mesa does
    depth = out["gl_FragDepth"].astype(np.float32) if "gl_FragDepth" in out else fragments.depth
    sample_mask = np.asarray(out["gl_SampleMask"]).reshape(n, -1)[:, 0].astype(np.int64) \
        if "gl_SampleMask" in out else None
    return ShadedFragments(fragments, color, depth, out.discarded, outputs=_located_outputs(shader, out, n),
                           sample_mask=sample_mask)


def _located_outputs(shader: Shader, out: Mapping[str, Any], n: int) -> dict[int, np.ndarray] | None:
    """Location -> (n, 4) values of each colour output (an array's elements at consecutive locations), of the
    output's own type, when there are several or one is an integer one; None otherwise (the colour serves)."""
    slots = [s for s in shader.interface.outputs.values() if s.builtin is None]
    several = len(slots) > 1 or any(len(s.shape) == 2 for s in slots)
    if not slots or not (several or any(s.dtype.kind in "iu" for s in slots)):
        return None
    located: dict[int, np.ndarray] = {}
    for s in slots:
        value = np.asarray(out[s.name])
        elements = value.reshape(n, -1, s.shape[-1]) if len(s.shape) == 2 else value.reshape(n, 1, -1)
        for k in range(elements.shape[1]):
            v = np.zeros((n, 4), elements.dtype)
            v[:, : elements.shape[2]] = elements[:, k]
            if elements.shape[2] < 4 and elements.dtype.kind == "f":
                v[:, 3] = 1.0
            located[(s.location or 0) + k] = v
    return located


def simd_vectors(fragments: Fragments) -> np.ndarray:
    """llvmpipe's 8-lane vector of each fragment: two quads side by side (4x2 pixels, x a multiple of 4)
    of one primitive; numbered 0, 1, ... (texture lookups round by it, :mod:`pipeline.textures.sampling`)."""
    x, y = fragments.x.astype(np.int64), fragments.y.astype(np.int64)
    key = (fragments.primitive_id.astype(np.int64) * 65536 + (y >> 1)) * 65536 + (x >> 2)
    return np.unique(key, return_inverse=True)[1].reshape(-1)


def shader_inputs(fragments: Fragments, shader: Shader,
                  gl_primitive_id: np.ndarray | None = None) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """The fragment shader's inputs and built-ins (gl_FragCoord, gl_FrontFacing...) for these fragments;
    gl_PrimitiveID is ``gl_primitive_id[primitive]`` where given (:class:`~pipeline.gl.stages.records.Primitives`)."""
    inputs = {name: fragments.varyings[name] for name, slot in shader.interface.inputs.items() if not slot.builtin}
    builtins = {name: getattr(fragments, field) for name, field in _BUILTINS.items()
                if name in shader.interface.inputs}
    if "gl_PointCoord" in shader.interface.inputs:      # undefined in GL for lines and triangles: 0 here
        builtins["gl_PointCoord"] = (fragments.point_coord if fragments.point_coord is not None
                                     else np.zeros((len(fragments.x), 2), np.float32))
    if "gl_ClipDistance" in shader.interface.inputs:    # interpolated as a varying; this shader's size of it
        size = shader.interface.inputs["gl_ClipDistance"].shape[0]
        # Distances the vertex shader does not write are undefined in GL: 0 here, as llvmpipe reads them.
        distances = np.zeros((len(fragments.x), size), np.float32)
        written = fragments.varyings.get("gl_ClipDistance")
        if written is not None:
            distances[:, :min(size, written.shape[1])] = written[:, :size]
        builtins["gl_ClipDistance"] = distances
    if "gl_SampleID" in shader.interface.inputs:
        builtins["gl_SampleID"] = (np.zeros(len(fragments.x), np.int32) if fragments.sample_id is None
                                   else fragments.sample_id.astype(np.int32))
    if "gl_SamplePosition" in shader.interface.inputs:
        builtins["gl_SamplePosition"] = (np.full((len(fragments.x), 2), 0.5, np.float32)
                                         if fragments.sample_position is None else fragments.sample_position)
    if "gl_SampleMaskIn" in shader.interface.inputs:     # the samples covered (one, shaded per sample)
        mask = np.ones(len(fragments.x), np.int32) if fragments.sample_mask is None else fragments.sample_mask
        builtins["gl_SampleMaskIn"] = mask.astype(np.int32).reshape(-1, 1)
    if "gl_HelperInvocation" in shader.interface.inputs:
        builtins["gl_HelperInvocation"] = (fragments.helper if fragments.helper is not None
                                           else np.zeros(len(fragments.x), bool))
    if "gl_PrimitiveID" in builtins:
        primitive = builtins["gl_PrimitiveID"]
        builtins["gl_PrimitiveID"] = (primitive if gl_primitive_id is None else gl_primitive_id[primitive]).astype(np.int32)
    return inputs, builtins


def color_output(shader: Shader) -> str | None:
    """The output written to colour attachment 0: location 0, or the only colour output."""
    outputs = [s for s in shader.interface.outputs.values() if s.builtin is None]
    for s in outputs:
        if s.location in (0, None):
            return s.name
    return outputs[0].name if outputs else None


def writes_depth_or_discards(shader: Shader) -> bool:
    """Whether early depth testing would be wrong for this shader (it discards or writes gl_FragDepth)."""
    names = {inst.name for fn in shader.module.functions.values() for b in fn.blocks.values()
             for inst in ([b.terminator] if b.terminator else [])}
    return "OpKill" in names or "gl_FragDepth" in shader.interface.outputs

"""Texture instructions and derivatives of general values in compiled shaders: split points.

A texture lookup needs the four invocations of a quad at once (implicit
LOD differences their coordinates), and so does dFdx of a value read from
a variable. A kernel runs one invocation at a time, so the kernel is cut
there into segments (:meth:`~pipeline.glsl.compiled.codegen.Generator.split`):
the segment before writes the instruction's operands for every invocation,
the executor's own handler (:mod:`pipeline.glsl.executor.images`,
``derivatives``) answers them for all lanes at once, vectorised, and the
next segment goes on with the result and the registers kept across.

Why a two-pass scheme and not four invocations in lock-step: the lookup
is then the executor's, the same NumPy code on the same arrays, so every
target, format, filter, wrap mode, LOD rule, gather, shadow compare,
fetch and query gives the executor's bits by construction, and what the
kernel adds is only the arithmetic around it. A lock-step kernel would
have to run both sides of every branch under masks to keep the quad's
neighbours' values, which is the executor's job. The price: a split only
where every invocation reaches it (not in selections or loops, not after
a discard or return), and a NumPy pass over the lanes per lookup; for the
common lookup, texture() of a 2D 8-bit texture, :mod:`~pipeline.glsl.compiled.sampler8` makes that pass native.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from pipeline.glsl.compiled.codegen import Generator, Instance, NotCompiled, SamplerVariable, Split
from pipeline.glsl.executor import derivatives as executor_derivatives
from pipeline.glsl.executor import images as executor_images
from pipeline.glsl.executor.execution import constant_values
from pipeline.glsl.executor.values import gather
from pipeline.glsl.frontend.module import Module
from pipeline.textures.sampling import reads_vectors

_DTYPES = {"f": np.float32, "i": np.int32, "u": np.uint32, "b": np.bool_}


def _ids(ins) -> list[int]:
    """The ids an image instruction reads after its sampler: coordinates, references, components, and
    the image operands' parameters (bias, lod, gradients, offsets)."""
    out = []
    for op in ins.operands[1:]:
        if isinstance(op, bool):
            continue
        if isinstance(op, int):
            out.append(op)
        elif isinstance(op, (list, tuple)) and len(op) == 2 and isinstance(op[0], str):
            out += [p for p in op[1]]
    return out


def _image(g: Generator, inst: Instance, ins) -> None:
    sampler = inst.values.get(ins.operands[0])
    if not isinstance(sampler, SamplerVariable):
        raise NotCompiled("a sampler not read straight from its uniform not compiled")
    operands = [vid for vid in _ids(ins) if vid not in g.module.constant_ops]
    operands += [vid for kind, vid in sampler.indices if kind == "dynamic" and vid not in operands]
    quads = "ImplicitLod" in ins.name or ins.name == "OpImageQueryLod"      # derivatives of the coordinates
    g.split(inst, ins, operands, sampler, "a texture instruction", quads)


def _op_image(g: Generator, inst: Instance, ins) -> None:
    inst.values[ins.result] = inst.values[ins.operands[0]]     # the image of a sampled image: the same texture


HANDLERS = {name: _image for name in executor_images.HANDLERS if name != "OpImage"}
HANDLERS["OpImage"] = _op_image


def run_split(split: Split, module: Module, execution: Any, storage: dict[int, list], operands: list[np.ndarray],
              lanes: int) -> np.ndarray | None:
    """The instruction of ``split`` for every invocation, by the executor's handler: (lanes, size) of the
    result's kind, for the next segment's ``R``. None where the executor must run the shader: a lookup in a
    selection on varying values of a texture whose lookups depend on the other lanes of llvmpipe's SIMD
    vector (``sampling.reads_vectors``), which the executor's lanes that skip the selection still are."""
    ins = split.instruction
    constants = constant_values(module)
    values: dict[int, Any] = {vid: constants[vid] for vid in _ids(ins) if vid in constants}
    for (vid, _, _), array in zip(split.operands, operands):
        shape = module.value_types[vid].shape
        values[vid] = array.reshape((lanes,) + tuple(shape))
    if split.sampler is not None:
        # The texture, or per lane the element of an array of them (indexed as the executor's OpLoad does).
        indices = tuple(k if kind == "constant" else values[k] for kind, k in split.sampler.indices)
        value = storage[split.sampler.variable][0]
        for member in split.sampler.members:
            value = value[member]
        value = values[ins.operands[0]] = gather(value, indices)
        parts = executor_images.textures_of(value)
        tex = parts[0][0] if len(parts) == 1 else None
        if split.conditional and "Sample" in ins.name and any(reads_vectors(t) for t, _ in parts):
            return None
        # sampler8 is imported here, by the first lookup: its Numba functions would cost every fresh process
        # a few milliseconds of a kernel's load from the cache, textured or not.
        from pipeline.glsl.compiled import sampler8

        if ins.name == "OpImageSampleImplicitLod" and len(ins.operands) == 2 and execution.quads \
                and tex is not None and sampler8.handles(tex, lanes):
            image = module.value_types[ins.operands[0]].image
            if image.dim == "2D" and not image.arrayed and not image.depth:
                result = sampler8.sample(tex, values[ins.operands[1]])
                if result is not None:
                    return result
        handler = executor_images.HANDLERS[ins.name]
    else:
        handler = executor_derivatives.HANDLERS[ins.name]
    result = np.asarray(handler(execution, ins, values, None, module.types[ins.result_type]))
    kind, size = split.result
    result = result.reshape(result.shape[0], -1) if result.ndim else result.reshape(1, 1)
    return np.ascontiguousarray(np.broadcast_to(result, (lanes, size)), _DTYPES[kind])

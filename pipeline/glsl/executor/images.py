"""The executor's image instructions: texture lookups, texel fetches and queries.

Each SPIR-V instruction glslang emits for GLSL's texture functions is read
into a :class:`~pipeline.textures.sampling.Request` (coordinates, level of
detail or gradients, offset, depth reference) and answered by
:mod:`pipeline.textures.sampling` for every lane at once. A sampler's value
is the :class:`pipeline.Texture` given for its uniform; an element of an
array of samplers (or a struct's sampler member in an array of structs) is
an object leaf of one texture per lane, and an instruction whose lanes read
different textures runs once per texture, each lane keeping its own.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from pipeline.glsl.frontend.module import ImageType, UnsupportedInstruction
from pipeline.textures import sampling
from pipeline.textures.sampling import Request
from pipeline.textures.texture import Texture

F32 = np.float32
# Parameters each image operand takes (SPIR-V 3.14), in the order of its bits.
_PARAMETERS = {"Bias": 1, "Lod": 1, "Grad": 2, "ConstOffset": 1, "Offset": 1, "ConstOffsets": 1, "Sample": 1,
               "MinLod": 1}
_DIMS = {"1D": 1, "2D": 2, "3D": 3, "Cube": 3, "Rect": 2, "Buffer": 1}


def _operands(inst, first: int, values) -> dict[str, list[Any]]:
    """The optional image operands after operand ``first``: name -> their values."""
    out: dict[str, list[Any]] = {}
    if len(inst.operands) <= first:
        return out
    names, params = inst.operands[first]
    position = 0
    for name in names.split("|"):
        if name == "None":
            continue
        count = _PARAMETERS.get(name)
        if count is None or name in ("Sample", "MinLod", "ConstOffsets"):
            raise UnsupportedInstruction(f"image operand {name} is not supported")
        out[name] = [values[i] for i in params[position:position + count]]
        position += count
    return out


def _image(ex, inst) -> ImageType:
    """What sampler the instruction's first operand is."""
    return ex.module.value_types[inst.operands[0]].image


def textures_of(value: Texture | np.ndarray) -> list[tuple[Texture, np.ndarray | None]]:
    """The textures a sampler value holds, each with the lanes that read it (None: every lane)."""
    if isinstance(value, Texture):
        return [(value, None)]
    flat = value.reshape(-1)
    first = flat[0]
    if all(t is first for t in flat):
        return [(first, None)]
    ids = np.array([id(t) for t in flat])
    distinct = {id(t): t for t in flat}
    return [(tex, ids == key) for key, tex in distinct.items()]


def _each_texture(handler):
    """A handler taking the texture itself, run once per distinct texture its sampler operand holds."""
    def run(ex, inst, values, mask, rtype):
        parts = textures_of(values[inst.operands[0]])
        if len(parts) == 1:
            return handler(ex, inst, values, mask, rtype, parts[0][0])
        out = None
        for tex, lanes in parts:
            result = handler(ex, inst, values, mask, rtype, tex)
            result = np.broadcast_to(result, (len(lanes),) + result.shape[1:])
            out = result.copy() if out is None else np.where(lanes.reshape((-1,) + (1,) * (result.ndim - 1)),
                                                             result, out)
        return out
    return run


def _request(ex, inst, values, image: ImageType, coords: np.ndarray, first: int, proj: bool,
             dref: np.ndarray | None) -> Request:
    dims = _DIMS[image.dim]
    coords = coords.astype(F32, copy=False)
    if coords.ndim == 1:
        coords = coords[:, None]
    if proj:                                   # textureProj: times 1 / the last component, as llvmpipe does
        with np.errstate(divide="ignore"):
            inverse = (F32(1) / coords[:, -1:]).astype(F32)
        if dref is not None:
            dref = (dref.astype(F32) * inverse[:, 0]).astype(F32)
        coords = (coords[:, :dims] * inverse).astype(F32)
    ops = _operands(inst, first, values)
    offset = ops.get("ConstOffset", ops.get("Offset", [None]))[0]
    if offset is not None:
        offset = offset.reshape(offset.shape[0], -1).astype(np.int64)
    grad = None
    if "Grad" in ops:
        dx, dy = (g.astype(F32).reshape(g.shape[0], -1) for g in ops["Grad"])
        grad = (dx, dy)
    return Request(coords, lod=ops.get("Lod", [None])[0], bias=ops.get("Bias", [None])[0], grad=grad,
                   offset=offset, ref=dref)


def _sample(ex, inst, values, mask, rtype, tex, proj: bool = False, dref: bool = False):
    image = _image(ex, inst)
    coords = values[inst.operands[1]]
    ref = values[inst.operands[2]] if dref else None
    first = 3 if dref else 2
    request = _request(ex, inst, values, image, coords, first, proj, ref)
    lanes = _lanes(ex, request)
    if image.depth and request.ref is None:
        raise UnsupportedInstruction(f"a shadow sampler read without a reference at {_line(inst)}")
    vectors = ex.vector_ids() if lanes == ex.lanes and sampling.reads_vectors(tex) else None
    result = sampling.sample(tex, request, lanes, ex.quads and "Implicit" in inst.name, _DIMS[image.dim] if
                             image.dim != "Cube" else 2, image.arrayed, image.dim == "Cube", vectors)
    if dref:
        return result[:, 0].astype(rtype.dtype)
    return result.astype(rtype.dtype, copy=False)


def _lanes(ex, request: Request) -> int:
    counts = [a.shape[0] for a in (request.coords, request.lod, request.bias, request.ref, request.offset)
              if a is not None]
    if request.grad is not None:
        counts += [g.shape[0] for g in request.grad]
    # In quads every lane is needed, for the derivatives of implicit lookups; elsewhere a lookup
    # whose operands are the same for all lanes is made once.
    return ex.lanes if ex.quads or max(counts) > 1 else 1


def _line(inst) -> str:
    return f"{inst.line[0]}:{inst.line[1]}" if inst.line else "<unknown line>"


def fetch_arguments(inst, values) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """texelFetch's coordinates (L, n), level (L,) and offset (L, n) or None."""
    coords = values[inst.operands[1]]
    coords = coords[:, None] if coords.ndim == 1 else coords
    ops = _operands(inst, 2, values)
    level = ops.get("Lod", [np.zeros(1, np.int32)])[0]
    offset = ops.get("ConstOffset", ops.get("Offset", [None]))[0]
    if offset is not None:
        offset = offset.reshape(offset.shape[0], -1)
    return coords, level, offset


def _fetch(ex, inst, values, mask, rtype, tex):
    coords, level, offset = fetch_arguments(inst, values)
    lanes = max(coords.shape[0], level.shape[0])
    return sampling.fetch(tex, coords, level, lanes, offset).astype(rtype.dtype)


def _query_size(ex, inst, values, mask, rtype, tex):
    image = _image(ex, inst)
    level = values[inst.operands[1]] if len(inst.operands) > 1 else np.zeros(1, np.int32)
    # llvmpipe: max(1, size >> (lod + base level)) of level 0's size, 0 past the last level. In an incomplete
    # texture's place Mesa binds its fallback texture, 1x1 (one layer) of one level: lod 0 gives 1s, others 0.
    if tex.incomplete() is None:
        size, layers, first, last = tex.size(0), tex.layers, tex.base_level, tex.top_level
    else:
        size, layers, first, last = (1,) * len(tex.size(0)), 1, 0, 0
    at = level.astype(np.int64) + first
    inside = (at >= first) & (at <= last)
    shift = np.clip(at, 0, 63)
    sizes = [np.where(inside, np.maximum(1, np.int64(s) >> shift), 0) for s in size]
    if image.arrayed:
        sizes.append(np.where(inside, layers, 0))
    out = np.stack(sizes, axis=1).astype(np.int32)
    return out[:, 0] if rtype.kind != "vector" else out[:, :rtype.count]


def _query_levels(ex, inst, values, mask, rtype, tex):
    if tex.incomplete() is not None:
        return np.zeros(1, np.int32)
    levels = tex.top_level - tex.base_level + 1
    return np.array([levels], np.int32)


def _query_lod(ex, inst, values, mask, rtype, tex):
    image = _image(ex, inst)
    request = _request(ex, inst, values, image, values[inst.operands[1]], 2, False, None)
    lanes = max(request.coords.shape[0], ex.lanes if ex.quads else 1)
    return sampling.query_lod(tex, request, lanes, ex.quads, image.dim == "Cube", _DIMS[image.dim])


def _gather(ex, inst, values, mask, rtype, tex, dref: bool = False):
    image = _image(ex, inst)
    coords = values[inst.operands[1]]
    third = values[inst.operands[2]]
    request = _request(ex, inst, values, image, coords, 3, False, third if dref else None)
    request.component = 0 if dref else int(third[0])
    lanes = max(request.coords.shape[0], 1 if request.offset is None else request.offset.shape[0])
    return sampling.gather(tex, request, lanes, _DIMS[image.dim] if image.dim != "Cube" else 2, image.arrayed,
                           image.dim == "Cube").astype(rtype.dtype)


def _op_image(ex, inst, values, mask, rtype):
    return values[inst.operands[0]]             # the image of a sampled image: the same texture


HANDLERS = {
    "OpImageSampleImplicitLod": _each_texture(_sample),
    "OpImageSampleExplicitLod": _each_texture(_sample),
    "OpImageSampleProjImplicitLod": _each_texture(lambda *a: _sample(*a, proj=True)),
    "OpImageSampleProjExplicitLod": _each_texture(lambda *a: _sample(*a, proj=True)),
    "OpImageSampleDrefImplicitLod": _each_texture(lambda *a: _sample(*a, dref=True)),
    "OpImageSampleDrefExplicitLod": _each_texture(lambda *a: _sample(*a, dref=True)),
    "OpImageSampleProjDrefImplicitLod": _each_texture(lambda *a: _sample(*a, proj=True, dref=True)),
    "OpImageSampleProjDrefExplicitLod": _each_texture(lambda *a: _sample(*a, proj=True, dref=True)),
    "OpImageFetch": _each_texture(_fetch),
    "OpImageQuerySizeLod": _each_texture(_query_size),
    "OpImageQuerySize": _each_texture(_query_size),
    "OpImageQueryLevels": _each_texture(_query_levels),
    "OpImageQueryLod": _each_texture(_query_lod),
    "OpImageGather": _each_texture(_gather),
    "OpImageDrefGather": _each_texture(lambda *a: _gather(*a, dref=True)),
    "OpImage": _op_image,
}

"""What a shader exchanges with the pipeline: inputs, outputs, uniforms, built-ins.

Read from the SPIR-V module's variables, names and decorations. Uniform
names are flattened the way moderngl (and glGetUniformLocation) spell them:
``m``, ``light.color``, ``lights[2].color``; an array of non-structs is one
name taking a sequence. Members of uniform blocks and of struct or block
varyings are named as GL names them too (:class:`Leaf`): ``Params.tint`` for
a block with an instance name, ``tint`` for one without.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pipeline.glsl.frontend.module import Module, Type, Variable

# SPIR-V BuiltIn decoration -> GLSL name, for the built-ins GLSL 3.30 has.
BUILTIN_NAMES = {
    "Position": "gl_Position", "PointSize": "gl_PointSize", "ClipDistance": "gl_ClipDistance",
    "VertexId": "gl_VertexID", "VertexIndex": "gl_VertexID", "InstanceId": "gl_InstanceID",
    "InstanceIndex": "gl_InstanceID", "FragCoord": "gl_FragCoord", "FrontFacing": "gl_FrontFacing",
    "FragDepth": "gl_FragDepth", "PrimitiveId": "gl_PrimitiveID", "PointCoord": "gl_PointCoord",
    "SampleId": "gl_SampleID", "SamplePosition": "gl_SamplePosition", "SampleMask": "gl_SampleMaskIn",
    "HelperInvocation": "gl_HelperInvocation", "Layer": "gl_Layer", "ViewportIndex": "gl_ViewportIndex",
    "BaseVertex": "gl_BaseVertex", "BaseInstance": "gl_BaseInstance", "DrawIndex": "gl_DrawID",
    "InvocationId": "gl_InvocationID",
}


def builtin_variable_name(builtin: str, storage: str, fallback: str, stage: str = "") -> str:
    """GLSL's name of a built-in variable of SPIR-V's BuiltIn ``builtin``: SampleMask is gl_SampleMaskIn as an
    input and gl_SampleMask as an output; PrimitiveId is gl_PrimitiveIDIn as a geometry shader's input."""
    if builtin == "SampleMask" and storage == "Output":
        return "gl_SampleMask"
    if builtin == "PrimitiveId" and storage == "Input" and stage == "geometry":
        return "gl_PrimitiveIDIn"
    return BUILTIN_NAMES.get(builtin, fallback)


# GL's initial current vertex attribute value: what a vertex shader input given no array reads.
DEFAULT_CURRENT = (0.0, 0.0, 0.0, 1.0)

@dataclass(frozen=True)
class Slot:
    """One named thing a shader reads or writes.

    ``glsl_type`` is GLSL's spelling ("vec3", "mat4", "float[3]"); ``shape`` is
    the per-invocation NumPy shape a caller gives or gets, matrices written
    ``m[row, col]``; ``interpolation`` is "smooth", "flat" or "noperspective";
    ``sampling`` where in the pixel a multisampled draw interpolates it: "center", or "centroid" or
    "sample" as the auxiliary qualifier says.
    """

    name: str
    glsl_type: str
    location: int | None
    shape: tuple[int, ...]
    dtype: np.dtype
    builtin: str | None = None
    interpolation: str = "smooth"
    sampling: str = "center"


@dataclass(frozen=True)
class Interface:
    """The shader's inputs, outputs and uniforms, each by GLSL name."""

    stage: str
    inputs: dict[str, Slot]
    outputs: dict[str, Slot]
    uniforms: dict[str, Slot]


def user_shape(t: Type) -> tuple[int, ...]:
    """The shape a person writes for one value: a matrix as (rows, cols)."""
    if t.kind == "matrix":
        return (t.element.count, t.count)  # type: ignore[union-attr]
    if t.kind == "array":
        return (t.count,) + user_shape(t.element)  # type: ignore[arg-type]
    return t.shape


def _interpolation(decorations: dict) -> str:
    if "Flat" in decorations:
        return "flat"
    if "NoPerspective" in decorations:
        return "noperspective"
    return "smooth"


def _slot(name: str, t: Type, var: Variable | None, builtin: str | None = None, decorations=None) -> Slot:
    decorations = decorations if decorations is not None else (var.decorations if var else {})
    location = decorations.get("Location", [None])[0]
    sampling = "centroid" if "Centroid" in decorations else "sample" if "Sample" in decorations else "center"
    return Slot(name, t.glsl, location, user_shape(t), t.dtype, builtin, _interpolation(decorations), sampling)


def uniform_leaves(name: str, t: Type, module: Module) -> list[tuple[str, Type]]:
    """The moderngl-style names of a uniform's settable parts, with their types."""
    if t.kind == "struct":
        out = []
        for i, member in enumerate(t.members):
            member_name = module.member_names.get((t.id, i), f"member{i}")
            out += uniform_leaves(f"{name}.{member_name}", member, module)
        return out
    if t.kind == "array" and contains_struct(t):
        out = []
        for i in range(t.count):
            out += uniform_leaves(f"{name}[{i}]", t.element, module)  # type: ignore[arg-type]
        return out
    return [(name, t)]


def contains_struct(t: Type) -> bool:
    """Whether ``t`` is a struct or an array (of arrays) of structs."""
    while t.kind == "array":
        t = t.element  # type: ignore[assignment]
    return t.kind == "struct"


@dataclass(frozen=True)
class Leaf:
    """One non-struct part of an input or output variable, named as GL names it for linking and for
    transform feedback: ``s.a``, ``sa[1].b`` for structs, ``Blk.x`` and ``Blk[1].z`` for members of
    interface blocks (the block's name, not its instance's), ``y`` for a block with no instance name.

    ``path`` leads from the variable's value to the leaf: ("member", i) or ("element", k) steps.
    ``decorations`` are the variable's merged with those of each member on the way (Flat...).
    """

    name: str
    path: tuple[tuple[str, int], ...]
    type: Type
    decorations: dict


def is_builtin_block(t: Type, module: Module) -> bool:
    """gl_PerVertex: a struct whose members are built-ins."""
    return t.kind == "struct" and any("BuiltIn" in module.member_decorations.get((t.id, i), {})
                                      for i in range(len(t.members)))


def variable_leaves(var: Variable, module: Module) -> list[Leaf]:
    """The leaves of a user input or output variable (one, itself, unless it is a struct or a block)."""
    t = var.type
    block = t.element if t.kind == "array" else t
    if block.kind == "struct" and "Block" in module.decorations.get(block.id, {}):   # type: ignore[union-attr]
        if t.kind == "array":
            return [leaf for k in range(t.count)
                    for leaf in _leaves(f"{block.name}[{k}]", block, (("element", k),), var.decorations, module)]
        return _leaves(block.name if var.name else "", t, (), var.decorations, module)
    return _leaves(var.name, t, (), var.decorations, module)


def _leaves(name: str, t: Type, path: tuple, decorations: dict, module: Module) -> list[Leaf]:
    if t.kind == "struct":
        out = []
        for i, member in enumerate(t.members):
            member_name = module.member_names.get((t.id, i), f"member{i}")
            merged = {**decorations, **module.member_decorations.get((t.id, i), {})}
            out += _leaves(f"{name}.{member_name}" if name else member_name, member, path + (("member", i),),
                           merged, module)
        return out
    if t.kind == "array" and contains_struct(t):
        return [leaf for k in range(t.count)
                for leaf in _leaves(f"{name}[{k}]", t.element, path + (("element", k),), decorations, module)]  # type: ignore[arg-type]
    return [Leaf(name, path, t, decorations)]


def read_interface(module: Module, stage: str) -> Interface:
    """The :class:`Interface` of a compiled module."""
    inputs, outputs, uniforms = {}, {}, {}
    for var in module.variables.values():
        if var.storage == "UniformConstant":
            for leaf_name, t in uniform_leaves(var.name, var.type, module):
                uniforms[leaf_name] = _slot(leaf_name, t, var)
            continue
        if var.storage == "Uniform":          # a uniform block: its members, named as for varyings
            for leaf in variable_leaves(var, module):
                uniforms[leaf.name] = _slot(leaf.name, leaf.type, None, decorations=leaf.decorations)
            continue
        if var.storage not in ("Input", "Output"):
            continue
        table = inputs if var.storage == "Input" else outputs
        if is_builtin_block(var.type, module):
            for i, member in enumerate(var.type.members):
                builtin = module.member_decorations.get((var.type.id, i), {}).get("BuiltIn")
                if builtin:
                    gl_name = BUILTIN_NAMES.get(builtin[0][0], module.member_names.get((var.type.id, i), ""))
                    table[gl_name] = _slot(gl_name, member, None, gl_name, {})
            continue
        if var.type.kind == "array" and is_builtin_block(var.type.element, module):   # a geometry shader's gl_in
            for i, member in enumerate(var.type.element.members):   # type: ignore[union-attr]
                builtin = module.member_decorations.get((var.type.element.id, i), {}).get("BuiltIn")  # type: ignore[union-attr]
                if builtin:
                    gl_name = BUILTIN_NAMES[builtin[0][0]]
                    per_vertex = Type(-1, "array", element=member, count=var.type.count)
                    table[gl_name] = Slot(gl_name, per_vertex.glsl, None, user_shape(per_vertex), member.dtype,
                                          gl_name)
            continue
        builtin = var.decorations.get("BuiltIn")
        if builtin:
            gl_name = builtin_variable_name(builtin[0][0], var.storage, var.name, stage)
            table[gl_name] = _slot(gl_name, var.type, var, gl_name)
            continue
        for leaf in variable_leaves(var, module):
            table[leaf.name] = _slot(leaf.name, leaf.type, None, decorations=leaf.decorations)
    return Interface(stage, inputs, outputs, uniforms)

"""Program: a vertex, optionally a geometry, and a fragment shader linked as GL links them."""

from __future__ import annotations

import os
import warnings
from collections.abc import Mapping
from typing import Any

import numpy as np

from pipeline.errors import InputError, PipelineError, user_stacklevel
from pipeline.glsl import Shader, compile_shader
from pipeline.glsl.frontend.adapt import RESERVED_PREFIX, depth_range_uniforms
from pipeline.simd.fpstate import Denormals


class LinkError(PipelineError, ValueError):
    """The shaders do not fit together: a varying's type or interpolation differs between them."""


class UnwrittenInputWarning(UserWarning):
    """A fragment shader input no stage writes: GL links the program and leaves the input undefined. We
    read 0, as llvmpipe does when it is the only input the shader reads (with others, llvmpipe's values of
    the written inputs change too: undefined indeed)."""


class Program:
    """``Program(vertex_source, fragment_source)`` or ``Program(vertex_source, geometry_source,
    fragment_source)``: GLSL text or paths, compiled with glslang.

    A geometry shader's inputs are arrays over its input primitive's vertices (``in vec3 normal[];``
    reads the vertex shader's ``out vec3 normal``); its outputs feed the fragment shader.

    ``denormals`` is how every stage's float arithmetic treats denormals:
    ``"flush"`` to zero, as llvmpipe does (the default), or ``"preserve"``.
    """

    def __init__(self, vertex_source: str | os.PathLike[str], *stage_sources: str | os.PathLike[str],
                 denormals: Denormals = "flush") -> None:
        if len(stage_sources) not in (1, 2):
            raise InputError(f"Program takes a vertex, optionally a geometry, and a fragment shader: "
                             f"{1 + len(stage_sources)} sources given")
        self.vertex: Shader = compile_shader(vertex_source, "vertex", denormals)
        self.geometry: Shader | None = (compile_shader(stage_sources[0], "geometry", denormals)
                                        if len(stage_sources) == 2 else None)
        self.fragment: Shader = compile_shader(stage_sources[-1], "fragment", denormals)
        if self.geometry is not None:
            _link_geometry(self.vertex, self.geometry)
            if "gl_PrimitiveID" in self.fragment.interface.inputs and not self.geometry.writes("gl_PrimitiveID"):
                warnings.warn(f"{self.fragment.source.name} reads gl_PrimitiveID, which {self.geometry.source.name} "
                              "does not write: GL leaves it undefined; it reads 0 here (llvmpipe then draws other "
                              "pictures altogether, its coverage and depth included)", UnwrittenInputWarning,
                              stacklevel=user_stacklevel())
        last = self.geometry or self.vertex             # the stage whose outputs the fragment shader reads
        outputs = last.interface.outputs
        version = max(shader.source.version for shader in self.shaders)
        # Fragment inputs no stage writes: GL links them, undefined; they read 0 here.
        self.unwritten: dict[str, str] = {}
        for name, slot in self.fragment.interface.inputs.items():
            if slot.builtin:
                continue
            if name not in outputs:
                self.unwritten[name] = (f"{self.fragment.source.name}: input {name!r} ({slot.glsl_type}) is written "
                                        f"by no stage ({last.source.name} writes "
                                        f"{sorted(k for k in outputs if not k.startswith('gl_'))}): it reads 0 "
                                        "here; GL leaves it undefined")
                warnings.warn(self.unwritten[name], UnwrittenInputWarning, stacklevel=user_stacklevel())
                continue
            if outputs[name].glsl_type != slot.glsl_type:
                raise LinkError(f"varying {name!r} is {outputs[name].glsl_type} in {last.source.name} "
                                f"but {slot.glsl_type} in {self.fragment.source.name}")
            if outputs[name].interpolation != slot.interpolation and version < 440:
                # GLSL 4.30 and before, 4.3.4/4.5: the qualifiers must match; from 4.40 the fragment's rules.
                raise LinkError(f"varying {name!r} is {outputs[name].interpolation} in {last.source.name} "
                                f"but {slot.interpolation} in {self.fragment.source.name}: GLSL {version} requires "
                                "the same interpolation qualifier in both (4.40 and later take the fragment shader's)")

        self.uniform_defaults: dict[str, np.ndarray] = _linked_defaults(self.shaders)

    @property
    def shaders(self) -> tuple[Shader, ...]:
        """The program's shaders in pipeline order: vertex, geometry (if any), fragment."""
        return tuple(s for s in (self.vertex, self.geometry, self.fragment) if s is not None)

    @property
    def unwritten_inputs(self) -> dict[str, Any]:
        """The fragment shader's input slots that no stage writes (:attr:`unwritten` says why each)."""
        return {name: self.fragment.interface.inputs[name] for name in self.unwritten}

    @property
    def interpolation(self) -> dict[str, str]:
        """Each varying's interpolation qualifier, as the fragment shader declares it."""
        out = {name: s.interpolation for name, s in self.fragment.interface.inputs.items() if not s.builtin}
        if "gl_ClipDistance" in self.fragment.interface.inputs:     # read back, interpolated like a varying
            out["gl_ClipDistance"] = "smooth"
        return out

    @property
    def centroid(self) -> frozenset[str]:
        """The varyings the fragment shader declares ``centroid``."""
        return frozenset(name for name, s in self.fragment.interface.inputs.items()
                         if not s.builtin and s.sampling == "centroid")

    @property
    def sample_inputs(self) -> frozenset[str]:
        """The varyings the fragment shader declares ``sample`` (interpolated at each sample)."""
        return frozenset(name for name, s in self.fragment.interface.inputs.items()
                         if not s.builtin and s.sampling == "sample")

    @property
    def shades_per_sample(self) -> bool:
        """Whether the fragment shader runs once per sample of a multisampled framebuffer, as GL says it does
        when it reads gl_SampleID or gl_SamplePosition or has a ``sample`` input."""
        inputs = self.fragment.interface.inputs
        return bool(self.sample_inputs) or "gl_SampleID" in inputs or "gl_SamplePosition" in inputs

    def stage_uniforms(self, uniforms: Mapping[str, Any],
                       depth_range: tuple[float, float] = (0.0, 1.0)) -> tuple[dict[str, Any], dict[str, Any]]:
        """A draw's uniforms split into the vertex and the fragment stage's, initializers filling in
        those the application does not set (as GL uses them until it does), and gl_DepthRange's
        stand-in set from the draw's ``depth_range``."""
        merged = self._merged(uniforms, depth_range)
        return ({k: v for k, v in merged.items() if k in self.vertex.interface.uniforms},
                {k: v for k, v in merged.items() if k in self.fragment.interface.uniforms})

    def geometry_uniforms(self, uniforms: Mapping[str, Any],
                          depth_range: tuple[float, float] = (0.0, 1.0)) -> dict[str, Any]:
        """A draw's uniforms that the geometry shader declares, as :meth:`stage_uniforms` makes them."""
        merged = self._merged(uniforms, depth_range)
        return {k: v for k, v in merged.items() if self.geometry is not None and k in self.geometry.interface.uniforms}

    def _merged(self, uniforms: Mapping[str, Any], depth_range: tuple[float, float]) -> dict[str, Any]:
        unknown = set(uniforms) - self.uniforms
        if unknown:
            raise InputError(f"no uniform named {sorted(unknown)[0]!r} in {self!r}; it has {sorted(self.uniforms)}")
        merged = {**self.uniform_defaults, **uniforms, **depth_range_uniforms(depth_range)}
        warn_incomplete(merged)
        return merged

    @property
    def uniforms(self) -> set[str]:
        """The uniform names of every stage that an application sets (not those the pipeline fills in)."""
        names = {name for shader in self.shaders for name in shader.interface.uniforms}
        return {name for name in names if not name.startswith(RESERVED_PREFIX)}

    def __repr__(self) -> str:
        return f"Program({', '.join(repr(shader.source.name) for shader in self.shaders)})"


def _link_geometry(vertex: Shader, geometry: Shader) -> None:
    """The geometry shader's inputs against the vertex shader's outputs: each user input an array over
    the input primitive's vertices of the type the vertex shader writes (GLSL 4.60, 4.3.4)."""
    outputs = vertex.interface.outputs
    for name, slot in geometry.interface.inputs.items():
        if slot.builtin:
            continue
        if name not in outputs:
            raise LinkError(f"{geometry.source.name}: input {name!r} ({slot.glsl_type}) is not written by "
                            f"{vertex.source.name} (it writes {sorted(k for k in outputs if not k.startswith('gl_'))})")
        want = f"{outputs[name].glsl_type}[{slot.shape[0]}]"
        if slot.glsl_type != want:
            raise LinkError(f"varying {name!r} is {outputs[name].glsl_type} in {vertex.source.name} but "
                            f"{slot.glsl_type} in {geometry.source.name} (a geometry shader's input is an array "
                            f"of the vertex shader's type over the primitive's vertices: {want})")


def _linked_defaults(shaders: tuple[Shader, ...]) -> dict[str, np.ndarray]:
    """Uniform initializers of the linked program: a uniform is one across the stages, so an initializer
    in any stage is its value in all; two different initializers do not link (GLSL 4.60, 4.3.5)."""
    out: dict[str, np.ndarray] = {}
    where: dict[str, str] = {}
    for shader in shaders:
        for name, value in shader.uniform_defaults.items():
            if name in out and not np.array_equal(out[name], value):
                raise LinkError(f"uniform {name!r} is initialised to {out[name].tolist()} in {where[name]} "
                                f"but to {value.tolist()} in {shader.source.name}")
            out[name], where[name] = value, shader.source.name
    return out


def warn_incomplete(uniforms: Mapping[str, Any]) -> None:
    """Warn for each texture given to a sampler that GL would find incomplete: it samples as (0, 0, 0, 1),
    the classic black texture, and GL says nothing about it."""
    from pipeline.textures.texture import IncompleteTextureWarning, named_textures

    for given, value in uniforms.items():
        for name, texture in named_textures(given, value):
            reason = texture.incomplete()
            if reason is not None:
                warnings.warn(f"uniform {name!r}: the texture is incomplete, so it samples as (0, 0, 0, 1): "
                              f"{reason}", IncompleteTextureWarning, stacklevel=user_stacklevel())

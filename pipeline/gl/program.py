"""Program: a vertex and a fragment shader linked as GL links them."""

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
    """``Program(vertex_source, fragment_source)``: GLSL text or paths, compiled with glslang.

    ``denormals`` is how both stages' float arithmetic treats denormals:
    ``"flush"`` to zero, as llvmpipe does (the default), or ``"preserve"``.
    """

    def __init__(self, vertex_source: str | os.PathLike[str], fragment_source: str | os.PathLike[str],
                 denormals: Denormals = "flush") -> None:
        self.vertex: Shader = compile_shader(vertex_source, "vertex", denormals)
        self.fragment: Shader = compile_shader(fragment_source, "fragment", denormals)
        outputs = self.vertex.interface.outputs
        version = max(self.vertex.source.version, self.fragment.source.version)
        # Fragment inputs no stage writes: GL links them, undefined; they read 0 here.
        self.unwritten: dict[str, str] = {}
        for name, slot in self.fragment.interface.inputs.items():
            if slot.builtin:
                continue
            if name not in outputs:
                self.unwritten[name] = (f"{self.fragment.source.name}: input {name!r} ({slot.glsl_type}) is written "
                                        f"by no stage ({self.vertex.source.name} writes "
                                        f"{sorted(k for k in outputs if not k.startswith('gl_'))}): it reads 0 "
                                        "here; GL leaves it undefined")
                warnings.warn(self.unwritten[name], UnwrittenInputWarning, stacklevel=user_stacklevel())
                continue
            if outputs[name].glsl_type != slot.glsl_type:
                raise LinkError(f"varying {name!r} is {outputs[name].glsl_type} in {self.vertex.source.name} "
                                f"but {slot.glsl_type} in {self.fragment.source.name}")
            if outputs[name].interpolation != slot.interpolation and version < 440:
                # GLSL 4.30 and before, 4.3.4/4.5: the qualifiers must match; from 4.40 the fragment's rules.
                raise LinkError(f"varying {name!r} is {outputs[name].interpolation} in {self.vertex.source.name} "
                                f"but {slot.interpolation} in {self.fragment.source.name}: GLSL {version} requires "
                                "the same interpolation qualifier in both (4.40 and later take the fragment shader's)")

        self.uniform_defaults: dict[str, np.ndarray] = _linked_defaults(self.vertex, self.fragment)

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
        unknown = set(uniforms) - self.uniforms
        if unknown:
            raise InputError(f"no uniform named {sorted(unknown)[0]!r} in {self!r}; it has {sorted(self.uniforms)}")
        merged = {**self.uniform_defaults, **uniforms, **depth_range_uniforms(depth_range)}
        warn_incomplete(merged)
        return ({k: v for k, v in merged.items() if k in self.vertex.interface.uniforms},
                {k: v for k, v in merged.items() if k in self.fragment.interface.uniforms})

    @property
    def uniforms(self) -> set[str]:
        """The uniform names of both stages that an application sets (not those the pipeline fills in)."""
        names = set(self.vertex.interface.uniforms) | set(self.fragment.interface.uniforms)
        return {name for name in names if not name.startswith(RESERVED_PREFIX)}

    def __repr__(self) -> str:
        return f"Program({self.vertex.source.name!r}, {self.fragment.source.name!r})"


def _linked_defaults(vertex: Shader, fragment: Shader) -> dict[str, np.ndarray]:
    """Uniform initializers of the linked program: a uniform is one across the stages, so an initializer
    in either stage is its value in both; two different initializers do not link (GLSL 4.60, 4.3.5)."""
    out = dict(vertex.uniform_defaults)
    for name, value in fragment.uniform_defaults.items():
        if name in out and not np.array_equal(out[name], value):
            raise LinkError(f"uniform {name!r} is initialised to {out[name].tolist()} in {vertex.source.name} "
                            f"but to {value.tolist()} in {fragment.source.name}")
        out[name] = value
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

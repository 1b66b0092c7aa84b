"""Program: a vertex and a fragment shader linked as GL links them."""

from __future__ import annotations

import os

from pipeline.errors import PipelineError
from pipeline.glsl import Shader, compile_shader


class LinkError(PipelineError, ValueError):
    """The shaders do not fit together: a varying the fragment shader reads is not written."""


class Program:
    """``Program(vertex_source, fragment_source)``: GLSL text or paths, compiled with glslang."""

    def __init__(self, vertex_source: str | os.PathLike[str], fragment_source: str | os.PathLike[str]) -> None:
        self.vertex: Shader = compile_shader(vertex_source, "vertex")
        self.fragment: Shader = compile_shader(fragment_source, "fragment")
        outputs = self.vertex.interface.outputs
        for name, slot in self.fragment.interface.inputs.items():
            if slot.builtin:
                continue
            if name not in outputs:
                raise LinkError(f"{self.fragment.source.name}: input {name!r} ({slot.glsl_type}) is not written "
                                f"by {self.vertex.source.name}, which writes {sorted(k for k in outputs if not k.startswith('gl_'))}")
            if outputs[name].glsl_type != slot.glsl_type:
                raise LinkError(f"varying {name!r} is {outputs[name].glsl_type} in {self.vertex.source.name} "
                                f"but {slot.glsl_type} in {self.fragment.source.name}")

    @property
    def interpolation(self) -> dict[str, str]:
        """Each varying's interpolation qualifier, as the fragment shader declares it."""
        return {name: s.interpolation for name, s in self.fragment.interface.inputs.items() if not s.builtin}

    @property
    def uniforms(self) -> set[str]:
        """The uniform names of both stages."""
        return set(self.vertex.interface.uniforms) | set(self.fragment.interface.uniforms)

    def __repr__(self) -> str:
        return f"Program({self.vertex.source.name!r}, {self.fragment.source.name!r})"

"""GLSL on the CPU: glslang compiles it to SPIR-V, our executor runs the SPIR-V in NumPy."""

from pipeline.glsl.frontend.compiler import ShaderCompileError
from pipeline.glsl.frontend.interface import Interface, Slot
from pipeline.glsl.frontend.module import UnsupportedInstruction
from pipeline.glsl.shader import Outputs, Shader, TraceStep, compile_shader

__all__ = ["Interface", "Outputs", "Shader", "ShaderCompileError", "Slot", "TraceStep",
           "UnsupportedInstruction", "compile_shader"]

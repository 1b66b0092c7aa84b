"""GLSL to a SPIR-V module: glslang, the source adaptation, the SPIR-V grammar, the module and its interface."""

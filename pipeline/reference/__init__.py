"""The reference OpenGL implementation (Mesa llvmpipe via moderngl)."""

from pipeline.reference.context import describe, offscreen, reference_context

__all__ = ["describe", "offscreen", "reference_context"]

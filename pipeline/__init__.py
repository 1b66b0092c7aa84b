"""pipeline: an OpenGL-style graphics pipeline emulated in NumPy."""

__version__ = "0.1.0"

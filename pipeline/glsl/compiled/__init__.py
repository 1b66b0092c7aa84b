"""Shaders compiled to native code (Numba) from the module the executor runs, bit for bit its results."""

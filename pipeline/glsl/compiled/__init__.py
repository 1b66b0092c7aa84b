"""Shaders compiled to native code (Numba) from the module the executor runs, bit for bit its results."""

from pipeline.numba_start import prepare

prepare()

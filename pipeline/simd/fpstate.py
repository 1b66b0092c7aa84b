"""Denormals in shader arithmetic: flushed to zero as llvmpipe flushes them, or kept (IEEE 754).

llvmpipe's generated shader code sets the SSE control register's
flush-to-zero (FTZ) and denormals-are-zero (DAZ) bits on entry
(gallivm's ``lp_build_fpstate_set_denorms_zero``): a float result too small
to be normal becomes zero of its sign, and a denormal operand reads as zero.
Loads, stores and bit casts (``floatBitsToInt``) are not arithmetic and keep
every bit. GLSL allows both readings (GLSL 4.60, 4.7.1: "denormalized values
... may be flushed to zero").

Our executor's arithmetic is NumPy's, compiled to the same SSE/AVX
instructions, so the same two bits give the same results, bit for bit, at
no cost: :func:`denormal_mode` sets them (MXCSR, per thread) for the length of
a shader run and restores them after. The register is read and written by
two four-byte x86-64 routines (``stmxcsr``/``ldmxcsr``, :mod:`pipeline.simd.x86`),
since neither C nor NumPy exposes it. On other machines
the flags are not available and denormals are kept; :func:`flush_available`
says which.
"""

from __future__ import annotations

import ctypes
from collections.abc import Iterator
from contextlib import contextmanager
from functools import lru_cache
from typing import Literal

from pipeline.simd import x86

Denormals = Literal["flush", "preserve"]
DENORMAL_MODES = ("flush", "preserve")

_FTZ = 0x8000        # MXCSR bit 15: flush results to zero
_DAZ = 0x0040        # MXCSR bit 6: denormal operands are zero


@lru_cache(maxsize=1)
def _mxcsr_access():
    """(read, write) callables of the calling thread's MXCSR, or None off x86-64."""
    read = x86.routine("stmxcsr", ctypes.POINTER(ctypes.c_uint32))
    write = x86.routine("ldmxcsr", ctypes.POINTER(ctypes.c_uint32))
    if read is None or write is None:
        return None

    def get() -> int:
        value = ctypes.c_uint32()
        read(ctypes.byref(value))
        return value.value

    def put(value: int) -> None:
        write(ctypes.byref(ctypes.c_uint32(value)))

    return get, put


def flush_available() -> bool:
    """Whether this machine can flush denormals as llvmpipe does (x86-64)."""
    return _mxcsr_access() is not None


def check_denormals(mode: object) -> None:
    """Refuse anything but "flush" or "preserve"."""
    if mode not in DENORMAL_MODES:
        from pipeline.errors import InputError

        raise InputError(f"denormals must be 'flush' or 'preserve', got {mode!r}")


@contextmanager
def denormal_mode(mode: Denormals) -> Iterator[None]:
    """Run the ``with`` block with float denormals flushed (``"flush"``, llvmpipe's FTZ + DAZ) or kept
    (``"preserve"``), on the calling thread; the previous setting comes back afterwards."""
    access = _mxcsr_access()
    if access is None:
        yield
        return
    get, put = access
    before = get()
    put(before | _FTZ | _DAZ if mode == "flush" else before & ~(_FTZ | _DAZ))
    try:
        yield
    finally:
        put(before)

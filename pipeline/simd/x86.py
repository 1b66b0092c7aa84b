"""The few x86-64 instructions llvmpipe's results depend on that neither C nor NumPy exposes.

Each is a routine of a few bytes placed in an executable page and called
through ctypes: ``stmxcsr``/``ldmxcsr`` for the denormal flags
(:mod:`pipeline.simd.fpstate`) and ``rsqrtps``, the CPU's reciprocal square
root estimate, which llvmpipe's sRGB encoding uses (its 12-bit result is
the processor's own, so we ask the processor). On other machines there is
no page: callers fall back to exact arithmetic.
"""

from __future__ import annotations

import ctypes
import mmap
import platform
from functools import lru_cache

import numpy as np

_STMXCSR = bytes([0x0F, 0xAE, 0x1F, 0xC3])          # stmxcsr [rdi]; ret
_LDMXCSR = bytes([0x0F, 0xAE, 0x17, 0xC3])          # ldmxcsr [rdi]; ret
_RSQRTPS = bytes([                                   # (float *in, float *out, long n), n a multiple of 4
    0x48, 0x85, 0xD2,                                # test rdx, rdx
    0x74, 0x17,                                      # jz ret
    0x0F, 0x10, 0x07,                                # movups xmm0, [rdi]
    0x0F, 0x52, 0xC0,                                # rsqrtps xmm0, xmm0
    0x0F, 0x11, 0x06,                                # movups [rsi], xmm0
    0x48, 0x83, 0xC7, 0x10,                          # add rdi, 16
    0x48, 0x83, 0xC6, 0x10,                          # add rsi, 16
    0x48, 0x83, 0xEA, 0x04,                          # sub rdx, 4
    0xEB, 0xE4,                                      # jmp test
    0xC3])                                           # ret


@lru_cache(maxsize=1)
def _page() -> tuple[mmap.mmap, int] | None:
    """An executable page holding every routine, and its address; None off x86-64 or where refused."""
    if platform.machine().lower() not in ("x86_64", "amd64"):
        return None
    try:
        page = mmap.mmap(-1, mmap.PAGESIZE, prot=mmap.PROT_READ | mmap.PROT_WRITE | mmap.PROT_EXEC)
    except (OSError, ValueError):          # a system that refuses executable pages
        return None
    page.write(_STMXCSR + _LDMXCSR + _RSQRTPS)
    return page, ctypes.addressof(ctypes.c_char.from_buffer(page))


def routine(name: str, *argtypes):
    """The named routine ("stmxcsr", "ldmxcsr", "rsqrtps") as a ctypes function, or None."""
    page = _page()
    if page is None:
        return None
    offset = {"stmxcsr": 0, "ldmxcsr": len(_STMXCSR), "rsqrtps": len(_STMXCSR) + len(_LDMXCSR)}[name]
    return ctypes.CFUNCTYPE(None, *argtypes)(page[1] + offset)


@lru_cache(maxsize=1)
def _rsqrtps():
    return routine("rsqrtps", ctypes.c_void_p, ctypes.c_void_p, ctypes.c_long)


def rsqrt_estimate(x: np.ndarray) -> np.ndarray:
    """1 / sqrt(x) as this CPU's ``rsqrtps`` estimates it (12 bits), float32; exact off x86-64."""
    x = np.ascontiguousarray(x, np.float32)
    run = _rsqrtps()
    if run is None:
        with np.errstate(divide="ignore"):
            return (np.float32(1) / np.sqrt(x)).astype(np.float32)
    n = x.size
    padded = np.zeros(-(-n // 4) * 4, np.float32)
    padded[:n] = x.reshape(-1)
    out = np.empty_like(padded)
    run(padded.ctypes.data, out.ctypes.data, len(padded))
    return out[:n].reshape(x.shape)

"""The names a generated kernel's source uses besides its registers: NumPy, the casts, the runtime helpers."""

import numpy as np

from pipeline.glsl.compiled.runtime import (  # noqa: F401
    bit_count,
    bit_reverse,
    bitfield_insert,
    bitfield_sextract,
    bitfield_uextract,
    call_loop,
    clip,
    f2i,
    f2u,
    fexp,
    fexp2,
    find_lsb,
    find_smsb,
    find_umsb,
    flog,
    flog2,
    fma_once,
    fmax,
    fmin,
    fmod,
    fpow,
    fsign,
    index,
    pack_snorm,
    pack_unorm,
    sar,
    sdiv,
    shl,
    shr,
    smod,
    smoothstep,
    srem,
    ssign,
    to_int,
    to_uint,
    u2f,
    udiv,
    umod,
    unpack_snorm,
    unpack_unorm,
)
from pipeline.numba_start import numba  # noqa: F401

F32, I32, U32, I64, U64 = np.float32, np.int32, np.uint32, np.int64, np.uint64
ZERO, ONE, TWO = F32(0), F32(1), F32(2)
RADIANS, DEGREES = F32(np.pi / 180), F32(180 / np.pi)      # the executor's std450 constants

"""Internal formats: how each stores its texels, and the conversions llvmpipe makes between storage and
the float values a shader reads (sRGB decoding on reads, encoding and rounding on glGenerateMipmap's writes)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pipeline.simd.float32 import fma
from pipeline.simd.x86 import rsqrt_estimate

F32 = np.float32


@dataclass(frozen=True)
class Format:
    """One internal format: components, how texels are stored and read, and GL's enum for it."""

    name: str
    components: int
    dtype: np.dtype            # what the caller's data holds
    kind: str                  # "unorm", "srgb", "float", "int", "uint", "depth"
    gl_enum: int

    @property
    def integer(self) -> bool:
        """Sampled by isampler / usampler, never filtered."""
        return self.kind in ("int", "uint")


FORMATS: dict[str, Format] = {f.name: f for f in (
    Format("r8", 1, np.dtype(np.uint8), "unorm", 0x8229),
    Format("rg8", 2, np.dtype(np.uint8), "unorm", 0x822B),
    Format("rgb8", 3, np.dtype(np.uint8), "unorm", 0x8051),
    Format("rgba8", 4, np.dtype(np.uint8), "unorm", 0x8058),
    Format("srgb8_alpha8", 4, np.dtype(np.uint8), "srgb", 0x8C43),
    Format("r32f", 1, np.dtype(np.float32), "float", 0x822E),
    Format("rg32f", 2, np.dtype(np.float32), "float", 0x8230),
    Format("rgba16f", 4, np.dtype(np.float16), "float", 0x881A),
    Format("rgba32f", 4, np.dtype(np.float32), "float", 0x8814),
    Format("r32i", 1, np.dtype(np.int32), "int", 0x8235),
    Format("r32ui", 1, np.dtype(np.uint32), "uint", 0x8236),
    Format("rgba8ui", 4, np.dtype(np.uint8), "uint", 0x8D7C),
    Format("depth_component32f", 1, np.dtype(np.float32), "depth", 0x8CAC),
)}


def srgb_to_linear(v: np.ndarray) -> np.ndarray:
    """sRGB-encoded 8-bit values (as float32 0..255) to linear, as llvmpipe decodes them
    (``lp_build_srgb_to_linear``): a cubic fitted to GL's curve (GL 4.6, 8.24), within 0.35/255 of it."""
    v = np.asarray(v, np.float32)
    f = np.float32
    c0, c1 = f(0.0023), f(0.0030) / f(255)
    c2, c3 = f(0.6935) / (f(255) * f(255)), f(0.3012) / (f(255) * f(255) * f(255))
    v2 = v * v
    cubic = fma(fma(v2, np.full_like(v, c3), np.full_like(v, c1)), v, fma(v2, np.full_like(v, c2), np.full_like(v, c0)))
    return np.where(v <= 15, v * f(1 / (12.6 * 255)), cubic).astype(np.float32)


# sRGB decode of each 8-bit value.
SRGB_TABLE = srgb_to_linear(np.arange(256, dtype=np.float32))


def encode(values: np.ndarray, fmt: Format) -> np.ndarray:
    """Filtered values back to the format's storage (what glGenerateMipmap's blit writes)."""
    kind = fmt.kind
    if kind == "unorm":
        return np.rint(values * F32(255)).astype(np.uint8)
    if kind == "srgb":
        out = np.empty(values.shape, np.uint8)
        out[:, :3] = linear_to_srgb8(values[:, :3])
        out[:, 3] = np.rint(np.clip(values[:, 3], 0, 1) * F32(255))
        return out
    if fmt.dtype == np.float16:
        return to_half_toward_zero(values)
    return values.astype(fmt.dtype)


def to_half_toward_zero(values: np.ndarray) -> np.ndarray:
    """float32 to float16 rounded toward zero, as llvmpipe's blit stores half floats (measured)."""
    half = values.astype(np.float16)
    away = np.abs(half.astype(F32)) > np.abs(values)
    return np.where(away, np.nextafter(half, np.float16(0)), half).astype(np.float16)


def linear_to_srgb8(c: np.ndarray) -> np.ndarray:
    """Linear values to 8-bit sRGB as llvmpipe encodes them (``lp_build_linear_to_srgb``): 12.92 x 255 up
    to 0.0031308, else a x^0.375 + b x^0.5 + c (its fit of GL's curve), rounded, the roots taken with
    the CPU's reciprocal square root estimate as llvmpipe takes them (:func:`pipeline.simd.x86.rsqrt_estimate`)."""
    x = np.clip(c.astype(F32), F32(0), F32(1))
    with np.errstate(invalid="ignore"):                 # 0 * inf at x = 0, where the linear part is taken
        x05 = (x * rsqrt_estimate(x)).astype(F32)
        x0375 = rsqrt_estimate(rsqrt_estimate((x05 * x).astype(F32)))
    a, b, cc = F32(0.675 * 1.0622 * 255.0), F32(0.325 * 1.0622 * 255.0), F32(-0.0620 * 255.0)
    curve = ((a * x0375).astype(F32) + fma(np.full(x.shape, b, F32), x05, np.full(x.shape, cc, F32))).astype(F32)
    encoded = np.where(x <= F32(0.0031308), (x * F32(12.92 * 255.0)).astype(F32), curve)
    return np.clip(np.rint(encoded), 0, 255).astype(np.uint8)

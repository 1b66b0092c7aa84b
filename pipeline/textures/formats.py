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
    """One internal format: components, how texels are stored and read, and GL's enum for it.

    ``components`` and ``dtype`` are the caller's data per texel, laid out as glTexImage takes it; a
    ``packing`` format takes one 32-bit word per texel in GL's packed layout (the pixel type named after
    it: GL_UNSIGNED_INT_2_10_10_10_REV, _10F_11F_11F_REV, _5_9_9_9_REV, _24_8) and reads ``channels``
    values out of it. ``bits`` is the width of a normalised (or fixed-point depth) channel.
    """

    name: str
    components: int            # per texel in the caller's data
    dtype: np.dtype            # what the caller's data holds
    kind: str                  # "unorm", "snorm", "srgb", "float", "int", "uint", "depth"
    gl_enum: int
    packing: str = ""          # "rgb10_a2", "r11f_g11f_b10f", "rgb9_e5", "depth24_stencil8", or "" (one value each)
    bits: int = 0              # normalised channels: their width (0: the dtype's)

    @property
    def integer(self) -> bool:
        """Sampled by isampler / usampler, never filtered."""
        return self.kind in ("int", "uint")

    @property
    def channels(self) -> int:
        """The values a shader reads of each texel, before GL completes them with (0, 0, 0, 1)."""
        return {"rgb10_a2": 4, "r11f_g11f_b10f": 3, "rgb9_e5": 3, "depth24_stencil8": 1}.get(self.packing,
                                                                                            self.components)

    @property
    def fits_8unorm(self) -> bool:
        """Filtered on llvmpipe's 8-bit path (``util_format_fits_8unorm``): one byte per normalised channel."""
        return self.kind == "unorm" and self.dtype == np.uint8 and not self.packing

    @property
    def fixed_depth(self) -> bool:
        """A depth format stored in fixed point (depth16, depth24): the shadow compare clamps its reference."""
        return self.kind == "depth" and self.dtype.kind != "f"

    @property
    def generates(self) -> bool:
        """Whether glGenerateMipmap's levels are made here as llvmpipe makes them (8-bit, sRGB, float)."""
        return (self.fits_8unorm or self.kind == "srgb" or self.dtype.kind == "f") and not self.packing


def _formats() -> dict[str, Format]:
    u1, i1, u2, i2, u4, i4 = (np.dtype(t) for t in (np.uint8, np.int8, np.uint16, np.int16, np.uint32, np.int32))
    f2, f4 = np.dtype(np.float16), np.dtype(np.float32)
    table = [
        Format("r8", 1, u1, "unorm", 0x8229), Format("rg8", 2, u1, "unorm", 0x822B),
        Format("rgb8", 3, u1, "unorm", 0x8051), Format("rgba8", 4, u1, "unorm", 0x8058),
        Format("srgb8_alpha8", 4, u1, "srgb", 0x8C43),
        Format("r16", 1, u2, "unorm", 0x822A), Format("rg16", 2, u2, "unorm", 0x822C),
        Format("rgba16", 4, u2, "unorm", 0x805B),
        Format("r8_snorm", 1, i1, "snorm", 0x8F94), Format("rg8_snorm", 2, i1, "snorm", 0x8F95),
        Format("rgba8_snorm", 4, i1, "snorm", 0x8F97),
        Format("r16_snorm", 1, i2, "snorm", 0x8F98), Format("rg16_snorm", 2, i2, "snorm", 0x8F99),
        Format("rgba16_snorm", 4, i2, "snorm", 0x8F9B),
        Format("rgb10_a2", 1, u4, "unorm", 0x8059, "rgb10_a2", 10),
        Format("r16f", 1, f2, "float", 0x822D), Format("rg16f", 2, f2, "float", 0x822F),
        Format("rgba16f", 4, f2, "float", 0x881A),
        Format("r32f", 1, f4, "float", 0x822E), Format("rg32f", 2, f4, "float", 0x8230),
        Format("rgba32f", 4, f4, "float", 0x8814),
        Format("r11f_g11f_b10f", 1, u4, "float", 0x8C3A, "r11f_g11f_b10f"),
        Format("rgb9_e5", 1, u4, "float", 0x8C3D, "rgb9_e5"),
        Format("rgb10_a2ui", 1, u4, "uint", 0x906F, "rgb10_a2"),
        Format("depth_component16", 1, u2, "depth", 0x81A5),
        Format("depth_component24", 1, u4, "depth", 0x81A6, bits=24),
        Format("depth24_stencil8", 1, u4, "depth", 0x88F0, "depth24_stencil8", 24),
        Format("depth_component32f", 1, f4, "depth", 0x8CAC),
    ]
    # The integer formats: 8, 16 and 32 bits, signed and not, 1, 2 and 4 components.
    enums = {("i", 1, 8): 0x8231, ("u", 1, 8): 0x8232, ("i", 1, 16): 0x8233, ("u", 1, 16): 0x8234,
             ("i", 1, 32): 0x8235, ("u", 1, 32): 0x8236, ("i", 2, 8): 0x8237, ("u", 2, 8): 0x8238,
             ("i", 2, 16): 0x8239, ("u", 2, 16): 0x823A, ("i", 2, 32): 0x823B, ("u", 2, 32): 0x823C,
             ("u", 4, 32): 0x8D70, ("u", 4, 16): 0x8D76, ("u", 4, 8): 0x8D7C, ("i", 4, 32): 0x8D82,
             ("i", 4, 16): 0x8D88, ("i", 4, 8): 0x8D8E}
    for (sign, n, width), enum in enums.items():
        table.append(Format(f"{'rgba'[:n]}{width}{sign}{'' if sign == 'i' else 'i'}", n,
                            np.dtype(f"{sign}{width // 8}"), "int" if sign == "i" else "uint", enum))
    return {f.name: f for f in table}


FORMATS: dict[str, Format] = _formats()


def decode(raw: np.ndarray, fmt: Format) -> np.ndarray:
    """Stored texels (..., components) as the values a shader reads (..., channels), as llvmpipe converts
    them (``lp_build_unpack_rgba_soa``): an n-bit unsigned normalised value times the float32 of
    1 / (2^n - 1), a signed one times that of 1 / (2^(n-1) - 1), at least -1 (the most negative value,
    -128 of an 8-bit one, reads -1), small floats exactly."""
    if fmt.packing:
        return _unpack(raw[..., 0], fmt)
    if fmt.kind in ("unorm", "depth") and fmt.dtype.kind != "f":
        return raw.astype(F32) * F32(1 / (2 ** (fmt.bits or 8 * fmt.dtype.itemsize) - 1))
    if fmt.kind == "snorm":             # the most negative value would read below -1: clamped
        return np.maximum(raw.astype(F32) * F32(1 / (2 ** (8 * fmt.dtype.itemsize - 1) - 1)), F32(-1))
    if fmt.kind == "srgb":
        values = np.empty(raw.shape, F32)
        values[..., :3] = SRGB_TABLE[raw[..., :3]]
        values[..., 3] = raw[..., 3].astype(F32) * F32(1 / 255)
        return values
    return raw.astype({"int": np.int32, "uint": np.uint32}.get(fmt.kind, F32))


def _unpack(word: np.ndarray, fmt: Format) -> np.ndarray:
    """The channels of packed 32-bit texels, GL's first channel in the lowest bits."""
    word = word.astype(np.uint32)
    if fmt.packing == "depth24_stencil8":               # GL_UNSIGNED_INT_24_8: depth in the high 24 bits
        return ((word >> np.uint32(8)).astype(F32) * F32(1 / (2**24 - 1)))[..., None]
    if fmt.packing == "rgb10_a2":
        channels = np.stack([(word >> np.uint32(shift)) & np.uint32(mask) for shift, mask in
                             ((0, 0x3FF), (10, 0x3FF), (20, 0x3FF), (30, 0x3))], axis=-1)
        if fmt.kind == "uint":
            return channels
        values = channels.astype(F32)
        values[..., :3] *= F32(1 / 1023)
        values[..., 3] *= F32(1 / 3)
        return values
    if fmt.packing == "rgb9_e5":                        # value = mantissa 2^(exponent - 15 - 9)
        scale = np.ldexp(1.0, (word >> np.uint32(27)).astype(np.int32) - 24)
        return np.stack([((word >> np.uint32(shift)) & np.uint32(0x1FF)) * scale for shift in (0, 9, 18)],
                        axis=-1).astype(F32)
    return np.stack([_small_float(word >> np.uint32(0), 6), _small_float(word >> np.uint32(11), 6),
                     _small_float(word >> np.uint32(22), 5)], axis=-1)


def _small_float(bits: np.ndarray, mantissa_bits: int) -> np.ndarray:
    """Unsigned 11- or 10-bit floats (5 exponent bits, bias 15) to float32, exactly; the exponent 31 is
    infinity or NaN, as in half floats."""
    mantissa = (bits & np.uint32((1 << mantissa_bits) - 1)).astype(np.float64)
    exponent = ((bits >> np.uint32(mantissa_bits)) & np.uint32(0x1F)).astype(np.int32)
    normal = np.ldexp(1.0 + mantissa / (1 << mantissa_bits), exponent - 15)
    denormal = np.ldexp(mantissa / (1 << mantissa_bits), -14)
    special = np.where(mantissa == 0, np.inf, np.nan)
    return np.where(exponent == 31, special, np.where(exponent == 0, denormal, normal)).astype(F32)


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

"""The framebuffer: RGBA8 colour, a depth buffer of one of GL's depth formats and an optional 8-bit stencil
buffer, in GL window order (row 0 at the bottom)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from pipeline.errors import InputError, InputTypeError, shown
from pipeline.textures.formats import FORMATS, linear_to_srgb8, to_half_toward_zero
from pipeline.textures.texture import Texture

# Larger than any GL implementation's GL_MAX_RENDERBUFFER_SIZE of today; and a
# 16384^2 colour + depth buffer is already 2 GiB.
MAX_SIZE = 16384

# GL's depth attachment formats: bits of the unsigned normalised depth (0: float32) and whether 8 stencil
# bits come with it. llvmpipe stores them as Z16_UNORM, Z24X8_UNORM, Z32_FLOAT, Z24_UNORM_S8_UINT and
# Z32_FLOAT_S8X24_UINT.
DEPTH_FORMATS = {"depth16": (16, False), "depth24": (24, False), "depth32f": (0, False),
                 "depth24_stencil8": (24, True), "depth32f_stencil8": (0, True)}
# GL's colour attachment formats (glTexImage2D's internal formats, lower case without GL_): components, the
# NumPy type they are stored in, and the kind of conversion a write makes (GL 4.6, 17.3.7 and 8.24).
COLOR_FORMATS = {"rgba8": (4, np.uint8, "unorm"), "srgb8_alpha8": (4, np.uint8, "srgb"),
                 "r8": (1, np.uint8, "unorm"), "rg8": (2, np.uint8, "unorm"),
                 "rgba16f": (4, np.float16, "float"), "rgba32f": (4, np.float32, "float"),
                 "r32f": (1, np.float32, "float"), "rg32f": (2, np.float32, "float"),
                 "r32i": (1, np.int32, "int"), "rgba32i": (4, np.int32, "int"),
                 "r32ui": (1, np.uint32, "int"), "rgba32ui": (4, np.uint32, "int")}
MAX_DRAW_BUFFERS = 8        # GL_MAX_COLOR_ATTACHMENTS as llvmpipe reports it (and GL_MAX_DRAW_BUFFERS)
# GL_MAX_SAMPLES as llvmpipe reports it; it has one multisampled count, so glRenderbufferStorageMultisample
# with 1 to 4 samples makes 4 (GL_SAMPLES reads 4), and 0 a single-sample buffer.
MAX_SAMPLES = 4


class Framebuffer:
    """``fb.color`` (H, W, 4) uint8, ``fb.depth`` (H, W) float32 and, with a stencil format, ``fb.stencil``
    (H, W) uint8 (else None); ``fb.image()`` is top-down for files.

    ``depth`` names the depth attachment's format (:data:`DEPTH_FORMATS`, as
    glRenderbufferStorage names it without ``GL_`` and ``_COMPONENT``).
    ``fb.depth`` holds the stored values as floats whatever the format: for
    the unsigned normalised ones, k / (2^bits - 1) of the stored integer k
    (:meth:`depth_bits` gives k back exactly).

    ``origin`` is the window coordinates of pixel (0, 0): a framebuffer with another origin holds a window
    of a larger frame (a tile), and a draw into it with the larger frame's viewport rasterises and shades
    in the larger frame's window coordinates, only inside the window, so its pixels are the larger frame's
    bit for bit, with memory for the window alone.

    ``samples`` is glRenderbufferStorageMultisample's: 0 (the default) a
    single-sample framebuffer, 1 to :data:`MAX_SAMPLES` one of 4 samples a pixel
    (llvmpipe's only count; ``fb.samples`` is GL_SAMPLES, 0 or 4). A
    multisampled one holds every sample: ``fb.color`` (H, W, 4 samples, 4),
    ``fb.depth`` and ``fb.stencil`` (H, W, 4); as in GL it is read by a blit
    to a single-sample framebuffer (:func:`pipeline.gl.pixels.blit`, the resolve).
    """

    def __init__(self, width: int, height: int, depth: str = "depth32f", color: str | tuple[str, ...] = "rgba8",
                 origin: tuple[int, int] = (0, 0), samples: int = 0) -> None:
        for name, value in (("width", width), ("height", height), ("origin x", origin[0]), ("origin y", origin[1])):
            if not isinstance(value, (int, np.integer)) or isinstance(value, bool):
                raise InputError(f"framebuffer {name} must be an integer, got {shown(value)}")
            if not (1 if name in ("width", "height") else 0) <= value <= MAX_SIZE:
                raise InputError(f"framebuffer {name} must be in [{int(name in ('width', 'height'))}, {MAX_SIZE}], "
                                 f"got {value}")
        if depth not in DEPTH_FORMATS:
            raise InputError(f"framebuffer depth must be one of {', '.join(DEPTH_FORMATS)}, got {shown(depth)}")
        formats = (color,) if isinstance(color, str) else color
        if not (isinstance(formats, (tuple, list)) and 1 <= len(formats) <= MAX_DRAW_BUFFERS
                and all(f in COLOR_FORMATS for f in formats)):
            raise InputError(f"framebuffer color must be a format or a tuple of 1 to {MAX_DRAW_BUFFERS} formats "
                             f"(GL_MAX_COLOR_ATTACHMENTS), each one of {', '.join(COLOR_FORMATS)}, got {shown(color)}")
        if not (isinstance(samples, (int, np.integer)) and not isinstance(samples, bool)
                and 0 <= samples <= MAX_SAMPLES):
            raise InputError(f"framebuffer samples must be a whole number in [0, {MAX_SAMPLES}] (GL_MAX_SAMPLES), "
                             f"got {shown(samples)}")
        self._allocate(int(width), int(height), depth, tuple(formats), (int(origin[0]), int(origin[1])),
                       MAX_SAMPLES if samples else 0)

    def _allocate(self, width: int, height: int, depth: str, formats: tuple[str, ...], origin: tuple[int, int],
                  samples: int) -> None:
        self.width, self.height = width, height
        self.origin = origin
        self.depth_format = depth
        self.depth_unorm_bits, has_stencil = DEPTH_FORMATS[depth]
        self.color_formats = formats
        self.samples = samples
        self.sample_buffer: Framebuffer | None = None
        if samples:
            # The samples side by side: sample s of pixel (x, y) is pixel (S x + s, y) of a framebuffer
            # S times as wide, which the per-fragment stages write as any other; the views are (H, W, S, ...).
            inner = self.sample_buffer = Framebuffer.__new__(Framebuffer)
            inner._allocate(width * samples, height, depth, formats, (origin[0] * samples, origin[1]), 0)
            self.attachments = [a.reshape(height, width, samples, -1) for a in inner.attachments]
            self.depth = inner.depth.reshape(height, width, samples)
            self.stencil = None if inner.stencil is None else inner.stencil.reshape(height, width, samples)
        else:
            # Attachment i: (H, W, components) of its storage type; fb.color is attachment 0.
            self.attachments = [np.zeros((height, width, COLOR_FORMATS[f][0]), dtype=COLOR_FORMATS[f][1])
                                for f in formats]
            self.depth = np.ones((height, width), dtype=np.float32)
            self.stencil = np.zeros((height, width), dtype=np.uint8) if has_stencil else None
        self.color = self.attachments[0]
        self._scratch: np.ndarray | None = None

    def __repr__(self) -> str:
        extra = "" if self.depth_format == "depth32f" else f", depth={self.depth_format!r}"
        if self.color_formats != ("rgba8",):
            extra += f", color={self.color_formats!r}"
        if any(self.origin):
            extra += f", origin={self.origin}"
        if self.samples:
            extra += f", samples={self.samples}"
        return f"Framebuffer({self.width}, {self.height}{extra})"

    @property
    def plain(self) -> bool:
        """One RGBA8 colour attachment: what the compiled twins and the fast write paths take."""
        return self.color_formats == ("rgba8",) and not self.samples

    def clear(self, color: ArrayLike | None = (0.0, 0.0, 0.0, 1.0), depth: float | None = 1.0,
              stencil: int | None = None, scissor: tuple[int, int, int, int] | None = None) -> None:
        """glClear: colour given as floats (clamped to [0, 1] for the 8-bit attachments; an integer attachment
        gets the float32 bits, as llvmpipe clears one), depth clamped to [0, 1] (and stored in the
        depth format), stencil a whole number of which the buffer keeps the low 8 bits; None leaves it.
        ``scissor`` (x, y, width, height), if given, is the GL_SCISSOR_TEST box, which limits glClear too."""
        region = (slice(None), slice(None)) if scissor is None else _scissor_region(self, scissor)
        if color is not None:
            c = np.asarray(color, dtype=np.float64)
            if c.shape != (4,) or not np.all(np.isfinite(c)):
                raise InputError(f"clear color must be 4 finite floats, got {shown(color)}")
            for i, fmt in enumerate(self.color_formats):
                components, dtype, kind = COLOR_FORMATS[fmt]
                if kind == "int":       # undefined in GL; llvmpipe stores the float32 colour's bits
                    self.attachments[i][region] = c.astype(np.float32).view(dtype)[:components]
                else:
                    self.attachments[i][region] = converted_color(c[None], fmt, srgb_encode=False)[0]
        if depth is not None:
            if isinstance(depth, (bool, np.bool_)) or not isinstance(depth, (int, float, np.integer, np.floating)):
                raise InputTypeError(f"clear depth must be a number (GL's glClearDepth takes a double), got "
                                     f"{shown(depth)}")
            if not np.isfinite(depth):
                raise InputError(f"clear depth must be finite, got {shown(depth)}")
            clamped = np.float32(min(max(float(depth), 0.0), 1.0))
            if self.depth_unorm_bits:                 # as Mesa packs a clear value (util_pack_z): in double
                top = (1 << self.depth_unorm_bits) - 1
                clamped = unorm_depth_value(np.rint(np.float64(clamped) * top), self.depth_unorm_bits)
            self.depth[region] = clamped
        if stencil is not None:
            if not isinstance(stencil, (int, np.integer)) or isinstance(stencil, bool):
                raise InputError(f"clear stencil must be a whole number, got {shown(stencil)}")
            if self.stencil is not None:              # glClearStencil keeps the buffer's bits of the value
                self.stencil[region] = int(stencil) & 0xFF

    def clear_buffer(self, attachment: int, value: ArrayLike) -> None:
        """glClearBuffer(GL_COLOR, attachment, value): ``value`` converted as the attachment's format takes it
        (an integer attachment takes whole numbers, as glClearBufferiv and glClearBufferuiv)."""
        if not (isinstance(attachment, (int, np.integer)) and 0 <= attachment < len(self.attachments)):
            raise InputError(f"clear_buffer attachment must be in [0, {len(self.attachments)}), got {shown(attachment)}")
        fmt = self.color_formats[attachment]
        v = np.asarray(value)
        if v.shape != (4,) or (COLOR_FORMATS[fmt][2] == "int" and not np.issubdtype(v.dtype, np.integer)) \
                or not np.all(np.isfinite(v.astype(np.float64))):
            kind = "whole numbers" if COLOR_FORMATS[fmt][2] == "int" else "finite numbers"
            raise InputError(f"clear_buffer value for a {fmt} attachment must be 4 {kind}, got {shown(value)}")
        self.attachments[attachment][...] = converted_color(v[None], fmt, srgb_encode=False)[0]

    def texture(self, attachment: int | str = 0, **settings: object) -> Texture:
        """Render to texture: colour attachment ``attachment`` (or ``"depth"``, as depth_component32f, for a
        shadow map) as a 2D :class:`~pipeline.textures.texture.Texture` that the next draw samples, of the
        attachment's format, with glTexParameter's ``settings`` (the Texture's keywords; without mipmaps
        unless asked). GL shares the storage; this takes the attachment's content as it is now, which is
        what a later draw samples when nothing writes the attachment in between."""
        settings = {"min_filter": "nearest", **settings}
        self._single_sample()
        if attachment == "depth":
            return Texture(self.depth[..., None], format="depth_component32f", **settings)  # type: ignore[arg-type]
        if not (isinstance(attachment, (int, np.integer)) and 0 <= attachment < len(self.attachments)):
            raise InputError(f"texture attachment must be 'depth' or in [0, {len(self.attachments)}), "
                             f"got {shown(attachment)}")
        fmt = self.color_formats[attachment]
        if fmt not in FORMATS:
            raise InputError(f"a {fmt} attachment cannot be sampled here yet: textures take "
                             f"{', '.join(f for f in COLOR_FORMATS if f in FORMATS)}")
        return Texture(self.attachments[attachment], format=fmt, **settings)  # type: ignore[arg-type]

    def _single_sample(self) -> None:
        """A multisampled framebuffer is read as GL reads one: resolved by a blit first."""
        if self.samples:
            raise InputError(f"{self!r} is multisampled: resolve it first with pl.blit(fb, single_sample_fb) "
                             f"(glBlitFramebuffer), as GL reads one")

    def depth_bits(self) -> np.ndarray:
        """The depth buffer's stored integers (H, W) uint32, for the unsigned normalised formats."""
        if not self.depth_unorm_bits:
            raise InputError(f"framebuffer depth {self.depth_format} stores floats, not integers")
        return np.rint(self.depth.astype(np.float64) * ((1 << self.depth_unorm_bits) - 1)).astype(np.uint32)

    def scratch(self) -> np.ndarray:
        """A reusable int32 array of one entry per pixel, for the per-fragment stage's bookkeeping."""
        if self._scratch is None:
            self._scratch = np.empty(self.width * self.height, dtype=np.int32)
        return self._scratch

    def image(self) -> np.ndarray:
        """The colour buffer top row first, as image files store it."""
        self._single_sample()
        return self.color[::-1].copy()

    def depth_image(self) -> np.ndarray:
        """The depth buffer (H, W, 1) float32, top row first."""
        self._single_sample()
        return self.depth[::-1, :, None].copy()

    def save(self, path: str | os.PathLike[str], depth: bool = False) -> Path:
        """Write the colour buffer (or with ``depth`` the depth buffer, e.g. to EXR) to an image file."""
        from pipeline.images.files import write_image

        return write_image(path, self.depth_image() if depth else self.image())

    def _repr_png_(self) -> bytes:
        """The colour buffer as a PNG, so notebooks show the framebuffer as a picture."""
        from pipeline.images.files import png_bytes

        return png_bytes(self.image())


def _scissor_region(fb: Framebuffer, scissor: tuple[int, int, int, int]) -> tuple[slice, slice]:
    """The (rows, columns) of ``fb`` inside a scissor box (x, y, width, height)."""
    if not (isinstance(scissor, (tuple, list)) and len(scissor) == 4
            and all(isinstance(v, (int, np.integer)) and not isinstance(v, bool) for v in scissor)
            and scissor[2] >= 0 and scissor[3] >= 0):
        raise InputError(f"clear scissor must be (x, y, width, height), four whole numbers with width and "
                         f"height >= 0, got {shown(scissor)}")
    x, y, w, h = (int(v) for v in scissor)
    return (slice(min(max(y, 0), fb.height), min(max(y + h, 0), fb.height)),
            slice(min(max(x, 0), fb.width), min(max(x + w, 0), fb.width)))


def unorm_depth(z: np.ndarray, bits: int) -> np.ndarray:
    """Window z (float32, already in [0, 1]) as a ``bits``-bit unsigned normalised integer, as llvmpipe
    converts fragment depth (gallivm's lp_build_clamped_float_to_unsigned_norm), in float32.

    Up to 23 bits: z * (2^bits - 1) / 2^bits + 2^(23 - bits) puts the rounded
    value in the low bits of the mantissa. 24 bits: round(z * (2^24 - 1)) to
    nearest even.
    """
    z = np.asarray(z, dtype=np.float32)
    if bits <= 23:
        t = z * np.float32(((1 << bits) - 1) / (1 << bits))
        t += np.float32(1 << (23 - bits))
        return t.view(np.uint32) & np.uint32((1 << bits) - 1)
    return np.rint(z * np.float32((1 << bits) - 1)).astype(np.uint32)


def unorm_depth_value(k: np.ndarray, bits: int) -> np.ndarray:
    """Stored depth integers as the floats they stand for, k / (2^bits - 1) rounded to float32."""
    return (k.astype(np.float64) / ((1 << bits) - 1)).astype(np.float32)


def converted_color(values: np.ndarray, fmt: str, srgb_encode: bool) -> np.ndarray:
    """Fragment outputs (F, 4) as attachment format ``fmt`` stores them (F, components), GL's conversion on
    write: unsigned normalised ones clamped and rounded to 8 bits (:func:`to_unorm8`), sRGB ones encoded
    as llvmpipe encodes them where ``srgb_encode`` (GL_FRAMEBUFFER_SRGB), float16 rounded toward zero
    (llvmpipe's conversion, measured), float32 as they are,
    integer ones taken as the shader's integers (wrapping into the type, no conversion)."""
    components, dtype, kind = COLOR_FORMATS[fmt]
    v = values[:, :components]
    if kind == "int":
        return np.asarray(v).astype(np.int64).astype(dtype)
    v = np.asarray(v, dtype=np.float32)
    if kind == "float":
        return v if dtype == np.float32 else to_half_toward_zero(v)
    if kind == "srgb" and srgb_encode:          # as llvmpipe's lp_build_float_to_srgb_packed: alpha rounded alone
        out = np.empty(v.shape, np.uint8)
        out[:, :3] = linear_to_srgb8(v[:, :3])
        out[:, 3] = np.rint(np.clip(np.nan_to_num(v[:, 3]), 0, 1) * np.float32(255))
        return out
    return to_unorm8(v)


def to_unorm8(c: np.ndarray) -> np.ndarray:
    """Float colour to 8-bit unsigned normalised: clamp to [0, 1], scale by 255, round to nearest even.

    Done as Mesa (util_format, llvmpipe's blend code) does it, in float32:
    x * 255/256 + 2^15 puts round(255 x) in the low 8 bits of the mantissa.
    """
    x = np.fmax(np.asarray(c, dtype=np.float32), np.float32(0.0))    # fmax takes NaN to 0
    np.fmin(x, np.float32(1.0), out=x)
    x *= np.float32(255.0 / 256.0)
    x += np.float32(32768.0)
    return x.view(np.uint32).astype(np.uint8)                        # the low byte of each word

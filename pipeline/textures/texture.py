"""``Texture``: a GL texture object with its sampler state, as glTexImage*, glTexParameter and
glGenerateMipmap leave it.

>>> import numpy as np
>>> import pipeline as pl
>>> checker = (np.indices((8, 8)).sum(0) % 2 * 255).astype(np.uint8)    # (height, width): format r8
>>> tex = pl.Texture(checker, mipmaps="generate", wrap_s="clamp_to_edge")
>>> tex.format, tex.levels, tex.size(0), tex.size(3)
('r8', 4, (8, 8), (1, 1))

``data`` is laid out as glTexImage takes it: row 0 at t = 0 (the bottom of
an image as GL sees it), components last. By target:

================  ==========================  ===========================================
target            data shape                  GLSL sampler
================  ==========================  ===========================================
``"1d"``          (width, C)                  sampler1D
``"2d"``          (height, width, C)          sampler2D, sampler2DShadow
``"3d"``          (depth, height, width, C)   sampler3D
``"cube"``        (6, size, size, C)          samplerCube: faces +x, -x, +y, -y, +z, -z
``"2d_array"``    (layers, height, width, C)  sampler2DArray
``"1d_array"``    (layers, width, C)          sampler1DArray, sampler1DArrayShadow
``"rect"``        (height, width, C)          sampler2DRect, sampler2DRectShadow: coordinates in texels
``"buffer"``      (width, C)                  samplerBuffer: texelFetch and textureSize only
================  ==========================  ===========================================

C may be left out for one-component formats. Every level is kept as
(layers, height, width, 4) texels, components completed as GL completes
them (0, 0, 0, 1), normalised formats as float32 values, integer formats as
integers; ``raw`` keeps the 8-bit texels of normalised formats too, which
the 8-bit filtering arithmetic works on (``pipeline.textures.sampling``).
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterator, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from pipeline.errors import InputError, InputTypeError, shown
from pipeline.math.checks import integer
from pipeline.textures.formats import FORMATS, Format, decode, encode
from pipeline.textures.sampling import Request, sample

F32 = np.float32


class IncompleteTextureWarning(UserWarning):
    """A sampler was given a texture GL calls incomplete (GL 4.6, 8.17): it reads (0, 0, 0, 1)."""


# The format a NumPy array gets when none is named: by dtype and component count.
_DEFAULT_FORMAT = {("u1", 1): "r8", ("u1", 2): "rg8", ("u1", 3): "rgb8", ("u1", 4): "rgba8",
                   ("f4", 1): "r32f", ("f4", 2): "rg32f", ("f4", 4): "rgba32f", ("f2", 4): "rgba16f",
                   ("i4", 1): "r32i", ("u4", 1): "r32ui"}

TARGETS = ("1d", "2d", "3d", "cube", "2d_array", "1d_array", "rect", "buffer")
# Which axes of the data are the texture's size, in GL's order (width, height, depth).
_DIMENSIONS = {"1d": 1, "2d": 2, "3d": 3, "cube": 2, "2d_array": 2, "1d_array": 1, "rect": 2, "buffer": 1}
# The targets whose data has a first axis of layers (or faces) besides the size.
_LAYERED = ("cube", "2d_array", "1d_array")
# A rectangle texture has one level, is never repeated, and GL gives it other defaults (GL 4.6, 8.10).
RECT_MIN_FILTERS = ("nearest", "linear")
RECT_WRAPS = ("clamp_to_edge", "clamp_to_border")
# A buffer texture is a buffer object's data read by texelFetch (GL 4.6, 8.9): one level, no sampler state, and
# the formats of Table 8.18 (no 3-component ones but the 32-bit, no sRGB, signed normalised, packed or depth).
BUFFER_FORMATS = tuple(name for name, f in FORMATS.items() if f.kind not in ("srgb", "snorm", "depth")
                       and not f.packing and name != "rgb8")

MIN_FILTERS = ("nearest", "linear", "nearest_mipmap_nearest", "linear_mipmap_nearest",
               "nearest_mipmap_linear", "linear_mipmap_linear")
MAG_FILTERS = ("nearest", "linear")
WRAPS = ("repeat", "mirrored_repeat", "clamp_to_edge", "clamp_to_border")
COMPARE_FUNCS = ("never", "less", "equal", "lequal", "greater", "notequal", "gequal", "always")
SWIZZLES = ("red", "green", "blue", "alpha", "zero", "one")      # GL_TEXTURE_SWIZZLE_R/G/B/A's values
IDENTITY_SWIZZLE = ("red", "green", "blue", "alpha")

# glTexParameter's default max level and LOD range.
DEFAULT_MAX_LEVEL = 1000

# llvmpipe's limits, as its context reports them; glTexImage refuses a larger image (GL_INVALID_VALUE).
MAX_TEXTURE_SIZE = 16384
MAX_3D_TEXTURE_SIZE = 2048
MAX_CUBE_MAP_TEXTURE_SIZE = 16384
MAX_ARRAY_TEXTURE_LAYERS = 2048
MAX_RECTANGLE_TEXTURE_SIZE = 16384
MAX_TEXTURE_BUFFER_SIZE = 134217728
# Per axis of a target's size as _level sees it (width, height, then depth or layers): the limit, and its name.
_SIZE_LIMITS = {
    "1d": [(MAX_TEXTURE_SIZE, "GL_MAX_TEXTURE_SIZE")],
    "2d": [(MAX_TEXTURE_SIZE, "GL_MAX_TEXTURE_SIZE")] * 2,
    "3d": [(MAX_3D_TEXTURE_SIZE, "GL_MAX_3D_TEXTURE_SIZE")] * 3,
    "cube": [(MAX_CUBE_MAP_TEXTURE_SIZE, "GL_MAX_CUBE_MAP_TEXTURE_SIZE")] * 2,
    "2d_array": [(MAX_TEXTURE_SIZE, "GL_MAX_TEXTURE_SIZE")] * 2 + [(MAX_ARRAY_TEXTURE_LAYERS,
                                                                    "GL_MAX_ARRAY_TEXTURE_LAYERS")],
    "1d_array": [(MAX_TEXTURE_SIZE, "GL_MAX_TEXTURE_SIZE"), (MAX_ARRAY_TEXTURE_LAYERS, "GL_MAX_ARRAY_TEXTURE_LAYERS")],
    "rect": [(MAX_RECTANGLE_TEXTURE_SIZE, "GL_MAX_RECTANGLE_TEXTURE_SIZE")] * 2,
    "buffer": [(MAX_TEXTURE_BUFFER_SIZE, "GL_MAX_TEXTURE_BUFFER_SIZE")],
}
# The most texels a level may hold here (all its layers or faces): each is kept decoded as 16 bytes, so this is
# 4 GiB, and a full GL_MAX_TEXTURE_SIZE square fits; GL would answer a larger one with GL_OUT_OF_MEMORY.
MAX_TEXELS = 2**28
FLOAT32_MAX = float(np.finfo(np.float32).max)


class Texture:
    """A texture object and its sampler state, named as GL names them, in lower case.

    Left out, ``min_filter`` and the wrap modes are GL's defaults for the target:
    ``nearest_mipmap_linear`` and ``repeat``, for ``"rect"`` ``linear`` and
    ``clamp_to_edge`` (a rectangle texture has one level and takes only those
    filters and the clamps).

    ``mipmaps`` is None (level 0 only), ``"generate"`` (glGenerateMipmap), or
    the levels after ``data``, each half the size of the one before (rounded
    down, at least 1). With GL's default ``min_filter`` a texture without
    mipmaps is incomplete: it samples as (0, 0, 0, 1) and :func:`pipeline.gl.draw`
    warns. ``compare_mode="compare_ref_to_texture"`` (depth formats) makes
    shadow samplers compare with ``compare_func``. ``swizzle`` is GL_TEXTURE_SWIZZLE_RGBA: the source of
    each of r, g, b, a ("red", "green", "blue", "alpha", "zero", "one"). ``cube_map_seamless`` filters
    a cube map across its face edges (GL_TEXTURE_CUBE_MAP_SEAMLESS as a texture
    parameter; off, GL's default, each face is clamped to its edges).
    """

    def __init__(self, data: ArrayLike, target: str = "2d", format: str | None = None, *,
                 min_filter: str | None = None, mag_filter: str = "linear",
                 wrap_s: str | None = None, wrap_t: str | None = None, wrap_r: str | None = None,
                 border_color: Sequence[float] = (0.0, 0.0, 0.0, 0.0),
                 mipmaps: str | Sequence[ArrayLike] | None = None, base_level: int = 0,
                 max_level: int = DEFAULT_MAX_LEVEL, min_lod: float = -1000.0, max_lod: float = 1000.0,
                 lod_bias: float = 0.0, compare_mode: str = "none", compare_func: str = "lequal",
                 cube_map_seamless: bool = False, swizzle: Sequence[str] = IDENTITY_SWIZZLE) -> None:
        self.target = _choice("target", target, TARGETS)
        rect = self.target == "rect"
        level0 = np.asarray(data)
        self.format = _format(level0, self.target, format)
        # GL's defaults: nearest_mipmap_linear and repeat; a rectangle texture's linear and clamp_to_edge (a
        # buffer texture has no sampler state: nearest stands for it).
        default_min, default_wrap = {"rect": ("linear", "clamp_to_edge"), "buffer": ("nearest", "clamp_to_edge")}.get(
            self.target, ("nearest_mipmap_linear", "repeat"))
        if self.target == "buffer" and self.format not in BUFFER_FORMATS:
            raise InputError(f"a buffer texture takes one of {', '.join(BUFFER_FORMATS)}; got {self.format}")
        self.min_filter = _choice("min_filter", default_min if min_filter is None else min_filter,
                                  RECT_MIN_FILTERS if rect else MIN_FILTERS, rect)
        self.mag_filter = _choice("mag_filter", mag_filter, MAG_FILTERS)
        self.wrap = tuple(_choice(name, default_wrap if value is None else value, RECT_WRAPS if rect else WRAPS, rect)
                          for name, value in (("wrap_s", wrap_s), ("wrap_t", wrap_t), ("wrap_r", wrap_r)))
        self.border_color = _border(border_color, self.fmt)
        self.base_level = integer("base_level", base_level, 0, DEFAULT_MAX_LEVEL)
        self.max_level = integer("max_level", max_level, 0, DEFAULT_MAX_LEVEL)
        self.min_lod, self.max_lod, self.lod_bias = (_finite(n, v) for n, v in
                                                     (("min_lod", min_lod), ("max_lod", max_lod),
                                                      ("lod_bias", lod_bias)))
        self.compare_mode = _choice("compare_mode", compare_mode, ("none", "compare_ref_to_texture"))
        self.compare_func = _choice("compare_func", compare_func, COMPARE_FUNCS)
        if not isinstance(cube_map_seamless, (bool, np.bool_)):
            raise InputTypeError(f"cube_map_seamless must be True or False, got {shown(cube_map_seamless)}")
        self.cube_map_seamless = bool(cube_map_seamless)   # ARB_seamless_cubemap_per_texture's parameter
        self.swizzle = _swizzle(swizzle)
        self.generated = isinstance(mipmaps, str) and mipmaps == "generate"   # made by glGenerateMipmap
        if self.target in ("rect", "buffer") and (mipmaps is not None or base_level != 0):
            raise InputError(f"a {'rectangle' if rect else 'buffer'} texture has one level: no mipmaps, base_level 0 "
                             f"(got mipmaps={shown(mipmaps)}, base_level={shown(base_level)})")
        base = self._level(level0, "data")
        self.raw: list[np.ndarray] = [base]            # per level (layers, height, width, C) as given
        if isinstance(mipmaps, str):
            if mipmaps != "generate":
                raise InputError(f"mipmaps must be 'generate', None or a list of levels, got {mipmaps!r}")
            if self.fmt.integer:
                raise InputError(f"mipmaps='generate' on an integer format ({self.format}): "
                                 "glGenerateMipmap does not filter integer textures; give the levels")
            if not self.fmt.generates:
                raise InputError(f"mipmaps='generate' is offered for the 8-bit, sRGB and float formats, not "
                                 f"{self.format}: give the levels")
            self.raw += _generate_mipmaps(self)
        elif mipmaps is not None:
            for i, level in enumerate(mipmaps, start=1):
                _check_level_number(i, self.target)
                self.raw.append(self._level(np.asarray(level), f"mipmaps[{i - 1}] (level {i})"))
                want, got = self.size(i - 1, halved=True), self.size(i)
                if got != want:
                    raise InputError(f"mipmaps[{i - 1}] (level {i}) is {_size_text(got)}; level {i} of a "
                                     f"{_size_text(self.size(0))} texture must be {_size_text(want)}")
        self.texels: list[np.ndarray] = [self._decode(level) for level in self.raw]

    @classmethod
    def from_file(cls, path: str | os.PathLike[str], format: str | None = None, **state: Any) -> Texture:
        """A 2D texture from an image file, read with OpenImageIO.

        Image files store their top row first; GL's t = 0 is the bottom row,
        so the rows are flipped on load (the image appears upright on a quad
        whose t runs up). 8-bit files give r8 ... rgba8 (``format="srgb8_alpha8"``
        for sRGB colour), others float32.
        """
        from pipeline.images.files import read_header, read_image

        header = read_header(path)      # GL's limits, checked before a pixel is decoded
        _check_size(str(path), "2d", (header.width, header.height), header.width * header.height)
        pixels = read_image(path)[::-1]
        if pixels.dtype == np.uint16:
            pixels = (pixels / np.float32(65535)).astype(np.float32)
        if pixels.dtype == np.float32 and pixels.shape[2] == 3:
            pixels = np.concatenate([pixels, np.ones_like(pixels[..., :1])], axis=2)
        try:
            return cls(np.ascontiguousarray(pixels), "2d", format, **state)
        except InputError as exc:
            raise InputError(f"{path}: {exc}") from None

    # --- what GL derives from the state ------------------------------------
    @property
    def fmt(self) -> Format:
        """The :class:`Format` record of ``format``."""
        return FORMATS[self.format]

    @property
    def levels(self) -> int:
        """How many mip levels the texture holds."""
        return len(self.raw)

    def size(self, level: int, halved: bool = False) -> tuple[int, ...]:
        """(width[, height[, depth]]) of ``level`` (with ``halved``, of the level after it); layers and cube
        faces are not part of the size, as in textureSize() (which adds the layer count for arrays)."""
        dims = _DIMENSIONS[self.target]
        layers, h, w = self.raw[level].shape[:3]
        size = (w, h, layers)[:dims]
        return tuple(max(1, s // 2) for s in size) if halved else size

    @property
    def layers(self) -> int:
        """Array layers (1 for every target but the arrays; 6 faces for cube)."""
        return int(self.raw[0].shape[0])

    @property
    def mipmapped(self) -> bool:
        """Whether the min filter reads mip levels."""
        return "mipmap" in self.min_filter

    def last_level(self) -> int:
        """The last level a mipmapped filter may read: GL's q = min(p, max_level) (8.14.3)."""
        base = self.size(min(self.base_level, self.levels - 1))
        return min(self.base_level + int(math.floor(math.log2(max(base)))), self.max_level)

    @property
    def top_level(self) -> int:
        """The last level lookups, fetches and size queries may read: GL's q (8.14.3, whatever the filter: a
        texelFetch past max_level is outside, as in llvmpipe), and a level the texture holds."""
        return min(self.last_level(), self.levels - 1)

    def incomplete(self) -> str | None:
        """Why GL calls this texture incomplete (it then samples as (0, 0, 0, 1)), or None (GL 4.6, 8.17)."""
        if self.target == "buffer":
            return None                     # no sampler state to make it incomplete
        if self.base_level >= self.levels or self.base_level > self.max_level:
            return (f"base_level {self.base_level} is not a level the texture has ({self.levels} "
                    f"level{'s' if self.levels != 1 else ''})")
        if self.fmt.integer and ("linear" in self.min_filter or self.mag_filter == "linear"):
            return (f"an integer format ({self.format}) cannot be filtered linearly "
                    f"(min_filter {self.min_filter!r}, mag_filter {self.mag_filter!r}): use 'nearest'")
        if self.target == "cube" and self.size(0)[0] != self.size(0)[1]:
            return "cube map faces must be square"
        if self.mipmapped and self.last_level() >= self.levels:
            return (f"min_filter {self.min_filter!r} reads mip levels {self.base_level}-{self.last_level()}, "
                    f"but the texture has {self.levels} level{'s' if self.levels != 1 else ''}: "
                    "pass mipmaps='generate', the levels, or min_filter='linear' (GL's default min filter "
                    "needs mipmaps)")
        return None

    @property
    def border_texel(self) -> np.ndarray:
        """The border colour as a texel of the format: missing components as (0, 0, 0, 1), normalised
        formats clamped to [0, 1] (Mesa's st_translate_color and gallivm's clamp), not quantised."""
        color = self.border_color.copy()
        fmt = self.fmt
        if fmt.kind != "depth":
            color[fmt.channels:3] = 0
            if fmt.channels < 4:
                color[3] = 1
        if fmt.kind in ("unorm", "srgb") or fmt.fixed_depth:
            color = np.clip(color, 0, 1)
        elif fmt.kind == "snorm":
            color = np.clip(color, -1, 1)
        elif fmt.packing in ("r11f_g11f_b10f", "rgb9_e5"):      # unsigned floats
            color = np.maximum(color, 0)
        elif fmt.packing == "rgb10_a2":                          # rgb10_a2ui: 10-bit and 2-bit channels
            color = np.minimum(color, np.array([1023, 1023, 1023, 3], color.dtype))
        elif fmt.integer and fmt.dtype.itemsize < 4:            # the range of the format's channels
            info = np.iinfo(fmt.dtype)
            color = np.clip(color, info.min, info.max)
        return color

    def __repr__(self) -> str:
        return (f"Texture({self.target}, {self.format}, {_size_text(self.size(0))}, {self.levels} level"
                f"{'s' if self.levels != 1 else ''}, min {self.min_filter}, mag {self.mag_filter})")

    def sub_image(self, level: int, layer: int, data: ArrayLike) -> None:
        """glTexSubImage of one whole layer (cube face, 3D slice) of ``level``: ``data`` (height, width, C) of
        the format's stored type replaces its texels, and what samplers read with them. Levels made by
        glGenerateMipmap are not made again (as in GL); the texture's levels are then given ones."""
        if self.target in ("1d", "1d_array", "buffer"):
            raise InputError(f"sub_image takes a texture with rows of texels, not a {self.target} one")
        if not (0 <= level < self.levels and 0 <= layer < self.raw[level].shape[0]):
            raise InputError(f"sub_image: level {level} layer {layer} is not an image of this texture "
                             f"({self.levels} level(s), {self.raw[0].shape[0]} layer(s))")
        image = np.asarray(data)
        want = self.raw[level].shape[1:]
        if image.shape != want or image.dtype != self.fmt.dtype:
            raise InputError(f"sub_image: level {level} of this {self.format} texture takes {want} "
                             f"{self.fmt.dtype} texels, got {image.shape} {image.dtype}")
        _check_values("sub_image", image, self.fmt)
        self.raw[level][layer] = image
        self.texels[level][layer] = self._decode(self.raw[level][layer:layer + 1])[0]
        self.generated = False
        vars(self).pop("_table", None)      # the sampler's flat table of the old texels: made again when read

    # --- building ----------------------------------------------------------
    def _level(self, data: np.ndarray, what: str) -> np.ndarray:
        """One level's data as (layers, height, width, C), checked against the target and format."""
        fmt = self.fmt
        dims = _DIMENSIONS[self.target] + (self.target in _LAYERED)
        if data.ndim == dims and fmt.components == 1:
            data = data[..., None]
        if data.ndim != dims + 1 or data.shape[-1] != fmt.components:
            raise InputError(f"{what}: a {self.target} texture of format {self.format} takes "
                             f"{_layout(self.target, fmt.components)}, got shape {data.shape}")
        if 0 in data.shape:
            raise InputError(f"{what}: a texture level cannot be empty, got shape {data.shape}")
        if self.target == "cube" and data.shape[0] != 6:
            raise InputError(f"{what}: a cube map has 6 faces (+x, -x, +y, -y, +z, -z), got {data.shape[0]}")
        _check_size(what, self.target, data.shape[-2::-1], math.prod(data.shape[:-1]))
        _check_values(what, data, fmt)
        if self.target == "1d_array":                  # each layer a row of one
            data = data[:, None]
        shaped = data.reshape((1,) * (4 - data.ndim) + data.shape)
        return np.ascontiguousarray(shaped.astype(fmt.dtype, copy=False))

    def _decode(self, raw: np.ndarray) -> np.ndarray:
        """Texels as the shader reads them: RGBA, completed with (0, 0, 0, 1)."""
        fmt = self.fmt
        dtype = {"int": np.int32, "uint": np.uint32}.get(fmt.kind, np.float32)
        out = np.zeros(raw.shape[:3] + (4,), dtype)
        out[..., 3] = 1
        out[..., :fmt.channels] = decode(raw, fmt)
        return out


def named_textures(name: str, value: Any) -> Iterator[tuple[str, Texture]]:
    """The textures a uniform's value holds, by GL's names: the value itself, or each element of a (nested)
    sequence given to an array of samplers (``s[1]``, ``s[1][2]``)."""
    if isinstance(value, Texture):
        yield name, value
    elif isinstance(value, (list, tuple)) or (isinstance(value, np.ndarray) and value.dtype == object):
        for k, element in enumerate(value):
            yield from named_textures(f"{name}[{k}]", element)


def _generate_mipmaps(tex: Texture) -> list[np.ndarray]:
    """Levels 1.. as glGenerateMipmap makes them on llvmpipe: a bilinear blit of the level before, each
    texel sampled at its centre ((i + 0.5) / size), clamp_to_edge, with llvmpipe's arithmetic (8-bit
    formats: two rounded halvings per 2x2 box)."""
    levels: list[np.ndarray] = []
    current = tex.raw[0]
    three_d = tex.target == "3d"
    while True:
        layers, h, w, _ = current.shape
        if max(h, w, layers if three_d else 1) == 1:
            return levels
        nw, nh, nd = max(1, w // 2), max(1, h // 2), max(1, layers // 2) if three_d else layers
        source = Texture(current, "3d" if three_d else "2d_array",
                          tex.format, min_filter="linear", mag_filter="linear", wrap_s="clamp_to_edge",
                          wrap_t="clamp_to_edge", wrap_r="clamp_to_edge")
        k, j, i = np.meshgrid(np.arange(nd), np.arange(nh), np.arange(nw), indexing="ij")
        s = ((i.ravel() + F32(0.5)) / F32(nw)).astype(F32)
        t = ((j.ravel() + F32(0.5)) / F32(nh)).astype(F32)
        if three_d:
            r = ((k.ravel() + F32(0.5)) / F32(nd)).astype(F32)
            coords = np.stack([s, t, r], axis=1)
        else:
            coords = np.stack([s, t, k.ravel().astype(F32)], axis=1)
        n = len(s)
        values = sample(source, Request(coords, lod=np.zeros(1, F32)), n, False, 3 if three_d else 2,
                        not three_d, False)
        levels.append(encode(values[:, :tex.fmt.components], tex.fmt).reshape(nd, nh, nw, -1))
        current = levels[-1]


def _choice(name: str, value: Any, allowed: Sequence[str], rect: bool = False) -> str:
    if not isinstance(value, str) or value.lower() not in allowed:
        raise InputError(f"{name} must be one of {', '.join(allowed)}{' for a rectangle texture' if rect else ''}; "
                         f"got {shown(value)}")
    return value.lower()


def _swizzle(value: Any) -> tuple[str, ...]:
    """GL_TEXTURE_SWIZZLE_RGBA: where each of r, g, b, a comes from."""
    if isinstance(value, str) or not isinstance(value, Sequence) or len(value) != 4:
        raise InputError(f"swizzle must be 4 of {', '.join(SWIZZLES)} (the sources of r, g, b, a), "
                         f"got {shown(value)}")
    return tuple(_choice(f"swizzle[{i}]", v, SWIZZLES) for i, v in enumerate(value))


def _finite(name: str, value: Any) -> float:
    """A finite float32, as glTexParameterf takes one (a number past float32's range has none)."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise InputTypeError(f"{name} must be a number, got {shown(value)}")
    if not math.isfinite(float(value)):
        raise InputError(f"{name} must be finite, got {value}")
    if abs(float(value)) > FLOAT32_MAX:
        raise InputError(f"{name} must be a float32 (at most {FLOAT32_MAX:.8g} in magnitude), got {shown(value)}")
    return float(np.float32(value))


def _check_size(what: str, target: str, size: Sequence[int], texels: int) -> None:
    """A level's size (width, height, then depth or layers) against GL's limits for the target, and its texels
    against MAX_TEXELS: checked before the data is touched (a 16384^3 view of one value holds 4e12 texels)."""
    for axis, (n, (limit, name)) in enumerate(zip(size, _SIZE_LIMITS[target])):
        if n > limit:
            noun = ("width", "layers" if target == "1d_array" else "height",
                    "layers" if target == "2d_array" else "depth")[axis]
            raise InputError(f"{what}: {noun} {n} is more than {name} ({limit})")
    if texels > MAX_TEXELS:
        raise InputError(f"{what}: {_size_text(tuple(size))} is {texels:,} texels, more than the {MAX_TEXELS:,} "
                         "(2^28) a level may hold here (GL_OUT_OF_MEMORY)")


def _check_level_number(level: int, target: str) -> None:
    """glTexImage's level must be at most log2 of the target's largest size (GL_INVALID_VALUE)."""
    limit, name = _SIZE_LIMITS[target][0]
    if level > int(math.log2(limit)):
        raise InputError(f"mipmaps[{level - 1}] (level {level}): a {target} texture has levels 0 to "
                         f"{int(math.log2(limit))} (log2 of {name}, {limit}), as glTexImage takes them")


def _format(data: np.ndarray, target: str, name: str | None) -> str:
    if name is not None:
        if not isinstance(name, str) or name.lower() not in FORMATS:
            raise InputError(f"format must be one of {', '.join(FORMATS)}; got {name!r}")
        return name.lower()
    dims = _DIMENSIONS[target] + (target in _LAYERED)
    components = data.shape[-1] if data.ndim == dims + 1 else 1
    key = (data.dtype.str[1:], components)
    if key not in _DEFAULT_FORMAT:
        raise InputError(f"no format for {data.dtype} data with {components} component"
                         f"{'s' if components != 1 else ''} (shape {data.shape}): name one of "
                         f"{', '.join(FORMATS)} (uint8 data gives r8-rgba8, float32 r32f, rg32f, rgba32f)")
    return _DEFAULT_FORMAT[key]


def _check_values(what: str, data: np.ndarray, fmt: Format) -> None:
    """The data must fit the format without silent conversion."""
    if fmt.kind in ("float", "depth") and not fmt.packing and fmt.dtype.kind == "f":
        if data.dtype.kind not in "fiu":
            raise InputTypeError(f"{what}: format {fmt.name} takes numbers, got {data.dtype}")
        if fmt.kind == "depth" and data.dtype.kind == "f" and not ((data >= 0) & (data <= 1)).all():
            bad = data[~((data >= 0) & (data <= 1))]
            raise InputError(f"{what}: depth values must be in [0, 1], got {shown(bad.flat[0])} "
                             f"({bad.size:,} of {data.size:,} outside)")
        return
    if data.dtype.kind not in "iu":
        raise InputTypeError(f"{what}: format {fmt.name} takes integers ({fmt.dtype}); got {data.dtype} "
                             f"({_conversion_hint(fmt)})")
    info = np.iinfo(fmt.dtype)
    low, high = info.min, (2**fmt.bits - 1 if fmt.bits and not fmt.packing else info.max)
    if data.size and (data.min() < low or data.max() > high):
        raise InputError(f"{what}: format {fmt.name} holds {low}..{high}"
                         f"{f' (one packed 32-bit word a texel, {fmt.packing})' if fmt.packing else ''}, "
                         f"got values {data.min()} to {data.max()}")


def _conversion_hint(fmt: Format) -> str:
    """How to make a format's integers from floats."""
    if fmt.packing:
        return (f"one 32-bit word a texel, packed as glTexImage's {_PACKED_TYPES[fmt.packing]} packs "
                f"{fmt.name}")
    if fmt.kind == "snorm":
        return f"convert normalised floats with (x * {2 ** (8 * fmt.dtype.itemsize - 1) - 1}).round().astype(np.{fmt.dtype})"
    if fmt.kind in ("unorm", "srgb", "depth"):
        return f"convert normalised floats with (x * {2 ** (fmt.bits or 8 * fmt.dtype.itemsize) - 1}).round().astype(np.{fmt.dtype})"
    return f"integer data of np.{fmt.dtype}"


# glTexImage's pixel type of each packed layout.
_PACKED_TYPES = {"rgb10_a2": "GL_UNSIGNED_INT_2_10_10_10_REV", "r11f_g11f_b10f": "GL_UNSIGNED_INT_10F_11F_11F_REV",
                 "rgb9_e5": "GL_UNSIGNED_INT_5_9_9_9_REV", "depth24_stencil8": "GL_UNSIGNED_INT_24_8 (depth << 8 | stencil)"}


def _border(color: Sequence[float], fmt: Format) -> np.ndarray:
    """GL_TEXTURE_BORDER_COLOR: 4 values, float32 for glTexParameterfv, whole numbers of the format's integer
    type for glTexParameterIiv / glTexParameterIuiv."""
    try:
        values = np.asarray(color, dtype=np.float64)
    except (TypeError, ValueError):
        values = np.zeros(0)
    if values.shape != (4,):
        raise InputError(f"border_color must be 4 numbers (r, g, b, a), got {shown(color)}")
    if not (np.abs(values) <= FLOAT32_MAX).all():
        raise InputError(f"border_color must be finite float32 numbers, got {shown(values)}")
    if fmt.integer:
        info = np.iinfo(np.int32 if fmt.kind == "int" else np.uint32)
        if not ((values == np.floor(values)) & (values >= info.min) & (values <= info.max)).all():
            raise InputError(f"border_color of an {fmt.name} texture must be whole numbers in [{info.min}, "
                             f"{info.max}], got {shown(values)}")
        return values.astype(info.dtype)
    return values.astype(np.float32)


def _layout(target: str, components: int) -> str:
    c = "" if components == 1 else f", {components}"
    return {"1d": f"(width{c})", "2d": f"(height, width{c})", "3d": f"(depth, height, width{c})",
            "cube": f"(6, size, size{c})", "2d_array": f"(layers, height, width{c})",
            "1d_array": f"(layers, width{c})", "rect": f"(height, width{c})", "buffer": f"(width{c})"}[target] + \
        (" (or without the last axis)" if components == 1 else "")


def _size_text(size: tuple[int, ...]) -> str:
    return "x".join(str(s) for s in size)

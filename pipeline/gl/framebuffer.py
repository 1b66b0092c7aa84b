"""The framebuffer: RGBA8 colour, a depth buffer of one of GL's depth formats and an optional 8-bit stencil
buffer, in GL window order (row 0 at the bottom)."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from pipeline.errors import InputError, InputTypeError, shown
from pipeline.math.checks import integer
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

# The texture formats a depth attachment may be, as the framebuffer's depth format they stand for
# (depth24_stencil8's texels pack depth << 8 | stencil, GL_UNSIGNED_INT_24_8: a depth-stencil attachment).
DEPTH_TEXTURE_FORMATS = {"depth_component16": "depth16", "depth_component24": "depth24",
                         "depth_component32f": "depth32f", "depth24_stencil8": "depth24_stencil8"}
# The targets whose images can be attached: glFramebufferTexture2D (2d, rect, a cube's face) and
# glFramebufferTextureLayer (an array's layer, a 3D texture's slice).
ATTACHABLE_TARGETS = ("2d", "rect", "cube", "2d_array", "3d")


@dataclass(frozen=True)
class TextureImage:
    """One image of a texture, attached to a framebuffer so that draws render into it and later draws sample
    it: glFramebufferTexture2D(..., texture, level) for a 2D (or rectangle) texture, with the cube face
    GL_TEXTURE_CUBE_MAP_POSITIVE_X + ``layer`` (+x, -x, +y, -y, +z, -z) for a cube map;
    glFramebufferTextureLayer(..., texture, level, layer) for an array's layer or a 3D texture's slice.

    Checked when made: an attachable target, a level the texture has, a layer (face, slice) of that level,
    and a format a colour attachment takes (:data:`COLOR_FORMATS`) or a depth one
    (:data:`DEPTH_TEXTURE_FORMATS`).
    """

    texture: Texture
    level: int = 0
    layer: int = 0

    def __post_init__(self) -> None:
        t = self.texture
        if not isinstance(t, Texture):
            raise InputTypeError(f"TextureImage takes a Texture, got {shown(t)}")
        if t.target not in ATTACHABLE_TARGETS:
            raise InputError(f"a {t.target} texture cannot be attached here; TextureImage takes "
                             f"{', '.join(ATTACHABLE_TARGETS)} textures")
        if t.format not in COLOR_FORMATS and t.format not in DEPTH_TEXTURE_FORMATS:
            raise InputError(f"a {t.format} texture cannot be a framebuffer attachment here; colour ones take "
                             f"{', '.join(f for f in COLOR_FORMATS if f in FORMATS)}, depth ones "
                             f"{', '.join(DEPTH_TEXTURE_FORMATS)}")
        integer("TextureImage layer", self.layer)
        if not 0 <= integer("TextureImage level", self.level) < t.levels:
            raise InputError(f"TextureImage level {self.level} is not one of the texture's {t.levels} level(s)")
        layers = t.raw[self.level].shape[0]
        if not 0 <= self.layer < layers:
            what = {"cube": "face", "3d": "slice"}.get(t.target, "layer")
            raise InputError(f"TextureImage layer {self.layer}: level {self.level} of this {t.target} texture has "
                             f"{layers} {what}{'s' if layers != 1 else ''} (0 to {layers - 1})")

    @property
    def depth(self) -> bool:
        """Whether this is a depth image (a depth attachment)."""
        return self.texture.format in DEPTH_TEXTURE_FORMATS

    @property
    def size(self) -> tuple[int, int]:
        """(width, height) of the image."""
        return int(self.texture.raw[self.level].shape[2]), int(self.texture.raw[self.level].shape[1])

    @property
    def data(self) -> np.ndarray:
        """The image's stored texels (height, width, components), a view into the texture."""
        return self.texture.raw[self.level][self.layer]


# The targets a whole level of which can be attached as one layered attachment (glFramebufferTexture), and
# what a layer of each is called.
LAYERED_TARGETS = {"2d_array": "layer", "cube": "face", "3d": "slice"}


@dataclass(frozen=True)
class LayeredImage:
    """A whole level of an array texture, cube map or 3D texture, attached as one layered attachment:
    glFramebufferTexture(..., texture, level). Layer ``i`` of the framebuffer is the array's layer ``i``,
    the cube's face ``i`` (+x, -x, +y, -y, +z, -z, GL's order) or the 3D level's slice ``i``; a geometry
    shader writing ``gl_Layer`` picks the layer each primitive is drawn into (layer 0 without one).

    Checked when made as :class:`TextureImage` is: a layered target, a level the texture has, a colour or
    depth format."""

    texture: Texture
    level: int = 0

    def __post_init__(self) -> None:
        t = self.texture
        if not isinstance(t, Texture):
            raise InputTypeError(f"LayeredImage takes a Texture, got {shown(t)}")
        if t.target not in LAYERED_TARGETS:
            raise InputError(f"a {t.target} texture has no layers to attach whole; LayeredImage takes "
                             f"{', '.join(LAYERED_TARGETS)} textures (TextureImage attaches one image)")
        TextureImage(t, self.level, 0)          # the level and the format, checked as for one image

    @property
    def depth(self) -> bool:
        """Whether this is a depth texture (a depth attachment)."""
        return self.texture.format in DEPTH_TEXTURE_FORMATS

    @property
    def layers(self) -> int:
        """The layers (faces, slices) of the attached level."""
        return int(self.texture.raw[self.level].shape[0])

    @property
    def size(self) -> tuple[int, int]:
        """(width, height) of each layer."""
        return self.image(0).size

    def image(self, layer: int) -> TextureImage:
        """Layer ``layer`` as one image (what glFramebufferTextureLayer would attach)."""
        return TextureImage(self.texture, self.level, layer)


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

    Attachments that are :class:`LayeredImage` (whole array textures, cube maps or 3D textures,
    glFramebufferTexture) make a layered framebuffer: ``fb.layers`` holds one framebuffer per layer (of
    each attachment's images of that layer), a draw puts each primitive into the layer its geometry
    shader's ``gl_Layer`` names (layer 0 without one), and the clears clear every layer. As in GL every
    attachment is layered or none is (else GL_FRAMEBUFFER_INCOMPLETE_LAYER_TARGETS), the colour ones of
    one target; here they also have one layer count. What reads the framebuffer itself (``fb.color``,
    ``fb.depth``, :meth:`image`, a blit from it) reads layer 0, as GL's reads of a layered framebuffer do.
    A non-layered framebuffer's ``layers`` is empty.

    ``samples`` is glRenderbufferStorageMultisample's: 0 (the default) a
    single-sample framebuffer, 1 to :data:`MAX_SAMPLES` one of 4 samples a pixel
    (llvmpipe's only count; ``fb.samples`` is GL_SAMPLES, 0 or 4). A
    multisampled one holds every sample: ``fb.color`` (H, W, 4 samples, 4),
    ``fb.depth`` and ``fb.stencil`` (H, W, 4); as in GL it is read by a blit
    to a single-sample framebuffer (:func:`pipeline.gl.pixels.blit`, the resolve).
    """

    def __init__(self, width: int, height: int, depth: str | TextureImage | LayeredImage = "depth32f",
                 color: str | TextureImage | LayeredImage | tuple[str | TextureImage | LayeredImage, ...] = "rgba8",
                 origin: tuple[int, int] = (0, 0), samples: int = 0) -> None:
        for name, value in (("width", width), ("height", height), ("origin x", origin[0]), ("origin y", origin[1])):
            integer(f"framebuffer {name}", value, int(name in ("width", "height")), MAX_SIZE)
        given_colors = color if isinstance(color, (tuple, list)) else (color,)
        if any(isinstance(a, LayeredImage) for a in (depth, *given_colors)):
            self._layered(int(width), int(height), depth, tuple(given_colors), origin, samples)
            return
        depth_image = depth if isinstance(depth, TextureImage) else None
        if depth_image is not None:
            if not depth_image.depth:
                raise InputError(f"framebuffer depth takes a depth texture's image, got a {depth_image.texture.format} "
                                 "one (attach it as color)")
            depth = DEPTH_TEXTURE_FORMATS[depth_image.texture.format]
        if depth not in DEPTH_FORMATS:
            raise InputError(f"framebuffer depth must be one of {', '.join(DEPTH_FORMATS)} or a TextureImage, "
                             f"got {shown(depth)}")
        given = (color,) if isinstance(color, (str, TextureImage)) else color
        if not (isinstance(given, (tuple, list)) and 1 <= len(given) <= MAX_DRAW_BUFFERS
                and all(f in COLOR_FORMATS or (isinstance(f, TextureImage) and not f.depth) for f in given)):
            raise InputError(f"framebuffer color must be a format or a tuple of 1 to {MAX_DRAW_BUFFERS} formats "
                             f"(GL_MAX_COLOR_ATTACHMENTS), each one of {', '.join(COLOR_FORMATS)} or a colour "
                             f"TextureImage, got {shown(color)}")
        samples = integer("framebuffer samples (GL_MAX_SAMPLES)", samples, 0, MAX_SAMPLES)
        # The attached texture images: colour attachment i (or "depth") -> its image, written back after each
        # draw and clear (GL shares the storage).
        images: dict[int | str, TextureImage] = {i: f for i, f in enumerate(given) if isinstance(f, TextureImage)}
        if depth_image is not None:
            images["depth"] = depth_image
        for key, image in images.items():
            if samples:
                raise InputError("a multisampled framebuffer takes no texture images (GL 3.3's are single-sample; "
                                 "render to a single-sample one, or blit the resolve into it)")
            if image.size != (int(width), int(height)):
                raise InputError(f"framebuffer {'depth' if key == 'depth' else f'color[{key}]'} is a "
                                 f"{image.size[0]}x{image.size[1]} texture image; a {width}x{height} "
                                 "framebuffer takes images of its own size (GL would draw into the smallest)")
        formats = tuple(f.texture.format if isinstance(f, TextureImage) else f for f in given)
        self._allocate(int(width), int(height), depth, formats, (int(origin[0]), int(origin[1])),
                       MAX_SAMPLES if samples else 0)
        self.images = images
        # A texture image's attachment starts with the texture's content, as GL's shared storage would.
        for i, image in images.items():
            if i == "depth":
                stored = image.data[..., 0]
                if self.stencil is not None:                  # depth << 8 | stencil
                    self.stencil[...] = stored & 0xFF
                    stored = stored >> 8
                self.depth[...] = unorm_depth_value(stored, self.depth_unorm_bits) if self.depth_unorm_bits \
                    else stored
            else:
                self.attachments[i][...] = image.data

    def _layered(self, width: int, height: int, depth: object, colors: tuple[object, ...], origin: tuple[int, int],
                 samples: object) -> None:
        """A layered framebuffer (class docstring): one framebuffer per layer, layer 0's buffers its own."""
        named = [("depth", depth)] + [(f"color[{i}]", c) for i, c in enumerate(colors)]
        flat = [f"{key} ({shown(a)})" for key, a in named if not isinstance(a, LayeredImage)]
        if flat:
            raise InputError(f"framebuffer {', '.join(flat)} is not layered while another attachment is a "
                             "LayeredImage: GL_FRAMEBUFFER_INCOMPLETE_LAYER_TARGETS (every attachment is a whole "
                             "array texture, cube map or 3D texture, or none is)")
        layered: list[LayeredImage] = [a for _, a in named]  # type: ignore[misc]
        if len({a.texture.target for a in layered[1:]}) > 1:
            raise InputError("framebuffer color attachments are layered textures of targets "
                             f"{', '.join(a.texture.target for a in layered[1:])}: "
                             "GL_FRAMEBUFFER_INCOMPLETE_LAYER_TARGETS (the colour ones take one target)")
        if len({a.layers for a in layered}) > 1:
            raise InputError(f"framebuffer attachments of {', '.join(f'{k} {a.layers}' for (k, _), a in zip(named, layered))} "
                             "layers: a layered framebuffer here takes attachments of one layer count (GL leaves "
                             "fragments on layers some attachment lacks undefined)")
        if not layered[0].depth:
            raise InputError(f"framebuffer depth takes a depth texture, got a {layered[0].texture.format} one "
                             "(attach it as color)")
        if integer("framebuffer samples (GL_MAX_SAMPLES)", samples, 0, MAX_SAMPLES):
            raise InputError("a multisampled framebuffer takes no texture images (GL 3.3's are single-sample; "
                             "render to a single-sample one, or blit the resolve into it)")
        depth_image, color_images = layered[0], layered[1:]
        self.layers = tuple(Framebuffer(width, height, depth_image.image(k), tuple(c.image(k) for c in color_images),
                                        origin) for k in range(depth_image.layers))
        first = self.layers[0]
        self.width, self.height, self.origin, self.samples = width, height, first.origin, 0
        self.depth_format, self.depth_unorm_bits, self.color_formats = (first.depth_format, first.depth_unorm_bits,
                                                                        first.color_formats)
        self.attachments, self.color, self.depth, self.stencil = first.attachments, first.color, first.depth, first.stencil
        self.sample_buffer, self._scratch = None, None
        self.images = {i: c for i, c in enumerate(color_images)} | {"depth": depth_image}

    def _allocate(self, width: int, height: int, depth: str, formats: tuple[str, ...], origin: tuple[int, int],
                  samples: int) -> None:
        self.width, self.height = width, height
        self.origin = origin
        self.depth_format = depth
        self.depth_unorm_bits, has_stencil = DEPTH_FORMATS[depth]
        self.color_formats = formats
        self.samples = samples
        self.images: dict[int | str, TextureImage | LayeredImage] = {}   # set by __init__: the attached images
        self.layers: tuple[Framebuffer, ...] = ()            # a layered framebuffer's, one per layer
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

    def write_images(self) -> None:
        """Store the attachments that are texture images into their textures (GL shares the storage, so a
        later draw samples what this framebuffer holds): :func:`pipeline.gl.draw.draw` and the clears call it."""
        for layer in self.layers:
            layer.write_images()
        for key, image in self.images.items():
            if isinstance(image, LayeredImage):
                continue
            if key == "depth":
                stored = self.depth_bits() if self.depth_unorm_bits else self.depth
                if self.stencil is not None:
                    stored = stored << 8 | self.stencil
                image.texture.sub_image(image.level, image.layer, stored[..., None].astype(image.data.dtype))
            else:
                image.texture.sub_image(image.level, image.layer, self.attachments[key])  # type: ignore[index]

    def __repr__(self) -> str:
        extra = "" if self.depth_format == "depth32f" else f", depth={self.depth_format!r}"
        if self.color_formats != ("rgba8",):
            extra += f", color={self.color_formats!r}"
        if self.images:
            extra += f", texture images at {', '.join(str(k) for k in self.images)}"
        if self.layers:
            extra += f", {len(self.layers)} layers"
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
        ``scissor`` (x, y, width, height), if given, is the GL_SCISSOR_TEST box, which limits glClear too.
        A layered framebuffer's every layer is cleared."""
        if self.layers:
            for layer in self.layers:
                layer.clear(color, depth, stencil, scissor)
            return
        region = (slice(None), slice(None)) if scissor is None else _scissor_region(self, scissor)
        if color is not None:
            c = np.asarray(color, dtype=np.float64)
            if c.shape != (4,) or not np.all(np.isfinite(c)):
                raise InputError(f"clear color must be 4 finite floats, got {shown(color)}")
            for i, fmt in enumerate(self.color_formats):
                components, dtype, kind = COLOR_FORMATS[fmt]
                if kind == "int":       # undefined in GL; llvmpipe stores the float32 colour's bits
                    _fill(self.attachments[i][region], c.astype(np.float32).view(dtype)[:components])
                else:
                    _fill(self.attachments[i][region], converted_color(c[None], fmt, srgb_encode=False)[0])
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
            integer("clear stencil", stencil)
            if self.stencil is not None:              # glClearStencil keeps the buffer's bits of the value
                self.stencil[region] = int(stencil) & 0xFF
        self.write_images()

    def clear_buffer(self, attachment: int, value: ArrayLike) -> None:
        """glClearBuffer(GL_COLOR, attachment, value): ``value`` converted as the attachment's format takes it
        (an integer attachment takes whole numbers, as glClearBufferiv and glClearBufferuiv); every layer of
        a layered framebuffer."""
        if self.layers:
            for layer in self.layers:
                layer.clear_buffer(attachment, value)
            return
        integer("clear_buffer attachment", attachment, 0, len(self.attachments) - 1)
        fmt = self.color_formats[attachment]
        v = np.asarray(value)
        if v.shape != (4,) or (COLOR_FORMATS[fmt][2] == "int" and not np.issubdtype(v.dtype, np.integer)) \
                or not np.all(np.isfinite(v.astype(np.float64))):
            kind = "whole numbers" if COLOR_FORMATS[fmt][2] == "int" else "finite numbers"
            raise InputError(f"clear_buffer value for a {fmt} attachment must be 4 {kind}, got {shown(value)}")
        _fill(self.attachments[attachment], converted_color(v[None], fmt, srgb_encode=False)[0])
        self.write_images()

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
        integer("texture attachment (or 'depth')", attachment, 0, len(self.attachments) - 1)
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
        return unorm_depth_bits(self.depth, self.depth_unorm_bits)

    def scratch(self) -> np.ndarray:
        """A reusable int32 array of one entry per pixel, for the per-fragment stage's bookkeeping."""
        if self._scratch is None:
            self._scratch = np.empty(self.width * self.height, dtype=np.int32)
        return self._scratch

    def image(self) -> np.ndarray:
        """The colour buffer top row first, as image files store it."""
        self._single_sample()
        return self.color[::-1].copy()

    def target_image(self, attachment: int) -> np.ndarray:
        """Colour attachment ``attachment`` (H, W, components) as float32 values, top row first, for an EXR
        file: 8-bit ones as GL reads them (k / 255), float and integer ones as they are stored."""
        data = self.attachments[attachment][::-1]
        if COLOR_FORMATS[self.color_formats[attachment]][1] == np.uint8:
            return (data / np.float32(255)).astype(np.float32)
        return data.astype(np.float32)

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
    if not (isinstance(scissor, (tuple, list)) and len(scissor) == 4):
        raise InputError(f"clear scissor must be (x, y, width, height), four whole numbers with width and "
                         f"height >= 0, got {shown(scissor)}")
    x, y, w, h = (integer(f"clear scissor {name}", v, 0 if name in ("width", "height") else None)
                  for name, v in zip(("x", "y", "width", "height"), scissor))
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


def unorm_depth_bits(depth: np.ndarray, bits: int) -> np.ndarray:
    """The inverse of :func:`unorm_depth_value`: the ``bits``-bit integers (uint32) stored depths stand for."""
    return np.rint(np.asarray(depth, np.float64) * ((1 << bits) - 1)).astype(np.uint32)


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


def _fill(target: np.ndarray, pixel: np.ndarray) -> None:
    """Every pixel of ``target`` (rows, columns, ...) set to ``pixel``, a row at a time: NumPy broadcasting
    a four-value pixel over a whole image is some fifty times slower than copying one filled row."""
    if len(target):
        target[0] = pixel
        target[1:] = target[0]

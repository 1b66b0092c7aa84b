"""The texture corpus: draws that sample textures, for tests/textures/test_texture_corpus.py to check against llvmpipe.

Each case is a fragment shader expression over ``coord`` (a vec4 varying,
an affine map of the screen with noise, so that derivatives vary across
quads) and a texture made from a seeded generator. Together the cases
touch every target, format, filter, wrap mode, sampler parameter and
image instruction the executor implements (tests/textures/test_texture_corpus.py
checks that none is left out).
"""

from __future__ import annotations

import itertools
import zlib
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from pipeline.textures.formats import FORMATS
from pipeline.textures.texture import MIN_FILTERS, WRAPS, Texture, named_textures

VERTEX = """#version 330 core
in vec4 position;
in vec4 coord_in;
out vec4 coord;
void main() {
    gl_Position = position;
    coord = coord_in;
}
"""

FRAGMENT = """#version {version} core
{declarations}
in vec4 coord;
out vec4 color;
void main() {{
    color = vec4({expr});
}}
"""


INCOMPLETE_FETCH = ("texelFetch of an incomplete texture: GL 4.6 (8.17) reads (0, 0, 0, 1), as we do; llvmpipe "
                    "gives (0, 0, 0, 0) on most texels and (0, 0, 0, 1) (integer: the bits of 1.0f) on others")

BASE_ABOVE_MAX = ("base_level above max_level under a min filter without mipmaps: GL 4.6 (8.17) makes that only "
                  "mipmap-incomplete, so the texture is complete and reads level_base; we call it incomplete and "
                  "read (0, 0, 0, 1) (its size that of a 1x1 texture), llvmpipe reads (0, 0, 0, 0) everywhere (and "
                  "0 for its size)")


INCOMPLETE_LEVELS = ("textureQueryLevels of an incomplete texture: GLSL 4.60 (8.9.1) returns 0, as we do; llvmpipe "
                     "answers 1, the levels of the 1x1 texture Mesa binds in an incomplete one's place")


@dataclass(frozen=True)
class Case:
    """One textured draw: ``expr`` (GLSL, a vec4 or what vec4() takes) reads ``tex`` at ``coord``.

    ``sampler`` is the type of ``tex``; or ``declarations`` declare the uniforms, and ``texture`` makes
    the dict of their values (arrays of samplers, structs holding them).
    """

    id: str
    sampler: str
    expr: str
    texture: Callable[[np.random.Generator], Texture | dict[str, Any]]
    scale: float = 3.0                  # the range of the coordinates
    version: int = 400
    tolerance: float = 0.0              # largest difference allowed from llvmpipe (0: bit for bit)
    share: float = 1.0                  # the most pixels that may differ at all (within the tolerance)
    known: str = ""                     # a documented difference: run as a strict xfail
    declarations: str = ""              # the uniforms' GLSL, where not "uniform {sampler} tex;"

    @property
    def fragment(self) -> str:
        return FRAGMENT.format(version=self.version, expr=self.expr,
                               declarations=self.declarations or f"uniform {self.sampler} tex;")

    def make_uniforms(self) -> dict[str, Any]:
        made = self.texture(np.random.default_rng(zlib.crc32(self.id.encode())))
        return made if isinstance(made, dict) else {"tex": made}

    def textures(self) -> list[Texture]:
        """Every texture the case's uniforms hold."""
        return [t for name, value in self.make_uniforms().items() for _, t in named_textures(name, value)]


def _data(rng: np.random.Generator, shape: tuple[int, ...], fmt: str) -> np.ndarray:
    f = FORMATS[fmt]
    if f.packing == "r11f_g11f_b10f":          # finite small floats: no exponent of 31 (inf, NaN)
        words = rng.integers(0, 2**32, shape, dtype=np.uint64).astype(np.uint32)
        for shift in (6, 17, 27):                # each channel's lowest exponent bit
            exponent = (words >> np.uint32(shift)) & np.uint32(0x1F)
            words = np.where(exponent == 31, words & ~np.uint32(1 << shift), words)
        return words
    if f.packing or f.dtype.kind in "iu":
        info = np.iinfo(f.dtype)
        high = 2**f.bits if f.bits and not f.packing else int(info.max) + 1
        drawn = np.uint8 if f.dtype == np.uint8 else np.uint64 if f.dtype == np.uint32 else np.int64
        return rng.integers(int(info.min), high, shape, dtype=drawn).astype(f.dtype)
    if f.kind == "depth":
        return rng.uniform(0, 1, shape).astype(np.float32)
    return rng.uniform(-2, 2, shape).astype(f.dtype)


# Where a SIMD vector of llvmpipe's holds magnified and minified pixels and the two filters differ,
# it filters nearest ones linearly with weights 0 and 1, which can be one float32 step off the
# texel (pipeline.textures.sampling copies this). Which pixels share a vector is known, except for the
# pixels of a vector that the triangle does not cover, which llvmpipe shades too and we do not:
# at triangle edges such a vector can be mixed for llvmpipe and not for us: a few pixels, each
# within one rounding of a texel in [-2, 2].
MIXED = {"tolerance": 2.4e-7, "share": 0.02}

def texture(target: str = "2d", fmt: str = "rgba8", size: tuple[int, ...] = (16, 16), **state):
    """A texture factory: random texels of ``fmt`` and ``size`` (width[, height[, depth or layers]]);
    ``mipmaps="given"`` makes random levels below level 0 too."""
    def shape(size: tuple[int, ...]) -> tuple[int, ...]:
        c = FORMATS[fmt].components
        spatial = {"1d": lambda w: (w,), "2d": lambda w, h: (h, w), "3d": lambda w, h, d: (d, h, w),
                   "2d_array": lambda w, h, n: (n, h, w), "cube": lambda w: (6, w, w), "1d_array": lambda w, n: (n, w),
                   "rect": lambda w, h: (h, w), "buffer": lambda w: (w,)}[target](*size)
        return spatial + ((c,) if c > 1 else ())

    def make(rng: np.random.Generator) -> Texture:
        kw = dict(state)
        if kw.get("mipmaps") == "given":
            halving = {"3d": 3, "1d": 1, "1d_array": 1}.get(target, 2)       # array layers stay
            levels, current = [], tuple(size)
            while max(current[:halving]) > 1:
                current = tuple(max(1, s // 2) for s in current[:halving]) + current[halving:]
                levels.append(_data(rng, shape(current), fmt))
            kw["mipmaps"] = levels
        return Texture(_data(rng, shape(tuple(size)), fmt), target, fmt, **kw)
    return make


def _infinite_last_level(rng: np.random.Generator) -> Texture:
    """16x16 float levels whose last (1x1) holds +-inf, read by nearest texels: blending that level with itself would
    make NaN (inf - inf)."""
    levels = [_data(rng, (16 >> k, 16 >> k, 4), "rgba32f") for k in range(4)]
    last = np.array([[[np.inf, -np.inf, 0.5, 1.0]]], np.float32)
    return Texture(levels[0], "2d", "rgba32f", min_filter="nearest_mipmap_linear", mipmaps=levels[1:] + [last])


def uniforms(**values: Any) -> Callable[[np.random.Generator], dict[str, Any]]:
    """A factory of a case's uniforms: texture factories (alone or in nested lists, for arrays of samplers)
    called in order with the case's generator, other values as they are."""
    def made(value: Any, rng: np.random.Generator) -> Any:
        if isinstance(value, list):
            return [made(v, rng) for v in value]
        return value(rng) if callable(value) else value
    return lambda rng: {name: made(value, rng) for name, value in values.items()}


def corpus() -> list[Case]:
    """Every case, in a fixed order."""
    cases: list[Case] = []
    add = cases.append
    # Filters x formats on 2D, mipmapped (generated) where the filter reads levels.
    for fmt in ("rgba8", "r8", "rg8", "rgb8", "srgb8_alpha8", "r32f", "rg32f", "rgba16f", "rgba32f"):
        for f in MIN_FILTERS:
            mip = "generate" if "mipmap" in f else None
            add(Case(f"filter-{fmt}-{f}", "sampler2D", "texture(tex, coord.xy)",
                     texture("2d", fmt, (16, 16), min_filter=f, mag_filter="linear" if "linear" in f else "nearest",
                             mipmaps=mip), scale=4.0))
    # Wrap modes, each axis, both filters, sizes a power of two and not.
    for mode, filt, size in itertools.product(WRAPS, ("nearest", "linear"), ((16, 8), (13, 7))):
        for fmt in ("rgba8", "rgba32f"):
            add(Case(f"wrap-{mode}-{filt}-{size[0]}x{size[1]}-{fmt}", "sampler2D", "texture(tex, coord.xy)",
                     texture("2d", fmt, size, min_filter=filt, mag_filter=filt, wrap_s=mode, wrap_t=mode,
                             border_color=(0.25, 0.5, 0.75, 1.0)), scale=3.0))
    # Coordinates on exact multiples of 1/2 (0, 1.0, -1.5...), where wrapping turns over: both filters, both
    # sampling paths (8-bit and float), a power of two and not, with and without an offset.
    for mode, filt in itertools.product(WRAPS, ("nearest", "linear")):
        for fmt, size in (("rgba8", (16, 8)), ("rgba32f", (13, 7))):
            add(Case(f"wrap-exact-{mode}-{filt}-{fmt}", "sampler2D", "texture(tex, floor(coord.xy * 2.0) * 0.5)",
                     texture("2d", fmt, size, min_filter=filt, mag_filter=filt, wrap_s=mode, wrap_t=mode,
                             border_color=(0.25, 0.5, 0.75, 1.0)), scale=3.0))
        for size in ((16, 8), (13, 7)):                 # the float path, a power of two and not
            add(Case(f"wrap-exact-offset-float-{mode}-{filt}-{size[0]}x{size[1]}", "sampler2D",
                     "textureOffset(tex, floor(coord.xy * 2.0) * 0.5, ivec2(-1, 3))",
                     texture("2d", "rgba32f", size, min_filter=filt, mag_filter=filt, wrap_s=mode, wrap_t=mode,
                             border_color=(0.25, 0.5, 0.75, 1.0)), scale=3.0))
        add(Case(f"wrap-exact-offset-{mode}-{filt}", "sampler2D",
                 "textureOffset(tex, floor(coord.xy * 2.0) * 0.5, ivec2(-1, 3))",
                 texture("2d", "rgba8", (13, 8), min_filter=filt, mag_filter=filt, wrap_s=mode, wrap_t=mode,
                         border_color=(0.25, 0.5, 0.75, 1.0)), scale=3.0))
    # One float32 step past exact multiples of 1/4 (below them where negative): where fract(s) rounds up to the
    # next texel's edge, so llvmpipe's power-of-two repeat (floor(s * size), masked) and its other sizes' path
    # (fract(s) first) part ways; on the float path, both filters, a power of two and not.
    for mode, filt, size in itertools.product(WRAPS, ("nearest", "linear"), ((16, 8), (13, 7))):
        add(Case(f"wrap-one-step-past-{mode}-{filt}-{size[0]}x{size[1]}", "sampler2D",
                 "texture(tex, uintBitsToFloat(floatBitsToUint(floor(coord.xy * 4.0) * 0.25) + 1u))",
                 texture("2d", "rgba32f", size, min_filter=filt, mag_filter=filt, wrap_s=mode, wrap_t=mode,
                         border_color=(0.25, 0.5, 0.75, 1.0)), scale=3.0))
    add(Case("wrap-mixed-axes", "sampler2D", "texture(tex, coord.xy)",
             texture("2d", "rgba8", (8, 8), min_filter="linear", mag_filter="linear", wrap_s="mirrored_repeat",
                     wrap_t="clamp_to_edge"), scale=3.0))
    add(Case("border-rgb8-alpha", "sampler2D", "texture(tex, coord.xy)",
             texture("2d", "rgb8", (8, 8), min_filter="linear", mag_filter="linear", wrap_s="clamp_to_border",
                     wrap_t="clamp_to_border", border_color=(1.5, -0.5, 0.3, 0.2)), scale=3.0))
    # Mipmaps: given level by level, generated of odd sizes, and the sampler's level and LOD parameters.
    add(Case("mipmaps-given", "sampler2D", "texture(tex, coord.xy)",
             texture("2d", "rgba8", (16, 8), min_filter="linear_mipmap_linear", mipmaps="given"), scale=6.0))
    add(Case("mipmaps-given-float", "sampler2D", "texture(tex, coord.xy)",
             texture("2d", "rgba32f", (16, 16), min_filter="nearest_mipmap_linear", mipmaps="given"), scale=6.0))
    for size in ((13, 7), (12, 10), (16, 16)):
        add(Case(f"generate-{size[0]}x{size[1]}", "sampler2D", "textureLod(tex, coord.xy, coord.z * 2.0 + 2.0)",
                 texture("2d", "rgba8", size, min_filter="nearest_mipmap_nearest", mag_filter="nearest",
                         mipmaps="generate"), scale=1.0))
    add(Case("generate-float", "sampler2D", "textureLod(tex, coord.xy, coord.z * 2.0 + 2.0)",
             texture("2d", "rgba32f", (16, 16), min_filter="nearest_mipmap_nearest", mag_filter="nearest",
                     mipmaps="generate"), scale=1.0))
    for name, state in (("base-level", dict(base_level=1)), ("max-level", dict(max_level=2)),
                        ("min-lod", dict(min_lod=1.5)), ("max-lod", dict(max_lod=1.25)),
                        ("lod-bias", dict(lod_bias=0.7)), ("lod-bias-negative", dict(lod_bias=-1.3)),
                        ("min-max-lod-equal", dict(min_lod=2.0, max_lod=2.0)),
                        ("min-lod-above-max-lod", dict(min_lod=2.5, max_lod=0.5))):
        for f in ("linear_mipmap_linear", "nearest_mipmap_nearest"):
            add(Case(f"{name}-{f}", "sampler2D", "texture(tex, coord.xy)",
                     texture("2d", "rgba8", (32, 32), min_filter=f, mipmaps="generate", **state), scale=8.0))
    # Levels given but a filter without mipmaps (only the base level is read, however minified); the level of
    # detail exactly 0 (magnified: mag_filter's, GL 4.6 8.14); past the last level with a linear mipmap blend of
    # float texels (the last level alone, weight 0), also where that level holds inf (no inf - inf there: NaN).
    for f in ("linear", "nearest"):
        add(Case(f"given-levels-unread-{f}", "sampler2D", "texture(tex, coord.xy)",
                 texture("2d", "rgba32f", (16, 16), min_filter=f, mag_filter="nearest", mipmaps="given"), scale=12.0))
    add(Case("lod-exactly-zero-magnifies", "sampler2D", "textureLod(tex, coord.xy, 0.0)",
             texture("2d", "rgba32f", (8, 8), min_filter="nearest", mag_filter="linear"), scale=2.0))
    add(Case("lod-past-the-last-level-float", "sampler2D", "textureLod(tex, coord.xy, coord.z * 4.0 + 6.0)",
             texture("2d", "rgba32f", (16, 16), min_filter="linear_mipmap_linear", mipmaps="given"), scale=1.0))
    add(Case("lod-past-the-last-level-infinite", "sampler2D", "textureLod(tex, coord.xy, 4.75)",
             _infinite_last_level, scale=1.0))
    # Biases off the 1/256 grid Mesa keeps them on (it rounds halves away from zero), and exact half steps.
    for bias in (0.1, 0.3, -0.2, 1.5 / 256, -0.5 / 256, 2.5 / 256, -3.5 / 256):
        add(Case(f"lod-bias-grid-{bias * 256:+.1f}", "sampler2D", "texture(tex, coord.xy)",
                 texture("2d", "rgba8", (32, 32), min_filter="linear_mipmap_linear", mipmaps="generate",
                         lod_bias=bias), scale=8.0))
    # A texture's bias past Mesa's limit of 16 (GL_MAX_TEXTURE_LOD_BIAS) is clamped to it: lambda from huge
    # gradients (15 to 21) less 16, not 20, reads levels 0 to 5.
    add(Case("lod-bias-past-the-limit", "sampler2D",
             "textureGrad(tex, coord.xy, vec2(exp2(coord.z + 12.0), 0.0), vec2(0.0, 4096.0))",
             texture("2d", "rgba8", (64, 64), min_filter="linear_mipmap_linear", mipmaps="generate", lod_bias=-20.0),
             scale=3.0))
    # The lookup functions.
    mip = texture("2d", "rgba8", (16, 16), min_filter="linear_mipmap_linear", mipmaps="generate")
    mipf = texture("2d", "rgba32f", (16, 16), min_filter="linear_mipmap_linear", mipmaps="generate")
    mag_min = texture("2d", "rgba8", (16, 16), min_filter="nearest_mipmap_nearest", mag_filter="linear",
                      mipmaps="generate")
    for name, expr in (("lod", "textureLod(tex, coord.xy, coord.z * 2.0 + 1.5)"),
                       ("bias", "texture(tex, coord.xy, coord.w * 2.0)"),
                       ("grad", "textureGrad(tex, coord.xy, coord.zw * 0.2, coord.wz * 0.1)"),
                       ("offset", "textureOffset(tex, coord.xy, ivec2(-3, 2))"),
                       ("lod-offset", "textureLodOffset(tex, coord.xy, coord.z + 1.0, ivec2(1, -8))"),
                       ("grad-offset", "textureGradOffset(tex, coord.xy, coord.zw * 0.1, coord.wz * 0.3, ivec2(7, 0))"),
                       ("proj3", "textureProj(tex, vec3(coord.xy, coord.z * 0.5 + 2.0))"),
                       ("proj4", "textureProj(tex, vec4(coord.xy, 9.0, coord.w * 0.5 + 2.0))"),
                       ("proj-lod", "textureProjLod(tex, vec3(coord.xy, 1.5), coord.z + 1.0)"),
                       ("proj-offset", "textureProjOffset(tex, vec3(coord.xy, 1.5), ivec2(2, 3))"),
                       ("fetch", "texelFetch(tex, ivec2(coord.xy * 4.0), int(coord.z + 1.5))"),
                       ("fetch-offset", "texelFetchOffset(tex, ivec2(coord.xy * 4.0), 1, ivec2(-1, 2))"),
                       ("size", "vec4(textureSize(tex, 0), textureSize(tex, 3)) / 16.0"),
                       ("levels", "vec4(textureQueryLevels(tex)) / 8.0"),
                       ("query-lod", "vec4(textureQueryLod(tex, coord.xy), 0.0, 0.0)"),
                       ("gather", "textureGather(tex, coord.xy)"),
                       ("gather-component", "textureGather(tex, coord.xy, 2)"),
                       ("gather-offset", "textureGatherOffset(tex, coord.xy, ivec2(-2, 1), 1)")):
        for label, factory in (("rgba8", mip), ("rgba32f", mipf)):
            add(Case(f"function-{name}-{label}", "sampler2D", expr, factory, scale=2.5,
                     version=430 if name == "levels" else 400))
        if name in ("lod", "bias", "grad"):
            add(Case(f"function-{name}-mag-min", "sampler2D", expr, mag_min, scale=2.5, **MIXED))
    for wrapping in ("repeat", "clamp_to_edge", "mirrored_repeat", "clamp_to_border"):
        add(Case(f"gather-{wrapping}", "sampler2D", "textureGather(tex, coord.xy, 0)",
                 texture("2d", "r32f", (9, 16), min_filter="linear", wrap_s=wrapping, wrap_t=wrapping,
                         border_color=(0.5, 0, 0, 0)), scale=2.0))
    add(Case("size-per-invocation", "sampler2D", "vec4(textureSize(tex, int(abs(coord.z) * 3.0)), 0.0, 0.0) / 16.0",
             mip, scale=2.5, known="llvmpipe answers textureSize for a SIMD vector with one lane's level; "
             "GLSL lets each invocation ask its own, as we do"))
    add(Case("query-lod-nearest", "sampler2D", "vec4(textureQueryLod(tex, coord.xy), 0.0, 0.0)",
             texture("2d", "rgba8", (32, 32), min_filter="linear_mipmap_nearest", mipmaps="generate", lod_bias=0.5,
                     min_lod=0.5, max_lod=3.5), scale=4.0))
    add(Case("query-lod-cube", "samplerCube", "vec4(textureQueryLod(tex, coord.xyz), 0.0, 0.0)",
             texture("cube", "rgba32f", (8,), min_filter="linear_mipmap_linear", mipmaps="generate"), scale=1.0,
             known="llvmpipe's textureQueryLod of a cube map is not the level of detail its own texture() uses "
             "(which ours matches bit for bit, cube-*-linear_mipmap_linear); we give that one"))
    add(Case("query-lod-none", "sampler2D", "vec4(textureQueryLod(tex, coord.xy), 0.0, 0.0)",
             texture("2d", "rgba8", (32, 32), min_filter="linear"), scale=4.0))
    # Other targets.
    for fmt in ("rgba8", "rgba32f"):
        for f in ("nearest", "linear", "linear_mipmap_linear", "nearest_mipmap_nearest"):
            mip = "generate" if "mipmap" in f else None
            mixed = MIXED if f.startswith("nearest") else {}       # and mag_filter linear
            add(Case(f"1d-{fmt}-{f}", "sampler1D", "texture(tex, coord.x)",
                     texture("1d", fmt, (16,), min_filter=f, mipmaps=mip), scale=3.0, **mixed))
            add(Case(f"3d-{fmt}-{f}", "sampler3D", "texture(tex, coord.xyz)",
                     texture("3d", fmt, (8, 8, 8), min_filter=f, mipmaps=mip, wrap_r="mirrored_repeat"), scale=2.0,
                     **mixed))
            add(Case(f"array-{fmt}-{f}", "sampler2DArray", "texture(tex, vec3(coord.xy, coord.z * 2.0 + 1.5))",
                     texture("2d_array", fmt, (8, 8, 4), min_filter=f, mipmaps=mip), scale=3.0, **mixed))
            add(Case(f"cube-{fmt}-{f}", "samplerCube", "texture(tex, coord.xyz)",
                     texture("cube", fmt, (8,), min_filter=f, mipmaps=mip), scale=1.0, **mixed))
    add(Case("1d-fetch-size", "sampler1D", "texelFetch(tex, int(coord.x * 8.0), 0) + float(textureSize(tex, 1))",
             texture("1d", "rgba8", (16,), min_filter="nearest"), scale=1.0))
    add(Case("3d-lod-offset", "sampler3D", "textureLodOffset(tex, coord.xyz, coord.w + 1.0, ivec3(1, -1, 2))",
             texture("3d", "rgba8", (8, 8, 8), min_filter="linear_mipmap_linear", mipmaps="generate"), scale=2.0))
    add(Case("3d-rgba8-clamp-npot", "sampler3D", "texture(tex, coord.xyz)",
             texture("3d", "rgba8", (5, 6, 7), min_filter="linear", wrap_s="clamp_to_edge", wrap_t="clamp_to_edge",
                     wrap_r="clamp_to_edge"), scale=2.0))
    add(Case("3d-fetch-size", "sampler3D", "texelFetch(tex, ivec3(coord.xyz * 4.0), 0) + "
             "vec4(textureSize(tex, 1), 0.0) / 8.0", texture("3d", "rgba32f", (8, 4, 8), min_filter="nearest",
                                                            mipmaps="generate"), scale=1.0))
    add(Case("array-fetch-size", "sampler2DArray", "texelFetch(tex, ivec3(coord.xy * 4.0, coord.z * 2.0 + 1.5), 0) "
             "+ vec4(textureSize(tex, 0), 0.0) / 8.0", texture("2d_array", "rgba8", (8, 8, 4), min_filter="nearest"),
             scale=1.0))
    add(Case("array-gather", "sampler2DArray", "textureGather(tex, vec3(coord.xy, coord.z * 2.0 + 1.5), 1)",
             texture("2d_array", "rgba8", (8, 8, 4), min_filter="linear"), scale=2.0))
    for fmt in ("rgba8", "rgba32f"):
        for f in ("nearest", "linear", "linear_mipmap_linear"):
            mip = "generate" if "mipmap" in f else None
            # Corners (three faces meet) switch llvmpipe's whole SIMD vector to a weighted sum: the same
            # limit as MIXED below, for the lanes of a vector that the triangle does not cover.
            add(Case(f"cube-seamless-{fmt}-{f}", "samplerCube", "texture(tex, coord.xyz)",
                     texture("cube", fmt, (8,), min_filter=f, mag_filter="nearest" if f == "nearest" else "linear",
                             mipmaps=mip, cube_map_seamless=True), scale=1.0, **(MIXED if f != "nearest" else {})))
    add(Case("cube-seamless-small-faces", "samplerCube", "texture(tex, coord.xyz)",
             texture("cube", "rgba32f", (2,), min_filter="linear", cube_map_seamless=True), scale=1.0, **MIXED))
    add(Case("cube-lod", "samplerCube", "textureLod(tex, coord.xyz, coord.w + 1.0)",
             texture("cube", "rgba8", (16,), min_filter="linear_mipmap_linear", mipmaps="generate"), scale=1.0))
    add(Case("cube-gather", "samplerCube", "textureGather(tex, coord.xyz, 0)",
             texture("cube", "r32f", (8,), min_filter="linear"), scale=1.0))
    add(Case("cube-size", "samplerCube", "vec4(textureSize(tex, 1), textureQueryLevels(tex), 0.0)",
             texture("cube", "rgba8", (8,), min_filter="linear_mipmap_linear", mipmaps="generate"), scale=1.0,
             version=430))
    # Rectangle textures: coordinates in texels, one level, the clamps only.
    for fmt in ("rgba8", "rgba32f"):
        for f in ("nearest", "linear"):
            add(Case(f"rect-{fmt}-{f}", "sampler2DRect", "texture(tex, coord.xy * 4.0)",
                     texture("rect", fmt, (13, 7), min_filter=f, mag_filter=f), scale=3.0))
    rect_mixed = texture("rect", "rgba8", (13, 7), min_filter="nearest", mag_filter="linear", wrap_t="clamp_to_border",
                         border_color=(0.5, 0.25, 1.0, 0.0))
    for name, expr in (("mag-min", "texture(tex, coord.xy * 4.0)"),
                       ("grad", "textureGrad(tex, coord.xy * 4.0, coord.zw, coord.wz * 3.0)"),
                       ("proj", "textureProj(tex, vec3(coord.xy * 4.0, coord.z * 0.5 + 2.0))"),
                       ("offset", "textureOffset(tex, coord.xy * 4.0, ivec2(1, -2))"),
                       ("fetch-size", "texelFetch(tex, ivec2(coord.xy * 4.0)) + vec4(textureSize(tex), 0.0, 0.0) / 16.0"),
                       ("gather", "textureGather(tex, coord.xy * 4.0, 1)")):
        add(Case(f"rect-{name}", "sampler2DRect", expr, rect_mixed, scale=3.0, **(MIXED if name == "mag-min" else {})))
    add(Case("rect-border-float", "sampler2DRect", "texture(tex, coord.xy * 4.0)",
             texture("rect", "rgba32f", (5, 6), min_filter="linear", wrap_s="clamp_to_border",
                     wrap_t="clamp_to_border", border_color=(0.5, -1.0, 2.0, 1.0)), scale=3.0))
    add(Case("rect-shadow", "sampler2DRectShadow", "texture(tex, vec3(coord.xy * 4.0, coord.z * 0.75 + 0.5))",
             texture("rect", "depth_component24", (9, 8), compare_mode="compare_ref_to_texture", compare_func="less"),
             scale=3.0))
    # 1D array textures: each layer a row, the layer rounded and clamped.
    for fmt in ("rgba8", "rgba32f"):
        for f in ("nearest", "linear", "linear_mipmap_linear"):
            add(Case(f"1d-array-{fmt}-{f}", "sampler1DArray", "texture(tex, vec2(coord.x, coord.y * 2.0 + 1.5))",
                     texture("1d_array", fmt, (16, 5), min_filter=f, mag_filter="linear" if f != "nearest" else f,
                             mipmaps="generate" if "mipmap" in f else None), scale=3.0))
    add(Case("1d-array-given-lod-offset", "sampler1DArray", "textureLodOffset(tex, vec2(coord.x, coord.y * 2.0 + 1.5), "
             "coord.z + 1.0, -3) + texelFetch(tex, ivec2(coord.x * 8.0, coord.y * 2.0 + 1.5), 1) + "
             "vec4(textureSize(tex, 1), 0.0, 0.0) / 8.0",
             texture("1d_array", "rgba16", (16, 4), min_filter="linear_mipmap_linear", mipmaps="given"), scale=2.0))
    for fmt, state in (("depth_component32f", dict(min_filter="linear_mipmap_nearest", mipmaps="generate")),
                       ("depth_component16", dict(min_filter="linear"))):
        add(Case(f"1d-array-shadow-{fmt}", "sampler1DArrayShadow",
                 "texture(tex, vec3(coord.x, coord.y * 2.0 + 1.5, coord.z * 0.75 + 0.5))",
                 texture("1d_array", fmt, (16, 4), compare_mode="compare_ref_to_texture", compare_func="lequal",
                         **state), scale=3.0))
    # Buffer textures: texelFetch (past the end too) and textureSize.
    for fmt, sampler in (("rgba8", "samplerBuffer"), ("r16f", "samplerBuffer"), ("rg32f", "samplerBuffer"),
                         ("rgba16", "samplerBuffer"), ("r32ui", "usamplerBuffer"), ("rgba16i", "isamplerBuffer")):
        add(Case(f"buffer-{fmt}", sampler, "vec4(texelFetch(tex, int(coord.x * 40.0))) + float(textureSize(tex)) / 64.0",
                 texture("buffer", fmt, (37,)), scale=1.0))
    # Integer textures: exact texels.
    for fmt, sampler in (("r32i", "isampler2D"), ("r32ui", "usampler2D"), ("rgba8ui", "usampler2D")):
        add(Case(f"integer-{fmt}", sampler, "texture(tex, coord.xy)",
                 texture("2d", fmt, (8, 8), min_filter="nearest", mag_filter="nearest"), scale=3.0))
        add(Case(f"integer-{fmt}-fetch", sampler, "texelFetch(tex, ivec2(coord.xy * 4.0), 0)",
                 texture("2d", fmt, (8, 8), min_filter="nearest", mag_filter="nearest"), scale=1.0))
        add(Case(f"integer-{fmt}-gather", sampler, "textureGather(tex, coord.xy, 0)",
                 texture("2d", fmt, (8, 8), min_filter="nearest", mag_filter="nearest", wrap_s="clamp_to_edge"),
                 scale=2.0))
        add(Case(f"integer-{fmt}-border", sampler, "texture(tex, coord.xy)",
                 texture("2d", fmt, (8, 8), min_filter="nearest", mag_filter="nearest", wrap_s="clamp_to_border",
                         wrap_t="clamp_to_border", border_color=(7, 3, 2, 9)), scale=3.0))
        if fmt == "r32i":                                                 # a signed border, to its limits
            add(Case("integer-r32i-border-negative", sampler, "texture(tex, coord.xy)",
                     texture("2d", fmt, (8, 8), min_filter="nearest", mag_filter="nearest", wrap_s="clamp_to_border",
                             wrap_t="clamp_to_border", border_color=(-7, -2**31, 2**31 - 1, -1)), scale=3.0))
        # Incomplete (a linear filter on an integer texture): llvmpipe samples (0, 0, 0, the bits of 1.0f).
        add(Case(f"integer-{fmt}-incomplete", sampler, "texture(tex, coord.xy)",
                 texture("2d", fmt, (8, 8), min_filter="nearest", mag_filter="linear"), scale=1.0))
        add(Case(f"integer-{fmt}-incomplete-min", sampler, "texture(tex, coord.xy)",
                 texture("2d", fmt, (8, 8), min_filter="linear", mag_filter="nearest"), scale=1.0))
        add(Case(f"integer-{fmt}-incomplete-fetch", sampler, "texelFetch(tex, ivec2(coord.xy * 4.0), 0)",
                 texture("2d", fmt, (8, 8), min_filter="nearest", mag_filter="linear"), scale=1.0,
                 known=INCOMPLETE_FETCH))
    add(Case("incomplete-fetch", "sampler2D", "texelFetch(tex, ivec2(coord.xy * 4.0), 0)",
             texture("2d", "rgba8", (8, 8)), scale=1.0, known=INCOMPLETE_FETCH))   # GL's default filter, no mipmaps
    # Shadow samplers: every compare function, both filters, 2D, cube and array.
    for func in ("never", "less", "equal", "lequal", "greater", "notequal", "gequal", "always"):
        add(Case(f"shadow-{func}", "sampler2DShadow", "texture(tex, vec3(coord.xy, coord.z * 0.5 + 0.5))",
                 texture("2d", "depth_component32f", (8, 8), min_filter="linear", compare_mode="compare_ref_to_texture",
                         compare_func=func), scale=2.0))
    for f in ("nearest", "linear_mipmap_linear"):
        mip = "generate" if "mipmap" in f else None
        add(Case(f"shadow-filter-{f}", "sampler2DShadow", "texture(tex, vec3(coord.xy, coord.z * 0.5 + 0.5))",
                 texture("2d", "depth_component32f", (16, 16), min_filter=f, mag_filter="nearest", mipmaps=mip,
                         compare_mode="compare_ref_to_texture"), scale=4.0))
    for name, sampler, expr in (
            ("proj", "sampler2DShadow", "textureProj(tex, vec4(coord.xy, coord.z * 0.5 + 0.5, 1.5))"),
            ("lod", "sampler2DShadow", "textureLod(tex, vec3(coord.xy, coord.z * 0.5 + 0.5), 1.0)"),
            ("proj-lod", "sampler2DShadow", "textureProjLod(tex, vec4(coord.xy, coord.z * 0.5 + 0.5, 1.5), 1.0)"),
            ("offset", "sampler2DShadow", "textureOffset(tex, vec3(coord.xy, coord.z * 0.5 + 0.5), ivec2(1, 1))"),
            ("gather", "sampler2DShadow", "textureGather(tex, coord.xy, coord.z * 0.5 + 0.5)"),
            ("cube", "samplerCubeShadow", "texture(tex, vec4(coord.xyz, coord.w * 0.5 + 0.5))"),
            ("array", "sampler2DArrayShadow", "texture(tex, vec4(coord.xy, coord.z * 2.0 + 1.5, coord.w * 0.5 + 0.5))")):
        target = {"samplerCubeShadow": "cube", "sampler2DArrayShadow": "2d_array"}.get(sampler, "2d")
        size = {"cube": (8,), "2d_array": (8, 8, 4)}.get(target, (8, 8))
        add(Case(f"shadow-{name}", sampler, expr,
                 texture(target, "depth_component32f", size, min_filter="linear_mipmap_nearest", mipmaps="generate",
                         compare_mode="compare_ref_to_texture", compare_func="less"), scale=2.0))
    add(Case("depth-as-color", "sampler2D", "texture(tex, coord.xy)",
             texture("2d", "depth_component32f", (8, 8), min_filter="linear"), scale=2.0))
    # Incomplete: GL's default min filter and no mipmaps samples (0, 0, 0, 1); its size is that of a 1x1 texture
    # of one level and one layer, at lod 0 only.
    add(Case("incomplete", "sampler2D", "texture(tex, coord.xy)", texture("2d", "rgba8", (8, 8)), scale=2.0))
    for sampler, target, size, expr in (
            ("sampler1D", "1d", (8,), "textureSize(tex, 0), textureSize(tex, 1), 0.0, 0.0"),
            ("sampler2D", "2d", (8, 4), "textureSize(tex, 0), textureSize(tex, 1)"),
            ("sampler3D", "3d", (8, 4, 2), "textureSize(tex, 0), textureSize(tex, 1).x"),
            ("samplerCube", "cube", (8,), "textureSize(tex, 0), textureSize(tex, 1)"),
            ("sampler1DArray", "1d_array", (8, 3), "textureSize(tex, 0), textureSize(tex, 1)"),
            ("sampler2DArray", "2d_array", (8, 4, 3), "textureSize(tex, 0), textureSize(tex, 1).z")):
        add(Case(f"incomplete-size-{target}", sampler, f"vec4({expr}) / 8.0", texture(target, "rgba8", size),
                 scale=1.0))
    add(Case("incomplete-size-integer", "usampler2D", "vec4(textureSize(tex, 0), textureSize(tex, 1)) / 8.0",
             texture("2d", "rgba8ui", (8, 8), min_filter="linear", mag_filter="nearest"), scale=1.0))
    # The formats beyond the 8-bit and 32-bit float ones: each fetched (its texels exactly), filtered, and read
    # past a border colour outside its range (llvmpipe clamps it to the format's); integer ones nearest.
    wide_border = (1.5, -1.5, 0.25, 2.0)
    for fmt in ("r16", "rg16", "rgba16", "r8_snorm", "rg8_snorm", "rgba8_snorm", "r16_snorm", "rg16_snorm",
                "rgba16_snorm", "rgb10_a2", "r16f", "rg16f", "r11f_g11f_b10f", "rgb9_e5"):
        add(Case(f"format-{fmt}-linear", "sampler2D", "texture(tex, coord.xy)",
                 texture("2d", fmt, (8, 8), min_filter="linear", mag_filter="linear", wrap_s="clamp_to_border",
                         border_color=wide_border), scale=3.0))
        add(Case(f"format-{fmt}-fetch", "sampler2D", "texelFetch(tex, ivec2(coord.xy * 4.0), 0)",
                 texture("2d", fmt, (8, 8), min_filter="nearest"), scale=1.0))
    add(Case("format-rgba16-mipmaps", "sampler2D", "texture(tex, coord.xy)",
             texture("2d", "rgba16", (16, 16), min_filter="linear_mipmap_linear", mipmaps="given"), scale=6.0))
    for fmt in ("r8i", "r8ui", "rg8i", "rg8ui", "rgba8i", "r16i", "r16ui", "rg16i", "rg16ui", "rgba16i", "rgba16ui",
                "rg32i", "rg32ui", "rgba32i", "rgba32ui", "rgb10_a2ui"):
        signed = not fmt.endswith("ui")
        sampler = "isampler2D" if signed else "usampler2D"
        border = (-7, -300, 70000, 9) if signed else (7, 300, 70000, 2**31)
        add(Case(f"format-{fmt}", sampler, "texture(tex, coord.xy)",
                 texture("2d", fmt, (8, 8), min_filter="nearest", mag_filter="nearest", wrap_s="clamp_to_border",
                         wrap_t="clamp_to_border", border_color=border), scale=3.0))
        add(Case(f"format-{fmt}-fetch", sampler, "texelFetch(tex, ivec2(coord.xy * 4.0), 0)",
                 texture("2d", fmt, (8, 8), min_filter="nearest", mag_filter="nearest"), scale=1.0))
    # Normalised depth: the shadow compare clamps the reference to [0, 1] (here it runs from -1 to 2);
    # float depth does not.
    for fmt in ("depth_component16", "depth_component24", "depth24_stencil8", "depth_component32f"):
        for func in ("lequal", "greater", "equal"):
            add(Case(f"depth-{fmt}-{func}", "sampler2DShadow", "texture(tex, vec3(coord.xy, coord.z * 0.75 + 0.5))",
                     texture("2d", fmt, (8, 8), min_filter="linear", compare_mode="compare_ref_to_texture",
                             compare_func=func, wrap_s="clamp_to_border", border_color=(1.5, 0, 0, 0)), scale=2.0))
        add(Case(f"depth-{fmt}-as-color", "sampler2D", "texture(tex, coord.xy)",
                 texture("2d", fmt, (8, 8), min_filter="linear"), scale=2.0))
        add(Case(f"depth-{fmt}-fetch", "sampler2D", "texelFetch(tex, ivec2(coord.xy * 4.0), 0)",
                 texture("2d", fmt, (8, 8), min_filter="nearest"), scale=1.0))
    # Texture swizzle: components from others, zero and one, on both filtering paths, fetches, gathers.
    for name, fmt, sampler, expr, swizzle in (
            ("8-bit", "rgba8", "sampler2D", "texture(tex, coord.xy)", ("blue", "zero", "red", "one")),
            ("float", "rgba32f", "sampler2D", "texture(tex, coord.xy)", ("alpha", "alpha", "green", "zero")),
            ("r8", "r8", "sampler2D", "texture(tex, coord.xy)", ("one", "red", "red", "red")),
            ("fetch", "rg16", "sampler2D", "texelFetch(tex, ivec2(coord.xy * 4.0), 0)", ("green", "one", "red", "zero")),
            ("gather", "rgba32f", "sampler2D", "textureGather(tex, coord.xy, 0)", ("blue", "red", "green", "alpha")),
            ("gather-one", "rgba8", "sampler2D", "textureGather(tex, coord.xy, 1) + textureGather(tex, coord.xy, 2)",
             ("blue", "one", "zero", "alpha")),
            ("integer", "rgba16ui", "usampler2D", "texture(tex, coord.xy)", ("one", "zero", "alpha", "red")),
            ("depth", "depth_component24", "sampler2D", "texture(tex, coord.xy)", ("one", "red", "zero", "red")),
            ("shadow", "depth_component32f", "sampler2DShadow", "texture(tex, vec3(coord.xy, coord.z * 0.5 + 0.5))",
             ("zero", "red", "one", "red"))):
        filt = "nearest" if fmt.endswith("ui") else "linear"
        state = dict(compare_mode="compare_ref_to_texture") if sampler.endswith("Shadow") else {}
        add(Case(f"swizzle-{name}", sampler, expr, texture("2d", fmt, (8, 8), min_filter=filt, mag_filter=filt,
                                                           swizzle=swizzle, **state), scale=2.0))
    # Arrays of samplers (one texture per element, bound to units in order), arrays of arrays, structs
    # holding samplers, indexed by constants, a uniform and an expression uniform in each quad.
    flat = texture("2d", "rgba8", (8, 8), min_filter="linear")
    mipped = texture("2d", "rgba8", (16, 16), min_filter="linear_mipmap_linear", mipmaps="generate")
    floats = texture("2d", "rgba32f", (8, 4), min_filter="nearest", mag_filter="nearest", wrap_s="clamp_to_edge")
    add(Case("sampler-array-constant", "", "texture(tex[0], coord.xy) + texture(tex[2], coord.zw) * 0.5",
             uniforms(tex=[flat, mipped, floats]), declarations="uniform sampler2D tex[3];", scale=2.0))
    add(Case("sampler-array-uniform-index", "", "texture(tex[which], coord.xy) - texture(tex[which - 1], coord.yx)",
             uniforms(tex=[flat, mipped, floats], which=1), scale=2.0,
             declarations="uniform sampler2D tex[3];\nuniform int which;"))
    add(Case("sampler-array-per-quad", "", "texture(tex[(int(gl_FragCoord.x) / 8 + int(gl_FragCoord.y) / 4) % 3], "
             "coord.xy)", uniforms(tex=[mipped, floats, flat]), declarations="uniform sampler2D tex[3];", scale=3.0))
    add(Case("sampler-array-of-arrays", "", "texelFetch(tex[1][0], ivec2(coord.xy * 4.0), 0) + "
             "texture(tex[0][int(coord.w > 0.0)], coord.xy) + vec4(textureSize(tex[1][1], 0), 0.0, 0.0) / 8.0",
             uniforms(tex=[[flat, floats], [texture("2d", "rg32f", (8, 8), min_filter="nearest"), mipped]]),
             declarations="uniform sampler2D tex[2][2];", version=430, scale=2.0))
    add(Case("sampler-array-integer", "", "vec4(texture(tex[1], coord.xy)) / 255.0 + vec4(texelFetch(tex[0], "
             "ivec2(coord.xy * 4.0), 0) % 7u)", uniforms(tex=[texture("2d", "r32ui", (8, 8), min_filter="nearest",
                                                                      mag_filter="nearest"),
                                                              texture("2d", "rgba8ui", (8, 8), min_filter="nearest",
                                                                      mag_filter="nearest")]),
             declarations="uniform usampler2D tex[2];", scale=2.0))
    add(Case("sampler-array-shadow-in-function", "", "lit(tex[1], vec3(coord.xy, coord.z * 0.5 + 0.5)) + "
             "lit(tex[0], vec3(coord.yx, 0.5))", uniforms(tex=[
                 texture("2d", "depth_component32f", (8, 8), min_filter="linear",
                         compare_mode="compare_ref_to_texture", compare_func=f) for f in ("less", "gequal")]),
             declarations="uniform sampler2DShadow tex[2];\n"
             "float lit(sampler2DShadow s, vec3 p) { return texture(s, p); }", scale=2.0))
    add(Case("sampler-struct", "", "texture(light.map, coord.xy).xy * light.tint, texture(lights[1].map, coord.zw).x * "
             "lights[0].tint, texture(lights[0].map, coord.xy).w",
             uniforms(**{"light.map": mipped, "light.tint": np.float32(0.5), "lights[0].map": flat,
                         "lights[0].tint": np.float32(2.0), "lights[1].map": floats, "lights[1].tint": np.float32(-1)}),
             declarations="struct Light { sampler2D map; float tint; };\nuniform Light light;\n"
             "uniform Light lights[2];", scale=2.0))
    add(Case("sampler-struct-array-member", "", "texture(sets[which].maps[1], coord.xy) + "
             "texture(sets[1 - which].maps[0], coord.yx)",
             uniforms(**{"sets[0].maps": [flat, floats], "sets[1].maps": [mipped, flat], "which": 1}),
             declarations="struct Set { sampler2D maps[2]; };\nuniform Set sets[2];\nuniform int which;", scale=2.0))
    # Completeness at its boundaries: 8x8 given levels are levels 0-3; the base level the last one (complete) or
    # one past it (incomplete), above max_level (incomplete), and a mipmapped filter from the 1x1 level.
    for name, state in (("base-last", dict(base_level=3)), ("base-past-last", dict(base_level=4)),
                        ("base-above-max", dict(base_level=2, max_level=1)), ("base-equals-max", dict(base_level=2,
                                                                                                       max_level=2))):
        for f in ("linear", "nearest_mipmap_linear"):
            known = BASE_ABOVE_MAX if name == "base-above-max" and f == "linear" else ""
            made = texture("2d", "rgba8", (8, 8), min_filter=f, mag_filter="linear", mipmaps="given", **state)
            add(Case(f"complete-{name}-{f}", "sampler2D", "texture(tex, coord.xy)", made, scale=2.0, known=known))
            # textureSize of the base level and the next, and the levels: max_level bounds them under either
            # filter; an incomplete texture answers as the 1x1 texture Mesa binds in its place.
            add(Case(f"complete-{name}-{f}-size", "sampler2D", "vec4(textureSize(tex, 0), textureSize(tex, 1)) / 8.0",
                     made, scale=2.0, known=known))
            incomplete = name in ("base-past-last", "base-above-max")
            add(Case(f"complete-{name}-{f}-levels", "sampler2D", "vec4(textureQueryLevels(tex)) / 8.0", made,
                     scale=2.0, version=430, known=INCOMPLETE_LEVELS if incomplete else ""))
    add(Case("fetch-past-max-level-linear", "sampler2D", "texelFetch(tex, ivec2(coord.xy * 4.0), int(coord.z + 1.5))",
             texture("2d", "rgba32f", (8, 8), min_filter="linear", mipmaps="given", max_level=1), scale=2.5))
    # Derivatives of varyings, every form.
    for fn in ("dFdx", "dFdy", "fwidth"):
        add(Case(f"derivative-{fn}", "sampler2D", f"{fn}(coord * coord) * 10.0",
                 texture("2d", "rgba8", (4, 4), min_filter="nearest"), scale=2.0))
        for form in ("Fine", "Coarse"):
            add(Case(f"derivative-{fn}{form}", "sampler2D", f"{fn}{form}(coord.xy * coord.zw), "
                     f"{fn}{form}(coord.x), 1.0", texture("2d", "rgba8", (4, 4), min_filter="nearest"),
                     scale=2.0, version=450))
    return cases

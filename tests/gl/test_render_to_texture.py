"""Render to texture: a draw into a texture's mip level, cube face, array layer or 3D slice (colour or depth),
then a draw that samples it, by us and by llvmpipe (glFramebufferTexture2D / glFramebufferTextureLayer on the
same texture): every level of the texture identical afterwards, and the frame that sampled it identical."""

import numpy as np
import pytest

import pipeline as pl
from pipeline.errors import InputError, InputTypeError
from pipeline.gl.draw import DrawCall
from pipeline.gl.framebuffer import Framebuffer, TextureImage
from pipeline.gl.program import Program
from pipeline.gl.state import RenderState
from pipeline.reference.render_to_texture import TexturePass, reference_render_to_texture
from pipeline.textures.sampling import tables
from pipeline.textures.texture import Texture

VS = "in vec4 pos;\nin vec4 col;\nout vec4 v_col;\nvoid main() { gl_Position = pos; v_col = col; }"
FS = "in vec4 v_col;\nout vec4 c;\nvoid main() { c = v_col * 1.25 - 0.1; }"
QUAD = {"pos": np.array([[-1, -1, 0, 1], [3, -1, 0, 1], [-1, 3, 0, 1]], np.float32), "col": np.ones((3, 4), np.float32)}
# What the second draw reads of the image the first wrote: texel (x, y) of the image at each pixel.
READERS = {
    "2d": "uniform sampler2D t;\nout vec4 c;\nvoid main() { c = texelFetch(t, ivec2(gl_FragCoord.xy), {level}); }",
    "2d_array": "uniform sampler2DArray t;\nout vec4 c;\n"
                "void main() { c = texelFetch(t, ivec3(gl_FragCoord.xy, {layer}), {level}); }",
    "3d": "uniform sampler3D t;\nout vec4 c;\nvoid main() { c = texelFetch(t, ivec3(gl_FragCoord.xy, {layer}), {level}); }",
    # Face -y (3): s = (rx + 1) / 2, t = (-rz + 1) / 2 at texel centres; nearest filtering.
    "cube": "uniform samplerCube t;\nuniform vec2 size;\nout vec4 c;\nvoid main() {\n"
            "    vec2 st = gl_FragCoord.xy / size * 2.0 - 1.0;\n"
            "    c = textureLod(t, vec3(st.x, -1.0, -st.y), {level}.0);\n}",
}


def triangles(rng, n=6, z=0.9):
    xy = rng.uniform(-1.2, 1.2, (3 * n, 2))
    pos = np.concatenate([xy, rng.uniform(-z, z, (3 * n, 1)), np.ones((3 * n, 1))], axis=1).astype(np.float32)
    return {"pos": pos, "col": rng.uniform(0, 1, (3 * n, 4)).astype(np.float32)}


def texture(rng, target, fmt, size=(12, 10), layers=4, levels=4):
    """A texture with random texels in every level, so that what a draw leaves alone shows."""
    w, h = (size[0], size[0]) if target == "cube" else size
    depth = {"2d": None, "cube": 6, "2d_array": layers, "3d": layers}[target]
    comps = {"rgba8": 4, "r8": 1, "rgba32f": 4, "rg32f": 2, "r32f": 1, "depth_component32f": 1,
             "depth_component24": 1, "depth_component16": 1}[fmt]

    def level(k):
        shape = (max(1, h >> k), max(1, w >> k))
        if depth is not None:
            shape = ((max(1, depth >> k) if target == "3d" else depth),) + shape
        shape += (comps,)
        if fmt in ("rgba8", "r8"):
            return rng.integers(0, 256, shape).astype(np.uint8)
        if fmt == "depth_component24":
            return rng.integers(0, 2**24, shape).astype(np.uint32)
        if fmt == "depth_component16":
            return rng.integers(0, 2**16, shape).astype(np.uint16)
        return rng.uniform(0 if fmt.startswith("depth") else -2, 1, shape).astype(np.float32)
    return Texture(level(0), target, fmt, mipmaps=[level(k) for k in range(1, levels)],
                   min_filter="nearest_mipmap_nearest", mag_filter="nearest")


CASES = [("2d", "rgba8", 1, 0), ("2d", "rgba32f", 0, 0), ("cube", "rgba8", 1, 3), ("cube", "rg32f", 0, 3),
         ("2d_array", "rgba8", 0, 2), ("2d_array", "r32f", 1, 3), ("3d", "rgba8", 1, 1), ("3d", "r8", 0, 3)]


@pytest.mark.parametrize("target, fmt, level, layer", CASES, ids=lambda v: str(v))
def test_a_draw_into_a_texture_image_is_what_the_next_draw_samples(target, fmt, level, layer, rng):
    t = texture(rng, target, fmt)
    image = TextureImage(t, level, layer)
    w, h = image.size
    first = [DrawCall(Program(VS, FS), triangles(rng), state=RenderState(cull="none", depth_test="less"))]
    reader = Program("in vec4 pos;\nvoid main() { gl_Position = pos; }",
                     READERS[target].replace("{level}", str(level)).replace("{layer}", str(layer)))
    uniforms = {"t": t} | ({"size": np.array([w, h], np.float32)} if target == "cube" else {})
    second = [DrawCall(reader, {"pos": QUAD["pos"]}, uniforms, state=RenderState(cull="none"))]
    clear = (0.2, 0.4, 0.6, 0.8) if level == 0 else None           # an uncleared image keeps its texels
    passes = [TexturePass(image, first, clear_color=clear)]
    before = [r.copy() for r in t.raw]
    ref, read = reference_render_to_texture(passes, (w, h), second, (0, 0, 0, 0), color_formats=("rgba32f",))

    fb = Framebuffer(w, h, color=image)
    if clear is not None:
        fb.clear(clear, 1.0)
    for call in first:
        call.run(fb)
    out = Framebuffer(w, h, color="rgba32f")
    out.clear((0, 0, 0, 0))
    for call in second:
        call.run(out)

    for k, (ours, theirs) in enumerate(zip(t.raw, read[id(t)])):
        assert np.array_equal(ours, theirs), f"level {k}: {np.count_nonzero(ours != theirs)} texel values differ"
    assert np.array_equal(out.color, ref.color), f"{np.count_nonzero(out.color != ref.color)} sampled values differ"
    written = np.any(t.raw[level][layer] != before[level][layer], axis=-1)
    assert 0.2 < written.mean() < 1.0 or clear is not None                 # drawn into, some left as it was
    for k in range(len(t.raw)):                                             # only that image was written
        others = np.ones(t.raw[k].shape[0], bool)
        if k == level:
            others[layer] = False
        assert np.array_equal(t.raw[k][others], before[k][others])


@pytest.mark.parametrize("fmt, target, layer", [("depth_component32f", "2d_array", 2), ("depth_component24", "2d", 0),
                                                ("depth_component16", "cube", 4)])
def test_a_depth_texture_image_is_a_shadow_map_the_next_draw_samples(fmt, target, layer, rng):
    t = texture(rng, target, fmt, levels=1)
    image = TextureImage(t, 0, layer)
    w, h = image.size
    first = [DrawCall(Program(VS, FS), triangles(rng, z=1.2), state=RenderState(cull="none", depth_test="lequal"))]
    passes = [TexturePass(image, first, clear_depth=0.8)]
    ref, read = reference_render_to_texture(passes, (w, h), [], (0, 0, 0, 0))
    fb = Framebuffer(w, h, depth=image)
    fb.clear(color=None, depth=0.8)
    for call in first:
        call.run(fb)
    assert np.array_equal(t.raw[0], read[id(t)][0]), np.count_nonzero(t.raw[0] != read[id(t)][0])
    assert len(np.unique(t.raw[0][layer])) > 10


@pytest.mark.usefixtures("pipeline_engine")
def test_a_shadow_sampler_reads_the_depth_image_a_draw_wrote(rng):
    """The use: a depth image rendered, then compared by a sampler2DShadow in the next draw."""
    t = Texture(np.ones((16, 20), np.float32), "2d", "depth_component32f", min_filter="nearest", mag_filter="nearest",
                compare_mode="compare_ref_to_texture")
    first = [DrawCall(Program(VS, FS), triangles(rng, z=1.0), state=RenderState(cull="none"))]
    reader = Program("in vec4 pos;\nvoid main() { gl_Position = pos; }",
                     "uniform sampler2DShadow t;\nout vec4 c;\n"
                     "void main() { c = vec4(texture(t, vec3(gl_FragCoord.xy / vec2(20.0, 16.0), 0.5))); }")
    second = [DrawCall(reader, {"pos": QUAD["pos"]}, {"t": t}, state=RenderState(cull="none"))]
    ref, _ = reference_render_to_texture([TexturePass(TextureImage(t), first, clear_depth=1.0)], (20, 16), second)
    fb = Framebuffer(20, 16, depth=TextureImage(t))
    fb.clear(color=None, depth=1.0)
    first[0].run(fb)
    out = Framebuffer(20, 16)
    out.clear((0, 0, 0, 1))
    second[0].run(out)
    assert np.array_equal(out.color, ref.color)
    assert len(np.unique(out.color[..., 0])) == 2


def test_bad_texture_images_are_refused_by_name(rng):
    t = texture(rng, "2d_array", "rgba8")
    with pytest.raises(InputError, match=r"TextureImage layer 4: level 0 of this 2d_array texture has 4 layers"):
        TextureImage(t, 0, 4)
    with pytest.raises(InputError, match=r"TextureImage level 4 is not one of the texture.s 4 level"):
        TextureImage(t, 4)
    with pytest.raises(InputTypeError, match=r"TextureImage takes a Texture"):
        TextureImage(np.zeros((4, 4, 4), np.uint8))
    with pytest.raises(InputError, match=r"a 1d texture cannot be attached here"):
        TextureImage(Texture(np.zeros((4, 4), np.uint8), "1d"))
    with pytest.raises(InputError, match=r"a rgb8 texture cannot be a framebuffer attachment here"):
        TextureImage(Texture(np.zeros((4, 4, 3), np.uint8)))
    with pytest.raises(InputError, match=r"framebuffer color\[0\] is a 6x5 texture image; a 12x10 framebuffer"):
        Framebuffer(12, 10, color=TextureImage(t, 1))
    with pytest.raises(InputError, match=r"framebuffer depth takes a depth texture's image"):
        Framebuffer(12, 10, depth=TextureImage(t))
    with pytest.raises(InputError, match=r"framebuffer color must be a format or a tuple"):
        Framebuffer(4, 4, color=TextureImage(texture(rng, "2d", "depth_component32f", size=(4, 4), levels=1)))


def test_sub_image_takes_a_whole_layer_of_the_stored_type(rng):
    t = texture(rng, "2d_array", "rgba8")
    with pytest.raises(InputError, match=r"sub_image: level 1 of this rgba8 texture takes \(5, 6, 4\) uint8 texels"):
        t.sub_image(1, 0, np.zeros((5, 6, 4), np.float32))
    with pytest.raises(InputError, match=r"sub_image: level 0 layer 9 is not an image of this texture"):
        t.sub_image(0, 9, np.zeros((10, 12, 4), np.uint8))
    before = tables(t)                                    # the sampler's table of the texels, made once ...
    t.sub_image(1, 2, np.full((5, 6, 4), 255, np.uint8))
    assert t.texels[1][2].min() == 1.0 and t.texels[1][1].min() < 1.0
    assert tables(t) is not before and tables(t).texels.max() == 1.0   # ... and again after a write


def test_texture_image_is_public():
    assert pl.TextureImage is TextureImage


def test_a_blit_into_texture_images_stores_them_into_the_textures(rng):
    """GL shares the storage: what a blit writes (depth, or a resolve's colour) is what the texture then holds."""
    shadow = Texture(np.ones((10, 12, 1), np.float32), format="depth_component32f")
    src = Framebuffer(12, 10)
    src.clear(depth=0.25)
    pl.blit(src, Framebuffer(12, 10, depth=TextureImage(shadow)), mask=("depth",))
    assert np.all(shadow.raw[0] == np.float32(0.25))
    target = Texture(np.zeros((10, 12, 4), np.uint8))
    many = Framebuffer(12, 10, samples=4)
    many.clear((1.0, 0.0, 0.5, 1.0))
    pl.blit(many, Framebuffer(12, 10, color=TextureImage(target)))
    assert np.all(target.raw[0] == [255, 0, 128, 255])

"""The framebuffer's own rules, each against llvmpipe or GL's rule computed by hand: a framebuffer with another
origin is a window of the larger frame, a scissored clear keeps to its box, the resolve of colour attachments of
one or two components, and the errors of blits and texture images, which name what is wrong."""

import numpy as np
import pytest

import pipeline as pl
from pipeline.errors import InputError, InputTypeError
from pipeline.gl.draw import DrawCall
from pipeline.gl.framebuffer import Framebuffer, TextureImage
from pipeline.gl.program import Program
from pipeline.gl.state import RenderState
from pipeline.reference.draw import reference_frame
from pipeline.textures.texture import Texture

VS = "in vec4 pos;\nin vec4 col;\nout vec4 v_col;\nvoid main() { gl_Position = pos; v_col = col; }"
FS = "in vec4 v_col;\nout vec4 c;\nvoid main() { c = v_col; }"


@pytest.mark.usefixtures("pipeline_engine")
def test_a_framebuffer_with_another_origin_is_that_window_of_llvmpipes_frame(rng):
    """Origin (11, 4), not the same in x and y: the window of the 24 x 16 frame llvmpipe draws, colour and depth."""
    n = 10
    pos = np.concatenate([rng.uniform(-1.2, 1.2, (3 * n, 2)), rng.uniform(-0.9, 0.9, (3 * n, 1)),
                          np.ones((3 * n, 1))], axis=1).astype(np.float32)
    calls = [DrawCall(Program(VS, FS), {"pos": pos, "col": rng.uniform(0, 1, (3 * n, 4)).astype(np.float32)},
                      state=RenderState(cull="none", viewport=(0, 0, 24, 16)))]
    ref = reference_frame((24, 16), calls, (0.0, 0.0, 0.0, 1.0), 1.0)
    tile = Framebuffer(9, 6, origin=(11, 4))
    tile.clear((0.0, 0.0, 0.0, 1.0), 1.0)
    for call in calls:
        call.run(tile)
    window = (slice(4, 10), slice(11, 20))
    assert len(np.unique(ref.color[window].reshape(-1, 4), axis=0)) > 3        # several triangles in the window
    assert np.array_equal(tile.color, ref.color[window])
    assert np.array_equal(tile.depth, ref.depth[window])
    assert repr(tile) == "Framebuffer(9, 6, origin=(11, 4))"


@pytest.mark.parametrize("box", [(1, 1, 3, 2), (-2, -1, 4, 3), (5, 3, 10, 10), (2, 0, 0, 5)])
def test_a_scissored_clear_keeps_to_its_box(box):
    """GL's rule: glClear with the scissor test writes pixel (x, y) where bx <= x < bx + w and by <= y < by + h."""
    fb = Framebuffer(7, 5, depth="depth24_stencil8")
    fb.clear((1.0, 0.0, 0.0, 1.0), 0.5, stencil=3)
    fb.clear((0.0, 1.0, 0.0, 1.0), 0.25, stencil=9, scissor=box)
    y, x = np.mgrid[0:5, 0:7]
    bx, by, w, h = box
    inside = (bx <= x) & (x < bx + w) & (by <= y) & (y < by + h)
    assert np.all(fb.color[inside] == [0, 255, 0, 255]) and np.all(fb.color[~inside] == [255, 0, 0, 255])
    assert np.all(fb.stencil[inside] == 9) and np.all(fb.stencil[~inside] == 3)
    assert np.all(fb.depth[inside] == np.float32(round(0.25 * (2**24 - 1)) / (2**24 - 1)))
    assert np.all(fb.depth[~inside] == np.float32(round(0.5 * (2**24 - 1)) / (2**24 - 1)))


@pytest.mark.parametrize("fmt", ["r8", "rg8", "r32f", "rg32f"])
def test_the_resolve_of_one_and_two_component_attachments_averages_the_samples(fmt):
    """Samples whose averages are exact (GL: the resolve averages a pixel's samples): 10, 20, 30, 40 -> 25 in
    red, 0, 0, 4, 4 -> 2 in green (8-bit: k / 255 averaged and rounded back to k)."""
    src, dst = Framebuffer(3, 2, color=fmt, samples=4), Framebuffer(3, 2, color=fmt)
    red, green = np.array([10, 20, 30, 40]), np.array([0, 0, 4, 4])
    scale = 1.0 if fmt.endswith("8") else 1 / 64
    samples = np.stack([red, green], -1)[:, :src.color.shape[-1]] * scale
    src.color[...] = samples.astype(src.color.dtype)
    pl.blit(src, dst)
    expected = np.array([25, 2])[:dst.color.shape[-1]] * scale
    assert dst.color.shape == (2, 3, len(expected))
    assert np.all(dst.color == expected.astype(dst.color.dtype))


def test_blit_errors_name_what_is_wrong():
    fb = Framebuffer(4, 4, depth="depth24_stencil8")
    with pytest.raises(InputError, match=r"^blit src must be a Framebuffer, got ndarray$"):
        pl.blit(np.zeros((4, 4, 4), np.uint8), fb)
    with pytest.raises(InputError, match=r"^blit filter must be one of nearest, linear, got 'cubic'$"):
        pl.blit(fb, Framebuffer(4, 4), filter="cubic")
    with pytest.raises(InputError, match=r"^blit dst_rect must be \(x0, y0, x1, y1\), four whole numbers, "
                                         r"got \(0, 0, 4\.5, 4\)"):
        pl.blit(fb, Framebuffer(4, 4), dst_rect=(0, 0, 4.5, 4))
    with pytest.raises(InputError, match=r"same depth formats, got depth24_stencil8 and depth32f"):
        pl.blit(fb, Framebuffer(4, 4), mask="depth")


def test_texture_image_errors_name_the_level_and_the_faces():
    cube = Texture(np.zeros((6, 4, 4, 4), np.uint8), "cube")
    with pytest.raises(InputTypeError, match=r"^TextureImage level"):
        TextureImage(cube, 0.5)
    with pytest.raises(InputError, match=r"TextureImage layer 6: level 0 of this cube texture has 6 faces \(0 to 5\)"):
        TextureImage(cube, 0, 6)
    volume = Texture(np.zeros((1, 4, 4, 4), np.uint8), "3d")
    with pytest.raises(InputError, match=r"level 0 of this 3d texture has 1 slice \(0 to 0\)$"):
        TextureImage(volume, 0, 1)

"""Image files through OpenImageIO: what is written reads back the same, top row first, and never half-written."""

import numpy as np
import OpenImageIO as oiio
import pytest

from pipeline.gl.framebuffer import Framebuffer
from pipeline.images.files import ImageWriteError, read_image, write_frames, write_image


def _fb(rng):
    fb = Framebuffer(7, 5)
    fb.color[...] = rng.integers(0, 256, fb.color.shape, dtype=np.uint8)
    fb.depth[...] = rng.random(fb.depth.shape, dtype=np.float32)
    return fb


def test_framebuffer_save_writes_top_row_first_and_depth_as_float(tmp_path, rng):
    """The PNG holds GL's bytes as they are (straight alpha), so random alpha must survive too."""
    fb = _fb(rng)
    fb.save(tmp_path / "c.png")
    fb.save(tmp_path / "d.exr", depth=True)
    color = read_image(tmp_path / "c.png")
    depth = oiio.ImageBuf(str(tmp_path / "d.exr")).get_pixels(oiio.FLOAT)
    np.testing.assert_array_equal(color, fb.color[::-1])        # GL's row 0 is the bottom row
    np.testing.assert_array_equal(depth[..., 0], fb.depth[::-1])


def test_repr_png_is_a_png_of_the_image(tmp_path, rng):
    fb = _fb(rng)
    data = fb._repr_png_()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    (tmp_path / "x.png").write_bytes(data)
    np.testing.assert_array_equal(read_image(tmp_path / "x.png"), fb.image())


def test_failed_write_leaves_nothing_behind(tmp_path, rng, monkeypatch):
    target = tmp_path / "out.png"
    target.write_bytes(b"the old file")

    def broken(out_self, *args):
        raise RuntimeError("disk full")

    monkeypatch.setattr(oiio.ImageOutput, "write_image", broken)
    with pytest.raises(RuntimeError):
        write_image(target, _fb(rng).image())
    assert target.read_bytes() == b"the old file"                 # untouched
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.png"]


def test_several_frames_need_an_animated_format(tmp_path, rng):
    frames = [_fb(rng).image() for _ in range(3)]
    with pytest.raises(ImageWriteError, match="use .gif"):
        write_frames(tmp_path / "a.png", frames)
    write_frames(tmp_path / "a.gif", frames, fps=10)
    inp = oiio.ImageInput.open(str(tmp_path / "a.gif"))
    assert inp.seek_subimage(2, 0) and not inp.seek_subimage(3, 0)
    inp.close()


@pytest.mark.parametrize("fps", [10, 12.5, 25])
def test_an_animations_rate_is_kept_to_the_gif_files_hundredths_of_a_second(tmp_path, fps):
    """GIF89a stores each frame's delay in hundredths of a second: the file reads back at 100 / round(100 / fps)."""
    frames = [np.full((4, 4, 3), 60 * i, np.uint8) for i in range(3)]
    write_frames(tmp_path / "a.gif", frames, fps=fps)
    inp = oiio.ImageInput.open(str(tmp_path / "a.gif"))
    try:
        assert inp.spec().getattribute("FramesPerSecond") == (100, round(100 / fps))
        for i in range(3):
            assert inp.seek_subimage(i, 0) and (inp.read_image("uint8")[..., :3] == 60 * i).all()
    finally:
        inp.close()


def test_the_temporary_file_is_beside_the_target_not_in_the_temporary_folder(tmp_path, monkeypatch):
    """The rename into place must stay on one file system: the temporary file goes beside the target, so a
    temporary folder that does not exist changes nothing."""
    import tempfile

    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path / "no such folder"))
    picture = np.full((3, 5, 4), 7, np.uint8)
    write_image(tmp_path / "a.png", picture)
    assert np.array_equal(read_image(tmp_path / "a.png"), picture)


@pytest.mark.parametrize("umask", [0o022, 0o077, 0o002])
def test_written_images_get_the_mode_any_new_file_gets(tmp_path, umask):
    """Under each umask, an image, an animation and a difference image get the mode open() gives a new file
    (mkstemp's 0600 stays with the temporary file), and nothing else is left in the folder."""
    import os
    import stat

    from pipeline.images.compare import compare_images, difference_image, write_difference_image

    picture = np.zeros((6, 9, 4), np.uint8)
    old = os.umask(umask)
    try:
        (tmp_path / "plain").write_bytes(b"")
        write_image(tmp_path / "a.png", picture)
        write_frames(tmp_path / "b.gif", [picture, picture + 40])
        result = compare_images(picture, picture + 1)
        write_difference_image(tmp_path / "d.png", result, difference_image(result))
    finally:
        os.umask(old)
    mode = stat.S_IMODE((tmp_path / "plain").stat().st_mode)
    assert mode == 0o666 & ~umask
    for name in ("a.png", "b.gif", "d.png"):
        assert stat.S_IMODE((tmp_path / name).stat().st_mode) == mode, name
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.png", "b.gif", "d.png", "plain"]


@pytest.mark.parametrize("stored", ["half", "uint32", "float"])
def test_other_formats_read_as_float32_and_a_mipmapped_file_counts_its_levels(tmp_path, stored):
    """Half floats (EXR) and 32-bit integers (TIFF) read as float32, with OpenImageIO's own float values; a
    16 x 8 texture made by make_texture has log2(16) + 1 MIP levels, and one subimage."""
    from pipeline.images.files import read_image_file

    rng = np.random.default_rng(3)
    values = rng.random((8, 16, 3)).astype(np.float32)
    suffix = {"half": ".exr", "uint32": ".tif", "float": ".exr"}[stored]
    buf = oiio.ImageBuf(values)
    buf.set_write_format({"half": oiio.HALF, "uint32": oiio.UINT32, "float": oiio.FLOAT}[stored])
    assert buf.write(str(tmp_path / f"a{suffix}"))
    read = read_image_file(tmp_path / f"a{suffix}")
    assert read.pixels.dtype == np.float32 and read.miplevels == 1
    np.testing.assert_array_equal(read.pixels, oiio.ImageBuf(str(tmp_path / f"a{suffix}")).get_pixels(oiio.FLOAT))
    assert oiio.ImageBufAlgo.make_texture(oiio.MakeTxTexture, oiio.ImageBuf(values), str(tmp_path / "t.tx"),
                                          oiio.ImageSpec())
    mipmapped = read_image_file(tmp_path / "t.tx")
    assert (mipmapped.miplevels, mipmapped.subimages) == (int(np.log2(16)) + 1, 1)

"""Image bombs: a file of a few hundred bytes whose header declares a huge image is refused from its header,
with a named error, before a pixel is decoded (as a texture, in `pipeline compare`, by read_image); a texture
larger than GL allows is refused from the header too. The files are made small on purpose: a tiny image whose
header is patched to declare another size."""

from __future__ import annotations

import re
import resource
import struct
import subprocess
import sys
import zlib
from pathlib import Path

import numpy as np
import OpenImageIO as oiio
import pytest

import pipeline as pl
from pipeline.errors import InputError, SceneError
from pipeline.images.files import (
    MAX_IMAGE_VALUES,
    ImageFileError,
    ImageHeader,
    check_decodable,
    read_header,
    read_image,
    read_image_file,
    write_image,
)
from pipeline.scene import load_scene

REFUSED = f"more than the {MAX_IMAGE_VALUES:,} (2^28) an image may decode to; not decoded"


def png_declaring(path: Path, width: int, height: int) -> Path:
    """A 1 x 1 RGBA PNG whose IHDR chunk says ``width`` x ``height`` (its CRC recomputed): 188 bytes."""
    write_image(path, np.zeros((1, 1, 4), np.uint8))
    data = bytearray(path.read_bytes())
    assert data[12:16] == b"IHDR"
    data[16:24] = struct.pack(">II", width, height)
    data[29:33] = struct.pack(">I", zlib.crc32(bytes(data[12:29])))
    path.write_bytes(data)
    return path


def tiff_declaring(path: Path, width: int, height: int) -> Path:
    """A 1 x 1 RGBA TIFF whose ImageWidth and ImageLength tags say ``width`` x ``height``."""
    write_image(path, np.zeros((1, 1, 4), np.uint8))
    data = bytearray(path.read_bytes())
    assert data[:4] == b"II*\0"
    ifd = struct.unpack_from("<I", data, 4)[0]
    for entry in range(struct.unpack_from("<H", data, ifd)[0]):
        at = ifd + 2 + 12 * entry
        tag = struct.unpack_from("<H", data, at)[0]
        if tag in (256, 257):
            struct.pack_into("<HHII", data, at, tag, 4, 1, width if tag == 256 else height)   # one LONG
    path.write_bytes(data)
    return path


def exr_declaring(path: Path, width: int, height: int) -> Path:
    """A 1 x 1 RGBA half-float OpenEXR whose data and display windows say ``width`` x ``height``."""
    out = oiio.ImageOutput.create(str(path))
    out.open(str(path), oiio.ImageSpec(1, 1, 4, "half"))
    out.write_image(np.zeros((1, 1, 4), np.float16))
    out.close()
    data = bytearray(path.read_bytes())
    for window in (b"dataWindow\0box2i\0", b"displayWindow\0box2i\0"):
        struct.pack_into("<iiii", data, data.index(window) + len(window) + 4, 0, 0, width - 1, height - 1)
    path.write_bytes(data)
    return path


# Each declares more than 2^28 values, and each is small enough that OpenImageIO opens it (it refuses a header
# that claims over about 1 GB from a tiny file): it would allocate the image, then fail to fill it.
BOMBS = {"png": (png_declaring, 16000, 16000), "tif": (tiff_declaring, 16000, 16000),
         "exr": (exr_declaring, 9000, 9000)}


@pytest.mark.parametrize("kind", BOMBS)
@pytest.mark.parametrize("reader", [read_image, read_image_file], ids=["read_image", "read_image_file"])
def test_an_image_bomb_is_refused_from_its_header(tmp_path, kind, reader):
    make, width, height = BOMBS[kind]
    path = make(tmp_path / f"bomb.{kind}", width, height)
    assert path.stat().st_size < 1000
    assert read_header(path) == ImageHeader(width, height, 4)
    with pytest.raises(ImageFileError) as caught:
        reader(path)
    assert str(caught.value) == (f"{path}: {width} x {height} pixels of 4 channels are {width * height * 4:,} "
                                 f"values, {REFUSED}")


def _with_at_most_1_gib() -> None:
    resource.setrlimit(resource.RLIMIT_AS, (2**30, 2**30))


def test_pipeline_compare_refuses_a_bomb_without_allocating_it(tmp_path):
    """In a process of 1 GiB of address space: decoding the 16000 x 16000 RGBA image would take 1 GB and fail
    with std::bad_alloc."""
    bomb = png_declaring(tmp_path / "bomb.png", 16000, 16000)
    small = png_declaring(tmp_path / "small.png", 1, 1)
    proc = subprocess.run([sys.executable, "-m", "pipeline", "compare", str(bomb), str(small)],
                          capture_output=True, text=True, preexec_fn=_with_at_most_1_gib, timeout=120)
    assert proc.returncode == 4, proc.stderr                   # idiff's "file error"
    assert proc.stderr.strip().splitlines() == [f"pipeline compare: {bomb}: 16000 x 16000 pixels of 4 channels are "
                                                f"1,024,000,000 values, {REFUSED}"]


def test_a_texture_larger_than_gl_allows_is_refused_from_its_header(tmp_path):
    wide = png_declaring(tmp_path / "wide.png", 16385, 16)
    with pytest.raises(InputError, match=r"^\S*wide.png: width 16385 is more than GL_MAX_TEXTURE_SIZE \(16384\)$"):
        pl.Texture.from_file(wide)
    with pytest.raises(ImageFileError, match=re.escape(REFUSED)):    # within GL's limits, past the budget
        pl.Texture.from_file(png_declaring(tmp_path / "bomb.png", 16000, 16000))


def test_a_scene_names_its_texture_bomb_by_key(tmp_path):
    png_declaring(tmp_path / "bomb.png", 16000, 16000)
    scene = tmp_path / "scene.toml"
    scene.write_text('[camera]\neye = [0, 0, 5]\ntarget = [0, 0, 0]\n[[objects]]\nmesh = "cube"\n'
                     'fragment_shader = "textured.frag"\nuniforms = { tex = "bomb.png" }\n')
    with pytest.raises(SceneError) as caught:
        load_scene(scene)
    assert caught.value.key == "objects[0].uniforms.tex"
    assert str(caught.value).endswith(REFUSED) and "\n" not in str(caught.value)


def test_volumes_deep_images_and_headers_openimageio_refuses_are_named(tmp_path):
    """A volume or deep image would not fit the (H, W, C) array a reader returns; a header claiming gigabytes
    from a tiny file OpenImageIO itself refuses to open."""
    volume = oiio.ImageSpec(2, 2, 1, "uint8")
    volume.depth = 3
    with pytest.raises(ImageFileError, match=r"^v.tif: a volume of 2 x 2 x 3 pixels; only 2D images are read$"):
        check_decodable(volume, Path("v.tif"))
    deep = oiio.ImageSpec(2, 2, 1, "float")
    deep.deep = True
    with pytest.raises(ImageFileError, match=r"^d.exr: deep image data \(several samples a pixel\) is not read$"):
        check_decodable(deep, Path("d.exr"))
    huge = png_declaring(tmp_path / "huge.png", 40000, 40000)
    with pytest.raises(ImageFileError, match=r"huge.png: cannot read image: png header claims .* malicious header$"):
        read_image_file(huge)


def test_the_limits_boundaries_a_volume_of_two_slices_and_exactly_max_image_values(monkeypatch):
    """Depth 2 is a volume already; a plain image of exactly MAX_IMAGE_VALUES values decodes, one more does not
    (the limit made small here so the images are too)."""
    import pipeline.images.files as files

    volume = oiio.ImageSpec(4, 3, 2, "uint8")
    volume.depth = 2
    with pytest.raises(ImageFileError, match=r"a volume of 4 x 3 x 2 pixels"):
        check_decodable(volume, Path("v.tif"))
    monkeypatch.setattr(files, "MAX_IMAGE_VALUES", 4 * 3 * 2)
    files.check_decodable(oiio.ImageSpec(4, 3, 2, "uint8"), Path("at.png"))
    with pytest.raises(ImageFileError, match=r"4 x 3 pixels of 3 channels are 36 values, more than the 24"):
        files.check_decodable(oiio.ImageSpec(4, 3, 3, "uint8"), Path("over.png"))

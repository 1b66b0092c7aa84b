"""Image comparison as idiff does it, against ImageBufAlgo.compare's own numbers and numbers worked out here."""

import math

import numpy as np
import OpenImageIO as oiio
import pytest
from image_checks import image_buf

from pipeline.cli import main
from pipeline.images.compare import (
    DIFFERENT_SIZE,
    FAILURE,
    FILE_ERROR,
    OK,
    WARNING,
    Thresholds,
    compare_images,
    diff_image,
)
from pipeline.images.files import read_image, write_image


@pytest.fixture
def picture(rng):
    return rng.integers(0, 256, (60, 80, 4), dtype=np.uint8)


def oiio_numbers(a, b, fail=1e-6, warn=1e-6):
    """ImageBufAlgo.compare on the two images as OpenImageIO itself holds them (floats in [0, 1])."""
    return oiio.ImageBufAlgo.compare(image_buf(a.astype(np.float32) / 255), image_buf(b.astype(np.float32) / 255),
                                     fail, warn)


def test_identical_images_pass_with_zero_error(picture):
    r = compare_images(picture, picture.copy())
    assert r.status == OK and r.max_error == 0 and r.failing == 0 and r.mean_error == 0
    assert math.isinf(r.psnr) or r.psnr == oiio_numbers(picture, picture).PSNR


def test_one_pixel_off_by_one_step(picture):
    other = picture.copy()
    other[7, 11, 1] ^= 1                        # one channel of one pixel, one step
    r = compare_images(other, picture)
    cr = oiio_numbers(other, picture)
    assert (r.mean_error, r.rms_error, r.psnr, r.max_error) == pytest.approx((cr.meanerror, cr.rms_error, cr.PSNR, cr.maxerror), rel=1e-6)
    assert r.max_error == pytest.approx(1 / 255, rel=1e-6)
    assert r.max_at == (11, 7, 1) and r.failing == 1
    assert r.mean_error == pytest.approx(1 / 255 / picture.size, rel=1e-5)     # worked out by hand
    assert r.status == FAILURE
    assert compare_images(other, picture, Thresholds(fail=1.5 / 255, warn=0.5 / 255)).status == WARNING
    assert compare_images(other, picture, Thresholds(fail=1.5 / 255, warn=1.5 / 255)).status == OK
    assert compare_images(other, picture, Thresholds(allowfailures=1)).status in (OK, WARNING)


def test_one_percent_of_pixels_off_by_a_half(rng):
    a = np.zeros((100, 100, 3), np.float32)
    b = a.copy()
    rows, cols = np.unravel_index(rng.choice(10_000, 100, replace=False), (100, 100))
    b[rows, cols] = 0.5
    r = compare_images(b, a, Thresholds(fail=0.1))
    cr = oiio.ImageBufAlgo.compare(image_buf(b), image_buf(a), 0.1, 1e-6)
    assert (r.mean_error, r.rms_error, r.psnr, r.max_error) == \
           pytest.approx((cr.meanerror, cr.rms_error, cr.PSNR, cr.maxerror), rel=1e-6)
    assert r.failing == cr.nfail
    assert r.failing == 100 and r.mean_error == pytest.approx(0.5 * 0.01) and r.rms_error == pytest.approx(0.05)
    assert r.psnr == pytest.approx(20 * math.log10(1 / 0.05), rel=1e-6)
    assert r.status == FAILURE
    assert compare_images(b, a, Thresholds(fail=0.1, failpercent=1.0)).status != FAILURE    # exactly 1% allowed
    assert compare_images(b, a, Thresholds(fail=0.1, failpercent=0.99)).status == FAILURE
    assert compare_images(b, a, Thresholds(fail=0.6, warn=0.6, hardfail=0.4)).status == FAILURE


def test_size_mismatch_is_its_own_verdict(picture):
    r = compare_images(picture, picture[:30])
    assert r.status == DIFFERENT_SIZE and "80 x 60 against 80 x 30" in r.reason


def test_rgb_against_rgba_compares_as_opaque(picture):
    rgba = picture.copy()
    rgba[..., 3] = 255
    assert compare_images(rgba[..., :3], rgba).status == OK
    rgba[0, 0, 3] = 0                           # a transparent pixel does differ from an RGB one
    r = compare_images(rgba[..., :3], rgba)
    assert r.status == FAILURE and r.max_at == (0, 0, 3) and r.max_error == 1.0
    assert compare_images(picture[..., :1], picture[..., :3]).status == DIFFERENT_SIZE


@pytest.mark.parametrize("suffix", [".png", ".tif", ".exr"])
def test_16_bit_float_and_8_bit_files_of_one_picture_match(picture, tmp_path, suffix):
    picture[..., 3] = 255     # opaque: OpenImageIO's own writer below would unpremultiply other alphas
    write_image(tmp_path / "a8.png", picture)
    wide = picture.astype(np.float32) / 255 if suffix == ".exr" else picture.astype(np.uint16) * 257
    buf = image_buf(wide.astype(np.float32) if suffix == ".exr" else wide.astype(np.float32) / 65535)
    assert buf.write(str(tmp_path / f"b{suffix}"), "float" if suffix == ".exr" else "uint16")
    r = compare_images(tmp_path / f"b{suffix}", tmp_path / "a8.png", Thresholds(fail=1e-4, warn=1e-4))
    assert r.status == OK, r.report()


def test_jpeg_is_read_and_compared_within_its_loss(tmp_path):
    smooth = np.repeat(np.linspace(0, 255, 64, dtype=np.uint8)[None, :, None], 48, axis=0).repeat(3, axis=2)
    write_image(tmp_path / "a.png", smooth)
    write_image(tmp_path / "a.jpg", smooth)
    assert compare_images(tmp_path / "a.jpg", tmp_path / "a.png", Thresholds(fail=0.05, warn=0.05)).status == OK


def test_flip_metric_sees_nothing_in_identical_images_and_something_in_a_changed_one(picture):
    assert compare_images(picture, picture, metric="flip").status == OK
    other = picture.copy()
    other[20:30, 20:30] = 255 - other[20:30, 20:30]
    r = compare_images(other, picture, Thresholds(fail=0.1, warn=0.1), metric="flip")
    assert r.status == FAILURE and 0 < r.flip_mean < 1 and 20 <= r.max_at[0] < 30


def test_diff_image_marks_every_differing_pixel_over_the_dimmed_expected(picture):
    other = picture.copy()
    other[5, 6, 0] ^= 1
    other[40, 50] = 0
    d = diff_image(compare_images(other, picture))
    assert d.shape == (60, 80, 3) and d.dtype == np.uint8
    hot = d[..., 0] > 200                      # red or brighter: the heat map
    assert hot[5, 6] and hot[40, 50] and hot.sum() == 2
    assert d[..., 0][~hot].max() <= 64         # the rest is the expected image at a quarter brightness


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out = capsys.readouterr()
    return code, out.out + out.err


def test_compare_command_exit_codes(picture, tmp_path, capsys):
    write_image(tmp_path / "a.png", picture)
    near = picture.copy()
    near[1, 2, 0] ^= 1
    write_image(tmp_path / "near.png", near)
    write_image(tmp_path / "small.png", picture[:10])
    assert run(capsys, "compare", tmp_path / "a.png", tmp_path / "a.png")[0] == OK
    code, out = run(capsys, "compare", tmp_path / "near.png", tmp_path / "a.png", "--diff", tmp_path / "d.png")
    assert code == FAILURE and "Max error  = 0.00392157 @ (2, 1, R)" in out and out.rstrip().splitlines()[-2].startswith("FAILURE")
    assert read_image(tmp_path / "d.png").shape == (60, 80, 3)
    assert run(capsys, "compare", tmp_path / "near.png", tmp_path / "a.png", "--fail", "0.01")[0] == WARNING
    assert run(capsys, "compare", tmp_path / "near.png", tmp_path / "a.png", "--fail", "0.01", "--warn", "0.01")[0] == OK
    assert run(capsys, "compare", tmp_path / "near.png", tmp_path / "a.png", "--warnpercent", "1",
               "--failpercent", "1")[0] == OK
    code, out = run(capsys, "compare", tmp_path / "small.png", tmp_path / "a.png")
    assert code == DIFFERENT_SIZE and "sizes differ" in out
    code, out = run(capsys, "compare", tmp_path / "missing.png", tmp_path / "a.png")
    assert code == FILE_ERROR and out.strip() == f"pipeline compare: {tmp_path / 'missing.png'}: no such image file"
    (tmp_path / "junk.png").write_bytes(b"not a png")
    code, out = run(capsys, "compare", tmp_path / "junk.png", tmp_path / "a.png")
    assert code == FILE_ERROR and "Traceback" not in out


@pytest.mark.parametrize("dtype", [np.uint8, np.uint16, np.float32])
def test_numbers_are_imagebufalgo_compares_on_random_pairs(dtype, rng):
    top = 1.0 if dtype == np.float32 else np.iinfo(dtype).max
    for _ in range(4):
        h, w, c = rng.integers(1, 70), rng.integers(1, 90), rng.choice([1, 3, 4])
        a = (rng.random((h, w, c)) * top).astype(dtype)
        b = a.copy()
        noisy = rng.random((h, w)) < 0.2
        step = (rng.integers(1, 4, (h, w, c)) * (1e-3 if dtype == np.float32 else 1)).astype(dtype)
        b[noisy] = np.clip(a[noisy].astype(np.float64) + step[noisy], 0, top).astype(dtype)
        y, x = rng.integers(0, h), rng.integers(0, w)
        b[y, x, c - 1] = 0 if a[y, x, c - 1] > top / 2 else top     # one clearly largest difference
        fail, warn = 2.5e-3 if dtype == np.float32 else 2.5 / top, 1.5e-3 if dtype == np.float32 else 1.5 / top
        r = compare_images(b, a, Thresholds(fail=fail, warn=warn))
        cr = oiio.ImageBufAlgo.compare(image_buf(b.astype(np.float32) / np.float32(top)),
                                       image_buf(a.astype(np.float32) / np.float32(top)), fail, warn)
        assert (r.mean_error, r.rms_error, r.psnr, r.max_error) == \
               pytest.approx((cr.meanerror, cr.rms_error, cr.PSNR, cr.maxerror), rel=1e-5)
        assert r.max_at == (cr.maxx, cr.maxy, cr.maxc) == (x, y, c - 1)
        assert (r.failing, r.warning) == (cr.nfail, cr.nwarn)

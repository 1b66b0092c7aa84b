"""Image comparison as idiff does it, against ImageBufAlgo.compare's own numbers and numbers worked out here."""

import math
import re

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
    difference_image,
)
from pipeline.images.files import read_image, read_image_file, write_image


@pytest.fixture
def picture(rng):
    return rng.integers(0, 256, (60, 80, 4), dtype=np.uint8)


def oiio_numbers(a, b, fail=1e-6, warn=1e-6, failrelative=0.0, warnrelative=0.0):
    """ImageBufAlgo.compare on the two arrays, each in its own type (OpenImageIO converts integers itself)."""
    return oiio.ImageBufAlgo.compare(oiio.ImageBuf(np.ascontiguousarray(a)), oiio.ImageBuf(np.ascontiguousarray(b)),
                                     fail, warn, failrelative, warnrelative)


def same_numbers(r, cr):
    """Our Comparison holds ImageBufAlgo.compare's numbers: the sums to rounding, the rest exactly."""
    assert (r.mean_error, r.rms_error, r.psnr) == pytest.approx((cr.meanerror, cr.rms_error, cr.PSNR), rel=1e-9,
                                                                 nan_ok=True)
    assert r.max_error == pytest.approx(cr.maxerror, rel=0, abs=0, nan_ok=True)
    assert (r.max_at, r.failing, r.warning) == ((cr.maxx, cr.maxy, cr.maxc), cr.nfail, cr.nwarn)


def test_identical_images_pass_with_zero_error(picture):
    r = compare_images(picture, picture.copy())
    assert r.status == OK and r.max_error == 0 and r.failing == 0 and r.mean_error == 0
    assert math.isinf(r.psnr) or r.psnr == oiio_numbers(picture, picture).PSNR


def test_one_pixel_off_by_one_step(picture):
    other = picture.copy()
    other[7, 11, 1] ^= 1                        # one channel of one pixel, one step
    r = compare_images(other, picture)
    same_numbers(r, oiio_numbers(other, picture))
    assert r.max_error == pytest.approx(1 / 255, rel=1e-6)
    assert r.max_at == (11, 7, 1) and r.failing == 1
    assert r.mean_error == pytest.approx(1 / 255 / picture.size, rel=1e-5)     # worked out by hand
    assert r.status == FAILURE
    # idiff's verdict: at most allowfailures failing pixels pass, warnings or not; warnings need failpercent
    assert compare_images(other, picture, Thresholds(fail=1.5 / 255, warn=0.5 / 255)).status == OK
    assert compare_images(other, picture, Thresholds(failpercent=1, warn=0.5 / 255)).status == WARNING
    assert compare_images(other, picture, Thresholds(failpercent=1, warnpercent=1)).status == OK
    assert compare_images(other, picture, Thresholds(allowfailures=1, hardfail=0)).status == OK


def test_one_percent_of_pixels_off_by_a_half(rng):
    a = np.zeros((100, 100, 3), np.float32)
    b = a.copy()
    rows, cols = np.unravel_index(rng.choice(10_000, 100, replace=False), (100, 100))
    b[rows, cols] = 0.5
    r = compare_images(b, a, Thresholds(fail=0.1))
    same_numbers(r, oiio_numbers(b, a, 0.1))
    assert r.failing == 100 and r.mean_error == pytest.approx(0.5 * 0.01) and r.rms_error == pytest.approx(0.05)
    assert r.psnr == pytest.approx(20 * math.log10(1 / 0.05), rel=1e-6)
    assert r.status == FAILURE
    assert compare_images(b, a, Thresholds(fail=0.1, failpercent=1.0)).status == WARNING    # exactly 1% allowed
    assert compare_images(b, a, Thresholds(fail=0.1, failpercent=0.99)).status == FAILURE
    assert compare_images(b, a, Thresholds(fail=0.1, failpercent=2, hardfail=0.4)).status == FAILURE
    assert compare_images(b, a, Thresholds(fail=0.6, hardfail=0.4)).status == OK    # no pixel fails: idiff passes


def test_size_mismatch_compares_the_union_black_outside(picture):
    r = compare_images(picture, picture[:30, :50])
    same_numbers(r, oiio_numbers(picture, picture[:30, :50]))
    assert r.status == FAILURE and r.failing == 60 * 80 - 30 * 50
    assert "sizes differ: 80 x 60 x 4 against 50 x 30 x 4" in r.report()
    assert compare_images(picture[:30, :50], picture).pixels == 30 * 50      # percentages are of the first image's


def test_missing_channels_are_black_as_in_idiff(picture):
    rgba = picture.copy()
    rgba[..., 3] = 255
    r = compare_images(rgba[..., :3], rgba)              # the RGB image's alpha is 0, not opaque
    same_numbers(r, oiio_numbers(rgba[..., :3], rgba))
    assert r.status == FAILURE and r.max_error == 1.0 and r.max_at == (0, 0, 3) and r.failing == 60 * 80
    grey = compare_images(picture[..., :1], picture[..., :3])
    same_numbers(grey, oiio_numbers(picture[..., :1], picture[..., :3]))
    assert grey.channel_name(2) == "B" and grey.channel_name(0) == "Y"


def test_a_nan_makes_the_largest_error_infinite_and_counts_nowhere(rng):
    a = rng.random((6, 7, 3)).astype(np.float32)
    b = a.copy()
    b[2, 3, 1] = np.nan
    r = compare_images(b, a)
    same_numbers(r, oiio_numbers(b, a))
    assert (r.max_error, r.max_at, r.mean_error, r.failing, r.status) == (math.inf, (3, 2, 1), 0.0, 0, OK)
    assert compare_images(b, b).max_error == 0                    # NaN against NaN is equal
    b[4, 4, 0], b[5, 5, 2] = np.nan, np.inf                       # once inf, the next mismatches are compared
    same_numbers(compare_images(b, a), oiio_numbers(b, a))


def test_nans_and_infinities_anywhere_give_imagebufalgo_compares_numbers(rng):
    """Small images with NaNs, infinities and values whose difference overflows float32 at random places (the
    first value among them, and runs of finite values of random sizes between them, their largest anywhere):
    idiff follows them in scan order; every number, where the largest error is included, is ImageBufAlgo's."""
    specials = np.array([np.nan, np.inf, -np.inf, 3e38, -3e38], np.float32)
    for trial in range(300):
        h, w, c = rng.integers(1, 4), rng.integers(1, 6), rng.choice([1, 3])
        a = rng.random((h, w, c)).astype(np.float32)
        b = (a + rng.normal(0, 0.1, a.shape)).astype(np.float32)
        for image in (a, b):
            where = rng.random(a.shape) < rng.choice([0.1, 0.3])
            where.flat[0] |= trial % 3 == 0
            image[where] = rng.choice(specials, int(where.sum()))
        with np.errstate(over="ignore", invalid="ignore"):
            same_numbers(compare_images(b, a), oiio_numbers(b, a))


def test_relative_thresholds_are_imagebufalgo_compares(rng):
    a = (rng.random((20, 30, 4)) * 4).astype(np.float32)
    b = a * np.float32(1.01) + np.float32(0.001)
    for fail, failrelative, warn, warnrelative in ((1e-6, 0.005, 1e-6, 0.02), (0.02, 0.0, 0.005, 0.1), (-1, -1, 0, 0)):
        r = compare_images(b, a, Thresholds(fail=fail, failrelative=failrelative, warn=warn, warnrelative=warnrelative))
        same_numbers(r, oiio_numbers(b, a, fail, warn, failrelative, warnrelative))


def test_thresholds_are_float32_and_checked():
    t = Thresholds(fail=1 / 255, hardfail=1e40)
    assert t.fail == float(np.float32(1 / 255)) != 1 / 255 and t.hardfail == math.inf
    with pytest.raises(TypeError, match="threshold warn must be a number, got '0.1'"):
        Thresholds(warn="0.1")
    with pytest.raises(TypeError, match="threshold allowfailures must be an integer, got 1.5"):
        Thresholds(allowfailures=1.5)


def test_integer_arrays_other_than_uint8_and_uint16_are_refused(picture):
    with pytest.raises(TypeError, match="must be uint8 or uint16.*got int64; convert it"):
        compare_images(picture.astype(np.int64), picture)
    assert compare_images(picture.astype(np.float64) / 255, picture, Thresholds(fail=1e-6)).status == OK
    assert compare_images(picture.astype(np.uint16) * 257, picture).status == OK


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


def test_exit_codes_are_idiffs():
    assert (OK, WARNING, FAILURE, DIFFERENT_SIZE, FILE_ERROR) == (0, 1, 2, 3, 4)     # idiff.cpp's idiffErrors


@pytest.mark.parametrize("shapes", [((9, 7, 4), (9, 7, 4)), ((9, 7, 3), (6, 8, 4)), ((5, 7, 4), (9, 7, 1))])
def test_difference_image_is_imagebufalgo_sub_and_absdiff(rng, shapes):
    a, b = (rng.random(shape).astype(np.float32) for shape in shapes)
    r = compare_images(a, b)
    ba, bb = oiio.ImageBuf(a), oiio.ImageBuf(b)
    np.testing.assert_array_equal(difference_image(r), oiio.ImageBufAlgo.sub(ba, bb).get_pixels())
    scaled = oiio.ImageBufAlgo.mul(oiio.ImageBufAlgo.absdiff(ba, bb), 3.5).get_pixels()
    np.testing.assert_array_equal(difference_image(r, absolute=True, scale=3.5), scaled)


def test_files_are_read_premultiplied_as_idiff_reads_them_or_as_stored(tmp_path):
    pixel = np.array([[[200, 100, 50, 128]]], np.uint8)
    write_image(tmp_path / "p.png", pixel)
    assert read_image_file(tmp_path / "p.png").pixels.tolist() == pixel.tolist()
    premultiplied = read_image_file(tmp_path / "p.png", associate_alpha=True)
    assert premultiplied.pixels.tolist() == [[[100, 50, 25, 128]]] and premultiplied.channels == ("R", "G", "B", "A")


def test_diff_image_of_images_of_different_sizes_covers_both(picture):
    d = diff_image(compare_images(picture[:40], picture[:, :50]))
    assert d.shape == (60, 80, 3) and (d[50, 20] > 200).any() and (d[10, 70] > 200).any() and not d[50, 70].any()


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out = capsys.readouterr()
    return code, out.out + out.err


def test_compare_command_exit_codes(picture, tmp_path, capsys):
    picture[..., 3] = 255
    write_image(tmp_path / "a.png", picture)
    near = picture.copy()
    near[1, 2, 0] ^= 1
    write_image(tmp_path / "near.png", near)
    write_image(tmp_path / "small.png", picture[:10])
    a = tmp_path / "a.png"
    assert run(capsys, "compare", a, a) == (OK, f'Comparing "{a}" and "{a}"\nPASS\n')
    code, out = run(capsys, "compare", tmp_path / "near.png", tmp_path / "a.png", "--diff", tmp_path / "d.png",
                    "-o", tmp_path / "o.exr")
    assert code == FAILURE and "  Max error  = 0.00392157 @ (2, 1, R)  values are" in out
    assert out.rstrip().splitlines()[-1] == "FAILURE"
    assert read_image(tmp_path / "d.png").shape == (60, 80, 3)
    assert read_image(tmp_path / "o.exr")[1, 2].tolist() == pytest.approx([near[1, 2, 0] / 255 - picture[1, 2, 0] / 255,
                                                                           0, 0, 0], abs=1e-7)
    assert run(capsys, "compare", tmp_path / "near.png", tmp_path / "a.png", "-fail", "0.01")[0] == OK
    assert run(capsys, "compare", tmp_path / "near.png", tmp_path / "a.png", "-failpercent", "1")[0] == WARNING
    assert run(capsys, "compare", tmp_path / "near.png", tmp_path / "a.png", "--warnpercent", "1",
               "--failpercent", "1")[0] == OK
    code, out = run(capsys, "compare", tmp_path / "small.png", tmp_path / "a.png")
    assert code == FAILURE and "4000 pixels (500%) over 1e-06" in out      # of the first image's 800 pixels
    code, out = run(capsys, "compare", tmp_path / "missing.png", tmp_path / "a.png")
    assert code == FILE_ERROR
    assert out.splitlines()[-1] == f"pipeline compare: {tmp_path / 'missing.png'}: no such image file"
    (tmp_path / "junk.png").write_bytes(b"not a png")
    code, out = run(capsys, "compare", tmp_path / "junk.png", tmp_path / "a.png")
    assert code == FILE_ERROR and "Traceback" not in out


@pytest.mark.parametrize(("option", "message"), [
    ("-p", "pipeline compare: -p (Yee's perceptual test) is not offered; --metric flip"),
    ("-a", "pipeline compare: -a (every subimage and MIP level) is not offered"),
])
def test_options_we_do_not_offer_are_refused_clearly(picture, tmp_path, capsys, option, message):
    write_image(tmp_path / "a.png", picture)
    code, out = run(capsys, "compare", option, tmp_path / "a.png", tmp_path / "a.png")
    assert code == 2 and out.startswith(message) and "Traceback" not in out


def test_a_bad_threshold_is_named_with_its_value(picture, tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["compare", "-fail", "abc", "a.png", "b.png"])
    assert exc.value.code == 2 and "argument -fail/--fail: invalid float value: 'abc'" in capsys.readouterr().err
    write_image(tmp_path / "a.png", picture)
    assert run(capsys, "compare", "-fail=-1e-3", tmp_path / "a.png", tmp_path / "a.png")[0] == OK


@pytest.mark.parametrize("option", ["-o", "--diff"])
@pytest.mark.parametrize("where", ["no/d.png", "folder", "a.png/d.png", "d.nosuchformat", "/dev/null"])
def test_an_unwritable_picture_is_a_file_error_after_the_verdict(picture, tmp_path, capsys, option, where):
    """Exit 4, as for an unreadable input: a CI job must not read a lost picture as a pass (0) or as images that
    differ (2); the comparison and its verdict are printed still, and a device is never written over."""
    write_image(tmp_path / "a.png", picture)
    (tmp_path / "folder").mkdir()
    code, out = run(capsys, "compare", option, tmp_path / where, tmp_path / "a.png", tmp_path / "a.png")
    assert code == FILE_ERROR and "Traceback" not in out
    message = [line for line in out.splitlines() if line.startswith("pipeline compare: ")]
    assert len(message) == 1 and str(tmp_path / where) in message[0], out
    assert "PASS" in out.splitlines()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.png", "folder"]


@pytest.mark.parametrize("dtype", [np.uint8, np.uint16, np.float32])
@pytest.mark.parametrize("noise", [0.05, 0.6])      # few values differ (only they are converted) and many
def test_numbers_are_imagebufalgo_compares_on_random_pairs(dtype, noise, rng):
    top = 1.0 if dtype == np.float32 else np.iinfo(dtype).max
    for _ in range(6):
        h, w, c = rng.integers(1, 70), rng.integers(1, 90), rng.choice([1, 3, 4])
        a = (rng.random((h, w, c)) * top).astype(dtype)
        b = a.copy()
        noisy = rng.random((h, w)) < noise
        step = (rng.integers(1, 4, (h, w, c)) * (1e-3 if dtype == np.float32 else 1)).astype(dtype)
        b[noisy] = np.clip(a[noisy].astype(np.float64) + step[noisy], 0, top).astype(dtype)
        if rng.random() < 0.3:
            b = b[:rng.integers(1, h + 1), :rng.integers(1, w + 1), :rng.integers(1, c + 1)]
        fail, warn = 2.5e-3 if dtype == np.float32 else 2.5 / top, 1.5e-3 if dtype == np.float32 else 1.5 / top
        same_numbers(compare_images(b, a, Thresholds(fail=fail, warn=warn)), oiio_numbers(b, a, fail, warn))
        every = Thresholds(fail=-1, failrelative=-1, warn=1 / top, warnrelative=0.01)    # equal values fail too
        same_numbers(compare_images(b, a, every), oiio_numbers(b, a, -1, 1 / top, -1, 0.01))


@pytest.mark.parametrize("dtype", [np.uint8, np.uint16, np.float32])
def test_images_of_many_bands_give_imagebufalgo_compares_numbers_and_location(dtype, rng, monkeypatch):
    """Bands of 3 rows (BAND_VALUES made small), the largest error placed in a later band, twice (the first one,
    in row order, is the one reported), plus noise: every number, the location too, is ImageBufAlgo.compare's."""
    import pipeline.images.compare as compare

    monkeypatch.setattr(compare, "BAND_VALUES", 3 * 13 * 3)
    top = 1.0 if dtype == np.float32 else np.iinfo(dtype).max
    a = (rng.random((17, 13, 3)) * top * 0.5).astype(dtype)
    b = a.copy()
    noisy = rng.random(a.shape) < 0.2
    b[noisy] = (a[noisy] + (0.01 * top if dtype == np.float32 else 1)).astype(dtype)
    for y, x, c in [(10, 4, 2), (14, 1, 0)]:              # bands 3 and 4; (10, 4) comes first
        b[y, x, c] = (a[y, x, c] + top * 0.4).astype(dtype)
    for actual, expected in [(b, a), (a, b)]:
        r = compare_images(actual, expected, Thresholds(fail=0.05, warn=0.001))
        same_numbers(r, oiio_numbers(actual, expected, 0.05, 0.001))
        assert r.max_at == (4, 10, 2)
        d = np.abs(actual.astype(np.float64) - expected.astype(np.float64)) / (1 if dtype == np.float32 else top)
        y, x, c = np.unravel_index(np.argmax(d), d.shape)
        assert r.max_at == (x, y, c) and r.failing == 2


@pytest.mark.parametrize("channels", [1, 2])
def test_flip_of_grey_and_out_of_range_images_is_flips_own_of_their_clipped_rgb(channels, rng):
    """A grey image (with or without alpha) is FLIP'd as its grey in R, G and B, values clipped to [0, 1] (LDR):
    the same mean and map as flip_evaluator's own evaluation of those RGB images (reference: the expected)."""
    flip_evaluator = pytest.importorskip("flip_evaluator")
    expected = rng.uniform(-0.5, 1.5, (24, 32, channels)).astype(np.float32)
    actual = (expected + rng.normal(0, 0.2, expected.shape)).astype(np.float32)
    r = compare_images(actual, expected, metric="flip")

    def rgb(x):
        return np.ascontiguousarray(np.repeat(np.clip(x[..., :1], 0, 1), 3, axis=2), np.float32)

    error, mean, _ = flip_evaluator.evaluate(rgb(expected), rgb(actual), "LDR", applyMagma=False)
    assert r.flip_mean == mean
    assert r.max_error == np.float32(np.max(error))


def test_flip_without_flip_evaluator_says_what_to_install(monkeypatch, picture):
    import sys

    from pipeline.errors import PipelineError

    monkeypatch.setitem(sys.modules, "flip_evaluator", None)          # import flip_evaluator raises ImportError
    with pytest.raises(PipelineError, match=r"^metric 'flip' needs NVIDIA's FLIP: pip install flip-evaluator$"):
        compare_images(picture, picture, metric="flip")


def test_the_verdicts_words_name_the_thresholds_as_given():
    """The reason of a verdict: the allowed failures as the integer given (or "any number" for -1), the share
    of failing pixels where failpercent is set, and idiff's strict "more than warnpercent" for warnings."""
    expected = np.zeros((10, 10, 3), np.float32)
    actual = expected.copy()
    actual.reshape(-1, 3)[:12] = 0.5                      # 12 of 100 pixels 0.5 off
    r = compare_images(actual, expected, Thresholds(fail=0.1, allowfailures=3))
    assert r.status == FAILURE and r.reason == "12 pixels over 0.1, 3 allowed"
    r = compare_images(actual, expected, Thresholds(fail=0.1, failpercent=5, allowfailures=3))
    assert r.status == FAILURE and r.reason == "12 pixels over 0.1 (more than 5% of 100), 3 allowed"
    r = compare_images(actual, expected, Thresholds(fail=0.1, allowfailures=-1))
    assert r.status == OK and r.reason == "12 pixels over 0.1, any number allowed"
    at_share = compare_images(actual, expected, Thresholds(fail=0.1, failpercent=20, warn=0.1, warnpercent=12))
    over_share = compare_images(actual, expected, Thresholds(fail=0.1, failpercent=20, warn=0.1, warnpercent=11))
    assert at_share.status == OK and at_share.reason == "12 pixels over 0.1, within 20%"   # not more than 12%
    assert over_share.status == WARNING and over_share.reason == "12 pixels over 0.1, 11% allowed"


def test_the_diff_image_is_its_heat_map_over_the_dimmed_grey_by_hand():
    """Worked by hand: an unchanged pixel is a quarter of the expected RGB's grey (alpha not in it), the
    largest error white, half of it t = 0.3 + 0.7 / 2 = 0.65 -> (1, 3t - 1, 0) = (255, 242, 0)."""
    expected = np.zeros((2, 3, 4), np.float32)
    expected[..., 3] = 1.0
    expected[0, 0, :3] = 0.8
    actual = expected.copy()
    actual[1, 0, :3] += 0.5                     # the largest error
    actual[1, 1, 0] += 0.25                     # half of it
    out = diff_image(compare_images(actual, expected))
    assert out.dtype == np.uint8 and out.shape == (2, 3, 3)
    assert out[0, 0].tolist() == [51, 51, 51]   # 0.25 * 0.8 * 255
    assert out[1, 0].tolist() == [255, 255, 255] and out[1, 1].tolist() == [255, 242, 0]
    assert out[0, 1:].tolist() == [[0, 0, 0]] * 2 and out[1, 2].tolist() == [0, 0, 0]


@pytest.mark.parametrize("shape", [(6,), (2, 2, 2, 2), (2, 2, 0), (0, 3, 3)])
def test_an_array_of_no_image_shape_is_refused_by_name(shape):
    from pipeline.errors import PipelineError

    with pytest.raises(PipelineError, match=r"an image must have shape \(H, W\) or \(H, W, C\) with H, W, C >= 1, "
                                            rf"got {re.escape(str(shape))}"):
        compare_images(np.zeros(shape, np.float32), np.zeros((2, 2, 3), np.float32))

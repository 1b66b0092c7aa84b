"""The image-regression plugin, run inside pytest runs of its own (pytester)."""

import numpy as np

from pipeline.images.files import read_image

TEST = """
import numpy as np

def test_picture(image_regression):
    picture = np.full((12, 16, 3), 100, np.uint8)
    picture[3, 4] = {value}
    image_regression.check(picture, fail=2 / 255)
"""


def test_missing_golden_fails_and_says_how_to_make_it(pytester):
    pytester.makepyfile(test_pic=TEST.format(value=100))
    result = pytester.runpytest()
    result.assert_outcomes(failed=1)
    result.stdout.fnmatch_lines(["*no golden image*test_pic*test_picture.png*",
                                 "*pytest 'test_pic.py::test_picture' --image-update*"])


def test_update_writes_the_golden_and_lists_it_then_the_test_passes(pytester):
    pytester.makepyfile(test_pic=TEST.format(value=100))
    result = pytester.runpytest("--image-update")
    result.assert_outcomes(passed=1)
    golden = pytester.path / "baseline" / "test_pic" / "test_picture.png"
    result.stdout.fnmatch_lines(["*golden images written*", f"*{golden}"])
    assert read_image(golden)[3, 4].tolist() == [100, 100, 100]
    pytester.runpytest().assert_outcomes(passed=1)
    pytester.makepyfile(test_pic=TEST.format(value=101))           # one step: within fail=2/255
    pytester.runpytest().assert_outcomes(passed=1)


def test_a_failure_reports_idiffs_numbers_and_writes_actual_expected_and_diff(pytester):
    pytester.makepyfile(test_pic=TEST.format(value=100))
    pytester.runpytest("--image-update").assert_outcomes(passed=1)
    pytester.makepyfile(test_pic=TEST.format(value=200))
    result = pytester.runpytest()
    result.assert_outcomes(failed=1)
    result.stdout.fnmatch_lines(["*Max error  = 0.392157 @ (4, 3, R)*", "*1 pixels (0.521%) over 0.00784314 (fail)*",
                                 "*actual: *actual.png", "*expected: *expected.png", "*diff: *diff.png"])
    folder = pytester.path / ".image-results" / "test_pic.py" / "test_picture"
    assert sorted(p.name for p in folder.iterdir()) == ["actual.png", "diff.png", "expected.png"]
    assert read_image(folder / "actual.png")[3, 4].tolist() == [200, 200, 200]
    diff = read_image(folder / "diff.png")
    assert (diff[..., 0] > 200).sum() == 1 and diff[3, 4, 0] > 200


def test_assert_images_match_takes_arrays_framebuffers_and_files(tmp_path):
    import pytest

    from pipeline.gl.framebuffer import Framebuffer
    from pipeline.images.plugin import assert_images_match

    fb = Framebuffer(8, 4)
    fb.clear((0.5, 0.25, 1.0, 1.0))
    fb.save(tmp_path / "fb.png")
    assert_images_match(fb, tmp_path / "fb.png")
    assert_images_match(fb.image(), fb)
    with pytest.raises(AssertionError, match="sizes differ"):
        assert_images_match(np.zeros((4, 4, 4), np.uint8), fb, results=tmp_path / "r")
    with pytest.raises(TypeError, match="unknown threshold 'fial'"):
        assert_images_match(fb, fb, fial=0.1)


FLOAT_TEST = """
import numpy as np

def test_float_picture(image_regression):
    rng = np.random.default_rng(7)
    picture = rng.random((12, 16, 4)).astype(np.float32) * 4 - 1     # HDR: outside [0, 1] too
    image_regression.check(picture, fail=1e-6)
"""


def test_a_float_image_keeps_its_values_in_an_exr_golden_and_matches_it(pytester):
    pytester.makepyfile(test_float=FLOAT_TEST)
    pytester.runpytest("--image-update").assert_outcomes(passed=1)
    golden = pytester.path / "baseline" / "test_float" / "test_float_picture.exr"
    expected = np.random.default_rng(7).random((12, 16, 4)).astype(np.float32) * 4 - 1
    assert np.array_equal(read_image(golden), expected)
    pytester.runpytest().assert_outcomes(passed=1)


def test_update_checks_the_thresholds_as_a_comparing_run_does(pytester):
    pytester.makepyfile(test_pic=TEST.format(value=100).replace("fail=2 / 255", "fial=2 / 255"))
    result = pytester.runpytest("--image-update")
    result.assert_outcomes(failed=1)
    result.stdout.fnmatch_lines(["*unknown threshold 'fial'*"])
    assert not (pytester.path / "baseline").exists()


def test_a_failure_shows_the_numbers_not_the_plugins_source(pytester):
    pytester.makepyfile(test_pic=TEST.format(value=100))
    pytester.runpytest("--image-update").assert_outcomes(passed=1)
    pytester.makepyfile(test_pic=TEST.format(value=200))
    result = pytester.runpytest()
    result.assert_outcomes(failed=1)
    out = result.stdout.str()
    assert "def check(" not in out and "def assert_images_match(" not in out and "plugin.py" not in out
    assert "image_regression.check(picture, fail=2 / 255)" in out and "Max error" in out


def test_a_test_that_passes_again_removes_its_stale_results(pytester):
    pytester.makepyfile(test_pic=TEST.format(value=100))
    pytester.runpytest("--image-update").assert_outcomes(passed=1)
    pytester.makepyfile(test_pic=TEST.format(value=200))
    pytester.runpytest().assert_outcomes(failed=1)
    folder = pytester.path / ".image-results" / "test_pic.py" / "test_picture"
    assert folder.is_dir()
    pytester.makepyfile(test_pic=TEST.format(value=100))
    pytester.runpytest().assert_outcomes(passed=1)
    assert not folder.exists()


CLASHING = """
import numpy as np
import pytest

@pytest.mark.parametrize("key", ["a b", "a:b", "a_b", "a/b", "a%20b", "a-b", "\\u00e9", "e\\u0301"])
def test_id(image_regression, key):
    image_regression.check(np.full((2, 2, 3), 10, np.uint8))
    image_regression.check(np.full((2, 2, 3), 20, np.uint8), name="x-y")
    image_regression.check(np.full((2, 2, 3), 30, np.uint8), name="x")

class TestOne:
    def test_id(self, image_regression):
        image_regression.check(np.full((2, 2, 3), 40, np.uint8))

class TestTwo:
    def test_id(self, image_regression):
        image_regression.check(np.full((2, 2, 3), 50, np.uint8))
"""


def test_golden_names_are_one_to_one_with_test_ids(pytester):
    """Test ids that differ only in characters a file name cannot hold (``a b``, ``a:b``, ``a_b``), or in which
    class they sit, never share a golden: every check writes a file of its own, and each matches its own."""
    pytester.makepyfile(test_ids=CLASHING)
    pytester.runpytest("--image-update").assert_outcomes(passed=10)
    goldens = sorted(p.name for p in (pytester.path / "baseline" / "test_ids").iterdir())
    assert len(goldens) == 8 * 3 + 2, goldens
    assert "test_id[a%20b].png" in goldens and "test_id[a%3Ab].png" in goldens and "test_id[a_b]-x%2Dy.png" in goldens
    assert "TestOne%3A%3Atest_id.png" in goldens and "TestTwo%3A%3Atest_id.png" in goldens
    pytester.runpytest().assert_outcomes(passed=10)


NAMED_TEST = """
import numpy as np

def test_two(image_regression):
    image_regression.check(np.full((4, 6, 3), 10, np.uint8), "left")
    image_regression.check(np.full((4, 6, 3), 0.5, np.float32), "right side")
"""


def test_named_images_and_a_baseline_folder_each_get_their_own_golden(pytester):
    """Two images of one test, one named with a space, under --image-baseline: each its own golden in that
    folder (PNG for the 8-bit one, EXR for the float one), with what was checked in it; a changed one fails."""
    pytester.makepyfile(test_named=NAMED_TEST)
    store = pytester.path / "store"
    pytester.runpytest("--image-update", f"--image-baseline={store}").assert_outcomes(passed=1)
    assert sorted(p.name for p in (store / "test_named").iterdir()) == ["test_two-left.png", "test_two-right%20side.exr"]
    assert not (pytester.path / "baseline").exists()
    assert (read_image(store / "test_named" / "test_two-left.png") == 10).all()
    assert (read_image(store / "test_named" / "test_two-right%20side.exr") == 0.5).all()
    pytester.runpytest(f"--image-baseline={store}").assert_outcomes(passed=1)
    pytester.runpytest().assert_outcomes(failed=1)                    # baseline/ next to the test has none
    pytester.makepyfile(test_named=NAMED_TEST.replace("0.5, np.float32", "0.75, np.float32"))
    result = pytester.runpytest(f"--image-baseline={store}")
    result.assert_outcomes(failed=1)
    result.stdout.fnmatch_lines(["*Max error  = 0.25 *"])


def test_the_options_are_in_pytests_help(pytester):
    import re

    out = " ".join(pytester.runpytest("--help").stdout.str().split())
    for option, text in [("--image-update", "write or refresh the golden images instead of comparing"),
                         ("--image-baseline=DIR", "folder of golden images (default: baseline/ next to each test file)"),
                         ("--image-results=DIR", "where failing tests write actual, expected and diff images "
                                                 "(default: .image-results/)")]:
        assert re.search(rf"(^|\s){re.escape(option)} {re.escape(text)}(\s|$)", out), option


def test_a_failure_without_a_results_folder_writes_the_images_to_a_new_temporary_one():
    import re
    import tempfile
    from pathlib import Path

    import pytest

    from pipeline.images.plugin import assert_images_match

    a, b = np.zeros((4, 5, 3), np.uint8), np.full((4, 5, 3), 9, np.uint8)
    with pytest.raises(AssertionError) as failure:
        assert_images_match(a, b)
    paths = dict(re.findall(r"  (actual|expected|diff): (\S+)", str(failure.value)))
    folder = Path(paths["actual"]).parent
    assert folder.parent == Path(tempfile.gettempdir()) and folder.name.startswith("pipeline-image-")
    assert all(Path(p).parent == folder for p in paths.values()) and len(paths) == 3
    assert np.array_equal(read_image(paths["actual"]), a) and np.array_equal(read_image(paths["expected"]), b)


def test_two_test_files_of_one_name_keep_their_goldens_apart_under_a_baseline_folder(pytester):
    """--image-baseline DIR: a/test_same.py and b/test_same.py write DIR/a/test_same/ and DIR/b/test_same/
    (they shared DIR/test_same/, so the second overwrote the first's golden and the first then failed)."""
    test = "import numpy as np\n\ndef test_one(image_regression):\n    image_regression.check(np.full((2, 3, 3), {}, np.uint8))\n"
    pytester.makepyfile(**{"a/test_same": test.format(10), "b/test_same": test.format(200)})
    store = pytester.path / "store"
    args = ("--import-mode=importlib", f"--image-baseline={store}")
    pytester.runpytest("--image-update", *args).assert_outcomes(passed=2)
    assert (read_image(store / "a" / "test_same" / "test_one.png") == 10).all()
    assert (read_image(store / "b" / "test_same" / "test_one.png") == 200).all()
    pytester.runpytest(*args).assert_outcomes(passed=2)
    pytester.makepyfile(**{"b/test_same": test.format(201)})
    result = pytester.runpytest(*args)
    result.assert_outcomes(passed=1, failed=1)
    result.stdout.fnmatch_lines(["FAILED b/test_same.py::test_one*"])

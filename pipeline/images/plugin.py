"""Image-regression tests: ``assert_images_match`` and the pytest plugin's ``image_regression`` fixture.

Installing the package registers the plugin (the ``pytest11`` entry point)::

    def test_my_scene(image_regression):
        frame = pipeline.render("scene.toml")
        image_regression.check(frame, fail=1 / 255)

compares the frame with ``baseline/<test file>/<test name>.png`` next to the
test (with ``--image-baseline DIR``: ``DIR/<test file's folders from the
rootdir>/<test file>/<test name>.png``). A golden keeps the image's own type: PNG for 8- and 16-bit images,
OpenEXR (``.exr``, 32-bit float) for float ones, so a float image matches
the golden it wrote. ``pytest --image-update`` writes (or refreshes) the
golden images and lists them, after checking the thresholds as a comparing
run does; a missing golden fails with the command that makes it. On a
failure the actual, expected and diff images are written to
``--image-results`` (default ``.image-results/`` under pytest's rootdir) and
the message says where, with idiff's numbers; a test that passes again
removes its folder there.
"""

from __future__ import annotations

import os
import re
import shutil
import tempfile
from dataclasses import fields
from pathlib import Path
from typing import Any

import pytest

from pipeline.errors import InputTypeError
from pipeline.images.compare import Comparison, Thresholds, compare_images, diff_image

__all__ = ["ImageRegression", "assert_images_match"]


def assert_images_match(actual: Any, expected: Any, *, results: str | os.PathLike[str] | None = None,
                        metric: str = "rms", **thresholds: float) -> Comparison:
    """Fail (AssertionError) unless ``actual`` matches ``expected`` within idiff-style ``thresholds``.

    ``actual`` and ``expected`` are arrays, framebuffers, rendered frames or
    image files. On failure the actual, expected and diff images are written
    to the folder ``results`` (a new temporary folder when None) and their
    paths end the message. Returns the :class:`~pipeline.images.compare.Comparison`.
    """
    __tracebackhide__ = True                # a failure shows the test's line and the numbers, not this
    result = compare_images(actual, expected, _thresholds(thresholds), metric)
    if not result.passed:
        folder = Path(results) if results is not None else Path(tempfile.mkdtemp(prefix="pipeline-image-"))
        written = _write_results(result, folder)
        raise AssertionError(result.report() + "\n" + "\n".join(f"  {k}: {v}" for k, v in written.items()))
    return result


def _thresholds(given: dict[str, float]) -> Thresholds:
    """idiff's thresholds from keyword arguments, unknown names refused."""
    known = {f.name for f in fields(Thresholds)}
    unknown = set(given) - known
    if unknown:
        raise InputTypeError(f"unknown threshold {sorted(unknown)[0]!r}; the thresholds are {', '.join(sorted(known))}")
    return Thresholds(**given)


def _write_results(result: Comparison, folder: Path) -> dict[str, Path]:
    from pipeline.images.files import write_image

    folder.mkdir(parents=True, exist_ok=True)
    images = {"actual": _to_file(result.actual), "expected": _to_file(result.expected)}
    if result.actual.shape == result.expected.shape:
        images["diff"] = diff_image(result)
    return {name: write_image(folder / f"{name}.png", pixels) for name, pixels in images.items()}


def _to_file(pixels: Any) -> Any:
    """Integer images as they are; float ones (in [0, 1]) as 8-bit."""
    import numpy as np

    return pixels if pixels.dtype.kind == "u" else np.round(np.clip(pixels, 0, 1) * 255).astype(np.uint8)


class ImageRegression:
    """The ``image_regression`` fixture: compare an image with this test's golden image."""

    def __init__(self, request: pytest.FixtureRequest) -> None:
        self._request = request
        config = request.config
        self.update: bool = config.getoption("image_update")
        base = config.getoption("image_baseline")
        test_file = Path(str(request.node.path))
        if base:
            # Under DIR, the test file's folders from pytest's rootdir (as its node id names the file), so that
            # two files of one name in different folders keep apart; a file at the rootdir keeps DIR/<file>/.
            where = Path(request.node.nodeid.split("::", 1)[0]).with_suffix("")
            self.baseline = Path(base).joinpath(*(p.replace(".", "%2E") if p in (".", "..") else p
                                                  for p in where.parts))
        else:
            self.baseline = test_file.parent / "baseline" / test_file.stem
        results = config.getoption("image_results") or Path(str(config.rootpath)) / ".image-results"
        self.results = Path(results)

    def golden(self, name: str | None = None, kind: str = "u") -> Path:
        """The golden image's path for this test (and ``name``, for a test that checks several images):
        ``.png`` for an integer image (``kind`` "u"), ``.exr`` for a float one ("f")."""
        return self.baseline / f"{self._stem(name)}{'.exr' if kind == 'f' else '.png'}"

    def _stem(self, name: str | None) -> str:
        """The test's id within its file (``Class::test[param]``) and ``name``, one to one as a file name."""
        within_file = self._request.node.nodeid.split("::", 1)[1]
        return _safe(within_file) + ("" if name is None else f"-{_safe(name)}")

    def check(self, actual: Any, name: str | None = None, *, metric: str = "rms", **thresholds: float) -> None:
        """Compare ``actual`` with the golden image, or write it there under ``--image-update``."""
        __tracebackhide__ = True
        from pipeline.images.compare import load_image
        from pipeline.images.files import write_image

        pixels = load_image(actual)
        golden = self.golden(name, pixels.dtype.kind)
        if self.update:
            compare_images(pixels, pixels, _thresholds(thresholds), metric)     # the checks of a comparing run
            golden.parent.mkdir(parents=True, exist_ok=True)
            write_image(golden, pixels)
            # Reports carry user properties from pytest-xdist's workers to the terminal summary.
            self._request.node.user_properties.append((_GOLDEN, str(golden)))
            return
        if not golden.is_file():
            pytest.fail(f"no golden image {golden}; make it with:\n  pytest '{self._request.node.nodeid}' "
                        "--image-update", pytrace=False)
        folder = self.results / self._request.node.nodeid.split("::", 1)[0] / self._stem(name)    # test file / test
        assert_images_match(pixels, golden, results=folder, metric=metric, **thresholds)
        shutil.rmtree(folder, ignore_errors=True)       # an earlier failure's images are stale now


def _safe(text: str) -> str:
    """``text`` as part of a file name, one to one: letters, digits and ``_ . [ ]`` stay, any other character
    becomes ``%XX`` per UTF-8 byte (``%`` and ``-`` too), so two test ids never share a golden image
    (``a b`` is ``a%20b``, ``a:b`` is ``a%3Ab``) and ``-`` is left to join a test's name to an image's."""
    return re.sub(r"[^A-Za-z0-9_.\[\]]", lambda m: "".join(f"%{b:02X}" for b in m[0].encode("utf-8", "surrogatepass")),
                  text)


_GOLDEN = "pipeline golden image written"


class _GoldenLog:
    """Collects the golden images written (from every xdist worker's reports) and lists them at the end."""

    def __init__(self) -> None:
        self.written: list[str] = []

    def pytest_runtest_logreport(self, report: pytest.TestReport) -> None:
        if report.when == "call":
            self.written += [value for key, value in report.user_properties if key == _GOLDEN]

    def pytest_terminal_summary(self, terminalreporter: Any) -> None:
        if self.written:
            terminalreporter.section("golden images written")
            for path in self.written:
                terminalreporter.write_line(path)


def pytest_configure(config: pytest.Config) -> None:
    config.pluginmanager.register(_GoldenLog(), "pipeline-golden-log")


def pytest_addoption(parser: pytest.Parser) -> None:
    group = parser.getgroup("pipeline images", "image-regression tests (pipeline.images.plugin)")
    group.addoption("--image-update", action="store_true", default=False,
                    help="write or refresh the golden images instead of comparing")
    group.addoption("--image-baseline", default=None, metavar="DIR",
                    help="folder of golden images (default: baseline/ next to each test file)")
    group.addoption("--image-results", default=None, metavar="DIR",
                    help="where failing tests write actual, expected and diff images (default: .image-results/)")


@pytest.fixture
def image_regression(request: pytest.FixtureRequest) -> ImageRegression:
    """Compare images with this test's golden images (see :mod:`pipeline.images.plugin`)."""
    return ImageRegression(request)



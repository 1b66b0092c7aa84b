"""Comparing two images as OpenImageIO's ``idiff`` does: thresholds, verdicts, statistics and a diff picture.

Both images are brought to float RGBA-or-whatever in [0, 1] (8- and 16-bit
integers scaled, as OpenImageIO reads files) and compared by
``ImageBufAlgo.compare``. A pixel *fails* when any channel differs by more
than ``fail`` and *warns* above ``warn``; the verdict follows idiff:

- failure when more than ``failpercent`` % of the pixels (and more than
  ``allowfailures`` pixels) fail, or one pixel differs by more than ``hardfail``;
- else a warning when more than ``warnpercent`` % warn, or one pixel
  differs by more than ``hardwarn``;
- else a pass.

With ``metric="flip"`` a pixel's error is NVIDIA's FLIP (perceptual, in
[0, 1]) instead of the largest channel difference.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from pipeline.errors import PipelineError

# idiff's exit codes, which `pipeline compare` returns too.
OK, WARNING, FAILURE, DIFFERENT_SIZE, FILE_ERROR = 0, 1, 2, 3, 4
VERDICTS = {OK: "PASS", WARNING: "WARNING", FAILURE: "FAILURE", DIFFERENT_SIZE: "FAILURE (size)"}
METRICS = ("rms", "flip")


class ImageFileError(PipelineError, OSError):
    """An image file is missing or unreadable."""


@dataclass(frozen=True)
class Thresholds:
    """idiff's thresholds; errors are in [0, 1] units (1/255 is one step of an 8-bit image)."""

    fail: float = 1e-6
    failpercent: float = 0.0
    hardfail: float = math.inf
    warn: float = 1e-6
    warnpercent: float = 0.0
    hardwarn: float = math.inf
    allowfailures: int = 0


@dataclass(frozen=True)
class Comparison:
    """The outcome of comparing ``actual`` with ``expected``: a verdict, idiff's numbers, and both images."""

    status: int                          # OK, WARNING, FAILURE or DIFFERENT_SIZE
    reason: str                          # why, in a few words
    actual: np.ndarray                   # (H, W, C) float32, as compared
    expected: np.ndarray
    thresholds: Thresholds
    metric: str = "rms"
    mean_error: float = 0.0
    rms_error: float = 0.0
    psnr: float = math.inf
    max_error: float = 0.0
    max_at: tuple[int, int, int] = (0, 0, 0)   # x, y (top row 0, as in the file), channel
    failing: int = 0
    warning: int = 0
    flip_mean: float | None = None

    @property
    def pixels(self) -> int:
        return int(self.expected.shape[0] * self.expected.shape[1])

    @property
    def passed(self) -> bool:
        """True for a pass or a warning, as a test sees it."""
        return self.status in (OK, WARNING)

    def report(self, a: str = "actual", b: str = "expected") -> str:
        """The one-screen report idiff prints, with the verdict last."""
        lines = [f"Comparing {a!r} and {b!r}"]
        if self.status == DIFFERENT_SIZE:
            return "\n".join(lines + [f"  {self.reason}", VERDICTS[self.status]])
        h, w, c = self.expected.shape
        t = self.thresholds
        lines.append(f"  {w} x {h}, {c} channels; error metric: {self.metric}")
        lines.append(f"  Mean error = {self.mean_error:.6g}  RMS error = {self.rms_error:.6g}  "
                     f"Peak SNR = {self.psnr:.6g} dB")
        x, y, ch = self.max_at
        line = f"  Max error  = {self.max_error:.6g}"
        if self.max_error > 0:
            name = "RGBA"[ch] if c in (3, 4) and ch < 4 else f"channel {ch}"
            line += (f" @ ({x}, {y}, {name})  values are {_values(self.actual[y, x])} vs "
                     f"{_values(self.expected[y, x])}")
        lines.append(line)
        if self.flip_mean is not None:
            lines.append(f"  Mean FLIP = {self.flip_mean:.6g}")
        lines.append(f"  {self.warning} pixels ({100 * self.warning / self.pixels:.3g}%) over {t.warn:g} (warn)")
        lines.append(f"  {self.failing} pixels ({100 * self.failing / self.pixels:.3g}%) over {t.fail:g} (fail)")
        lines.append(f"{VERDICTS[self.status]}: {self.reason}" if self.status else VERDICTS[self.status])
        return "\n".join(lines)


def _values(pixel: np.ndarray) -> str:
    return ", ".join(f"{v:.4g}" for v in pixel)


def as_float_image(image: Any) -> np.ndarray:
    """An image as (H, W, C) float32 in [0, 1], top row first.

    Takes an image file's path, a :class:`~pipeline.framebuffer.Framebuffer`
    (its colour buffer), anything with an ``image()`` method (a rendered
    Frame), or an array: uint8 and uint16 are scaled to [0, 1], floats kept.
    """
    if isinstance(image, (str, os.PathLike)):
        return _read_float(Path(image))
    if hasattr(image, "image") and callable(image.image):
        image = image.image()
    a = np.asarray(image)
    if a.ndim == 2:
        a = a[..., None]
    if a.ndim != 3 or a.shape[2] < 1:
        raise PipelineError(f"an image must have shape (H, W) or (H, W, C), got {a.shape}")
    if a.dtype.kind in "ui":
        return (a / np.float32(np.iinfo(a.dtype).max)).astype(np.float32)
    if a.dtype.kind == "b":
        return a.astype(np.float32)
    return a.astype(np.float32, copy=False)


def _read_float(path: Path) -> np.ndarray:
    import OpenImageIO as oiio

    if not path.is_file():
        raise ImageFileError(f"{path}: no such image file")
    config = oiio.ImageSpec()
    config.attribute("oiio:UnassociatedAlpha", 1)
    inp = oiio.ImageInput.open(str(path), config)
    if inp is None:
        raise ImageFileError(f"{path}: cannot read image: {oiio.geterror().strip()}")
    try:
        spec = inp.spec()
        # 8- and 16-bit files are read as integers and scaled here, exactly as arrays are,
        # so a file and the array it was written from compare equal to the bit.
        native = {"uint8": "uint8", "uint16": "uint16"}.get(str(spec.format), "float")
        pixels = inp.read_image(0, 0, 0, spec.nchannels, native)
    finally:
        inp.close()
    if pixels is None:
        raise ImageFileError(f"{path}: cannot read image pixels")
    return as_float_image(np.asarray(pixels).reshape(spec.height, spec.width, spec.nchannels))


def _match_channels(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray, str | None]:
    """RGB against RGBA compares as if the RGB image were opaque; other channel counts must agree."""
    ca, cb = a.shape[2], b.shape[2]
    if ca == cb:
        return a, b, None
    if {ca, cb} == {3, 4}:
        opaque = lambda x: np.concatenate([x, np.ones(x.shape[:2] + (1,), np.float32)], axis=2)  # noqa: E731
        return (opaque(a), b, None) if ca == 3 else (a, opaque(b), None)
    return a, b, f"channel counts differ: {ca} against {cb}"


def compare_images(actual: Any, expected: Any, thresholds: Thresholds | None = None,
                   metric: str = "rms") -> Comparison:
    """Compare two images (paths, arrays, framebuffers) as idiff does; see the module docstring."""
    import OpenImageIO as oiio

    if metric not in METRICS:
        raise PipelineError(f"metric must be one of {', '.join(METRICS)}, got {metric!r}")
    t = thresholds or Thresholds()
    a, b = as_float_image(actual), as_float_image(expected)
    if a.shape[:2] != b.shape[:2]:
        return Comparison(DIFFERENT_SIZE, f"sizes differ: {a.shape[1]} x {a.shape[0]} against "
                          f"{b.shape[1]} x {b.shape[0]}", a, b, t, metric)
    a, b, channels = _match_channels(a, b)
    if channels:
        return Comparison(DIFFERENT_SIZE, channels, a, b, t, metric)
    if metric == "flip":
        error, flip_mean = _flip(a, b)
        err_a, err_b = error, np.zeros_like(error)      # the per-pixel FLIP error, compared against zero
    else:
        err_a, err_b, flip_mean = a, b, None
    cr = oiio.ImageBufAlgo.compare(_buf(err_a), _buf(err_b), t.fail, t.warn)
    stats = oiio.ImageBufAlgo.compare(_buf(a), _buf(b), t.fail, t.warn) if metric == "flip" else cr
    npels = a.shape[0] * a.shape[1]
    allowed = max(t.failpercent / 100.0 * npels, t.allowfailures)
    if cr.nfail > allowed or cr.maxerror > t.hardfail:
        status = FAILURE
        reason = (f"{cr.nfail} pixels over {t.fail:g}, {allowed:g} allowed" if cr.nfail > allowed
                  else f"max error {cr.maxerror:.6g} over the hard limit {t.hardfail:g}")
    elif cr.nwarn > t.warnpercent / 100.0 * npels or cr.maxerror > t.hardwarn:
        status, reason = WARNING, f"{cr.nwarn} pixels over {t.warn:g}"
    else:
        status, reason = OK, "within the thresholds"
    return Comparison(status, reason, a, b, t, metric, float(stats.meanerror), float(stats.rms_error),
                      float(stats.PSNR), float(cr.maxerror), (int(cr.maxx), int(cr.maxy), int(cr.maxc)),
                      int(cr.nfail), int(cr.nwarn), flip_mean)


def _buf(pixels: np.ndarray):
    import OpenImageIO as oiio

    h, w, c = pixels.shape
    buf = oiio.ImageBuf(oiio.ImageSpec(w, h, c, "float"))
    buf.set_pixels(oiio.ROI(), np.ascontiguousarray(pixels, np.float32))
    return buf


def _flip(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, float]:
    """NVIDIA's FLIP error per pixel (H, W, 1) of the RGB channels, and its mean (LDR, sRGB input)."""
    try:
        import flip_evaluator
    except ImportError as exc:
        raise PipelineError("metric 'flip' needs NVIDIA's FLIP: pip install flip-evaluator") from exc
    rgb = lambda x: np.ascontiguousarray(np.clip(x[..., :3] if x.shape[2] >= 3 else np.repeat(x[..., :1], 3, 2),  # noqa: E731
                                                 0.0, 1.0), np.float32)
    error, mean, _ = flip_evaluator.evaluate(rgb(b), rgb(a), "LDR", applyMagma=False)
    return np.asarray(error, np.float32).reshape(a.shape[0], a.shape[1], 1), float(mean)


def diff_image(result: Comparison) -> np.ndarray:
    """(H, W, 3) uint8: a heat map of the per-pixel error over a dimmed grey copy of the expected image.

    Every pixel that differs at all is coloured (at least a dark red), and the
    colour rises through red and yellow to white at the largest error, so a
    one-step difference in one pixel is as easy to find as a large one.
    """
    a, b = result.actual, result.expected
    error = np.abs(a - b).max(axis=2)
    grey = b[..., :3].mean(axis=2) if b.shape[2] >= 3 else b[..., 0]
    out = np.repeat((0.25 * np.clip(grey, 0, 1))[..., None], 3, axis=2)
    peak = float(error.max())
    if peak > 0:
        t = np.where(error > 0, 0.3 + 0.7 * error / peak, 0.0)
        heat = np.stack([np.clip(3 * t, 0, 1), np.clip(3 * t - 1, 0, 1), np.clip(3 * t - 2, 0, 1)], axis=2)
        out = np.where((error > 0)[..., None], heat, out)
    return np.round(out * 255).astype(np.uint8)

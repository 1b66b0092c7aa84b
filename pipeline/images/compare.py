"""Comparing two images as OpenImageIO's ``idiff`` does: thresholds, verdicts, statistics and a diff picture.

Values are in [0, 1] units, 8- and 16-bit integers scaled as OpenImageIO
scales them. The numbers are those of OpenImageIO's ``ImageBufAlgo.compare``
(mean, RMS, PSNR, the largest error and where, failing and warning pixels;
the tests hold them to it), computed here in NumPy over bands of rows, on the
images' own integers where both have the same type: a 4K comparison takes a
fraction of what ``ImageBufAlgo.compare`` takes on two cores, and allocates
no float copy of either image. A pixel *fails* when any channel differs by
more than ``fail`` and *warns* above ``warn``; the verdict follows idiff:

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
from typing import Any

import numpy as np

from pipeline.errors import PipelineError
from pipeline.images.files import read_image

# idiff's exit codes, which `pipeline compare` returns too.
OK, WARNING, FAILURE, DIFFERENT_SIZE, FILE_ERROR = 0, 1, 2, 3, 4
VERDICTS = {OK: "PASS", WARNING: "WARNING", FAILURE: "FAILURE", DIFFERENT_SIZE: "FAILURE (size)"}
METRICS = ("rms", "flip")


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
    actual: np.ndarray                   # (H, W, C) as compared: uint8, uint16 or float32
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
            line += (f" @ ({x}, {y}, {name})  values are {_values(_unit(self.actual[y, x]))} vs "
                     f"{_values(_unit(self.expected[y, x]))}")
        lines.append(line)
        if self.flip_mean is not None:
            lines.append(f"  Mean FLIP = {self.flip_mean:.6g}")
        lines.append(f"  {self.warning} pixels ({100 * self.warning / self.pixels:.3g}%) over {t.warn:g} (warn)")
        lines.append(f"  {self.failing} pixels ({100 * self.failing / self.pixels:.3g}%) over {t.fail:g} (fail)")
        lines.append(f"{VERDICTS[self.status]}: {self.reason}" if self.status else VERDICTS[self.status])
        return "\n".join(lines)


def _values(pixel: np.ndarray) -> str:
    return ", ".join(f"{v:.4g}" for v in pixel)


def load_image(image: Any) -> np.ndarray:
    """An image as (H, W, C) pixels, top row first, in its own type: uint8, uint16 or float32.

    Takes an image file's path, a :class:`~pipeline.gl.framebuffer.Framebuffer`
    (its colour buffer), anything with an ``image()`` method (a rendered
    Frame), or an array.
    """
    if isinstance(image, (str, os.PathLike)):
        return read_image(image)
    if hasattr(image, "image") and callable(image.image):
        image = image.image()
    a = np.asarray(image)
    if a.ndim == 2:
        a = a[..., None]
    if a.ndim != 3 or a.shape[2] < 1 or a.shape[0] * a.shape[1] == 0:
        raise PipelineError(f"an image must have shape (H, W) or (H, W, C) with H, W, C >= 1, got {a.shape}")
    if a.dtype in (np.uint8, np.uint16, np.float32):
        return a
    if a.dtype.kind in "ui":
        return as_float_image(a)
    return a.astype(np.float32)


def as_float_image(image: Any) -> np.ndarray:
    """An image as (H, W, C) float32 in [0, 1]: integers divided by their type's largest value."""
    a = load_image(image) if not isinstance(image, np.ndarray) or image.ndim != 3 else image
    if a.dtype.kind in "ui":
        return (a / np.float32(np.iinfo(a.dtype).max)).astype(np.float32)
    return a.astype(np.float32, copy=False)


def _match(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray, str | None]:
    """The two images in one type and one channel count, or why they cannot be.

    RGB against RGBA compares as if the RGB image were opaque; two different
    integer types (8 against 16 bits) or an integer against a float image
    compare as floats in [0, 1].
    """
    if a.dtype != b.dtype:
        a, b = as_float_image(a), as_float_image(b)
    ca, cb = a.shape[2], b.shape[2]
    if ca == cb:
        return a, b, None
    if {ca, cb} == {3, 4}:
        def opaque(x: np.ndarray) -> np.ndarray:
            one = np.iinfo(x.dtype).max if x.dtype.kind == "u" else 1.0
            return np.concatenate([x, np.full(x.shape[:2] + (1,), one, x.dtype)], axis=2)
        return (opaque(a), b, None) if ca == 3 else (a, opaque(b), None)
    return a, b, f"channel counts differ: {ca} against {cb}"


def _unit(x: np.ndarray) -> np.ndarray:
    """Values in [0, 1] units (float64): integers divided by their type's largest value."""
    return x / float(np.iinfo(x.dtype).max) if x.dtype.kind == "u" else x.astype(np.float64)


# Rows are compared in bands of about this many values, so temporaries stay small and are reused.
BAND_VALUES = 1 << 20


@dataclass(frozen=True)
class _Errors:
    mean: float
    rms: float
    psnr: float
    max: float
    max_at: tuple[int, int, int]
    failing: int
    warning: int


def _errors(a: np.ndarray, b: np.ndarray, fail: float, warn: float) -> _Errors:
    """ImageBufAlgo.compare's numbers for two images of one shape and type, band by band."""
    h, w, c = a.shape
    integer = a.dtype.kind == "u"
    scale = float(np.iinfo(a.dtype).max) if integer else 1.0
    total = total_sq = 0.0
    failing = warning = 0
    peak, at = 0.0, (0, 0, 0)
    rows = max(1, BAND_VALUES // (w * c))
    for y0 in range(0, h, rows):
        pa, pb = a[y0:y0 + rows], b[y0:y0 + rows]
        if integer:
            # Exact, in the images' own type: |a - b| = max - min, and its sums from a histogram.
            d = np.maximum(pa, pb)
            d -= np.minimum(pa, pb)
            counts = np.bincount(d.reshape(-1), minlength=int(scale) + 1).astype(np.float64)
            levels = np.arange(len(counts), dtype=np.float64)
            total += float(counts @ levels)
            total_sq += float(counts @ (levels * levels))
        else:
            d = np.abs(pa.astype(np.float64) - pb)
            total += float(d.sum())
            total_sq += float(np.einsum("ijk,ijk->", d, d))
        largest = d[..., 0].copy()                 # the largest channel difference of each pixel
        for ch in range(1, c):
            np.maximum(largest, d[..., ch], out=largest)
        per_pixel = largest / scale
        failing += int(np.count_nonzero(per_pixel > fail))
        warning += int(np.count_nonzero(per_pixel > warn))
        i = int(np.argmax(d))                      # the first largest, in row, column, channel order
        value = float(d.flat[i]) / scale
        if value > peak:
            y, x, ch = np.unravel_index(i, d.shape)
            peak, at = value, (int(x), int(y0 + y), int(ch))
    n = h * w * c
    rms = math.sqrt(total_sq / scale ** 2 / n)
    return _Errors(total / scale / n, rms, 20 * math.log10(1 / rms) if rms > 0 else math.inf, peak, at,
                   failing, warning)


def compare_images(actual: Any, expected: Any, thresholds: Thresholds | None = None,
                   metric: str = "rms") -> Comparison:
    """Compare two images (paths, arrays, framebuffers) as idiff does; see the module docstring."""
    if metric not in METRICS:
        raise PipelineError(f"metric must be one of {', '.join(METRICS)}, got {metric!r}")
    t = thresholds or Thresholds()
    a, b = load_image(actual), load_image(expected)
    if a.shape[:2] != b.shape[:2]:
        return Comparison(DIFFERENT_SIZE, f"sizes differ: {a.shape[1]} x {a.shape[0]} against "
                          f"{b.shape[1]} x {b.shape[0]}", a, b, t, metric)
    a, b, channels = _match(a, b)
    if channels:
        return Comparison(DIFFERENT_SIZE, channels, a, b, t, metric)
    stats = _errors(a, b, t.fail, t.warn)
    flip_mean = None
    counted = stats
    if metric == "flip":      # pixels pass, warn and fail by their FLIP error instead
        error, flip_mean = _flip(as_float_image(a), as_float_image(b))
        counted = _errors(error, np.zeros_like(error), t.fail, t.warn)
    npels = a.shape[0] * a.shape[1]
    allowed = max(t.failpercent / 100.0 * npels, t.allowfailures)
    if counted.failing > allowed or counted.max > t.hardfail:
        status = FAILURE
        reason = (f"{counted.failing} pixels over {t.fail:g}, {allowed:g} allowed" if counted.failing > allowed
                  else f"max error {counted.max:.6g} over the hard limit {t.hardfail:g}")
    elif counted.warning > t.warnpercent / 100.0 * npels or counted.max > t.hardwarn:
        status, reason = WARNING, f"{counted.warning} pixels over {t.warn:g}"
    else:
        status, reason = OK, "within the thresholds"
    return Comparison(status, reason, a, b, t, metric, stats.mean, stats.rms, stats.psnr, counted.max,
                      counted.max_at, counted.failing, counted.warning, flip_mean)


def _flip(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, float]:
    """NVIDIA's FLIP error per pixel (H, W, 1) of the RGB channels, and its mean (LDR, sRGB input)."""
    try:
        import flip_evaluator
    except ImportError as exc:
        raise PipelineError("metric 'flip' needs NVIDIA's FLIP: pip install flip-evaluator") from exc

    def rgb(x: np.ndarray) -> np.ndarray:
        x = x[..., :3] if x.shape[2] >= 3 else np.repeat(x[..., :1], 3, axis=2)
        return np.ascontiguousarray(np.clip(x, 0.0, 1.0), np.float32)

    error, mean, _ = flip_evaluator.evaluate(rgb(b), rgb(a), "LDR", applyMagma=False)
    return np.asarray(error, np.float32).reshape(a.shape[0], a.shape[1], 1), float(mean)


def diff_image(result: Comparison) -> np.ndarray:
    """(H, W, 3) uint8: a heat map of the per-pixel error over a dimmed grey copy of the expected image.

    Every pixel that differs at all is coloured (at least a dark red), and the
    colour rises through red and yellow to white at the largest error, so a
    one-step difference in one pixel is as easy to find as a large one.
    """
    a, b = as_float_image(result.actual), as_float_image(result.expected)
    error = np.abs(a - b).max(axis=2)
    grey = b[..., :3].mean(axis=2) if b.shape[2] >= 3 else b[..., 0]
    out = np.repeat((0.25 * np.clip(grey, 0, 1))[..., None], 3, axis=2)
    peak = float(error.max())
    if peak > 0:
        t = np.where(error > 0, 0.3 + 0.7 * error / peak, 0.0)
        heat = np.stack([np.clip(3 * t, 0, 1), np.clip(3 * t - 1, 0, 1), np.clip(3 * t - 2, 0, 1)], axis=2)
        out = np.where((error > 0)[..., None], heat, out)
    return np.round(out * 255).astype(np.uint8)

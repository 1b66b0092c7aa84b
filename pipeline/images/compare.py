"""Comparing two images exactly as OpenImageIO's ``idiff`` does: thresholds, verdicts, statistics, diff pictures.

The numbers are those of ``ImageBufAlgo.compare`` and the verdict is
idiff's (OpenImageIO 3.2; the tests run the real idiff beside this module):

- values are float32, integers converted as OpenImageIO converts them
  (``float32(v) * float32(1 / 255)``), thresholds held as float32;
- images of different sizes or channel counts are compared over the union
  of the two, black (0) where an image has no pixel or no such channel;
- a pixel *fails* when one of its values differs by more than ``fail`` and,
  relatively (``|a - b|`` over the mean of ``|a|`` and ``|b|``), by more than
  ``failrelative``; likewise it *warns* above ``warn`` and ``warnrelative``;
- a NaN or infinity facing the same kind compares equal; facing anything
  else, the first one makes the largest error infinite and is not counted;
- the verdict: a pass when at most ``allowfailures`` pixels fail (whatever
  their error, ``hardfail`` included), else a failure when more than
  ``failpercent`` % of the first image's pixels fail or the largest error
  exceeds ``hardfail``, else a warning when more than ``warnpercent`` % warn
  or the largest error exceeds ``hardwarn``, else a pass. So with
  ``failpercent`` 0 (the default) there are no warnings: a failing pixel
  more than ``allowfailures`` fails the images.

Files given by path are read with their values as stored (straight alpha,
as frames hold colour); ``pipeline.images.files.read_image_file(path, associate_alpha=True)``
reads one as idiff does, colour premultiplied, which ``pipeline compare``
uses. The work is done in NumPy over bands of rows, so no float copy of a
whole image is made unless it holds NaNs or infinities, and of two integer
images of one type and size only the values that differ are converted.
With ``metric="flip"`` a pixel's error is NVIDIA's FLIP (perceptual, in
[0, 1]) instead.
"""

from __future__ import annotations

import functools
import math
import os
from collections.abc import Callable
from dataclasses import dataclass, fields, replace
from numbers import Integral, Real
from pathlib import Path
from typing import Any

import numpy as np
import OpenImageIO as oiio

from pipeline.errors import InputTypeError, PipelineError
from pipeline.images.files import ImageFile, ImageWriteError, read_image_file, write_atomically

# idiff's exit codes, which `pipeline compare` returns too. idiff gives DIFFERENT_SIZE only for deep
# against flat images and differing MIP levels under -a, which are not compared here; two plain images
# of different sizes are compared (over their union) and fail.
OK, WARNING, FAILURE, DIFFERENT_SIZE, FILE_ERROR = 0, 1, 2, 3, 4
VERDICTS = {OK: "PASS", WARNING: "WARNING", FAILURE: "FAILURE"}
METRICS = ("rms", "flip")


def _float32(x: float) -> float:
    """``x`` rounded to float32, as idiff holds its options (1e40 becomes inf)."""
    with np.errstate(over="ignore"):
        return float(np.float32(x))


@dataclass(frozen=True)
class Thresholds:
    """idiff's options, held as float32; errors are in [0, 1] units (1/255 is one step of an 8-bit image)."""

    fail: float = 1e-6
    failrelative: float = 0.0
    failpercent: float = 0.0
    hardfail: float = math.inf
    warn: float = 1e-6
    warnrelative: float = 0.0
    warnpercent: float = 0.0
    hardwarn: float = math.inf
    allowfailures: int = 0

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            kind = Integral if f.name == "allowfailures" else Real
            if isinstance(value, bool) or not isinstance(value, kind):
                wanted = "an integer" if kind is Integral else "a number"
                raise InputTypeError(f"threshold {f.name} must be {wanted}, got {value!r}")
            object.__setattr__(self, f.name, int(value) if kind is Integral else _float32(float(value)))


def default_channels(count: int) -> tuple[str, ...]:
    """OpenImageIO's names for ``count`` channels with none given: Y; R, G; R, G, B; R, G, B, A; then channel4..."""
    return tuple(oiio.ImageSpec(1, 1, count, "uint8").channelnames)


def image_file(image: Any) -> ImageFile:
    """Any image compare_images takes as an :class:`ImageFile`: a file's path (read with its values as stored),
    an ImageFile, a :class:`~pipeline.gl.framebuffer.Framebuffer`, a rendered Frame, or an array.

    Integer arrays must be uint8 or uint16, which have one scale (1/255,
    1/65535) that OpenImageIO and files share; other integers (NumPy's
    default int64, say) are refused rather than scaled by 1/(2^63 - 1).
    """
    if isinstance(image, ImageFile):
        return image
    if isinstance(image, (str, os.PathLike)):
        return read_image_file(image)
    if hasattr(image, "image") and callable(image.image):
        image = image.image()
    a = np.asarray(image)
    if a.ndim == 2:
        a = a[..., None]
    if a.ndim != 3 or a.shape[2] < 1 or a.shape[0] * a.shape[1] == 0:
        raise PipelineError(f"an image must have shape (H, W) or (H, W, C) with H, W, C >= 1, got {a.shape}")
    if a.dtype.kind in "iu" and a.dtype not in (np.uint8, np.uint16):
        raise InputTypeError(f"an integer image must be uint8 or uint16 (values over 255 or 65535), got {a.dtype}; "
                             "convert it (e.g. a.astype(np.uint8)) or give floats in [0, 1]")
    if a.dtype.kind not in "uifb":
        raise InputTypeError(f"an image must hold numbers, got {a.dtype}")
    if a.dtype.kind in "fb":
        a = a.astype(np.float32, copy=False)
    return ImageFile(a, default_channels(a.shape[2]))


def load_image(image: Any) -> np.ndarray:
    """An image's (H, W, C) pixels, top row first, in its own type: uint8, uint16 or float32 (see image_file)."""
    return image_file(image).pixels


@functools.cache
def _levels(dtype: np.dtype) -> np.ndarray:
    """Every value of an unsigned integer type as OpenImageIO converts it: float32(v) * float32(1 / largest)."""
    top = np.iinfo(dtype).max
    return np.arange(top + 1, dtype=np.float32) * np.float32(1.0 / top)


def _to_float(x: np.ndarray) -> np.ndarray:
    """Pixels as float32, converted as OpenImageIO converts them (integers through a table: faster than arithmetic)."""
    if x.dtype.kind == "u":
        return _levels(x.dtype).take(x)
    return x.astype(np.float32, copy=False)


def _union(a: np.ndarray, b: np.ndarray) -> tuple[int, int, int]:
    """Height, width and channels of the window ImageBufAlgo.compare covers: the union of the two images."""
    return max(a.shape[0], b.shape[0]), max(a.shape[1], b.shape[1]), max(a.shape[2], b.shape[2])


def _band(x: np.ndarray, y0: int, y1: int, w: int, c: int) -> np.ndarray:
    """Rows y0..y1 of the union window as float32: black (0) where ``x`` has no pixel or no such channel."""
    part = _to_float(x[y0:y1])
    if part.shape == (y1 - y0, w, c):
        return part
    out = np.zeros((y1 - y0, w, c), np.float32)
    out[:part.shape[0], :part.shape[1], :part.shape[2]] = part
    return out


@dataclass(frozen=True)
class Comparison:
    """The outcome of comparing ``actual`` with ``expected``: idiff's verdict and numbers, and both images."""

    status: int                          # OK, WARNING or FAILURE
    reason: str                          # why, in a few words
    actual: np.ndarray                   # (H, W, C) as read: uint8, uint16 or float32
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
    channels: tuple[tuple[str, ...], tuple[str, ...]] = ((), ())   # the two images' channel names

    @property
    def pixels(self) -> int:
        """The pixels percentages are of: the first (actual) image's, as idiff counts them."""
        return int(self.actual.shape[0] * self.actual.shape[1]) or 1

    @property
    def passed(self) -> bool:
        """True for a pass or a warning, as a test sees it."""
        return self.status in (OK, WARNING)

    def channel_name(self, channel: int) -> str:
        """A channel's name as idiff prints it: the first image's, else the second's, else ``channel N``."""
        for names in self.channels:
            if channel < len(names):
                return names[channel]
        return f"channel {channel}"

    def values_at(self, x: int, y: int) -> tuple[list[float], list[float]]:
        """Both images' float32 values at pixel (x, y), zeros where an image has no such pixel (as idiff prints)."""
        def at(image: np.ndarray) -> list[float]:
            inside = y < image.shape[0] and x < image.shape[1]
            return [float(v) for v in (_to_float(image[y, x]) if inside else np.zeros(image.shape[2], np.float32))]
        return at(self.actual), at(self.expected)

    def report(self, a: str = "actual", b: str = "expected") -> str:
        """A one-screen account with idiff's numbers, the thresholds, and the verdict and why."""
        h, w, c = _union(self.actual, self.expected)
        t = self.thresholds
        lines = [f"Comparing {a!r} and {b!r}", f"  {w} x {h}, {c} channels; error metric: {self.metric}"]
        if self.actual.shape != self.expected.shape:
            (ha, wa, ca), (hb, wb, cb) = self.actual.shape, self.expected.shape
            lines.append(f"  sizes differ: {wa} x {ha} x {ca} against {wb} x {hb} x {cb}; compared over both, "
                         "black where an image has no pixel or channel")
        lines.append(f"  Mean error = {self.mean_error:.6g}  RMS error = {self.rms_error:.6g}  "
                     f"Peak SNR = {self.psnr:.6g} dB")
        lines.append("  " + self._max_error_line(lambda v: f"{v:.4g}"))
        if self.flip_mean is not None:
            lines.append(f"  Mean FLIP = {self.flip_mean:.6g}")
        lines.append(f"  {self.warning} pixels ({100 * self.warning / self.pixels:.3g}%) over {t.warn:g} (warn)")
        lines.append(f"  {self.failing} pixels ({100 * self.failing / self.pixels:.3g}%) over {t.fail:g} (fail)")
        lines.append(f"{VERDICTS[self.status]}: {self.reason}" if self.status else VERDICTS[self.status])
        return "\n".join(lines)

    def idiff_lines(self) -> list[str]:
        """The lines idiff prints between "Comparing" and its verdict, character for character."""
        t, n = self.thresholds, self.pixels
        return [f"  Mean error = {_safe(self.mean_error)}", f"  RMS error = {_safe(self.rms_error)}",
                f"  Peak SNR = {_safe(self.psnr)}", "  " + self._max_error_line(_shortest),
                f"  {self.warning} pixels ({100.0 * self.warning / n:1.3g}%) over {_shortest(t.warn)}",
                f"  {self.failing} pixels ({100.0 * self.failing / n:1.3g}%) over {_shortest(t.fail)}"]

    def _max_error_line(self, number: Callable[[float], str]) -> str:
        """idiff's "Max error" line: the error, where, and both pixels' values written by ``number``."""
        line = f"Max error  = {self.max_error:g}"
        if self.max_error != 0:                  # NaN too, as in idiff
            x, y, ch = self.max_at
            ours, theirs = self.values_at(x, y)
            line += (f" @ ({x}, {y}, {self.channel_name(ch)})  values are {', '.join(map(number, ours))} vs "
                     f"{', '.join(map(number, theirs))}")
        return line


def _safe(x: float) -> str:
    """A double as idiff's safe_double_print writes it: nan, inf (of either sign), else %g."""
    return "nan" if math.isnan(x) else "inf" if math.isinf(x) else f"{x:g}"


def _shortest(x: float) -> str:
    """A float32 as fmt's ``{}`` writes it: the shortest digits that read back, exponent below 1e-4 and from 1e16."""
    v = np.float32(x)
    if not np.isfinite(v):
        return str(v)
    scientific = np.format_float_scientific(v, unique=True, trim="-", exp_digits=2)
    exponent = int(scientific.rsplit("e", 1)[1])
    return scientific if exponent < -4 or exponent >= 16 else np.format_float_positional(v, unique=True, trim="-")


@dataclass(frozen=True)
class _Errors:
    """What ImageBufAlgo.compare returns (its CompareResults), as worked out here."""

    mean: float
    rms: float
    psnr: float
    max: float
    max_at: tuple[int, int, int]
    failing: int
    warning: int


def _over(fa: np.ndarray, fb: np.ndarray, d: np.ndarray, limit: float, relative: float) -> np.ndarray:
    """Per value, idiff's test ``!(f <= limit) && !(rel <= relative)``, written so that a NaN limit counts too."""
    if relative == 0 and limit > 0:          # then rel > 0 whenever f > limit: the plain test is the same
        return d > limit
    mean = ((np.abs(fa, dtype=np.float64) + np.abs(fb)) * 0.5).astype(np.float32)   # lerp(|a|, |b|, 0.5), a float
    with np.errstate(divide="ignore", invalid="ignore"):
        rel = np.where(mean > 0, d / mean.astype(np.float64), 0.0)
    return ~(d <= limit) & ~(rel <= relative)


def _pixels_over(fa: np.ndarray, fb: np.ndarray, d: np.ndarray, limit: float, relative: float,
                 counted: np.ndarray | None = None) -> int:
    """How many pixels have a value over the limits (of the values ``counted``, where given)."""
    over = _over(fa, fb, d, limit, relative)
    if counted is not None:
        over &= counted
    pixel = over[..., 0].copy()         # any channel over: a loop over channels, as .any(axis=2) is slow here
    for ch in range(1, over.shape[2]):
        pixel |= over[..., ch]
    return int(np.count_nonzero(pixel))


def _zero_counts(limit: float, relative: float) -> bool:
    """Whether idiff counts a value that does not differ at all over these limits (both negative or NaN)."""
    return not 0 <= limit and not 0 <= relative


@dataclass
class _Tally:
    """ImageBufAlgo.compare's sums, largest |value|, largest error and where, and counts, band after band."""

    total: float = 0.0
    total_sq: float = 0.0
    peak: float = 1.0
    largest: float = 0.0
    at: tuple[int, int, int] = (0, 0, 0)
    failing: int = 0
    warning: int = 0

    def add(self, d: np.ndarray, where: np.ndarray | None, shape: tuple[int, ...], y0: int) -> None:
        """Take in errors ``d`` (1-D, in scan order) found at the flat indices ``where`` (None: everywhere) of a
        band of ``shape`` that starts at row y0."""
        d64 = d.astype(np.float64)
        self.total += float(d64.sum())
        self.total_sq += float(d64 @ d64)
        i = int(np.argmax(d)) if d.size else 0            # the first largest, in row, column, channel order
        if d.size and d[i] > self.largest:
            y, x, ch = np.unravel_index(i if where is None else int(where[i]), shape)
            self.largest, self.at = float(d[i]), (int(x), int(y0 + y), int(ch))

    def finish(self, nvals: int) -> _Errors:
        """The mean, RMS and PSNR (against the largest magnitude, 1 at least) from the sums."""
        with np.errstate(divide="ignore", invalid="ignore"):
            mean = np.float64(self.total) / nvals
            rms = np.sqrt(np.float64(self.total_sq) / nvals)
            psnr = 20.0 * np.log10(np.float64(self.peak) / rms)
        return _Errors(float(mean), float(rms), float(psnr), self.largest, self.at, self.failing, self.warning)


# Rows are compared in bands of about this many values, so temporaries stay small.
BAND_VALUES = 1 << 20


def _errors(a: np.ndarray, b: np.ndarray, t: Thresholds) -> _Errors:
    """ImageBufAlgo.compare's numbers for two images, band by band; images with a NaN or infinity (or a
    difference that overflows float32) go to _errors_value_by_value, which follows idiff through them."""
    h, w, c = _union(a, b)
    floats = a.dtype.kind == "f" or b.dtype.kind == "f"
    sparse = (a.dtype == b.dtype and a.shape == b.shape and not floats
              and not _zero_counts(t.fail, t.failrelative) and not _zero_counts(t.warn, t.warnrelative))
    tally = _Tally()
    rows = max(1, BAND_VALUES // (w * c))
    for y0 in range(0, h, rows):
        y1 = min(h, y0 + rows)
        if sparse and _add_differing(tally, a[y0:y1], b[y0:y1], y0, t):
            continue
        fa, fb = _band(a, y0, y1, w, c), _band(b, y0, y1, w, c)
        with np.errstate(invalid="ignore", over="ignore"):
            d = np.abs(fa - fb)
        if floats and not np.isfinite(d).all():
            return _errors_value_by_value(_band(a, 0, h, w, c), _band(b, 0, h, w, c), t)
        tally.add(d.ravel(), None, d.shape, y0)
        if floats:
            tally.peak = max(tally.peak, float(np.abs(fa).max()), float(np.abs(fb).max()))
        tally.failing += _pixels_over(fa, fb, d, t.fail, t.failrelative)
        tally.warning += _pixels_over(fa, fb, d, t.warn, t.warnrelative)
    return tally.finish(h * w * c)


def _add_differing(tally: _Tally, pa: np.ndarray, pb: np.ndarray, y0: int, t: Thresholds) -> bool:
    """Tally a band of two integer images of one type and shape from the values that differ only (equal values
    add 0 and, with thresholds where _zero_counts is false, count nowhere); False, with nothing tallied, when
    more than a quarter differ and converting every value costs less."""
    differ = pa != pb
    if np.count_nonzero(differ) > differ.size // 4:
        return False
    where = np.flatnonzero(differ)
    levels = _levels(pa.dtype)
    va, vb = levels.take(pa.reshape(-1)[where]), levels.take(pb.reshape(-1)[where])
    d = np.abs(va - vb)
    tally.add(d, where, pa.shape, y0)
    pixel = where // pa.shape[2]
    tally.failing += _pixels_hit(pixel, _over(va, vb, d, t.fail, t.failrelative))
    tally.warning += _pixels_hit(pixel, _over(va, vb, d, t.warn, t.warnrelative))
    return True


def _pixels_hit(pixel: np.ndarray, over: np.ndarray) -> int:
    """How many pixels have a value ``over`` (``pixel``: each value's pixel, ascending, as in scan order)."""
    hit = pixel[over]
    return int(hit.size and 1 + np.count_nonzero(hit[1:] != hit[:-1]))


def _errors_value_by_value(fa: np.ndarray, fb: np.ndarray, t: Thresholds) -> _Errors:
    """ImageBufAlgo.compare's numbers where NaNs or infinities occur, as its compare_value() gives them.

    A non-finite value facing the same kind (NaN and NaN, inf and -inf) is
    skipped. Facing anything else it is a *mismatch*: while the largest
    error is finite, the mismatch makes it inf, there, and is skipped too;
    once it is not, the mismatch is compared like any value, its error NaN
    or inf, which the sums take in and which replaces a NaN largest error
    (any error does: ``!(f <= NaN)``). The outcome depends on the order,
    row by row, channel by channel, and is worked out here mismatch by
    mismatch without a Python loop.
    """
    with np.errstate(invalid="ignore", over="ignore"):
        d = np.abs(fa - fb)
    finite = np.isfinite(fa) & np.isfinite(fb)
    same_kind = (np.isnan(fa) == np.isnan(fb)) & (np.isinf(fa) == np.isinf(fb))
    mismatch = ~finite & ~same_kind
    m = np.flatnonzero(mismatch)
    gap = _gaps(d.ravel(), np.flatnonzero(finite), m)
    absorbed, after_nan = _mismatch_outcomes(gap, np.isnan(d.ravel()[m]))
    counted = finite.copy()
    counted.ravel()[m[~absorbed]] = True
    largest, position = _last_replacement(gap, m, absorbed, after_nan)
    y, x, ch = np.unravel_index(position, d.shape)
    values = d[counted].astype(np.float64)
    with np.errstate(invalid="ignore", over="ignore"):
        aabs, babs = np.abs(fa[counted]), np.abs(fb[counted])
        biggest = np.where(aabs < babs, babs, aabs)          # std::max(|a|, |b|): a NaN |a| wins, and is ignored
        sums = float(values.sum()), float(values @ values)
    peak = float(biggest[~np.isnan(biggest)].max(initial=1.0))
    tally = _Tally(*sums, peak, largest, (int(x), int(y), int(ch)),
                   _pixels_over(fa, fb, d, t.fail, t.failrelative, counted),
                   _pixels_over(fa, fb, d, t.warn, t.warnrelative, counted))
    return tally.finish(d.size)


@dataclass(frozen=True)
class _Gaps:
    """The finite values between mismatches: gap k lies before mismatch k, the last one after all of them."""

    filled: np.ndarray      # bool per gap: holds a value
    largest: np.ndarray     # the gap's largest error (-inf when empty)
    first_at: np.ndarray    # the flat index of its first largest error


def _gaps(d: np.ndarray, normal: np.ndarray, m: np.ndarray) -> _Gaps:
    """Each gap's largest error and where it first occurs (``normal``: the flat indices of finite pairs)."""
    k = len(m) + 1
    largest, first_at = np.full(k, -np.inf), np.zeros(k, np.int64)
    if len(normal):
        gid = np.searchsorted(m, normal)                      # mismatches before each value: its gap
        values = d[normal]
        starts = np.flatnonzero(np.r_[True, gid[1:] != gid[:-1]])
        tops = np.maximum.reduceat(values, starts)
        lengths = np.diff(np.r_[starts, len(values)])
        tops_at = np.flatnonzero(values == np.repeat(tops, lengths))
        first = tops_at[np.r_[True, gid[tops_at][1:] != gid[tops_at][:-1]]]
        largest[gid[starts]], first_at[gid[first]] = tops, normal[first]
    return _Gaps(largest > -np.inf, largest, first_at)


def _mismatch_outcomes(gap: _Gaps, nan_error: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per mismatch: absorbed (the largest error was finite: it becomes inf and the mismatch is skipped), and
    whether the largest error is NaN after it (it was compared, its error NaN).

    After any mismatch the largest error is inf or NaN; only a NaN one
    followed by a gap of finite errors is finite again. So mismatch k is
    absorbed when mismatch k-1 was not, its error was NaN and a finite gap
    lies between: along a chain of such mismatches every other one is.
    """
    finite_gap = gap.filled & np.isfinite(gap.largest)
    chain = np.empty(len(nan_error), bool)
    if len(chain):
        chain[0] = bool(finite_gap[0]) or not gap.filled[0]   # before the first: finite unless an error overflowed
        chain[1:] = finite_gap[1:-1] & nan_error[:-1]
    index = np.arange(len(chain))
    start = np.maximum.accumulate(np.where(chain, -1, index)) + 1   # where each chain begins
    absorbed = chain & ((index - start) % 2 == 0)
    return absorbed, ~absorbed & nan_error


def _last_replacement(gap: _Gaps, m: np.ndarray, absorbed: np.ndarray, after_nan: np.ndarray) -> tuple[float, int]:
    """The largest error and its flat index: those of the last value that replaced it, in scan order."""
    before_nan = np.r_[False, after_nan[:-1]]                 # the largest error is NaN going into mismatch k
    events = [(gap.first_at[:1], gap.largest[:1], gap.largest[:1] > 0),
              (m, np.where(after_nan, np.nan, np.inf), absorbed | after_nan | (before_nan & ~gap.filled[:-1])),
              (gap.first_at[1:], gap.largest[1:], after_nan & gap.filled[1:])]
    positions = np.concatenate([p[w] for p, _, w in events])
    if not len(positions):
        return 0.0, 0
    last = int(np.argmax(positions))
    return float(np.concatenate([v[w] for _, v, w in events])[last]), int(positions[last])


def compare_images(actual: Any, expected: Any, thresholds: Thresholds | None = None,
                   metric: str = "rms") -> Comparison:
    """Compare two images (paths, ImageFiles, arrays, framebuffers) as idiff does; see the module docstring."""
    if metric not in METRICS:
        raise PipelineError(f"metric must be one of {', '.join(METRICS)}, got {metric!r}")
    t = thresholds or Thresholds()
    fa, fb = image_file(actual), image_file(expected)
    a, b = fa.pixels, fb.pixels
    stats = judged = _errors(a, b, t)
    flip_mean = None
    if metric == "flip":      # pixels pass, warn and fail by their FLIP error instead
        h, w, c = _union(a, b)
        error, flip_mean = _flip(_band(a, 0, h, w, c), _band(b, 0, h, w, c))
        judged = _errors(error, np.zeros_like(error), t)
    result = Comparison(OK, "", a, b, t, metric, stats.mean, stats.rms, stats.psnr, judged.max, judged.max_at,
                        judged.failing, judged.warning, flip_mean, (fa.channels, fb.channels))
    status, reason = _verdict(result)
    return replace(result, status=status, reason=reason)


def _verdict(r: Comparison) -> tuple[int, str]:
    """idiff's verdict on the numbers, and why."""
    t, n = r.thresholds, r.pixels
    allowed = "any number" if t.allowfailures < 0 else str(t.allowfailures)
    if t.allowfailures < 0 or r.failing <= t.allowfailures:    # idiff compares with an unsigned, so -1 allows all
        return OK, f"{r.failing} pixels over {t.fail:g}, {allowed} allowed" if r.failing else "no pixel fails"
    if r.failing > t.failpercent / 100.0 * n:
        share = f" (more than {t.failpercent:g}% of {n})" if t.failpercent else ""
        return FAILURE, f"{r.failing} pixels over {t.fail:g}{share}, {allowed} allowed"
    if r.max_error > t.hardfail:
        return FAILURE, f"max error {r.max_error:.6g} over the hard limit {t.hardfail:g}"
    if r.warning > t.warnpercent / 100.0 * n:
        return WARNING, f"{r.warning} pixels over {t.warn:g}, {t.warnpercent:g}% allowed"
    if r.max_error > t.hardwarn:
        return WARNING, f"max error {r.max_error:.6g} over the warning limit {t.hardwarn:g}"
    return OK, f"{r.failing} pixels over {t.fail:g}, within {t.failpercent:g}%"


def _flip(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, float]:
    """NVIDIA's FLIP error per pixel (H, W, 1) of the RGB channels, and its mean (LDR, sRGB input)."""
    try:
        import flip_evaluator
    except ImportError as exc:
        raise PipelineError("metric 'flip' needs NVIDIA's FLIP: pip install flip-evaluator") from exc

    def rgb(x: np.ndarray) -> np.ndarray:
        x = x[..., :3] if x.shape[2] >= 3 else np.repeat(x[..., :1], 3, axis=2)
        return np.ascontiguousarray(np.clip(np.nan_to_num(x), 0.0, 1.0), np.float32)

    error, mean, _ = flip_evaluator.evaluate(rgb(b), rgb(a), "LDR", applyMagma=False)
    return np.asarray(error, np.float32).reshape(a.shape[0], a.shape[1], 1), float(mean)


def difference_image(result: Comparison, absolute: bool = False, scale: float = 1.0) -> np.ndarray:
    """idiff's -o picture, float32 over the union: actual - expected (with ``absolute``, its magnitude), times
    ``scale``. As ImageBufAlgo.sub does, a channel only one image has keeps that image's values (absdiff: 0)."""
    h, w, c = _union(result.actual, result.expected)
    fa, fb = _band(result.actual, 0, h, w, c), _band(result.expected, 0, h, w, c)
    both = min(result.actual.shape[2], result.expected.shape[2])
    with np.errstate(invalid="ignore", over="ignore"):
        diff = np.abs(fa - fb) if absolute else fa - fb
        diff[..., both:] = 0 if absolute else (fa if result.actual.shape[2] > both else fb)[..., both:]
        return diff * np.float32(scale) if scale != 1 else diff


def write_difference_image(path: str | os.PathLike[str], result: Comparison, diff: np.ndarray) -> Path:
    """Write idiff's -o picture as idiff writes it: float data, colour taken as premultiplied by alpha (so a PNG
    stores it divided by alpha), channels named as in the first image, then as in the second for any channels
    the first lacks; whole or not at all."""
    path = Path(path)
    first, second = result.channels
    names = first + second[len(first):]
    spec = oiio.ImageSpec(diff.shape[1], diff.shape[0], diff.shape[2], "float")
    spec.channelnames = names
    spec.alpha_channel = names.index("A") if "A" in names else -1
    return write_atomically(path, lambda tmp, shown: _write_float(tmp, spec, diff, shown))


def _write_float(tmp: str, spec: oiio.ImageSpec, pixels: np.ndarray, shown: str) -> None:
    out = oiio.ImageOutput.create(tmp)         # of the format write_atomically's check found for the extension
    if not out.open(tmp, spec):
        raise ImageWriteError(f"{shown}: cannot write the difference image: {out.geterror()}")
    try:
        if not out.write_image(np.ascontiguousarray(pixels)):
            raise ImageWriteError(f"{shown}: cannot write the difference image: {out.geterror()}")
    finally:
        out.close()


def diff_image(result: Comparison) -> np.ndarray:
    """(H, W, 3) uint8: a heat map of the per-pixel error over a dimmed grey copy of the expected image.

    Every pixel that differs at all is coloured (at least a dark red), and the
    colour rises through red and yellow to white at the largest error (NaN
    and infinite errors are white), so a one-step difference in one pixel is
    as easy to find as a large one. Images of different sizes are shown
    over their union, black where one has no pixel.
    """
    h, w, c = _union(result.actual, result.expected)
    a, b = _band(result.actual, 0, h, w, c), _band(result.expected, 0, h, w, c)
    with np.errstate(invalid="ignore", over="ignore"):
        error = np.nan_to_num(np.abs(a - b).max(axis=2), nan=np.inf)
    grey = np.nan_to_num(b[..., :3].mean(axis=2) if c >= 3 else b[..., 0])
    out = np.repeat((0.25 * np.clip(grey, 0, 1))[..., None], 3, axis=2)
    finite = error[np.isfinite(error)]
    peak = float(finite.max()) if finite.size and finite.max() > 0 else 1.0
    if error.max() > 0:
        t = np.where(error > 0, 0.3 + 0.7 * np.minimum(error / peak, 1.0), 0.0)
        heat = np.stack([np.clip(3 * t, 0, 1), np.clip(3 * t - 1, 0, 1), np.clip(3 * t - 2, 0, 1)], axis=2)
        out = np.where((error > 0)[..., None], heat, out)
    return np.round(out * 255).astype(np.uint8)

"""Image files, all through OpenImageIO: written whole or not at all, read within a memory budget.

Every writer puts the pixels in a temporary file beside the target and
renames it into place, so a failed or interrupted write never leaves a
half-written image where the user asked for one.

Image files are untrusted input, and a small file can declare a huge image
(a PNG of 40000 x 40000 pixels takes a few hundred bytes and decodes to
6.4 GB), so every reader reads the header first (:func:`read_header`,
:func:`check_decodable`) and refuses, before a pixel is decoded, an image of
more than :data:`MAX_IMAGE_VALUES` values.
"""

from __future__ import annotations

import contextlib
import os
import sys
import tempfile
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import OpenImageIO as oiio

from pipeline.errors import PipelineError


class ImageFileError(PipelineError, OSError):
    """An image file is missing or unreadable."""


class ImageWriteError(PipelineError, OSError):
    """An image could not be written: the folder is missing, not writable, or the format is unknown."""


# The most values (pixels x channels) a file may decode to: 2^28, 1 GiB as float32 (an 8192 x 8192 RGBA
# image, a 16384 x 16384 grey one, 8 times a 4K frame's RGBA).
MAX_IMAGE_VALUES = 2**28


@dataclass(frozen=True)
class ImageHeader:
    """What an image file's header declares, read without its pixels."""

    width: int
    height: int
    channels: int


@contextlib.contextmanager
def c_stderr_quiet() -> Iterator[None]:
    """The C libraries under OpenImageIO (libpng's "libpng error: ...", libtiff's warnings) print to the
    process's stderr beside our one-line message, which already carries OpenImageIO's reason: while the
    block runs, file descriptor 2 goes to the null device (no temporary file, so no temporary folder is
    needed). Python's own sys.stderr is left alone, and the descriptor is put back however the block ends."""
    sys.stderr.flush()
    saved = os.dup(2)
    sink = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(sink, 2)
        try:
            yield
        finally:
            os.dup2(saved, 2)
    finally:
        os.close(sink)
        os.close(saved)


def read_header(path: str | os.PathLike[str]) -> ImageHeader:
    """An image file's header alone (OpenImageIO's ImageInput reads the spec without the pixels), for a caller
    to check against its own limits before reading the image."""
    path = Path(path)
    inp = open_image(path, oiio.ImageSpec())
    try:
        spec = inp.spec()
    finally:
        inp.close()
    return ImageHeader(spec.width, spec.height, spec.nchannels)


def check_decodable(spec: Any, path: Path) -> None:
    """Refuse, from its spec and before a pixel is decoded, an image the readers here do not decode: a volume,
    deep data, or more than MAX_IMAGE_VALUES values."""
    if spec.depth > 1:
        raise ImageFileError(f"{path}: a volume of {spec.width} x {spec.height} x {spec.depth} pixels; only 2D "
                             "images are read")
    if spec.deep:
        raise ImageFileError(f"{path}: deep image data (several samples a pixel) is not read")
    values = spec.width * spec.height * spec.nchannels
    if values > MAX_IMAGE_VALUES:
        raise ImageFileError(f"{path}: {spec.width} x {spec.height} pixels of {spec.nchannels} channels are "
                             f"{values:,} values, more than the {MAX_IMAGE_VALUES:,} (2^28) an image may decode "
                             "to; not decoded")


def open_image(path: Path, config: Any) -> Any:
    """An ImageInput for the file, with ``config`` (an ImageSpec of hints): its header read, none of its pixels;
    OpenImageIO's reason, on one line, if it cannot open it."""
    if not path.is_file():
        raise ImageFileError(f"{_shown_path(path)}: no such image file")
    with c_stderr_quiet():
        inp = oiio.ImageInput.open(_utf8_name(path, ImageFileError), config)
    if inp is None:
        raise ImageFileError(f"{path}: cannot read image: {' '.join(oiio.geterror().split())}")
    return inp


def _utf8_name(path: Path, error: type[PipelineError]) -> str:
    """``path`` as OpenImageIO takes file names, UTF-8: a name with bytes that are not (Python holds them as
    lone surrogates) is a named error, not the binding's TypeError."""
    name = str(path)
    try:
        name.encode("utf-8")
    except UnicodeEncodeError:
        raise error(f"{_shown_path(path)}: the file name is not UTF-8, and OpenImageIO takes UTF-8 names only; "
                    "rename the file") from None
    return name


def _shown_path(path: Path) -> str:
    """``path`` printable: bytes that are not UTF-8 shown as \\xNN escapes."""
    return os.fsencode(path).decode("utf-8", "backslashreplace")


def write_image(path: str | os.PathLike[str], pixels: np.ndarray) -> Path:
    """Write (H, W, C) pixels, top row first, to ``path``; the format follows the file's extension."""
    return write_frames(path, [pixels])


def write_frames(path: str | os.PathLike[str], frames: Sequence[np.ndarray], fps: float = 24.0) -> Path:
    """Write one image, or several as the subimages of an animated file (GIF), to ``path``."""
    check_writable(path, len(frames))
    return write_atomically(path, lambda tmp, shown: _write(tmp, frames, fps, shown))


def check_writable(path: str | os.PathLike[str], frames: int = 1) -> Path:
    """``path`` as an image file of ``frames`` images could be written there: its folder exists and is
    writable, it is a regular file or nothing yet (not a folder, a device or a pipe), and OpenImageIO writes
    its format. Checked by every writer, and by a command for all its outputs before it writes the first."""
    path = Path(path)
    if not path.parent.is_dir():
        raise ImageWriteError(f"{path}: the folder {str(path.parent)!r} does not exist")
    if not os.access(path.parent, os.W_OK | os.X_OK):
        raise ImageWriteError(f"{path}: the folder {str(path.parent)!r} is not writable")
    if path.is_dir():
        raise ImageWriteError(f"{path}: is a folder, not an image file")
    if path.exists() and not path.is_file():
        raise ImageWriteError(f"{path}: is not a regular file (a device, a pipe or a socket): refused")
    out = oiio.ImageOutput.create(_utf8_name(path, ImageWriteError))
    if out is None:
        oiio.geterror()                     # taken, so that it is not reported with a later error
        raise ImageWriteError(f"{path}: cannot write it: OpenImageIO has no writer for {path.suffix or 'extensionless'!r} files")
    if frames > 1 and not out.supports("multiimage"):
        raise ImageWriteError(f"{path}: {out.format_name()} files hold one image; use .gif for an animation")
    return path


def write_atomically(path: str | os.PathLike[str], write: Callable[[str, str], None]) -> Path:
    """``write(temporary file, path as shown)`` into a temporary file beside ``path``, then renamed into
    place: whole or not at all, with the mode a new file gets (not mkstemp's 0600)."""
    path = check_writable(path)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}-", suffix=path.suffix, dir=path.parent)
    except OSError as exc:
        raise ImageWriteError(f"{path}: cannot write in {str(path.parent)!r}: {exc.strerror}") from None
    os.close(fd)
    try:
        with c_stderr_quiet():
            write(tmp, str(path))
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)       # mkstemp's 0600 is for the temporary file only
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def _write(tmp: str, frames: Sequence[np.ndarray], fps: float, shown: str) -> None:
    out = oiio.ImageOutput.create(tmp)         # of the format check_writable found for the same extension
    specs = []
    for pixels in frames:
        h, w = pixels.shape[:2]
        channels = pixels.shape[2] if pixels.ndim == 3 else 1
        spec = oiio.ImageSpec(w, h, channels, "float" if pixels.dtype.kind == "f" else "uint8")
        spec.attribute("oiio:UnassociatedAlpha", 1)    # GL's RGBA is straight alpha: store the bytes as they are
        if len(frames) > 1:
            spec.attribute("FramesPerSecond", oiio.TypeRational, (round(fps * 1000), 1000))
            spec.attribute("oiio:LoopCount", 0)
        specs.append(spec)
    if not out.open(tmp, specs if len(frames) > 1 else specs[0]):
        raise ImageWriteError(f"{shown}: cannot write: {out.geterror()}")
    try:
        for i, pixels in enumerate(frames):
            if i and not out.open(tmp, specs[i], "AppendSubimage"):
                raise ImageWriteError(f"{shown}: cannot append frame {i}: {out.geterror()}")
            if not out.write_image(np.ascontiguousarray(pixels)):
                raise ImageWriteError(f"{shown}: cannot write: {out.geterror()}")
    finally:
        out.close()


def read_image(path: str | os.PathLike[str]) -> np.ndarray:
    """An image file's pixels (H, W, C), top row first: uint8 and uint16 files as such, any other as float32.

    Values are as stored (straight alpha, not premultiplied). An image of more
    than MAX_IMAGE_VALUES values is refused before it is decoded.
    """
    return read_image_file(path).pixels


@dataclass(frozen=True)
class ImageFile:
    """An image as idiff sees it: (H, W, C) pixels (uint8, uint16 or float32), channel names, and the file's
    numbers of subimages and MIP levels (only the first of each is compared, as idiff does without -a)."""

    pixels: np.ndarray
    channels: tuple[str, ...]
    subimages: int = 1
    miplevels: int = 1


def read_image_file(path: str | os.PathLike[str], associate_alpha: bool = False) -> ImageFile:
    """An image file's first subimage, top row first: uint8 and uint16 files as such, any other as float32.

    With ``associate_alpha`` colour is multiplied by alpha where the format
    stores it straight (PNG, most TIFFs): OpenImageIO's default, and so how
    idiff reads files. Without, values are as stored, as frames hold them.
    An image of more than ``MAX_IMAGE_VALUES`` values (2^28) is refused before
    it is decoded (``pipeline.images.files.check_decodable``).
    """
    path = Path(path)
    config = oiio.ImageSpec()
    if not associate_alpha:
        config.attribute("oiio:UnassociatedAlpha", 1)
    inp = open_image(path, config)
    try:
        spec = inp.spec()
        check_decodable(spec, path)
        native = {"uint8": "uint8", "uint16": "uint16"}.get(str(spec.format), "float")
        with c_stderr_quiet():
            pixels = inp.read_image(0, 0, 0, spec.nchannels, native)
            reason = " ".join(inp.geterror().split()) if pixels is None else ""
            subimages = _count(lambda n: inp.seek_subimage(n, 0))
            miplevels = _count(lambda n: inp.seek_subimage(0, n))
    finally:
        inp.close()
    if pixels is None:
        raise ImageFileError(f"{path}: cannot read image pixels" + (f": {reason}" if reason else ""))
    pixels = np.asarray(pixels).reshape(spec.height, spec.width, spec.nchannels)
    return ImageFile(pixels, tuple(spec.channelnames), subimages, miplevels)


def _count(exists: Any) -> int:
    """How many of 0, 1, 2... ``exists`` accepts before it first refuses one."""
    n = 1
    while exists(n):
        n += 1
    return n


def png_bytes(pixels: np.ndarray) -> bytes:
    """The pixels as the bytes of a PNG file (for notebooks' ``_repr_png_``)."""
    with tempfile.TemporaryDirectory() as folder:
        path = write_image(Path(folder) / "image.png", pixels)
        return path.read_bytes()

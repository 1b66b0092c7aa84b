"""Image files, all through OpenImageIO: written whole or not at all.

Every writer puts the pixels in a temporary file beside the target and
renames it into place, so a failed or interrupted write never leaves a
half-written image where the user asked for one.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import OpenImageIO as oiio

from pipeline.errors import PipelineError


class ImageFileError(PipelineError, OSError):
    """An image file is missing or unreadable."""


class ImageWriteError(PipelineError, OSError):
    """An image could not be written: the folder is missing, not writable, or the format is unknown."""


def write_image(path: str | os.PathLike[str], pixels: np.ndarray) -> Path:
    """Write (H, W, C) pixels, top row first, to ``path``; the format follows the file's extension."""
    return write_frames(path, [pixels])


def write_frames(path: str | os.PathLike[str], frames: Sequence[np.ndarray], fps: float = 24.0) -> Path:
    """Write one image, or several as the subimages of an animated file (GIF), to ``path``."""
    path = Path(path)
    if not path.parent.is_dir():
        raise ImageWriteError(f"{path}: the folder {str(path.parent)!r} does not exist")
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}-", suffix=path.suffix, dir=path.parent)
    except OSError as exc:
        raise ImageWriteError(f"{path}: cannot write in {str(path.parent)!r}: {exc.strerror}") from None
    os.close(fd)
    try:
        _write(tmp, frames, fps, str(path))
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)       # mkstemp's 0600 is for the temporary file only
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def _write(tmp: str, frames: Sequence[np.ndarray], fps: float, shown: str) -> None:
    out = oiio.ImageOutput.create(tmp)
    if out is None:
        raise ImageWriteError(f"{shown}: OpenImageIO cannot write this kind of file ({oiio.geterror()})")
    if len(frames) > 1 and not out.supports("multiimage"):
        raise ImageWriteError(f"{shown}: {out.format_name()} files hold one image; use .gif for an animation")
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

    Values are as stored (straight alpha, not premultiplied).
    """
    path = Path(path)
    if not path.is_file():
        raise ImageFileError(f"{path}: no such image file")
    config = oiio.ImageSpec()
    config.attribute("oiio:UnassociatedAlpha", 1)
    inp = oiio.ImageInput.open(str(path), config)
    if inp is None:
        raise ImageFileError(f"{path}: cannot read image: {oiio.geterror().strip()}")
    try:
        spec = inp.spec()
        native = {"uint8": "uint8", "uint16": "uint16"}.get(str(spec.format), "float")
        pixels = inp.read_image(0, 0, 0, spec.nchannels, native)
    finally:
        inp.close()
    if pixels is None:
        raise ImageFileError(f"{path}: cannot read image pixels")
    return np.asarray(pixels).reshape(spec.height, spec.width, spec.nchannels)


def png_bytes(pixels: np.ndarray) -> bytes:
    """The pixels as the bytes of a PNG file (for notebooks' ``_repr_png_``)."""
    with tempfile.TemporaryDirectory() as folder:
        path = write_image(Path(folder) / "image.png", pixels)
        return path.read_bytes()

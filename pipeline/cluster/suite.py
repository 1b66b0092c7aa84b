"""A regression suite: two folders of images compared pair by pair, as ``pipeline compare`` compares two files.

Pairs are the image files of the first folder (and its subfolders) with the
file of the same relative path in the second; a file missing from either
side is a file error (idiff's exit status 4). Each pair is compared as
:func:`pipeline.images.compare.compare_images` compares two files read as
idiff reads them, here or on a Dask cluster, whose workers are sent the
files' bytes (they share no folder with the client) and send back the
numbers, and the heat map of a pair that fails when one is asked for.
"""

from __future__ import annotations

import os
import tempfile
import uuid
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from pipeline.images.compare import FAILURE, FILE_ERROR, VERDICTS, Thresholds, compare_images, diff_image
from pipeline.images.files import ImageFileError, read_image_file

if TYPE_CHECKING:
    from distributed import Client

# The files a suite compares, by extension: those OpenImageIO reads that renders and goldens are kept in.
IMAGE_SUFFIXES = (".png", ".exr", ".tif", ".tiff", ".jpg", ".jpeg", ".hdr", ".bmp", ".tga", ".webp")


@dataclass(frozen=True)
class Pair:
    """One image of the suite: its path relative to both folders, and the two files (None: missing there)."""

    name: str
    a: Path | None
    b: Path | None


@dataclass(frozen=True)
class PairResult:
    """A pair's verdict (idiff's exit status: 0 pass, 1 warning, 2 failure, 4 file error), its numbers as idiff
    prints them, the largest error and how many pixels failed, the file error's message, and the heat map of a
    failure if asked for."""

    name: str
    status: int
    lines: tuple[str, ...] = ()
    max_error: float = 0.0
    failing: int = 0
    error: str | None = None
    diff: np.ndarray | None = None

    @property
    def verdict(self) -> str:
        """PASS, WARNING, FAILURE or ERROR (a file error)."""
        return VERDICTS.get(self.status, "ERROR")


def image_pairs(a: str | os.PathLike[str], b: str | os.PathLike[str]) -> list[Pair]:
    """Every image file under folder ``a`` or ``b`` by relative path, each with its file in the other folder."""
    names = sorted({p.relative_to(root).as_posix() for root in (Path(a), Path(b)) for p in root.rglob("*")
                    if p.suffix.lower() in IMAGE_SUFFIXES and p.is_file()})
    return [Pair(n, _there(Path(a, n)), _there(Path(b, n))) for n in names]


def _there(path: Path) -> Path | None:
    return path if path.is_file() else None


def compare_pair(name: str, a: Path | bytes, b: Path | bytes, thresholds: Thresholds, metric: str = "rms",
                 diff: bool = False) -> PairResult:
    """Compare one pair, each side a file or a file's bytes (named like ``name``, for its format)."""
    try:
        with _as_file(a, name) as path_a, _as_file(b, name) as path_b:
            files = read_image_file(path_a, associate_alpha=True), read_image_file(path_b, associate_alpha=True)
    except ImageFileError as exc:
        return PairResult(name, FILE_ERROR, error=str(exc))
    result = compare_images(*files, thresholds, metric)
    picture = diff_image(result) if diff and result.status == FAILURE else None
    return PairResult(name, result.status, tuple(result.idiff_lines()), result.max_error, result.failing,
                      diff=picture)


class _as_file:
    """A path as it is, or bytes in a temporary file with ``name``'s extension (removed afterwards)."""

    def __init__(self, source: Path | bytes, name: str) -> None:
        self.source, self.suffix, self.temporary = source, Path(name).suffix, None

    def __enter__(self) -> Path:
        if isinstance(self.source, Path):
            return self.source
        fd, self.temporary = tempfile.mkstemp(prefix="pipeline-compare-", suffix=self.suffix)
        with os.fdopen(fd, "wb") as f:
            f.write(self.source)
        return Path(self.temporary)

    def __exit__(self, *exc: object) -> None:
        if self.temporary:
            os.unlink(self.temporary)


def compared(pairs: Sequence[Pair], thresholds: Thresholds, metric: str = "rms", diff: bool = False,
             client: Client | None = None) -> Iterator[PairResult]:
    """Each pair's result, here in the pairs' order, or on the cluster of ``client`` as they complete."""
    missing = [p for p in pairs if p.a is None or p.b is None]
    for p in missing:
        side = "the first folder" if p.a is None else "the second folder"
        yield PairResult(p.name, FILE_ERROR, error=f"{p.name}: not in {side}")
    present = [p for p in pairs if p.a is not None and p.b is not None]
    if client is None:
        for p in present:
            yield compare_pair(p.name, p.a, p.b, thresholds, metric, diff)  # type: ignore[arg-type]
        return
    from distributed import as_completed

    ahead = 4 * max(len(client.scheduler_info().get("workers", {})), 1)   # pairs sent ahead of the results
    run = uuid.uuid4().hex[:8]
    waiting = as_completed()
    futures = []
    try:
        for p in present:
            if waiting.count() >= ahead:
                yield next(waiting).result()
            try:
                a, b = p.a.read_bytes(), p.b.read_bytes()  # type: ignore[union-attr]
            except OSError as exc:
                yield PairResult(p.name, FILE_ERROR, error=f"{exc.filename}: cannot read: {exc.strerror}")
                continue
            sent = client.scatter([a, b], hash=False)          # straight to the workers, not through the scheduler
            future = client.submit(compare_pair, p.name, *sent, thresholds, metric, diff, pure=False,
                                   key=f"compare-{p.name}-{run}")
            futures += [future, *sent]
            waiting.add(future)
        for future in waiting:
            yield future.result()
    finally:
        client.cancel(futures)

"""Frames and tiles rendered where the work is: in this process, in forked processes, or on a Dask cluster.

Each way yields every job's pixels to the caller as the job completes, and
only the caller writes files, so a frame is written once whatever happened
to the worker that rendered it: on a cluster, a worker that dies takes its
tasks with it and the scheduler runs them again elsewhere (``distributed``'s
own retries, up to its ``allowed-failures``), and only the future's one
result comes back. A frame that fails by its own fault (a bad input, a
shader stopped by the watchdog) is not retried: its error is yielded in
place of its pixels and the other frames go on.
"""

from __future__ import annotations

import multiprocessing
import uuid
from collections.abc import Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from pipeline.cluster.bundle import SceneBundle
from pipeline.cluster.tiles import Tile, paste
from pipeline.errors import PipelineError
from pipeline.scene import Scene, render

if TYPE_CHECKING:
    from distributed import Client


@dataclass(frozen=True)
class FrameJob:
    """One image to render: frame ``frame`` (None for a still) at ``time`` seconds, or one ``tile`` of it."""

    frame: int | None
    time: float
    backend: str = "numpy"
    engine: str | None = None
    depth: bool = False                 # also send back the depth buffer
    tile: Tile | None = None


@dataclass(frozen=True)
class Pixels:
    """What a job sends back: the colour image (H, W, 4) uint8, and the depth (H, W, 1) float32 if asked,
    both top row first as files store them."""

    color: np.ndarray
    depth: np.ndarray | None
    targets: tuple[np.ndarray, ...] = ()    # the render targets after the picture (H, W, C) float32, for EXR


def render_job(scene: Scene, job: FrameJob) -> Pixels:
    """Render one job of ``scene``: the whole frame, or the tile's window of it."""
    frame = render(scene, job.time, backend=job.backend, engine=job.engine,
                   window=None if job.tile is None else job.tile.window)
    fb = frame.framebuffer
    return Pixels(frame.image(), fb.depth_image() if job.depth else None,
                  tuple(fb.target_image(i) for i in range(1, len(fb.attachments))))


def rendered(scene: Scene, jobs: Sequence[FrameJob], processes: int = 1,
             client: Client | None = None) -> Iterator[tuple[FrameJob, Pixels | PipelineError]]:
    """Each job with its pixels, or the error that stopped it, in the order they complete: on the Dask cluster
    of ``client``, else over ``processes`` forked processes, else one after the other here. Closing the
    iterator early (Ctrl-C) cancels what has not run."""
    if client is not None:
        yield from _on_cluster(client, scene, jobs)
    elif processes <= 1 or len(jobs) < 2:
        for job in jobs:
            yield job, _outcome(render_job, scene, job)
    else:
        yield from _in_processes(scene, jobs, processes)


def _outcome(fn: Any, *args: Any) -> Pixels | PipelineError:
    try:
        return fn(*args)
    except PipelineError as exc:
        return exc


# --jobs: each forked process starts with the scene loaded and its shaders compiled.
_forked_scene: Scene | None = None


def _start_process(scene: Scene) -> None:
    global _forked_scene
    _forked_scene = scene


def _forked_job(job: FrameJob) -> Pixels:
    assert _forked_scene is not None
    return render_job(_forked_scene, job)


def _in_processes(scene: Scene, jobs: Sequence[FrameJob],
                  processes: int) -> Iterator[tuple[FrameJob, Pixels | PipelineError]]:
    pool = ProcessPoolExecutor(processes, mp_context=multiprocessing.get_context("fork"),
                               initializer=_start_process, initargs=(scene,))
    try:
        futures = {pool.submit(_forked_job, job): job for job in jobs}
        for future in as_completed(futures):
            error = future.exception()
            if error is not None and not isinstance(error, PipelineError):
                raise error
            yield futures[future], error or future.result()
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def bundled_job(bundle: SceneBundle, job: FrameJob) -> Pixels:
    """A cluster task: the bundle's scene (loaded once per worker process), rendered for ``job``; an error
    names the client's files, not the worker's temporary folder."""
    try:
        return render_job(bundle.load(), job)
    except PipelineError as exc:
        raise bundle.rewritten(exc) from None


def _on_cluster(client: Client, scene: Scene,
                jobs: Sequence[FrameJob]) -> Iterator[tuple[FrameJob, Pixels | PipelineError]]:
    from distributed import as_completed as completed

    bundle = SceneBundle.of(scene)
    # Every worker gets a copy of the files at once, so a worker that dies takes no only copy with it.
    [shared] = client.scatter([bundle], broadcast=True, hash=False)
    run = uuid.uuid4().hex[:8]
    futures = {client.submit(bundled_job, shared, job, key=f"render-{_name(job)}-{run}", pure=False,
                             retries=0): job for job in jobs}
    try:
        for future in completed(futures):
            yield futures[future], _result(future)
    finally:
        client.cancel(list(futures) + [shared])


def _result(future: Any) -> Pixels | PipelineError:
    """A finished future's pixels, or the frame's own error: a PipelineError, or distributed's KilledWorker
    when the task took down every worker it was given (a crash in the frame, not in the worker)."""
    from distributed import KilledWorker

    if future.status != "error":
        return future.result()
    error = future.exception()
    if isinstance(error, KilledWorker):
        return PipelineError(f"every worker that ran it died ({error})")
    if isinstance(error, PipelineError):
        return error
    raise error


def _name(job: FrameJob) -> str:
    """The task's name on the dashboard: frame-7, still, frame-7-tile-0-256."""
    name = "still" if job.frame is None else f"frame-{job.frame}"
    return name if job.tile is None else f"{name}-tile-{job.tile.x}-{job.tile.y}"


class Assembly:
    """Frames put together from their tiles as the tiles come back, in any order; a frame is handed on whole
    with its last tile (with one tile a frame, each job's pixels are the frame's)."""

    def __init__(self, size: tuple[int, int], tiles: int) -> None:
        self.size, self.tiles = size, tiles
        self._frames: dict[int | None, tuple[Pixels, int]] = {}

    def add(self, job: FrameJob, pixels: Pixels) -> Pixels | None:
        """The frame's pixels once ``job`` brought its last tile, else None."""
        if job.tile is None or self.tiles == 1:
            return pixels
        width, height = self.size
        whole, done = self._frames.get(job.frame) or (
            Pixels(np.empty((height, width, 4), np.uint8),
                   None if pixels.depth is None else np.empty((height, width, 1), np.float32),
                   tuple(np.empty((height, width, t.shape[2]), np.float32) for t in pixels.targets)), 0)
        paste(whole.color, job.tile, pixels.color)
        if whole.depth is not None:
            paste(whole.depth, job.tile, pixels.depth)
        for into, part in zip(whole.targets, pixels.targets):
            paste(into, job.tile, part)
        if done + 1 < self.tiles:
            self._frames[job.frame] = (whole, done + 1)
            return None
        self._frames.pop(job.frame, None)
        return whole

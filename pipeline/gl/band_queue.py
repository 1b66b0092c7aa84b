"""The screen-band tasks of one untraced draw, across all its pieces, shared out over worker threads.

llvmpipe's draw module bins a draw's triangles into tiles while its rasteriser
threads are already working on the tiles binned before, and no thread waits on a
whole draw to be binned. So here: each piece of a draw (``pipeline.gl.draw``'s
pieces of primitives) is opened in draw order (:meth:`BandQueue.piece`), puts
one task per screen band it touches (:func:`pipeline.gl.draw._draw_bands`) and
is sealed; its front end may itself be a task (:meth:`BandQueue.front`), run
beside the bands of the pieces before it and the front end of the next. A band
owns its pixels, so the tasks of one band run one after another in draw order
(a piece's only once every piece before it is sealed, each in the order it put
them: each pixel takes its fragments in primitive order, as when the pieces ran
one by one), and those of different bands side by side, oldest piece first.
The calling thread runs tasks too whenever it waits, so that a draw on one
thread needs no pool, and the caller keeps at most two pieces in flight
(:meth:`BandQueue.wait`), so that the draw's memory stays that of two pieces.
"""

from __future__ import annotations

import contextvars
import heapq
import threading
from collections import deque
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

import numpy as np

from pipeline.simd.fpstate import denormal_mode

# A task as queued: (its piece, 0 for a front end or 1 for a band task, its number in put order, its band or
# None, the putting thread's context's run, the task): ordered by draw order, a piece's front end first.
_Item = tuple[int, int, int, Any, Callable[..., Any], Callable[[], tuple[int, int]]]


class BandQueue:
    """The tasks of one draw: open each piece (:meth:`piece`) in draw order, put its band tasks, seal it;
    :meth:`drain` at the end. :attr:`fragments` and :attr:`shaded` sum what the band tasks return. Use it as a
    context manager: the threads stop when the block ends. An error in a task (a shader's timeout, a bad
    input) is raised on the calling thread once the tasks before it in draw order are done, the later ones
    dropped: the error that the draw run in turn would stop at."""

    def __init__(self, workers: int):
        self.workers = workers
        self.fragments = 0                    # covered fragments, summed over the band tasks
        self.shaded = 0                       # fragments that ran the shader
        self._cond = threading.Condition()
        self._ready: list[_Item] = []              # a heap, oldest first
        self._behind: dict[Any, deque[_Item]] = {}  # per band, its tasks after the one ready or running
        self._busy: set[Any] = set()           # bands with a task ready or running
        self._staged: dict[int, list[_Item]] = {}   # band tasks of pieces with an unsealed piece before them
        self._running: set[tuple[int, int, int]] = set()
        self._open: dict[int, int] = {}        # piece -> its tasks not yet done (pieces with some)
        self._opened = 0                       # pieces opened
        self._sealed: set[int] = set()
        self._unsealed = 0                     # the first piece not sealed
        self._sequence = 0
        self._threads: list[threading.Thread] = []
        self._closed = False
        self._failed: tuple[tuple[int, int, int], BaseException] | None = None   # the first task that raised
        self._scratch: dict[Any, list[Any]] = {}

    def __enter__(self) -> BandQueue:
        return self

    def __exit__(self, kind: Any, error: Any, traceback: Any) -> None:
        with self._cond:
            self._closed = True
            if kind is not None:                # Ctrl-C, or the error of a task: the rest are dropped
                self._ready.clear()
                self._behind.clear()
                self._staged.clear()
            self._cond.notify_all()
        for thread in self._threads:
            thread.join()

    def piece(self) -> Piece:
        """The next piece of the draw, open until :meth:`Piece.seal`."""
        with self._cond:
            self._opened += 1
            return Piece(self, self._opened - 1)

    def front(self, piece: Piece, task: Callable[[], object]) -> None:
        """Run ``task``, the front end of ``piece`` (which puts its band tasks and seals it), on any thread,
        before the band tasks of later pieces."""
        def run() -> tuple[int, int]:
            task()
            return 0, 0
        self._queue(piece.number, 0, None, run)

    def wait(self, piece: int) -> None:
        """Until pieces up to ``piece`` are sealed and their tasks done, running the oldest ready tasks here
        meanwhile."""
        self._wait(lambda: self._unsealed > piece and not any(p <= piece for p in self._open))

    def drain(self) -> None:
        """Until every piece is sealed and every task done."""
        self.wait(self._opened - 1)

    @contextmanager
    def scratch(self, key: Any, make: Callable[[], Any]) -> Iterator[Any]:
        """Buffers of the kind ``key`` for one task, made by ``make`` only when every set made so far is in use
        (one set per thread at work, for the whole draw: no task pays for fresh pages)."""
        with self._cond:
            free = self._scratch.setdefault(key, [])
            buffers = free.pop() if free else None
        if buffers is None:
            buffers = make()
        try:
            yield buffers
        finally:
            with self._cond:
                self._scratch[key].append(buffers)

    def start(self) -> None:
        """Start the worker threads now (by itself, the queue starts them at its second task)."""
        with self._cond:
            while len(self._threads) < self.workers:
                thread = threading.Thread(target=self._serve, name=f"pipeline_{len(self._threads)}", daemon=True)
                thread.start()
                self._threads.append(thread)

    # --- inside -----------------------------------------------------------------------------------------
    def _queue(self, piece: int, kind: int, band: Any, task: Callable[[], tuple[int, int]]) -> None:
        with self._cond:
            item = (piece, kind, self._sequence, band, contextvars.copy_context().run, task)
            self._sequence += 1
            if self._closed or self._failed is not None and item[:3] > self._failed[0]:
                return                          # after the error (or Ctrl-C): never run
            self._open[piece] = self._open.get(piece, 0) + 1
            if kind == 1 and piece > self._unsealed:
                self._staged.setdefault(piece, []).append(item)
            else:
                self._enqueue(item)
            start = len(self._threads) < self.workers and sum(self._open.values()) > 1
        if start:                               # a second task: worth the threads
            self.start()

    def _enqueue(self, item: _Item) -> None:
        """``item`` after the tasks of its band queued before it (with the lock held)."""
        band = item[3]
        if band is not None and band in self._busy:
            self._behind.setdefault(band, deque()).append(item)
            return
        if band is not None:
            self._busy.add(band)
        heapq.heappush(self._ready, item)
        self._cond.notify()

    def _seal(self, piece: int) -> None:
        with self._cond:
            self._sealed.add(piece)
            while self._unsealed in self._sealed:
                self._unsealed += 1
                for item in self._staged.pop(self._unsealed, ()):    # every piece before it now sealed
                    if not self._closed and (self._failed is None or item[:3] < self._failed[0]):
                        self._enqueue(item)
            self._cond.notify_all()

    def _wait(self, done: Callable[[], bool]) -> None:
        while True:
            with self._cond:
                while True:
                    if self._failed is not None:
                        if not self._ready and not any(k < self._failed[0] for k in self._running):
                            raise self._failed[1]
                    elif done():
                        return
                    if self._ready:
                        item = heapq.heappop(self._ready)
                        self._running.add(item[:3])
                        break
                    self._cond.wait()
            self._run(item)

    def _serve(self) -> None:
        """A worker thread: tasks, oldest ready first, until the queue is closed."""
        with np.errstate(all="ignore"), denormal_mode("flush"):    # each thread has its own float settings
            while True:
                with self._cond:
                    while not self._ready and not self._closed:
                        self._cond.wait()
                    if not self._ready:
                        return
                    item = heapq.heappop(self._ready)
                    self._running.add(item[:3])
                self._run(item)

    def _run(self, item: _Item) -> None:
        key, band, run, task = item[:3], item[3], item[4], item[5]
        try:
            covered, shaded = run(task)
        except BaseException as error:          # raised again on the calling thread
            with self._cond:
                self._running.discard(key)
                if self._failed is None or key < self._failed[0]:
                    self._failed = (key, error)
                    earlier = [i for i in self._ready if i[:3] < key]     # the tasks before it still run
                    heapq.heapify(earlier)
                    self._ready = earlier
                    for queued in self._behind.values():
                        while queued and queued[-1][:3] > key:
                            queued.pop()
                    for piece in [p for p in self._staged if p > key[0]]:
                        del self._staged[piece]
                self._cond.notify_all()
            return
        with self._cond:
            self._running.discard(key)
            self.fragments += covered
            self.shaded += shaded
            self._open[key[0]] -= 1
            if not self._open[key[0]]:
                del self._open[key[0]]
            waiting = self._behind.get(band)
            if waiting:
                heapq.heappush(self._ready, waiting.popleft())
            elif band is not None:
                self._busy.discard(band)
            self._cond.notify_all()


class Piece:
    """One piece of a draw in its :class:`BandQueue`: its band tasks are put here, then it is sealed."""

    def __init__(self, queue: BandQueue, number: int):
        self.queue, self.number = queue, number

    def put(self, band: Any, task: Callable[[], tuple[int, int]]) -> None:
        """Run ``task`` (returning (fragments, shaded)) after every task of ``band`` put before it in draw order,
        in the context (the watchdog's budget) of the caller."""
        self.queue._queue(self.number, 1, band, task)

    def seal(self) -> None:
        """Every band task of the piece is put: those of later pieces may run."""
        self.queue._seal(self.number)

    def drain(self) -> None:
        """Until the tasks of this piece and of every piece before it are done (on the thread that put them,
        with no front end of the draw as a task)."""
        queue = self.queue
        queue._wait(lambda: queue._unsealed >= self.number and not any(p <= self.number for p in queue._open))

    def scratch(self, key: Any, make: Callable[[], Any]) -> Any:
        """:meth:`BandQueue.scratch`."""
        return self.queue.scratch(key, make)

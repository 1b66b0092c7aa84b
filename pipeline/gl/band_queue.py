"""The screen-band tasks of one untraced draw, across all its pieces, shared out over worker threads.

llvmpipe's draw module bins a draw's triangles into tiles while its rasteriser
threads are already working on the tiles binned before, and no thread waits on a
whole draw to be binned. So here: each piece of a draw (``pipeline.gl.draw``'s
pieces of primitives) puts one task per screen band it touches
(:func:`pipeline.gl.draw._draw_bands`) and goes on with the next piece's front
end while the workers run them. A band owns its pixels, so the tasks of one
band run one after another in the order they were put (each pixel takes its
fragments in primitive order, as when the pieces ran one by one), and those of
different bands side by side, oldest first. The calling thread runs tasks too
whenever it waits (for an older piece to finish, or for the draw's end), so that
a draw on one worker still has two threads at work, and a draw of one band none
to start. At most two pieces have tasks outstanding, so the draw's memory stays
that of two pieces (:meth:`BandQueue.settle`).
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

# A task as queued: (its number in put order, its piece, its band, the caller's context's run, the task).
_Item = tuple[int, int, int, Callable[..., Any], Callable[[], tuple[int, int]]]


class BandQueue:
    """The band tasks of one draw: :meth:`put` in draw order, :meth:`settle` after each piece, :meth:`drain` at
    the end; :attr:`fragments` and :attr:`shaded` sum what the tasks return. Use it as a context manager: the
    threads stop when the block ends. An error in a task (a shader's timeout) is raised on the calling thread
    once the tasks put before it are done, the later ones dropped: the error a draw run in turn would stop at."""

    def __init__(self, workers: int):
        self.workers = workers
        self.fragments = 0                    # covered fragments, summed over the tasks
        self.shaded = 0                       # fragments that ran the shader
        self._cond = threading.Condition()
        self._ready: list[_Item] = []              # a heap, oldest first
        self._behind: dict[int, deque[_Item]] = {}  # per band, its tasks after the one ready or running
        self._busy: set[int] = set()           # bands with a task ready or running
        self._running: set[int] = set()        # the numbers of the tasks running
        self._open: dict[int, int] = {}        # piece -> its tasks not yet done (pieces with some)
        self._piece = 0
        self._sequence = 0
        self._threads: list[threading.Thread] = []
        self._closed = False
        self._failed: tuple[int, BaseException] | None = None    # the first task (in put order) that raised
        self._scratch: dict[Any, list[Any]] = {}

    def __enter__(self) -> BandQueue:
        return self

    def __exit__(self, kind: Any, error: Any, traceback: Any) -> None:
        with self._cond:
            self._closed = True
            if kind is not None:                # Ctrl-C, or the error of a task: the rest are dropped
                self._ready.clear()
                self._behind.clear()
            self._cond.notify_all()
        for thread in self._threads:
            thread.join()

    def put(self, band: int, task: Callable[[], tuple[int, int]]) -> None:
        """Run ``task`` (returning (fragments, shaded)) after every task put before it for ``band``, in the
        context (the watchdog's budget) of the caller."""
        item = (self._sequence, self._piece, band, contextvars.copy_context().run, task)
        self._sequence += 1
        with self._cond:
            if self._failed is not None:        # after the error: never run
                return
            self._open[self._piece] = self._open.get(self._piece, 0) + 1
            if band in self._busy:
                self._behind.setdefault(band, deque()).append(item)
            else:
                self._busy.add(band)
                heapq.heappush(self._ready, item)
                self._cond.notify()
            start = not self._threads and self.workers > 0 and sum(self._open.values()) > 1
        if start:                               # a second task: worth the threads
            for k in range(self.workers):
                thread = threading.Thread(target=self._serve, name=f"pipeline_{k}", daemon=True)
                thread.start()
                self._threads.append(thread)

    def settle(self) -> None:
        """End the current piece: wait (running tasks meanwhile) until only its tasks are left, so that the
        next piece's front end runs beside them and no more than two pieces' arrays are held."""
        self._piece += 1
        self._wait(self._piece - 2)

    def drain(self) -> None:
        """Wait (running tasks meanwhile) until every task is done."""
        self._wait(self._piece)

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

    def _wait(self, piece: int) -> None:
        """Until the tasks of pieces up to ``piece`` are done, running the oldest ready tasks here meanwhile."""
        while True:
            with self._cond:
                while True:
                    if self._failed is not None:
                        if not self._ready and not any(k < self._failed[0] for k in self._running):
                            raise self._failed[1]
                    elif not any(p <= piece for p in self._open):
                        return
                    if self._ready:
                        item = heapq.heappop(self._ready)
                        self._running.add(item[0])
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
                    self._running.add(item[0])
                self._run(item)

    def _run(self, item: _Item) -> None:
        sequence, piece, band, run, task = item
        try:
            covered, shaded = run(task)
        except BaseException as error:          # raised again on the calling thread
            with self._cond:
                self._running.discard(sequence)
                if self._failed is None or sequence < self._failed[0]:
                    self._failed = (sequence, error)
                    earlier = [i for i in self._ready if i[0] < sequence]     # the tasks before it still run
                    heapq.heapify(earlier)
                    self._ready = earlier
                    for queued in self._behind.values():
                        while queued and queued[-1][0] > sequence:
                            queued.pop()
                self._cond.notify_all()
            return
        with self._cond:
            self._running.discard(sequence)
            self.fragments += covered
            self.shaded += shaded
            self._open[piece] -= 1
            if not self._open[piece]:
                del self._open[piece]
            waiting = self._behind.get(band)
            if waiting:
                heapq.heappush(self._ready, waiting.popleft())
            else:
                self._busy.discard(band)
            self._cond.notify_all()

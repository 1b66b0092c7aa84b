"""The tasks of a draw across its pieces (pipeline.gl.band_queue): each band's tasks in draw order, whatever order the
pieces' front ends finish in, different bands side by side, at most two pieces in flight, and a task's error raised
as a draw run in turn would raise it. (That the pictures are the same bits as a draw run whole:
tests/gl/test_draw_pieces.py, on both engines.)"""

import threading
import time

import pytest

from pipeline.gl.band_queue import BandQueue

TIMEOUT = 10      # seconds a test waits for another thread before it fails instead of hanging
pytestmark = pytest.mark.usefixtures("fails_instead_of_hanging")   # a queue that never wakes: a failure


class Log:
    """Which tasks ran, and whether two of one band ever ran at once."""

    def __init__(self):
        self.ran: list[tuple[int, int]] = []     # (band, k)
        self.overlapped: list[int] = []
        self.inside: dict[int, int] = {}
        self.lock = threading.Lock()

    def task(self, band: int, k: int, before=None):
        def run():
            with self.lock:
                self.overlapped.extend([k] if self.inside.get(band) else [])
                self.inside[band] = self.inside.get(band, 0) + 1
                self.ran.append((band, k))
            if before is not None:
                before()
            time.sleep(0.001)
            with self.lock:
                self.inside[band] -= 1
            return 1, band
        return run

    def in_order(self) -> bool:
        return all([k for b, k in self.ran if b == band] == sorted(k for b, k in self.ran if b == band)
                   for band in {b for b, _ in self.ran})


def test_each_band_runs_its_tasks_in_order_and_bands_side_by_side():
    both = threading.Barrier(2, timeout=TIMEOUT)     # passed only by two tasks running at once
    log = Log()
    with BandQueue(2) as queue:
        piece = queue.piece()
        piece.put(0, log.task(0, 0, both.wait))
        piece.put(1, log.task(1, 0, both.wait))     # band 1 beside band 0, or the barrier breaks
        for k in range(1, 30):
            piece.put(k % 3, log.task(k % 3, k))
            if k % 10 == 0:
                piece.seal()
                queue.wait(piece.number - 1)
                piece = queue.piece()
        piece.seal()
        queue.drain()
    assert not log.overlapped and log.in_order()
    assert len(log.ran) == 31 and queue.fragments == 31 and queue.shaded == sum(b for b, _ in log.ran)


@pytest.mark.parametrize("workers", [0, 1, 3])
def test_the_tasks_run_on_the_calling_thread_and_as_many_threads_as_workers(workers):
    """``BandQueue(n)``: n worker threads beside the caller, whatever the number of tasks (0: every task on the
    calling thread)."""
    threads: set[threading.Thread] = set()

    def task():
        threads.add(threading.current_thread())
        return 1, 0

    with BandQueue(workers) as queue:
        piece = queue.piece()
        for k in range(12):
            piece.put(k % 4, task)
        piece.seal()
        queue.drain()
        workers_alive = [t for t in threading.enumerate() if t.name.startswith("pipeline_")]
    assert len(workers_alive) == workers and threads <= {threading.main_thread(), *workers_alive}
    assert queue.fragments == 12


def test_a_later_front_end_finishing_first_waits_for_the_earlier_piece():
    """Piece 1's front end puts and seals while piece 0's is still running: piece 1's band tasks wait for piece 0's
    to be put and run first, in every band."""
    log = Log()
    first_may_end = threading.Event()
    with BandQueue(2) as queue:
        pieces = [queue.piece(), queue.piece()]

        def front(number: int):
            def run():
                if number == 0:
                    assert first_may_end.wait(TIMEOUT)
                for band in range(4):
                    pieces[number].put(band, log.task(band, number))
                pieces[number].seal()
                if number == 1:
                    first_may_end.set()
            return run
        queue.front(pieces[0], front(0))
        queue.front(pieces[1], front(1))
        queue.drain()
    assert len(log.ran) == 8 and log.in_order() and not log.overlapped


@pytest.mark.parametrize("workers", [0, 1, 2])
def test_no_more_than_two_pieces_are_in_flight(workers):
    log = Log()
    with BandQueue(workers) as queue:
        for number in range(8):
            queue.wait(number - 2)
            assert {k for _, k in log.ran} >= set(range(number - 1))     # every piece before the last two done

            piece = queue.piece()

            def front(piece=piece, number=number):
                for band in range(4):
                    piece.put(band, log.task(band, number))
                piece.seal()
            queue.front(piece, front)
        queue.drain()
    assert len(log.ran) == 32 and log.in_order()


def test_one_thread_runs_every_task_on_the_calling_thread():
    threads = set()

    def run():
        threads.add(threading.current_thread())
        return 0, 0

    with BandQueue(0) as queue:
        piece = queue.piece()
        for band in range(5):
            piece.put(band, run)
        piece.seal()
        queue.drain()
    assert threads == {threading.current_thread()}


def test_the_error_raised_is_the_first_in_draw_order():
    """Task 1 fails after task 3 has failed: the draw would have stopped at task 1, so its error is raised; task 1
    still runs although task 3 failed before, and tasks after the failures do not run. One worker beside the calling
    thread: whichever takes task 1 waits in it, so the other runs task 3 before task 5 (with three threads, task 5 could
    start while task 3 runs, legitimately, and the test failed one run in four)."""
    late_failure_may_go = threading.Event()
    ran: list[int] = []

    def task(k: int):
        def run():
            if k == 1:
                assert late_failure_may_go.wait(TIMEOUT)
                raise ValueError("task 1")
            if k == 3:
                late_failure_may_go.set()
                raise ValueError("task 3")
            ran.append(k)
            return 0, 0
        return run

    with pytest.raises(ValueError, match="task 1"), BandQueue(1) as queue:
        piece = queue.piece()
        for band, k in ((0, 0), (1, 1), (2, 2), (3, 3), (1, 4)):   # task 4 behind task 1 in its band: dropped
            piece.put(band, task(k))
        piece.seal()
        later = queue.piece()
        later.put(0, task(5))                               # a later piece's: dropped
        later.seal()
        queue.drain()
    assert 4 not in ran and 5 not in ran


def test_an_error_in_a_front_end_reaches_the_caller_and_the_threads_stop():
    def fail():
        raise KeyError("front end")

    with pytest.raises(KeyError), BandQueue(1) as queue:
        for number in range(4):
            queue.wait(number - 2)
            piece = queue.piece()
            queue.front(piece, fail)
        queue.drain()
    assert not any(t.is_alive() for t in queue._threads)


def test_a_band_task_failing_while_its_front_end_still_runs_raises_its_error_once_the_front_end_ends():
    """The front end (on the worker) puts a task that fails (on the calling thread) and goes on: the error is raised
    after the front end is done, as a draw run in turn would stop there."""
    failed = threading.Event()
    front_done: list[bool] = []

    def bad():
        failed.set()
        raise ValueError("band task")

    with pytest.raises(ValueError, match="band task"), BandQueue(1) as queue:
        queue.start()
        piece = queue.piece()

        def front():
            piece.put(0, bad)
            assert failed.wait(TIMEOUT)
            time.sleep(0.05)                      # the error recorded while this front end runs
            piece.seal()
            front_done.append(True)
        queue.front(piece, front)
        time.sleep(0.05)                          # the worker takes the front end; the caller runs the band task
        queue.drain()
    assert front_done == [True]

"""The band tasks of a draw across its pieces (pipeline.gl.band_queue): each band's tasks in the order they were put,
different bands side by side, at most two pieces outstanding, and a task's error raised as a draw run in turn would
raise it. (That the pictures are the same bits as a draw run whole: tests/gl/test_draw_pieces.py, on both engines.)"""

import threading
import time

import pytest

from pipeline.gl.band_queue import BandQueue

TIMEOUT = 10      # seconds a test waits for another thread before it fails instead of hanging


def test_each_band_runs_its_tasks_in_order_and_bands_side_by_side():
    both = threading.Barrier(2, timeout=TIMEOUT)     # passed only by two tasks running at once
    log: list[tuple[int, int]] = []
    inside = {0: 0, 1: 0, 2: 0}                     # tasks of each band running now
    overlapped = []
    lock = threading.Lock()

    def task(band: int, k: int, meet: bool = False):
        def run():
            with lock:
                overlapped.extend([k] if inside[band] else [])
                inside[band] += 1
                log.append((band, k))
            if meet:
                both.wait()
            time.sleep(0.001)
            with lock:
                inside[band] -= 1
            return 1, band
        return run

    with BandQueue(2) as queue:
        queue.put(0, task(0, 0, meet=True))
        queue.put(1, task(1, 0, meet=True))          # band 1 beside band 0, or the barrier breaks
        for k in range(1, 30):
            queue.put(k % 3, task(k % 3, k))
            if k % 10 == 0:
                queue.settle()
        queue.drain()
    assert not overlapped
    for band in range(3):
        mine = [k for b, k in log if b == band]
        assert mine == sorted(mine)
    assert len(log) == 31 and queue.fragments == 31 and queue.shaded == sum(b for b, _ in log)


@pytest.mark.parametrize("workers", [0, 1, 2])
def test_no_more_than_two_pieces_are_outstanding(workers):
    done: set[int] = set()
    put: list[int] = []

    def task(piece: int):
        def run():
            done.add(piece)
            return 0, 0
        return run

    with BandQueue(workers) as queue:
        for piece in range(8):
            for band in range(4):
                queue.put(band, task(piece))
            put.append(piece)
            queue.settle()
            assert set(put[:-1]) <= done          # every piece but the one just put is done
        queue.drain()
    assert done == set(range(8))


def test_workers_0_runs_every_task_on_the_calling_thread():
    threads = set()

    def run():
        threads.add(threading.current_thread())
        return 0, 0

    with BandQueue(0) as queue:
        for band in range(5):
            queue.put(band, run)
        queue.drain()
    assert threads == {threading.current_thread()}


def test_the_error_raised_is_the_first_in_put_order():
    """Task 1 fails after task 3 has failed: the draw would have stopped at task 1, so its error is raised; task 1
    still runs although task 3 failed before, and tasks put after the failures do not run."""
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

    with pytest.raises(ValueError, match="task 1"), BandQueue(2) as queue:
        queue.put(0, task(0))
        queue.put(1, task(1))
        queue.put(2, task(2))
        queue.put(3, task(3))
        queue.put(1, task(4))                     # behind task 1 in its band: dropped
        queue.drain()
    assert 4 not in ran


def test_an_error_reaches_the_caller_of_settle_and_the_threads_stop():
    def fail():
        raise KeyError("band")

    with pytest.raises(KeyError), BandQueue(2) as queue:
        for _ in range(4):
            queue.put(0, fail)
            queue.put(1, lambda: (0, 0))
            queue.settle()
        queue.drain()
    assert not any(t.is_alive() for t in queue._threads)

"""Timing helpers shared by the benchmarks: best of several runs, in seconds."""

from __future__ import annotations

import time
from collections.abc import Callable


def best_of(fn: Callable[[], object], repeat: int = 5) -> float:
    """The fastest of ``repeat`` runs of ``fn`` (after one warm-up run): the least noisy estimate."""
    fn()
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def cpu_of(fn: Callable[[], object], repeat: int = 5) -> float:
    """The median CPU time of ``repeat`` runs of ``fn`` (after one warm-up run), every thread of this process
    (OSMesa's llvmpipe threads too): on a machine shared with other work, less inflated than wall time."""
    fn()
    times = []
    for _ in range(repeat):
        t0 = time.process_time()
        fn()
        times.append(time.process_time() - t0)
    return sorted(times)[len(times) // 2]

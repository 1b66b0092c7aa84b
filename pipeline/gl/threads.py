"""How many threads an untraced draw works in: ``PIPELINE_THREADS``, else the cores this process may use.

The count takes in the calling thread, which takes band tasks whenever it
waits (:mod:`pipeline.gl.band_queue`): with 1 every task runs on it. Read at
each draw, so that a process may change it between draws.
"""

from __future__ import annotations

import os

from pipeline.errors import InputError

THREADS_VARIABLE = "PIPELINE_THREADS"


def cores() -> int:
    """The cores this process may run on: its CPU affinity where the system keeps one, else every core."""
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1


def threads() -> tuple[int, str]:
    """The threads a draw works in, and why: ``PIPELINE_THREADS`` (a whole number, 1 or more) where it is
    set, else :func:`cores`."""
    value = os.environ.get(THREADS_VARIABLE)
    if value is None:
        return cores(), "the cores this process may use"
    try:
        count = int(value)
    except ValueError:
        count = 0
    if count < 1:
        raise InputError(f"{THREADS_VARIABLE} must be a whole number of threads, 1 or more, got {value!r}")
    return count, f"{THREADS_VARIABLE}={count}"

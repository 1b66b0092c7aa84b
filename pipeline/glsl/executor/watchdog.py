"""The watchdog: a shader that loops too long stops with :class:`ShaderTimeout` instead of hanging.

A GPU resets a shader that runs too long; our executor counts loop
iterations (each one runs every invocation still in the loop, so a count is
per loop pass, not per invocation) and watches the clock. Both limits are a
budget for one draw: :func:`pipeline.gl.draw` opens one :func:`budget` for all
its shader runs, and a shader run outside a draw gets its own. The defaults
(:data:`DEFAULT`) are far beyond what any sane shader takes: a million loop
passes or 30 seconds.

>>> from pipeline.glsl.executor.watchdog import Watchdog
>>> Watchdog(iterations=10_000, seconds=2.0)
Watchdog(iterations=10000, seconds=2.0)
"""

from __future__ import annotations

import contextvars
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from numbers import Real

from pipeline.errors import InputError, PipelineError


class ShaderTimeout(PipelineError, TimeoutError):
    """A shader ran past its watchdog budget; ``str()`` names the shader, the loop's GLSL line and an invocation
    still looping. ``file``, ``line`` and ``invocation`` are kept apart for tools."""

    def __init__(self, file: str, line: int | None, invocation: int, reason: str,
                 pixel: tuple[int, int] | None = None) -> None:
        self.file, self.line, self.invocation, self.reason, self.pixel = file, line, invocation, reason, pixel
        where = f"{file}:{line}" if line is not None else file
        who = f"the fragment at pixel {pixel}" if pixel is not None else f"invocation {invocation}"
        super().__init__(f"{where}: this loop was still running in {who} after {reason}: "
                         "stopped by the watchdog (pass watchdog=Watchdog(...) to allow more)")

    def at_pixel(self, x: int, y: int) -> ShaderTimeout:
        """The same timeout, naming the fragment's pixel instead of its place in the batch."""
        return ShaderTimeout(self.file, self.line, self.invocation, self.reason, (x, y))


@dataclass(frozen=True)
class Watchdog:
    """The budget of one draw's shader runs: at most ``iterations`` loop passes in total, at most ``seconds``."""

    iterations: int = 1_000_000
    seconds: float = 30.0

    def __post_init__(self) -> None:
        if not (isinstance(self.iterations, int) and not isinstance(self.iterations, bool) and self.iterations > 0):
            raise InputError(f"Watchdog iterations must be a positive whole number, got {self.iterations!r}")
        if not (isinstance(self.seconds, Real) and not isinstance(self.seconds, bool) and self.seconds > 0):
            raise InputError(f"Watchdog seconds must be a positive number, got {self.seconds!r}")


DEFAULT = Watchdog()


class Budget:
    """What is left of a :class:`Watchdog` in one draw: loop passes counted, the deadline fixed at the start."""

    CLOCK_EVERY = 64         # passes between looks at the clock

    def __init__(self, watchdog: Watchdog) -> None:
        self.watchdog = watchdog
        self.passes = 0
        self.deadline = time.monotonic() + watchdog.seconds

    def spent(self) -> str | None:
        """Count one loop pass; say why the budget is spent, or None while it is not."""
        self.passes += 1
        if self.passes > self.watchdog.iterations:
            return f"{self.watchdog.iterations:,} loop passes"
        if self.passes % self.CLOCK_EVERY == 0 and time.monotonic() > self.deadline:
            return f"{self.watchdog.seconds:g} s"
        return None


_current: contextvars.ContextVar[Budget | None] = contextvars.ContextVar("pipeline_watchdog", default=None)


@contextmanager
def budget(watchdog: Watchdog | None = None) -> Iterator[Budget]:
    """Share one budget among the shader runs of the ``with`` block (a draw); inside another, the outer one."""
    outer = _current.get()
    if outer is not None and watchdog is None:
        yield outer
        return
    if watchdog is not None and not isinstance(watchdog, Watchdog):
        raise InputError(f"watchdog must be a Watchdog, got {watchdog!r}")
    token = _current.set(Budget(watchdog or DEFAULT))
    try:
        yield _current.get()  # type: ignore[misc]
    finally:
        _current.reset(token)

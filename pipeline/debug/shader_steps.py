"""Line stepping through one invocation of a shader, forwards and backwards, with breakpoints and watches.

The invocation runs once (:meth:`pipeline.glsl.Shader.trace` records every
GLSL line it executes, its named variables after the line and its call
stack); a :class:`ShaderSession` then moves over that record, so stepping
back is as cheap as stepping on and nothing is run twice.

>>> from pipeline.glsl import compile_shader
>>> import numpy as np
>>> fs = compile_shader('''#version 330 core
... in float a;
... out vec4 c;
... float twice(float x) {
...     return 2.0 * x;
... }
... void main() {
...     float b = twice(a);
...     c = vec4(b);
... }''', "fragment")
>>> session = ShaderSession(fs.trace({"a": np.array([1.5], np.float32)}), fs)
>>> session.step().line, session.step().line, session.stack
(8, 5, ('main', 'twice'))
>>> session.finish().line, session.watch("b * 2.0"), session.values()   # back in main, b stored
(8, 'b * 2.0', {'b * 2.0': 6.0})
"""


# No "from __future__ import annotations" here: Sphinx then links the hints to the classes themselves
# (Shader is documented both in pipeline.glsl and pipeline.glsl.shader).
from collections.abc import Callable
from typing import Any

import numpy as np

from pipeline.glsl import Shader, TraceStep
from pipeline.glsl.observers.probe import check_line, check_names, member
from pipeline.glsl.observers.watch import Watch, WatchError, parse_watch
from pipeline.glsl.shader import ShaderTrace


class ShaderSession:
    """A cursor over one invocation's trace: ``step``, ``next`` (over calls), ``finish`` (out of the
    function), ``back``, ``continue_`` (to the next breakpoint), with breakpoints (``break_at``,
    optionally conditional) and watches evaluated at each position."""

    def __init__(self, trace: ShaderTrace, shader: Shader) -> None:
        self.trace, self.shader = trace, shader
        self.position = -1                           # before the first line
        self.breakpoints: dict[int, Watch | None] = {}
        self.watches: list[Watch] = []

    # --- where we are --------------------------------------------------------
    @property
    def current(self) -> TraceStep | None:
        """The line just executed (None before the first and after the last)."""
        return self.trace[self.position] if 0 <= self.position < len(self.trace) else None

    @property
    def stack(self) -> tuple[str, ...]:
        """The GLSL functions being run at the current line, outermost first."""
        return self.current.stack if self.current is not None else ()

    @property
    def finished(self) -> bool:
        return self.position >= len(self.trace) - 1

    @property
    def at_breakpoint(self) -> bool:
        """Whether the current line is a breakpoint whose condition holds."""
        return self.current is not None and self._stops(self.current)

    # --- moving ----------------------------------------------------------------
    def step(self) -> TraceStep:
        """The next line executed (into called functions)."""
        return self._move(self.position + 1)

    def back(self) -> TraceStep:
        """The line executed before the current one."""
        if self.position <= 0:
            raise WatchError("already at the first line")
        return self._move(self.position - 1)

    def next(self) -> TraceStep:
        """The next line in this function or a caller: calls are stepped over."""
        depth = len(self.stack) or 1
        return self._until(lambda step: len(step.stack) <= depth)

    def finish(self) -> TraceStep:
        """The first line after the current function returns."""
        depth = len(self.stack)
        if depth <= 1:
            raise WatchError("'finish' leaves a called function; main has no caller (use 'continue')")
        return self._until(lambda step: len(step.stack) < depth)

    def continue_(self) -> TraceStep:
        """On to the next breakpoint whose condition holds, or the last line."""
        return self._until(self._stops)

    def _until(self, stop: Callable[[TraceStep], bool]) -> TraceStep:
        """On to the next line where ``stop`` holds or a breakpoint stops, or the last line."""
        for i in range(self.position + 1, len(self.trace)):
            if stop(self.trace[i]) or self._stops(self.trace[i]):
                return self._move(i)
        return self._move(len(self.trace) - 1)

    def _move(self, position: int) -> TraceStep:
        if not self.trace:
            raise WatchError("the invocation ran no GLSL line")
        if position >= len(self.trace):
            raise WatchError("the invocation has finished: 'back' steps backwards")
        self.position = position
        return self.trace[position]

    def _stops(self, step: TraceStep) -> bool:
        if step.line not in self.breakpoints:
            return False
        condition = self.breakpoints[step.line]
        return condition is None or bool(np.all(self._evaluate(condition, step)))

    # --- breakpoints and watches ---------------------------------------------
    def break_at(self, line: int, condition: str | None = None) -> None:
        """Stop at ``line`` (after it runs), when ``condition`` (a watch) holds if given."""
        check_line(self.shader.module, line, self.shader.source.name)
        self.breakpoints[line] = self._checked(condition) if condition else None

    def clear(self, line: int) -> None:
        """Remove the breakpoint at ``line``."""
        if self.breakpoints.pop(line, "missing") == "missing":
            raise WatchError(f"no breakpoint at line {line}")

    def watch(self, expression: str) -> str:
        """Add a watch (GLSL names; :mod:`pipeline.glsl.observers.watch`), shown at every position."""
        self.watches.append(self._checked(expression))
        return expression

    def values(self) -> dict[str, Any]:
        """Each watch's value at the current line (None where a variable is not live there)."""
        step = self.current
        out: dict[str, Any] = {}
        for w in self.watches:
            try:
                out[w.text] = _plain(self._evaluate(w, step)) if step is not None else None
            except WatchError:
                out[w.text] = None
        return out

    def _checked(self, expression: str) -> Watch:
        return check_names(self.shader.module, parse_watch(expression), self.shader.source.name)

    def _evaluate(self, w: Watch, step: TraceStep) -> Any:
        known = {**self.trace.given_values, **step.variables}
        variables = {name: _lanes(known[name]) for name in w.names if name in known}
        if len(variables) < len(w.names):
            missing = sorted(w.names - set(variables))[0]
            raise WatchError(f"{w.text!r}: {missing!r} is not live at line {step.line}")
        return np.asarray(w.evaluate(variables, member))[0]

    def __str__(self) -> str:
        step = self.current
        if step is None:                             # (a move never goes past the last line)
            return "before the first line"
        lines = [f"{' > '.join(step.stack)}: line {step.line}: {step.source.strip()}"]
        lines += [f"  {k} = {v}" for k, v in step.variables.items()]
        lines += [f"  watch {k} = {v}" for k, v in self.values().items()]
        return "\n".join(lines)


def _lanes(value: Any) -> Any:
    """A traced value as one lane of the watch language's arrays: numbers and lists to (1, ...) arrays,
    structs (dicts) member by member."""
    if isinstance(value, dict):
        return {k: _lanes(v) for k, v in value.items()}
    return np.asarray(value)[None]


def _plain(value: Any) -> Any:
    return np.asarray(value).tolist()                # a 0-d array's is its number

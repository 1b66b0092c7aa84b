"""The exception types of the package, defined once, and where its warnings point.

Every error the package raises on purpose derives from :class:`PipelineError`
and also from the built-in it resembles, so callers may catch either.
"""

import os
import sys

_PACKAGE = os.path.dirname(os.path.abspath(__file__)) + os.sep


def user_stacklevel() -> int:
    """``warnings.warn``'s stacklevel for its caller that names the first line outside the package: the user's
    call (``draw``, ``Shader.run``, ``Program``), however deep inside the package the warning is raised."""
    frame, level = sys._getframe(1), 1
    while frame.f_back is not None and frame.f_code.co_filename.startswith(_PACKAGE):
        frame, level = frame.f_back, level + 1
    return level


class PipelineError(Exception):
    """Base class of every error raised on purpose by ``pipeline``."""

    def __reduce__(self) -> tuple[object, ...]:
        """Pickled as its class, its message and its attributes, not by calling ``__init__`` again (which in
        :class:`SceneError` and others takes other arguments), so that an error raised in a worker process
        (``--jobs``, a cluster's worker) reaches the caller as itself."""
        return _rebuilt, (type(self), self.args, self.__dict__)


class InputError(PipelineError, ValueError):
    """An argument's value is unusable: wrong shape, non-finite, degenerate."""


class InputTypeError(PipelineError, TypeError):
    """An argument has the wrong type: a float where GL takes an integer, a string where it takes a flag."""


class ReferenceUnavailable(PipelineError, RuntimeError):
    """No reference OpenGL (OSMesa or EGL/llvmpipe) could be started."""


class SceneError(PipelineError, ValueError):
    """A scene file is unusable; ``str()`` is ``file: key.path: what is wrong (value)``.

    ``file`` and ``key`` are kept apart too, for tools that point at them.
    """

    def __init__(self, file: str, key: str, message: str) -> None:
        self.file, self.key, self.message = file, key, message
        super().__init__(f"{file}: {key}: {message}" if key else f"{file}: {message}")


def _rebuilt(kind: type[PipelineError], args: tuple[object, ...], attributes: dict[str, object]) -> PipelineError:
    """The error that :meth:`PipelineError.__reduce__` pickled."""
    error = kind.__new__(kind, *args)
    error.args = args
    error.__dict__.update(attributes)
    return error


def shown(value: object, limit: int = 120) -> str:
    """``value`` as an error message shows it: numbers plainly (``1.5``, not ``np.float64(1.5)``; ``0.0``, not
    ``-0.0``), sequences and arrays as tuples, strings quoted; cut to about ``limit`` characters."""
    text = _plain(value)
    return text if len(text) <= limit else text[:limit - 3] + "..."


def _plain(value: object) -> str:
    import numpy as np

    if isinstance(value, (str, bytes)):
        return repr(value)
    if isinstance(value, (bool, np.bool_)):
        return str(bool(value))
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, np.floating):
        return str(value + value.dtype.type(0))      # the shortest text of its own precision; + 0 turns -0 into 0
    if isinstance(value, float):
        return repr(value + 0.0)
    if isinstance(value, np.ndarray) and value.dtype.kind in "biuf" and value.ndim == 0:
        return _plain(value[()])
    if isinstance(value, np.ndarray) and value.dtype.kind in "biuf" or isinstance(value, (list, tuple)):
        items = list(value)
        if len(items) > 12:
            return "(" + ", ".join(_plain(v) for v in items[:6]) + ", ..., " + _plain(items[-1]) + ")"
        return "(" + ", ".join(_plain(v) for v in items) + ("," if len(items) == 1 else "") + ")"
    return repr(value)

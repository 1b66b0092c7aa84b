"""The exception types of the package, defined once.

Every error the package raises on purpose derives from :class:`PipelineError`
and also from the built-in it resembles, so callers may catch either.
"""


class PipelineError(Exception):
    """Base class of every error raised on purpose by ``pipeline``."""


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

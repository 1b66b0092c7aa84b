"""The files that ship with the package: the bundled GLSL shaders and the gallery's scene files.

In a source checkout they are the repository's ``shaders/`` and ``scenes/``;
in an installed wheel they are copied inside the package, so the same names
work from anywhere.
"""

from __future__ import annotations

from pathlib import Path

from pipeline.errors import InputError

_PACKAGE = Path(__file__).resolve().parent


def data_dir(kind: str) -> Path:
    """The folder of bundled ``shaders`` or ``scenes``."""
    installed = _PACKAGE / kind
    return installed if installed.is_dir() else _PACKAGE.parent / kind


def shader_path(name: str) -> Path:
    """The path of a bundled shader, e.g. ``shader_path("better.vert")``."""
    return _bundled("shaders", name)


def scene_path(name: str) -> Path:
    """The path of a bundled scene file, e.g. ``scene_path("default.toml")``."""
    return _bundled("scenes", name)


_SUFFIXES = {"shaders": (".vert", ".geom", ".frag", ".glsl"), "scenes": (".toml",)}


def bundled(kind: str) -> list[str]:
    """The names of every bundled shader or scene file (``kind`` "shaders" or "scenes"; the images the
    scenes use are beside them but not listed)."""
    return sorted(p.name for p in data_dir(kind).iterdir()
                  if p.is_file() and not p.name.startswith(".") and p.suffix in _SUFFIXES[kind])


def _bundled(kind: str, name: str) -> Path:
    path = data_dir(kind) / name
    if not path.is_file():
        raise InputError(f"no bundled {kind[:-1]} named {name!r}; there are {', '.join(bundled(kind))}")
    return path

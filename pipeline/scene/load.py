"""Reading a scene file: TOML (the standard library's tomllib), checked by the schema's models.

Every problem becomes one :class:`~pipeline.errors.SceneError` naming the
file, the key path as the user would write it (``objects[2].transform.rotate.order``)
and the bad value, with the nearest valid key for a misspelt one.
"""

from __future__ import annotations

import difflib
import os
import tomllib
import types
import typing
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ValidationError

from pipeline.errors import SceneError
from pipeline.scene.schema import SceneFile


def read_scene_file(path: str | os.PathLike[str]) -> SceneFile:
    """The scene file at ``path``, parsed and checked (its meaning is not worked out yet)."""
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise SceneError(str(path), "", f"cannot read the scene file: {exc.strerror}") from exc
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise SceneError(str(path), "", f"not UTF-8 text (byte {exc.start}); TOML files are UTF-8") from exc
    return parse_scene(text, str(path))


def parse_scene(text: str, file: str = "<scene>") -> SceneFile:
    """Scene text, parsed and checked; ``file`` names it in errors."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(file, "", f"TOML syntax error: {exc}") from exc
    except RecursionError:      # tomllib reads nested arrays and inline tables by recursion, about 490 deep at most
        line, depth = _deepest_line(text)
        raise SceneError(file, "", f"line {line}: arrays or inline tables nested {depth} deep, too deep to read "
                         "(a scene needs a few levels)") from None
    try:
        return SceneFile.model_validate(data)
    except ValidationError as exc:
        raise SceneError(file, *_describe(exc, data)) from None


def _deepest_line(text: str) -> tuple[int, int]:
    """The line where brackets and braces nest deepest, and how deep, counted roughly (quotes and comments
    skipped, escapes not): only for the message of a file too deeply nested to parse."""
    depth, deepest, where = 0, 0, 1
    for number, line in enumerate(text.splitlines(), 1):
        quote = None
        for char in line:
            if quote:
                quote = None if char == quote else quote
            elif char in "\"'":
                quote = char
            elif char == "#":
                break
            elif char in "[{":
                depth += 1
                if depth > deepest:
                    deepest, where = depth, number
            elif char in "]}":
                depth -= 1
    return where, deepest


def _describe(exc: ValidationError, data: dict[str, Any]) -> tuple[str, str]:
    """(key path, message) of the most specific of pydantic's errors."""
    errors = exc.errors(include_url=False)
    # A value that fits none of a union's forms gets one error per form; the
    # deepest one is where the user went wrong, and among equally deep ones a
    # form's own check (a table of the right shape, wrongly filled) says most.
    best = max(errors, key=lambda e: (len(_user_path(e["loc"], data)), e["type"] != "missing",
                                      e["type"] == "value_error"))
    path = _user_path(best["loc"], data)
    key = _format_path(path)
    value = best.get("input")
    kind = best["type"]
    if kind == "extra_forbidden":
        allowed = _allowed_keys(path[:-1])
        near = difflib.get_close_matches(str(path[-1]), allowed, n=1, cutoff=0.5)
        hint = f"; did you mean {near[0]!r}?" if near else (f"; valid keys here: {', '.join(allowed)}" if allowed else "")
        return key, f"unknown key{hint}"
    if kind == "missing":
        if path and isinstance(path[-1], int):
            # One error per missing element: the last one says how many are expected.
            n = max(e["loc"][-1] for e in errors if e["type"] == "missing" and e["loc"][:-1] == best["loc"][:-1]) + 1
            return _format_path(path[:-1]), f"expected {n} values, got {toml_text(_lookup(data, path[:-1]))}"
        return key, "required key is missing"
    if kind == "too_long" and isinstance(value, (list, tuple)):
        return key, f"expected at most {best['ctx'].get('max_length')} values, got {toml_text(value)}"
    message = best["msg"]
    if message.startswith("Value error, "):
        message = message[len("Value error, "):]
        return key, message
    return key, f"{message[0].lower()}{message[1:]}, got {toml_text(value)}"


def _user_path(loc: tuple[Any, ...], data: Any) -> list[str | int]:
    """pydantic's location with the names of union members (not keys of the file) left out."""
    path: list[str | int] = []
    node = data
    for part in loc:
        if isinstance(node, dict) and part in node:
            node = node[part]
        elif isinstance(node, list) and isinstance(part, int) and 0 <= part < len(node):
            node = node[part]
        elif isinstance(part, str) and not isinstance(node, dict):
            continue                     # a union member's tag, e.g. 'tuple[float, float, float]'
        elif isinstance(part, str) and ("[" in part or part[:1].isupper() or part in ("str", "float", "int", "bool")):
            continue
        else:
            node = None
        path.append(part)
    return path


def _format_path(path: list[str | int]) -> str:
    out = ""
    for part in path:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out


def _lookup(data: Any, path: list[str | int]) -> Any:
    for part in path:
        data = data[part]
    return data


def toml_text(value: Any) -> str:
    """A value read from TOML as an error message shows it, as the file writes it ([1, 2]); cut to about 80."""
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


def _allowed_keys(path: list[str | int]) -> list[str]:
    """The keys the table at ``path`` may hold, from the schema's models."""
    model: Any = SceneFile
    for part in path:
        if isinstance(part, int):
            continue
        field = _model_of(model).model_fields.get(part) if _model_of(model) else None
        if field is None:
            return []
        model = field.annotation
    found = _model_of(model)
    return list(found.model_fields) if found else []


def _model_of(annotation: Any) -> type[BaseModel] | None:
    """The table model inside an annotation such as ``Rotation | None`` or ``list[Transform]``."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    if typing.get_origin(annotation) in (typing.Union, types.UnionType, list, typing.Annotated):
        for arg in typing.get_args(annotation):
            found = _model_of(arg)
            if found is not None:
                return found
    return None
